"""Multi-start tracking: the search both robot loops' observers run before each update.

A tracked part can jump between frames further than the tracker's gate (a push step, a
pull, a part turning on a hinge), and a one-view model of a near-symmetric part can settle
in a local minimum. So before each update a part tries candidate starts besides its last
pose: the caller's candidate motions (a commanded push or pull, a turn about a hinge) and
small turns about the vertical through the part's origin with small shifts; each start is
scored by a trial update (inlier fraction minus the mean residual over the gate), and a
start replaces the last pose only when it fits clearly better (by :attr:`ObserverConfig.margin`):
near-ties keep the track where it was. The pair observer of
:mod:`artreg.interaction.observer` and the control loop's
:class:`~artreg.control.observer.SegmentTracker` share this search and its settings.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from artreg import se3
from artreg.tracking import Tracker

__all__ = ["ObserverConfig", "SearchResult", "best_start", "local_motions", "motion_steps"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ObserverConfig:
    """Settings of the multi-start search (module doc), shared by the robot loops.

    Attributes
    ----------
    min_points : int
        Fewer points than this give a part no update in a frame (it is predicted), and a part
        is explained by a frame only with at least this many inliers.
    moving_turns, moving_shifts : tuple of float
        Turns (degrees) and shifts (m) about a part's origin tried while an arm moves.
    rest_turns, rest_shifts : tuple of float
        The same at a view at rest: more and larger, to climb out of a local minimum a push
        left the part in.
    margin : float
        How much better a start must score (inlier fraction minus mean residual over the
        gate) than the last pose, tried first, to replace it.
    start_frames : int
        Frames taken at the start view for a part's model (the exploration's observer): a
        face seen edge-on segments in some frames and not others (depth noise), and a
        tracked frame showing a face the model lacks pulls the model onto it (stacked seed
        14: 3.4 degrees, 7 mm off at a view where nothing had moved, from one frame).
    new_surface : float
        The points of the later start frames farther than this (m) from the first's join
        the model.
    """

    min_points: int = 20
    moving_turns: tuple[float, ...] = (0.0, -8.0, 8.0)
    moving_shifts: tuple[float, ...] = (0.0,)
    rest_turns: tuple[float, ...] = (0.0, -4.0, 4.0, -10.0, 10.0, -20.0, 20.0)
    rest_shifts: tuple[float, ...] = (0.0, -0.01, 0.01)
    margin: float = 0.01
    start_frames: int = 3
    new_surface: float = 0.004

    def __post_init__(self) -> None:
        for name in ("min_points", "start_frames"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an int >= 1, got {v!r}")
        for name in ("moving_turns", "moving_shifts", "rest_turns", "rest_shifts"):
            values = getattr(self, name)
            if not values or not all(np.isfinite(v) for v in values) or values[0] != 0.0:
                raise ValueError(f"{name} must be finite numbers starting with 0.0, got {values}")
        for name in ("margin", "new_surface"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v}")

    def turns_and_shifts(self, moving: bool) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The turns and shifts to try while moving or at rest."""
        if moving:
            return self.moving_turns, self.moving_shifts
        return self.rest_turns, self.rest_shifts


def local_motions(P: Array, turns: Sequence[float], shifts: Sequence[float]) -> list[Array]:
    """World-frame motions: each turn (degrees) about the vertical through P's origin, each
    followed by no shift and by each non-zero shift (m) along world x and along world y."""
    nonzero = [s for s in shifts if s]
    offsets = [(0.0, 0.0), *((s, 0.0) for s in nonzero), *((0.0, s) for s in nonzero)]
    out = []
    for deg in turns:
        a = np.radians(deg)
        M = np.eye(4)
        M[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        M[:2, 3] = P[:2, 3] - M[:2, :2] @ P[:2, 3]
        for dx, dy in offsets:
            S = M.copy()
            S[0, 3] += dx
            S[1, 3] += dy
            out.append(S)
    return out


def motion_steps(motion: Array, step: float) -> list[Array]:
    """`motion` and, if its translation is longer than `step`, the shorter motions along it
    every `step` (a 5 cm pull may have carried a part only part of the way)."""
    xi = se3.log(motion)
    n = int(np.ceil(np.linalg.norm(xi[:3]) / step))
    return [se3.exp(xi * k / n) for k in range(1, n)] + [motion] if n > 1 else [motion]


@dataclass(frozen=True)
class SearchResult:
    """The best start of a search: its pose, score and the trial update's inlier fraction
    (the start tried first, the last pose, wins ties)."""

    start: Array
    score: float
    inlier_fraction: float


def best_start(
    tracker: Tracker,
    points: Array,
    motions: Sequence[Array],
    turns: Sequence[float],
    shifts: Sequence[float],
    margin: float,
) -> SearchResult:
    """The best of the starts ``L @ M @ P`` for each motion `M` (the identity is tried
    first) and each local motion `L` about ``M @ P`` (:func:`local_motions`), `P` the
    tracker's pose.

    Each start is scored by two trial updates on `points` from the tracker's initial
    covariance. The tracker is left reset at the last start tried: the caller resets it to
    the pose it keeps.
    """
    P = tracker.world_T_part
    gate = tracker.config.gate
    best = SearchResult(P, -np.inf, 0.0)
    for M in (np.eye(4), *motions):
        for L in local_motions(M @ P, turns, shifts):
            start = L @ M @ P
            tracker.reset(start, tracker.config.initial_covariance())
            tracker.update(points)
            est = tracker.update(points)
            score = est.inlier_fraction - est.mean_residual / gate
            if score > best.score + (margin if np.isfinite(best.score) else 0.0):
                best = SearchResult(start, score, est.inlier_fraction)
    return best
