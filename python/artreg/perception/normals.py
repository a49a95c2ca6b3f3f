"""Surface normals by PCA over each point's k nearest neighbours, oriented to the camera.

The smallest eigenvector of the 3x3 neighbourhood covariance is the normal (as Open3D's
``estimate_normals`` and PCL's ``NormalEstimation``). ``numpy.linalg.eigh`` on a stack of
3x3 matrices costs ~3.5 us each on this machine; the Rust core
(``artreg._core.cloud_normals``) finds the eigenvalue in closed form (Smith 1961,
trigonometric solution of the characteristic cubic) and the eigenvector as the longest cross
product of two rows of ``C - lambda I``, ~0.2 us a point (a vectorised NumPy version of the
same cost ~0.8 us: its (N, k, 3) temporaries).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg._core import cloud_normals
from artreg.perception._checks import as_matching, as_points, as_vector3


def estimate_normals(
    points: ArrayLike,
    neighbours: ArrayLike,
    viewpoint: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normals and surface variation from given k-nearest-neighbour indices.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        The cloud.
    neighbours : array_like of int, shape (N, k)
        Indices of each point's k nearest neighbours (itself included), e.g. from
        ``scipy.spatial.cKDTree.query``; k >= 3.
    viewpoint : array_like, shape (3,)
        Camera position: each normal is flipped to face it.

    Returns
    -------
    normals : ndarray, shape (N, 3)
        Unit normals facing the viewpoint.
    curvature : ndarray, shape (N,)
        Surface variation lambda_min / (lambda_0 + lambda_1 + lambda_2) (0 on a plane).
    """
    pts = as_points("points", points)
    nb = np.asarray(neighbours)
    if not np.issubdtype(nb.dtype, np.integer):
        raise TypeError(f"neighbours must be an integer array, got dtype {nb.dtype}")
    if nb.ndim != 2 or nb.shape[0] != pts.shape[0] or nb.shape[1] < 3:
        raise ValueError(f"neighbours must have shape ({pts.shape[0]}, k >= 3), got {nb.shape}")
    if nb.min() < 0 or nb.max() >= pts.shape[0]:
        raise ValueError("neighbours must index into points")
    view = as_vector3("viewpoint", viewpoint)
    return cloud_normals(pts, nb.astype(np.int64, copy=False), view)


def orient_towards(
    normals: ArrayLike, points: ArrayLike, viewpoint: ArrayLike
) -> NDArray[np.float64]:
    """Copy of ``normals`` (N, 3) with each flipped to face ``viewpoint`` from its point."""
    pts = as_points("points", points)
    nrm = as_matching("normals", normals, pts.shape[0], 3)
    view = as_vector3("viewpoint", viewpoint)
    flip = np.einsum("ij,ij->i", nrm, view - pts) < 0
    nrm[flip] *= -1.0
    return nrm
