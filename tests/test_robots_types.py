"""artreg.robots data types: validation, copies, and back-projection against brute force."""

from __future__ import annotations

import numpy as np
import pytest

from artreg.robots import CameraIntrinsics, Mesh, PointCloud, RGBDFrame, TactileReading

K = CameraIntrinsics(8, 6, 10.0, 12.0, 3.5, 2.5)


def _frame(depth, **kw):
    rgb = np.arange(6 * 8 * 3, dtype=np.uint8).reshape(6, 8, 3)
    return RGBDFrame(rgb, depth, K, np.eye(4), **kw)


def test_point_cloud_matches_per_pixel_pinhole():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 2.0, (6, 8))
    depth[1, 2] = 0.0
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [0.1, -0.2, 0.3]
    frame = RGBDFrame(np.zeros((6, 8, 3), np.uint8), depth, K, T)
    cloud = frame.to_point_cloud()
    assert len(cloud) == 47  # every pixel but the invalid one
    for (r, c), pt in zip(cloud.pixels, cloud.points, strict=True):
        z = depth[r, c]
        cam = np.array([(c - K.cx) * z / K.fx, (r - K.cy) * z / K.fy, z])
        np.testing.assert_allclose(pt, T[:3, :3] @ cam + T[:3, 3], atol=1e-12)


def test_stride_takes_every_kth_pixel_and_colours_follow():
    frame = _frame(np.ones((6, 8)))
    cloud = frame.to_point_cloud(stride=2)
    assert len(cloud) == 12
    assert set(map(tuple, cloud.pixels)) == {(r, c) for r in range(0, 6, 2) for c in range(0, 8, 2)}
    np.testing.assert_allclose(
        cloud.colors, frame.rgb[cloud.pixels[:, 0], cloud.pixels[:, 1]] / 255
    )


def test_caller_arrays_are_copied_not_modified():
    depth = np.ones((6, 8))
    frame = _frame(depth)
    depth[0, 0] = 5.0
    assert frame.depth[0, 0] == 1.0
    pts = np.zeros((3, 3))
    cloud = PointCloud(pts, np.zeros((3, 3)), np.zeros((3, 2), int))
    pts[0, 0] = 1.0
    assert cloud.points[0, 0] == 0.0


def test_intrinsics_matrix_and_scaling():
    np.testing.assert_array_equal(K.matrix, [[10, 0, 3.5], [0, 12, 2.5], [0, 0, 1]])
    half = CameraIntrinsics(640, 480, 504.0, 504.0, 319.5, 239.5).scaled(0.5)
    # The centre of the image stays the centre: (W - 1) / 2.
    assert (half.width, half.height, half.cx, half.cy, half.fx) == (320, 240, 159.5, 119.5, 252.0)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: _frame(np.ones((5, 8))), "depth must have shape"),
        (lambda: _frame(-np.ones((6, 8))), "depth must be >= 0"),
        (lambda: _frame(np.full((6, 8), np.nan)), "depth must be finite"),
        (
            lambda: RGBDFrame(np.zeros((6, 8, 3)), np.ones((6, 8)), K, np.eye(4)),
            "rgb must be uint8",
        ),
        (
            lambda: RGBDFrame(np.zeros((6, 8, 3), np.uint8), np.ones((6, 8)), K, 2 * np.eye(4)),
            "world_T_camera",
        ),
        (
            lambda: RGBDFrame(
                np.zeros((6, 8, 3), np.uint8), np.ones((6, 8)), K, np.diag([1.0, 1, -1, 1])
            ),
            "world_T_camera must hold a rotation",
        ),
        (
            lambda: PointCloud(np.zeros((3, 2)), np.zeros((3, 3)), np.zeros((3, 2))),
            "points must have shape",
        ),
        (
            lambda: PointCloud(np.zeros((3, 3)), np.zeros((2, 3)), np.zeros((3, 2))),
            "colors must have shape",
        ),
        (lambda: Mesh(np.zeros((3, 3)), np.array([[0, 1, 3]])), "faces must index"),
        (lambda: CameraIntrinsics(0, 6, 1.0, 1.0, 0.0, 0.0), "width"),
        (lambda: CameraIntrinsics(8, 6, -1.0, 1.0, 0.0, 0.0), "fx"),
        (lambda: _frame(np.ones((6, 8))).to_point_cloud(stride=0), "stride"),
    ],
)
def test_bad_input_names_the_argument(make, match):
    with pytest.raises((ValueError, TypeError), match=match):
        make()


def test_tactile_contact_points_threshold():
    forces = np.array([[0.0, 0, 0], [0.2, 0, 0], [0.04, 1.0, 0]])
    reading = TactileReading(0.0, np.eye(3), np.tile([0, 0, 1.0], (3, 1)), forces, True)
    np.testing.assert_array_equal(reading.contact_points(0.05), [[0, 1, 0]])


def test_mesh_transformed_moves_vertices():
    mesh = Mesh(np.eye(3), np.array([[0, 1, 2]]))
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    np.testing.assert_array_equal(mesh.transformed(T).vertices, np.eye(3) + np.array([1, 2, 3]))


