"""Joint estimation from tracked relative motion: type, axis, pivot, range, URDF.

Beyond the paper (Sec. 3.4 only names the joint type): from the poses of part 2 in part 1's
frame over a sequence of frames, tell rigid / revolute / prismatic apart and estimate the
joint itself. With ``rel_k = part1_T_part2`` at frame k, the motion of part 2 seen from
part 1 is ``D_k = rel_k rel_0^-1`` (a transform of part 1's frame):

* rigid: ``D_k = I``;
* revolute about the unit axis ``a`` through the point ``c``: ``D_k = (R_k, (I - R_k) c)``
  with ``R_k = Exp(theta_k a)``;
* prismatic along ``a``: ``D_k = (I, s_k a)``.

The revolute axis is the principal direction of the rotation vectors ``theta_k a_k`` and the
pivot the least-squares solution of the stacked ``(I - R_k) c = t_k`` (screw-axis fitting with
zero pitch); the prismatic axis is the principal direction of the translations. Uncertainties
come from the residuals of those fits (a jackknife over the frames; the tracker's covariance is
overconfident by design, docs/architecture.md) and, given a per-part pose noise, from propagating
that noise through the fit to first order; the larger of the two is reported, as covariances
in part 1's frame. The propagation also covers what residuals cannot see: a fit with no
redundancy (two frames, or one slid frame) and a hinge seen over so small an arc that its
pivot rests on a few degrees of tracked turn. Views that a track gone wrong puts off the
hinge are found by a robust selection (:func:`hinge_inliers`), to be left out of the fit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import se3

__all__ = [
    "JOINT_TYPES",
    "JointEstimate",
    "JointThresholds",
    "axis_angle_error",
    "estimate_joint",
    "hinge_inliers",
    "line_distance",
    "point_line_distance",
    "relative_poses",
    "resolve_hinge_ambiguities",
    "to_urdf",
]

JointType = Literal["rigid", "revolute", "prismatic"]
JOINT_TYPES: tuple[str, ...] = ("rigid", "revolute", "prismatic")

Array = NDArray[np.float64]


@dataclass(frozen=True)
class JointThresholds:
    """When relative motion counts as a joint moving.

    Attributes
    ----------
    min_rotation : float
        Radians: part 2 turning less than this relative to part 1 (over the whole sequence)
        is not a revolute joint. The default, 5 degrees, is well above the tracker's
        orientation noise and well below the ~30+ degrees a 10 cm push turns a hinged part.
    min_translation : float
        Metres: part 2's origin moving less than this relative to part 1 (with no rotation)
        is rigid. The default, 1.5 cm, is a third of the 5 cm hold-pull.
    """

    min_rotation: float = float(np.radians(5.0))
    min_translation: float = 0.015

    def __post_init__(self) -> None:
        for name in ("min_rotation", "min_translation"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")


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
        Revolute: the point of the axis nearest part 1's origin; prismatic and rigid: part 2's
        origin at the first frame (where the URDF joint frame goes).
    range : (float, float)
        Observed (lowest, highest) joint value relative to the first frame: radians about
        `axis` (revolute) or metres along it (prismatic); (0, 0) for rigid.
    axis_covariance : (3, 3) float64
        Covariance of `axis` (rank 2, tangent to the unit sphere), from the fit's residuals.
    pivot_covariance : (3, 3) float64
        Covariance of `pivot` (revolute; rank 2, across the axis), zeros otherwise.
    max_rotation, max_translation : float
        Largest relative rotation (rad) and relative displacement of part 2's origin (m) seen.
    frames : int
        Number of poses used.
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

    @property
    def axis_std_deg(self) -> float:
        """One-sigma angular uncertainty of the axis, degrees (root of the covariance trace)."""
        return float(np.degrees(np.sqrt(max(np.trace(self.axis_covariance), 0.0))))

    @property
    def pivot_std(self) -> float:
        """One-sigma positional uncertainty of the pivot, metres."""
        return float(np.sqrt(max(np.trace(self.pivot_covariance), 0.0)))

    def in_world(self, world_T_part1: ArrayLike) -> tuple[Array, Array]:
        """The axis line in the world frame at a pose of part 1: ``(point, direction)``."""
        T = np.asarray(world_T_part1, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f"world_T_part1 must have shape (4, 4), got {T.shape}")
        return T[:3, :3] @ self.pivot + T[:3, 3], T[:3, :3] @ self.axis


def _poses(value: ArrayLike, name: str) -> Array:
    T = np.asarray(value, dtype=np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"{name} must have shape (K, 4, 4), got {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ValueError(f"{name} must be finite")
    return T


def relative_poses(world_T_part1: ArrayLike, world_T_part2: ArrayLike) -> Array:
    """``part1_T_part2`` at every frame, (K, 4, 4), from two tracked pose sequences."""
    A = _poses(world_T_part1, "world_T_part1")
    B = _poses(world_T_part2, "world_T_part2")
    if len(A) != len(B):
        raise ValueError(
            f"world_T_part1 and world_T_part2 must have the same length, got {len(A)}, {len(B)}"
        )
    return se3.compose(se3.inverse(A), B)


def _hinge_fit(R: Array, t: Array, pivot: str = "pose") -> tuple[Array, Array]:
    """Axis and pivot (in part 1's frame) of a hinge from relative poses ``(R_k, t_k)``.

    Every frame is treated alike, so no single frame's noise biases the fit (measuring the
    motion from the first frame would put that frame's error into every term). The axis is
    fixed in both parts' frames, ``R_k b = a``: ``b`` is the top right-singular vector of
    ``sum_k R_k`` and ``a`` its image. The pivot is the centre of the circle part 2's origin
    runs on about the axis, when its positions span an arc (they depend only on where part
    2 is, not on how it is turned, so a symmetric part whose orientation is ambiguous, such
    as a cube, still gives the right pivot) and ``pivot="circle"``; otherwise the point
    fixed in both frames, ``R_k e + t_k = c``, by linear least squares in ``(c, e)``, which
    is the default (``pivot="pose"``: more accurate when orientations are tracked well).
    Either way the pivot returned is the axis point nearest part 1's origin.
    """
    S = R.sum(axis=0)
    _, _, Vt = np.linalg.svd(S)
    a = S @ Vt[0]
    a /= np.linalg.norm(a)
    if pivot == "circle":
        c = _circle_centre(t, a)
    if pivot == "pose" or c is None:
        K = len(R)
        A = np.concatenate([np.broadcast_to(np.eye(3), (K, 3, 3)), -R], axis=2).reshape(-1, 6)
        sol, *_ = np.linalg.lstsq(A, t.reshape(-1), rcond=1e-9)
        c = sol[:3]
    return a, c - (c @ a) * a


#: An arc whose points spread across the chord by less than this fraction of it is too
#: flat for a circle fit (a 30 degree arc: about 6%).
MIN_ARC_SPREAD = 0.05


def _circle_centre(t: Array, a: Array) -> Array | None:
    """Centre of the circle through points `t` seen along axis `a` (algebraic fit), or None."""
    if len(t) < 3:
        return None
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    u = np.column_stack([t @ e1, t @ e2])
    sv = np.linalg.svd(u - u.mean(axis=0), compute_uv=False)
    if sv[0] <= 0 or sv[1] < MIN_ARC_SPREAD * sv[0]:
        return None
    # |u - c|^2 = r^2 is linear in (c, r^2 - |c|^2): the Kasa fit.
    A = np.column_stack([2 * u, np.ones(len(u))])
    sol, *_ = np.linalg.lstsq(A, (u * u).sum(axis=1), rcond=None)
    return sol[0] * e1 + sol[1] * e2


def _slide_fit(t: Array) -> tuple[Array, Array]:
    """Direction and a point of the line part 2's origin moves on (in part 1's frame)."""
    centre = t.mean(axis=0)
    _, _, Vt = np.linalg.svd(t - centre)
    return Vt[0], centre


def _groups(k: int, most: int = 16) -> list[NDArray[np.intp]]:
    """Index sets of a delete-a-group jackknife (each set is left out once)."""
    return [g for g in np.array_split(np.arange(k), min(k, most)) if len(g)]


def _jackknife(samples: Array, across: Array | None = None) -> Array:
    """Delete-a-group jackknife covariance from the leave-out estimates (rows of `samples`).

    With `across` (a unit axis), only the deviations' parts across it are kept.
    """
    g = len(samples)
    dev = samples - samples.mean(axis=0)
    if across is not None:
        dev = dev - (dev @ across)[:, None] * across[None, :]
    cov = (g - 1) / g * (dev.T @ dev)
    return 0.5 * (cov + cov.T)


def _noise(value: ArrayLike | None) -> Array | None:
    """The per-part pose noise as a (6, 6) covariance (tangent order (v, w)), or None."""
    if value is None:
        return None
    n = np.asarray(value, dtype=np.float64)
    if n.shape != (6,) or not np.all(np.isfinite(n)) or np.any(n < 0):
        raise ValueError(f"noise must be 6 non-negative finite numbers, got {value!r}")
    return np.diag(n**2)


def _propagated(
    rel: Array, fit: Callable[[Array], Array], noise: Array, step: float = 1e-6
) -> Array:
    """First-order covariance of ``fit(rel)`` when each part's pose at every frame is off by
    independent noise of covariance `noise` (right perturbation, tangent order (v, w)).

    ``rel_k = T1^-1 T2`` perturbed by ``d1`` on T1 and ``d2`` on T2 is ``rel_k Exp(d2 -
    Ad(rel_k^-1) d1)`` to first order, so each frame's relative pose carries ``noise +
    Ad(rel_k^-1) noise Ad(rel_k^-1)^T`` (part 1's turn moves part 2's origin by the lever
    between them); the fit's derivative in each frame's six directions is taken by forward
    differences.
    """
    base = fit(rel)
    ad = se3.adjoint(se3.inverse(rel))
    cov = np.zeros((len(base), len(base)))
    for k in range(len(rel)):
        jac = np.empty((len(base), 6))
        for j in range(6):
            xi = np.zeros(6)
            xi[j] = step
            moved = rel.copy()
            moved[k] = rel[k] @ se3.exp(xi)
            jac[:, j] = (fit(moved) - base) / step
        cov += jac @ (noise + ad[k] @ noise @ ad[k].T) @ jac.T
    return 0.5 * (cov + cov.T)


def _larger(a: Array, b: Array) -> Array:
    """Of two covariances, the one with the larger trace (NaN counts as smallest)."""
    ta, tb = np.trace(a), np.trace(b)
    return b if np.isnan(ta) or (not np.isnan(tb) and tb > ta) else a


#: Hinge residuals of one view (m) are truncated here when candidates are compared, so a
#: view no candidate explains (a track gone wrong otherwise) cannot outvote the others.
AMBIGUITY_TRUNCATION = 0.03
#: Metres per radian weighing the axis term of a hinge residual against the pivot term.
AXIS_WEIGHT = 0.05


def _hinge_residuals(rel: Array, a: Array, b: Array, c: Array, e: Array) -> Array:
    """Per relative pose, how far it is from the hinge (axis `a` = R b, pivot c = R e + t)."""
    R, t = rel[..., :3, :3], rel[..., :3, 3]
    pivot = np.linalg.norm(np.einsum("...ij,j->...i", R, e) + t - c, axis=-1)
    axis = np.linalg.norm(np.einsum("...ij,j->...i", R, b) - a, axis=-1)
    return pivot + AXIS_WEIGHT * axis


def _hinge_model(rel: Array) -> tuple[Array, Array, Array, Array]:
    """Axis in both frames and the pivot in both frames, from relative poses (pose fit)."""
    R, t = rel[:, :3, :3], rel[:, :3, 3]
    S = R.sum(axis=0)
    _, _, Vt = np.linalg.svd(S)
    b = Vt[0]
    a = S @ b
    a /= np.linalg.norm(a)
    K = len(R)
    A = np.concatenate([np.broadcast_to(np.eye(3), (K, 3, 3)), -R], axis=2).reshape(-1, 6)
    sol, *_ = np.linalg.lstsq(A, t.reshape(-1), rcond=1e-9)
    return a, b, sol[:3], sol[3:]


#: A view whose hinge residual (:func:`_hinge_residuals`, m) exceeds this under the hinge
#: the other views agree on is an outlier of a robust hinge fit (:func:`hinge_inliers`).
#: At 2 mm / 2 degrees of pose noise per part and a part 5-10 cm from the pin a good view's
#: residual is a few millimetres; the tracks gone wrong in revolute-top trials put views
#: 20-70 mm off.
OUTLIER_RESIDUAL = 0.02


def hinge_inliers(
    part1_T_part2: ArrayLike, tolerance: float = OUTLIER_RESIDUAL, min_views: int = 3
) -> NDArray[np.bool_]:
    """Which views one hinge explains: a robust (MSAC) selection of the views to fit.

    A least-squares hinge fit spreads one bad view's error over every view (a part tracked
    centimetres off at one view moves the pivot of all). So every pair of views gives a
    candidate hinge (:func:`_hinge_model`); the candidate whose residuals, truncated at
    `tolerance`, sum least picks the views within `tolerance`, and the hinge refitted to
    those picks them again until the set stops changing. The first view (the reference of
    the estimate and of the URDF) is always kept, and at least `min_views` views (the best
    fitting ones, when fewer are within `tolerance`).

    Parameters
    ----------
    part1_T_part2 : (K, 4, 4) array_like
        Relative poses of the views, K >= 2.
    tolerance : float
        Metres: the largest hinge residual of an inlier (pivot term plus `AXIS_WEIGHT`
        times the axis term).
    min_views : int
        Fewest views kept (all of them when K <= min_views).

    Returns
    -------
    (K,) bool
        True for the views kept.
    """
    rel = _poses(part1_T_part2, "part1_T_part2")
    if len(rel) < 2:
        raise ValueError(f"part1_T_part2 needs at least 2 poses, got {len(rel)}")
    if isinstance(tolerance, bool) or not (
        isinstance(tolerance, (int, float)) and np.isfinite(tolerance) and tolerance > 0
    ):
        raise ValueError(f"tolerance must be a positive number, got {tolerance!r}")
    if isinstance(min_views, bool) or not isinstance(min_views, int) or min_views < 2:
        raise ValueError(f"min_views must be an int >= 2, got {min_views!r}")
    k = len(rel)
    if k <= min_views:
        return np.ones(k, dtype=bool)
    best, best_score = None, np.inf
    for i in range(k):
        for j in range(i + 1, k):
            r = _hinge_residuals(rel, *_hinge_model(rel[[i, j]]))
            score = float(np.minimum(r, tolerance).sum())
            if score < best_score - 1e-12:
                best, best_score = r, score
    assert best is not None
    r, keep = best, np.zeros(k, dtype=bool)
    for _ in range(k):
        new = r <= tolerance
        new[0] = True
        # Too few within tolerance: the best-fitting others join.
        for v in np.argsort(r, kind="stable"):
            if new.sum() >= min_views:
                break
            new[v] = True
        if np.array_equal(new, keep):
            break
        keep = new
        r = _hinge_residuals(rel, *_hinge_model(rel[keep]))
    return keep


def resolve_hinge_ambiguities(
    part1_T_part2: ArrayLike, alternatives1: ArrayLike, alternatives2: ArrayLike
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Per view, which look-alike pose of each part makes the views one hinge.

    A one-view model of a part with a symmetric outline (a cube's four sides, a cuboid's two
    ends) fits a pose turned by the symmetry as well as the true one, so a tracked part's
    orientation can be off by 90 or 180 degrees at some views: a relative turn that is not
    there, and a pivot centimetres off. Every view's look-alikes, ``part1_T_part2`` replaced
    by ``S1^-1 part1_T_part2 S2`` with ``S1``, ``S2`` from the alternatives, are scored
    against hinges fitted to the first view and one look-alike of another (every such pair
    in turn: a RANSAC over the discrete choices); each view takes its best-fitting
    look-alike under the hinge that explains all views best (residuals truncated at
    `AMBIGUITY_TRUNCATION`). The first view is the reference and keeps its poses. The
    choice is then kept only if its all-view hinge fits clearly better (by
    `LOOK_ALIKE_MARGIN`) than that of the poses as tracked; else every view keeps its poses.

    Parameters
    ----------
    part1_T_part2 : (K, 4, 4) array_like
        Relative poses of the views, K >= 2.
    alternatives1, alternatives2 : (M, 4, 4) array_like
        Part-frame transforms ``S`` under which each part looks alike (``world_T_part S``
        fits its view as well); the identity first.

    Returns
    -------
    choice1, choice2 : (K,) intp
        Per view, the index of the chosen alternative of each part (0 for the first view).
    """
    rel = _poses(part1_T_part2, "part1_T_part2")
    S1 = _poses(alternatives1, "alternatives1")
    S2 = _poses(alternatives2, "alternatives2")
    if len(rel) < 2:
        raise ValueError(f"part1_T_part2 needs at least 2 poses, got {len(rel)}")
    for name, S in (("alternatives1", S1), ("alternatives2", S2)):
        if len(S) < 1 or not np.allclose(S[0], np.eye(4)):
            raise ValueError(f"{name} must start with the identity")
    k = len(rel)
    # cand[k, i, j] = S1[i]^-1 rel[k] S2[j]
    cand = np.einsum("iab,kbc,jcd->kijad", se3.inverse(S1), rel, S2)
    flat = cand.reshape(k, -1, 4, 4)
    best, best_score = np.zeros(k, dtype=np.intp), np.inf
    for view in range(1, k):
        for m in range(flat.shape[1]):
            a, b, c, e = _hinge_model(np.stack([rel[0], flat[view, m]]))
            r = np.minimum(_hinge_residuals(flat, a, b, c, e), AMBIGUITY_TRUNCATION)
            r[0, 1:] = np.inf  # the reference view keeps its poses
            pick = r.argmin(axis=1)
            score = float(r[np.arange(k), pick].sum())
            if score < best_score - 1e-12:
                best, best_score = pick, score
    # One refinement: the hinge of all chosen views, then each view's best look-alike again.
    a, b, c, e = _hinge_model(flat[np.arange(k), best])
    r = np.minimum(_hinge_residuals(flat, a, b, c, e), AMBIGUITY_TRUNCATION)
    r[0, 1:] = np.inf
    best = r.argmin(axis=1)
    # The poses as tracked are the simpler explanation (no look-alike anywhere): they are
    # kept unless the look-alikes, refitted to all views, fit clearly better. The search
    # above scores hinges fitted to two views, so it never scores the tracked poses' own
    # all-view hinge; a 10-degree turn error at a few views then makes look-alikes that
    # read a 12-degree turn as a -168-degree one look better (revolute-top seed 3: pivot
    # 4.7 cm off with them, 5 mm without).
    tracked = np.zeros_like(best)  # every view's own poses (look-alike 0, the identity)
    if _choice_score(flat, best) >= (1.0 - LOOK_ALIKE_MARGIN) * _choice_score(flat, tracked):
        best = tracked
    return np.unravel_index(best, (len(S1), len(S2)))


