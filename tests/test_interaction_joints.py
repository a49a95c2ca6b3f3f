"""Joint estimation from relative motion, against closed-form synthetic motions (seeded)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from artreg import se3
from artreg.interaction import (
    JointThresholds,
    axis_angle_error,
    estimate_joint,
    line_distance,
    point_line_distance,
    relative_poses,
    to_urdf,
)
from artreg.interaction.joints import hinge_inliers, resolve_hinge_ambiguities

# Tracker-like noise per pose: 1 mm and 0.5 degree (one sigma per coordinate).
NOISE = np.r_[np.full(3, 1e-3), np.full(3, np.radians(0.5))]
# Issue 7's targets: axis direction within 5 degrees, pivot (axis line) within 1 cm.
AXIS_DEG, PIVOT_M = 5.0, 0.01


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _random_pose(rng, spread=0.3):
    return se3.exp(np.r_[rng.uniform(-spread, spread, 3), rng.uniform(-np.pi, np.pi, 3) * 0.5])


def _rotation_about(axis, pivot, angle):
    """The closed-form revolute motion: turn by `angle` about the line (pivot, axis)."""
    R = se3.exp(np.r_[np.zeros(3), angle * np.asarray(axis)])[:3, :3]
    D = np.eye(4)
    D[:3, :3] = R
    D[:3, 3] = (np.eye(3) - R) @ pivot
    return D


def _noisy(rng, T):
    return se3.plus(T, rng.normal(size=(len(T), 6)) * NOISE)


def _tracks(rng, motions, rel0):
    """Part 1 wandering in the world, part 2 moving relative to it by `motions` (K, 4, 4)."""
    K = len(motions)
    base = _random_pose(rng)
    drift = se3.exp(rng.normal(size=(K, 6)) * np.r_[np.full(3, 0.02), np.full(3, 0.1)])
    world_T_1 = se3.compose(base, drift)
    world_T_2 = se3.compose(world_T_1, se3.compose(motions, rel0))
    return _noisy(rng, world_T_1), _noisy(rng, world_T_2)


def _revolute_case(seed, K=12, max_angle=0.8):
    rng = np.random.default_rng(seed)
    axis, pivot = _unit(rng), rng.uniform(-0.1, 0.1, 3)
    angles = np.linspace(0.0, max_angle, K) * rng.choice([-1.0, 1.0])
    motions = np.stack([_rotation_about(axis, pivot, a) for a in angles])
    rel0 = se3.exp(np.r_[rng.uniform(-0.15, 0.15, 3), rng.uniform(-1, 1, 3)])
    w1, w2 = _tracks(rng, motions, rel0)
    return axis, pivot, angles, relative_poses(w1, w2)


@pytest.mark.parametrize("seed", range(10))
def test_revolute_axis_pivot_and_range_from_noisy_tracks(seed):
    axis, pivot, angles, rel = _revolute_case(seed)
    est = estimate_joint(rel)
    assert est.type == "revolute"
    e_axis = np.degrees(axis_angle_error(est.axis, axis))
    # Pivot error: the distance between the estimated and the true axis lines.
    e_pivot = line_distance(est.pivot, est.axis, pivot, axis)
    assert e_axis < AXIS_DEG and e_pivot < PIVOT_M
    # ... and within four of the estimate's own standard deviations.
    assert e_axis < 4 * est.axis_std_deg and e_pivot < 4 * est.pivot_std
    # The estimate's pivot is the axis point level with part 2's origin (its circle's centre).
    assert abs((est.reference[:3, 3] - est.pivot) @ est.axis) < 1e-9
    # The observed range, with the axis sign making the motion positive. Its ends are two
    # frames' joint values, each off by the relative turn noise (0.5 degree per part and
    # axis, ~0.7 relative): the span is good to ~1 degree, so 3 degrees is 3 sigma.
    span = np.ptp(angles)
    assert est.range[1] - est.range[0] == pytest.approx(span, abs=np.radians(3.0))
    assert est.range[1] > abs(est.range[0])
    # The residual-based uncertainty is of the size of the errors (not zero, not huge).
    assert 0.05 < est.axis_std_deg < AXIS_DEG
    assert 1e-4 < est.pivot_std < PIVOT_M


def test_revolute_uncertainty_is_calibrated_over_seeds():
    """Over many seeds, squared errors average to about the predicted variances."""
    ratios_axis, ratios_pivot = [], []
    for seed in range(100, 160):
        axis, pivot, _, rel = _revolute_case(seed)
        est = estimate_joint(rel)
        e_axis = axis_angle_error(est.axis, axis)
        e_pivot = line_distance(est.pivot, est.axis, pivot, axis)
        ratios_axis.append(e_axis**2 / np.trace(est.axis_covariance))
        ratios_pivot.append(e_pivot**2 / np.trace(est.pivot_covariance))
    # Within a factor of 3 of calibrated on average (a first-order, residual-based estimate).
    assert 1 / 3 < np.mean(ratios_axis) < 3
    assert 1 / 3 < np.mean(ratios_pivot) < 3


def test_two_poses_before_and_after_one_push_suffice_for_a_hinge():
    axis, pivot, _, rel = _revolute_case(7, K=2, max_angle=0.6)
    est = estimate_joint(rel)
    assert est.type == "revolute" and est.frames == 2
    assert np.degrees(axis_angle_error(est.axis, axis)) < AXIS_DEG
    assert line_distance(est.pivot, est.axis, pivot, axis) < PIVOT_M
    # Two frames leave nothing out: from the residuals the uncertainty is unknown, and says
    # so; given the tracking noise, it is that noise propagated through the fit.
    assert np.isnan(est.axis_std_deg)
    noisy = estimate_joint(rel, noise=NOISE)
    assert np.isfinite(noisy.axis_std_deg) and np.isfinite(noisy.pivot_std)
    assert np.degrees(axis_angle_error(noisy.axis, axis)) < 4 * noisy.axis_std_deg


def _monte_carlo(motions, rel0, noise, kind, draws, seed):
    """The fit's spread over `draws` noisy tracks of the same motion (part 1 standing still),
    and one noise-propagated estimate: ``(axis_cov, pivot_cov_across_axis, estimate)``."""
    rng = np.random.default_rng(seed)
    truth2 = se3.compose(motions, rel0)
    ones = np.broadcast_to(np.eye(4), truth2.shape)
    fits = []
    for _ in range(draws):
        w1 = se3.plus(ones, rng.normal(size=(len(truth2), 6)) * noise)
        w2 = se3.plus(truth2, rng.normal(size=(len(truth2), 6)) * noise)
        fits.append(estimate_joint(relative_poses(w1, w2), kind=kind))
    exact = estimate_joint(relative_poses(ones, truth2), kind=kind, noise=noise)
    a = np.array([f.axis * np.sign(f.axis @ exact.axis) for f in fits])
    axis_cov = np.cov(a.T)
    if kind != "revolute":
        return axis_cov, None, exact
    # Each fit's pivot line, where it crosses the plane through the true pivot across the
    # true axis (the pivot error the benchmark scores, to first order).
    n, c0 = exact.axis, exact.pivot
    cross = np.array([f.pivot + ((c0 - f.pivot) @ n) / (f.axis @ n) * f.axis for f in fits])
    return axis_cov, np.cov(cross.T), exact


TRIAL_NOISE = np.r_[np.full(3, 2e-3), np.full(3, np.radians(2.0))]


@pytest.mark.parametrize("arc_deg", [30.0, 90.0])
def test_noise_propagated_through_the_hinge_fit_matches_monte_carlo(arc_deg):
    """The first-order covariance given the tracking noise against the fit's spread over
    400 noisy tracks of one hinge motion (two frames, so no jackknife competes). Below
    ~20 degrees of arc at this noise the fit is no longer linear in it (the Monte Carlo
    pivot spread grows heavy tails), so the arcs tested are 30 and 90 degrees."""
    pivot = np.array([0.03, -0.02, 0.0])
    motions = np.stack([np.eye(4), _rotation_about([0, 0, 1.0], pivot, np.radians(arc_deg))])
    rel0 = se3.exp(np.r_[0.10, 0.03, 0.02, 0.2, -0.1, 0.7])  # part 2's origin 7 cm from the pin
    axis_cov, pivot_cov, est = _monte_carlo(motions, rel0, TRIAL_NOISE, "revolute", 400, 3)
    assert np.trace(est.axis_covariance) == pytest.approx(np.trace(axis_cov), rel=0.25)
    assert np.trace(est.pivot_covariance) == pytest.approx(np.trace(pivot_cov), rel=0.25)


def test_a_small_arc_leaves_the_pivot_uncertain_and_a_wide_one_fixes_it():
    """Pivot from two views: a turn error d at lever r moves it by about r d / (2 sin(arc/2)),
    so with 2-degree orientation noise a 10-degree arc cannot fix a pivot 7 cm from part
    2's origin to 1 cm, and a 60-degree arc can; the propagated uncertainty says which."""
    pivot = np.zeros(3)
    rel0 = se3.exp(np.r_[0.07, 0.0, 0.0, 0.0, 0.0, 0.3])
    sd = {}
    for arc in (10.0, 60.0):
        motions = np.stack([np.eye(4), _rotation_about([0, 0, 1.0], pivot, np.radians(arc))])
        sd[arc] = estimate_joint(motions @ rel0, kind="revolute", noise=TRIAL_NOISE).pivot_std
    assert sd[10.0] > PIVOT_M > sd[60.0]
    # The closed form's scaling with the arc (rotation noise dominates at this lever).
    ratio = np.sin(np.radians(30.0)) / np.sin(np.radians(5.0))
    assert sd[10.0] / sd[60.0] == pytest.approx(ratio, rel=0.3)


