"""Goal capture: each part's goal pose from one frame of the object in its goal configuration.

Paper Sec. 4.3: "A single RGB-D image is captured at the goal position and the part
segmentation is performed to record the number of parts to track and the pose is recorded as
the target pose." The goal frame's part frames (principal axes) are ambiguous in sign and, for
near-square parts, in order, so a goal pose is not the goal segment's frame: it is the pose
that registers the part's tracker model (built at the start) onto its goal segment with the
static fit (:func:`artreg.register`), tried from the segment's frame turned by 0, 90, 180 and
270 deg about its Vz; the best fit wins. The static fit, not a few tracker updates: a one-view
model slides along a long part's axis under tracker updates (prismatic control seed 301: goal
fits 1.3 cm apart at equal residuals, 1.9 cm off the simulator's), and the static fit's
annealed, multi-start rounds settle it to 0.2-0.5 mm.

Which goal segment belongs to which tracked part is an explicit mapping (goal index ->
current index), given by the caller or matched here by colour and size.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import se3
from artreg.tracking import Tracker

__all__ = [
    "GoalFit",
    "consistent_goals",
    "goal_poses",
    "match_parts",
    "register_goal",
    "relocate",
]

Array = NDArray[np.float64]
#: Turns whose fit scores within this of the best are equally good explanations of the goal
#: segment (a symmetric part: a cube fits four ways, a cuboid or an oval two).
_TIE = 0.05


@dataclass(frozen=True)
class GoalFit:
    """A part's goal pose and how well its model fit the goal segment.

    Attributes
    ----------
    world_T_part : (4, 4) float64
        Goal pose of the part frame (the tracker's model frame).
    inlier_fraction : float
        Share of the goal segment's points within the static fit's inlier distance.
    mean_residual : float
        RMS distance of those inliers, metres.
    alternatives : tuple of (4, 4) float64
        Every pose that fit as well (the best first): the part's symmetric equivalents.
    """

    world_T_part: Array
    inlier_fraction: float
    mean_residual: float
    alternatives: tuple[Array, ...] = ()


def _turn(T: Array, degrees: float) -> Array:
    R = np.eye(4)
    R[:3, :3] = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, np.radians(degrees)])[:3, :3]
    return T @ R


def register_goal(tracker: Tracker, goal_points: Array, goal_T_segment: Array) -> GoalFit:
    """Register `tracker`'s model onto a goal segment; the tracker's own state is kept.

    Parameters
    ----------
    tracker : Tracker
        The part's tracker (its model is the part's first-frame segment).
    goal_points : (N, 3) array_like
        The goal segment, world frame.
    goal_T_segment : (4, 4) array_like
        The goal segment's part frame (``Part.world_T_part``): the starting guess.

    Returns
    -------
    GoalFit
    """
    if not isinstance(tracker, Tracker):
        raise TypeError(f"tracker must be a Tracker, got {type(tracker).__name__}")
    pts = np.ascontiguousarray(goal_points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3:
        raise ValueError(f"goal_points must have shape (N >= 3, 3), got {pts.shape}")
    G = np.asarray(goal_T_segment, dtype=np.float64)
    if G.shape != (4, 4):
        raise ValueError(f"goal_T_segment must be a (4, 4) pose, got shape {G.shape}")
    from artreg.registration import register

    model = tracker.model_points
    fits: list[tuple[float, GoalFit]] = []
    for deg in (0.0, 90.0, 180.0, 270.0):
        fit = register(model, pts, init=_turn(G, deg))
        # Inliers first, then how tightly they fit, on the tracker's gate scale.
        score = fit.fitness - fit.inlier_rmse / tracker.config.gate
        fits.append((score, GoalFit(fit.world_T_part, fit.fitness, fit.inlier_rmse)))
    fits.sort(key=lambda f: -f[0])
    best = fits[0][1]
    ties = tuple(f.world_T_part for score, f in fits if score >= fits[0][0] - _TIE)
    return GoalFit(best.world_T_part, best.inlier_fraction, best.mean_residual, ties)


def match_parts(goal_parts: Sequence[object], current_parts: Sequence[object]) -> dict[int, int]:
    """Goal index -> current index, pairing parts of like colour and size (Hungarian).

    The cost is the distance between mean colours (RGB in [0, 1]) plus the relative
    difference of the sorted horizontal OBB extents: a part keeps its colour and size when
    it moves, and the paper's pairs are two colours.

    Parameters
    ----------
    goal_parts, current_parts : sequence of artreg.perception.Part
        Equal lengths.

    Returns
    -------
    dict
    """
    from scipy.optimize import linear_sum_assignment

    if len(goal_parts) != len(current_parts):
        raise ValueError(
            f"goal_parts and current_parts must have equal lengths, got "
            f"{len(goal_parts)} and {len(current_parts)}"
        )

    def features(parts: Sequence[object], name: str) -> tuple[Array, Array]:
        try:
            colour = np.array([p.mean_color for p in parts], dtype=np.float64)  # type: ignore[attr-defined]
            size = np.array([np.sort(p.obb_extents[:2]) for p in parts], dtype=np.float64)  # type: ignore[attr-defined]
        except AttributeError:
            raise TypeError(f"{name} must hold perception Parts") from None
        return colour.reshape(len(parts), 3), size.reshape(len(parts), 2)

    cg, sg = features(goal_parts, "goal_parts")
    cc, sc = features(current_parts, "current_parts")
    cost = np.linalg.norm(cg[:, None] - cc[None], axis=2) + np.abs(
        (sg[:, None] - sc[None]) / np.maximum(sg[:, None], 1e-3)
    ).sum(axis=2)
    rows, cols = linear_sum_assignment(cost)
    return {int(r): int(c) for r, c in zip(rows, cols, strict=True)}


def goal_poses(
    trackers: Sequence[Tracker], goal_parts: Sequence[object], mapping: Mapping[int, int]
) -> list[GoalFit]:
    """Each tracked part's goal pose, registered onto its goal segment.

    Parameters
    ----------
    trackers : sequence of Tracker
        One per current part, in the current parts' order.
    goal_parts : sequence of artreg.perception.Part
        The goal frame's segments.
    mapping : mapping of int to int
        Goal index -> current index; every current part must be mapped exactly once.

    Returns
    -------
    list of GoalFit
        Indexed like `trackers`.
    """
    if sorted(mapping.values()) != list(range(len(trackers))):
        raise ValueError(
            f"mapping must send goal parts onto every one of the {len(trackers)} current "
            f"parts once, got {dict(mapping)}"
        )
    if any(not 0 <= g < len(goal_parts) for g in mapping):
        raise ValueError(f"mapping keys must index goal_parts (0..{len(goal_parts) - 1})")
    out: list[GoalFit | None] = [None] * len(trackers)
    for g, c in mapping.items():
        part = goal_parts[g]
        out[c] = register_goal(trackers[c], part.points, part.world_T_part)  # type: ignore[attr-defined]
    return [f for f in out if f is not None]


def consistent_goals(fits: Sequence[GoalFit], world_T_parts: ArrayLike) -> Array:
    """Goal poses, each part's symmetric equivalent chosen to keep the pair's relative yaw.

    A symmetric part's goal orientation is ambiguous (:attr:`GoalFit.alternatives`), which
    does not move its goal position but does change the angle between a pair's parts that
    the hinge is driven to. Of all combinations, the one whose relative yaw between parts
    is nearest the parts' relative yaw now (`world_T_parts`, the tracked start) is taken:
    symmetric equivalents differ by 90 deg or more, more than a hinge is expected to turn
    between the start and the goal. A single part keeps its best fit.

    Parameters
    ----------
    fits : sequence of GoalFit
    world_T_parts : (n, 4, 4) array_like
        The parts now, in the order of `fits`.

    Returns
    -------
    (n, 4, 4) float64
    """
    P = np.asarray(world_T_parts, dtype=np.float64)
    best = np.array([f.world_T_part for f in fits])
    if len(fits) != 2 or P.shape != (2, 4, 4):
        return best

    def rel_yaw(A: Array, B: Array) -> float:
        M = np.linalg.solve(A, B)
        return float(np.arctan2(M[1, 0], M[0, 0]))

    now = rel_yaw(P[0], P[1])
    options = [f.alternatives or (f.world_T_part,) for f in fits]
    score, pick = np.inf, best
    for A in options[0]:
        for B in options[1]:
            e = abs((rel_yaw(A, B) - now + np.pi) % (2 * np.pi) - np.pi)
            if e < score - 1e-9:
                score, pick = e, np.array([A, B])
    return pick


def relocate(trackers: Sequence[Tracker], parts: Sequence[object]) -> Array:
    """Put each tracker back onto its part's segment: its model registered there afresh.

    For a track that has drifted (e.g. through actions whose frames the tracker could not
    follow): part ``k`` of `parts` (a segmented ``artreg.perception.Part``) is tracker
    ``k``'s. Of the registration's equally good turns (a symmetric part), the one nearest
    the tracker's own yaw is kept. Each tracker is reset there, with its initial covariance.

    Returns
    -------
    (n, 4, 4) float64
        The new poses.
    """
    if len(trackers) != len(parts):
        raise ValueError(f"trackers and parts must pair up, got {len(trackers)} and {len(parts)}")
    out = []
    for t, part in zip(trackers, parts, strict=True):
        fit = register_goal(t, part.points, part.world_T_part)  # type: ignore[attr-defined]
        now = t.world_T_part

        def turn(T: Array, ref: Array = now) -> float:
            M = np.linalg.solve(ref, T)
            return abs(float(np.arctan2(M[1, 0], M[0, 0])))

        best = min(fit.alternatives or (fit.world_T_part,), key=turn)
        t.reset(best, t.config.initial_covariance())
        out.append(best)
    return np.array(out)
