"""Seeded exploration trials in the simulated world end with the right joint type.

The truth is the simulator's joint (its type, axis and pivot), never the tracker. These run
the whole pipeline (segmentation, the ArtReg tracker, pushes and hold-pulls on the simulated
arms) and take a minute or more each, so they are marked slow.
"""

from __future__ import annotations

import pytest

from artreg.interaction.explore import run_trial

pytestmark = pytest.mark.slow


@pytest.mark.parametrize(
    ("joint", "seed"),
    [
        ("rigid", 0),
        ("revolute", 0),
        ("revolute-top", 0),
        ("prismatic", 0),
    ],
)
def test_a_seeded_trial_ends_with_the_right_type(joint, seed):
    outcome = run_trial(joint, seed, observer="tracker")
    row = outcome.row
    assert row["inferred_joint"] == row["true_joint"], row
    assert row["final"], row
    if row["true_joint"] != "rigid":
        assert row["axis_error_deg"] <= 5.0, row
    if row["true_joint"] == "revolute":
        assert row["pivot_error_m"] <= 0.01, row


def test_bad_trial_arguments_are_named():
    with pytest.raises(ValueError, match="joint"):
        run_trial("ball", 0)
    with pytest.raises(ValueError, match="observer"):
        run_trial("rigid", 0, observer="oracle")
