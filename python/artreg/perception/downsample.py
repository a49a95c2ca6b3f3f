"""Voxel downsampling that keeps the index of every kept point.

Region growing cost grows with the number of points, while a 640x480 view of a table top
holds several samples per square millimetre; one representative per voxel keeps the shape.
Returning indices (not new points) keeps each representative's pixel, so labels found on
the downsampled cloud can be carried back to the full-resolution mask.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.perception._checks import as_points, positive


def voxel_groups(points: ArrayLike, voxel_size: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """One representative point per occupied voxel, and each point's voxel.

    The representative is the point nearest the voxel's centroid (a real measured point,
    with a real pixel).

    Parameters
    ----------
    points : array_like, shape (N, 3)
        The cloud.
    voxel_size : float
        Edge of the cubic voxel in metres.

    Returns
    -------
    representatives : ndarray of intp, shape (M,)
        Indices into ``points`` of the representatives, in voxel order.
    group : ndarray of intp, shape (N,)
        Voxel index (into ``representatives``) of every point.
    """
    pts = as_points("points", points, allow_empty=True)
    size = positive("voxel_size", voxel_size)
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    inverse = voxel_index(pts, size)
    centroids = group_means(pts, inverse)
    d2 = ((pts - centroids[inverse]) ** 2).sum(axis=1)
    # Sort by (voxel, distance): the first row of each voxel is its representative.
    order = np.lexsort((d2, inverse))
    first = np.ones(order.size, dtype=bool)
    first[1:] = inverse[order[1:]] != inverse[order[:-1]]
    return order[first].astype(np.intp), inverse.astype(np.intp)


def group_means(values: ArrayLike, group: ArrayLike) -> NDArray[np.float64]:
    """Mean of the rows of ``values`` (N, C) per group index ``group`` (N,), shape (G, C).

    ``np.bincount`` per column: far faster than ``np.add.at`` for scattered sums.
    """
    v = np.asarray(values, dtype=np.float64)
    g = np.asarray(group)
    if v.ndim != 2 or g.shape != (v.shape[0],):
        raise ValueError(f"values (n, c) and group (n,) must match, got {v.shape}, {g.shape}")
    n = int(g.max()) + 1 if g.size else 0
    counts = np.maximum(np.bincount(g, minlength=n), 1).astype(np.float64)
    sums = np.stack([np.bincount(g, weights=v[:, c], minlength=n) for c in range(v.shape[1])], 1)
    return sums / counts[:, None]


def voxel_index(points: ArrayLike, voxel_size: float) -> NDArray[np.intp]:
    """Voxel index (0..M-1, in key order) of every point of ``points`` (N, 3)."""
    pts = as_points("points", points, allow_empty=True)
    size = positive("voxel_size", voxel_size)
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    keys = np.floor((pts - pts.min(axis=0)) / size).astype(np.int64)
    # One integer key per voxel (21 bits per axis covers 2 km at 1 mm voxels).
    key = (keys[:, 0] << 42) | (keys[:, 1] << 21) | keys[:, 2]
    _, inverse = np.unique(key, return_inverse=True)
    return inverse.astype(np.intp)