def test_noise_propagated_through_the_slide_fit_matches_monte_carlo():
    """Before and after one hold-pull (two views, so no jackknife competes): the axis's
    spread includes part 1's turn swinging part 2's origin by the lever between them."""
    axis = np.array([0.6, 0.8, 0.0])
    motions = np.stack([np.eye(4)] * 2)
    motions[-1, :3, 3] = 0.05 * axis
    rel0 = se3.exp(np.r_[0.12, -0.03, 0.0, 0.0, 0.0, 0.4])
    axis_cov, _, est = _monte_carlo(motions, rel0, TRIAL_NOISE, "prismatic", 400, 5)
    assert np.trace(est.axis_covariance) == pytest.approx(np.trace(axis_cov), rel=0.25)
    assert np.degrees(axis_angle_error(est.axis, axis)) < 1e-6  # noise-free: exact


def _quarter_turns(centre):
    """A cube's look-alikes in its part frame: turns by 0, 90, 180, 270 degrees about the
    part-frame z through `centre` (its top face's centre, not the part origin)."""
    out = []
    for k in range(4):
        S = _rotation_about([0.0, 0.0, 1.0], np.asarray(centre), k * np.pi / 2)
        out.append(S)
    return np.array(out)


@pytest.mark.parametrize("seed", range(6))
def test_look_alike_flips_are_undone_by_the_hinge(seed):
    """Part 2 (a cube) tracked a quarter or half turn off at some views: the views' hinge
    picks the look-alikes that undo it, and the pivot comes out right again."""
    rng = np.random.default_rng(seed)
    pivot = np.r_[rng.uniform(-0.08, 0.08, 2), 0.0]
    angles = np.radians([0.0, 40.0, 15.0, 60.0, 0.0, -25.0])
    motions = np.stack([_rotation_about([0.0, 0.0, 1.0], pivot, a) for a in angles])
    rel0 = se3.exp(np.r_[0.1, 0.0, 0.0, 0.0, 0.0, rng.uniform(-1, 1)])
    K = len(angles)
    world_T_1 = se3.compose(_random_pose(rng, 0.0), se3.exp(rng.normal(size=(K, 6)) * 0.02))
    world_T_1[:, :3, :3] = np.eye(3)  # upright parts on a table, turned only about z
    turn = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, rng.uniform(-np.pi, np.pi)])
    world_T_1 = se3.compose(turn, world_T_1)
    truth2 = se3.compose(world_T_1, se3.compose(motions, rel0))
    S2 = _quarter_turns([0.004, -0.003, 0.0])
    S1 = np.array([np.eye(4), _rotation_about([0.0, 0.0, 1.0], np.zeros(3), np.pi)])
    flips = np.zeros(K, dtype=int)
    flips[[1, 3]] = rng.choice([1, 2, 3], size=2)  # the views tracked off by a symmetry
    tracked2 = se3.compose(truth2, S2[flips])
    w1, w2 = _noisy(rng, world_T_1), _noisy(rng, tracked2)
    c1, c2 = resolve_hinge_ambiguities(relative_poses(w1, w2), S1, S2)
    np.testing.assert_array_equal(c1, 0)
    np.testing.assert_array_equal(c2, (4 - flips) % 4)  # the inverse turn of each flip
    fixed = se3.compose(w2, S2[c2])

    def pivot_error(w2s):
        est = estimate_joint(relative_poses(w1, w2s), kind="revolute")
        p, a = est.in_world(w1[-1])
        true_point = world_T_1[-1, :3, :3] @ pivot + world_T_1[-1, :3, 3]
        return line_distance(p, a, true_point, [0.0, 0.0, 1.0])

    def turn_errors(w2s):
        d = se3.compose(se3.inverse(relative_poses(world_T_1, truth2)), relative_poses(w1, w2s))
        return np.degrees(np.linalg.norm(se3.log(d)[:, 3:], axis=1))

    assert turn_errors(w2)[[1, 3]].min() > 80.0  # the flipped views' relative turns are off;
    assert turn_errors(fixed).max() < 3.0  # undone, every view's is right, and so is the pivot
    assert pivot_error(fixed) < 0.003


