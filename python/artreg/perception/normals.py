"""Surface normals by PCA over each point's k nearest neighbours, oriented to the camera.

The smallest eigenvector of the 3x3 neighbourhood covariance is the normal (as Open3D's
``estimate_normals`` and PCL's ``NormalEstimation``). ``numpy.linalg.eigh`` on a stack of
3x3 matrices costs ~3.5 us each on this machine, so the eigenvalue is found in closed form
(Smith 1961, trigonometric solution of the characteristic cubic) and the eigenvector as the
longest cross product of two rows of ``C - lambda I``: one vectorised pass, no Python loop.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.perception._checks import as_matching, as_points, as_vector3


def smallest_eigenvectors(
    cov: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Smallest eigenvalue and its unit eigenvector of each symmetric 3x3 matrix.

    Parameters
    ----------
    cov : ndarray, shape (N, 3, 3)
        Symmetric positive semi-definite matrices.

    Returns
    -------
    eigenvalues : ndarray, shape (N,)
    eigenvectors : ndarray, shape (N, 3)
        Unit vectors; for an isotropic matrix (no preferred direction) the z axis.
    """
    c = np.asarray(cov, dtype=np.float64)
    if c.ndim != 3 or c.shape[1:] != (3, 3):
        raise ValueError(f"cov must have shape (n, 3, 3), got {c.shape}")
    m = np.trace(c, axis1=1, axis2=2) / 3.0
    k = c - m[:, None, None] * np.eye(3)
    p = np.sqrt(np.einsum("nij,nij->n", k, k) / 6.0)
    safe_p = np.where(p > 0, p, 1.0)
    b = k / safe_p[:, None, None]
    # The determinant written out: LAPACK's batched LU costs ~5x more on 3x3 matrices.
    det = (
        b[:, 0, 0] * (b[:, 1, 1] * b[:, 2, 2] - b[:, 1, 2] * b[:, 2, 1])
        - b[:, 0, 1] * (b[:, 1, 0] * b[:, 2, 2] - b[:, 1, 2] * b[:, 2, 0])
        + b[:, 0, 2] * (b[:, 1, 0] * b[:, 2, 1] - b[:, 1, 1] * b[:, 2, 0])
    )
    r = np.clip(det / 2.0, -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    # The three roots are m + 2p cos(phi + 2 pi j / 3); j = 1 gives the smallest.
    lam = m + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    a = c - lam[:, None, None] * np.eye(3)
    crosses = np.stack(
        [np.cross(a[:, 0], a[:, 1]), np.cross(a[:, 0], a[:, 2]), np.cross(a[:, 1], a[:, 2])],
        axis=1,
    )
    norms = np.linalg.norm(crosses, axis=2)
    best = np.argmax(norms, axis=1)
    vec = crosses[np.arange(len(c)), best]
    nrm = norms[np.arange(len(c)), best]
    ok = nrm > 1e-30
    vec[ok] /= nrm[ok, None]
    vec[~ok] = (0.0, 0.0, 1.0)
    return lam, vec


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
    q = pts[nb]
    q = q - q.mean(axis=1, keepdims=True)
    # A batched matmul, ~3x faster than the equivalent einsum ("nki,nkj->nij").
    cov = np.matmul(q.transpose(0, 2, 1), q) / nb.shape[1]
    lam, normals = smallest_eigenvectors(cov)
    flip = np.einsum("ij,ij->i", normals, view - pts) < 0
    normals[flip] *= -1.0
    trace = np.trace(cov, axis1=1, axis2=2)
    curvature = np.where(trace > 0, lam / np.where(trace > 0, trace, 1.0), 0.0)
    return normals, np.clip(curvature, 0.0, 1.0 / 3.0)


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
