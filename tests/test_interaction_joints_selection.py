"""Joint type selection on simulated tracks with real-looking noise (issue 25's rates).

Tracks from tests/support/joint_tracks.py: drawers pulled 5-40 cm, doors turned 10-90 degrees
at 0.2-1 m, rigid pairs; 150-300 frames; positions 1-3 mm, orientations 5-30 degrees drifting
with outliers, a few position outliers. The truth is the simulated joint. Seeds 0-999 are the
estimator's development range (benches/bench_joint_selection.py); 10000-10199 and 20000-20199
were this test's earlier ranges, each looked at while changing the estimator, so they are
development seeds too; the test asserts on 40000-40199, not looked at while tuning.
"""

from __future__ import annotations

import numpy as np
import pytest

from artreg.interaction.joints import axis_angle_error, estimate_joint, line_distance
from support.joint_tracks import KINDS, simulate

SEEDS = range(40_000, 40_200)


@pytest.fixture(scope="module")
def tracks():
    return {kind: [simulate(kind, s) for s in SEEDS] for kind in KINDS}


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["poses", "positions"])
def test_the_type_is_right_in_99_percent_of_tracks_and_the_joint_within_target(tracks, mode):
    """Issue 25's targets: the type right in at least 99 % of the tracks of each kind, the
    median axis error at most 3 degrees and the median pivot error at most 1 cm."""
    for kind in KINDS:
        right, axis_err, pivot_err = 0, [], []
        for tr in tracks[kind]:
            est = estimate_joint(tr.poses if mode == "poses" else tr.poses[:, :3, 3])
            if est.type != kind:
                continue
            right += 1
            if kind != "rigid":
                axis_err.append(np.degrees(axis_angle_error(est.axis, tr.axis)))
            if kind == "revolute":
                pivot_err.append(line_distance(est.pivot, est.axis, tr.pivot, tr.axis))
        assert right >= 0.99 * len(SEEDS), (kind, mode, right)
        if kind != "rigid":
            assert np.median(axis_err) <= 3.0, (kind, mode)
        if kind == "revolute":
            assert np.median(pivot_err) <= 0.01, (kind, mode)


def test_a_drawer_whose_orientation_turns_with_the_pull_stays_a_drawer():
    """30 cm along a clean line (1 mm), while the tracked orientation turns 25 degrees with
    the pull about an axis across it (the drift of a detector on a thin drawer front): the
    positions show no arc, so the turn is the orientation's error, not a hinge."""
    rng = np.random.default_rng(3)
    k = 200
    s = np.linspace(0.0, 0.3, k)
    poses = np.tile(np.eye(4), (k, 1, 1))
    poses[:, :3, 3] = np.c_[s, np.zeros(k), np.zeros(k)] + rng.normal(size=(k, 3)) * 1e-3
    angle = np.radians(25.0) * s / s[-1] + rng.normal(size=k) * np.radians(3.0)
    c, sn = np.cos(angle), np.sin(angle)
    poses[:, 0, 0], poses[:, 0, 1], poses[:, 1, 0], poses[:, 1, 1] = c, -sn, sn, c
    est = estimate_joint(poses)
    assert est.type == "prismatic", est.probabilities
    assert np.degrees(axis_angle_error(est.axis, [1.0, 0, 0])) < 1.0


def test_a_revolute_fit_uses_the_circle_of_the_positions():
    """A door whose orientations are noise alone (30 degrees, drifting): the hinge comes
    from its positions' arc (axis across the arc's plane, through its centre). The final
    fit with the orientations weighed is within 0.25 degrees of the same fit with them not
    weighed at all (EM restarted from the positions' fit, which alone moves the axis by
    about a degree, within the 2-degree uncertainty the positions leave on this 23-degree
    arc), and the hinge is the simulated one within issue 25's tolerances."""
    from artreg import se3
    from artreg.interaction.joints import models

    tr = simulate("revolute", 10_500)
    poses = tr.poses.copy()
    rng = np.random.default_rng(0)
    k = len(poses)
    turns = np.cumsum(rng.normal(size=(k, 3)), axis=0) * np.radians(30) / np.sqrt(k)
    poses[:, :3, :3] = se3.exp(np.c_[np.zeros((k, 3)), turns])[:, :3, :3]
    est = estimate_joint(poses)
    circle = estimate_joint(poses[:, :3, 3])
    assert est.type == circle.type == "revolute"
    noise = models.Noise(models.PRIOR_POSITION_SIGMA, models.PRIOR_ORIENTATION_SIGMA)
    arc = models.fit_model(
        "revolute", models.Track(poses[:, :3, 3], None), noise, np.random.default_rng(0)
    )
    full = models.Track(poses[:, :3, 3], poses[:, :3, :3])
    unweighed = models.fit_model(
        "revolute", full, noise, np.random.default_rng(0), (1.0, 0.0), start=arc
    )
    assert unweighed is not None
    assert np.degrees(axis_angle_error(est.axis, unweighed.params["a"][0])) < 0.25
    assert line_distance(est.pivot, est.axis, circle.pivot, circle.axis) < 0.002
    assert np.degrees(axis_angle_error(est.axis, tr.axis)) < 3.0
    assert line_distance(est.pivot, est.axis, tr.pivot, tr.axis) < 0.01


