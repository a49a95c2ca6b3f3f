"""Part frames from the principal axes of a part's points (paper Sec. 3.4.1, action execution).

The eigenvectors of the point covariance give the axes: major Vx along the part's length,
middle Vy across it, minor Vz normal to its visible surface. The frame is made right-handed
with Vz pointing away from the support plane (architecture: the object model's frame), its
origin at the centroid. The oriented bounding box is the extent of the points along the axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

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
    return part_frames(pts, np.array([0, len(pts)]), up, rest_angle=rest_angle)[0]


def part_frames(
    points: ArrayLike, starts: ArrayLike, up: ArrayLike, *, rest_angle: float = 30.0
) -> list[PartFrame]:
    """:func:`part_frame` of each of several parts at once (a few NumPy calls in all).

    Parameters
    ----------
    points : array_like, shape (N, 3)
        The parts' points, grouped: part g is ``points[starts[g]:starts[g + 1]]``.
    starts : array_like of int, shape (G + 1,)
        Increasing offsets from 0 to N, every part non-empty.
    up, rest_angle
        As for :func:`part_frame`.

    Returns
    -------
    list of PartFrame
        One per part, in order.
    """
    pts = as_points("points", points)
    st = np.asarray(starts)
    if (
        not np.issubdtype(st.dtype, np.integer)
        or st.ndim != 1
        or st.size < 2
        or st[0] != 0
        or st[-1] != len(pts)
        or (np.diff(st) <= 0).any()
    ):
        raise ValueError(f"starts must be increasing offsets from 0 to {len(pts)}, got {st}")
    up_v = as_vector3("up", up)
    norm = np.linalg.norm(up_v)
    if norm == 0:
        raise ValueError("up must be a non-zero vector")
    return _part_frames(pts, st, up_v / norm, rest_angle)


def _part_frames(pts, st, up_v, rest_angle) -> list[PartFrame]:
    """:func:`part_frames` of checked arguments (``up_v`` a unit vector)."""
    first = st[:-1]
    sizes = np.diff(st)
    counts = sizes.astype(np.float64)
    spans = list(pairwise(st.tolist()))
    centroid = np.add.reduceat(pts, first, axis=0) / counts[:, None]
    # (Repeating the parts' rows: a fancy index of a (G, 3) array by N rows costs ~10x.)
    q = pts - np.repeat(centroid, sizes, axis=0)
    # One small matrix product per part (a loop over the parts, not the points): cheaper
    # than any (N, 3, 3) temporary.
    cov = np.stack([q[a:b].T @ q[a:b] for a, b in spans]) / counts[:, None, None]
    w, v = np.linalg.eigh(cov)
    w, v = w[:, ::-1].copy(), v[:, :, ::-1].copy()
    vx, vz = v[:, :, 0], v[:, :, 2]
    vz[vz @ up_v < 0] *= -1.0
    rest = vz @ up_v >= np.cos(np.radians(rest_angle))
    if rest_angle <= 0:
        rest[:] = False
    if rest.any():
        vz[rest] = up_v
        # 2D principal axes in the plane: an orthonormal basis B = (e1, e2) of it, and the
        # covariance of the projected points, B^T C B.
        e1 = np.cross(up_v, [1.0, 0.0, 0.0] if abs(up_v[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        basis = np.stack([e1, np.cross(up_v, e1)], axis=1)
        w2, v2 = np.linalg.eigh(basis.T @ cov @ basis)
        vx[rest] = (v2[:, :, 1] @ basis.T)[rest]
        w[rest] = np.stack([w2[:, 1], w2[:, 0], cov @ up_v @ up_v], axis=1)[rest]
    along = np.einsum("ij,ij->i", q, np.repeat(vx, sizes, axis=0))
    vx[np.add.reduceat(along * along * along, first) < 0] *= -1.0
    vy = np.cross(vz, vx)
    axes = np.stack([vx, vy, vz], axis=2)
    local = np.concatenate([q[a:b] @ axes[g] for g, (a, b) in enumerate(spans)])
    lo, hi = np.minimum.reduceat(local, first, axis=0), np.maximum.reduceat(local, first, axis=0)
    out = []
    for g in range(len(first)):
        world_T_part = np.eye(4)
        world_T_part[:3, :3] = axes[g]
        world_T_part[:3, 3] = centroid[g]
        out.append(
            PartFrame(
                centroid=centroid[g],
                axes=axes[g],
                eigenvalues=np.maximum(w[g], 0.0),
                world_T_part=world_T_part,
                obb_center=centroid[g] + axes[g] @ ((lo[g] + hi[g]) / 2.0),
                obb_extents=hi[g] - lo[g],
            )
        )
    return out
