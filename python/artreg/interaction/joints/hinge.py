"""Robust hinge selection over views at rest: which views one hinge explains, look-alikes.

Used by the exploration's final hinge fit (:mod:`artreg.interaction.session`): a track gone
wrong at some views (a base tracked from a strip of side face) and a symmetric part tracked a
quarter turn off are found by fitting one hinge to the others (an MSAC over pairs of views).
The hinge of a set of relative poses ``(R_k, t_k)`` is fixed in both frames: the axis,
``R_k b = a``, and the pivot, ``R_k e + t_k = c``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import se3
from artreg.interaction.joints.geometry import _poses

__all__ = ["hinge_inliers", "resolve_hinge_ambiguities"]

Array = NDArray[np.float64]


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
