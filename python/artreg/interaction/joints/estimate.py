"""The joint between two parts from a relative track: fit every model, choose by BIC.

With ``rel_k = part1_T_part2`` at frame k (or part 2's positions alone), the rigid, prismatic
and revolute models of :mod:`~artreg.interaction.joints.models` are each fitted by robust
maximum likelihood, and the joint type is the model of least Bayesian information criterion,
``BIC = -2 log L + k log K`` (Schwarz 1978; the selection of Sturm et al. 2011), with ``k`` the
model's free parameters (:data:`~artreg.interaction.joints.models.PARAMETERS`: its geometry and
the two ends of its range) and K the frames. Every model's score is reported, so a user can see
how sure the choice is (:attr:`JointEstimate.probabilities`).

Beyond the paper (Sec. 3.4 only names the joint type by thresholds on the motion).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import se3
from artreg.interaction.joints import models
from artreg.interaction.joints.models import ModelFit, Noise, Track

__all__ = ["JOINT_TYPES", "JointEstimate", "ModelScore", "estimate_joint"]

JointType = Literal["rigid", "revolute", "prismatic"]
JOINT_TYPES: tuple[str, ...] = ("rigid", "revolute", "prismatic")

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ModelScore:
    """How well one model explains a track.

    Attributes
    ----------
    log_likelihood : float
        Maximised log-likelihood (each channel's frames counted by its effective number,
        :mod:`~artreg.interaction.joints.models`).
    bic : float
        ``-2 log_likelihood + parameters * log(frames)``; the least is chosen.
    parameters : int
        Free parameters counted by the BIC.
    position_sigma : float
        Estimated (or given) one-sigma position noise per coordinate, metres.
    orientation_sigma : float or None
        The same for orientation, radians (None for positions only).
    inliers : float
        Fraction of frames whose position is an inlier of the model.
    """

    log_likelihood: float
    bic: float
    parameters: int
    position_sigma: float
    orientation_sigma: float | None
    inliers: float


@dataclass(frozen=True)
class JointEstimate:
    """A joint between part 1 (parent) and part 2 (child), in part 1's frame.

    Attributes
    ----------
    type : {"rigid", "revolute", "prismatic"}
    axis : (3,) float64
        Unit joint axis in part 1's frame (zeros for rigid). Its sign makes the observed
        motion mostly positive.
    pivot : (3,) float64
        Revolute: the point of the axis level with part 2's origin (the centre of the circle
        that origin runs on, where the data fix the axis best); prismatic and rigid: part 2's
        origin at the first frame, on the fitted model. The URDF joint frame goes here.
    range : (float, float)
        Observed (lowest, highest) joint value of the inlier frames relative to the first
        frame: radians about `axis` (revolute) or metres along it (prismatic); (0, 0) rigid.
    axis_covariance : (3, 3) float64
        Covariance of `axis` (rank 2, tangent to the unit sphere); NaN when neither the data
        (too few frames) nor a given noise fix it.
    pivot_covariance : (3, 3) float64
        Covariance of `pivot` (revolute; rank 2, across the axis), zeros otherwise.
    max_rotation, max_translation : float
        Largest relative rotation (rad) and displacement of part 2's origin (m) from the first
        frame, as tracked.
    frames : int
        Number of frames given.
    scores : dict of str to ModelScore
        Every model fitted (all three when the type was chosen; the one asked for otherwise).
    reference : (4, 4) float64
        Part 2's pose in part 1's frame at the first frame, on the fitted model (identity
        rotation for positions only): the URDF's child placement.
    inliers : (K,) bool
        Frames the chosen model explains (position and, if given, orientation inliers).
    positions_only : bool
        Fitted from positions alone.
    """

    type: JointType
    axis: Array
    pivot: Array
    range: tuple[float, float]
    axis_covariance: Array
    pivot_covariance: Array
    max_rotation: float
    max_translation: float
    frames: int
    scores: dict[str, ModelScore] = field(default_factory=dict)
    reference: Array = field(default_factory=lambda: np.eye(4))
    inliers: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    positions_only: bool = False

    @property
    def axis_std_deg(self) -> float:
        """One-sigma angular uncertainty of the axis, degrees (root of the covariance trace)."""
        return float(np.degrees(np.sqrt(max(np.trace(self.axis_covariance), 0.0))))

    @property
    def pivot_std(self) -> float:
        """One-sigma positional uncertainty of the pivot, metres."""
        return float(np.sqrt(max(np.trace(self.pivot_covariance), 0.0)))

    @property
    def probabilities(self) -> dict[str, float]:
        """Each model's posterior probability under equal priors, ``exp(-BIC / 2)``
        normalised (the BIC's approximation of the evidence)."""
        if not self.scores:
            return {}
        b = np.array([s.bic for s in self.scores.values()])
        p = np.exp(-0.5 * (b - b.min()))
        return {k: float(v) for k, v in zip(self.scores, p / p.sum(), strict=True)}

    def in_world(self, world_T_part1: ArrayLike) -> tuple[Array, Array]:
        """The axis line in the world frame at a pose of part 1: ``(point, direction)``."""
        T = np.asarray(world_T_part1, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f"world_T_part1 must have shape (4, 4), got {T.shape}")
        return T[:3, :3] @ self.pivot + T[:3, 3], T[:3, :3] @ self.axis

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary: type, axis, pivot, range, uncertainties, per-model scores."""
        return {
            "type": self.type,
            "axis": self.axis.tolist(),
            "pivot": self.pivot.tolist(),
            "range": list(self.range),
            "axis_std_deg": _finite(self.axis_std_deg),
            "pivot_std_m": _finite(self.pivot_std),
            "axis_covariance": np.where(
                np.isfinite(self.axis_covariance), self.axis_covariance, 0
            ).tolist(),
            "pivot_covariance": self.pivot_covariance.tolist(),
            "frames": self.frames,
            "inliers": int(self.inliers.sum()),
            "positions_only": self.positions_only,
            "probabilities": self.probabilities,
            "scores": {
                k: {
                    "log_likelihood": s.log_likelihood,
                    "bic": s.bic,
                    "parameters": s.parameters,
                    "position_sigma_m": s.position_sigma,
                    "orientation_sigma_deg": None
                    if s.orientation_sigma is None
                    else float(np.degrees(s.orientation_sigma)),
                    "inliers": s.inliers,
                }
                for k, s in self.scores.items()
            },
        }


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _track(value: ArrayLike, name: str) -> Track:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 3 and a.shape[1:] == (4, 4):
        t, R = a[:, :3, 3], a[:, :3, :3]
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")
        err = np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max() if len(a) else 0.0
        if err > 1e-5:
            raise ValueError(
                f"{name} must hold rigid transforms (rotation blocks off by {err:.2g})"
            )
        return Track(t.copy(), R.copy())
    if a.ndim == 2 and a.shape[1] == 3:
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")
        return Track(a.copy(), None)
    raise ValueError(
        f"{name} must have shape (K, 4, 4) (poses) or (K, 3) (positions), got {a.shape}"
    )


def relative_noise(noise: ArrayLike, part1_T_part2: Array | None = None) -> tuple[float, float]:
    """The relative track's one-sigma noise (position m, orientation rad, per coordinate).

    `noise` is either two numbers, that noise itself, or six, each part's pose noise (m, m, m,
    rad, rad, rad; tangent order (v, w), right perturbation), carried to the relative pose
    ``rel_k = T1^-1 T2`` as ``noise + Ad(rel_k^-1) noise Ad(rel_k^-1)^T`` (part 1's turn
    moves part 2's origin by the lever between them) and averaged over the frames and axes.
    """
    sp, so, _ = _relative_noise(noise, part1_T_part2)
    return sp, so


def _relative_noise(
    noise: ArrayLike, part1_T_part2: Array | None
) -> tuple[float, float, Array | None]:
    """:func:`relative_noise`, and for six numbers and poses the per-frame whitening of the
    residuals (``models.Noise.whiten``)."""
    n = np.asarray(noise, dtype=np.float64)
    if n.shape == (2,) and np.all(np.isfinite(n)) and np.all(n > 0):
        return float(n[0]), float(n[1]), None
    if n.shape != (6,) or not np.all(np.isfinite(n)) or np.any(n < 0):
        raise ValueError(
            f"noise must be 2 positive numbers (position, orientation) or 6 non-negative "
            f"numbers (a part's pose noise), got {noise!r}"
        )
    N = np.diag(n**2)
    rel = np.eye(4)[None] if part1_T_part2 is None else part1_T_part2
    ad = se3.adjoint(se3.inverse(rel))
    cov = N + np.einsum("kij,jl,kml->kim", ad, N, ad)
    sp = float(np.sqrt(np.trace(cov[:, :3, :3], axis1=1, axis2=2).mean() / 3))
    so = float(np.sqrt(np.trace(cov[:, 3:, 3:], axis1=1, axis2=2).mean() / 3))
    sp, so = max(sp, models.MIN_POSITION_SIGMA), max(so, models.MIN_ORIENTATION_SIGMA)
    whiten = None
    if part1_T_part2 is not None:
        # Residuals: the position in part 1's frame (R_k v), the orientation as is (w).
        B = np.zeros((len(rel), 6, 6))
        B[:, :3, :3] = rel[:, :3, :3]
        B[:, 3:, 3:] = np.eye(3)
        C = B @ cov @ np.swapaxes(B, 1, 2)
        floor = np.diag(
            np.r_[
                np.full(3, models.MIN_POSITION_SIGMA**2),
                np.full(3, models.MIN_ORIENTATION_SIGMA**2),
            ]
        )
        L = np.linalg.cholesky(C + floor)
        whiten = np.linalg.inv(L)
    return sp, so, whiten


def estimate_joint(
    track: ArrayLike,
    kind: str | None = None,
    noise: ArrayLike | None = None,
    *,
    seed: int = 0,
) -> JointEstimate:
    """Choose and estimate the joint from part 2's poses (or positions) in part 1's frame.

    Parameters
    ----------
    track : (K, 4, 4) or (K, 3) array_like
        Part 2 in part 1's frame over K >= 2 frames: poses (e.g. :func:`relative_poses` of
        two tracks), or part 2's positions alone (a tracked handle, a marker). The first
        frame is the reference configuration. Frames in time order (the noise's correlation
        is estimated from neighbours).
    kind : {"rigid", "revolute", "prismatic"}, optional
        Fit this joint type instead of choosing one (e.g. the type an exploration decided).
    noise : (2,) or (6,) array_like, optional
        Known noise, instead of estimating it from the data: the relative track's one-sigma
        noise per coordinate (position m, orientation rad), or each part's pose noise (six
        numbers, :func:`relative_noise`). With two or three frames and no noise given, the
        noise is a prior's (2 mm, 2 degrees) and the uncertainties are NaN (unknown).
    seed : int
        Seeds the sample-consensus start (the result is deterministic for a given seed).

    Returns
    -------
    JointEstimate

    Raises
    ------
    ValueError
        If `track` is not a finite (K, 4, 4) stack of rigid transforms or a (K, 3) array of
        positions with K >= 2, `kind` is not a joint type, or `noise` is not 2 positive or 6
        non-negative numbers.
    """
    data = _track(track, "track")
    K = len(data)
    if K < 2:
        raise ValueError(f"track needs at least 2 frames, got {K}")
    if kind is not None and kind not in JOINT_TYPES:
        raise ValueError(f"kind must be one of {JOINT_TYPES} or None, got {kind!r}")
    full = data.R is not None
    if noise is not None:
        rel = None
        if full:
            rel = np.tile(np.eye(4), (K, 1, 1))
            rel[:, :3, :3], rel[:, :3, 3] = data.R, data.t
        sp, so, whiten = _relative_noise(noise, rel)
        given = Noise(sp, so, fixed=True, whiten=whiten)
    else:
        given = Noise(models.PRIOR_POSITION_SIGMA, models.PRIOR_ORIENTATION_SIGMA)
    rng = np.random.default_rng(seed)
    kinds = JOINT_TYPES if kind is None else (kind,)
    dense = full and K >= models.MIN_FRAMES_CORRELATION
    # Dense tracks are scored positions first: each model fitted to the positions, the
    # orientations then scored under it (models.orientations_given_positions). Views at rest
    # (a few frames) are fitted to both at once: there the orientations carry the turn.
    source = Track(data.t, None) if dense else data
    fits: dict[str, ModelFit] = {}
    for k in kinds:
        fit = models.fit_model(k, source, replace(given), rng)
        if fit is not None:
            fits[k] = fit
    if not fits:  # a hinge asked of a track that cannot show one: the rigid fit
        fits["rigid"] = models.fit_model("rigid", source, replace(given), rng)  # type: ignore[assignment]
    temper = (models.position_fraction(list(fits.values())), 1.0)
    lls = {k: models.log_likelihood(fit, temper) for k, fit in fits.items()}
    orient_sigma = {k: f.noise.orientation for k, f in fits.items()}
    if dense:
        # The orientations under each model, the positions' turn imposed: estimated noise is
        # scored as a drift (a random walk plus white noise, models.drift_log_likelihood),
        # which a tracker's orientation error is; so a drift agreeing by chance with a turn
        # the positions hardly fix is little evidence of it. Given noise is white at the
        # given sigma, its frames counted by their effective number
        # (models.effective_fraction) under the model that leaves them least correlated
        # (the same count for every model, so the scores compare).
        assert data.R is not None
        given_o = {
            k: models.orientations_given_positions(f, data.R, given) for k, f in fits.items()
        }
        if given.fixed:
            weight = max(models.effective_fraction(g[1], g[2]) for g in given_o.values())
            for k, g in given_o.items():
                lls[k] += weight * float(g[0].sum())
        else:
            for k, g in given_o.items():
                lls[k] += models.drift_log_likelihood(g[1], g[2], g[4])
        for k, g in given_o.items():
            orient_sigma[k] = g[3].orientation
    scores = {}
    for k, fit in fits.items():
        n_par = models.PARAMETERS[(k, full)]
        scores[k] = ModelScore(
            lls[k],
            -2.0 * lls[k] + n_par * np.log(K),
            n_par,
            fit.noise.position,
            orient_sigma[k] if full else None,
            float((fit.w_p > 0.5).mean()),
        )
    chosen = min(scores, key=lambda k: scores[k].bic) if kind is None else next(iter(fits))
    final = fits[chosen]
    if dense:
        # The chosen model's parameters from positions and orientations together, the
        # orientations counted by their own residuals' correlation (a drift, fewer frames).
        assert data.R is not None
        _, res_o, w_o, _, _, _ = models.orientations_given_positions(final, data.R, given)
        weight = models.effective_fraction(res_o, w_o)
        refit = models.fit_model(
            chosen,
            data,
            replace(given),
            rng,
            (1.0, weight),
            start=final,
        )
        final = refit if refit is not None else final
    own = models.own_fractions(final)
    return _estimate(final, data, scores, own, given.fixed)


def _estimate(
    fit: ModelFit,
    data: Track,
    scores: dict[str, ModelScore],
    temper: tuple[float, float],
    fixed: bool,
) -> JointEstimate:
    K = len(data)
    full = data.R is not None
    t, R = data.t, data.R
    max_trans = float(np.linalg.norm(t - t[0], axis=1).max())
    max_rot = 0.0
    if R is not None:
        max_rot = float(np.linalg.norm(models.rotvec(np.swapaxes(R[:1], 1, 2) @ R), axis=1).max())
    inl = fit.w_p > 0.5
    if fit.w_o is not None:
        inl &= fit.w_o > 0.5
    if not inl.any():
        inl = fit.w_p > 0.5
    nan33, zeros33 = np.full((3, 3), np.nan), np.zeros((3, 3))
    # With the noise estimated, the data must leave residual dimensions to estimate it from.
    dims = (
        K * (6 if full else 3)
        - models.PARAMETERS[(fit.kind, full)]
        - (K if fit.kind != "rigid" else 0)
    )
    known = fixed or dims >= 3
    P = fit.params
    ref = np.eye(4)
    if fit.kind == "rigid":
        ref[:3, 3] = P["t0"][0]
        if full:
            ref[:3, :3] = P["R0"][0]
        return JointEstimate(
            "rigid",
            np.zeros(3),
            ref[:3, 3].copy(),
            (0.0, 0.0),
            zeros33,
            zeros33,
            max_rot,
            max_trans,
            K,
            scores,
            ref,
            inl,
            not full,
        )
    q = fit.q.copy()
    a = P["a"][0].copy()
    if (q[inl] - q[0]).sum() < 0:  # sign: the observed motion mostly positive
        a, q = -a, -q
    values = q[inl] - q[0]
    rng_ = (float(min(values.min(), 0.0)), float(max(values.max(), 0.0)))
    if fit.kind == "prismatic":
        p0 = P["p"][0] + fit.q[0] * P["a"][0]  # the first frame's point of the line
        ref[:3, 3] = p0
        if full:
            ref[:3, :3] = P["R0"][0]
        spread = (fit.w_p * (fit.q - (fit.w_p * fit.q).sum() / fit.w_p.sum()) ** 2).sum()
        var = fit.noise.position**2 / max(temper[0] * spread, 1e-300)
        axis_cov = var * (np.eye(3) - np.outer(a, a)) if known else nan33
        return JointEstimate(
            "prismatic",
            a,
            p0,
            rng_,
            axis_cov,
            zeros33,
            max_rot,
            max_trans,
            K,
            scores,
            ref,
            inl,
            not full,
        )
    # revolute: the centre of part 2's origin's circle, and the fitted pose at the first frame
    c = P["c"][0]
    pivot = c + (P["u"][0] @ P["a"][0]) * P["a"][0]
    a0 = P["a"][0]
    Rq = models.rot(a0, np.array(fit.q[0]))
    ref[:3, 3] = c + Rq @ P["u"][0]
    if full:
        ref[:3, :3] = Rq @ P["R0"][0]
    axis_cov = pivot_cov = nan33
    if known:
        # The Gauss-Newton normal matrix with each channel's frames counted as in the score.
        _, hessian = models._hinge_step(data, P, fit.noise, fit.w_p, fit.w_o, temper, 0)
        cov = np.linalg.pinv(hessian, rcond=1e-10)
        n = len(cov)
        step = 1e-6

        def line(params: dict[str, Array]) -> Array:
            aa, cc = params["a"][0], params["c"][0]
            centre = cc + (params["u"][0] @ aa) * aa
            return np.r_[aa * np.sign(aa @ a), centre]

        base = line(P)
        moved = models._perturb(P, step * np.eye(n), full)
        G = np.stack([(line(models._take(moved, i)) - base) / step for i in range(n)], axis=1)
        C = G @ cov @ G.T
        across = np.eye(3) - np.outer(a, a)
        axis_cov = 0.5 * (C[:3, :3] + C[:3, :3].T)
        pivot_cov = across @ (0.5 * (C[3:, 3:] + C[3:, 3:].T)) @ across
    return JointEstimate(
        "revolute",
        a,
        pivot,
        rng_,
        axis_cov,
        pivot_cov,
        max_rot,
        max_trans,
        K,
        scores,
        ref,
        inl,
        not full,
    )
