"""ADI and tracking error against brute force and hand-computed truth."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from artreg.bench.metrics import adi, tracking_error


def _pose(rng: np.random.Generator, t_scale: float = 0.3) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = rng.normal(0.0, t_scale, 3)
    return T


def _adi_brute(points: np.ndarray, gt: np.ndarray, est: np.ndarray) -> float:
    """The paper's err_adi by its definition: all pairs, O(N^2)."""
    a = points @ gt[:3, :3].T + gt[:3, 3]
    b = points @ est[:3, :3].T + est[:3, 3]
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return float(d.min(axis=1).mean())


@pytest.mark.parametrize("seed", range(6))
def test_adi_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.normal(0.0, [0.3, 0.1, 0.05], (400, 3))
    gt, est = _pose(rng), _pose(rng)
    # Also a near-miss estimate, where most nearest neighbours are not the point itself.
    near = gt @ _pose(rng, 0.005) if seed % 2 else gt
    for e in (est, near):
        assert adi(pts, gt, e) == pytest.approx(_adi_brute(pts, gt, e), rel=1e-12, abs=1e-15)


def test_adi_is_zero_at_the_truth_and_blind_to_symmetry() -> None:
    rng = np.random.default_rng(1)
    gt = _pose(rng)
    # A square of points is symmetric under a quarter turn about z: ADI must not see it.
    g = np.linspace(-0.5, 0.5, 21)
    square = np.array([[x, y, 0.0] for x in g for y in g])
    quarter = np.eye(4)
    quarter[:3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    assert adi(square, gt, gt) == 0.0
    assert adi(square, gt, gt @ quarter) == pytest.approx(0.0, abs=1e-12)
    # A pure translation of d along the normal moves every point by d.
    shift = np.eye(4)
    shift[2, 3] = 0.01
    assert adi(square, gt, gt @ shift) == pytest.approx(0.01, rel=1e-12)


def test_adi_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="model_points"):
        adi(np.zeros((5, 2)), np.eye(4), np.eye(4))
    with pytest.raises(ValueError, match="world_T_est"):
        adi(np.zeros((5, 3)), np.eye(4), np.eye(3))
    with pytest.raises(ValueError, match="world_T_gt"):
        adi(np.zeros((5, 3)), np.full((4, 4), np.nan), np.eye(4))


def test_tracking_error_against_hand_computed() -> None:
    gt = np.repeat(np.eye(4)[None], 2, axis=0)
    gt[1, :3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    gt[1, :3, 3] = [1.0, 0.0, 0.0]
    off = np.eye(4)
    off[:3, 3] = [0.1, 0.0, 0.0]  # part origin 10 cm along the body's x
    # truth: (0.1, 0, 0) then (1, 0.1, 0); estimates off by (0, 0, 0.02) and (0.03, 0.04, 0)
    est = np.array([[0.1, 0.0, 0.02], [1.03, 0.14, 0.0]])
    xy, xyz = tracking_error(est, gt, off)
    np.testing.assert_allclose(xy, [0.0, 0.05], atol=1e-12)
    np.testing.assert_allclose(xyz, [0.02, 0.05], atol=1e-12)
    with pytest.raises(ValueError, match="world_T_gt"):
        tracking_error(est, gt[:1], off)
