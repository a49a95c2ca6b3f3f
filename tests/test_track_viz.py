"""The rerun interface the runners call: a session makes the active log, logs what it is
given (clouds, segments, part frames, ellipsoids, tactile pads or sensors), and restores the
no-op log after."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from artreg import viz
from artreg.robots import CameraIntrinsics, RGBDFrame, TactileReading

K = CameraIntrinsics(16, 12, 15.0, 15.0, 7.5, 5.5)


def test_no_session_means_a_no_op_log_and_none_writes_no_file(tmp_path):
    assert type(viz.active()) is viz.NullLog
    with viz.session("none", tmp_path / "x.rrd") as log:
        assert viz.active() is log and log.path is None
        log.frame(None)
        log.parts([np.eye(4)])
    assert not (tmp_path / "x.rrd").exists()
    with pytest.raises(ValueError, match="kind"):
        with viz.session("matplotlib", tmp_path / "x.rrd"):
            pass


def test_a_rerun_session_logs_what_the_runners_give_it(tmp_path):
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader

    rng = np.random.default_rng(0)
    frame = RGBDFrame(
        rng.integers(0, 256, (12, 16, 3), dtype=np.uint8),
        rng.uniform(0.5, 1.0, (12, 16)),
        K,
        np.eye(4),
        timestamp=0.25,
    )
    part = SimpleNamespace(points=rng.normal(size=(30, 3)))
    reading = TactileReading(
        0.25,
        rng.normal(size=(4, 3)),
        rng.normal(size=(4, 3)),
        np.abs(rng.normal(size=(4, 3))),
        True,
    )
    sensor = SimpleNamespace(name="left", read=lambda: reading)
    with viz.session("rerun", tmp_path / "run.rrd") as log:
        assert viz.active() is log
        for _ in range(2):
            viz.active().frame(frame, [part], [sensor])
            viz.active().parts([np.eye(4)], [np.diag([1e-6, 4e-6, 9e-6, 1e-4, 1e-4, 1e-4])])
    assert type(viz.active()) is viz.NullLog
    paths = {c.entity_path for c in RrdReader(tmp_path / "run.rrd").stream()}
    assert {
        "/world/cloud",
        "/world/segments/0",
        "/world/parts/0",
        "/world/parts/0/covariance",
        "/world/tactile/left",
        "/plots/tactile/left",
        "/plots/parts/0/sigma_mm",
    } <= paths
