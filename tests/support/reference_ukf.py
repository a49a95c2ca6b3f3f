"""A NumPy/SciPy reference of the ArtReg tracker's filter step (docs/architecture.md, "The
tracker").

Written independently of the Rust core (SE(3) from SciPy rotations, SciPy's kd-tree), for two
uses: the tests check that the Rust tracker computes the same estimates, and the benchmark
times it as the "plain NumPy" baseline. It implements predict (random walk plus a known
world-frame increment), gating at sigma_0, per-point noise ``sigma^2 + s^2/12``, the
push-through gain and the iterated update; it has no lost/found logic. ``measurement="plane"``
replaces each inlier's 3 rows (paper eq. 12) by the point-to-plane row
``n_c0 . (m_c - sigma^-1 s)`` with the PCA normal of the model point matched at sigma_0
(the Rust ``MeasurementKind::Plane``). ``measurement="quadric"`` (the Rust default) gives each
inlier one row, its signed distance from a quadric height field fitted (by SVD least squares)
to the 20 model points nearest its match at sigma_0, with the variance
``sigma^2 + g p v + e^2`` (``v`` the fit's residual variance, ``p`` its terms, ``g`` the inliers
matched to the same model point, ``e`` how far the point lies beyond the disc of the fit's
points in the tangent plane) divided by the Student's t weight (2 degrees of freedom) of its
residual at sigma_0; a match on the model's boundary (its neighbours leave a gap of over 153
degrees around it, as they do for seven more of a run linked through neighbours) adds the row
``o . (sigma^-1 s - m)`` along the outward tangent ``o``, variance
``sigma^2 + (1 + g) s^2 / 12``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

Array = NDArray[np.float64]


def hat(w: Array) -> Array:
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def left_jacobian_so3(w: Array) -> Array:
    th = np.linalg.norm(w)
    W = hat(w)
    if th < 1e-5:
        return np.eye(3) + 0.5 * W + W @ W / 6.0
    return np.eye(3) + (1 - np.cos(th)) / th**2 * W + (th - np.sin(th)) / th**3 * W @ W


def exp(xi: Array) -> Array:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(xi[3:]).as_matrix()
    T[:3, 3] = left_jacobian_so3(xi[3:]) @ xi[:3]
    return T


def log(T: Array) -> Array:
    w = Rotation.from_matrix(T[:3, :3]).as_rotvec()
    return np.r_[np.linalg.solve(left_jacobian_so3(w), T[:3, 3]), w]


def inv(T: Array) -> Array:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def act(T: Array, p: Array) -> Array:
    return p @ T[:3, :3].T + T[:3, 3]


def weights(alpha: float = 1.0, beta: float = 2.0, kappa: float = 0.0, m: int = 6):
    lam = alpha**2 * (m + kappa) - m
    wm = np.full(2 * m + 1, 1.0 / (2 * (m + lam)))
    wc = wm.copy()
    wm[0] = lam / (m + lam)
    wc[0] = wm[0] + 1 - alpha**2 + beta
    return lam, wm, wc


def pca_normals(model: Array, k: int = 12) -> Array:
    """Unit normals of ``model``: the least-spread direction of each point and its ``k - 1``
    nearest others (sign arbitrary)."""
    _, idx = cKDTree(model).query(model, k=min(k, len(model)))
    hood = model[idx]  # (N, k, 3)
    d = hood - hood.mean(axis=1, keepdims=True)
    _, vecs = np.linalg.eigh(np.einsum("nki,nkj->nij", d, d))
    return vecs[:, :, 0]


QUADRIC_NEIGHBOURS = 20
QUADRIC_TIE = 1e-9  # the core's quadric::TIE
ROBUST_DOF = 2.0
BOUNDARY_GAP = 0.85 * np.pi
BOUNDARY_RUN = 8
POINT_FIRST_POINTS = 500  # the core's tracker::POINT_FIRST_POINTS
SHEET_PARALLEL = 0.866  # the core's quadric::PARALLEL
SHEET_SLOPE = 0.268  # the core's quadric::SIDE_SLOPE


def quadric_patches(model: Array, normals: Array | None = None):
    """Per model point: ``(frame rows t1, t2, n; coefficients c0..c5 of
    z = c0 + c1 a + c2 b + c3 a^2 + c4 a b + c5 b^2; p v)``, fitted to its 20 nearest model
    points (itself included) and every point tied with the 20th (within ``QUADRIC_TIE`` of
    its squared distance), in the local coordinates ``(a, b, z) = frame (p - m)``; the most
    terms (6, 3 or 1) the neighbourhood spans. The neighbourhood is the point's own side of a
    thin sheet: of its 40 nearest (and ties), the parallel neighbours (normals within 30
    degrees, either sign) off its tangent plane by more than tan 15 degrees of their distance
    along it are dropped, and the 20 nearest of the rest (and ties) kept."""
    tree = cKDTree(model)
    k_fit = min(QUADRIC_NEIGHBOURS, len(model))

    def ball(k: int) -> list[np.ndarray]:
        d, _ = tree.query(model, k=k)
        reach = np.sqrt(d.reshape(len(model), -1)[:, -1] ** 2 * (1 + QUADRIC_TIE))
        return [np.asarray(h, dtype=np.intp) for h in tree.query_ball_point(model, reach)]

    def pca(hoods: list[np.ndarray]) -> np.ndarray:
        out = np.empty((len(model), 3))
        for i, h in enumerate(hoods):
            d = model[h] - model[h].mean(axis=0)
            out[i] = np.linalg.eigh(d.T @ d)[1][:, 0]
        return out

    wide = ball(min(2 * QUADRIC_NEIGHBOURS, len(model)))

    def one_side(normals: np.ndarray) -> list[np.ndarray]:
        hoods = []
        for i, h in enumerate(wide):
            v = model[h] - model[i]
            z = v @ normals[i]
            d2 = np.einsum("ij,ij->i", v, v)
            rho = np.sqrt(np.maximum(d2 - z * z, 0.0))
            other = (np.abs(normals[h] @ normals[i]) >= SHEET_PARALLEL) & (
                np.abs(z) > SHEET_SLOPE * rho
            )
            h, d2 = h[~other], d2[~other]
            if len(h) > k_fit:
                h = h[d2 <= np.sort(d2)[k_fit - 1] * (1 + QUADRIC_TIE)]
            hoods.append(np.sort(h))
        return hoods

    if normals is None:
        # PCA over the 40 nearest, then over the side those normals leave: the 20 nearest of
        # a sheet about as thick as they are wide tilt it
        normals = pca(one_side(pca(wide)))
    else:
        normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    hoods = one_side(normals)
    frames = np.empty((len(model), 3, 3))
    coefs = np.zeros((len(model), 6))
    shared = np.empty(len(model))
    support = np.empty((len(model), 3))
    outward = np.zeros((len(model), 3))
    for i, hood in enumerate(model[h] for h in hoods):
        k = len(hood)
        n = normals[i]
        # any tangent basis: the fitted surface does not depend on it
        t1 = np.linalg.svd(np.eye(3) - np.outer(n, n))[0][:, 0]
        frame = np.array([t1, np.cross(n, t1), n])
        a, b, z = ((hood - model[i]) @ frame.T).T
        terms = np.c_[np.ones(k), a, b, a * a, a * b, b * b]
        radius = max(np.hypot(a, b).max(), 1e-300)
        scale = np.array([1, radius, radius, radius**2, radius**2, radius**2])
        for p in (6, 3, 1):
            if k < p + 2 and p > 1:
                continue
            X = terms[:, :p] / scale[:p]
            if p == 1 or np.linalg.svd(X, compute_uv=False)[-1] > 1e-3:
                break
        # a ridge of 1e-4 per point on the curvature terms (scaled coordinates), as the core's,
        # weighted (1, 1/2, 1) on (a^2, a b, b^2): the curvature matrix's Frobenius norm, the
        # same in any tangent basis
        ridge = (np.sqrt(1e-4 * k * np.array([1, 0.5, 1])) * np.eye(6)[3:, :].T).T[
            : max(p - 3, 0), :p
        ]
        c, *_ = np.linalg.lstsq(np.vstack([X, ridge]), np.r_[z, np.zeros(len(ridge))], rcond=None)
        c = c / scale[:p]
        e = z - terms[:, :p] @ c
        frames[i], coefs[i, :p] = frame, c
        shared[i] = p * (e @ e) / max(k - p, 1)
        centre = np.array([a.mean(), b.mean()])
        support[i] = [*centre, np.hypot(a - centre[0], b - centre[1]).max()]
        off = (a != 0) | (b != 0)
        if off.sum() >= 2:
            ang = np.sort(np.arctan2(b[off], a[off]))
            gaps = np.diff(np.r_[ang, ang[0] + 2 * np.pi])
            j = int(np.argmax(gaps))
            if gaps[j] > BOUNDARY_GAP:
                mid = ang[j] + 0.5 * gaps[j]
                outward[i] = np.cos(mid) * frame[0] + np.sin(mid) * frame[1]
    # a boundary runs along an edge: keep the runs of BOUNDARY_RUN or more boundary points
    # linked to neighbours pointing the same way
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    is_b = np.any(outward != 0, axis=1)
    rows = np.repeat(np.arange(len(model)), [len(h) for h in hoods])
    cols = np.concatenate(hoods)
    alike = (np.einsum("nj,nj->n", outward[cols], outward[rows]) > 0.5) & is_b[rows]
    graph = coo_matrix((np.ones(alike.sum()), (rows[alike], cols[alike])), (len(model),) * 2)
    _, label = connected_components(graph, directed=False)
    size = np.bincount(label[is_b], minlength=len(model))
    outward[is_b & (size[label] < BOUNDARY_RUN)] = 0.0
    return frames, coefs, shared, support, outward


def push_through(xi: Array, wm: Array, wc: Array, h: Array, y: Array, r: Array, shift: Array):
    """Gain terms without the 3Q x 3Q matrix. ``h``: (3Q, 13), ``xi``: (13, 6).

    Returns ``(K nu_eff, P+, NIS)`` with ``nu_eff = y - y_hat + Z shift``."""
    y_hat = h @ wm
    Z = h - y_hat[:, None]
    nu = y - y_hat + Z @ shift
    Zr = Z / r[:, None]
    G = Z.T @ Zr
    g = Zr.T @ nu
    ws = np.sqrt(wc)
    B = np.eye(len(wc)) + ws[:, None] * G * ws[None, :]
    B_inv = np.linalg.inv(B)
    WA = ws[:, None] * B_inv * ws[None, :]
    correction = xi.T @ (WA @ g)
    posterior = xi.T @ WA @ xi
    nis = float(nu @ (nu / r) - g @ WA @ g)
    return correction, 0.5 * (posterior + posterior.T), nis


def naive_gain(xi: Array, wm: Array, wc: Array, h: Array, y: Array, r: Array):
    """The same with the full ``P_yy`` (tests only): ``(K nu, P- - K P_yy K^T, NIS)``."""
    y_hat = h @ wm
    Z = h - y_hat[:, None]
    P_yy = Z @ np.diag(wc) @ Z.T + np.diag(r)
    P_xy = xi.T @ np.diag(wc) @ Z.T
    K = np.linalg.solve(P_yy, P_xy.T).T
    nu = y - y_hat
    P = xi.T @ np.diag(wc) @ xi
    return K @ nu, P - K @ P_yy @ K.T, float(nu @ np.linalg.solve(P_yy, nu))


class ReferenceTracker:
    """The filter step of ``artreg.Tracker`` in NumPy (same settings, no lost/found)."""

    def __init__(
        self,
        model: Array,
        world_T_part: Array,
        covariance: Array,
        process_noise: Array,
        sensor_sigma: float = 0.001,
        gate: float = 0.02,
        tactile_sigma: float = 0.001,
        tactile_gate: float = 0.01,
        iterations: int = 3,
        measurement: str = "point",
        step_tolerance: float = 0.0,
        point_first: bool = False,
    ) -> None:
        self.model = np.asarray(model, dtype=np.float64)
        self.tree = cKDTree(self.model)
        d, _ = self.tree.query(self.model, k=2)
        self.spacing = float(d[:, 1].mean())
        self.T = np.array(world_T_part, dtype=np.float64)
        self.P = np.array(covariance, dtype=np.float64)
        self.Q = np.array(process_noise, dtype=np.float64)
        self.sensor_sigma, self.gate = sensor_sigma, gate
        self.tactile_sigma, self.tactile_gate = tactile_sigma, tactile_gate
        self.iterations = iterations
        self.step_tolerance = step_tolerance
        self.point_first = point_first and measurement == "quadric"
        self.radius = float(np.linalg.norm(self.model, axis=1).max())
        self.used = 0
        self.measurement = measurement
        self.normals = pca_normals(self.model) if measurement == "plane" else None
        self.patches = quadric_patches(self.model) if measurement == "quadric" else None
        self.lam, self.wm, self.wc = weights()
        self.nis = 0.0
        self.dim = 0

    def update(self, scene: Array, tactile: Array | None = None, increment: Array | None = None):
        if increment is not None:
            self.T = increment @ self.T
        P_prior = self.P + self.Q
        P_prior = 0.5 * (P_prior + P_prior.T)
        T_prior = self.T
        tactile = np.empty((0, 3)) if tactile is None else tactile
        points = np.vstack([scene, tactile])
        is_tactile = np.r_[np.zeros(len(scene), bool), np.ones(len(tactile), bool)]
        gates = np.where(is_tactile, self.tactile_gate, self.gate)
        sensor = np.where(is_tactile, self.tactile_sigma**2, self.sensor_sigma**2)
        L = np.linalg.cholesky((6 + self.lam) * P_prior)
        xi = np.vstack([np.zeros(6), L.T, -L.T])  # rows: xi_i
        x = T_prior
        P_post = P_prior
        self.used = 0
        for it in range(self.iterations):
            # point_first: with quadric rows and more than one iteration, the first takes
            # point rows (it moves the iterate only, and is never the converged one)
            first_point = self.point_first and it == 0 and self.iterations > 1
            quadric = self.patches is not None and not first_point
            variances = sensor + (0.0 if quadric else self.spacing**2 / 12.0)
            sigmas = [x @ exp(v) for v in xi]
            d, idx0 = self.tree.query(act(inv(sigmas[0]), points))
            inl = d <= gates
            if first_point:  # every stride-th camera point (the core's POINT_FIRST_POINTS)
                stride = max(1, -(-len(scene) // POINT_FIRST_POINTS))
                inl &= is_tactile | (np.arange(len(points)) % stride == 0)
            if not inl.any():
                break
            pts = points[inl]
            if quadric:
                frames, coefs, shared, support, outward = self.patches
                c = idx0[inl]
                h = np.empty((len(pts), 13))
                for i, S in enumerate(sigmas):
                    d = act(inv(S), pts) - self.model[c]
                    a, b, z = np.einsum("nij,nj->in", frames[c], d)
                    terms = np.c_[np.ones(len(a)), a, b, a * a, a * b, b * b]
                    h[:, i] = np.sum(coefs[c] * terms, axis=1) - z
                    if i == 0:
                        off = np.hypot(a - support[c, 0], b - support[c, 1]) - support[c, 2]
                        beyond = np.maximum(off, 0.0)
                g = np.bincount(c, minlength=len(self.model))[c]
                r = variances[inl] + g * shared[c] + beyond**2
                edge = np.flatnonzero(np.any(outward[c] != 0, axis=1))
                if len(edge):
                    rows = np.empty((len(edge), 13))
                    for i, S in enumerate(sigmas):
                        d = act(inv(S), pts[edge]) - self.model[c[edge]]
                        rows[:, i] = np.sum(outward[c[edge]] * d, axis=1)
                    h = np.vstack([h, rows])
                    r = np.r_[r, variances[inl][edge] + (1 + g[edge]) * self.spacing**2 / 12]
                w = np.minimum((ROBUST_DOF + 1) / (ROBUST_DOF + h[:, 0] ** 2 / r), 1.0)
                r = r / w
                y = np.zeros(len(h))
            elif self.normals is None:
                h = np.empty((3 * len(pts), 13))
                for i, S in enumerate(sigmas):
                    idx = idx0[inl] if i == 0 else self.tree.query(act(inv(S), pts))[1]
                    h[:, i] = act(S, self.model[idx]).ravel()
                r = np.repeat(variances[inl], 3)
                y = pts.ravel()
            else:
                n0 = self.normals[idx0[inl]]
                h = np.empty((len(pts), 13))
                for i, S in enumerate(sigmas):
                    q = act(inv(S), pts)
                    idx = idx0[inl] if i == 0 else self.tree.query(q)[1]
                    h[:, i] = np.sum(n0 * (self.model[idx] - q), axis=1)
                r = variances[inl]
                y = np.zeros(len(pts))
            delta = np.linalg.solve(P_prior, log(inv(T_prior) @ x))
            shift = self.wc * (xi @ delta)
            correction, P_post, self.nis = push_through(xi, self.wm, self.wc, h, y, r, shift)
            self.dim = len(y)
            x, previous = T_prior @ exp(correction), x
            self.used += 1
            step = log(inv(previous) @ x)
            moved = np.linalg.norm(step[:3]) + np.linalg.norm(step[3:]) * self.radius
            # every model point moved less than this (never after the point rows of point_first)
            if moved < self.step_tolerance and not first_point:
                break
        self.T, self.P = x, P_post
        return self.T, self.P
