"""Clouds without an image, end to end: a box moving on a table (tests/support/clouds.py, its
true motion known) written as a PointCloud2-only ROS 2 bag, unorganised or organised and
without CameraInfo, and tracked by ``artreg track`` to within 1 cm of that motion; the same
clouds given to FrameTracker bare (numpy and Open3D) and as camera frames."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from artreg import se3
from artreg.cli import main
from artreg.recording import RecordedFrame
from artreg.robots import RGBDFrame
from artreg.track import FrameTracker
from support.clouds import K, carried, moving_box, organised

pytest.importorskip("scipy")


@pytest.fixture(scope="module")
def scene():  # type: ignore[no-untyped-def]
    return moving_box(frames=12, seed=0)


def _tum_poses(path: Path) -> tuple[np.ndarray, list[np.ndarray]]:
    rows = np.loadtxt(path, comments="#")
    poses = []
    for r in rows:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = se3.from_quaternion(r[4:8]), r[1:4]
        poses.append(T)
    return rows[:, 0], poses


def test_an_unorganised_pointcloud2_bag_is_tracked_to_its_known_motion(scene, tmp_path) -> None:
    from artreg.ros import BagSource, BagWriter

    bag = tmp_path / "box"
    with BagWriter(bag) as w:  # cloud-only frames: a PointCloud2 and TF, no CameraInfo
        for i, (cloud, colours) in enumerate(zip(scene.clouds, scene.colours, strict=True)):
            w.write(
                RecordedFrame(0.1 * i, scene.world_T_camera, points=cloud, point_colors=colours)
            )
    src = BagSource(bag)
    assert src.primary == "cloud" and "info" not in src.roles
    assert main(["track", "--input", str(bag), "--out", str(tmp_path / "out")]) == 0
    times, est = _tum_poses(tmp_path / "out" / "part_0.tum")
    np.testing.assert_allclose(times, 0.1 * np.arange(12), atol=1e-9)
    errors = carried(est, scene.box_poses)
    moved = np.linalg.norm(scene.box_poses[-1][:3, 3] - scene.box_poses[0][:3, 3])
    assert moved > 0.03  # 3.5 cm and 11 degrees in all
    assert max(errors) < 0.01, errors  # measured 2.1 mm at worst (float32 clouds, 1 mm noise)
    doc = json.loads((tmp_path / "out" / "trajectories.json").read_text())
    assert len(doc["parts"]) == 1 and doc["skipped"] == []


def test_an_organised_pointcloud2_without_camera_info_gives_its_own_camera(scene, tmp_path):
    from artreg.ros import BagSource, BagWriter, pointcloud2_from_arrays, transform_stamped
    from artreg.ros.bag import CAMERA_FRAME, TF, TOPICS

    bag = tmp_path / "organised"
    grids = [organised(c, col) for c, col in zip(scene.clouds[:4], scene.colours, strict=False)]
    with BagWriter(bag) as w:
        f = w.factory
        for i, (grid, colours) in enumerate(grids):
            t = 100_000_000 * i
            tf = transform_stamped("world", CAMERA_FRAME, scene.world_T_camera, t, f)
            w._put(TOPICS["tf"], f.make(TF, transforms=[tf]), t)
            msg = pointcloud2_from_arrays(
                grid, colours, frame_id=CAMERA_FRAME, stamp_ns=t, factory=f
            )
            w._put(TOPICS["cloud"], msg, t)
    frames = list(BagSource(bag))
    assert len(frames) == 4
    for frame, (grid, _) in zip(frames, grids, strict=True):
        k = frame.intrinsics
        assert (k.width, k.height) == (K.width, K.height)
        # the pinhole the grid was made with, to the float32 cloud's rounding
        np.testing.assert_allclose([k.fx, k.fy, k.cx, k.cy], [K.fx, K.fy, K.cx, K.cy], atol=1e-3)
        np.testing.assert_allclose(frame.depth, np.nan_to_num(grid[..., 2]), rtol=1e-6)
    assert main(["track", "--input", str(bag), "--out", str(tmp_path / "out")]) == 0
    _, est = _tum_poses(tmp_path / "out" / "part_0.tum")
    assert max(carried(est, scene.box_poses[:4])) < 0.01


def test_a_grid_that_is_not_a_pinhole_image_has_no_camera(scene) -> None:
    from artreg.ros import intrinsics_from_organised_cloud

    grid, _ = organised(scene.clouds[0], scene.colours[0])
    k = intrinsics_from_organised_cloud(grid)
    assert k is not None
    np.testing.assert_allclose([k.fx, k.fy, k.cx, k.cy], [K.fx, K.fy, K.cx, K.cy], atol=1e-9)
    rng = np.random.default_rng(1)
    assert intrinsics_from_organised_cloud(grid[rng.permutation(K.height)]) is None
    assert intrinsics_from_organised_cloud(rng.uniform(0.5, 1.0, (8, 10, 3))) is None


def test_bare_clouds_numpy_and_open3d_track_alike(scene) -> None:
    o3d = pytest.importorskip("open3d")
    runs: dict[str, list[np.ndarray]] = {"numpy": [], "open3d": []}
    for name, est in runs.items():
        tracker = FrameTracker()
        for cloud, colours in zip(scene.clouds, scene.colours, strict=True):
            world = se3.transform_points(scene.world_T_camera, cloud)
            if name == "open3d":
                pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(world))
                pcd.colors = o3d.utility.Vector3dVector(colours)
                res = tracker.step(pcd)
            else:
                res = tracker.step(world)
            est.append(res.parts[0].world_T_part)
        assert res.timestamp == len(scene.clouds) - 1  # a bare cloud's time: its number
    for a, b in zip(runs["numpy"], runs["open3d"], strict=True):
        np.testing.assert_array_equal(a, b)
    assert max(carried(runs["numpy"], scene.box_poses)) < 0.01


def test_camera_frames_are_tracked_by_their_image(scene) -> None:
    """An RGBDFrame (what a Camera gives) goes through the image segmentation."""
    tracker = FrameTracker()
    est = []
    for cloud, colours in zip(scene.clouds[:5], scene.colours, strict=False):
        from artreg.recording.frame import project_points

        rgb, depth = project_points(cloud, colours, K)
        res = tracker.step(RGBDFrame(rgb, depth, K, scene.world_T_camera))
        assert len(res.parts) == 1
        est.append(res.parts[0].world_T_part)
    assert max(carried(est, scene.box_poses[:5])) < 0.01


@pytest.mark.parametrize(
    ("frame", "error", "words"),
    [
        ("cloud.pcd", TypeError, ["frame must be a RecordedFrame, an RGBDFrame or a cloud"]),
        (np.zeros((5, 2)), ValueError, ["(N, 3)"]),
    ],
)
def test_what_is_not_a_frame_is_named(frame, error, words) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error) as info:
        FrameTracker().step(frame)
    for w in words:
        assert w in str(info.value)