#: Look-alikes replace the poses as tracked only when their hinge's residuals are at least
#: this fraction smaller (the observer's ``FIT_MARGIN`` for its simpler explanations).
LOOK_ALIKE_MARGIN = 0.1


def _choice_score(flat: Array, choice: NDArray[np.intp]) -> float:
    """Truncated hinge residuals of the chosen look-alikes under the hinge fitted to them."""
    chosen = flat[np.arange(len(flat)), choice]
    r = _hinge_residuals(chosen, *_hinge_model(chosen))
    return float(np.minimum(r, AMBIGUITY_TRUNCATION).sum())


def estimate_joint(
    part1_T_part2: ArrayLike,
    thresholds: JointThresholds | None = None,
    kind: str | None = None,
    noise: ArrayLike | None = None,
) -> JointEstimate:
    """Classify and estimate the joint from part 2's poses in part 1's frame.

    Parameters
    ----------
    part1_T_part2 : (K, 4, 4) array_like
        Relative poses over K >= 2 frames (e.g. :func:`relative_poses` of two tracks); the
        first is the reference configuration.
    thresholds : JointThresholds, optional
        Motion thresholds for the classification.
    kind : {"rigid", "revolute", "prismatic"}, optional
        Fit this joint type instead of classifying (e.g. the type an exploration decided).
    noise : (6,) array_like, optional
        One-sigma pose noise of each part at every frame (m, m, m, rad, rad, rad; tangent
        order (v, w), right perturbation). Given, the covariances are the larger (by trace)
        of the residual jackknife and this noise propagated through the fit, so they are
        finite from two frames on; without it, the jackknife alone (NaN below three frames).

    Returns
    -------
    JointEstimate

    Raises
    ------
    ValueError
        If `part1_T_part2` is not a (K, 4, 4) stack of rigid transforms with K >= 2, `kind`
        is not a joint type, or `noise` is not 6 non-negative numbers.
    TypeError
        If `thresholds` is not a JointThresholds.
    """
    rel = _poses(part1_T_part2, "part1_T_part2")
    if len(rel) < 2:
        raise ValueError(f"part1_T_part2 needs at least 2 poses, got {len(rel)}")
    if thresholds is None:
        thresholds = JointThresholds()
    if not isinstance(thresholds, JointThresholds):
        raise TypeError(f"thresholds must be a JointThresholds, got {type(thresholds).__name__}")
    if kind is not None and kind not in JOINT_TYPES:
        raise ValueError(f"kind must be one of {JOINT_TYPES} or None, got {kind!r}")
    pose_noise = _noise(noise)
    R, t = rel[:, :3, :3], rel[:, :3, 3]
    # Motion of part 2 seen from part 1 since the first frame: only for the thresholds and
    # the observed range (the fits use every frame alike).
    D = se3.compose(rel[1:], se3.inverse(rel[0]))
    rotvec = se3.log(D)[:, 3:]  # tangent order (v, w): the rotation half
    max_rot = float(np.linalg.norm(rotvec, axis=1).max())
    max_trans = float(np.linalg.norm(t[1:] - t[0], axis=1).max())
    k = len(rel)
    # Too few frames to leave any out: the uncertainty is unknown, not zero.
    nan33 = np.full((3, 3), np.nan)
    if kind is None:
        kind = (
            "revolute"
            if max_rot >= thresholds.min_rotation
            else "prismatic"
            if max_trans >= thresholds.min_translation
            else "rigid"
        )
    if kind == "revolute":
        axis, pivot = _hinge_fit(R, t)
        if rotvec.sum(axis=0) @ axis < 0:  # sign: the observed motion mostly positive
            axis = -axis
        values = np.concatenate([[0.0], rotvec @ axis])
        axis_cov = pivot_cov = nan33
        if k >= 3:
            fits = []
            for g in _groups(k):
                keep = np.setdiff1d(np.arange(k), g)
                a_g, c_g = _hinge_fit(R[keep], t[keep])
                fits.append(np.r_[a_g * np.sign(a_g @ axis), c_g])
            arr = np.array(fits)
            axis_cov, pivot_cov = _jackknife(arr[:, :3]), _jackknife(arr[:, 3:], axis)
        if pose_noise is not None:

            def hinge(r: Array) -> Array:
                a_r, c_r = _hinge_fit(r[:, :3, :3], r[:, :3, 3])
                return np.r_[a_r * np.sign(a_r @ axis), c_r]

            cov = _propagated(rel, hinge, pose_noise)
            across = np.eye(3) - np.outer(axis, axis)  # the pivot's slide along the axis is free
            axis_cov = _larger(axis_cov, cov[:3, :3])
            pivot_cov = _larger(pivot_cov, across @ cov[3:, 3:] @ across)
        return JointEstimate(
            "revolute",
            axis,
            pivot,
            (float(values.min()), float(values.max())),
            axis_cov,
            pivot_cov,
            max_rot,
            max_trans,
            k,
        )
    if kind == "prismatic":
        axis, centre = _slide_fit(t)
        values = (t - t[0]) @ axis
        if values.sum() < 0:
            axis, values = -axis, -values
        axis_cov = nan33
        if k >= 3:
            fits = [_slide_fit(np.delete(t, g, axis=0))[0] for g in _groups(k)]
            axis_cov = _jackknife(np.array([a * np.sign(a @ axis) for a in fits]))
        if pose_noise is not None:

            def slide(r: Array) -> Array:
                a_r = _slide_fit(r[:, :3, 3])[0]
                return a_r * np.sign(a_r @ axis)

            axis_cov = _larger(axis_cov, _propagated(rel, slide, pose_noise))
        return JointEstimate(
            "prismatic",
            axis,
            centre + ((t[0] - centre) @ axis) * axis,  # the reference origin, on the line
            (float(values.min()), float(values.max())),
            axis_cov,
            np.zeros((3, 3)),
            max_rot,
            max_trans,
            k,
        )
    zeros3, zeros33 = np.zeros(3), np.zeros((3, 3))
    return JointEstimate(
        "rigid", zeros3, t[0].copy(), (0.0, 0.0), zeros33, zeros33, max_rot, max_trans, k
    )


