"""The recording format: frames round-trip exactly, bad manifests are refused by name,
corrupt frames are skipped and reported, and cloud-only frames project like a z-buffer."""

from __future__ import annotations

import json

import numpy as np
import pytest

from artreg.recording import (
    CorruptFrameError,
    RecordedFrame,
    Recording,
    RecordingWriter,
    decode_frame,
    encode_frame,
    project_points,
)
from artreg.robots import CameraIntrinsics, TactileReading

K = CameraIntrinsics(32, 24, 30.0, 31.0, 15.5, 11.5)


def _pose(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    T = np.eye(4)
    T[:3, :3] = q * np.sign(np.linalg.det(q))
    T[:3, 3] = rng.normal(size=3)
    return T


def _frame(seed: int, index: int = -1) -> RecordedFrame:
    rng = np.random.default_rng(seed)
    pads = tuple(
        TactileReading(
            0.5 + i,
            rng.normal(size=(n, 3)),
            rng.normal(size=(n, 3)),
            rng.normal(size=(n, 3)),
            bool(i),
        )
        for i, n in enumerate((16, 24))
    )
    return RecordedFrame(
        timestamp=0.125 * seed,
        world_T_camera=_pose(rng),
        intrinsics=K,
        rgb=rng.integers(0, 256, (24, 32, 3), dtype=np.uint8),
        depth=rng.uniform(0.0, 2.0, (24, 32)),
        points=rng.normal(size=(50, 3)),
        point_colors=rng.uniform(size=(50, 3)),
        tactile=pads,
        tactile_names=("left", "right"),
        joint_names=("arm/j1", "arm/j2", "arm/j3"),
        joint_positions=rng.normal(size=3),
        ground_truth={"3:-1": _pose(rng), "3:0": _pose(rng)},
        object_ids=rng.integers(-1, 5, (24, 32)).astype(np.int32),
        link_ids=rng.integers(-1, 2, (24, 32)).astype(np.int32),
        robot_mask=rng.uniform(size=(24, 32)) < 0.1,
        index=index,
    )


def _assert_same(a: RecordedFrame, b: RecordedFrame) -> None:
    assert a.timestamp == b.timestamp and a.intrinsics == b.intrinsics
    for name in ("world_T_camera", "rgb", "depth", "points", "point_colors", "joint_positions"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ("object_ids", "link_ids", "robot_mask"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.tactile_names == b.tactile_names and a.joint_names == b.joint_names
    for ra, rb in zip(a.tactile, b.tactile, strict=True):
        assert ra.timestamp == rb.timestamp and ra.in_contact == rb.in_contact
        for k in ("positions", "normals", "forces"):
            np.testing.assert_array_equal(getattr(ra, k), getattr(rb, k))
    assert a.ground_truth.keys() == b.ground_truth.keys()
    for k in a.ground_truth:
        np.testing.assert_array_equal(a.ground_truth[k], b.ground_truth[k])


def test_frames_round_trip_exactly_through_a_folder(tmp_path):
    frames = [_frame(s, s) for s in range(3)]
    with RecordingWriter(tmp_path / "rec", metadata={"scene": "unit"}) as w:
        for f in frames:
            w.write(f)
    rec = Recording(tmp_path / "rec")
    assert len(rec) == 3 and rec.schema_version == 1 and rec.metadata == {"scene": "unit"}
    back = list(rec)
    assert [f.index for f in back] == [0, 1, 2] and rec.skipped == []
    for a, b in zip(frames, back, strict=True):
        _assert_same(a, b)


def test_a_frame_never_shares_or_changes_the_callers_arrays():
    rng = np.random.default_rng(1)
    depth = rng.uniform(0.5, 1.0, (24, 32))
    rgb = np.zeros((24, 32, 3), np.uint8)
    T = _pose(rng)
    before = depth.copy(), T.copy()
    f = RecordedFrame(0.0, T, K, rgb, depth)
    depth[0, 0] = 9.0
    T[0, 3] = 9.0
    assert f.depth[0, 0] == before[0][0, 0] and f.world_T_camera[0, 3] == before[1][0, 3]
    # The frame's own arrays are read-only, so nothing handed out can change it either.
    with pytest.raises(ValueError, match="read-only"):
        encode_frame(f)["depth"][0, 0] = 0.0
    assert decode_frame(encode_frame(f), "x").depth[0, 0] == before[0][0, 0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rgb": np.zeros((24, 32, 3), np.uint8)}, "rgb, depth and intrinsics"),
        ({"depth": -np.ones((24, 32)), "rgb": np.zeros((24, 32, 3), np.uint8)}, "depth"),
        ({"points": np.zeros((4, 2))}, "points"),
        ({"points": np.zeros((4, 3)), "joint_names": ("a",)}, "joint_positions"),
        ({}, "RGB-D image .* or points"),
    ],
)
def test_bad_frames_are_refused_naming_the_argument(kwargs, match):
    kw = {"intrinsics": K} | kwargs
    with pytest.raises(ValueError, match=match):
        RecordedFrame(0.0, np.eye(4), **kw)


def _write(tmp_path, n=4):
    with RecordingWriter(tmp_path / "rec", compress=False) as w:
        for s in range(n):
            w.write(_frame(s))
    return tmp_path / "rec"


def test_missing_folder_or_manifest_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="folder"):
        Recording(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match=r"manifest\.json"):
        Recording(tmp_path / "empty")


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda m: m.update(format="other"), "format"),
        (lambda m: m.update(schema_version=99), "schema_version 99"),
        (lambda m: m.update(schema_version="1"), "schema_version must be an integer"),
        (lambda m: m.pop("frames"), "frames must be a list"),
        (lambda m: m["frames"][1].update(file="/etc/passwd"), r"frames\[1\].file"),
        (lambda m: m["frames"][2].pop("timestamp"), r"frames\[2\].timestamp"),
    ],
)
def test_a_bad_manifest_is_refused_naming_the_field(tmp_path, change, match):
    folder = _write(tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text())
    change(manifest)
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=match):
        Recording(folder)


