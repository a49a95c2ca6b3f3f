"""`artreg sim snapshot`: files written, and the PNG holds exactly the camera's image."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np

from artreg.cli import main
from artreg.sim.scenes import build_scene


def _read_png(path):
    """Decode an 8-bit RGB PNG with filter type 0 rows (what write_png produces)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, size = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        assert struct.unpack(">I", data[pos + 8 + n : pos + 12 + n])[0] == zlib.crc32(kind + body)
        if kind == b"IHDR":
            size = struct.unpack(">II", body[:8])
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h = size
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 3 * w)
    assert np.all(rows[:, 0] == 0)
    return rows[:, 1:].reshape(h, w, 3)


def test_snapshot_writes_the_camera_view(tmp_path, capsys):
    out = tmp_path / "snap"
    assert (
        main(["sim", "snapshot", "--scene", "pair-revolute", "--seed", "2", "--out", str(out)]) == 0
    )
    names = {"rgb.png", "depth.png", "masks.png", "cloud.png", "scene.json"}
    assert names <= {p.name for p in out.iterdir()}
    with build_scene("pair-revolute", seed=2) as scene:
        frame = scene.world.camera.capture()
    np.testing.assert_array_equal(_read_png(out / "rgb.png"), frame.rgb)
    meta = json.loads((out / "scene.json").read_text())
    assert meta["scene"] == "pair-revolute" and len(meta["objects"]) == 1
    assert set(meta["objects"][0]["link_poses"]) == {"-1", "0"}
    cloud = _read_png(out / "cloud.png")
    assert (cloud != 255).any()  # the objects show up


def test_snapshot_rejects_an_unknown_scene(tmp_path, capsys):
    assert main(["sim", "snapshot", "--scene", "kitchen", "--out", str(tmp_path)]) == 2
    assert "--scene must be one of" in capsys.readouterr().err
