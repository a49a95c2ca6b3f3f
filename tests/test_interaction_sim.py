"""Seeded exploration trials in the simulated world: most of a block of seeds per class end
with the right joint type.

The truth is the simulator's joint (its type, axis and pivot). The trials run the real
pipeline: segmentation, the ArtReg tracker on every wrist-camera frame (the ``"tracker"``
observer), the greedy policy, pushes and hold-pulls on the simulated arms with their tactile
pads. Below them, the pair observer's first views and its check for a fallen pair, against
the simulator's truth (the explanations of a view at rest on constructed scenes are in
tests/test_interaction_views.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from artreg import se3
from artreg.interaction.observer import PairObserver, split_by_colour
from artreg.trials.explore import run_trial, sim_robot
from artreg.trials.scenes import TRUE_TYPES, random_pair, trial_world
from artreg.trials.truth import largest_tilt, link_of

# Rates over seeds, not single trials: a trial is chaotic (a dependency release or another
# CPU reshuffles which trials miss), so each class runs a block of seeds and asserts a count.
# The seeds (300-305, stacked 300-307) are the tests' own: never a report range.
#
# Margins: over seeds 0-39 (stacked 0-119) the benchmark finds the type right in 40/40 of
# every side-by-side class and 115/120 (96 %) of stacked pairs; a class whose true rate is
# 95 % (stacked 90 %) fails "at least 4 of 6" (stacked "5 of 8") with probability 0.2 %
# (0.5 %), while a pipeline that finds half of the joints passes with probability 34 % (36 %)
# per class -- the four classes together catch it with probability 98 %.
RATE_SEEDS = {"rigid": 6, "revolute": 6, "prismatic": 6, "revolute-top": 8}
RATE_FIRST_SEED = 300


@pytest.mark.slow
@pytest.mark.parametrize("joint", list(RATE_SEEDS))
def test_most_seeded_trials_of_a_class_end_with_the_right_type_and_joint(joint):
    n = RATE_SEEDS[joint]
    rows = [run_trial(joint, RATE_FIRST_SEED + i).row for i in range(n)]
    right = [r for r in rows if r["inferred_joint"] == r["true_joint"]]
    summary = [(r["seed"], r["inferred_joint"], r.get("verdicts")) for r in rows]
    assert len(right) >= n - 2 - (joint == "revolute-top"), summary
    # A pair's simulation stays on the table, and the exploration ends within its budget,
    # in every trial but one (a blown-up simulation or a budget spent is a miss, not a crash).
    assert sum(bool(r.get("sim_ok", True)) for r in rows) >= n - 1, summary
    assert sum(bool(r["final"]) for r in rows) >= n - 1 - (joint == "revolute-top"), summary
    assert np.mean([r["actions"] for r in rows]) <= 5.0, summary
    # The observer's "it fell" agrees with the simulator's truth: at most one false alarm.
    false_alarms = [r["seed"] for r in rows if r.get("fell_seen") and not r["knocked_over"]]
    assert len(false_alarms) <= 1, false_alarms
    if joint == "rigid":
        return
    # Axis within 5 degrees, pivot within 1 cm (issue 7's targets) for all of the joints
    # found but one (stacked: but two; the benchmark's per-trial rates are 99 % for axes,
    # 100 % side-hinge and 91 % stacked pivots).
    slack = 2 if joint == "revolute-top" else 1
    axes = [r["axis_error_deg"] for r in right]
    assert sum(a <= 5.0 for a in axes) >= len(right) - slack, axes
    if TRUE_TYPES[joint] == "revolute":
        pivots = [r["pivot_error_m"] for r in right]
        assert sum(p <= 0.01 for p in pivots) >= len(right) - slack, pivots


def _tipped_on_its_side(base: np.ndarray, height: float) -> np.ndarray:
    """The base pose turned 90 degrees about its own x axis and set down on its side."""
    R = se3.exp(np.r_[0.0, 0.0, 0.0, np.pi / 2, 0.0, 0.0])
    T = base @ R
    T[2, 3] = height
    return T


TIP_SEEDS = range(300, 308)


def _slid_then_tipped(seed: int) -> tuple[bool, bool, bool, list[float]] | None:
    """A stacked pair tracked at rest, slid 2 cm as one (5 mm frames, the motion given as a
    push's would be), then set down on its side (the simulator teleports it and lets it
    settle): whether the view was explained at the start, after the slide and after the tip,
    and the fits; None when the start frame does not segment into two parts."""
    with trial_world("revolute-top", seed) as (world, obj, spec, _):
        obs = PairObserver(world.robot())
        try:
            obs.start()
        except RuntimeError:  # the start frame segments into one part
            return None
        obs.track()
        start = obs.explains_view()
        slide = np.eye(4)
        for _ in range(4):
            slide[:2, 3] = (0.005, 0.0)
            obj.set_pose(slide @ obj.base_pose())
            world.settle(0.1)
            obs.track([slide])
        obs.track()
        slid = obs.explains_view()
        width = max(spec.first.dims[1], spec.second.dims[1])
        obj.set_pose(_tipped_on_its_side(obj.base_pose(), width / 2 + 0.01))
        world.settle()
        # The simulator's truth: the pair now lies over.
        assert largest_tilt({-1: np.eye(4)}, {-1: obj.link_poses()[-1]}) > 45.0
        obs.track()
        return start, slid, obs.explains_view(), list(obs.rest_fits)


# A scripted fall, not a chaotic push. After it the view shows faces the parts' one-view
# models never saw, where their tracked upright poses put none; the observer calls a view
# unexplained when its points lie farther than 6 mm from the models on average (standing
# pairs fit within 4.5 mm in the benchmark). The pair slid as one is the false alarm that
# must never be raised. The tip is not always seen: the tracker fits some tipped pairs' turned
# faces well enough (seeds 300, 302, 303, 306 here fit 3.7-5.8 mm; 301, 304, 307 7.7-8.9 mm;
# at 0b15044, 300-304: 3 of 5 seen, 303 at 6.25 mm). The bar is that measured rate less one:
# the check is a mechanism test of the fit threshold, and README says how often it sees a fall.
def test_a_pair_set_down_on_its_side_is_often_seen_unexplained_and_one_slid_as_one_never():
    runs = {s: _slid_then_tipped(s) for s in TIP_SEEDS}
    ran = {s: r for s, r in runs.items() if r is not None}
    assert len(ran) >= 6, runs
    assert all(start and slid for start, slid, _, _ in ran.values()), ran
    seen = [s for s, (_, _, explained, _) in ran.items() if not explained]
    assert len(seen) >= 2, ran


# Side by side, seed 11's one-view boxes overlap as a stacked pair's do, and seed 20's taller
# part shows no side face low down, as a lid does; only a lid passes both tests (not every
# lid: where its base's one-view box misses its footprint, the pull stays as it was).
@pytest.mark.parametrize(
    ("joint", "seed"), [("revolute-top", 39), ("revolute-top", 88), ("rigid", 11), ("rigid", 20)]
)
def test_the_part_resting_on_the_other_is_the_simulators_top_link(joint, seed):
    from artreg.interaction.session import resting_on_other

    with trial_world(joint, seed) as (world, _, _, _):
        robot, tap = sim_robot(world)
        obs = PairObserver(robot)
        boxes = obs.start()
        found = resting_on_other(obs, boxes)
        links = [link_of(tap.truths[0], p) for p in obs.parts]
    # The simulator's truth: a revolute-top pair's second part (link 0) lies on the first.
    assert found == (links.index(0) if joint == "revolute-top" else None)


def test_the_largest_tilt_counts_tilts_not_turns():
    def turn(axis, deg):
        xi = np.zeros(6)
        xi[3 + axis] = np.radians(deg)
        return se3.exp(xi)

    start = {-1: turn(0, 10.0), 0: turn(2, 30.0)}  # the base already leant 10 deg
    # The base leans 40 deg more about another horizontal axis; the lid turns 70 deg about
    # the vertical and leans 25 deg.
    now = {-1: turn(1, 40.0) @ start[-1], 0: turn(0, 25.0) @ turn(2, 70.0) @ start[0]}
    assert abs(largest_tilt(start, now) - 40.0) < 1e-9
    assert largest_tilt(start, {-1: start[-1], 0: turn(2, 70.0) @ start[0]}) < 1e-5


def _tilt_after_settling(spec, pose):
    """Largest tilt (degrees) of the pair's links after the settle the trials start with."""
    from artreg.sim import World

    with World(seed=0, arms=False) as world:
        obj = world.add_object(spec, pose)
        world.settle()
        return max(
            np.degrees(np.arccos(np.clip(T[2, 2], -1, 1))) for T in obj.link_poses().values()
        )


