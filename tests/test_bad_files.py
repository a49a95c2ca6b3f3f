"""Damaged files of every format artreg reads: truncated, garbled and random-byte ROS 1 bags,
ROS 2 bags (SQLite .db3 and MCAP, and their metadata.yaml), recording folders (manifest.json
and the .npz frames) and PartNet URDFs. Each is a clear error naming the file (``artreg
track``: exit 2, no traceback) or, where the damage is inside, the readable part is read and
the rest skipped and listed; a message that does not decode is skipped and listed."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from artreg.cli import main
from artreg.recording import RecordedFrame, Recording, RecordingWriter
from artreg.robots import CameraIntrinsics

pytest.importorskip("rosbags")

from artreg.ros import BagSource, BagWriter
from artreg.ros.bag import TOPICS

K = CameraIntrinsics(16, 12, 15.0, 15.0, 7.5, 5.5)


def _frame(i: int) -> RecordedFrame:
    rng = np.random.default_rng(i)
    return RecordedFrame(
        timestamp=0.1 * i,
        world_T_camera=np.eye(4),
        intrinsics=K,
        rgb=rng.integers(0, 256, (12, 16, 3), dtype=np.uint8),
        depth=rng.uniform(0.4, 1.0, (12, 16)),
        joint_names=("j1",),
        joint_positions=np.array([0.1 * i]),
    )


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:  # type: ignore[no-untyped-def]
    """Six frames as a ROS 1 bag, a ROS 2 bag (db3), a ROS 2 bag (mcap) and a recording."""
    root = tmp_path_factory.mktemp("good")
    for name, kw in (("run.bag", {}), ("db3", {}), ("mcap", {"storage": "mcap"})):
        with BagWriter(root / name, **kw) as w:
            for i in range(6):
                w.write(_frame(i))
    with RecordingWriter(root / "rec") as w:
        for i in range(6):
            w.write(_frame(i))
    return root


def _damaged(data: bytes, kind: str) -> bytes:
    rng = np.random.default_rng(len(data))
    if kind == "truncated":
        return data[: len(data) // 2]
    if kind == "random":
        return rng.integers(0, 256, len(data), dtype=np.uint8).tobytes()
    garbled = bytearray(data)  # a tenth of the file overwritten, a third of the way in
    start, n = len(data) // 3, max(16, len(data) // 10)
    garbled[start : start + n] = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
    return bytes(garbled[: len(data)])


FILES = {
    "run.bag": "run.bag",
    "db3": "db3/db3.db3",
    "db3-metadata": "db3/metadata.yaml",
    "mcap": "mcap/mcap.mcap",
    "mcap-metadata": "mcap/metadata.yaml",
    "manifest": "rec/manifest.json",
    "npz": "rec/frames/000002.npz",
}


def _copy(inputs: Path, tmp: Path, which: str, kind: str) -> tuple[Path, Path]:
    """The input holding FILES[which], damaged as `kind`; returns (input, damaged file)."""
    top = FILES[which].split("/")[0]
    src, dst = inputs / top, tmp / top
    tmp.mkdir(parents=True, exist_ok=True)
    (shutil.copytree if src.is_dir() else shutil.copy)(src, dst)
    damaged = tmp / FILES[which]
    damaged.write_bytes(_damaged(damaged.read_bytes(), kind))
    return dst, damaged


@pytest.mark.parametrize("kind", ["truncated", "garbled", "random"])
@pytest.mark.parametrize("which", list(FILES))
def test_a_damaged_file_is_a_clear_error_or_is_read_up_to_the_damage(
    inputs, tmp_path, capsys, which, kind
) -> None:
    path, damaged = _copy(inputs, tmp_path, which, kind)
    try:
        source = Recording(path) if which in ("manifest", "npz") else BagSource(path)
    except ValueError as exc:  # cannot be opened: the message names the file
        assert str(path) in str(exc) or damaged.name in str(exc), str(exc)
        opened = False
    else:
        frames = list(source)  # never raises: what cannot be read is listed
        listed = len(source.skipped) + len(getattr(source, "notes", []))
        assert len(frames) == 6 or listed > 0, (len(frames), listed)
        opened = True
    # The command line: exit 2 (cannot open) or 1 (the random images hold no parts), no
    # exception, and a message on stderr that names the file when it could not be opened.
    code = main(["track", "--input", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == (1 if opened else 2), (code, err)
    if not opened:
        assert str(path) in err or damaged.name in err, err


def test_truncated_and_random_bags_and_manifests_cannot_be_opened(inputs, tmp_path) -> None:
    """Where the damage reaches the bag's index or header it is refused at once (measured
    with rosbags 0.11: every truncated and random-byte case here)."""
    for which in FILES:
        if which == "npz":
            continue
        for kind in ("truncated", "random"):
            path, _ = _copy(inputs, tmp_path / f"{which}-{kind}", which, kind)
            with pytest.raises(ValueError, match=r"cannot|not valid|no message|metadata"):
                Recording(path) if which == "manifest" else BagSource(path)


@pytest.mark.parametrize("kind", ["truncated", "garbled", "random"])
def test_a_damaged_recorded_frame_is_skipped_and_named(inputs, tmp_path, kind) -> None:
    path, _ = _copy(inputs, tmp_path, "npz", kind)
    rec = Recording(path)
    frames = list(rec)
    assert [f.index for f in frames] == [0, 1, 3, 4, 5]
    assert [s.index for s in rec.skipped] == [2] and "000002.npz" in rec.skipped[0].reason


@pytest.mark.parametrize("name", ["run.bag", "db3", "mcap"])
def test_messages_that_do_not_decode_are_skipped_and_listed(tmp_path, name) -> None:
    """Raw garbage stored as a depth image (frame 3) and as a joint state: the frame is
    skipped and listed, the joint state noted; every other frame is read as written."""
    path = tmp_path / name
    with BagWriter(path, storage="mcap" if name == "mcap" else "sqlite3") as w:
        for i in range(6):
            if i == 3:
                t = round(0.1 * i * 1e9)
                w._writer.write(w._conns[TOPICS["depth"]], t, b"\x00\x01 not a message")
                w._writer.write(w._conns[TOPICS["joints"]], t + 1, b"\xff" * 7)
                continue
            w.write(_frame(i))
    src = BagSource(path)
    frames = list(src)
    assert [f.index for f in frames] == [0, 1, 2, 4, 5]
    assert [s.index for s in src.skipped] == [3]
    assert TOPICS["depth"] in src.skipped[0].reason
    assert any(TOPICS["joints"] in n for n in src.notes), src.notes
    for f in frames:
        np.testing.assert_array_equal(f.depth, _frame(f.index).depth)


@pytest.mark.parametrize("kind", ["truncated", "garbled", "random"])
def test_a_damaged_urdf_or_meta_json_names_the_file(tmp_path, kind) -> None:
    from artreg.bench.generated import generate_object
    from artreg.bench.partnet import load_object

    for name in ("mobility.urdf", "meta.json"):
        folder = generate_object("drawer", tmp_path / f"{name}-{kind}", seed=1)
        target = folder / name
        if not target.exists():
            target.write_text('{"model_cat": "drawer"}')
        target.write_bytes(_damaged(target.read_bytes(), kind))
        try:
            load_object(folder)
        except ValueError as exc:
            assert name in str(exc), str(exc)
        else:  # a garble that leaves well-formed text: read as it is
            assert kind == "garbled"
