"""Pose conversions between pybullet's (position, xyzw quaternion) and 4x4 matrices."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray


def pose_from_pq(pos: ArrayLike, quat: Sequence[float]) -> NDArray[np.float64]:
    """4x4 pose from a position and an (x, y, z, w) quaternion, normalised first.

    pybullet's link quaternions are unit only to float32 precision: a norm 1e-6 off makes the
    matrix's R^T R off by 2e-6, past the 1e-6 rotation tolerance of `robots.types.as_pose`, and
    a retreat computed from such a tool pose was refused mid-trial.
    """
    x, y, z, w = (float(q) for q in quat)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not 0.0 < n < math.inf:
        raise ValueError(f"quat must be a finite non-zero quaternion, got {tuple(quat)!r}")
    # pybullet's are often ~1e-8 off unit norm: normalising moves such poses by < 1e-7 m (the
    # simulator's recorded truth changed by up to 6.5e-8 m); one already unit is used as given.
    if abs(n - 1.0) > 1e-12:
        x, y, z, w = x / n, y / n, z / n, w / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = pos
    return T


def quat_from_matrix(R: NDArray[np.float64]) -> list[float]:
    """(x, y, z, w) quaternion of a rotation matrix (Shepperd's method: stable for all angles)."""
    m = np.asarray(R, dtype=np.float64)
    tr = np.trace(m)
    k = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 - m[0, 0] + m[1, 1] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 - m[0, 0] - m[1, 1] + m[2, 2])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    q_arr = np.array(q) / np.linalg.norm(q)
    return q_arr.tolist()


def pq_from_pose(T: NDArray[np.float64]) -> tuple[list[float], list[float]]:
    """(position, xyzw quaternion) of a 4x4 pose."""
    return np.asarray(T)[:3, 3].tolist(), quat_from_matrix(np.asarray(T)[:3, :3])


def look_at(
    eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)
) -> NDArray[np.float64]:
    """``world_T_camera`` (OpenCV axes: x right, y down, z forward) at `eye` facing `target`.

    Parameters
    ----------
    eye, target : (3,) float
        Camera position and the point it looks at, world frame, metres.
    up : (3,) float
        World direction that appears up in the image; must not be parallel to the view.
    """
    eye_a, target_a = np.asarray(eye, float), np.asarray(target, float)
    z = target_a - eye_a
    if not np.linalg.norm(z) > 1e-9:
        raise ValueError("eye and target must differ")
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if not np.linalg.norm(x) > 1e-9:
        raise ValueError("up must not be parallel to the viewing direction")
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = eye_a
    return T
