"""Seeded exploration trials in the simulated world: most of a block of seeds per class end
with the right joint type.

The truth is the simulator's joint (its type, axis and pivot). The trials run the real
pipeline: segmentation, the ArtReg tracker on every wrist-camera frame (the ``"tracker"``
observer), the greedy policy, pushes and hold-pulls on the simulated arms with their tactile
pads. The observer's choice between tracked poses and simpler explanations of a view at
rest, and the arms' free-space moves, are checked against constructed truth below.
"""

from __future__ import annotations

import numpy as np
import pytest

from artreg import Tracker, se3
from artreg.interaction.explore import TRUE_TYPES, TrackerObserver, _largest_tilt, run_trial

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


# A scripted fall, not a chaotic push: the pair, tracked at rest, is set down on its side
# (the simulator teleports it and lets it settle). The view then shows faces the parts'
# one-view models never saw where their tracked upright poses put none: it is unexplained.
# The same pair slid 2 cm as one, tracked frame by frame, stays explained (the false alarm
# the threshold must not raise: standing pairs fit within 4.5 mm in the benchmark, fallen
# ones 8.0 mm or worse, the threshold is 6 mm).
@pytest.mark.parametrize("seed", [301, 303])
def test_a_pair_set_down_on_its_side_is_seen_unexplained_and_one_slid_as_one_is_not(seed):
    from artreg.interaction.explore import trial_world

    with trial_world("revolute-top", seed) as (world, obj, spec, _):
        obs = TrackerObserver(world, obj, world.tactile)
        obs.start()
        obs.track()
        assert obs.explains_view(), obs.rest_fits
        slide = np.eye(4)
        for _ in range(4):  # 2 cm in 5 mm frames, the motion given as a push's would be
            slide[:2, 3] = (0.005, 0.0)
            obj.set_pose(slide @ obj.base_pose())
            world.settle(0.1)
            obs.track([slide])
        obs.track()
        assert obs.explains_view(), obs.rest_fits
        width = max(spec.first.dims[1], spec.second.dims[1])
        obj.set_pose(_tipped_on_its_side(obj.base_pose(), width / 2 + 0.01))
        world.settle()
        # The simulator's truth: the pair now lies over.
        assert _largest_tilt({-1: np.eye(4)}, {-1: obj.link_poses()[-1]}) > 45.0
        obs.track()
        assert not obs.explains_view(), obs.rest_fits


# Side by side, seed 11's one-view boxes overlap as a stacked pair's do, and seed 20's taller
# part shows no side face low down, as a lid does; only a lid passes both tests (not every
# lid: where its base's one-view box misses its footprint, the pull stays as it was).
@pytest.mark.parametrize(
    ("joint", "seed"), [("revolute-top", 39), ("revolute-top", 88), ("rigid", 11), ("rigid", 20)]
)
def test_the_part_resting_on_the_other_is_the_simulators_top_link(joint, seed):
    from artreg.interaction.explore import trial_world
    from artreg.interaction.session import resting_on_other

    with trial_world(joint, seed) as (world, obj, _, _):
        obs = TrackerObserver(world, obj, world.tactile)
        boxes = obs.start()
        found = resting_on_other(obs, boxes)
        # The simulator's truth: a revolute-top pair's second part (link 0) lies on the first.
        assert found == (obs.links.index(0) if joint == "revolute-top" else None)


def test_the_largest_tilt_counts_tilts_not_turns():
    def turn(axis, deg):
        xi = np.zeros(6)
        xi[3 + axis] = np.radians(deg)
        return se3.exp(xi)

    start = {-1: turn(0, 10.0), 0: turn(2, 30.0)}  # the base already leant 10 deg
    # The base leans 40 deg more about another horizontal axis; the lid turns 70 deg about
    # the vertical and leans 25 deg.
    now = {-1: turn(1, 40.0) @ start[-1], 0: turn(0, 25.0) @ turn(2, 70.0) @ start[0]}
    assert abs(_largest_tilt(start, now) - 40.0) < 1e-9
    assert _largest_tilt(start, {-1: start[-1], 0: turn(2, 70.0) @ start[0]}) < 1e-5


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

    from artreg.interaction.explore import random_pair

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
    from artreg.interaction.explore import trial_world

    with trial_world(joint, seed) as (world, obj, _, _):
        before = obj.link_poses()
        obs = TrackerObserver(world, obj, world.tactile)
        obs.start()
        starts = [t.world_T_part for t in obs.trackers]
        tracked = obs.track()
        after = obj.link_poses()
    # The simulator's truth: nothing moved, so each part's true pose is still its start.
    for link in before:
        assert np.allclose(before[link], after[link], atol=1e-6)
    for T, S in zip(tracked, starts, strict=True):
        assert np.linalg.norm(T[:3, 3] - S[:3, 3]) < 1e-3
        assert _turn_deg(T, S) < 1.0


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


