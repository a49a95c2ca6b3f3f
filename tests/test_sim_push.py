"""Pushes and hold-pulls in the simulated world move objects as their joints dictate."""

from __future__ import annotations

import numpy as np
import pytest

from artreg.sim import ObjectSpec, PairSpec, World

Y = np.array([0.0, 1.0, 0.0])
# Tool pointing down, closing along world y (for grasping across a part's width).
DOWN_Y = np.column_stack([(-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0)])
PART = (0.12, 0.06, 0.04)


def _at(xyz, R=None):
    T = np.eye(4)
    T[:3, :3] = np.eye(3) if R is None else R
    T[:3, 3] = xyz
    return T


def _yaw(T):
    return float(np.degrees(np.arctan2(T[1, 0], T[0, 0])))


def _push(world, point, direction, distance):
    """Put the left pad 1.5 cm before `point`, then push `distance` past it along `direction`."""
    arm = world.arms["tactile"]
    arm.open_gripper()
    start = arm.pad_pose(np.asarray(point) - 0.015 * direction, direction)
    above = start.copy()
    above[2, 3] += 0.12
    assert arm.teleport(above)
    assert arm.move_linear(start, speed=0.1, stop="unexpected_contact").reached
    end = start.copy()
    end[:3, 3] += (distance + 0.015) * direction
    result = arm.move_linear(end, speed=0.05)
    back = end.copy()
    back[:3, 3] -= 0.02 * direction
    arm.move_linear(back, speed=0.1)
    world.settle(0.3)
    return result


def test_a_10cm_push_moves_a_free_object_10cm():
    with World(seed=0) as world:
        cube = world.add_object(
            ObjectSpec("cube", size=(0.06, 0.06, 0.06)), _at((0.0, -0.05, 0.03))
        )
        world.settle(0.2)
        before = cube.base_pose()
        result = _push(world, (0.0, -0.08, 0.03), Y, 0.10)
        after = cube.base_pose()
    assert result.reached
    moved = after[:3, 3] - before[:3, 3]
    assert moved[1] == pytest.approx(0.10, abs=0.01)
    assert abs(moved[0]) < 0.005 and abs(_yaw(after) - _yaw(before)) < 3.0


def _pushed_pair(joint, sign=1.0):
    """Push the second part of a side-by-side pair at its far end, 8 cm along sign * y."""
    with World(seed=0) as world:
        pair = PairSpec(
            ObjectSpec("cuboid", size=PART, color="red"),
            ObjectSpec("cuboid", size=PART, color="red"),
            joint=joint,
            gap=0.004,
        )
        obj = world.add_object(pair, _at((-0.08, 0.0, 0.02)))
        world.settle(0.2)
        before = obj.link_poses()
        far_end_x = -0.08 + PART[0] / 2 + 0.004 + PART[0] - 0.02
        _push(world, (far_end_x, -sign * PART[1] / 2, 0.028), sign * Y, 0.08)
        after = obj.link_poses()
        angle = obj.joint_positions()
    turn = {k: _yaw(after[k]) - _yaw(before[k]) for k in (-1, 0)}
    shift = {k: np.linalg.norm(after[k][:3, 3] - before[k][:3, 3]) for k in (-1, 0)}
    return turn, shift, angle


def test_pushing_one_part_of_a_revolute_pair_turns_only_that_part():
    turn, shift, _ = _pushed_pair("revolute")
    assert turn[0] > 30.0  # the pushed part swings about the hinge
    assert abs(turn[-1]) < 5.0 and shift[-1] < 0.01  # the other stays


def test_pushing_one_part_of_a_rigid_pair_moves_both():
    turn, shift, _ = _pushed_pair("rigid")
    # Pushed off-centre, the pair turns as one body: the unpushed part turns just as much.
    assert shift[0] > 0.02 and shift[-1] > 0.005
    assert abs(turn[-1]) > 10.0
    assert turn[-1] == pytest.approx(turn[0], abs=0.5)


def test_a_side_hinge_pushed_the_closing_way_moves_as_one():
    # The hinge sits at the +y corner where the parts meet: pushing towards -y presses the
    # parts together, as on a real hinge between touching parts.
    turn, shift, angle = _pushed_pair("revolute", sign=-1.0)
    assert abs(angle[0]) < 0.02
    assert shift[0] > 0.02 and shift[-1] > 0.005
    assert turn[-1] == pytest.approx(turn[0], abs=1.5)