def _unit(v: ArrayLike, name: str) -> Array:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3-vector, got shape {a.shape}")
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise ValueError(f"{name} must be non-zero")
    return a / n


def _point(v: ArrayLike, name: str) -> Array:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3-vector, got shape {a.shape}")
    return a


def axis_angle_error(estimated: ArrayLike, true: ArrayLike, signed: bool = False) -> float:
    """Angle between two axis directions, radians.

    Parameters
    ----------
    estimated, true : (3,) array_like
        Directions (any non-zero length).
    signed : bool
        False (default): an axis and its negation are the same axis (a joint's axis has no
        preferred sign without a convention for positive motion), so the result is in
        [0, pi/2]. True: the angle between the vectors, in [0, pi].
    """
    a, b = _unit(estimated, "estimated"), _unit(true, "true")
    c = float(a @ b)
    if not signed:
        c = abs(c)
    # atan2 of |a x b| and a.b stays accurate near 0 and pi, unlike arccos.
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), c))


def point_line_distance(point: ArrayLike, line_point: ArrayLike, line_dir: ArrayLike) -> float:
    """Distance from a point to the infinite line through `line_point` along `line_dir`."""
    q = _point(point, "point")
    p = _point(line_point, "line_point")
    d = _unit(line_dir, "line_dir")
    r = q - p
    return float(np.linalg.norm(r - (r @ d) * d))


