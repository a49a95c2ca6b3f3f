"""ROS message <-> array conversions, both ways, checked against independent encodings:
PointCloud2 bytes packed by hand with ``struct`` (either byte order, padding, packed rgb,
organised with NaN), serialised and read back through rosbags (ROS 1 and CDR), images,
CameraInfo, TF and the covariance convention (by sampling)."""

from __future__ import annotations

import struct
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("rosbags")

from artreg import se3
from artreg.robots import CameraIntrinsics, TactileReading
from artreg.ros import (
    MessageFactory,
    TransformBuffer,
    camera_info_from_intrinsics,
    covariance_to_ros,
    depth_from_image,
    image_from_depth,
    image_from_labels,
    image_from_rgb,
    intrinsics_from_camera_info,
    joint_state_from_arrays,
    joint_state_to_arrays,
    labels_from_image,
    matrix_from_transform,
    pointcloud2_from_arrays,
    pointcloud2_to_arrays,
    rgb_from_image,
    tactile_from_pointcloud2,
    tactile_to_pointcloud2,
    transform_from_matrix,
    transform_stamped,
)


def _field(name, offset, datatype):
    return SimpleNamespace(name=name, offset=offset, datatype=datatype, count=1)


def _hand_packed_cloud(points, rgb8, big: bool, organised: tuple[int, int] | None):
    """A PointCloud2-like object packed with struct: x y z float32, 4 pad bytes, packed rgb
    float32, 4 trailing pad bytes (point_step 24), and 8 pad bytes at each row's end."""
    e = ">" if big else "<"
    h, w = organised if organised else (1, len(points))
    rows = []
    for r in range(h):
        row = b""
        for c in range(w):
            (x, y, z), (cr, cg, cb) = points[r * w + c], rgb8[r * w + c]
            packed = struct.unpack(e + "f", struct.pack(e + "I", (cr << 16) | (cg << 8) | cb))[0]
            row += struct.pack(e + "fff4xf4x", x, y, z, packed)
        rows.append(row + b"\x00" * 8)
    return SimpleNamespace(
        height=h,
        width=w,
        fields=[_field("x", 0, 7), _field("y", 4, 7), _field("z", 8, 7), _field("rgb", 16, 7)],
        is_bigendian=big,
        point_step=24,
        row_step=24 * w + 8,
        data=np.frombuffer(b"".join(rows), np.uint8),
        is_dense=False,
    )


@pytest.mark.parametrize("big", [False, True])
@pytest.mark.parametrize("organised", [None, (3, 4)])
def test_hand_packed_clouds_decode_in_either_byte_order(big, organised):
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(12, 3)).astype(np.float32).astype(np.float64)
    pts[5] = np.nan  # an invalid pixel of an organised cloud
    rgb8 = rng.integers(0, 256, (12, 3))
    msg = _hand_packed_cloud(pts, rgb8.tolist(), big, organised)
    out = pointcloud2_to_arrays(msg)
    if organised:
        assert out.points.shape == (3, 4, 3) and out.colors.shape == (3, 4, 3)
        np.testing.assert_array_equal(out.points.reshape(-1, 3), pts)  # NaN kept in place
        np.testing.assert_array_equal(out.colors.reshape(-1, 3), rgb8 / 255.0)
    else:
        keep = np.arange(12) != 5  # NaN points of an unorganised cloud are dropped
        np.testing.assert_array_equal(out.points, pts[keep])
        np.testing.assert_array_equal(out.colors, rgb8[keep] / 255.0)


@pytest.mark.parametrize("big", [False, True])
@pytest.mark.parametrize("organised", [False, True])
@pytest.mark.parametrize("colour", [False, True])
@pytest.mark.parametrize(("dtype", "padding"), [("f4", 0), ("f8", 3)])
def test_clouds_round_trip_through_serialised_messages(big, organised, colour, dtype, padding):
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(4, 5, 3) if organised else (20, 3))
    if dtype == "f4":
        pts = pts.astype(np.float32).astype(np.float64)  # exactly representable
    cols = rng.integers(0, 256, pts.shape) / 255.0 if colour else None
    if organised:
        pts[1, 2] = np.nan
    given = pts.copy()
    for ros in (1, 2):
        f = MessageFactory(ros)
        msg = pointcloud2_from_arrays(
            pts,
            cols,
            frame_id="cam",
            stamp_ns=7,
            factory=f,
            dtype=dtype,
            bigendian=big,
            padding=padding,
        )
        np.testing.assert_array_equal(pts, given)  # the caller's array is untouched
        assert msg.point_step == (3 * int(dtype[1]) + 4 * colour + padding)
        assert msg.is_dense == (not organised)
        back = f.store.deserialize_ros1 if ros == 1 else f.store.deserialize_cdr
        msg2 = back(f.serialize(msg), msg.__msgtype__)
        out = pointcloud2_to_arrays(msg2)
        np.testing.assert_array_equal(out.points, pts)
        if colour:
            np.testing.assert_array_equal(out.colors, cols)
        else:
            assert out.colors is None