# Seeds whose lid, over the base's +x end (the default layout), lies over a triangle's tip.
@pytest.mark.parametrize("seed", [10, 13])
def test_a_trials_stacked_pair_rests_level(seed):
    from dataclasses import replace

    spec, pose = random_pair(
        np.random.default_rng(np.random.SeedSequence([seed, 7])), "revolute-top"
    )
    assert spec.first.shape == "triangle" and spec.top_offset < spec.first.dims[0] / 2
    assert _tilt_after_settling(spec, pose) < 1.0
    # The simulator's verdict on the default layout: the same pair tips over.
    assert _tilt_after_settling(replace(spec, top_offset=None), pose) > 10.0


# Trials whose first tracked view, before any action, put a part 3-8 mm and 2.4-3.4 degrees
# from where it started when its model was the first frame's segment alone (a face seen
# edge-on in later frames only).
@pytest.mark.parametrize(
    ("joint", "seed"), [("revolute-top", 14), ("revolute-top", 0), ("revolute", 2)]
)
def test_a_view_before_any_action_leaves_both_parts_where_they_started(joint, seed):
    with trial_world(joint, seed) as (world, obj, _, _):
        before = obj.link_poses()
        obs = PairObserver(world.robot())
        obs.start()
        starts = [t.world_T_part for t in obs.trackers]
        tracked = obs.track()
        after = obj.link_poses()
    # The simulator's truth: nothing moved, so each part's true pose is still its start.
    for link in before:
        assert np.allclose(before[link], after[link], atol=1e-6)
    for T, S in zip(tracked, starts, strict=True):
        assert np.linalg.norm(T[:3, 3] - S[:3, 3]) < 1e-3
        assert np.degrees(np.linalg.norm(se3.minus(T, S)[3:])) < 1.0


