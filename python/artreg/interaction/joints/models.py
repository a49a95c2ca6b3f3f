"""Rigid, prismatic and revolute models of a relative track, fitted by robust maximum likelihood.

A *track* is part 2 seen from part 1 over K frames: positions ``t_k`` (part 2's origin in
part 1's frame) and, for full poses, orientations ``R_k``. Each model is a set of poses of
part 2 with at most one degree of freedom ``q`` (Sturm et al. 2011, "A probabilistic framework
for learning kinematic models of articulated objects", JAIR 41):

* rigid: one pose ``(R0, t0)``;
* prismatic along the unit axis ``a``: ``(R0, p + q a)``;
* revolute about the unit axis ``a`` through the centre ``c``: ``(Rot(a, q) R0,
  c + Rot(a, q) u)``, a circle of part 2's origin about the axis, turned with it.

Noise model (per frame, independent of the other frames). The position is the model's plus
isotropic Gaussian noise of one-sigma ``sigma_p`` per coordinate, or with probability
``gamma_p`` an outlier uniform over the positions' bounding box; the orientation, independently,
is the model's turned by a Gaussian rotation vector of ``sigma_o`` per coordinate, or with
probability ``gamma_o`` an outlier uniform over SO(3). The joint value ``q_k`` of a frame is
unknown: it is marginalised under a uniform prior over the observed range ``[q_lo, q_hi]``
(Laplace's approximation about the most likely ``q_k``, exact for the prismatic positions), so
a model's likelihood is a density of the observations alone and the models can be compared.
A prismatic or revolute model over a range much shorter than the noise becomes the rigid model.

Fitting follows MLESAC (Torr & Zisserman 2000, "MLESAC: A new robust estimator with
application to estimating image geometry", CVIU 78): hypotheses from minimal samples (a
frame; two positions; three positions, or two orientations, for a hinge) scored by the
mixture likelihood, the best refined by expectation-maximisation: responsibilities of the
inlier components, then the noise, outlier fractions and model parameters by weighted maximum
likelihood (closed form for rigid and prismatic; Levenberg-Marquardt with the ``q_k``
projected out for revolute). The noise is estimated from the data per channel (position,
orientation), with a weak prior so that two or three frames still give a finite value, or
held fixed when given.

Correlated noise. Trackers' orientation errors drift: hundreds of frames of a slowly wandering
error are far fewer independent observations. A dense track's orientations are therefore
scored under each model as a random walk plus white noise (:func:`drift_log_likelihood`),
and the positions' log-likelihood, and orientations of given white noise, are counted with
their effective number of frames, ``K / tau`` with ``tau`` the integrated autocorrelation
time of the residuals (:func:`effective_fraction`), taken from the model that leaves them
least correlated (the same for every model, so the scores stay comparable). Without this, an
orientation drifting with a drawer's pull reads as a turn.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Prior one-sigma noise (m, rad per coordinate) and its weight (pseudo-observations, one
#: frame's worth): with two or three frames the noise is mostly this; with tens, the data's.
PRIOR_POSITION_SIGMA = 0.002
PRIOR_ORIENTATION_SIGMA = float(np.radians(2.0))
PRIOR_WEIGHT = 1.0
#: Floors of the noise: below these, nothing real is measured (and exact data stay finite).
MIN_POSITION_SIGMA = 1e-4
MIN_ORIENTATION_SIGMA = 1e-3
#: Largest fraction of outliers a channel may have; the smallest it is estimated at.
MAX_OUTLIERS, MIN_OUTLIERS = 0.5, 1e-3
#: The outlier fraction's prior, Beta(1, OUTLIER_PRIOR): a few outliers in tens of frames are
#: believed, one in two frames is not (two views differ by motion, not by a wrong view).
OUTLIER_PRIOR = 20.0
#: Metres added to each side of the positions' bounding box for the outliers' uniform density.
OUTLIER_MARGIN = 0.25
#: Hypotheses per model in the sample-consensus start, and expectation-maximisation rounds.
HYPOTHESES = 96
EM_ROUNDS = 10
#: Most frames at each end of the joint's range that its fit may leave out of it (`_range`).
RANGE_TRIM = 8
#: Fewest frames of a dense track (a recording; fewer are views at rest): its residuals'
#: autocorrelation is estimated (else taken as 0) and it is scored positions first.
MIN_FRAMES_CORRELATION = 30
#: Median of the norm of a standard normal vector, by dimension (robust noise scales).
MEDIAN_CHI = {2.0: 1.1774, 3.0: 1.5382}
#: Uniform density of an orientation outlier over SO(3), per cubic radian of rotation vector.
ORIENTATION_OUTLIER_DENSITY = 1.0 / (8.0 * np.pi**2)

#: Free parameters of each model (geometry, and the range of ``q``: its two ends), with full
#: poses and with positions only. Revolute, full: axis 2, axis position 2, part 2's pose at
#: q = 0 about it 6, less the turn about the axis, which ``q`` takes: 9; positions: a circle,
#: centre 3, normal 2, radius 1.
PARAMETERS = {
    ("rigid", True): 6,
    ("prismatic", True): 7 + 2,
    ("revolute", True): 9 + 2,
    ("rigid", False): 3,
    ("prismatic", False): 4 + 2,
    ("revolute", False): 6 + 2,
}


@dataclass
class Track:
    """Positions (K, 3) and orientations (K, 3, 3) or None, in part 1's frame."""

    t: Array
    R: Array | None

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class Noise:
    """One-sigma noise of the relative track per coordinate: position (m), orientation (rad).

    `whiten`, given each part's pose noise: per frame, the (6, 6) inverse Cholesky factor of
    the relative pose's residual covariance (position in part 1's frame, then orientation),
    with which a hinge fit weighs its residuals (the first-order covariance of its estimate).
    """

    position: float
    orientation: float
    fixed: bool = False
    whiten: Array | None = None


@dataclass
class ModelFit:
    """One model fitted to a track (internal: :class:`~artreg.interaction.joints.JointEstimate`
    carries what users see)."""

    kind: str
    params: dict[str, Array]
    q: Array
    res_p: Array
    res_o: Array | None
    w_p: Array
    w_o: Array | None
    noise: Noise
    gamma_p: float
    gamma_o: float
    frame_ll_p: Array = field(default_factory=lambda: np.zeros(0))
    frame_ll_o: Array = field(default_factory=lambda: np.zeros(0))