def test_bad_cloud_layouts_are_refused_naming_the_field():
    msg = pointcloud2_from_arrays(np.zeros((4, 3)), frame_id="c")
    msg.data = msg.data[:-1]
    with pytest.raises(ValueError, match="data has 47 bytes"):
        pointcloud2_to_arrays(msg)
    msg = pointcloud2_from_arrays(np.zeros((4, 3)), frame_id="c")
    msg.row_step = 3
    with pytest.raises(ValueError, match="row_step"):
        pointcloud2_to_arrays(msg)
    msg = pointcloud2_from_arrays(np.zeros((4, 3)), frame_id="c")
    msg.fields = msg.fields[:2]
    with pytest.raises(ValueError, match="no z"):
        pointcloud2_to_arrays(msg)
    with pytest.raises(ValueError, match="points must have shape"):
        pointcloud2_from_arrays(np.zeros((4, 2)), frame_id="c")


@pytest.mark.parametrize("encoding", ["16UC1", "32FC1", "64FC1"])
@pytest.mark.parametrize("big", [False, True])
def test_depth_images_round_trip(encoding, big):
    rng = np.random.default_rng(2)
    depth = np.round(rng.uniform(0.3, 2.0, (6, 7)), 3)  # whole millimetres
    depth[0, 0] = 0.0
    f = MessageFactory(2)
    msg = image_from_depth(depth, frame_id="c", encoding=encoding, factory=f, bigendian=big)
    msg = f.store.deserialize_cdr(f.serialize(msg), msg.__msgtype__)
    tol = {"16UC1": 1e-12, "32FC1": 1e-7, "64FC1": 0.0}[encoding]
    np.testing.assert_allclose(depth_from_image(msg), depth, rtol=tol, atol=tol)


def test_padded_rows_nan_depth_and_bgr_colour_read_right():
    # Independent: rows packed by hand, 4 pad bytes at the end of each.
    d = np.array([[0.5, np.nan], [np.inf, 1.25]], np.float32)
    data = b"".join(d[r].astype("<f4").tobytes() + b"\xff" * 4 for r in range(2))
    msg = SimpleNamespace(height=2, width=2, encoding="32FC1", is_bigendian=0, step=12, data=data)
    np.testing.assert_array_equal(depth_from_image(msg), [[0.5, 0.0], [0.0, 1.25]])
    bgr = np.array([[[1, 2, 3], [4, 5, 6]]], np.uint8)
    msg = SimpleNamespace(
        height=1, width=2, encoding="bgr8", is_bigendian=0, step=6, data=bgr.tobytes()
    )
    np.testing.assert_array_equal(rgb_from_image(msg), bgr[..., ::-1])
    with pytest.raises(ValueError, match="encoding 'yuv422'"):
        depth_from_image(SimpleNamespace(encoding="yuv422"))


def test_colour_and_label_images_round_trip():
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (5, 4, 3), dtype=np.uint8)
    labels = rng.integers(-1, 40, (5, 4)).astype(np.int32)
    for ros in (1, 2):
        f = MessageFactory(ros)
        back = f.store.deserialize_ros1 if ros == 1 else f.store.deserialize_cdr
        m = image_from_rgb(rgb, frame_id="c", factory=f)
        np.testing.assert_array_equal(rgb_from_image(back(f.serialize(m), m.__msgtype__)), rgb)
        m = image_from_labels(labels, frame_id="c", factory=f)
        out = labels_from_image(back(f.serialize(m), m.__msgtype__))
        np.testing.assert_array_equal(out, labels)


