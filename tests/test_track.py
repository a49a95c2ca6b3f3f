"""``artreg track`` on a simulated push: recorded to a folder, a ROS 2 bag and a ROS 1 bag
(camera, arms' joints, tactile pads, robot mask, ground truth), replayed through the command
line, it gives the live run's trajectories and ground-truth errors; the live run itself is
scored against the simulator's link poses."""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pybullet")
pytest.importorskip("rosbags")

from artreg.cli import main
from artreg.recording import RecordingWriter
from artreg.ros import BagWriter
from artreg.track import FrameTracker

FRAMES = 6


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The recorder's push scene (the tactile arm pushes a red cuboid 1.2 cm a frame near one
    end, beside a still blue cube; the arm in view, masked), recorded three ways and tracked
    live; the simulator's base poses (as recorded with each frame) kept beside."""
    from artreg.sim.recorder import push_scene

    out = tmp_path_factory.mktemp("track")
    live, truth, contacts = [], [], 0
    with (
        RecordingWriter(out / "rec") as folder,
        BagWriter(out / "bag2") as bag2,
        BagWriter(out / "run.bag") as bag1,
    ):
        tracker = FrameTracker()
        for frame, pushed in push_scene([folder, bag2, bag1], frames=FRAMES):
            contacts += len(frame.contact_points()) > 0
            live.append(tracker.step(frame))
            box = pushed
            truth.append({int(k.split(":")[0]): T for k, T in frame.ground_truth.items()})
    return {
        "out": out,
        "live": live,
        "truth": truth,
        "links": tracker.links,
        "contacts": contacts,
        "box": box,
    }


def _replay(src: Path, out: Path, *extra: str) -> dict:
    assert main(["track", "--input", str(src), "--out", str(out), *extra]) == 0
    return json.loads((out / "trajectories.json").read_text())


def test_the_live_run_tracks_both_objects_against_the_simulators_truth(run):
    live, truth = run["live"], run["truth"]
    assert all(len(r.parts) == 2 for r in live)
    assert sorted(run["links"]) == sorted(f"{b}:-1" for b in truth[0])
    # Independent of the pipeline's own scoring: each part's first-frame frame carried by its
    # body's true motion (the simulator's base poses).
    for i, key in enumerate(run["links"]):
        body = int(key.split(":")[0])
        rel = np.linalg.inv(truth[0][body]) @ live[0].parts[i].world_T_part
        errs = [
            np.linalg.norm(r.parts[i].world_T_part[:3, 3] - (t[body] @ rel)[:3, 3])
            for r, t in zip(live, truth, strict=True)
        ]
        np.testing.assert_allclose([r.parts[i].gt_error for r in live], errs, atol=1e-9)
        # Measured: the pushed cuboid within 4.2 mm, the still cube within 0.3 mm.
        assert max(errs) < (0.01 if body == run["box"] else 0.002)
    pushed = run["links"].index(f"{run['box']}:-1")
    moved = live[-1].parts[pushed].world_T_part[:3, 3] - live[0].parts[pushed].world_T_part[:3, 3]
    assert np.linalg.norm(moved) > 0.03  # the cuboid did move (~4.5 cm)
    assert run["contacts"] >= 3  # and the pads touched it: tactile points were fused