def line_distance(
    p1: ArrayLike, d1: ArrayLike, p2: ArrayLike, d2: ArrayLike, parallel_tol: float = 1e-9
) -> float:
    """Shortest distance between two infinite lines in 3D.

    Parameters
    ----------
    p1, d1 : (3,) array_like
        A point on line 1 and its direction.
    p2, d2 : (3,) array_like
        A point on line 2 and its direction.
    parallel_tol : float
        Below this ``|d1 x d2|`` (unit directions) the lines count as parallel and the
        distance is that of `p2` from line 1 (the skew formula divides by ``|d1 x d2|``).

    Returns
    -------
    float
        ``|(p2 - p1) . (d1 x d2)| / |d1 x d2|`` for skew lines, else the point-line distance.
    """
    a, u = _point(p1, "p1"), _unit(d1, "d1")
    b, v = _point(p2, "p2"), _unit(d2, "d2")
    n = np.cross(u, v)
    s = float(np.linalg.norm(n))
    if s <= parallel_tol:
        return point_line_distance(b, a, u)
    return float(abs((b - a) @ n) / s)


def _rpy(R: Array) -> Array:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if np.hypot(R[0, 0], R[1, 0]) < 1e-9:  # gimbal lock: put all of the turn in roll
        return np.array([np.arctan2(-R[1, 2], R[1, 1]), pitch, 0.0])
    return np.array([np.arctan2(R[2, 1], R[2, 2]), pitch, np.arctan2(R[1, 0], R[0, 0])])


