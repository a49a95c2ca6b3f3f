"""Simulated arms: posed meshes match what the camera sees; moves are straight lines."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from artreg.robots import Arm, Camera, TactileSensor
from artreg.sim import AZURE_KINECT, World
from artreg.sim._geometry import look_at


def test_sim_parts_implement_the_robot_protocols():
    with World(seed=0) as world:
        assert isinstance(world.camera, Camera)
        assert all(isinstance(a, Arm) for a in world.arms.values())
        assert all(isinstance(t, TactileSensor) for t in world.tactile)
        assert isinstance(world.free_camera(np.eye(4)), Camera)


def test_arm_meshes_cover_the_arm_pixels():
    o3d = pytest.importorskip("open3d")  # the perception extra; CI installs it
    with World(seed=0, depth_noise=None) as world:
        arm = world.arms["tactile"]
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([(0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, -1.0)])
        pose[:3, 3] = (0.1, -0.1, 0.12)
        assert arm.teleport(pose)
        cam = world.free_camera(
            look_at((0.45, 0.25, 0.45), (0.1, -0.2, 0.15)), AZURE_KINECT.scaled(0.5)
        )
        frame, truth = cam.capture_with_truth()
        state = arm.state()
    pts, pix = frame.camera_points()
    T = frame.world_T_camera
    pts = pts @ T[:3, :3].T + T[:3, 3]
    on_arm = truth.object_ids[pix[:, 0], pix[:, 1]] == arm.body_id
    assert on_arm.sum() > 2000
    scene = o3d.t.geometry.RaycastingScene()
    for mesh in state.link_meshes:
        scene.add_triangles(mesh.vertices.astype(np.float32), mesh.faces.astype(np.uint32))
    dist = scene.compute_distance(o3d.core.Tensor(pts[on_arm].astype(np.float32))).numpy()
    # The arm is drawn with its collision meshes, so every arm pixel lies on a posed mesh.
    assert np.median(dist) < 1e-4 and np.percentile(dist, 99) < 1e-3
    assert state.joint_positions.shape == (9,) and len(state.link_poses) == len(state.link_meshes)


def test_move_linear_follows_a_straight_line():
    with World(seed=0) as world:
        arm = world.arms["tactile"]
        start = np.eye(4)
        start[:3, :3] = np.diag([1.0, -1.0, -1.0])
        start[:3, 3] = (0.15, -0.15, 0.2)
        assert arm.teleport(start)
        target = start.copy()
        target[:3, 3] = (-0.05, 0.05, 0.1)
        trace = []

        def record(a):
            trace.append(a.ee_pose()[:3, 3])
            return False

        result = arm.move_linear(target, speed=0.1, stop=record)
    assert result.reached and result.stopped_by is None
    np.testing.assert_allclose(result.world_T_ee[:3, 3], target[:3, 3], atol=2e-3)
    line = target[:3, 3] - start[:3, 3]
    rel = np.array(trace) - start[:3, 3]
    off_line = np.linalg.norm(rel - np.outer(rel @ line / (line @ line), line), axis=1)
    assert len(trace) > 20 and off_line.max() < 3e-3
    # Duration matches the commanded speed (distance / speed, plus settling).
    assert result.duration == pytest.approx(np.linalg.norm(line) / 0.1, rel=0.2)


def test_unexpected_contact_stops_a_descent_onto_the_table():
    with World(seed=0) as world:
        arm = world.arms["tactile"]
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = (0.1, -0.1, 0.1)
        assert arm.teleport(T)
        down = T.copy()
        down[2, 3] = -0.05  # through the table
        result = arm.move_linear(down, speed=0.1, stop="unexpected_contact")
        tip_z = min(arm.link_pose(j)[2, 3] for j in arm.finger_joints)
    assert not result.reached and result.stopped_by == "unexpected_contact"
    assert 0.0 < result.world_T_ee[2, 3] < 0.05 and tip_z > 0.0


def test_reachable_asks_without_moving_and_torques_carry_gravity():
    with World(seed=0) as world:
        arm = world.arms["tactile"]
        q = arm.joint_positions()
        near = np.eye(4)
        near[:3, :3] = np.diag([1.0, -1.0, -1.0])
        near[:3, 3] = (0.2, -0.1, 0.1)
        far = near.copy()
        far[:3, 3] = (-0.6, 0.3, 0.1)  # 1.1 m from the base: beyond a Panda's 0.855 m reach
        assert arm.reachable(near) and not arm.reachable(far)
        np.testing.assert_allclose(arm.joint_positions(), q, atol=1e-9)
        world.step(0.5)
        torques = arm.joint_torques()
        # At rest the motors carry gravity: compare with pybullet's inverse dynamics.
        q = arm.joint_positions().tolist()
        gravity = p.calculateInverseDynamics(
            arm.body_id, q, [0.0] * 9, [0.0] * 9, physicsClientId=world.client
        )
    assert torques.shape == (9,)
    np.testing.assert_allclose(torques[:7], gravity[:7], rtol=0.05, atol=0.05)
    assert np.abs(gravity[:7]).max() > 1.0  # the comparison is not of near-zeros


def test_reachable_poses_are_found_from_any_configuration():
    """pybullet's IK is local; the free-space move's IK restarts from HOME (its base joint
    turned), so a pose IK reaches from HOME is found from any configuration within the
    joint limits. Measured: the local IK alone from the same configurations, 13 of 40."""
    from artreg.sim.arms import HOME

    rng = np.random.default_rng(0)
    with World(seed=0) as world:
        arm = world.arms["tactile"]
        found = 0
        for _ in range(20):
            a = rng.uniform(-np.pi, np.pi)
            T = np.eye(4)
            T[:3, :3] = np.diag([1.0, -1.0, -1.0]) @ np.array(
                [[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]]
            )
            T[:3, 3] = rng.uniform([-0.15, -0.15, 0.05], [0.15, 0.15, 0.2])
            arm.reset_joints(list(HOME))
            assert arm.teleport(T, tol=2e-3)  # reachable: IK from HOME gets there
            q = [rng.uniform(lo, hi) for lo, hi in zip(arm._lower, arm._upper, strict=True)]
            arm.reset_joints(q)
            found += arm.reachable(T, tol=2e-3)
            np.testing.assert_allclose(arm.joint_positions()[:7], q, atol=1e-9)
        assert found == 20