def test_a_segment_of_two_near_colours_is_split_and_one_of_one_colour_is_not():
    from artreg.interaction.explore import _split_by_colour

    rng = np.random.default_rng(0)
    two = _two_colour_part(YELLOW, ORANGE, 200, rng)
    parts = _split_by_colour(two, 30)
    assert sorted(len(p) for p in parts) == [200, 700]
    orange = min(parts, key=len)
    chroma = orange.colors / orange.colors.sum(axis=1, keepdims=True)
    assert np.allclose(chroma, np.divide(ORANGE, sum(ORANGE)))
    one = _two_colour_part(YELLOW, YELLOW, 200, rng)
    assert _split_by_colour(one, 30) == [one]
    # Too few points of the second colour to be a part: kept whole.
    assert len(_split_by_colour(_two_colour_part(YELLOW, ORANGE, 20, rng), 30)) == 1


# An orange base under a yellow lid that perception merged into the lid's segment.
def test_a_first_frame_merged_across_near_colours_gives_the_pairs_two_parts():
    from artreg.interaction.explore import _majority_link, _segment_first, trial_world

    with trial_world("revolute-top", 74) as (world, _, _, _):
        parts, frame = _segment_first(world)
    links = [_majority_link(frame, p) for p in parts[:2]]
    assert sorted(links) == [-1, 0]
    for p, link in zip(parts[:2], links, strict=True):
        assert np.mean(frame.link_ids[p.pixels[:, 0], p.pixels[:, 1]] == link) > 0.95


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


def _box_surface(ex, ey, ez, step=0.004):
    """Points on a box's top and four sides (a one-view model completed to the table), centred."""
    xs = np.linspace(-ex / 2, ex / 2, round(ex / step) + 1)
    ys = np.linspace(-ey / 2, ey / 2, round(ey / step) + 1)
    zs = np.linspace(-ez / 2, ez / 2, round(ez / step) + 1)
    top = np.array([(x, y, ez / 2) for x in xs for y in ys])
    sides = [(x, s * ey / 2, z) for x in xs for z in zs for s in (-1, 1)]
    sides += [(s * ex / 2, y, z) for y in ys for z in zs for s in (-1, 1)]
    return np.concatenate([top, np.array(sides)])


def _yaw(angle, about=(0.0, 0.0, 0.0)):
    """World motion: a turn by `angle` about the vertical through `about`."""
    T = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, angle])
    T[:3, 3] = np.asarray(about) - T[:3, :3] @ np.asarray(about)
    return T


def _shift(x, y):
    T = np.eye(4)
    T[:2, 3] = x, y
    return T


def _pair_observer(rng):
    """A TrackerObserver on a constructed pair, no world: a 12 x 6 x 4 cm bar and a square
    6 x 6 x 4 cm block beside it (whose turns by 90 degrees fit exactly as well)."""
    models = [_box_surface(0.12, 0.06, 0.04), _box_surface(0.06, 0.06, 0.04)]
    start = [_shift(-0.06, 0.0), _shift(0.031, 0.0)]
    for T in start:
        T[2, 3] = 0.02
    obs = TrackerObserver(None, None)
    obs.trackers = [Tracker(m, T) for m, T in zip(models, start, strict=True)]
    obs._models = models
    from scipy.spatial import cKDTree

    obs._trees = [cKDTree(m) for m in models]
    obs._refs = [se3.inverse(start[0]) @ start[1]]

    def scene(poses):
        return [
            m @ T[:3, :3].T + T[:3, 3] + rng.normal(scale=5e-4, size=m.shape)
            for m, T in zip(models, poses, strict=True)
        ]

    return obs, start, scene


def _turn_deg(A, B):
    return float(np.degrees(np.linalg.norm(se3.minus(A, B)[3:])))


def test_a_symmetric_parts_wrong_turn_is_replaced_by_the_rigid_explanation():
    obs, start, scene = _pair_observer(np.random.default_rng(0))
    D = _shift(0.05, 0.02) @ _yaw(np.radians(20.0), (0.02, 0.01, 0.0))  # the pair moved as one
    truth = [D @ T for T in start]
    # The block's track fits a turn by 90 degrees of it as well as the truth: a false hinge.
    tracked = [truth[0], truth[1] @ _yaw(np.pi / 2)]
    chosen = obs._simplest(tracked, scene(truth), slide=False)
    assert _turn_deg(se3.inverse(chosen[0]) @ chosen[1], obs._refs[0]) < 1e-6
    assert np.linalg.norm(chosen[1][:3, 3] - truth[1][:3, 3]) < 1e-6