def _two_colour_part(rgb_a, rgb_b, n_b, rng):
    """One segment: a 10 x 10 cm plate of colour `rgb_a`, `n_b` of its points `rgb_b`, both
    shaded by up to 40 % (a part's faces)."""
    from artreg.perception.segment import build_parts

    n = 900
    pts = np.c_[rng.uniform(-0.05, 0.05, (n, 2)), np.zeros(n)]
    colors = np.tile(np.asarray(rgb_a, dtype=np.float64), (n, 1))
    colors[:n_b] = rgb_b
    colors *= rng.uniform(0.6, 1.0, (n, 1))
    pixels = np.c_[np.arange(n) // 30, np.arange(n) % 30].astype(np.int64)
    return build_parts(pts, colors, pixels, np.zeros(n, dtype=np.intp), np.r_[0.0, 0.0, 1.0])[0]


ORANGE, YELLOW = (0.698, 0.365, 0.055), (0.941, 0.792, 0.094)  # the trials' nearest pair
UP = np.array([0.0, 0.0, 1.0])


def test_a_segment_of_two_near_colours_is_split_and_one_of_one_colour_is_not():
    rng = np.random.default_rng(0)
    two = _two_colour_part(YELLOW, ORANGE, 200, rng)
    parts = split_by_colour(two, 30, UP)
    assert sorted(len(p) for p in parts) == [200, 700]
    orange = min(parts, key=len)
    chroma = orange.colors / orange.colors.sum(axis=1, keepdims=True)
    assert np.allclose(chroma, np.divide(ORANGE, sum(ORANGE)))
    one = _two_colour_part(YELLOW, YELLOW, 200, rng)
    assert split_by_colour(one, 30, UP) == [one]
    # Too few points of the second colour to be a part: kept whole.
    assert len(split_by_colour(_two_colour_part(YELLOW, ORANGE, 20, rng), 30, UP)) == 1


# An orange base under a yellow lid that perception merged into the lid's segment.
def test_a_first_frame_merged_across_near_colours_gives_the_pairs_two_parts():
    from artreg.pipeline import capture_goal

    with trial_world("revolute-top", 74) as (world, _, _, _):
        robot, tap = sim_robot(world)
        goal = capture_goal(robot)
    truth = tap.truths[0]
    links = [link_of(truth, p) for p in goal.parts]
    assert sorted(links) == [-1, 0]
    for p, link in zip(goal.parts, links, strict=True):
        assert np.mean(truth.link_ids[p.pixels[:, 0], p.pixels[:, 1]] == link) > 0.95


def test_top_offset_is_checked():
    from artreg.sim import ObjectSpec, PairSpec

    with pytest.raises(ValueError, match="top_offset"):
        PairSpec(ObjectSpec("cube"), ObjectSpec(), joint="revolute-top", top_offset=0.05)
    with pytest.raises(ValueError, match="top_offset"):
        PairSpec(ObjectSpec("cube"), ObjectSpec(), joint="revolute", top_offset=0.0)


def test_a_stacked_pin_turns_freely_past_half_a_turn():
    # A pin has no stop: pybullet reports no limit (lower > upper) and holds a turn past pi
    # (a stop at +-pi flung a pushed lid's pair off the table: revolute-top seed 2).
    from artreg.sim import ObjectSpec, PairSpec, World

    pair = PairSpec(ObjectSpec("cube"), ObjectSpec(), joint="revolute-top")
    with World(seed=0, arms=False) as world:
        obj = world.add_object(pair)
        (info,) = obj.joint_info()
        obj.set_joint_positions([4.0])
        world.step_n(10)
        q = obj.joint_positions()
    assert info.type == "revolute" and info.lower > info.upper
    assert q[0] == pytest.approx(4.0, abs=1e-3)


def test_bad_trial_arguments_are_named():
    with pytest.raises(ValueError, match="joint"):
        run_trial("ball", 0)
    with pytest.raises(ValueError, match="observer"):
        run_trial("rigid", 0, observer="oracle")


def test_a_free_move_reaches_a_hold_pose_from_the_camera_view():
    from artreg.sim import World

    with World(seed=0) as world:
        arm = world.arms["camera"]
        start = arm.state().world_T_ee
        target = np.eye(4)
        target[:3, :3] = np.diag([1.0, -1.0, -1.0])  # tool pointing down
        target[:3, 3] = (0.05, -0.1, 0.19)
        res = arm.move_free(target)
        assert res.reached and res.stopped_by is None
        # Ground truth: the tool link's pose in the simulator.
        assert np.linalg.norm(arm.link_pose(arm.ee_link)[:3, 3] - target[:3, 3]) < 2e-3
        far = target.copy()
        far[:3, 3] = (1.5, -1.5, 0.2)  # out of reach: refused, the arm stays
        here = arm.state().world_T_ee
        res = arm.move_free(far)
        assert not res.reached and res.stopped_by == "unreachable"
        assert np.allclose(arm.state().world_T_ee, here, atol=1e-6)
        assert not np.allclose(here, start)