# ---------------------------------------------------------------------------- rotations


def skew(v: Array) -> Array:
    """``[v]x`` for (..., 3) vectors."""
    z = np.zeros(v.shape[:-1])
    return np.stack(
        [
            np.stack([z, -v[..., 2], v[..., 1]], -1),
            np.stack([v[..., 2], z, -v[..., 0]], -1),
            np.stack([-v[..., 1], v[..., 0], z], -1),
        ],
        -2,
    )


def rot(a: Array, q: Array) -> Array:
    """Rotations by angles `q` (...) about unit axes `a` (..., 3) (Rodrigues)."""
    A = skew(a)
    s, c = np.sin(q)[..., None, None], np.cos(q)[..., None, None]
    return np.eye(3) + s * A + (1.0 - c) * (A @ A)


def rotvec(R: Array) -> Array:
    """Rotation vectors of rotations (..., 3, 3), angles in [0, pi].

    The angle from the trace, the axis from the antisymmetric part (near pi that axis is
    ill-conditioned, but such a residual is an outlier's, whose direction weighs nothing).
    """
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    theta = np.arccos(np.clip(0.5 * (tr - 1.0), -1.0, 1.0))
    v = 0.5 * np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
    )
    s = np.sin(theta)
    # theta / sin(theta) -> 1 + theta^2 / 6 for small turns.
    scale = np.where(s > 1e-6, theta / np.maximum(s, 1e-300), 1.0 + theta**2 / 6.0)
    out = v * scale[..., None]
    near_pi = s <= 1e-6
    if np.any(near_pi & (theta > 1.0)):
        # Axis from the symmetric part: R + I = 2 a a^T at a half turn.
        M = R[near_pi & (theta > 1.0)] + np.eye(3)
        col = np.argmax(np.linalg.norm(M, axis=-2), axis=-1)
        a = np.take_along_axis(M, col[:, None, None], axis=-1)[..., 0]
        a /= np.linalg.norm(a, axis=-1, keepdims=True)
        out[near_pi & (theta > 1.0)] = np.pi * a
    return out


def chordal_mean(R: Array, w: Array | None = None) -> Array:
    """Weighted chordal L2 mean of rotations (K, 3, 3) (the projection of their mean)."""
    M = (R if w is None else R * w[:, None, None]).sum(axis=0)
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.linalg.det(U @ Vt)])
    return U @ D @ Vt


def cross(a: Array, b: Array) -> Array:
    """``a x b`` for broadcasting (..., 3) arrays: ``np.cross``'s arithmetic without its axis
    handling, which dominates for the fits' small arrays."""
    a, b = np.asarray(a), np.asarray(b)
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        -1,
    )