def test_to_open3d_keeps_points_and_colours():
    o3d = pytest.importorskip("open3d")  # the perception extra
    rng = np.random.default_rng(1)
    cloud = PointCloud(rng.normal(size=(50, 3)), rng.uniform(size=(50, 3)), np.zeros((50, 2), int))
    pcd = cloud.to_open3d()
    assert isinstance(pcd, o3d.geometry.PointCloud)
    np.testing.assert_array_equal(np.asarray(pcd.points), cloud.points)
    np.testing.assert_array_equal(np.asarray(pcd.colors), cloud.colors)


def _sensor_images(seed: int = 1) -> tuple[np.ndarray, np.ndarray, CameraIntrinsics, np.ndarray]:
    """A colour image, a uint16 millimetre depth image with invalid (0) pixels, the camera
    and its pose."""
    rng = np.random.default_rng(seed)
    k = CameraIntrinsics(32, 24, 30.0, 31.0, 15.3, 11.7)
    rgb = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    depth = rng.integers(400, 2500, (24, 32)).astype(np.uint16)
    depth[rng.uniform(size=depth.shape) < 0.1] = 0
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [0.1, -0.2, 0.9]
    return rgb, depth, k, T


def _open3d_cloud_of(rgb, depth, k, T, o3d):  # type: ignore[no-untyped-def]
    """Open3D's own back-projection of the same images (the independent truth)."""
    intr = o3d.camera.PinholeCameraIntrinsic(k.width, k.height, k.fx, k.fy, k.cx, k.cy)
    rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
        o3d.geometry.Image(rgb),
        o3d.geometry.Image(depth),
        depth_scale=1000.0,
        depth_trunc=10.0,
        convert_rgb_to_intensity=False,
    )
    pcd = o3d.geometry.PointCloud.create_from_rgbd_image(rgbd, intr, np.linalg.inv(T))
    return rgbd, intr, np.asarray(pcd.points), np.asarray(pcd.colors)


def test_millimetre_depth_gives_open3ds_cloud():
    o3d = pytest.importorskip("open3d")
    rgb, depth, k, T = _sensor_images()
    before = depth.copy()
    frame = RGBDFrame.from_depth_image(rgb, depth, k, T, depth_scale=1000.0, timestamp=2.5)
    np.testing.assert_array_equal(depth, before)  # the caller's image is not changed
    assert frame.depth.dtype == np.float64 and frame.timestamp == 2.5
    np.testing.assert_array_equal(frame.depth, depth / 1000.0)
    _, _, points, colours = _open3d_cloud_of(rgb, depth, k, T, o3d)
    cloud = frame.to_point_cloud()
    # Open3D back-projects float32 depth (metres): agreement to its rounding.
    np.testing.assert_allclose(cloud.points, points, atol=1e-6)
    np.testing.assert_allclose(cloud.colors, colours, atol=1e-12)


def test_open3d_rgbd_images_legacy_and_tensor_become_the_same_frame():
    o3d = pytest.importorskip("open3d")
    rgb, depth, k, T = _sensor_images(2)
    rgbd, intr, points, _ = _open3d_cloud_of(rgb, depth, k, T, o3d)
    legacy = RGBDFrame.from_open3d(rgbd, intr, T)
    assert legacy.intrinsics == k
    np.testing.assert_array_equal(legacy.rgb, rgb)
    np.testing.assert_allclose(legacy.to_point_cloud().points, points, atol=1e-6)
    tensor = o3d.t.geometry.RGBDImage(o3d.t.geometry.Image(rgb), o3d.t.geometry.Image(depth))
    t_frame = RGBDFrame.from_open3d(tensor, o3d.core.Tensor(k.matrix), T, depth_scale=1000.0)
    assert t_frame.intrinsics == k
    np.testing.assert_array_equal(t_frame.depth, depth / 1000.0)
    np.testing.assert_array_equal(t_frame.rgb, rgb)
    # Open3D's default RGBDImage holds intensity, not colour: the frame is grey.
    grey = o3d.geometry.RGBDImage.create_from_color_and_depth(
        o3d.geometry.Image(rgb), o3d.geometry.Image(depth)
    )
    g = RGBDFrame.from_open3d(grey, k, T)
    assert (g.rgb[..., 0] == g.rgb[..., 1]).all() and (g.rgb[..., 1] == g.rgb[..., 2]).all()


@pytest.mark.parametrize(
    ("make", "error", "match"),
    [
        (lambda r, d, k, T: RGBDFrame(r, d, k, T), TypeError, "from_depth_image"),
        (
            lambda r, d, k, T: RGBDFrame.from_depth_image(r, d, k, T, depth_scale=0.0),
            ValueError,
            "depth_scale",
        ),
        (
            lambda r, d, k, T: RGBDFrame.from_depth_image(r, d.astype(complex), k, T),
            TypeError,
            "depth must be an array of real numbers",
        ),
    ],
)
def test_raw_depth_mistakes_are_named(make, error, match):
    rgb, depth, k, T = _sensor_images()
    with pytest.raises(error, match=match):
        make(rgb, depth, k, T)
