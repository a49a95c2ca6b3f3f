"""Perception against the simulator's ground truth: the arm in view, and cuboid axes.

Arm: ``artreg.sim.scenes.random_scene(arm_touching=True)`` rests the tactile arm's pad on an
object's side and aims the wrist camera at it past the hand (the arm fills ~50k pixels).
Both arms' posed collision meshes are given to perception.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("artreg.sim")

from artreg.perception import fit_plane, robot_points_mask, segment, segment_frame
from artreg.sim import ObjectSpec, World
from artreg.sim.scenes import random_scene

ARM_SEEDS = range(6)


def _arm_scene(seed: int) -> dict:
    scene = random_scene(seed, arm_touching=True)
    try:
        world = scene.world
        frame = world.camera.capture()
        states = [arm.state() for arm in world.arms.values()]
        arm_ids = list(world.arm_body_ids.values())
        touched = scene.touched.body_id
    finally:
        scene.close()
    cloud = frame.to_point_cloud()
    truth = frame.object_ids[cloud.pixels[:, 0], cloud.pixels[:, 1]]
    on_arm, on_object = np.isin(truth, arm_ids), truth == touched
    viewpoint = frame.world_T_camera[:3, 3]
    plane = fit_plane(cloud.points[::4], viewpoint=viewpoint, seed=0)
    above = plane.signed_distance(cloud.points) > 0.006  # the object's points off the table
    removed = np.zeros(len(cloud), dtype=bool)
    removed[above] = robot_points_mask(cloud.points[above], states, viewpoint=viewpoint)
    remaining = above & ~removed
    labels = segment_frame(frame, states).labels[cloud.pixels[:, 0], cloud.pixels[:, 1]]
    in_parts = labels >= 0
    return {
        "arm_share_remaining": (remaining & on_arm).sum() / remaining.sum(),
        "object_kept": (on_object & remaining).sum() / (on_object & above).sum(),
        "arm_share_in_parts": (in_parts & on_arm).sum() / in_parts.sum(),
        "arm_points": int(on_arm.sum()),
    }


@pytest.fixture(scope="module")
def arm_results():
    return [_arm_scene(seed) for seed in ARM_SEEDS]


def test_arm_in_view_is_removed(arm_results):
    for r in arm_results:
        assert r["arm_points"] > 10000  # the arm is really in view
        assert r["arm_share_remaining"] <= 0.01, r
        assert r["arm_share_in_parts"] <= 0.01, r


def test_object_touched_by_the_arm_keeps_its_points(arm_results):
    for r in arm_results:
        assert r["object_kept"] >= 0.97, r


@pytest.mark.parametrize("yaw", np.linspace(-1.5, 1.5, 7))
def test_cuboid_axes_within_2_degrees_right_handed_and_up(yaw):
    with World(seed=int(10 * yaw) + 20, arms=False) as world:
        pose = np.eye(4)
        c, s = np.cos(yaw), np.sin(yaw)
        pose[:2, :2] = [[c, -s], [s, c]]
        pose[:3, 3] = (0.3 * s * 0.2, 0.02, 0.025)
        obj = world.add_object(ObjectSpec("cuboid", size=(0.16, 0.08, 0.05), color="blue"), pose)
        world.settle(0.3)
        parts = segment(world.camera.capture())
        truth = obj.base_pose()[:3, :3]
    assert len(parts) == 1
    axes = parts[0].axes
    for i in range(3):
        assert np.degrees(np.arccos(min(1.0, abs(axes[:, i] @ truth[:, i])))) < 2.0
    assert np.linalg.det(axes) == pytest.approx(1.0)
    assert axes[:, 2] @ np.array([0.0, 0.0, 1.0]) > 0.99  # away from the table (z = 0 up)
    np.testing.assert_allclose(parts[0].world_T_part[:3, :3], axes)