def _small_arc_cube_lid(seed, extra_deg=()):
    """A cube lid on a pin 6.7 cm from its origin (part 1 still), turned as revolute-top
    seed 3's lid was (0, 12, 12, 13, 6, 13 degrees), then by `extra_deg`; tracked with
    NOISE. Returns (relative poses, the lid's quarter-turn look-alikes, the pivot)."""
    rng = np.random.default_rng(seed)
    angles = np.radians([0.0, 12.4, 12.5, 12.7, 5.6, 12.9, *extra_deg])
    pivot = np.zeros(3)
    motions = np.stack([_rotation_about([0, 0, 1.0], pivot, a) for a in angles])
    rel0 = se3.exp(np.r_[0.067, 0.0, 0.0, 0.0, 0.0, rng.uniform(-1, 1)])
    still = np.broadcast_to(np.eye(4), motions.shape)
    rel = relative_poses(_noisy(rng, still), _noisy(rng, se3.compose(motions, rel0)))
    return rel, _quarter_turns([0.0, 0.0, 0.0]), pivot


def _lid_pivot_error(rel, S2, pivot):
    _, c2 = resolve_hinge_ambiguities(rel, np.eye(4)[None], S2)
    est = estimate_joint(se3.compose(rel, S2[c2]), kind="revolute")
    return line_distance(est.pivot, est.axis, pivot, [0.0, 0.0, 1.0]), c2


