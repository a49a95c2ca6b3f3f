"""Tactile pads: forces against the finger motors and Newton, positions against geometry."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from artreg.sim import ObjectSpec, World

# Fingers point down and close along world x (tool y = world x).
DOWN_X = np.column_stack([(0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, -1.0)])
CENTRE = np.array([0.1, -0.1])


def _pose(R, xyz):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = xyz
    return T


def _grasp(world, obj_xy, height, force, offset_y=0.0):
    """Open, come down beside the object, close until the pads touch."""
    arm = world.arms["tactile"]
    arm.open_gripper()
    target = _pose(DOWN_X, (obj_xy[0], obj_xy[1] + offset_y, height))
    above = target.copy()
    above[2, 3] += 0.1
    assert arm.teleport(above)
    assert arm.move_linear(target, speed=0.1, stop="unexpected_contact").reached
    assert arm.close_until_contact(max_force=force)
    return arm


def _pad_forces_world(pad, reading):
    R = pad.world_T_pad()[:3, :3]
    f = reading.forces
    return -f[:, :1] * R[:, 0] + f[:, 1:2] * R[:, 1] + f[:, 2:3] * R[:, 2]


@pytest.fixture(scope="module")
def grasped_box():
    world = World(seed=0, depth_noise=None)
    box = world.add_object(
        ObjectSpec("cube", size=(0.05, 0.05, 0.05)), _pose(np.eye(3), (*CENTRE, 0.025))
    )
    arm = _grasp(world, CENTRE, 0.028, force=12.0)
    world.step(0.3)
    yield world, box, arm
    world.close()


def test_normal_forces_match_the_finger_joint_forces(grasped_box):
    world, _, arm = grasped_box
    for pad, joint in zip(world.tactile, arm.finger_joints, strict=True):
        reading = pad.read()
        motor = abs(p.getJointState(arm.body_id, joint, physicsClientId=world.client)[3])
        assert reading.in_contact
        assert motor == pytest.approx(12.0, rel=0.01)
        assert reading.forces[:, 0].sum() == pytest.approx(motor, rel=0.05)


def test_contact_positions_lie_on_the_pad_and_on_the_box(grasped_box):
    world, box, arm = grasped_box
    T = box.link_poses()[-1]
    for pad, joint in zip(world.tactile, arm.finger_joints, strict=True):
        active = pad.read().contact_points(0.2)
        assert len(active) >= 1
        # Pad: the finger box's inner face is the plane y = 0 of the finger link frame.
        finger = arm.link_pose(joint)
        in_finger = (active - finger[:3, 3]) @ finger[:3, :3]
        np.testing.assert_allclose(in_finger[:, 1], 0.0, atol=1e-6)
        # Box: on one of its x faces (fingers close along x), within the 5 cm face.
        local = (active - T[:3, 3]) @ T[:3, :3]
        assert np.all(np.abs(np.abs(local[:, 0]) - 0.025) < 1.5e-3)
        assert np.all(np.abs(local[:, 1:]) <= 0.025 + 1e-3)


def test_lifted_box_weight_appears_as_shear(grasped_box):
    world, box, arm = grasped_box
    lift = arm.ee_pose()
    lift[2, 3] += 0.05
    assert arm.move_linear(lift, speed=0.05, stop="contact_lost").reached
    world.step(0.3)
    assert box.base_pose()[2, 3] > 0.06  # off the table
    total = sum(_pad_forces_world(pad, pad.read()).sum(axis=0) for pad in world.tactile)
    mass = p.getDynamicsInfo(box.body_id, -1, physicsClientId=world.client)[0]
    # Newton: the pads carry the box's weight, and the two squeezes cancel.
    np.testing.assert_allclose(total, [0.0, 0.0, -mass * 9.81], atol=0.05 * mass * 9.81)


def test_a_contact_moved_along_the_pad_moves_the_active_taxels():
    shifts, active_sets = [], []
    for offset in (-0.006, 0.006):
        with World(seed=0, depth_noise=None) as world:
            bar = world.add_object(
                ObjectSpec("cuboid", size=(0.05, 0.02, 0.04)), _pose(np.eye(3), (*CENTRE, 0.02))
            )
            _grasp(world, CENTRE, 0.028, force=10.0, offset_y=offset)
            pad = world.tactile[0]
            reading = pad.read()
            T_bar = bar.base_pose()
            T_pad = pad.world_T_pad()
        active = reading.forces[:, 0] > 0.05
        # Geometric truth: the taxels over the bar's 2 cm x 4 cm side face (1 mm margin).
        local = (reading.positions - T_bar[:3, 3]) @ T_bar[:3, :3]
        inside = (np.abs(local[:, 1]) < 0.01 - 1e-3) & (np.abs(local[:, 2]) < 0.02 - 1e-3)
        outside = (np.abs(local[:, 1]) > 0.01 + 1e-3) | (np.abs(local[:, 2]) > 0.02 + 1e-3)
        assert np.all(active[inside]) and not np.any(active[outside])
        assert reading.forces[:, 0].sum() == pytest.approx(10.0, rel=0.05)
        centre = reading.positions[active].mean(axis=0)
        shifts.append((centre - T_pad[:3, 3]) @ T_pad[:3, :3])
        active_sets.append(frozenset(np.flatnonzero(active)))
    moved = shifts[1] - shifts[0]
    # The gripper moved 12 mm along world y (the pads' axis2); the contact moved on the pad by
    # that much, quantised to the 7.5 mm taxel pitch, and not along the other axis.
    assert 0.0075 - 1e-3 <= abs(moved[2]) <= 0.012 + 0.00375
    assert abs(moved[1]) < 1e-3
    assert active_sets[0] != active_sets[1]


def test_an_untouched_pad_reads_nothing():
    with World(seed=0) as world:
        reading = world.tactile[1].read()
    assert reading.forces.shape == (24, 3) and not reading.in_contact
    assert np.all(reading.forces == 0.0)
    assert world.tactile[0].num_taxels == 16
