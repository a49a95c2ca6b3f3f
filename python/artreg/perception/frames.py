"""Part frames from the principal axes of a part's points (paper Sec. 3.4.1, action execution).

The eigenvectors of the point covariance give the axes: major Vx along the part's length,
middle Vy across it, minor Vz normal to its visible surface. The frame is made right-handed
with Vz pointing away from the support plane (architecture: the object model's frame), its
origin at the centroid. The oriented bounding box is the extent of the points along the axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.perception._checks import as_points, as_vector3


@dataclass(frozen=True)
class PartFrame:
    """Principal-axes frame and oriented bounding box of a set of points.

    Attributes
    ----------
    centroid : ndarray, shape (3,)
    axes : ndarray, shape (3, 3)
        Columns Vx (major), Vy (middle), Vz (minor), right-handed.
    eigenvalues : ndarray, shape (3,)
        Point variances along Vx, Vy, Vz.
    world_T_part : ndarray, shape (4, 4)
        Rotation ``axes``, translation ``centroid``.
    obb_center : ndarray, shape (3,)
        Centre of the oriented bounding box (world).
    obb_extents : ndarray, shape (3,)
        Its edge lengths along Vx, Vy, Vz.
    """

    centroid: NDArray[np.float64]
    axes: NDArray[np.float64]
    eigenvalues: NDArray[np.float64]
    world_T_part: NDArray[np.float64]
    obb_center: NDArray[np.float64]
    obb_extents: NDArray[np.float64]


def part_frame(points: ArrayLike, up: ArrayLike, *, rest_angle: float = 30.0) -> PartFrame:
    """Principal axes, pose and oriented bounding box of ``points``.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        The part's points (world), N >= 1.
    up : array_like, shape (3,)
        Direction away from the support plane (its normal towards the camera); Vz is made
        to have a non-negative component along it.
    rest_angle : float
        Degrees. When the minor axis is within this angle of ``up`` (a part resting on the
        table), Vz is ``up`` itself and Vx, Vy are the principal axes of the points projected
        onto the plane: one view sees a top face and one or two side faces, whose points
        tilt the 3D eigenvectors by up to ~10 degrees (a 16 x 8 x 5 cm cuboid seen from its
        long side), while the top face's normal is the plane's. 0 disables this.

    Returns
    -------
    PartFrame

    Notes
    -----
    Vx's sign is fixed so that the points' third moment along it is non-negative (the longer
    tail on the positive side), which makes the frame repeatable for a repeated view;
    Vy = Vz x Vx then makes it right-handed.
    """
    pts = as_points("points", points)
    up_v = as_vector3("up", up)
    norm = np.linalg.norm(up_v)
    if norm == 0:
        raise ValueError("up must be a non-zero vector")
    up_v /= norm
    centroid = pts.mean(axis=0)
    q = pts - centroid
    cov = q.T @ q / len(pts)
    w, v = np.linalg.eigh(cov)
    w, v = w[::-1].copy(), v[:, ::-1].copy()
    vx, vz = v[:, 0], v[:, 2]
    if vz @ up_v < 0:
        vz = -vz
    if rest_angle > 0 and vz @ up_v >= np.cos(np.radians(rest_angle)):
        vz = up_v
        # 2D principal axes in the plane: an orthonormal basis (e1, e2) of it, then eigh.
        e1 = np.cross(up_v, [1.0, 0.0, 0.0] if abs(up_v[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(up_v, e1)
        flat = q @ np.stack([e1, e2], axis=1)
        w2, v2 = np.linalg.eigh(flat.T @ flat / len(pts))
        vx = np.stack([e1, e2], axis=1) @ v2[:, 1]
        w = np.array([w2[1], w2[0], float(np.mean((q @ up_v) ** 2))])
    if np.mean((q @ vx) ** 3) < 0:
        vx = -vx
    vy = np.cross(vz, vx)
    axes = np.stack([vx, vy, vz], axis=1)
    local = q @ axes
    lo, hi = local.min(axis=0), local.max(axis=0)
    world_T_part = np.eye(4)
    world_T_part[:3, :3] = axes
    world_T_part[:3, 3] = centroid
    return PartFrame(
        centroid=centroid,
        axes=axes,
        eigenvalues=np.maximum(w, 0.0),
        world_T_part=world_T_part,
        obb_center=centroid + axes @ ((lo + hi) / 2.0),
        obb_extents=hi - lo,
    )
