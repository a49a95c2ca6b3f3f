"""The control loop's observer carries on with trackers started elsewhere (``artreg demo``
hands it the exploration's): its per-part bookkeeping follows the adopted trackers."""

from __future__ import annotations

import numpy as np
import pytest

from artreg import Tracker
from artreg.control.observer import SegmentTracker
from support.robot import stub_robot


def _tracker(x: float) -> Tracker:
    rng = np.random.default_rng(0)
    T = np.eye(4)
    T[0, 3] = x
    return Tracker(rng.uniform(-0.05, 0.05, (200, 3)), T)


def test_adopted_trackers_are_tracked_parts_not_lost() -> None:
    obs = SegmentTracker(stub_robot(), parts=2)
    trackers = [_tracker(0.0), _tracker(0.2)]
    obs.adopt(trackers)
    assert obs.trackers == trackers and obs.trackers is not trackers
    assert obs.lost == [False, False]


def test_adopting_the_wrong_number_of_trackers_names_the_argument() -> None:
    obs = SegmentTracker(stub_robot(), parts=2)
    with pytest.raises(ValueError, match="trackers must hold 2"):
        obs.adopt([_tracker(0.0)])