def test_camera_info_round_trips_in_both_ros_versions():
    k = CameraIntrinsics(640, 480, 504.0, 505.5, 319.5, 239.25)
    for ros in (1, 2):
        f = MessageFactory(ros)
        msg = camera_info_from_intrinsics(k, frame_id="c", factory=f)
        back = f.store.deserialize_ros1 if ros == 1 else f.store.deserialize_cdr
        assert intrinsics_from_camera_info(back(f.serialize(msg), msg.__msgtype__)) == k


def test_transforms_round_trip_and_the_buffer_composes_chains():
    rng = np.random.default_rng(4)
    poses = [se3.exp(rng.normal(size=6)) for _ in range(4)]
    for T in poses:
        np.testing.assert_allclose(matrix_from_transform(transform_from_matrix(T)), T, atol=1e-12)
    buf = TransformBuffer()
    # world -> base (static), base -> cam at t = 10 and 20, world -> obj at t = 10.
    buf.add_transforms([transform_stamped("world", "base", poses[0], 0)], static=True)
    buf.add_transforms(
        [
            transform_stamped("base", "cam", poses[1], 10),
            transform_stamped("base", "cam", poses[2], 20),
        ]
    )
    buf.add_transforms([transform_stamped("/world", "obj", poses[3], 10)])
    np.testing.assert_allclose(buf.lookup("world", "cam", 15), poses[0] @ poses[1], atol=1e-12)
    np.testing.assert_allclose(buf.lookup("world", "cam", 25), poses[0] @ poses[2], atol=1e-12)
    want = se3.inverse(poses[3]) @ poses[0] @ poses[2]
    np.testing.assert_allclose(buf.lookup("obj", "cam", 20), want, atol=1e-12)
    assert buf.root("cam") == "world"
    with pytest.raises(LookupError, match="at or before"):
        buf.lookup("world", "cam", 5)
    with pytest.raises(LookupError, match="not connected"):
        buf.lookup("world", "elsewhere", 15)


def test_ros_covariance_matches_sampled_perturbations():
    # Truth by sampling: T' = T Exp(xi), xi ~ N(0, P); ROS's errors are the position change
    # in the parent frame and the rotation vector of R' R^T (fixed axes).
    rng = np.random.default_rng(5)
    T = se3.exp(rng.normal(size=6))
    A = rng.normal(size=(6, 6)) * 1e-3
    P = A @ A.T
    xi = rng.multivariate_normal(np.zeros(6), P, size=20000)
    Tp = se3.plus(np.broadcast_to(T, (len(xi), 4, 4)).copy(), xi)
    dp = Tp[:, :3, 3] - T[:3, 3]
    dR = np.einsum("nij,kj->nik", Tp[:, :3, :3], T[:3, :3])
    G = np.zeros((len(xi), 4, 4))
    G[:, :3, :3], G[:, 3, 3] = dR, 1.0
    dw = se3.log(G)[:, 3:]
    empirical = np.cov(np.column_stack([dp, dw]).T)
    np.testing.assert_allclose(covariance_to_ros(T, P), empirical, atol=0.05 * np.abs(P).max())


def test_joint_states_and_tactile_pads_round_trip():
    rng = np.random.default_rng(6)
    names = ("a/j1", "a/j2", "b/j1")
    q = rng.normal(size=3)
    reading = TactileReading(
        1.5, rng.normal(size=(16, 3)), rng.normal(size=(16, 3)), rng.normal(size=(16, 3)), True
    )
    for ros in (1, 2):
        f = MessageFactory(ros)
        back = f.store.deserialize_ros1 if ros == 1 else f.store.deserialize_cdr
        js = joint_state_from_arrays(names, q, stamp_ns=3, factory=f)
        n2, q2 = joint_state_to_arrays(back(f.serialize(js), js.__msgtype__))
        assert n2 == names
        np.testing.assert_array_equal(q2, q)
        pad = tactile_to_pointcloud2(reading, stamp_ns=1_500_000_000, factory=f)
        r2 = tactile_from_pointcloud2(back(f.serialize(pad), pad.__msgtype__))
        assert r2.timestamp == 1.5 and r2.in_contact
        for k in ("positions", "normals", "forces"):
            np.testing.assert_array_equal(getattr(r2, k), getattr(reading, k))
    with pytest.raises(ValueError, match="position has 2 entries for 3"):
        joint_state_to_arrays(SimpleNamespace(name=list(names), position=[0.0, 1.0]))
