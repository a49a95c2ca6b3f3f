"""RANSAC support-plane fit and removal (paper Sec. 3.4.1, first step).

The table is the dominant plane in view; every point within ``distance_threshold`` of it is
an inlier and removed, and so is everything on its far side (floor beyond the table edge),
since objects rest on the near side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg._core import plane_inlier_counts
from artreg.perception._checks import as_points, as_vector3, positive, positive_int


@dataclass(frozen=True)
class Plane:
    """A plane ``normal . x + d = 0`` (the paper's ``ax + by + cz + d = 0``).

    Attributes
    ----------
    normal : ndarray, shape (3,)
        Unit normal, pointing towards the camera (the side the objects are on).
    d : float
        Offset, so that ``signed_distance(x) = normal . x + d``.
    inliers : ndarray of bool, shape (N,)
        Points within the distance threshold of the plane.
    """

    normal: NDArray[np.float64]
    d: float
    inliers: NDArray[np.bool_]

    def signed_distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance of ``points`` (N, 3) to the plane, positive on the camera side."""
        pts = as_points("points", points, allow_empty=True)
        return pts @ self.normal + self.d


def _plane_from_triplets(p0, p1, p2):
    # Cross product of two edges gives every candidate's normal at once (no loop over trials).
    n = np.cross(p1 - p0, p2 - p0)
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-12
    n[ok] /= norm[ok, None]
    d = -np.einsum("ij,ij->i", n, p0)
    return n, d, ok


def fit_plane(
    points: ArrayLike,
    *,
    distance_threshold: float = 0.008,
    iterations: int = 200,
    sample_size: int = 4000,
    viewpoint: ArrayLike | None = None,
    seed: int = 0,
) -> Plane:
    """Fit the dominant plane by RANSAC and refine it by least squares on its inliers.

    Hypotheses are scored on a random subsample of ``sample_size`` points (all trials in one
    Rust pass), the best one is refined with an SVD fit to its inliers among all points.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Scene points (world frame), N >= 3.
    distance_threshold : float
        Inlier distance in metres.
    iterations : int
        Number of RANSAC hypotheses.
    sample_size : int
        Number of points the hypotheses are scored on.
    viewpoint : array_like, shape (3,), optional
        Camera position; the normal is oriented towards it. Without it the normal is
        oriented so that the majority of the non-inlier points lie on its positive side.
    seed : int
        Seed of the random generator (the fit is deterministic for a seed).

    Returns
    -------
    Plane
        Normal (towards the camera), offset and the inlier mask over ``points``.

    Raises
    ------
    ValueError
        If fewer than 3 points are given or no non-degenerate plane exists.
    """
    pts = as_points("points", points)
    if pts.shape[0] < 3:
        raise ValueError(f"points must hold at least 3 points, got {pts.shape[0]}")
    thr = positive("distance_threshold", distance_threshold)
    iterations = positive_int("iterations", iterations)
    sample_size = positive_int("sample_size", sample_size)
    view = None if viewpoint is None else as_vector3("viewpoint", viewpoint)

    rng = np.random.default_rng(seed)
    n_pts = pts.shape[0]
    sub = pts if n_pts <= sample_size else pts[rng.choice(n_pts, sample_size, replace=False)]
    idx = rng.integers(0, sub.shape[0], size=(iterations, 3))
    normals, offsets, ok = _plane_from_triplets(sub[idx[:, 0]], sub[idx[:, 1]], sub[idx[:, 2]])
    if not ok.any():
        raise ValueError("points are degenerate (collinear or coincident): no plane fits")
    # Every hypothesis scored on the whole subsample in one Rust pass (a NumPy (sample,
    # iterations) distance matrix cost ~5x more: 3.2 MB of temporaries per frame).
    counts = np.full(len(normals), -1, dtype=np.int64)
    counts[ok] = plane_inlier_counts(sub, normals[ok], offsets[ok], thr)
    best = int(np.argmax(counts))
    normal, d = normals[best], offsets[best]

    # Two refinement rounds: the least-squares plane of the inliers moves the inlier set.
    for _ in range(2):
        inl = np.abs(pts @ normal + d) < thr
        if inl.sum() < 3:
            break
        q = pts[inl]
        c = q.mean(axis=0)
        # Smallest eigenvector of the 3x3 scatter: the least-squares normal, at a fraction of
        # the cost of an SVD of the (N, 3) inlier matrix.
        _, vecs = np.linalg.eigh((q - c).T @ (q - c))
        normal = vecs[:, 0]
        d = -float(normal @ c)
    inliers = np.abs(pts @ normal + d) < thr

    if view is not None:
        flip = normal @ view + d < 0.0
    else:
        s = pts[~inliers] @ normal + d
        flip = s.size > 0 and np.count_nonzero(s > 0) < np.count_nonzero(s < 0)
    if flip:
        normal, d = -normal, -d
    return Plane(normal=np.array(normal, dtype=np.float64), d=float(d), inliers=inliers)


def above_plane_mask(
    points: ArrayLike, plane: Plane, *, min_height: float, max_height: float = np.inf
) -> NDArray[np.bool_]:
    """Points strictly on the camera side of ``plane``, between the two heights (metres).

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Points to test.
    plane : Plane
        The support plane.
    min_height : float
        Points closer to the plane than this (its inliers and the noise band) are dropped.
    max_height : float
        Points higher than this above the plane are dropped.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    h = plane.signed_distance(points)
    return (h > min_height) & (h < max_height)
