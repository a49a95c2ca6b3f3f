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


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="object_kind"):
        run_trial("ball", "standard", 0)
    with pytest.raises(ValueError, match="condition"):
        run_trial("single", "dark", 0)
    with pytest.raises(TypeError, match="seed"):
        run_trial("single", "standard", 1.5)  # type: ignore[arg-type]