def _hold_pull(joint):
    """Camera arm holds the first part down with 8 N; the tactile arm pulls the second 5 cm."""
    with World(seed=0) as world:
        pair = PairSpec(
            ObjectSpec("cuboid", size=PART, color="red"),
            ObjectSpec("cuboid", size=PART, color="red"),
            joint=joint,
        )
        obj = world.add_object(pair, _at((-0.08, 0.0, 0.02)))
        world.settle(0.2)
        before = obj.link_poses()
        holder, puller = world.arms["camera"], world.arms["tactile"]
        assert holder.teleport(_at((-0.11, 0.0, 0.07), DOWN_Y))
        holder.close_until_contact(20.0)  # nothing between the fingers: they just close
        assert holder.hold(8.0)
        hold_force = holder.wrench()[2]  # the table pushes the tool up
        grasp = _at((0.06, 0.0, 0.028), DOWN_Y)
        puller.open_gripper()
        assert puller.teleport(grasp @ _at((0.0, 0.0, -0.1)))
        assert puller.move_linear(grasp, speed=0.1, stop="unexpected_contact").reached
        assert puller.close_until_contact(15.0)
        pull = grasp.copy()
        pull[0, 3] += 0.05
        result = puller.move_linear(pull, speed=0.03, stop="contact_lost")
        after = obj.link_poses()
    moved = {k: after[k][:3, 3] - before[k][:3, 3] for k in (-1, 0)}
    return moved, result, hold_force


def test_hold_pull_separates_a_prismatic_pair_along_the_slide():
    moved, result, hold_force = _hold_pull("prismatic")
    assert result.reached and result.stopped_by is None
    assert hold_force == pytest.approx(8.0, abs=0.5)
    assert moved[0][0] == pytest.approx(0.05, abs=0.005)  # along the slide (world x)
    assert np.linalg.norm(moved[-1]) < 0.005  # the held part stays
    assert abs(moved[0][1]) < 0.003


def test_hold_pull_drags_a_rigid_pair_as_one():
    moved, _, _ = _hold_pull("rigid")
    # The 8 N hold cannot stop a rigid body being pulled: both parts move together.
    np.testing.assert_allclose(moved[-1], moved[0], atol=1e-3)
    assert moved[0][0] > 0.03


@pytest.mark.parametrize("slot", [None, 2])
def test_a_shifted_centre_of_mass_turns_a_centred_push(slot):
    with World(seed=0) as world:
        obj = world.add_object(
            ObjectSpec("cuboid", size=(0.18, 0.07, 0.05), com_slot=slot), _at((0.0, 0.0, 0.025))
        )
        world.settle(0.2)
        before = obj.base_pose()
        _push(world, (0.0, -0.035, 0.028), Y, 0.10)
        turn = _yaw(obj.base_pose()) - _yaw(before)
    if slot is None:
        assert abs(turn) < 2.0
    else:
        # The weight at +L/3 lags behind the push through the centre: the object turns.
        assert abs(turn) > 8.0


def test_contact_lost_stops_a_push_when_the_object_goes():
    with World(seed=0) as world:
        cube = world.add_object(
            ObjectSpec("cube", size=(0.06, 0.06, 0.06)), _at((0.0, -0.05, 0.03))
        )
        arm = world.arms["tactile"]
        arm.open_gripper()
        touch = arm.pad_pose((0.0, -0.0805, 0.03), Y)
        assert arm.teleport(touch @ _at((0.0, 0.0, -0.1)))
        arm.move_linear(touch, speed=0.05)
        end = touch.copy()
        end[:3, 3] += 0.10 * Y
        push = arm.move_linear(end, speed=0.05, stop=lambda a: a.world.time > 1e9)
        assert push.reached  # a callable stop that never fires
        world.remove_object(cube)
        further = end.copy()
        further[:3, 3] += 0.05 * Y
        result = arm.move_linear(further, speed=0.05, stop="contact_lost")
    assert not result.reached and result.stopped_by == "contact_lost"
    # It waits CONTACT_LOST_TICKS (0.1 s, 5 mm at 5 cm/s) before it calls contact lost.
    assert result.distance < 0.008


@pytest.mark.parametrize("shape", ["cube", "oval", "triangle"])
def test_contact_lost_holds_its_fire_through_a_steady_push(shape):
    spec = ObjectSpec(shape)
    with World(seed=0) as world:
        obj = world.add_object(spec, _at((0.0, -0.05, spec.dims[2] / 2)))
        world.settle(0.2)
        arm = world.arms["tactile"]
        arm.open_gripper()
        touch = arm.pad_pose((0.0, -0.05 - spec.dims[1] / 2 - 5e-4, 0.028), Y)
        assert arm.teleport(touch)
        world.step(0.05)
        end = touch.copy()
        end[:3, 3] += 0.10 * Y
        result = arm.move_linear(end, speed=0.05, stop="contact_lost")
        moved = obj.base_pose()[1, 3] + 0.05
    assert result.reached and result.stopped_by is None
    assert moved == pytest.approx(0.10, abs=0.01)


def test_bad_move_arguments_are_named():
    with World(seed=0) as world:
        arm = world.arms["tactile"]
        with pytest.raises(ValueError, match="world_T_ee_target"):
            arm.move_linear(np.ones((4, 4)))
        with pytest.raises(ValueError, match="speed"):
            arm.move_linear(arm.ee_pose(), speed=-1.0)
        with pytest.raises(ValueError, match="stop"):
            arm.move_linear(arm.ee_pose(), stop="tired")
        with pytest.raises(ValueError, match="max_force"):
            arm.close_until_contact(max_force=0.0)
        with pytest.raises(ValueError, match="contact_lost"):
            world.arms["camera"].move_linear(arm.ee_pose(), stop="contact_lost")
