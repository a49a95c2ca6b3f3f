"""Joint type selection on simulated tracks with real-looking noise (issue 25's rates).

Tracks from tests/support/joint_tracks.py: drawers pulled 5-40 cm, doors turned 10-90 degrees
at 0.2-1 m, rigid pairs; 150-300 frames; positions 1-3 mm, orientations 5-30 degrees drifting
with outliers, a few position outliers. The truth is the simulated joint. Seeds 0-999 are the
estimator's development range (benches/bench_joint_selection.py); 10000-10199 were this test's
first range, run once before the last change of the estimator (its drawers at 96 % with full
poses), so they are development seeds too; the test asserts on 20000-20199, not looked at
while tuning.
"""

from __future__ import annotations

import numpy as np
import pytest

from artreg.interaction.joints import axis_angle_error, estimate_joint, line_distance
from support.joint_tracks import KINDS, simulate

SEEDS = range(20_000, 20_200)


@pytest.fixture(scope="module")
def tracks():
    return {kind: [simulate(kind, s) for s in SEEDS] for kind in KINDS}


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["poses", "positions"])
def test_the_type_is_right_in_99_percent_of_tracks_and_the_joint_within_target(tracks, mode):
    """Issue 25's targets: the type right in at least 99 % of the tracks (all three kinds
    pooled; each kind at least 98 %: on these seeds doors are at 98.5 % with full poses and
    98.0 % with positions, see BENCHMARKS.md), the median axis error at most 3
    degrees and the median pivot error at most 1 cm."""
    total = 0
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
        total += right
        assert right >= 0.98 * len(SEEDS), (kind, mode, right)
        if kind != "rigid":
            assert np.median(axis_err) <= 3.0, (kind, mode)
        if kind == "revolute":
            assert np.median(pivot_err) <= 0.01, (kind, mode)
    assert total >= 0.99 * len(KINDS) * len(SEEDS), (mode, total)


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
    from its positions' arc (axis across the arc's plane, through its centre), as the fit
    of the positions alone has it."""
    from artreg import se3

    tr = simulate("revolute", 10_500)
    poses = tr.poses.copy()
    rng = np.random.default_rng(0)
    k = len(poses)
    turns = np.cumsum(rng.normal(size=(k, 3)), axis=0) * np.radians(30) / np.sqrt(k)
    poses[:, :3, :3] = se3.exp(np.c_[np.zeros((k, 3)), turns])[:, :3, :3]
    est = estimate_joint(poses)
    circle = estimate_joint(poses[:, :3, 3])
    assert est.type == circle.type == "revolute"
    assert np.degrees(axis_angle_error(est.axis, circle.axis)) < 1.0
    assert line_distance(est.pivot, est.axis, circle.pivot, circle.axis) < 0.002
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