def test_look_alikes_that_fit_no_better_than_the_tracked_poses_are_not_taken(monkeypatch):
    """Over a 13-degree arc the search's two-view hinges favour quarter-turn look-alikes
    that, refitted to all views, fit worse than the poses as tracked (this seed): the
    tracked poses are kept and the pivot is as good as that arc allows (its own sd is ~1
    cm: 11 mm off here). Without the rule the look-alikes are taken (the least-squares
    hinge fit put the pivot 6 cm off with them; the robust fit's mixture now keeps it within
    5 mm even so, so the rule is checked by its choice)."""
    rel, S2, pivot = _small_arc_cube_lid(4)
    err, choice = _lid_pivot_error(rel, S2, pivot)
    assert not choice.any() and err < 1.5 * PIVOT_M
    monkeypatch.setattr("artreg.interaction.joints.hinge.LOOK_ALIKE_MARGIN", -np.inf)
    err, choice = _lid_pivot_error(rel, S2, pivot)
    assert choice.any()


@pytest.mark.parametrize("seed", range(6))
def test_a_hinge_turned_further_resolves_the_look_alikes(seed):
    """A small arc of a square lid is ambiguous (look-alikes reading 12 degrees as -168 fit
    about as well, and some seeds take them), and the noise-propagated pivot uncertainty
    says so; turned on to 38 degrees (three more pushes), every seed keeps the tracked
    poses and the pivot is within the target."""
    rel, S2, pivot = _small_arc_cube_lid(seed)
    sd = estimate_joint(rel, kind="revolute", noise=TRIAL_NOISE).pivot_std
    assert sd > PIVOT_M
    rel, S2, pivot = _small_arc_cube_lid(seed, extra_deg=(24.7, 31.5, 38.5))
    err, choice = _lid_pivot_error(rel, S2, pivot)
    assert not choice.any() and err < PIVOT_M
    assert estimate_joint(rel, kind="revolute", noise=TRIAL_NOISE).pivot_std < sd


