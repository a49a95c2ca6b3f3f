"""A NumPy/SciPy reference of the ArtReg tracker's filter step (docs/architecture.md, "The
tracker").

Written independently of the Rust core (SE(3) from SciPy rotations, SciPy's kd-tree), for two
uses: the tests check that the Rust tracker computes the same estimates, and the benchmark
times it as the "plain NumPy" baseline. It implements predict (random walk plus a known
world-frame increment), gating at sigma_0, per-point noise ``sigma^2 + s^2/12``, the
push-through gain and the iterated update; it has no lost/found logic. ``measurement="plane"``
replaces each inlier's 3 rows (paper eq. 12) by the point-to-plane row
``n_c0 . (m_c - sigma^-1 s)`` with the PCA normal of the model point matched at sigma_0
(the Rust ``MeasurementKind::Plane``).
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
        self.normals = pca_normals(self.model) if measurement == "plane" else None
        self.lam, self.wm, self.wc = weights()
        self.nis = 0.0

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
        s2 = self.spacing**2 / 12.0
        variances = np.where(is_tactile, self.tactile_sigma**2, self.sensor_sigma**2) + s2
        L = np.linalg.cholesky((6 + self.lam) * P_prior)
        xi = np.vstack([np.zeros(6), L.T, -L.T])  # rows: xi_i
        x = T_prior
        P_post = P_prior
        for _ in range(self.iterations):
            sigmas = [x @ exp(v) for v in xi]
            d, idx0 = self.tree.query(act(inv(sigmas[0]), points))
            inl = d <= gates
            if not inl.any():
                break
            pts = points[inl]
            if self.normals is None:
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
            x = T_prior @ exp(correction)
        self.T, self.P = x, P_post
        return self.T, self.P
