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


def test_the_camera_is_logged_with_its_pose_pinhole_and_images(tmp_path):
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader

    T = np.eye(4)
    T[:3, 3] = [0.1, -0.2, 0.8]
    frame = RGBDFrame(np.zeros((12, 16, 3), np.uint8), np.full((12, 16), 0.7), K, T, timestamp=0.5)
    with viz.session("rerun:save", tmp_path / "cam.rrd") as log:
        log.frame(frame)
    chunks = list(RrdReader(tmp_path / "cam.rrd").stream())
    paths = {c.entity_path for c in chunks}
    assert {"/world/camera", "/world/camera/image", "/world/camera/image/depth"} <= paths


@pytest.mark.parametrize(
    ("text", "target"),
    [
        ("none", None),
        (None, None),
        ("rerun", ("save", None)),
        ("rerun:save", ("save", None)),
        ("rerun:spawn", ("spawn", None)),
        ("rerun:connect", ("connect", None)),
        (
            "rerun:connect:rerun+http://10.0.0.2:9876/proxy",
            ("connect", "rerun+http://10.0.0.2:9876/proxy"),
        ),
    ],
)
def test_viz_values_name_rerun_s_sinks(text, target):
    assert viz.parse_viz(text) == target


@pytest.mark.parametrize("text", ["matplotlib", "rerun:show", "rerun:spawn:host", "Rerun"])
def test_an_unknown_viz_value_lists_the_forms(text):
    with pytest.raises(ValueError, match="rerun:connect"):
        viz.parse_viz(text)


def test_spawn_and_connect_stream_instead_of_writing_a_file(tmp_path, monkeypatch):
    rr = pytest.importorskip("rerun")
    calls = []
    monkeypatch.setattr(rr.RecordingStream, "spawn", lambda self, **kw: calls.append("spawn"))
    monkeypatch.setattr(
        rr.RecordingStream, "connect_grpc", lambda self, url=None, **kw: calls.append(url)
    )
    with viz.session("rerun:spawn", tmp_path / "a.rrd") as log:
        assert log.path is None
    with viz.session("rerun:connect:rerun+http://h:1/proxy", tmp_path / "b.rrd"):
        pass
    assert calls == ["spawn", "rerun+http://h:1/proxy"]
    assert not any(tmp_path.iterdir())