@pytest.mark.parametrize("seed", range(6))
def test_views_of_a_track_gone_wrong_are_left_out_of_the_hinge(seed):
    # A hinge seen at 9 views over 100 degrees; at two views (not the first) part 2 is
    # tracked 3-6 cm and 5-15 degrees off (a base tracked from a strip of side face).
    axis, pivot, _, rel = _revolute_case(seed, K=9, max_angle=1.7)
    rng = np.random.default_rng(100 + seed)
    bad = np.sort(rng.choice(np.arange(1, 9), size=2, replace=False))
    off = rel.copy()
    for k in bad:
        shift = rng.normal(size=3)
        xi = np.r_[rng.uniform(0.03, 0.06) * shift / np.linalg.norm(shift), np.zeros(3)]
        xi[3:] = np.radians(rng.uniform(5.0, 15.0)) * _unit(rng)
        off[k] = rel[k] @ se3.exp(xi)
    keep = hinge_inliers(off)
    expected = np.ones(9, dtype=bool)
    expected[bad] = False
    assert np.array_equal(keep, expected)
    robust = estimate_joint(off[keep], kind="revolute")
    assert point_line_distance(robust.pivot, pivot, axis) < 3e-3
    assert np.degrees(axis_angle_error(robust.axis, axis)) < 2.0  # 0.5 deg noise per part
    # Clean views are all kept.
    assert hinge_inliers(rel).all()


def test_hinge_inliers_keep_the_first_view_and_enough_views():
    _, _, _, rel = _revolute_case(3, K=6, max_angle=1.2)
    off = rel.copy()
    off[0] = rel[0] @ se3.exp(np.r_[0.05, 0.0, 0.0, 0.0, 0.0, 0.2])
    assert hinge_inliers(off)[0]  # the reference stays, whatever its residual
    # A tolerance nothing meets still keeps `min_views` views, the first among them.
    keep = hinge_inliers(rel, tolerance=1e-9, min_views=4)
    assert keep.sum() == 4 and keep[0]
    assert hinge_inliers(rel[:3]).all()  # no more views than min_views: all kept
    with pytest.raises(ValueError, match="tolerance"):
        hinge_inliers(rel, tolerance=0.0)
    with pytest.raises(ValueError, match="min_views"):
        hinge_inliers(rel, min_views=1)
    with pytest.raises(ValueError, match="part1_T_part2"):
        hinge_inliers(rel[:1])


@pytest.mark.parametrize("seed", range(6))
def test_prismatic_axis_and_range(seed):
    rng = np.random.default_rng(seed)
    axis = _unit(rng)
    s = np.linspace(0.0, 0.05, 8)
    motions = np.stack([np.eye(4)] * len(s))
    motions[:, :3, 3] = s[:, None] * axis
    rel0 = _random_pose(rng, 0.1)
    w1, w2 = _tracks(rng, motions, rel0)
    est = estimate_joint(relative_poses(w1, w2))
    assert est.type == "prismatic"
    e_axis = np.degrees(axis_angle_error(est.axis, axis, signed=True))
    assert e_axis < AXIS_DEG and e_axis < 4 * est.axis_std_deg
    assert est.range[1] == pytest.approx(0.05, abs=0.004)
    np.testing.assert_allclose(est.pivot, rel0[:3, 3], atol=0.005)


@pytest.mark.parametrize("seed", range(6))
def test_rigid_pairs_stay_rigid_however_part1_moves(seed):
    """Ten views with the tracker's noise given (as an exploration gives it), and forty with
    the noise estimated from them. (Ten views and no noise given leave it to the data: part
    1's turn makes the relative noise anisotropic, and a slide along its widest direction
    can win, as at seed 2.)"""
    rng = np.random.default_rng(seed)
    for frames, noise in ((10, NOISE), (40, None)):
        motions = np.stack([np.eye(4)] * frames)
        w1, w2 = _tracks(rng, motions, _random_pose(rng, 0.1))
        est = estimate_joint(relative_poses(w1, w2), noise=noise)
        assert est.type == "rigid", (frames, est.probabilities)
        assert est.range == (0.0, 0.0) and not est.axis.any()


