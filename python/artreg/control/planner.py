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

__all__ = ["Plan", "distances_to_goal", "next_action", "pull_distance"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Plan:
    """The next action.

    Attributes
    ----------
    kind : {"push", "hold-pull", "done"}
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


def next_action(
    distances: ArrayLike, tolerance: float, joint: str = "rigid", blocked: Sequence[int] = ()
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
