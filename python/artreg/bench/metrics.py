"""Error metrics of the benchmarks (docs/architecture.md, Metrics).

- ADI (Hinterstoisser et al. 2012; the paper's Eq. for err_adi): for every model point moved
  by the true pose, the distance to the nearest model point moved by the estimate, averaged.
  Insensitive to symmetries, so a symmetric part is not penalised for a symmetric flip.
- Tracking error: the distance between the estimated part origin and the part-frame origin
  carried by the true motion, in the table plane (XY, the paper's) and in 3D.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["adi", "tracking_error"]


def _check_pose(T: np.ndarray, name: str) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{name} must be a finite (4, 4) pose, got shape {T.shape}")
    return T


def adi(model_points: np.ndarray, world_T_gt: np.ndarray, world_T_est: np.ndarray) -> float:
    """ADI error of one part, metres.

    err = mean_{p1 in O} min_{p2 in O} || (R_gt p1 + t_gt) - (R_est p2 + t_est) ||,
    computed with a kd-tree on the estimate-moved points (exact nearest neighbours).

    Parameters
    ----------
    model_points : (N, 3) array_like
        The part's model points O in the part frame.
    world_T_gt, world_T_est : (4, 4) array_like
        True and estimated ``world_T_part``.

    Returns
    -------
    float
        The ADI error in metres.
    """
    O = np.asarray(model_points, dtype=np.float64)
    if O.ndim != 2 or O.shape[1] != 3 or len(O) == 0:
        raise ValueError(f"model_points must have shape (N, 3) with N > 0, got {O.shape}")
    gt = _check_pose(world_T_gt, "world_T_gt")
    est = _check_pose(world_T_est, "world_T_est")
    moved_gt = O @ gt[:3, :3].T + gt[:3, 3]
    moved_est = O @ est[:3, :3].T + est[:3, 3]
    dist, _ = cKDTree(moved_est).query(moved_gt, k=1)
    return float(dist.mean())


def tracking_error(
    est_positions: np.ndarray, world_T_gt: np.ndarray, gt_T_part: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample distance of the estimated part origin from the truly moved part origin.

    e_k = || t_est,k - origin(world_T_gt,k * gt_T_part) ||.

    Parameters
    ----------
    est_positions : (K, 3) array_like
        Estimated part origins ``world_T_part[:3, 3]``, one per sample (5 Hz in the tables).
    world_T_gt : (K, 4, 4) array_like
        True pose of the body the part belongs to, per sample.
    gt_T_part : (4, 4) array_like, optional
        The part frame in that body's frame at t = 0 (identity when the part frame is it).

    Returns
    -------
    xy, xyz : (K,) float64
        Errors in the table plane and in 3D, metres.
    """
    est = np.asarray(est_positions, dtype=np.float64)
    gt = np.asarray(world_T_gt, dtype=np.float64)
    if est.ndim != 2 or est.shape[1] != 3:
        raise ValueError(f"est_positions must have shape (K, 3), got {est.shape}")
    if gt.shape != (len(est), 4, 4):
        raise ValueError(f"world_T_gt must have shape ({len(est)}, 4, 4), got {gt.shape}")
    off = np.eye(4) if gt_T_part is None else _check_pose(gt_T_part, "gt_T_part")
    origin = gt[:, :3, :3] @ off[:3, 3] + gt[:, :3, 3]
    d = est - origin
    return np.linalg.norm(d[:, :2], axis=1), np.linalg.norm(d, axis=1)
