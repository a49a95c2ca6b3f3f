"""The inputs users have (artreg._inputs): float32 and other real dtypes, Open3D clouds
(legacy and tensor) wherever a cloud goes, never changed and never aliased; other dtypes
refused by name; and ``import artreg`` never pulls open3d in."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from artreg import MultiTracker, Tracker, TrackerConfig, se3
from artreg._inputs import as_cloud, as_core_array, is_open3d

o3d = pytest.importorskip("open3d")

RNG = np.random.default_rng(5)
BOX = RNG.uniform([-0.06, -0.04, 0.0], [0.06, 0.04, 0.05], size=(800, 3))
KD = TrackerConfig(search="kdtree")


def _legacy(points: np.ndarray, normals: np.ndarray | None = None):  # type: ignore[no-untyped-def]
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if normals is not None:
        pcd.normals = o3d.utility.Vector3dVector(normals)
    return pcd


def _tensor(points: np.ndarray, dtype=np.float32):  # type: ignore[no-untyped-def]
    return o3d.t.geometry.PointCloud(o3d.core.Tensor(points.astype(dtype)))


@pytest.mark.parametrize("dtype", [np.float32, np.float16, np.int32, np.uint16, np.longdouble])
def test_real_dtypes_are_read_as_float64_copies(dtype) -> None:  # type: ignore[no-untyped-def]
    x = (RNG.uniform(0, 100, (20, 3))).astype(dtype)
    before = x.copy()
    got = as_core_array(x, "points")
    assert got.dtype == np.float64 and not np.shares_memory(got, x)
    np.testing.assert_array_equal(got, x.astype(np.float64))
    np.testing.assert_array_equal(x, before)
    f64 = np.zeros((4, 3))
    assert as_core_array(f64, "points") is f64  # float64 is passed on as it is


@pytest.mark.parametrize("dtype", [bool, complex, object, "U3"])
def test_other_dtypes_are_refused_naming_the_argument(dtype) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(TypeError, match="scene_points must be an array of real numbers"):
        Tracker(BOX, np.eye(4), KD).update(np.zeros((3, 3)).astype(dtype))


def test_se3_and_the_tracker_take_float32_as_its_float64_values() -> None:
    xi = RNG.normal(size=(5, 6)).astype(np.float32)
    np.testing.assert_array_equal(se3.exp(xi), se3.exp(xi.astype(np.float64)))
    scene32 = (BOX + np.array([0.003, 0.0, 0.001])).astype(np.float32)
    a = Tracker(BOX.astype(np.float32), np.eye(4), KD).update(scene32)
    b = Tracker(BOX.astype(np.float32).astype(float), np.eye(4), KD).update(scene32.astype(float))
    np.testing.assert_array_equal(a.world_T_part, b.world_T_part)


def test_open3d_clouds_go_wherever_a_cloud_goes() -> None:
    """Tracker (model, update, from_segment), MultiTracker and se3.transform_points take an
    Open3D cloud, legacy or tensor, and compute what the cloud's points give."""
    scene = BOX + np.array([0.002, -0.001, 0.0])
    want = Tracker(BOX, np.eye(4), KD).update(scene).world_T_part
    got = Tracker(_legacy(BOX), np.eye(4), KD).update(_legacy(scene)).world_T_part
    np.testing.assert_array_equal(got, want)
    s32 = scene.astype(np.float32).astype(np.float64)
    want32 = Tracker(BOX, np.eye(4), KD).update(s32).world_T_part
    got32 = Tracker(_tensor(BOX, np.float64), np.eye(4), KD).update(_tensor(scene))
    np.testing.assert_array_equal(got32.world_T_part, want32)
    multi = MultiTracker([Tracker(BOX, np.eye(4), KD)]).update([_legacy(scene)])
    np.testing.assert_array_equal(multi.estimates[0].world_T_part, want)
    for whole in (_legacy(scene), scene.astype(np.float32).astype(np.float64)):  # one cloud
        got = MultiTracker([Tracker(BOX, np.eye(4), KD)]).update(whole).estimates[0]
        ref = want if is_open3d(whole) else want32
        np.testing.assert_array_equal(got.world_T_part, ref)
    f32 = MultiTracker([Tracker(BOX, np.eye(4), KD)]).update(scene.astype(np.float32))
    np.testing.assert_array_equal(f32.estimates[0].world_T_part, want32)
    seg = Tracker.from_segment(_legacy(BOX), KD).model_points
    np.testing.assert_array_equal(seg, Tracker.from_segment(BOX, KD).model_points)
    T = se3.exp([0.1, 0.0, 0.0, 0.0, 0.0, 0.3])
    moved = se3.transform_points(T, _legacy(BOX))
    np.testing.assert_array_equal(moved, se3.transform_points(T, BOX))


def test_a_cloud_gives_its_normals_and_colours_as_new_arrays() -> None:
    normals = np.tile([0.0, 0.0, 1.0], (len(BOX), 1))
    pcd = _legacy(BOX, normals)
    pcd.colors = o3d.utility.Vector3dVector(np.full((len(BOX), 3), 0.5))
    cloud = as_cloud(pcd, "model")
    np.testing.assert_array_equal(cloud.points, BOX)
    np.testing.assert_array_equal(cloud.normals, normals)
    assert cloud.colors is not None and np.all(cloud.colors == 0.5)
    # a copy: writing to it leaves Open3D's cloud alone
    cloud.points[0] = 99.0
    assert np.asarray(pcd.points)[0, 0] != 99.0
    t = _tensor(BOX)
    t.point.normals = o3d.core.Tensor(normals.astype(np.float32))
    tc = as_cloud(t, "model")
    assert tc.points.dtype == np.float64 and tc.colors is None
    np.testing.assert_array_equal(tc.normals, normals)
    empty = as_cloud(o3d.t.geometry.PointCloud(), "scene")
    assert empty.points.shape == (0, 3)
    with pytest.raises(TypeError, match="scene must be an array or an Open3D PointCloud"):
        as_cloud(o3d.geometry.TriangleMesh(), "scene")


def test_perception_entry_points_take_open3d_clouds() -> None:
    from artreg import perception

    table = np.column_stack([RNG.uniform(-0.3, 0.3, (2000, 2)), RNG.normal(0, 1e-4, 2000)])
    want = perception.fit_plane(table, seed=1)
    got = perception.fit_plane(_legacy(table), seed=1)
    np.testing.assert_array_equal(got.normal, want.normal)
    frame = perception.part_frame(_tensor(BOX, np.float64), (0.0, 0.0, 1.0))
    np.testing.assert_allclose(frame.centroid, BOX.mean(axis=0), atol=1e-12)


def test_the_callers_arrays_are_not_changed() -> None:
    model = BOX.astype(np.float32)
    model.flags.writeable = False
    scene = np.asfortranarray(BOX + 0.001)
    keep = model.copy(), scene.copy()
    trk = Tracker(model, np.eye(4), KD)
    trk.update(scene)
    assert not np.shares_memory(trk.model_points, model)
    np.testing.assert_array_equal(model, keep[0])
    np.testing.assert_array_equal(scene, keep[1])
    assert not model.flags.writeable


def test_import_artreg_does_not_import_open3d() -> None:
    code = (
        "import sys, numpy as np, artreg\n"
        "artreg.Tracker(np.zeros((3, 3)), np.eye(4)).update(np.zeros((3, 3), np.float32))\n"
        "print('open3d' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