def to_urdf(
    estimate: JointEstimate,
    part1_T_part2: ArrayLike,
    parent: str = "part1",
    child: str = "part2",
    name: str = "joint",
    effort: float = 10.0,
    velocity: float = 1.0,
) -> str:
    """A URDF ``<joint>`` element for an estimated joint.

    The joint frame (hence the child link frame) has part 2's orientation at the reference
    frame; it sits on the axis at the pivot for a revolute joint, at part 2's reference origin
    otherwise, so a revolute child's geometry is offset by ``pivot -> part 2 origin``. The
    limits are the observed range (a lower bound on the true one).

    Parameters
    ----------
    estimate : JointEstimate
    part1_T_part2 : (4, 4) array_like
        Part 2 in part 1's frame at the reference frame (the first pose given to
        :func:`estimate_joint`).
    parent, child, name : str
        URDF link and joint names.
    effort, velocity : float
        URDF limit attributes (not observable by pushing; defaults are placeholders).

    Returns
    -------
    str
        One ``<joint>`` element; a rigid estimate gives ``type="fixed"``.
    """
    if not isinstance(estimate, JointEstimate):
        raise TypeError(f"estimate must be a JointEstimate, got {type(estimate).__name__}")
    ref = np.asarray(part1_T_part2, dtype=np.float64)
    if ref.shape != (4, 4) or not np.all(np.isfinite(ref)):
        raise ValueError(f"part1_T_part2 must be a finite (4, 4) pose, got shape {ref.shape}")
    for label, s in (("parent", parent), ("child", child), ("name", name)):
        if not isinstance(s, str) or not s or any(c in s for c in "<>&\"'"):
            raise ValueError(f"{label} must be a non-empty XML-safe string, got {s!r}")
    R = ref[:3, :3]
    xyz = estimate.pivot if estimate.type == "revolute" else ref[:3, 3]
    rpy = _rpy(R)
    kind = {"rigid": "fixed", "revolute": "revolute", "prismatic": "prismatic"}[estimate.type]

    def f(v: Array) -> str:
        return " ".join(f"{x:.6g}" for x in v)

    out = [
        f'<joint name="{name}" type="{kind}">',
        f'  <parent link="{parent}"/>',
        f'  <child link="{child}"/>',
        f'  <origin xyz="{f(xyz)}" rpy="{f(rpy)}"/>',
    ]
    if kind != "fixed":
        lo, hi = estimate.range
        out.append(f'  <axis xyz="{f(R.T @ estimate.axis)}"/>')  # URDF axes are in the joint frame
        out.append(
            f'  <limit lower="{lo:.6g}" upper="{hi:.6g}" effort="{effort:.6g}" '
            f'velocity="{velocity:.6g}"/>'
        )
    out.append("</joint>")
    return "\n".join(out)