def test_the_noise_decides_what_counts_as_motion():
    """Two views 3 degrees apart about a pin 7 cm from part 2: a turn under 0.3 degree of
    noise, no motion under 3 degrees (the BIC's penalty against a few noise sigmas)."""
    rel0 = se3.exp(np.r_[0.07, 0.0, 0.0, 0.0, 0.0, 0.3])
    turn = _rotation_about([0, 0, 1.0], np.zeros(3), np.radians(3))
    views = np.stack([rel0, turn @ rel0])
    assert estimate_joint(views, noise=(3e-4, np.radians(0.3))).type == "revolute"
    assert estimate_joint(views, noise=(3e-3, np.radians(3.0))).type == "rigid"


def test_line_distance_closed_forms():
    x, y, z = np.eye(3)
    # Skew lines: the x axis and a line along y lifted by 0.3.
    assert line_distance([0, 0, 0], x, [5.0, -2.0, 0.3], y) == pytest.approx(0.3)
    # Intersecting lines are at distance zero; the order of the lines does not matter.
    assert line_distance([1.0, 0, 0], x, [2.0, 0, 0], x + y) == pytest.approx(0.0, abs=1e-15)
    assert line_distance([0.2, 0.1, 0], y, [0, 0, 0.5], x) == pytest.approx(0.5)
    assert line_distance([0, 0, 0.5], x, [0.2, 0.1, 0], y) == pytest.approx(0.5)
    # Parallel lines (both signs), and a line with itself.
    assert line_distance([0, 0, 0], z, [0.3, 0.4, 7.0], -z) == pytest.approx(0.5)
    assert line_distance([0, 0, 0], z, [0, 0, 3.0], 2 * z) == 0.0
    # Nearly parallel: continuous with the parallel answer.
    tilt = z + 1e-10 * x
    assert line_distance([0, 0, 0], z, [0.3, 0.4, 0], tilt) == pytest.approx(0.5, rel=1e-6)
    assert point_line_distance([0, 3.0, 4.0], [7.0, 0, 0], x) == pytest.approx(5.0)


def test_line_distance_is_invariant_under_rigid_motion():
    rng = np.random.default_rng(3)
    for _ in range(20):
        p1, p2 = rng.normal(size=3), rng.normal(size=3)
        d1, d2 = _unit(rng), _unit(rng)
        T = _random_pose(rng)
        R, t = T[:3, :3], T[:3, 3]
        before = line_distance(p1, d1, p2, d2)
        after = line_distance(R @ p1 + t, R @ d1, R @ p2 + t, R @ d2)
        assert after == pytest.approx(before, rel=1e-9, abs=1e-12)
        # Brute force: the minimum over a fine grid of points on both lines.
        s = np.linspace(-20, 20, 4001)
        a = p1 + s[:, None] * d1
        # For each point of line 1, the exact distance to line 2; minimised over the grid.
        r = a - p2
        dist = np.linalg.norm(r - (r @ d2)[:, None] * d2, axis=1)
        assert dist.min() >= before - 1e-12
        assert dist.min() == pytest.approx(before, abs=2e-3)


def test_axis_angle_error_ignores_sign_unless_asked():
    assert axis_angle_error([0, 0, 1.0], [0, 0, -2.0]) == 0.0
    assert axis_angle_error([0, 0, 1.0], [0, 0, -1.0], signed=True) == pytest.approx(np.pi)
    assert axis_angle_error([1.0, 0, 0], [1.0, 1e-9, 0]) == pytest.approx(1e-9)