@pytest.mark.parametrize("source", ["rec", "bag2", "run.bag"])
def test_a_replay_gives_the_live_trajectories_and_errors(run, source, tmp_path):
    doc = _replay(run["out"] / source, tmp_path)
    assert doc["frames_tracked"] == FRAMES and doc["skipped"] == []
    assert [p["ground_truth_link"] for p in doc["parts"]] == run["links"]
    for i, part in enumerate(doc["parts"]):
        rows = part["trajectory"]
        assert [r["frame"] for r in rows] == list(range(FRAMES))
        for live, row in zip(run["live"], rows, strict=True):
            s = live.parts[i]
            np.testing.assert_allclose(row["world_T_part"], s.world_T_part, rtol=0, atol=1e-9)
            np.testing.assert_allclose(row["covariance"], s.covariance, rtol=1e-6, atol=1e-15)
            assert row["lost"] == s.lost
            assert row["gt_error_m"] == pytest.approx(s.gt_error, abs=1e-9)
        errs = [s.parts[i].gt_error for s in run["live"]]
        assert part["summary"]["mean_gt_error_m"] == pytest.approx(np.mean(errs), abs=1e-9)
    # The CSV says what the JSON says.
    with (tmp_path / "part_0.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == FRAMES
    first = doc["parts"][0]["trajectory"][-1]
    assert float(table[-1]["x"]) == first["position"][0]
    assert float(table[-1]["cov_5_5"]) == first["covariance"][5][5]
    assert table[-1]["lost"] == "0"
    for png in ("trajectories.png", "errors.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_corrupt_frame_is_skipped_and_reported(run, tmp_path, capsys):
    rec = tmp_path / "rec"
    shutil.copytree(run["out"] / "rec", rec)
    data = (rec / "frames/000002.npz").read_bytes()
    (rec / "frames/000002.npz").write_bytes(data[:100])
    doc = _replay(rec, tmp_path / "out")
    assert doc["frames_tracked"] == FRAMES - 1
    assert [s["index"] for s in doc["skipped"]] == [2]
    assert "skipped frame 2" in capsys.readouterr().err
    assert [r["frame"] for r in doc["parts"][0]["trajectory"]] == [0, 1, 3, 4, 5]


def test_a_missing_topic_lists_what_the_bag_has(run, tmp_path, capsys):
    code = main(["track", "--input", str(run["out"] / "bag2"), "--topics", "/camera/nope"])
    assert code == 2
    err = capsys.readouterr().err
    assert "'/camera/nope' is not in the bag" in err
    assert "/camera/depth/image_raw (sensor_msgs/msg/Image)" in err
    assert main(["track", "--input", str(tmp_path / "nothing")]) == 2
    assert "nothing at" in capsys.readouterr().err


def test_viz_rerun_writes_an_rrd_with_the_logged_entities(run, tmp_path):
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader

    _replay(run["out"] / "rec", tmp_path, "--viz", "rerun", "--max-frames", "3")
    rrd = tmp_path / "track.rrd"
    paths = {c.entity_path for c in RrdReader(rrd).stream()}
    for want in (
        "/world/cloud",
        "/world/segments/0",
        "/world/segments/1",
        "/world/parts/0",
        "/world/parts/1/axes",
        "/world/parts/0/covariance",
        "/plots/parts/0/sigma_mm",
        "/plots/parts/1/gt_error_mm",
        "/world/tactile/left",
        "/plots/tactile/right",
    ):
        assert want in paths, want


def test_viz_rerun_without_rerun_says_how_to_install_and_still_plots(
    run, tmp_path, monkeypatch, capsys
):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun now raises ImportError
    _replay(run["out"] / "rec", tmp_path, "--viz", "rerun", "--max-frames", "2")
    assert "pip install 'artreg[rerun]'" in capsys.readouterr().err
    assert not (tmp_path / "track.rrd").exists()
    assert (tmp_path / "trajectories.png").exists() and (tmp_path / "part_1.csv").exists()


def test_evo_ape_reads_the_tum_trajectories(run, tmp_path):
    """``evo_ape tum gt_part_<i>.tum part_<i>.tum`` on a replay's output: its translation
    errors (no alignment) are the ground-truth errors trajectories.json reports, frame by
    frame, computed by evo from the two TUM files alone."""
    import io
    import os
    import subprocess
    import zipfile

    evo_ape = Path(sys.executable).with_name("evo_ape")
    if not evo_ape.exists():
        pytest.skip("evo is not installed (the dev extra)")
    doc = _replay(run["out"] / "bag2", tmp_path)
    env = {**os.environ, "HOME": str(tmp_path)}  # evo keeps its settings in ~/.evo
    for part in doc["parts"]:
        i = part["part"]
        est, gt = tmp_path / f"part_{i}.tum", tmp_path / f"gt_part_{i}.tum"
        assert len(est.read_text().splitlines()) == FRAMES + 1  # a header, a line a frame
        results = tmp_path / f"ape_{i}.zip"
        out = subprocess.run(
            [str(evo_ape), "tum", str(gt), str(est), "--save_results", str(results)],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
            check=True,
        )
        assert "APE w.r.t. translation part" in out.stdout
        with zipfile.ZipFile(results) as z:
            errors = np.load(io.BytesIO(z.read("error_array.npy")))
            stamps = np.load(io.BytesIO(z.read("timestamps.npy")))
        rows = part["trajectory"]
        np.testing.assert_allclose(stamps, [r["time"] for r in rows], atol=1e-9)
        np.testing.assert_allclose(errors, [r["gt_error_m"] for r in rows], rtol=1e-9, atol=1e-12)
