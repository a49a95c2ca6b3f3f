"""Pose conversions of the simulator (`artreg.sim._geometry`) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from artreg.robots.types import as_pose
from artreg.sim._geometry import pose_from_pq


@pytest.mark.parametrize("scale", [1.0 - 3e-6, 1.0 + 3e-6, 0.5, 2.0])
def test_a_quaternion_off_unit_norm_gives_the_rotation_of_its_direction(scale: float) -> None:
    # pybullet's quaternions are unit to float32 precision only; a norm 3e-6 off used to give
    # a matrix that `as_pose` refused (R^T R off by 6e-6 > 1e-6).
    rng = np.random.default_rng(7)
    for q in Rotation.random(20, random_state=rng).as_quat():
        T = pose_from_pq([0.1, -0.2, 0.3], q * scale)
        np.testing.assert_allclose(T[:3, :3], Rotation.from_quat(q).as_matrix(), atol=1e-12)
        as_pose(T, "T")  # accepted as a rigid transform


def test_a_zero_or_non_finite_quaternion_is_refused() -> None:
    for q in ([0.0, 0.0, 0.0, 0.0], [np.nan, 0.0, 0.0, 1.0], [np.inf, 0.0, 0.0, 1.0]):
        with pytest.raises(ValueError, match="quat"):
            pose_from_pq([0.0, 0.0, 0.0], q)
