"""The task planner: which part to act on next, and how (paper Sec. 3.5, 4.3).

Single objects and revolute pairs are pushed; the planner takes the part farthest from its
goal, so pushing alternates between parts and every part's distance to goal shrinks evenly
("the robot alternates to push each part of the articulated object iteratively"). Prismatic
pairs are driven by hold-pull: the part farther from its goal is pulled along the
articulation axis by the pulling distance ``(goal - current) . axis`` while the other is held.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "HingeStop",
    "Plan",
    "distances_to_goal",
    "fold_choice",
    "hinge_point",
    "next_action",
    "pull_distance",
    "relative_yaw_error",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Plan:
    """The next action.

    Attributes
    ----------
    kind : {"push", "fold", "hold-pull", "done"}
        "fold" turns one part of a hinged pair about the hinge, back to the goal's angle
        between the parts (:func:`relative_yaw_error`).
    part : int
        The part to push or pull (-1 when done).
    hold : int
        The part to hold, hold-pulls only (-1 otherwise).
    """

    kind: str
    part: int
    hold: int = -1


def _poses(value: ArrayLike, name: str) -> Array:
    P = np.asarray(value, dtype=np.float64)
    if P.ndim != 3 or P.shape[1:] != (4, 4) or not len(P):
        raise ValueError(f"{name} must have shape (n >= 1, 4, 4), got {P.shape}")
    return P


def distances_to_goal(world_T_parts: ArrayLike, goal_T_parts: ArrayLike) -> Array:
    """XY distance of each part's frame origin to its goal's (paper Eq. 14), metres."""
    P = _poses(world_T_parts, "world_T_parts")
    G = _poses(goal_T_parts, "goal_T_parts")
    if P.shape != G.shape:
        raise ValueError(f"world_T_parts {P.shape} and goal_T_parts {G.shape} must match")
    return np.linalg.norm(P[:, :2, 3] - G[:, :2, 3], axis=1)


def _yaw(T: Array) -> float:
    return float(np.arctan2(T[1, 0], T[0, 0]))


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def relative_yaw_error(world_T_parts: ArrayLike, goal_T_parts: ArrayLike) -> float:
    """How far a pair's hinge is from its goal angle: yaw of ``P0^-1 P1`` minus the goal's.

    Radians in (-pi, pi]; positive when part 1 has turned counter-clockwise (seen from
    above) relative to part 0, compared with the goal configuration.
    """
    P = _poses(world_T_parts, "world_T_parts")
    G = _poses(goal_T_parts, "goal_T_parts")
    if P.shape != (2, 4, 4) or G.shape != (2, 4, 4):
        raise ValueError(f"a pair needs (2, 4, 4) poses, got {P.shape} and {G.shape}")
    now = np.linalg.solve(P[0], P[1])
    goal = np.linalg.solve(G[0], G[1])
    return _wrap(_yaw(now) - _yaw(goal))


def hinge_point(
    world_T_parts: ArrayLike, goal_T_parts: ArrayLike, fallback: ArrayLike, reach: float = 0.05
) -> Array:
    """The hinge of a pair, world frame: the fixed point of its relative motion since the goal.

    A vertical hinge is the one point that part 0 and part 1 both carry: in part 0's frame
    it is the fixed point of the planar motion ``M = (P0^-1 P1) (G0^-1 G1)^-1``, which turns
    part 1 from its goal place relative to part 0 to where it is now. For turns under 3 deg
    (or a fixed point farther than `reach` from `fallback`, tracking noise) `fallback` is
    returned (e.g. the point between the parts, or an exploration's pivot).

    Parameters
    ----------
    world_T_parts, goal_T_parts : (2, 4, 4) array_like
    fallback : (3,) array_like
    reach : float
        Metres.

    Returns
    -------
    (3,) float64
    """
    P = _poses(world_T_parts, "world_T_parts")
    G = _poses(goal_T_parts, "goal_T_parts")
    f = np.asarray(fallback, dtype=np.float64)
    if f.shape != (3,) or not np.all(np.isfinite(f)):
        raise ValueError(f"fallback must be a finite 3-vector, got {fallback!r}")
    M = np.linalg.solve(P[0], P[1]) @ np.linalg.inv(np.linalg.solve(G[0], G[1]))
    angle = np.arctan2(M[1, 0], M[0, 0])
    if abs(angle) < np.radians(3.0):
        return f.copy()
    # Fixed point of x -> R x + t in the plane: (I - R) x = t.
    local = np.linalg.solve(np.eye(2) - M[:2, :2], M[:2, 3])
    point = (P[0] @ np.r_[local, 0.0, 1.0])[:3]
    point[2] = f[2]
    if np.linalg.norm(point[:2] - f[:2]) > reach:
        return f.copy()
    return point


def fold_choice(
    world_T_parts: ArrayLike, goal_T_parts: ArrayLike, pivot: ArrayLike, closed: float = 0.0
) -> tuple[int, float]:
    """Which part of a hinged pair to turn about `pivot`, and by how much, to close the hinge.

    Turning part 1 by ``-e`` or part 0 by ``+e`` (``e`` the :func:`relative_yaw_error`
    less `closed`) both restore the goal's angle between the parts; the one whose turned
    pose lands nearer its goal (XY) is chosen, so the fold also brings the pair towards its
    goal. `closed` is the error at which the hinge was found at its stop
    (:class:`HingeStop`; 0 when the goal's angle is taken as registered).

    Returns
    -------
    part : int
    angle : float
        Signed turn of that part about the vertical through `pivot`, radians.
    """
    P = _poses(world_T_parts, "world_T_parts")
    G = _poses(goal_T_parts, "goal_T_parts")
    e = relative_yaw_error(P, G) - closed
    c = np.asarray(pivot, dtype=np.float64)[:2]
    best: tuple[float, int, float] | None = None
    for k, angle in ((1, -e), (0, e)):
        R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        moved = R @ (P[k][:2, 3] - c) + c
        before = np.linalg.norm(P[k][:2, 3] - G[k][:2, 3])
        gain = float(np.linalg.norm(moved - G[k][:2, 3]) - before)
        if best is None or gain < best[0]:
            best = (gain, k, angle)
    assert best is not None
    return best[1], best[2]


class HingeStop:
    """Whether a hinged pair's folds run against the hinge's stop, and the error they leave.

    The goal's angle between the parts comes from one registered frame; a look-alike yaw
    (a sine part) can make a closed hinge register 20-30 deg open (BENCHMARKS.md, goal-driven
    control), and the folds that close it further push against the stop: the pair turns as
    one and the measured angle stays. After `patience` folds with contact, one way, each of
    which left more than `kept` of the error it set out to remove, the error they leave is
    taken as the closed hinge's (:attr:`closed`), when it is under `largest` (the slips seen
    were 20-30 deg; com seed 1209's pair, stuck 34 deg off, reached without taking it as
    closed and missed with). A fold that does close the hinge resets the count.

    Parameters
    ----------
    patience : int
    kept : float
        Fraction of the error a fold may leave and still count as stuck.
    largest : float
        Radians.
    """

    def __init__(
        self, patience: int = 2, kept: float = 0.75, largest: float = np.radians(30.0)
    ) -> None:
        if isinstance(patience, bool) or not isinstance(patience, int) or patience < 1:
            raise ValueError(f"patience must be an int >= 1, got {patience!r}")
        if not 0.0 < kept < 1.0:
            raise ValueError(f"kept must be in (0, 1), got {kept!r}")
        if not largest > 0.0:
            raise ValueError(f"largest must be > 0, got {largest!r}")
        self.patience, self.kept, self.largest = patience, kept, largest
        #: The relative yaw error (radians) at which the hinge sits at its stop.
        self.closed = 0.0
        self._stuck = 0
        self._sign = 0.0

    def update(self, before: float, after: float, contact: bool) -> None:
        """Record one fold: the raw :func:`relative_yaw_error` before and after it (radians)."""
        if not contact:
            return  # nothing was pushed: says nothing about the hinge
        b, a = before - self.closed, after - self.closed
        if np.sign(a) == np.sign(b) and abs(a) > self.kept * abs(b):
            self._stuck = self._stuck + 1 if np.sign(b) == self._sign else 1
            self._sign = float(np.sign(b))
            if self._stuck >= self.patience and abs(after) < self.largest:
                self.closed, self._stuck, self._sign = after, 0, 0.0
        else:
            self._stuck, self._sign = 0, 0.0


def next_action(
    distances: ArrayLike,
    tolerance: float,
    joint: str = "rigid",
    blocked: Sequence[int] = (),
    fold: tuple[int, float] | None = None,
    fold_tolerance: float = np.radians(10.0),
) -> Plan:
    """The part to act on: the one farthest from its goal, among those not `blocked`.

    Parameters
    ----------
    distances : (n,) array_like
        Each part's distance to goal.
    tolerance : float
        Parts within it are done.
    joint : {"rigid", "revolute", "prismatic"}
        Single objects are "rigid"; "prismatic" plans hold-pulls (two parts).
    blocked : sequence of int
        Parts whose last action could not be run (out of reach): skipped while another
        part still needs work.
    fold : (part, angle), optional
        Hinged pairs (``joint="revolute"``): :func:`fold_choice`'s part and turn. A turn
        larger than `fold_tolerance` is made first ("fold"): with the hinge off its goal
        angle, no push of one part brings both to their goals.
    fold_tolerance : float
        Radians.

    Returns
    -------
    Plan
    """
    d = np.asarray(distances, dtype=np.float64)
    if d.ndim != 1 or not len(d) or not np.all(np.isfinite(d)):
        raise ValueError(f"distances must be a finite (n >= 1,) array, got {d!r}")
    if joint not in ("rigid", "revolute", "prismatic"):
        raise ValueError(f"joint must be 'rigid', 'revolute' or 'prismatic', got {joint!r}")
    if joint == "prismatic" and len(d) != 2:
        raise ValueError(f"a prismatic object has 2 parts, got {len(d)} distances")
    todo = [i for i in np.argsort(-d) if d[i] > tolerance]
    if not todo:
        return Plan("done", -1)
    free = [i for i in todo if i not in set(blocked)] or todo
    if joint == "revolute" and fold is not None and abs(fold[1]) > fold_tolerance:
        if fold[0] not in set(blocked) or len(free) == len(todo):
            return Plan("fold", int(fold[0]))
    i = int(free[0])
    if joint == "prismatic":
        return Plan("hold-pull", i, 1 - i)
    return Plan("push", i)


def pull_distance(current: ArrayLike, goal: ArrayLike, axis: ArrayLike) -> float:
    """The pulling distance ``(goal - current) . axis`` (paper Sec. 4.3.1), metres.

    Parameters
    ----------
    current, goal : (3,) array_like
        The pulled part's position now and at its goal.
    axis : (3,) array_like
        The pull direction (the articulation axis, pointing away from the held part).
    """
    c, g, a = (np.asarray(v, dtype=np.float64) for v in (current, goal, axis))
    for v, name in ((c, "current"), (g, "goal"), (a, "axis")):
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be a finite 3-vector, got {v!r}")
    n = float(np.linalg.norm(a))
    if n < 1e-9:
        raise ValueError("axis must not be zero")
    return float((g - c) @ a / n)