def test_every_models_score_is_reported():
    tr = simulate("prismatic", 10_600)
    est = estimate_joint(tr.poses)
    assert set(est.scores) == {"rigid", "prismatic", "revolute"}
    assert est.scores["prismatic"].bic == min(s.bic for s in est.scores.values())
    assert sum(est.probabilities.values()) == pytest.approx(1.0)
    for s in est.scores.values():
        assert s.bic == pytest.approx(-2 * s.log_likelihood + s.parameters * np.log(len(tr.poses)))
    d = est.to_dict()
    assert d["type"] == "prismatic" and set(d["scores"]) == set(est.scores)


def test_known_noise_replaces_the_estimate():
    tr = simulate("revolute", 10_700)
    est = estimate_joint(tr.poses[:, :3, 3], noise=(0.002, np.radians(10)))
    assert all(s.position_sigma == 0.002 for s in est.scores.values())


def _local_level_profile(z: np.ndarray, index: np.ndarray, ratio: float) -> float:
    """Brute force for models.drift_log_likelihood at one walk-to-white ratio: the Gaussian
    density of every later inlier frame's change from the first, ``z_k = y_k - y_1``, whose
    covariance under a random walk plus white noise with a diffuse level is
    ``s^2 (1 + [k = l] + ratio * min(d_k, d_l))`` per coordinate, ``d_k`` the frames from
    the first to frame k, at the scale ``s^2`` that maximises it."""
    steps = (index[1:] - index[0]).astype(float)
    C = 1.0 + np.eye(len(steps)) + ratio * np.minimum.outer(steps, steps)
    n = z.size
    quad = float(np.einsum("ki,kl,li->", z, np.linalg.inv(C), z))
    s2 = quad / n
    return -0.5 * (n * np.log(2 * np.pi * s2) + 3 * np.linalg.slogdet(C)[1] + n)


def test_the_drift_likelihood_is_the_local_level_models_by_brute_force():
    """The Kalman filter's innovations give the exact Gaussian likelihood of a random walk
    plus white noise (at the best of the ratios it is maximised over), an outlier frame is a
    missing observation the walk goes through, and the outliers' density is added as given."""
    from artreg.interaction.joints import models

    rng = np.random.default_rng(4)
    k = 40
    res = np.cumsum(rng.normal(size=(k, 3)), axis=0) * 0.02 + rng.normal(size=(k, 3)) * 0.05
    w = np.ones(k)
    w[[7, 20, 21]] = 0.0
    gamma = 0.05
    got = models.drift_log_likelihood(res, w, gamma)
    index = np.flatnonzero(w > 0.5)
    z = res[index[1:]] - res[index[0]]
    best = max(_local_level_profile(z, index, r) for r in models.DRIFT_RATIOS)
    outliers = 3 * (np.log(gamma) + np.log(models.ORIENTATION_OUTLIER_DENSITY))
    expected = best + len(index) * np.log1p(-gamma) + outliers
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_a_position_thrown_along_a_slide_does_not_stretch_its_range():
    """A clean 10 cm slide (1 mm noise) with one frame thrown 4 cm beyond its end along the
    axis: the range's ends are the slide's (the thrown frame is an outlier), so every other
    frame keeps its density and the slide is not outscored by a hinge bending away from
    the thrown frame."""
    from artreg.interaction.joints import models

    rng = np.random.default_rng(5)
    k = 200
    axis = np.array([0.6, 0.8, 0.0])
    q = np.linspace(0.0, 0.10, k)
    t = q[:, None] * axis + rng.normal(size=(k, 3)) * 0.001
    t[-1] = 0.14 * axis
    fit = models.fit_model(
        "prismatic", models.Track(t, None), models.Noise(0.002, 0.03), np.random.default_rng(0)
    )
    assert fit is not None
    along = fit.q - fit.q[0]
    inliers = fit.w_p > 0.5
    assert not inliers[-1]
    assert np.ptp(along[inliers]) == pytest.approx(0.10, abs=0.005)
    assert estimate_joint(t).type == "prismatic"


def test_the_parabola_start_of_a_shallow_arc_is_near_its_circle():
    """Exact positions on a 12-degree arc of radius 0.8 m: the circle of curvature of their
    parabola has the arc's axis and centre (its curvature at the middle, to the parabola's
    error on a shallow arc: under 1 %)."""
    from artreg.interaction.joints import models

    axis = np.array([0.0, 0.6, 0.8])
    centre = np.array([0.1, -0.2, 0.3])
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    angles = np.radians(np.linspace(-6.0, 6.0, 100))
    t = centre + 0.8 * (np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2)
    start = models._arc_start(t, np.ones(len(t)))
    assert start is not None
    assert np.degrees(axis_angle_error(start["a"][0], axis)) < 0.1
    assert np.linalg.norm(start["c"][0] - centre) < 0.008
    assert np.linalg.norm(start["u"][0]) == pytest.approx(0.8, rel=0.01)
    straight = np.linspace(0.0, 1.0, 50)[:, None] * np.array([1.0, 0.0, 0.0])
    assert models._arc_start(straight, np.ones(50)) is None
