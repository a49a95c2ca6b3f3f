"""Goal capture: a part's model registered onto its goal segment gives the true goal pose."""

from __future__ import annotations

import numpy as np
import pytest

from artreg import Tracker, se3
from artreg.control.goal import goal_poses, register_goal


def _top_and_sides(rng, size=(0.12, 0.06, 0.04), n=800):
    """Points on the top and two visible sides of a box resting on z = 0."""
    half = np.array(size) / 2

    def face(axis, value, count):
        p = rng.uniform(-half, half, (count, 3)) + np.array([0.0, 0.0, half[2]])
        p[:, axis] = value
        return p

    return np.vstack([face(2, size[2], n), face(1, -half[1], n // 3), face(0, half[0], n // 3)])


def _move(points, yaw_deg, xy):
    T = se3.exp(np.r_[xy[0], xy[1], 0.0, 0.0, 0.0, np.radians(yaw_deg)])
    T[:3, 3] = [xy[0], xy[1], 0.0]
    return points @ T[:3, :3].T + T[:3, 3], T


@pytest.mark.parametrize("flip", [0.0, 180.0])
def test_the_model_lands_on_the_goal_whatever_the_segment_frame_says(flip):
    rng = np.random.default_rng(3)
    points = _top_and_sides(rng)
    tracker = Tracker.from_segment(points, support_height=0.0)
    start = tracker.world_T_part
    goal_points, M = _move(points, 25.0, (0.08, -0.05))
    true_goal = M @ start
    # The goal segment's principal axes may point either way: a 180 deg turn of the truth.
    guess = true_goal @ se3.exp(np.r_[0.004, -0.003, 0.0, 0.0, 0.0, np.radians(flip + 3.0)])
    fit = register_goal(tracker, goal_points, guess)
    assert np.linalg.norm(fit.world_T_part[:2, 3] - true_goal[:2, 3]) < 0.002
    dyaw = se3.log(se3.inverse(true_goal) @ fit.world_T_part)[5]
    assert abs(np.degrees(dyaw)) < 1.0
    assert fit.inlier_fraction > 0.9
    np.testing.assert_allclose(tracker.world_T_part, start)  # the tracker's own state is kept


def test_the_mapping_must_cover_every_part_once():
    rng = np.random.default_rng(4)
    tracker = Tracker.from_segment(_top_and_sides(rng), support_height=0.0)
    with pytest.raises(ValueError, match="mapping"):
        goal_poses([tracker], [], {0: 1})
    with pytest.raises(TypeError, match="tracker"):
        register_goal("model", np.zeros((5, 3)), np.eye(4))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="goal_points"):
        register_goal(tracker, np.zeros((2, 3)), np.eye(4))