def test_a_real_hinge_turn_is_kept():
    obs, start, scene = _pair_observer(np.random.default_rng(1))
    truth = [start[0], _yaw(np.radians(30.0), (0.0, 0.03, 0.0)) @ start[1]]  # hinged at a corner
    chosen = obs._simplest(truth, scene(truth), slide=True)
    assert chosen[1] is truth[1] and chosen[0] is truth[0]


def test_a_slide_keeps_the_relative_orientation_and_refits_the_translation():
    obs, start, scene = _pair_observer(np.random.default_rng(2))
    truth = [start[0], _shift(0.05, 0.0) @ start[1]]  # pulled 5 cm along the bar's axis
    tracked = [truth[0], _shift(0.003, -0.002) @ truth[1] @ _yaw(np.pi / 2)]
    chosen = obs._simplest(tracked, scene(truth), slide=True)
    assert _turn_deg(se3.inverse(chosen[0]) @ chosen[1], obs._refs[0]) < 1e-6
    assert np.linalg.norm(chosen[1][:3, 3] - truth[1][:3, 3]) < 1e-3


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


def _roll(angle, about):
    """World motion: a turn by `angle` about the horizontal x line through `about`."""
    T = se3.exp(np.r_[0.0, 0.0, 0.0, angle, 0.0, 0.0])
    T[:3, 3] = np.asarray(about) - T[:3, :3] @ np.asarray(about)
    return T


def test_a_part_tracked_rolled_over_is_stood_up_and_a_small_tilt_is_kept():
    obs, start, scene = _pair_observer(np.random.default_rng(3))
    obs._starts, obs._rest = start, start
    truth = [start[0], _yaw(np.radians(30.0), (0.0, 0.03, 0.0)) @ start[1]]
    centre0 = start[0][:3, 3]
    rolled = [_roll(np.radians(40.0), centre0) @ truth[0], truth[1]]
    chosen = obs._upright(rolled, scene(truth))
    assert chosen[1] is rolled[1]  # upright already: untouched
    assert _turn_deg(chosen[0], truth[0]) < 2.0
    assert np.linalg.norm(chosen[0][:3, 3] - truth[0][:3, 3]) < 2e-3
    tilted = [_roll(np.radians(obs.MAX_TILT / 2), centre0) @ truth[0], truth[1]]
    assert obs._upright(tilted, scene(truth)) is tilted


def test_a_part_that_stayed_goes_back_to_its_old_pose_and_one_that_moved_does_not():
    obs, start, scene = _pair_observer(np.random.default_rng(4))
    obs._starts, obs._rest = start, start
    truth = [start[0], _yaw(np.radians(30.0), (0.0, 0.03, 0.0)) @ start[1]]
    drifted = [_shift(0.004, 0.0) @ _yaw(np.radians(6.0), start[0][:3, 3]) @ truth[0], truth[1]]
    chosen = obs._stayed(drifted, scene(truth))
    assert chosen[0] is start[0] and chosen[1] is truth[1]
    moved = [_shift(0.02, 0.0) @ start[0], truth[1]]
    chosen = obs._stayed(moved, scene(moved))
    assert chosen[0] is moved[0]


def test_a_box_seen_from_the_side_is_rebuilt_upright_around_its_points():
    from types import SimpleNamespace

    from artreg.interaction.explore import part_box

    rng = np.random.default_rng(5)
    # A 10 x 6 x 5 cm block's -y side face and a 1 cm strip of its top: principal axes tilt.
    u = rng.uniform(-0.05, 0.05, 400)
    side = np.column_stack([u, np.full(400, -0.03), rng.uniform(0.0, 0.05, 400)])
    top = np.column_stack([u[:100], rng.uniform(-0.03, -0.02, 100), np.full(100, 0.05)])
    pts = np.concatenate([side, top]) @ _yaw(0.7)[:3, :3].T
    c = pts.mean(axis=0)
    _, _, Vt = np.linalg.svd(pts - c)
    axes = Vt.T * np.sign(np.linalg.det(Vt))
    local = (pts - c) @ axes
    lo, hi = local.min(axis=0), local.max(axis=0)
    part = SimpleNamespace(
        points=pts, axes=axes, obb_center=c + axes @ ((lo + hi) / 2), obb_extents=hi - lo
    )
    assert abs(axes[2, 2]) < np.cos(np.radians(30.0))  # the segment's own box is tilted
    box = part_box(part)
    assert np.allclose(box.axis(2), [0.0, 0.0, 1.0])
    assert box.top == pytest.approx(0.05) and box.corners()[:, 2].min() == pytest.approx(0.0)
    inside = (pts - box.center) @ box.world_T_box[:3, :3]
    assert np.all(np.abs(inside) <= box.extents / 2 + 1e-9)
    # Its long side runs along the block's length.
    assert abs(box.axis(0) @ _yaw(0.7)[:3, 0]) > 0.99