def basis(a: Array) -> tuple[Array, Array]:
    """Two unit vectors completing unit `a` (..., 3) to a right-handed frame."""
    helper = np.where(np.abs(a[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    e1 = cross(a, helper)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return e1, cross(a, e1)


def _row_nanmedian(x: Array) -> Array:
    """``np.nanmedian(x, axis=1, keepdims=True)`` for (H, K) `x` (NaN for an all-NaN row),
    by one sort: numpy's own goes through masked arrays for short rows, slowly."""
    s = np.sort(x, axis=1)  # NaNs last
    n = (~np.isnan(x)).sum(axis=1)
    lo = np.maximum((n - 1) // 2, 0)[:, None]
    hi = (n // 2)[:, None]
    return 0.5 * (np.take_along_axis(s, lo, 1) + np.take_along_axis(s, hi, 1))


def _erf(x: Array) -> Array:
    """Error function (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7); numpy has none."""
    s = np.sign(x)
    x = np.abs(x)
    t = 1.0 / (1.0 + 0.3275911 * x)
    poly = t * (
        0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429)))
    )
    return s * (1.0 - poly * np.exp(-x * x))


def _log_range_density(q: Array, lo: Array, hi: Array, tau: Array) -> Array:
    """``log`` of ``sqrt(2 pi) tau P(lo < Q < hi) / (hi - lo)`` with ``Q ~ N(q, tau^2)``: the
    latent joint value's uniform prior over ``[lo, hi]`` marginalised about ``q`` (Laplace)."""
    width = np.maximum(hi - lo, 1e-12)
    z = 1.0 / (np.sqrt(2.0) * tau)
    mass = 0.5 * (_erf((hi - q) * z) - _erf((lo - q) * z))
    # A range far below the noise: the uniform is a point and the frame a Gaussian about it.
    narrow = width < 1e-3 * tau
    mid = 0.5 * (lo + hi)
    point = -0.5 * ((q - mid) / tau) ** 2
    wide = np.log(np.sqrt(2.0 * np.pi) * tau * np.maximum(mass, 1e-300) / width)
    return np.where(narrow, point, wide)


# ---------------------------------------------------------------------------- likelihoods


def _gauss(r2: Array, sigma: float | Array, dims: float = 3.0) -> Array:
    """Log-density of an isotropic Gaussian in `dims` dimensions at squared distance `r2`."""
    return -0.5 * r2 / sigma**2 - dims * np.log(np.sqrt(2.0 * np.pi) * sigma)


def _mixture(log_in: Array, gamma: float, log_out: float) -> tuple[Array, Array]:
    """Per-frame log of ``(1 - gamma) p_in + gamma p_out`` and the inlier responsibilities."""
    a = np.log1p(-gamma) + log_in
    b = np.log(gamma) + log_out
    m = np.maximum(a, b)
    ll = m + np.log(np.exp(a - m) + np.exp(b - m))
    return ll, np.exp(a - ll)


def _position_outlier_log_density(t: Array) -> float:
    """Uniform over the positions' bounding box grown by `OUTLIER_MARGIN` (a wrong detection
    lands anywhere near the scene, not only along a few frames' path)."""
    span = np.ptp(t, axis=0) + OUTLIER_MARGIN
    return float(-np.log(np.prod(span)))


# ---------------------------------------------------------------------------- the models


def _rigid_residuals(track: Track, params: dict[str, Array]) -> tuple[Array, Array, Array | None]:
    t0 = params["t0"]  # (H, 3)
    res_p = track.t[None] - t0[:, None]
    res_o = None
    if track.R is not None:
        res_o = rotvec(_left(np.swapaxes(params["R0"], -1, -2), track.R))
    return np.zeros(res_p.shape[:2]), res_p, res_o


def _prismatic_residuals(
    track: Track, params: dict[str, Array]
) -> tuple[Array, Array, Array | None]:
    a, p = params["a"], params["p"]
    d = track.t[None] - p[:, None]
    q = np.einsum("hkj,hj->hk", d, a)
    res_p = d - q[..., None] * a[:, None]
    res_o = None
    if track.R is not None:
        res_o = rotvec(_left(np.swapaxes(params["R0"], -1, -2), track.R))
    return q, res_p, res_o


def _left(N: Array, R: Array) -> Array:
    """``N_h R_k`` for every hypothesis h and frame k: (H, 3, 3) x (K, 3, 3) -> (H, K, 3, 3),
    as one matrix product."""
    H, K = len(N), len(R)
    out = N.reshape(H * 3, 3) @ np.swapaxes(R, 0, 1).reshape(3, K * 3)
    return np.swapaxes(out.reshape(H, 3, K, 3), 1, 2)


def _revolute_residuals(
    track: Track, params: dict[str, Array], alpha_p: Array, alpha_o: Array | None
) -> tuple[Array, Array, Array | None]:
    """Residuals at the most likely ``q_k`` of every frame under (H) hinges.

    With weights ``alpha = responsibility / sigma^2`` per channel, ``q_k`` minimises
    ``alpha_p |t_k - c - Rot(a, q) u|^2 + alpha_o (3 - tr(R0^T Rot(a, q)^T R_k))`` (the
    chordal distance, ``theta^2`` for small turns): a sinusoid in ``q``, minimised in closed
    form. With ``Rot(a, q)^T = I - sin q [a]x + (1 - cos q) [a]x^2``, the orientation residual
    is that of ``R0^T R_k - sin q R0^T [a]x R_k + (1 - cos q) R0^T [a]x^2 R_k``.
    """
    a, c, u = params["a"], params["c"], params["u"]
    ua = np.einsum("hj,hj->h", u, a)
    u_perp = u - ua[:, None] * a
    v_perp = cross(a, u_perp)
    d = track.t[None] - (c + ua[:, None] * a)[:, None]  # (H, K, 3)
    B = -alpha_p * np.einsum("hkj,hj->hk", d, u_perp)
    C = -alpha_p * np.einsum("hkj,hj->hk", d, v_perp)
    orient = track.R is not None and alpha_o is not None
    if orient:
        A = skew(a)
        R0t = np.swapaxes(params["R0"], -1, -2)
        P0 = _left(R0t, track.R)  # type: ignore[arg-type]
        P1 = _left(R0t @ A, track.R)  # type: ignore[arg-type]
        P2 = _left(R0t @ A @ A, track.R)  # type: ignore[arg-type]
        s1 = np.trace(P1, axis1=-2, axis2=-1)
        s2 = np.trace(P2, axis1=-2, axis2=-1)
        assert alpha_o is not None
        B = B + 0.5 * alpha_o * s2
        C = C + 0.5 * alpha_o * s1
    q = np.arctan2(-C, -B)
    cq, sq = np.cos(q), np.sin(q)
    pred = (
        (c + ua[:, None] * a)[:, None]
        + cq[..., None] * u_perp[:, None]
        + sq[..., None] * v_perp[:, None]
    )
    res_p = track.t[None] - pred
    res_o = None
    if orient:
        E = P0 - sq[..., None, None] * P1 + (1.0 - cq)[..., None, None] * P2
        res_o = rotvec(E)
    elif track.R is not None:  # orientations not weighed (a position-only score): not asked
        res_o = None
    return q, res_p, res_o


def _residuals(
    kind: str, track: Track, params: dict[str, Array], alpha_p: Array, alpha_o: Array | None
) -> tuple[Array, Array, Array | None]:
    if kind == "rigid":
        return _rigid_residuals(track, params)
    if kind == "prismatic":
        return _prismatic_residuals(track, params)
    return _revolute_residuals(track, params, alpha_p, alpha_o)


def _take(params: dict[str, Array], i: int | NDArray[np.intp]) -> dict[str, Array]:
    return {k: v[np.atleast_1d(i)] for k, v in params.items()}


def _pairs(k: int, n: int, rng: np.random.Generator, size: int) -> NDArray[np.intp]:
    """Up to `n` distinct index tuples of `size` frames out of `k` (all of them if few)."""
    if k < size:
        return np.zeros((0, size), dtype=np.intp)
    from itertools import combinations

    total = 1
    for j in range(size):
        total = total * (k - j) // (j + 1)
    if total <= n:
        return np.array(list(combinations(range(k), size)), dtype=np.intp)
    out = np.array([rng.choice(k, size=size, replace=False) for _ in range(n)], dtype=np.intp)
    return out


def _hypotheses(kind: str, track: Track, rng: np.random.Generator) -> dict[str, Array]:
    """Minimal-sample hypotheses of `kind` (batched; each key (H, ...))."""
    t, R, k = track.t, track.R, len(track)
    R_mean = chordal_mean(R) if R is not None else None
    if kind == "rigid":
        idx = _pairs(k, HYPOTHESES // 3, rng, 1)[:, 0]
        out = {"t0": t[idx]}
        if R is not None:
            out["R0"] = R[idx]
        return out
    if kind == "prismatic":
        ij = _pairs(k, HYPOTHESES, rng, 2)
        d = t[ij[:, 1]] - t[ij[:, 0]]
        n = np.linalg.norm(d, axis=1)
        ok = n > 1e-12
        ij, d, n = ij[ok], d[ok], n[ok]
        if not len(ij):
            ij, d, n = np.zeros((1, 2), np.intp), np.array([[1.0, 0, 0]]), np.ones(1)
        out = {"a": d / n[:, None], "p": t[ij[:, 0]]}
        if R is not None:
            assert R_mean is not None
            out["R0"] = np.broadcast_to(R_mean, (len(ij), 3, 3)).copy()
        return out
    # revolute: circles through three positions, and hinges of two orientations
    hyps: list[dict[str, Array]] = []
    ijl = _pairs(k, HYPOTHESES if R is None else HYPOTHESES // 2, rng, 3)
    if len(ijl):
        p1, p2, p3 = t[ijl[:, 0]], t[ijl[:, 1]], t[ijl[:, 2]]
        e, f = p2 - p1, p3 - p1
        n = cross(e, f)
        nn = np.einsum("hj,hj->h", n, n)
        ok = nn > 1e-18
        if ok.any():
            e, f, n, nn, p1 = e[ok], f[ok], n[ok], nn[ok], p1[ok]
            ee, ff = np.einsum("hj,hj->h", e, e), np.einsum("hj,hj->h", f, f)
            centre = p1 + cross(ee[:, None] * f - ff[:, None] * e, n) / (2 * nn[:, None])
            a = n / np.sqrt(nn)[:, None]
            h = {"a": a, "c": centre, "u": p1 - centre}
            if R is not None:
                h["R0"] = R[ijl[ok, 0]]
            hyps.append(h)
    if R is not None:
        ij = _pairs(k, HYPOTHESES // 2, rng, 2)
        D = R[ij[:, 1]] @ np.swapaxes(R[ij[:, 0]], -1, -2)
        w = rotvec(D)
        ang = np.linalg.norm(w, axis=1)
        ok = ang > 1e-6
        if ok.any():
            ij, D, w, ang = ij[ok], D[ok], w[ok], ang[ok]
            a = w / ang[:, None]
            e1, e2 = basis(a)
            E = np.stack([e1, e2], axis=-1)  # (H, 3, 2)
            rhs = t[ij[:, 1]] - np.einsum("hij,hj->hi", D, t[ij[:, 0]])
            # (I - D) restricted to the plane across the axis is invertible for a turn.
            M = np.swapaxes(E, 1, 2) @ (np.eye(3) - D) @ E
            xy = np.linalg.solve(M, np.einsum("hji,hj->hi", E, rhs)[..., None])[..., 0]
            centre = np.einsum("hij,hj->hi", E, xy)
            hyps.append({"a": a, "c": centre, "u": t[ij[:, 0]] - centre, "R0": R[ij[:, 0]]})
    if not hyps:
        return {}
    return {key: np.concatenate([h[key] for h in hyps]) for key in hyps[0]}


def _alphas(noise: Noise, w_p: Array, w_o: Array | None) -> tuple[Array, Array | None]:
    a_p = w_p / noise.position**2
    a_o = None if w_o is None else w_o / noise.orientation**2
    return a_p, a_o


def _score(
    kind: str,
    track: Track,
    params: dict[str, Array],
    noise: Noise,
    gammas: tuple[float, float],
    w_p: Array,
    w_o: Array | None,
) -> tuple[Any, ...]:
    """Per-frame log-likelihood terms of (H) hypotheses: position (with the latent joint
    value's range), orientation; and the residuals, ``q``, responsibilities and each frame's
    share of ``q``'s information that the position carries."""
    a_p, a_o = _alphas(noise, w_p, w_o)
    q, res_p, res_o = _residuals(kind, track, params, a_p, a_o)
    H, K = q.shape
    log_in_p = _gauss((res_p**2).sum(-1), noise.position)
    lo_p = _position_outlier_log_density(track.t)
    share = np.ones((H, K))
    ll_q = np.zeros((H, K))
    if kind != "rigid":
        # The joint value's information per frame (from the last responsibilities).
        if kind == "prismatic":
            info_p = np.broadcast_to(w_p / noise.position**2, (H, K))
            info_o = np.zeros((H, K))
        else:
            arm = track.t[None] - params["c"][:, None]
            arm = arm - np.einsum("hkj,hj->hk", arm, params["a"])[..., None] * params["a"][:, None]
            info_p = w_p * (arm**2).sum(-1) / noise.position**2
            info_o = (
                np.zeros((H, K))
                if w_o is None
                else np.broadcast_to(w_o / noise.orientation**2, (H, K))
            )
        info = np.maximum(info_p + info_o, 1e-300)
        share = info_p / info
        tau = 1.0 / np.sqrt(info)
        qr = q
        inl = np.broadcast_to(
            (w_p > 0.5) | (w_o > 0.5 if w_o is not None else False), (H, K)
        ).copy()
        inl[~inl.any(axis=1)] = True
        if kind == "revolute":  # angles about their circular mean, so an arc never wraps
            m = np.arctan2((inl * np.sin(q)).sum(1), (inl * np.cos(q)).sum(1))
            qr = np.angle(np.exp(1j * (q - m[:, None])))
        lo, hi = _range(qr, tau, inl, log_in_p, gammas[0], lo_p)
        ll_q = _log_range_density(qr, lo, hi, tau)
        # The latent joint value's density is part of a position inlier's: a frame beyond the
        # range (a detection thrown along a slide) is an outlier, not a longer slide.
        log_in_p = log_in_p + ll_q
    ll_p, r_p = _mixture(log_in_p, gammas[0], lo_p)
    if res_o is not None:
        ll_o, r_o = _mixture(
            _gauss((res_o**2).sum(-1), noise.orientation),
            gammas[1],
            float(np.log(ORIENTATION_OUTLIER_DENSITY)),
        )
    else:
        ll_o, r_o = np.zeros((H, K)), None
    return ll_p, ll_o, q, res_p, res_o, r_p, r_o, share


def _range(
    q: Array,
    tau: Array,
    located: NDArray[np.bool_],
    log_in: Array,
    gamma: float,
    log_out: float,
) -> tuple[Array, Array]:
    """The joint's range per hypothesis, (H, 1) each, by maximum likelihood over its ends.

    The ends are those of the inlier frames whose ``q`` is located about as well as most
    frames' (an outlier position leaves a frame's ``q`` to a poor orientation, which would
    stretch the range), each moved inwards past up to `RANGE_TRIM` of the outermost frames
    when that makes the frames likelier (`log_in`: each frame's position density without the
    range's, mixed with the outliers' at `gamma`, `log_out`): a detection thrown along a
    slide or an arc would otherwise stretch the range, thinning every frame's density, and
    a model that bends away from it would win on the range alone.
    """
    typical = _row_nanmedian(np.where(located, tau, np.nan))
    located = located & (tau <= 3.0 * typical)
    located[~located.any(axis=1)] = True
    ordered = np.sort(np.where(located, q, np.nan), axis=1)  # NaN last
    count = located.sum(axis=1)
    H = len(q)
    lo, hi = np.empty((H, 1)), np.empty((H, 1))
    for h in range(H):
        n = int(count[h])
        trim = np.arange(min(RANGE_TRIM, max((n - 2) // 10, 0)) + 1)
        # The extreme frames are blurred by their noise: the range's maximum-likelihood ends
        # lie about one located-q deviation beyond them (at the observed extremes, the end
        # frames would have half their mass outside; with two views, both).
        ends_lo = ordered[h, trim][:, None] - typical[h]
        ends_hi = ordered[h, n - 1 - trim][:, None] + typical[h]
        lo[h], hi[h] = ends_lo[0], ends_hi[0]
        if len(trim) == 1:
            continue
        frames = (q[h], tau[h], log_in[h], gamma, log_out)
        # One end, then the other (each end's frames hardly change the other's).
        lo[h] = ends_lo[_likeliest(*frames, ends_lo, np.broadcast_to(hi[h], ends_lo.shape))]
        hi[h] = ends_hi[_likeliest(*frames, np.broadcast_to(lo[h], ends_hi.shape), ends_hi)]
    return lo, hi


def _likeliest(
    q: Array, tau: Array, log_in: Array, gamma: float, log_out: float, lo: Array, hi: Array
) -> int:
    """Which of the candidate ranges (C, 1) makes one hypothesis's frames likeliest."""
    dens = log_in + _log_range_density(q, lo, hi, tau)
    return int(np.argmax(_mixture(dens, gamma, log_out)[0].sum(axis=1)))


def _refit_closed_form(
    kind: str, track: Track, w_p: Array, w_o: Array | None, prev: dict[str, Array]
) -> dict[str, Array]:
    """Weighted maximum-likelihood parameters of a rigid or prismatic model."""
    t, R = track.t, track.R
    wp = np.maximum(w_p, 1e-12)
    mean = (wp[:, None] * t).sum(0) / wp.sum()
    out: dict[str, Array] = {}
    if kind == "rigid":
        out["t0"] = mean[None]
    else:
        d = t - mean
        S = (wp[:, None, None] * d[:, :, None] * d[:, None, :]).sum(0)
        _, V = np.linalg.eigh(S)
        a = V[:, -1]
        if a @ prev["a"][0] < 0:
            a = -a
        out["a"], out["p"] = a[None], mean[None]
    if R is not None:
        out["R0"] = chordal_mean(R, w_o)[None]
    return out


def _perturb(params: dict[str, Array], delta: Array, orientation: bool) -> dict[str, Array]:
    """One hinge (H = 1) moved by each row of `delta` (M, 10 with orientations, 7 without):
    axis tilt (2, in its basis), centre across the axis (2), ``u`` (3), ``R0`` (3, right).
    Returns M hinges."""
    delta = np.atleast_2d(delta)
    a, c, u = params["a"][0], params["c"][0], params["u"][0]
    e1, e2 = basis(a)
    tilt = delta[:, :1] * e1 + delta[:, 1:2] * e2
    angle = np.linalg.norm(tilt, axis=1)
    direction = tilt / np.maximum(angle, 1e-300)[:, None]
    out = {
        "a": np.einsum("mij,j->mi", rot(direction, angle), a),
        "c": c + delta[:, 2:3] * e1 + delta[:, 3:4] * e2,
        "u": u + delta[:, 4:7],
    }
    if orientation:
        w = delta[:, 7:10]
        ang = np.linalg.norm(w, axis=1)
        out["R0"] = params["R0"][0] @ rot(w / np.maximum(ang, 1e-300)[:, None], ang)
    return out


def _whitened(
    track: Track,
    params: dict[str, Array],
    noise: Noise,
    w_p: Array,
    w_o: Array | None,
    temper: tuple[float, float],
) -> Array:
    """Residual vectors of (H) hinges, each channel over its sigma, times the square root of
    its responsibility and of its tempering weight: (H, K * 6) or (H, K * 3)."""
    a_p, a_o = _alphas(noise, w_p, w_o)
    _, res_p, res_o = _revolute_residuals(track, params, a_p, a_o)
    if noise.whiten is not None and res_o is not None and w_o is not None:
        # Correlated position and orientation noise (part 1's turn swings part 2's origin).
        r = np.concatenate([res_p, res_o], axis=-1)
        r = np.einsum("kij,hkj->hki", noise.whiten, r)
        weight = np.sqrt(np.minimum(w_p * temper[0], w_o * temper[1]))
        return (r * weight[None, :, None]).reshape(len(params["a"]), -1)
    parts = [res_p * np.sqrt(w_p * temper[0])[None, :, None] / noise.position]
    if res_o is not None and w_o is not None:
        parts.append(res_o * np.sqrt(w_o * temper[1])[None, :, None] / noise.orientation)
    return np.concatenate(parts, axis=-1).reshape(len(params["a"]), -1)


def _hinge_step(
    track: Track,
    params: dict[str, Array],
    noise: Noise,
    w_p: Array,
    w_o: Array | None,
    temper: tuple[float, float],
    iterations: int = 2,
) -> tuple[dict[str, Array], Array]:
    """Levenberg-Marquardt on the hinge (forward-difference Jacobian, every perturbation in
    one batched evaluation); returns the parameters and the Gauss-Newton normal matrix."""
    orient = track.R is not None
    n = 10 if orient else 7
    lam = 1e-3
    step = 1e-6
    r0 = _whitened(track, params, noise, w_p, w_o, temper)[0]
    cost = float(r0 @ r0)
    for _ in range(iterations):
        moved = _perturb(params, step * np.eye(n), orient)
        J = (_whitened(track, moved, noise, w_p, w_o, temper) - r0).T / step  # (M, n)
        JTJ, g = J.T @ J, J.T @ r0
        improved = False
        for _ in range(6):
            A = JTJ + lam * np.diag(np.diag(JTJ) + 1e-12)
            delta = -np.linalg.solve(A, g)
            cand = _perturb(params, delta, orient)
            rc = _whitened(track, cand, noise, w_p, w_o, temper)[0]
            cc = float(rc @ rc)
            if cc < cost:
                params, r0, cost, lam, improved = cand, rc, cc, max(lam / 10, 1e-9), True
                break
            lam *= 10
        if not improved or np.linalg.norm(delta) < 1e-10:
            break
    moved = _perturb(params, step * np.eye(n), orient)
    J = (_whitened(track, moved, noise, w_p, w_o, temper) - r0).T / step
    return params, J.T @ J


def _recentre(params: dict[str, Array], q: Array, w: Array) -> tuple[dict[str, Array], Array]:
    """Move the hinge's ``q = 0`` (a gauge) to the circular mean of the inliers' ``q``."""
    m = float(np.arctan2((w * np.sin(q)).sum(), (w * np.cos(q)).sum()))
    a = params["a"][0]
    Rm = rot(a, np.array(m))
    out = dict(params)
    out["u"] = (Rm @ params["u"][0])[None]
    if "R0" in params:
        out["R0"] = (Rm @ params["R0"][0])[None]
    return out, np.angle(np.exp(1j * (q - m)))


def effective_fraction(res: Array, w: Array) -> float:
    """The share of a channel's frames that count as independent observations: ``1 / tau``
    with ``tau`` the integrated autocorrelation time of the residuals, estimated by batch
    means (the variance of the means of consecutive batches of inlier frames, against that of
    one frame; Flegal & Jones 2010). A drifting error has its variance at low frequencies,
    where a turn's evidence lies, and batch means see it where a lag-1 correlation of a drift
    under white noise does not. 1 for fewer than `MIN_FRAMES_CORRELATION` inlier frames.
    """
    r = res[w > 0.5]
    n = len(r)
    if n < MIN_FRAMES_CORRELATION:
        return 1.0
    batches = int(np.clip(n // 15, 5, 20))
    size = n // batches
    r = r[: batches * size] - r[: batches * size].mean(axis=0)
    per_frame = float((r**2).sum(-1).mean())
    means = r.reshape(batches, size, -1).mean(axis=1)
    long_run = size * float((means**2).sum(-1).sum() / (batches - 1))
    tau = max(long_run / max(per_frame, 1e-300), 1.0)
    return 1.0 / tau


def _robust_scores(
    res: Array, sigma: Array | None, dims: float, log_out: float
) -> tuple[Array, Array]:
    """Mixture log-likelihood of (H) hypotheses' residuals (H, K, 3) at each one's robust
    noise scale (the median residual), or at the given `sigma`; and those scales."""
    norms = np.linalg.norm(res, axis=-1)
    if sigma is None:
        sigma = np.median(norms, axis=1) / MEDIAN_CHI[dims]
    sigma = np.maximum(
        sigma,
        MIN_POSITION_SIGMA
        if log_out != np.log(ORIENTATION_OUTLIER_DENSITY)
        else MIN_ORIENTATION_SIGMA,
    )
    return _mixture(_gauss(norms**2, sigma[:, None], dims), 0.1, log_out)[0].sum(1), sigma


#: Hypotheses kept from the positions' scores for scoring with the orientations too.
SHORTLIST = 8


def _consensus(
    kind: str, track: Track, hyps: dict[str, Array], noise: Noise
) -> tuple[dict[str, Array], Noise]:
    """The best hypothesis (sample consensus) and the noise scale it starts EM with.

    Every hypothesis is scored by its mixture likelihood at its own robust noise scale (or
    the given noise) from the positions; the best few again with the orientations.
    """
    H = len(next(iter(hyps.values())))
    positions = Track(track.t, None)
    ones = np.ones(len(track))
    _, res_p, _ = _residuals(kind, positions, hyps, ones / noise.position**2, None)
    dims_p = 3.0 if kind == "rigid" else 2.0
    lo_p = _position_outlier_log_density(track.t)
    fixed_p = np.full(H, noise.position) if noise.fixed else None
    score, sp = _robust_scores(res_p, fixed_p, dims_p, lo_p)
    so = np.full(H, noise.orientation)
    if track.R is not None:
        top = np.argsort(-score)[:SHORTLIST] if kind != "prismatic" else np.argsort(-score)[:1]
        short = _take(hyps, top)
        a_p = ones / sp[top].mean() ** 2
        _, _, res_o = _residuals(kind, track, short, a_p, ones / noise.orientation**2)
        assert res_o is not None
        fixed_o = np.full(len(top), noise.orientation) if noise.fixed else None
        s_o, so_top = _robust_scores(
            res_o, fixed_o, 3.0, float(np.log(ORIENTATION_OUTLIER_DENSITY))
        )
        best = int(top[int(np.argmax(score[top] + s_o))])
        so[top] = so_top
    else:
        best = int(np.argmax(score))
    return _take(hyps, best), Noise(float(sp[best]), float(so[best]), noise.fixed, noise.whiten)


def _outlier_fraction(w: Array) -> float:
    """MAP outlier fraction under the Beta(1, OUTLIER_PRIOR) prior, from responsibilities."""
    g = (1.0 - w).sum() / (len(w) + OUTLIER_PRIOR - 1.0)
    return float(np.clip(g, MIN_OUTLIERS, MAX_OUTLIERS))


def fit_model(
    kind: str,
    track: Track,
    noise: Noise,
    rng: np.random.Generator,
    temper: tuple[float, float] = (1.0, 1.0),
    start: ModelFit | None = None,
) -> ModelFit | None:
    """Fit `kind` to `track` by MLESAC and EM (module doc); None if the track cannot show it
    (a hinge from positions needs 3 frames, with orientations 2 that differ).

    `temper` weighs each channel's frames in the fit; `start`, a fit of the positions alone,
    replaces the sample-consensus start (its turn carried to the orientations).
    """
    K = len(track)
    orient = track.R is not None
    w_p = np.ones(K)
    w_o = np.ones(K) if orient else None
    if start is not None:
        params = {k: v.copy() for k, v in start.params.items()}
        fit_noise = Noise(start.noise.position, noise.orientation, noise.fixed, noise.whiten)
        w_p = start.w_p.copy()
        if orient:
            assert track.R is not None
            if kind == "revolute":
                turns = rot(np.broadcast_to(params["a"][0], (K, 3)), start.q)
            else:
                turns = np.broadcast_to(np.eye(3), (K, 3, 3))
            local = np.swapaxes(turns, 1, 2) @ track.R
            params["R0"] = chordal_mean(local)[None]
            if not noise.fixed:
                res = rotvec(params["R0"][0].T[None] @ local)
                med = float(np.median(np.linalg.norm(res, axis=1)))
                fit_noise.orientation = max(med / MEDIAN_CHI[3.0], MIN_ORIENTATION_SIGMA)
    else:
        hyps = _hypotheses(kind, track, rng)
        if not hyps:
            return None
        params, fit_noise = _consensus(kind, track, hyps, noise)
    first = replace(fit_noise)  # the start's noise: the second start's EM begins from it
    fit = _em(kind, track, params, fit_noise, w_p, w_o, temper)
    if kind == "revolute" and start is None and not orient and K >= MIN_FRAMES_CORRELATION:
        # A shallow arc's three-point circles are mostly noise, and EM from the best of them
        # can stop at a circle well short of the best one; the positions' parabola starts a
        # second fit near it, and the likelier of the two is kept.
        arc = _arc_start(track.t, fit.w_p)
        if arc is not None:
            other = _em(kind, track, arc, first, np.ones(K), None, temper)
            if other.frame_ll_p.sum() > fit.frame_ll_p.sum():
                fit = other
    return fit


def _em(
    kind: str,
    track: Track,
    params: dict[str, Array],
    fit_noise: Noise,
    w_p: Array,
    w_o: Array | None,
    temper: tuple[float, float],
) -> ModelFit:
    """`EM_ROUNDS` rounds of expectation-maximisation from `params` (module doc)."""
    K = len(track)
    gam = (0.05, 0.05)
    for _ in range(EM_ROUNDS):
        ll_p, ll_o, q, res_p, res_o, r_p, r_o, share = _score(
            kind, track, params, fit_noise, gam, w_p, w_o
        )
        w_p, w_o = r_p[0], (r_o[0] if r_o is not None else None)
        # M-step: noise (weighted, with the prior), outlier fractions, parameters.
        if not fit_noise.fixed:
            dims_p = {"rigid": 3.0, "prismatic": 2.0}.get(kind)
            m_p = np.full(K, dims_p) if dims_p is not None else 3.0 - share[0]
            s2 = (
                PRIOR_WEIGHT * PRIOR_POSITION_SIGMA**2 + (w_p * (res_p[0] ** 2).sum(-1)).sum()
            ) / (PRIOR_WEIGHT + (w_p * m_p).sum())
            fit_noise.position = max(float(np.sqrt(s2)), MIN_POSITION_SIGMA)
            if res_o is not None and w_o is not None:
                m_o = 2.0 + share[0] if kind == "revolute" else np.full(K, 3.0)
                s2 = (
                    PRIOR_WEIGHT * PRIOR_ORIENTATION_SIGMA**2
                    + (w_o * (res_o[0] ** 2).sum(-1)).sum()
                ) / (PRIOR_WEIGHT + (w_o * m_o).sum())
                fit_noise.orientation = max(float(np.sqrt(s2)), MIN_ORIENTATION_SIGMA)
        gam = (_outlier_fraction(w_p), _outlier_fraction(w_o) if w_o is not None else 0.05)
        if kind == "revolute":
            params = _hinge_step(track, params, fit_noise, w_p, w_o, temper, iterations=1)[0]
        else:
            params = _refit_closed_form(kind, track, w_p, w_o, params)
    ll_p, ll_o, q, res_p, res_o, r_p, r_o, share = _score(
        kind, track, params, fit_noise, gam, w_p, w_o
    )
    w_p, w_o = r_p[0], (r_o[0] if r_o is not None else None)
    q0 = q[0]
    if kind == "revolute":
        params, q0 = _recentre(params, q0, w_p)
    return ModelFit(
        kind,
        params,
        q0,
        res_p[0],
        None if res_o is None else res_o[0],
        w_p,
        w_o,
        fit_noise,
        gam[0],
        gam[1],
        ll_p[0],
        ll_o[0],
    )


def _arc_start(t: Array, w: Array) -> dict[str, Array] | None:
    """A hinge through the circle of curvature, at the positions' centre, of the parabola
    fitted to the positions (weights `w`) along their main direction: ``(d . e_i) = a_i x^2
    + b_i x + c_i`` for the two directions across it, ``x`` along it. None if the parabola
    is straight to rounding (no finite circle)."""
    w = np.maximum(w, 0.0)
    if w.sum() <= 0.0:
        return None
    m = (w[:, None] * t).sum(0) / w.sum()
    d = t - m
    _, V = np.linalg.eigh((w[:, None, None] * d[:, :, None] * d[:, None, :]).sum(0))
    along, across = V[:, 2], V[:, :2]
    x = d @ along
    sw = np.sqrt(w)[:, None]
    design = np.c_[x**2, x, np.ones_like(x)] * sw
    coef = np.linalg.lstsq(design, (d @ across) * sw, rcond=None)[0]  # (3, 2)
    point = m + across @ coef[2]
    tangent = along + across @ coef[1]
    speed = float(np.linalg.norm(tangent))
    tangent = tangent / speed
    second = across @ (2.0 * coef[0])
    bend = (second - (second @ tangent) * tangent) / speed**2  # the curvature vector
    k = float(np.linalg.norm(bend))
    if not np.isfinite(k) or k < 1e-12:
        return None
    normal = bend / k
    centre = point + normal / k
    axis = cross(tangent, normal)
    return {"a": axis[None], "c": centre[None], "u": (point - centre)[None]}


def position_fraction(fits: list[ModelFit]) -> float:
    """:func:`effective_fraction` of the position residuals, the largest over the models
    (the model that explains the path leaves them white)."""
    return max(effective_fraction(f.res_p, f.w_p) for f in fits)


def own_fractions(fit: ModelFit) -> tuple[float, float]:
    """:func:`effective_fraction` of a model's own residuals, per channel (for its
    parameters' uncertainty)."""
    fo = 1.0
    if fit.res_o is not None and fit.w_o is not None:
        fo = effective_fraction(fit.res_o, fit.w_o)
    return effective_fraction(fit.res_p, fit.w_p), fo


def log_likelihood(fit: ModelFit, temper: tuple[float, float]) -> float:
    """The model's log-likelihood with each channel's frames counted by `temper` (the share
    of them that are independent, :func:`effective_fraction`)."""
    return float(temper[0] * fit.frame_ll_p.sum() + temper[1] * fit.frame_ll_o.sum())


def orientations_given_positions(
    fit: ModelFit, R: Array, noise: Noise
) -> tuple[Array, Array, Array, Noise, float, Array]:
    """The orientations scored under a model the positions alone fixed (dense tracks).

    The model's turn at each frame is the positions' (``Rot(a, q_k)`` of their circle for a
    hinge; none for a slide or a rigid pair): the orientations only add part 2's orientation
    at ``q = 0`` and their noise, fitted by EM as in :func:`fit_model`. So a drifting
    orientation cannot bend the hinge to read itself as a turn: it can only agree, or not,
    with the turn the positions show (the factorisation ``p(t, R) = p(t) p(R | t)``).

    Returns per-frame log-likelihood, residuals and responsibilities, the noise (with the
    orientation's), the outlier fraction, and ``R0``.
    """
    K = len(R)
    if fit.kind == "revolute":
        turns = rot(np.broadcast_to(fit.params["a"][0], (K, 3)), fit.q)
    else:
        turns = np.broadcast_to(np.eye(3), (K, 3, 3))
    local = np.swapaxes(turns, 1, 2) @ R  # each frame's orientation at q = 0
    w = np.ones(K)
    R0 = chordal_mean(local)
    res = rotvec(R0.T[None] @ local)
    sigma = noise.orientation
    if not noise.fixed:
        sigma = max(
            float(np.median(np.linalg.norm(res, axis=1))) / MEDIAN_CHI[3.0], MIN_ORIENTATION_SIGMA
        )
    gamma = 0.05
    log_out = float(np.log(ORIENTATION_OUTLIER_DENSITY))
    for _ in range(EM_ROUNDS):
        ll, w = _mixture(_gauss((res**2).sum(-1), sigma), gamma, log_out)
        if not noise.fixed:
            s2 = (PRIOR_WEIGHT * PRIOR_ORIENTATION_SIGMA**2 + (w * (res**2).sum(-1)).sum()) / (
                PRIOR_WEIGHT + 3.0 * w.sum()
            )
            sigma = max(float(np.sqrt(s2)), MIN_ORIENTATION_SIGMA)
        gamma = _outlier_fraction(w)
        R0 = chordal_mean(local, w)
        res = rotvec(R0.T[None] @ local)
    ll, w = _mixture(_gauss((res**2).sum(-1), sigma), gamma, log_out)
    return (
        ll,
        res,
        w,
        Noise(noise.position if not fit.noise else fit.noise.position, sigma, noise.fixed),
        gamma,
        R0,
    )


#: Ratios of the drift's per-frame variance to the white noise's over which the drift model's
#: likelihood is maximised (`drift_log_likelihood`): none, then 1e-5 to 10.
DRIFT_RATIOS = np.r_[0.0, np.logspace(-5.0, 1.0, 25)]


def drift_log_likelihood(res: Array, w: Array, gamma: float) -> float:
    """The log-likelihood of orientation residuals (K, 3) under a drifting error: a random
    walk (the tracker's slowly wandering bias) plus white noise, both isotropic, each frame an
    inlier or an outlier by its responsibility `w` (> 0.5: inlier), outliers at the rate
    `gamma` uniform over SO(3).

    The local-level model (Harvey 1989, "Forecasting, structural time series models and the
    Kalman filter", ch. 2): ``x_k = x_(k-1) + eta_k``, ``y_k = x_k + eps_k``, its likelihood
    by the Kalman filter's innovations (an outlier frame is a missing observation; the walk
    goes on through it), maximised over the walk-to-white variance ratio (`DRIFT_RATIOS`)
    with the scale in closed form. The level's prior is diffuse: the first inlier frame sets
    it and is not scored (for every model alike). A turn the model does not explain is drift
    here as far as a walk explains it, so a chance agreement of a drift with a turn is
    hardly evidence.
    """
    inlier = np.flatnonzero(w > 0.5)
    mixture = len(inlier) * float(np.log1p(-gamma)) + (len(w) - len(inlier)) * float(
        np.log(gamma) + np.log(ORIENTATION_OUTLIER_DENSITY)
    )
    if len(inlier) < 2:
        return mixture
    y = res[inlier]
    gaps = np.diff(inlier).astype(float)
    r = DRIFT_RATIOS
    # A diffuse prior on the level: after the first frame, that frame with its white noise.
    level = np.broadcast_to(y[0], (len(r), 3)).copy()
    P = np.ones(len(r))  # the level's variance, in units of the white noise's
    weighted = np.zeros(len(r))
    log_s = np.zeros(len(r))
    for k in range(1, len(y)):
        S = P + r * gaps[k - 1] + 1.0
        nu = y[k] - level
        weighted += (nu**2).sum(-1) / S
        log_s += np.log(S)
        gain = (S - 1.0) / S
        level += gain[:, None] * nu
        P = gain  # (1 - gain) * (S - 1) = (S - 1) / S
    n = 3.0 * (len(y) - 1)
    white = np.maximum(weighted / n, MIN_ORIENTATION_SIGMA**2)
    ll = -0.5 * (n * np.log(2.0 * np.pi * white) + 3.0 * log_s + weighted / white)
    return float(ll.max()) + mixture