def test_urdf_joint_reproduces_the_revolute_motion():
    axis, pivot, _, rel = _revolute_case(11)
    est = estimate_joint(rel)
    xml = to_urdf(est, rel[0], parent="base", child="lid", name="hinge")
    robot = ET.fromstring(xml)
    assert [link.get("name") for link in robot.findall("link")] == ["base", "lid", "lid_axis"]
    j, offset = robot.findall("joint")
    assert j.get("type") == "revolute" and j.get("name") == "hinge"
    assert j.find("parent").get("link") == "base" and j.find("child").get("link") == "lid_axis"
    assert offset.get("type") == "fixed" and offset.find("child").get("link") == "lid"
    o = j.find("origin")
    xyz = np.array(o.get("xyz").split(), float)
    r, p_, y = np.array(o.get("rpy").split(), float)
    Rx = se3.exp([0, 0, 0, r, 0, 0])[:3, :3]
    Ry = se3.exp([0, 0, 0, 0, p_, 0])[:3, :3]
    Rz = se3.exp([0, 0, 0, 0, 0, y])[:3, :3]
    J = np.eye(4)
    J[:3, :3], J[:3, 3] = Rz @ Ry @ Rx, xyz
    a_j = np.array(j.find("axis").get("xyz").split(), float)
    lim = j.find("limit")
    lo, hi = float(lim.get("lower")), float(lim.get("upper"))
    assert (lo, hi) == pytest.approx(est.range, abs=1e-5)
    # Child geometry sits at J^-1 rel_0 in the joint frame; at joint value q the part is at
    # J Exp(q a_j) J^-1 rel_0, which must be the true hinge motion about (pivot, axis).
    C = np.linalg.inv(J) @ rel[0]
    q = 0.5
    got = J @ se3.exp(np.r_[np.zeros(3), q * a_j]) @ C
    sign = np.sign(est.axis @ axis)
    want = _rotation_about(axis, pivot, sign * q) @ rel[0]
    np.testing.assert_allclose(got[:3, :3], want[:3, :3], atol=0.03)
    np.testing.assert_allclose(got[:3, 3], want[:3, 3], atol=0.006)


def test_urdf_for_rigid_and_prismatic():
    rel = np.stack([np.eye(4), np.eye(4)])
    rel[:, :3, 3] = [0.1, 0, 0]
    fixed = ET.fromstring(to_urdf(estimate_joint(rel), rel[0])).find("joint")
    assert fixed.get("type") == "fixed" and fixed.find("axis") is None
    rel[1, :3, 3] = [0.1, 0.05, 0]
    slide = ET.fromstring(to_urdf(estimate_joint(rel), rel[0])).find("joint")
    assert slide.get("type") == "prismatic"

    def vec(tag):
        return np.array(slide.find(tag).get("xyz").split(), float)

    np.testing.assert_allclose(vec("axis"), [0, 1, 0])
    np.testing.assert_allclose(vec("origin"), [0.1, 0, 0])


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="track"):
        estimate_joint(np.eye(4))
    with pytest.raises(ValueError, match="at least 2"):
        estimate_joint(np.eye(4)[None])
    with pytest.raises(ValueError, match="noise"):
        estimate_joint(np.stack([np.eye(4)] * 2), noise=[0.1])
    with pytest.raises(ValueError, match="rigid transforms"):
        estimate_joint(np.stack([np.eye(4), 2 * np.eye(4)]))
    with pytest.raises(ValueError, match="finite"):
        estimate_joint(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="min_rotation"):
        JointThresholds(min_rotation=-1.0)
    with pytest.raises(ValueError, match="world_T_part1 and world_T_part2"):
        relative_poses(np.stack([np.eye(4)] * 2), np.stack([np.eye(4)] * 3))
    with pytest.raises(ValueError, match="d2"):
        line_distance([0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="p1"):
        line_distance([0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0])
    with pytest.raises(TypeError, match="estimate"):
        to_urdf("revolute", np.eye(4))
    est = estimate_joint(np.stack([np.eye(4)] * 2))
    with pytest.raises(ValueError, match="child"):
        to_urdf(est, np.eye(4), child="a<b")
    with pytest.raises(ValueError, match="part1_T_part2"):
        to_urdf(est, np.eye(3))
    two, turned = np.stack([np.eye(4)] * 2), _quarter_turns(np.zeros(3))
    with pytest.raises(ValueError, match="alternatives2 must start with the identity"):
        resolve_hinge_ambiguities(two, turned, turned[::-1])
    with pytest.raises(ValueError, match="alternatives1"):
        resolve_hinge_ambiguities(two, np.eye(3), turned)
    with pytest.raises(ValueError, match="at least 2"):
        resolve_hinge_ambiguities(two[:1], turned, turned)