def test_a_manifest_that_is_not_json_is_a_value_error(tmp_path):
    folder = _write(tmp_path)
    (folder / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        Recording(folder)


def test_corrupt_and_missing_frames_are_skipped_and_reported(tmp_path):
    folder = _write(tmp_path, 5)
    data = (folder / "frames/000001.npz").read_bytes()
    (folder / "frames/000001.npz").write_bytes(data[: len(data) // 3])  # truncated
    (folder / "frames/000002.npz").unlink()  # missing
    arrays = dict(np.load(folder / "frames/000003.npz"))
    del arrays["world_T_camera"]  # breaks the schema
    np.savez(folder / "frames/000003.npz", **arrays)
    told = []
    rec = Recording(folder, on_skip=told.append)
    frames = list(rec)
    assert [f.index for f in frames] == [0, 4]
    assert [s.index for s in rec.skipped] == [1, 2, 3] and told == rec.skipped
    assert "unreadable" in rec.skipped[0].reason and "missing" in rec.skipped[1].reason
    assert "world_T_camera" in rec.skipped[2].reason
    with pytest.raises(CorruptFrameError, match="world_T_camera"):
        rec.read_frame(3)


def test_the_writer_refuses_to_overwrite_a_recording(tmp_path):
    folder = _write(tmp_path, 1)
    with pytest.raises(FileExistsError, match="folder"):
        RecordingWriter(folder)


def test_projection_keeps_the_nearest_point_per_pixel_like_a_brute_force_z_buffer():
    rng = np.random.default_rng(3)
    # Many points per pixel, some behind the camera or outside the image.
    pts = np.column_stack(
        [rng.uniform(-0.8, 0.8, 3000), rng.uniform(-0.6, 0.6, 3000), rng.uniform(-0.2, 1.5, 3000)]
    )
    cols = rng.uniform(size=(3000, 3))
    rgb, depth = project_points(pts, cols, K)
    want = np.zeros((K.height, K.width))
    want_rgb = np.full((K.height, K.width, 3), 128, np.uint8)
    for (x, y, z), c in zip(pts, cols, strict=True):  # brute force, the reference
        if z <= 0:
            continue
        u, v = round(K.fx * x / z + K.cx), round(K.fy * y / z + K.cy)
        if 0 <= u < K.width and 0 <= v < K.height and (want[v, u] == 0 or z < want[v, u]):
            want[v, u] = z
            want_rgb[v, u] = np.clip(np.rint(c * 255), 0, 255)
    np.testing.assert_array_equal(depth, want)
    np.testing.assert_array_equal(rgb, want_rgb)
    # A cloud-only frame segments through the same projection.
    f = RecordedFrame(0.0, np.eye(4), K, points=pts[pts[:, 2] > 0], point_colors=None)
    np.testing.assert_array_equal(f.to_rgbd().depth, want)


def test_robot_pixels_are_left_out_of_the_image_segmentation_reads():
    rng = np.random.default_rng(4)
    depth = rng.uniform(0.5, 1.0, (24, 32))
    mask = np.zeros((24, 32), bool)
    mask[5:9, 10:20] = True
    f = RecordedFrame(0.0, np.eye(4), K, np.zeros((24, 32, 3), np.uint8), depth, robot_mask=mask)
    rgbd = f.to_rgbd()
    assert (rgbd.depth[mask] == 0).all()
    np.testing.assert_array_equal(rgbd.depth[~mask], depth[~mask])
    with pytest.raises(TypeError, match="robot_mask must be bool"):
        RecordedFrame(0.0, np.eye(4), K, f.rgb, depth, robot_mask=mask.astype(int))
