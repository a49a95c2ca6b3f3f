"""``artreg track`` as a command: its help (defaults, exit codes), the output root, exit codes
0 / 1 / 2, errors and warnings on stderr, the progress bar, and missing extras reported
before any work starts. The input is a recording folder of a box moving on a table
(tests/support/clouds.py), so no simulator is needed."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from artreg.cli import build_parser, main
from artreg.recording import RecordedFrame, RecordingWriter
from support.clouds import moving_box

pytest.importorskip("scipy")


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:  # type: ignore[no-untyped-def]
    scene = moving_box(frames=4, seed=3)
    folder = tmp_path_factory.mktemp("box") / "rec"
    with RecordingWriter(folder) as w:
        for i, (cloud, colours) in enumerate(zip(scene.clouds, scene.colours, strict=True)):
            w.write(
                RecordedFrame(0.1 * i, scene.world_T_camera, points=cloud, point_colors=colours)
            )
    return folder


def test_help_shows_the_defaults_and_the_exit_codes(capsys) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["track", "--help"])
    text = capsys.readouterr().out
    flat = " ".join(text.split())
    assert "output folder (default: artreg-out/track)" in flat and "(default: 2)" in flat
    assert "exit codes:" in text and "  2  bad usage or input" in text


def test_the_default_output_root_and_a_progress_bar_on_stderr(
    recording, tmp_path, monkeypatch, capsys
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["track", "--input", str(recording)]) == 0
    out = tmp_path / "artreg-out" / "track"
    for name in ("trajectories.json", "part_0.csv", "part_0.tum", "trajectories.png"):
        assert (out / name).exists(), name
    captured = capsys.readouterr()
    assert "100%" in captured.err and "4/4" in captured.err  # tqdm's bar, with its counts
    assert "frames tracked" in captured.out and "frames:" not in captured.out


def test_no_part_in_any_frame_exits_1(tmp_path, capsys) -> None:
    rng = np.random.default_rng(0)
    with RecordingWriter(tmp_path / "empty") as w:  # points far apart: no plane, no parts
        for i in range(2):
            w.write(RecordedFrame(0.1 * i, np.eye(4), points=rng.uniform(-5, 5, (50, 3))))
    assert main(["track", "--input", str(tmp_path / "empty"), "--out", str(tmp_path / "o")]) == 1
    assert "no part was found" in capsys.readouterr().err
    doc = json.loads((tmp_path / "o" / "trajectories.json").read_text())
    assert doc["frames_tracked"] == 0


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--input", "nowhere"], ["nothing at"]),
        (["--input", "{rec}", "--topics", "/camera/points"], ["--topics applies to ROS bags"]),
        (["--input", "{rec}", "--max-frames", "0"], ["--max-frames must be >= 1"]),
    ],
)
def test_bad_usage_exits_2_on_stderr_and_writes_nothing(
    recording, tmp_path, capsys, argv, words
) -> None:
    out = tmp_path / "out"
    argv = [a.format(rec=recording) for a in argv]
    assert main(["track", *argv, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and all(w in captured.err for w in words), captured.err
    assert not out.exists()


def test_a_missing_extra_is_reported_with_its_pip_line_before_any_work(
    recording, tmp_path, monkeypatch, capsys
) -> None:
    real = importlib.util.find_spec

    def without(*names: str):  # type: ignore[no-untyped-def]
        return lambda name, *a: None if name in names else real(name, *a)

    monkeypatch.setattr(importlib.util, "find_spec", without("scipy"))
    assert main(["track", "--input", str(recording), "--out", str(tmp_path / "a")]) == 2
    assert "pip install 'artreg[perception]'" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
    bag = tmp_path / "x.bag"
    bag.write_bytes(b"")
    monkeypatch.setattr(importlib.util, "find_spec", without("rosbags"))
    assert main(["track", "--input", str(bag), "--out", str(tmp_path / "b")]) == 2
    assert "pip install 'artreg[ros]'" in capsys.readouterr().err
    # matplotlib only draws the PNGs: said up front, and the rest is written
    monkeypatch.setattr(importlib.util, "find_spec", without("matplotlib"))
    assert main(["track", "--input", str(recording), "--out", str(tmp_path / "c")]) == 0
    err = capsys.readouterr().err
    assert err.index("pip install 'artreg[viz]'") < err.index("frames:")  # before the bar
    assert (tmp_path / "c" / "part_0.tum").exists()
    assert not (tmp_path / "c" / "trajectories.png").exists()
