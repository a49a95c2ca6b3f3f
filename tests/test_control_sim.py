"""Seeded goal-driven trials in the simulator reach the goal, judged by its ground truth."""

from __future__ import annotations

import pytest

from artreg.control.trials import run_trial

# Each trial is ~10 s of CPU (two arms, rendering, segmentation and the tracker per frame).
slow = pytest.mark.slow


@slow
def test_a_single_object_is_pushed_to_its_goal():
    # Perception and the tracker in the loop; success and errors from the sim's link poses.
    row = run_trial("single", "standard", 100)
    assert row["start_error_m"][0] > 0.10  # it really had somewhere to go
    assert row["goal_registration_error_m"][0] < 0.005
    assert row["success"]
    assert row["xy_error_m"][0] <= 0.02
    assert row["steps"] <= 8


@slow
def test_a_prismatic_pair_is_pulled_open_to_its_goal():
    # Hold-pull along the slide by the tracked (goal - current) distance.
    row = run_trial("prismatic", "standard", 1)
    assert max(row["start_error_m"]) > 0.05
    assert row["success"]
    assert max(row["xy_error_m"]) <= 0.02
    assert row["steps"] <= 2


@slow
def test_a_part_that_cannot_be_pushed_towards_its_goal_is_dragged_there():
    # Shifted centre of mass, a 13.5 cm part whose goal comes to lie along its length:
    # the far finger of a push that way would come down on it, so the loop drags it.
    row = run_trial("single", "com", 202)
    assert row["start_error_m"][0] > 0.10
    assert "drag" in row["actions"]
    assert row["success"]
    assert row["xy_error_m"][0] <= 0.02


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="object_kind"):
        run_trial("ball", "standard", 0)
    with pytest.raises(ValueError, match="condition"):
        run_trial("single", "dark", 0)
    with pytest.raises(TypeError, match="seed"):
        run_trial("single", "standard", 1.5)  # type: ignore[arg-type]


@slow
def test_an_opened_hinge_is_folded_back_about_its_estimated_axis():
    # A side-hinged pair captured closed (its goal), then opened by 26 deg in place: the
    # loop must turn the swung part back about the hinge it finds from the tracked poses.
    # The hinge angle is read off the simulator's joint, never shown to the loop.
    import numpy as np

    from artreg.control.goal import consistent_goals, goal_poses, match_parts
    from artreg.control.observer import SegmentTracker
    from artreg.control.trials import drive
    from artreg.perception import segment
    from artreg.sim import AZURE_KINECT, ObjectSpec, PairSpec, World

    spec = PairSpec(
        ObjectSpec("cuboid", (0.12, 0.06, 0.045), "red"),
        ObjectSpec("cuboid", (0.11, 0.06, 0.045), "blue"),
        joint="revolute",
    )
    base = np.eye(4)
    a = np.radians(-60.0)
    base[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    base[:3, 3] = [-0.02, 0.02, 0.0225]
    with World(seed=5, intrinsics=AZURE_KINECT.scaled(0.5)) as world:
        obj = world.add_object(spec, base)
        world.settle()
        states = [arm.state() for arm in world.arms.values()]
        goal_parts = sorted(segment(world.camera.capture(), states), key=len, reverse=True)[:2]
        obj.set_joint_positions({0: np.radians(26.0)})
        world.settle()
        observer = SegmentTracker(
            world.camera, lambda: [arm.state() for arm in world.arms.values()], world.tactile, 2
        )
        boxes = observer.start()
        fits = goal_poses(observer.trackers, goal_parts, match_parts(goal_parts, observer.parts))
        goal = consistent_goals(fits, [t.world_T_part for t in observer.trackers])
        res = drive(world, observer, boxes, goal, "revolute", max_steps=2)
        q = float(np.degrees(obj.joint_positions()[0]))
    assert res.steps and res.steps[0].kind == "fold"
    assert q < 10.0, f"hinge still open by {q:.1f} deg"
