"""Small geometry of joints: relative poses, axis angles, distances between lines."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import se3

__all__ = ["axis_angle_error", "line_distance", "point_line_distance", "relative_poses"]

Array = NDArray[np.float64]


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
