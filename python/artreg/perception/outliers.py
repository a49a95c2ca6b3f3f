"""Statistical outlier removal (paper Sec. 3.4.1, third step).

A point is an outlier when its mean distance to its k nearest neighbours exceeds the cloud's
mean of that quantity by more than ``std_ratio`` standard deviations (the PCL / Open3D
``StatisticalOutlierRemoval`` rule), computed here with one vectorised kd-tree query.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from artreg.perception._checks import as_points, positive, positive_int


def statistical_inliers(
    points: ArrayLike,
    *,
    k: int = 12,
    std_ratio: float = 2.5,
    tree: cKDTree | None = None,
    workers: int = 1,
) -> NDArray[np.bool_]:
    """Mask of the points that are not statistical outliers.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        The cloud.
    k : int
        Neighbours per point (excluding the point itself).
    std_ratio : float
        Threshold in standard deviations of the mean neighbour distance.
    tree : scipy.spatial.cKDTree, optional
        A tree already built on ``points`` (reused, not rebuilt).
    workers : int
        Threads for the kd-tree query (-1: all cores).

    Returns
    -------
    ndarray of bool, shape (N,)
        True for points kept. A cloud with at most ``k`` points is kept whole.
    """
    pts = as_points("points", points, allow_empty=True)
    k = positive_int("k", k)
    std_ratio = positive("std_ratio", std_ratio)
    n = pts.shape[0]
    if n <= k:
        return np.ones(n, dtype=bool)
    if tree is None:
        tree = cKDTree(pts)
    elif tree.n != n:
        raise ValueError(f"tree holds {tree.n} points but points has {n}")
    dist, _ = tree.query(pts, k=k + 1, workers=workers)
    return inliers_from_distances(dist[:, 1:], std_ratio)


def inliers_from_distances(distances: NDArray[np.float64], std_ratio: float) -> NDArray[np.bool_]:
    """The statistical rule on precomputed neighbour distances (N, k), self excluded.

    For callers that already queried the kd-tree (the segmentation reuses its neighbour graph).
    """
    mean_d = np.asarray(distances, dtype=np.float64).mean(axis=1)
    return mean_d <= mean_d.mean() + std_ratio * mean_d.std()
