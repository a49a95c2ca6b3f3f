"""Seeded goal-driven trials in the simulator reach the goal, judged by its ground truth."""

from __future__ import annotations

import pytest

from artreg.trials.control import run_trial

# Each trial is ~10 s of CPU (two arms, rendering, segmentation and the tracker per frame).
slow = pytest.mark.slow


# Rates over seeds, not single trials: a trial is chaotic (a dependency release or another
# CPU reshuffles which trials miss), so each row runs a block of the tests' own seeds
# (300-304, never a report range) and asserts counts.
#
# Margins: a row whose true rate is 90 % fails "at least 3 of 5" with probability 0.9 %; a
# loop that reaches half of its goals passes one row with probability 50 %, all four with
# 6 %. The slide row is nearer its margin: end to end (its joint from the exploration) it
# reached the goal in 8 of 12 development trials (seeds 700-711, `artreg control --object
# prismatic --trials 12 --seed 700`) and in 15 of 20 on the report seeds 20000-20019 (20 of
# 20 with the true joint: the exploration misreads slides), and at a true 75 % it fails with
# probability 10 %; the side-hinge row reached 15 of 20 there too (BENCHMARKS.md, "End to
# end on the report seeds").
CONTROL_ROWS = [
    ("single", "standard"),
    ("single", "com"),  # a shifted centre of mass: pushes turn, the loop drags where they cannot
    ("revolute", "standard"),  # dragged, folded about the hinge found from the tracks, pushed
    ("prismatic", "standard"),  # hold-pulled along the slide
]
CONTROL_SEEDS = range(300, 305)


@slow
@pytest.mark.parametrize(("kind", "condition"), CONTROL_ROWS)
def test_most_seeded_trials_of_a_row_reach_the_goal(kind, condition):
    rows = [run_trial(kind, condition, s) for s in CONTROL_SEEDS]
    summary = [(r["seed"], r.get("success"), r.get("xy_error_m"), r.get("error")) for r in rows]
    assert sum(bool(r.get("success")) for r in rows) >= 3, summary
    ran = [r for r in rows if "xy_error_m" in r]
    assert len(ran) >= 4, summary
    # Every trial had somewhere to go (the simulator's start is 4-15 cm off the goal), and
    # all but one end nearer their goal than they started: a push never drives a part away.
    assert all(max(r["start_error_m"]) > 0.03 for r in ran), summary
    nearer = [max(r["xy_error_m"]) < max(r["start_error_m"]) for r in ran]
    assert sum(nearer) >= len(ran) - 1, summary
    # The goal poses registered from the goal frame lie within 5 mm of the simulator's in all
    # but one trial (the static fit the loop aims at; the benchmark's are 0.1-2 mm).
    reg = [max(r["goal_registration_error_m"]) <= 0.005 for r in ran]
    assert sum(reg) >= len(ran) - 1, summary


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
    from artreg.control.loop import run_to_goal
    from artreg.control.observer import SegmentTracker
    from artreg.perception import segment
    from artreg.pipeline import PipelineConfig, loop_settings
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
        observer = SegmentTracker(world.robot(), 2)
        boxes = observer.start()
        fits = goal_poses(observer.trackers, goal_parts, match_parts(goal_parts, observer.parts))
        goal = consistent_goals(fits, [t.world_T_part for t in observer.trackers])
        settings = loop_settings(PipelineConfig(), "revolute", observer.support_height)
        res = run_to_goal(observer, boxes, goal, world.robot(), **{**settings, "max_steps": 2})
        q = float(np.degrees(obj.joint_positions()[0]))
    assert res.steps and res.steps[0].kind == "fold"
    assert q < 10.0, f"hinge still open by {q:.1f} deg"
