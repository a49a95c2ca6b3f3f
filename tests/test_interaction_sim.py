"""Seeded exploration trials in the simulated world end with the right joint type.

The truth is the simulator's joint (its type, axis and pivot). The part poses come from the
``"groundtruth"`` observer: the simulator's link poses with tracker-like noise (1 mm, 0.5
degree per coordinate) -- a stand-in for the tracker, which does not yet track pushed parts
well enough for these checks (see BENCHMARKS.md, "Interactive perception"). Everything else
is the real pipeline: segmentation of the first frame, the greedy policy, pushes and
hold-pulls on the simulated arms with their tactile pads. Seed 1 is the one whose four
trials run fastest (about 6 s each); seed 0 passes too (measured with ``artreg explore``).
"""

from __future__ import annotations

import pytest

from artreg.interaction.explore import run_trial

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("joint", ["rigid", "revolute", "revolute-top", "prismatic"])
def test_a_seeded_trial_ends_with_the_right_type(joint):
    row = run_trial(joint, 1, observer="groundtruth").row
    assert row["inferred_joint"] == row["true_joint"], row
    assert row["final"] and row["actions"] == 3, row
    if row["true_joint"] != "rigid":
        assert row["axis_error_deg"] <= 5.0, row
    if row["true_joint"] == "revolute":
        assert row["pivot_error_m"] <= 0.01, row


def test_bad_trial_arguments_are_named():
    with pytest.raises(ValueError, match="joint"):
        run_trial("ball", 0)
    with pytest.raises(ValueError, match="observer"):
        run_trial("rigid", 0, observer="oracle")