def _stacked_observer(models, heights):
    """A TrackerObserver on a constructed stack, no world: `models` centred over the origin
    at `heights` (base first), at rest at their start poses."""
    from scipy.spatial import cKDTree

    start = [_shift(0.0, 0.0), _shift(0.0, 0.0)]
    start[0][2, 3], start[1][2, 3] = heights
    obs = TrackerObserver(None, None)
    obs.trackers = [Tracker(m, T) for m, T in zip(models, start, strict=True)]
    obs._models, obs._trees = models, [cKDTree(m) for m in models]
    obs._refs = [se3.inverse(start[0]) @ start[1]]
    obs._starts, obs._rest = start, start
    return obs, start


def test_a_hidden_base_stays_when_its_lid_turns_on_the_pin():
    """A square 6 x 6 x 4 cm base, seen only by a strip of one side face, under a 12 x 6 x 4
    cm bar on a pin at the base's centre. The bar turned 90 degrees, the base stayed (truth);
    the base is tracked turned with the bar, which its strip fits exactly as well (a square's
    quarter turn about its centre). "The pair kept its relative pose" fits too, but it
    carries the base off the pose its points still fit: the hinge turn must be kept."""
    rng = np.random.default_rng(5)
    models = [_box_surface(0.06, 0.06, 0.04), _box_surface(0.12, 0.06, 0.04)]
    obs, start = _stacked_observer(models, (0.02, 0.06))
    quarter = _yaw(np.pi / 2)
    truth = [start[0], quarter @ start[1]]
    strip = models[0][np.isclose(models[0][:, 1], -0.03) & (models[0][:, 2] < 0.015)]
    segs = [
        strip + start[0][:3, 3] + rng.normal(scale=5e-4, size=strip.shape),
        models[1] @ truth[1][:3, :3].T
        + truth[1][:3, 3]
        + rng.normal(scale=5e-4, size=models[1].shape),
    ]
    assert len(segs[0]) >= obs.MIN_POINTS
    tracked = [quarter @ start[0], truth[1]]
    chosen = obs._simplest(tracked, segs, slide=False)
    assert _turn_deg(chosen[0], start[0]) < 1e-6 and np.allclose(chosen[0], start[0])
    assert chosen[1] is truth[1]
    # Without the preference the carried base would be chosen: both fit equally.
    assert abs(obs._part_fit(0, start[0], segs[0]) - obs._part_fit(0, tracked[0], segs[0])) < 1e-4


def test_a_tipped_over_stack_keeps_its_tilt_and_its_lid_is_stood_up_on_its_base():
    """A 12 x 6 x 4 cm base under a 10 x 4 x 3 cm lid on a pin at its centre. The lid turned
    30 degrees on the pin, then the pair tipped 25 degrees about the base's -y bottom edge
    (truth, as revolute-top seed 4 did in the simulator). The base is tracked right; the
    lid is tracked rolled 20 degrees further. The base's tilt fits far better than any
    upright pose: it is kept, and the lid is stood up on the tipped base, not the table."""
    rng = np.random.default_rng(6)
    models = [_box_surface(0.12, 0.06, 0.04), _box_surface(0.10, 0.04, 0.03)]
    obs, start = _stacked_observer(models, (0.02, 0.055))
    tip = _roll(np.radians(25.0), (0.0, -0.03, 0.0))
    truth = [tip @ start[0], tip @ _yaw(np.radians(30.0)) @ start[1]]
    segs = [
        m @ T[:3, :3].T + T[:3, 3] + rng.normal(scale=5e-4, size=m.shape)
        for m, T in zip(models, truth, strict=True)
    ]
    tracked = [truth[0], _roll(np.radians(20.0), truth[1][:3, 3]) @ truth[1]]
    assert np.degrees(np.arccos(tracked[1][2, 2])) > 40.0  # 45 degrees off the table's vertical
    chosen = obs._upright(tracked, segs)
    assert chosen[0] is tracked[0]
    assert _turn_deg(chosen[1], truth[1]) < 2.0
    assert np.linalg.norm(chosen[1][:3, 3] - truth[1][:3, 3]) < 2e-3
    # Standing both on the table (the rule before) leaves the base's and the lid's poses
    # 25 degrees off: the table's vertical is not theirs.
    obs.MAX_TIP = 0.0
    level = obs._upright(tracked, segs)
    assert _turn_deg(level[0], truth[0]) > 20.0 and _turn_deg(level[1], truth[1]) > 20.0
