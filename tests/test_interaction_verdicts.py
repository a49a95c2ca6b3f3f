"""An action's verdict compares two views at rest: what counts is how their errors change.

A tracker's error at a view is mostly a bias the next view keeps (the same one-view model, the
same look-alike turn). The views are simulated here as the truth (a lid on a vertical pin 4 cm
from its origin, turned or not) with a bias per part drawn at the pipeline's pose noise and kept
by both views, plus a change per view at the measured median of the tracker's changes
(``benches/bench_joint_refit.py --changes``: 0.5 mm, 0.25 degree per part). The truth is the
simulated turn; the rates are over 100 draws each.
"""

from __future__ import annotations

import numpy as np
import pytest

from artreg import se3
from artreg.interaction.belief import KinematicBelief, verdict
from artreg.interaction.joints import relative_poses
from artreg.pipeline import ExploreSettings

POSE_NOISE = np.asarray(ExploreSettings().pose_noise)
VERDICT_NOISE = np.asarray(ExploreSettings().verdict_noise)
CHANGE = np.r_[np.full(3, 5e-4), np.full(3, np.radians(0.25))]
DRAWS = 100


def _views(turn_deg: float, rng: np.random.Generator) -> np.ndarray:
    """Part 2 in part 1's frame at the views before and after a push turned it `turn_deg`."""
    lid = np.eye(4)
    lid[:3, 3] = (0.04, 0.0, 0.05)
    turned = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, np.radians(turn_deg)]) @ lid
    bias = [rng.normal(size=6) * POSE_NOISE for _ in range(2)]
    views = [
        [se3.plus(T, b + rng.normal(size=6) * CHANGE) for T, b in zip(truth, bias, strict=True)]
        for truth in ((np.eye(4), lid), (np.eye(4), turned))
    ]
    v = np.array(views)
    return relative_poses(v[:, 0], v[:, 1])


def _revolute_share(turn_deg: float, noise: np.ndarray, seed: int) -> float:
    rng = np.random.default_rng(seed)
    return float(
        np.mean(
            [verdict(_views(turn_deg, rng), True, noise)[0] == "revolute" for _ in range(DRAWS)]
        )
    )


def _none_share(noise: np.ndarray, seed: int) -> float:
    rng = np.random.default_rng(seed)
    return float(
        np.mean([verdict(_views(0.0, rng), True, noise)[0] == "none" for _ in range(DRAWS)])
    )


@pytest.mark.slow
def test_a_bias_both_views_keep_is_no_motion():
    """No turn: "none" under the verdict noise (100 of 100 at this seed; >= 97 %)."""
    assert _none_share(VERDICT_NOISE, 1) >= 0.97


@pytest.mark.slow
@pytest.mark.parametrize(("turn", "at_least"), [(6.0, 0.85), (9.0, 0.97)])
def test_a_lid_pushed_a_few_degrees_turned(turn, at_least):
    """6 and 9 degree turns read revolute under the verdict noise (98 and 100 of 100 at this
    seed); under the per-view pose noise, which counts the bias as if each view drew its
    own, 0 and 26 of 100 (asserted: at most 40 %) -- the stacked lids' pushes of 5-9 degrees
    that read "none" in the interaction trials."""
    assert _revolute_share(turn, VERDICT_NOISE, 2) >= at_least
    assert _revolute_share(turn, POSE_NOISE, 2) <= 0.4


def test_the_belief_rejects_a_bad_noise():
    with pytest.raises(ValueError, match="noise"):
        KinematicBelief(noise=(0.002, 0.0, 1.0))
