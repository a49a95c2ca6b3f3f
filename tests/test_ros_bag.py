"""Bags through rosbags: frames written and read back (ROS 1 and ROS 2), topic choice and its
errors, cloud-only bags, and a corrupt message skipped and reported."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rosbags")

from artreg import se3
from artreg.recording import RecordedFrame
from artreg.robots import CameraIntrinsics, TactileReading
from artreg.ros import (
    BagSource,
    BagWriter,
    MessageFactory,
    TopicError,
    image_from_depth,
    select_topics,
)
from artreg.ros.bag import TOPICS

K = CameraIntrinsics(16, 12, 15.0, 15.0, 7.5, 5.5)


def _frame(i: int) -> RecordedFrame:
    rng = np.random.default_rng(i)
    pad = TactileReading(
        0.1 * i, rng.normal(size=(4, 3)), rng.normal(size=(4, 3)), rng.normal(size=(4, 3)), False
    )
    return RecordedFrame(
        timestamp=0.1 * i,
        world_T_camera=se3.exp(rng.normal(size=6)),
        intrinsics=K,
        rgb=rng.integers(0, 256, (12, 16, 3), dtype=np.uint8),
        depth=rng.uniform(0.4, 1.0, (12, 16)),
        tactile=(pad,),
        tactile_names=("left",),
        joint_names=("arm/j1", "arm/j2"),
        joint_positions=rng.normal(size=2),
        ground_truth={"3:-1": se3.exp(rng.normal(size=6))},
        object_ids=rng.integers(-1, 4, (12, 16)).astype(np.int32),
        link_ids=rng.integers(-1, 1, (12, 16)).astype(np.int32),
        robot_mask=rng.uniform(size=(12, 16)) < 0.2,
    )


@pytest.mark.parametrize("name", ["run.bag", "run2"])
def test_frames_round_trip_through_ros1_and_ros2_bags(tmp_path, name):
    frames = [_frame(i) for i in range(3)]
    with BagWriter(tmp_path / name) as w:
        for f in frames:
            w.write(f)
    src = BagSource(tmp_path / name)
    assert len(src) == 3
    back = list(src)
    assert [f.index for f in back] == [0, 1, 2] and src.skipped == []
    for a, b in zip(frames, back, strict=True):
        assert abs(a.timestamp - b.timestamp) < 1e-9 and a.intrinsics == b.intrinsics
        np.testing.assert_array_equal(a.rgb, b.rgb)
        np.testing.assert_array_equal(a.depth, b.depth)  # 64FC1: exact
        np.testing.assert_allclose(a.world_T_camera, b.world_T_camera, atol=1e-14)
        np.testing.assert_array_equal(a.joint_positions, b.joint_positions)
        assert a.joint_names == b.joint_names and a.tactile_names == b.tactile_names
        np.testing.assert_array_equal(a.tactile[0].forces, b.tactile[0].forces)
        np.testing.assert_allclose(a.ground_truth["3:-1"], b.ground_truth["3:-1"], atol=1e-14)
        np.testing.assert_array_equal(a.object_ids, b.object_ids)
        np.testing.assert_array_equal(a.link_ids, b.link_ids)
        np.testing.assert_array_equal(a.robot_mask, b.robot_mask)


def test_an_organised_cloud_bag_gives_the_depth_back(tmp_path):
    frames = [_frame(i) for i in range(2)]
    with BagWriter(tmp_path / "c", cloud=True) as w:
        for f in frames:
            w.write(f)
    src = BagSource(tmp_path / "c", [f"cloud={TOPICS['cloud']}", f"color={TOPICS['color']}"])
    assert src.primary == "cloud"
    for a, b in zip(frames, src, strict=True):
        np.testing.assert_allclose(b.depth, a.depth, rtol=1e-7)  # float32 cloud
        np.testing.assert_array_equal(b.rgb, a.rgb)
        assert b.ground_truth.keys() == a.ground_truth.keys()


AVAILABLE = {
    "/cam/depth/image": "sensor_msgs/msg/Image",
    "/cam/color/image": "sensor_msgs/msg/Image",
    "/cam/depth/info": "sensor_msgs/msg/CameraInfo",
    "/points": "sensor_msgs/msg/PointCloud2",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/joint_states": "sensor_msgs/msg/JointState",
}


def test_topics_are_chosen_by_type_and_name():
    roles = select_topics(AVAILABLE, None)
    assert roles["depth"] == ["/cam/depth/image"] and roles["color"] == ["/cam/color/image"]
    assert roles["info"] == ["/cam/depth/info"] and roles["tf"] == ["/tf"]
    assert "cloud" not in roles  # the depth image is the primary when both are there
    roles = select_topics(AVAILABLE, ["cloud=/points"])
    assert roles["cloud"] == ["/points"] and roles["info"] == ["/cam/depth/info"]


@pytest.mark.parametrize(
    ("topics", "match"),
    [
        (["/nope"], "'/nope' is not in the bag; it has: /cam/color/image"),
        (["depth=/points"], "is a sensor_msgs/msg/PointCloud2, role 'depth' needs"),
        (["shape=/points"], "unknown role 'shape'"),
        (["/joint_states"], "no depth image"),
    ],
)
def test_bad_or_missing_topics_say_what_the_bag_has(topics, match):
    with pytest.raises(TopicError, match=match):
        select_topics(AVAILABLE, topics)


def test_a_corrupt_depth_message_is_skipped_and_reported(tmp_path):
    frames = [_frame(i) for i in range(3)]
    with BagWriter(tmp_path / "b") as w:
        for i, f in enumerate(frames):
            w.write(f)
            if i == 1:
                # One more depth image between frames 1 and 2, declaring more rows than
                # its data holds.
                bad = image_from_depth(
                    f.depth, frame_id="camera_optical_frame", stamp_ns=150_000_000
                )
                bad.height = 40
                w._put(TOPICS["depth"], bad, 150_000_000)
    told = []
    src = BagSource(tmp_path / "b", on_skip=told.append)
    assert len(src) == 4
    good = list(src)
    assert [f.index for f in good] == [0, 1, 3]
    assert [s.index for s in src.skipped] == [2] and told == src.skipped
    assert "data has" in src.skipped[0].reason and src.skipped[0].timestamp == 0.15
    np.testing.assert_array_equal(good[2].depth, frames[2].depth)


def test_writer_refuses_an_existing_path(tmp_path):
    (tmp_path / "x").mkdir()
    with pytest.raises(FileExistsError, match="path"):
        BagWriter(tmp_path / "x")
    assert MessageFactory(1).ros_version == 1


def test_colour_pairs_with_the_nearest_depth_within_sync(tmp_path):
    from artreg.ros import camera_info_from_intrinsics, image_from_rgb, transform_stamped

    rng = np.random.default_rng(9)
    colours = [rng.integers(0, 256, (12, 16, 3), dtype=np.uint8) for _ in range(3)]
    with BagWriter(tmp_path / "s") as w:
        f = w.factory
        for i, (t_depth, t_colour) in enumerate([(0, 5), (100, 90), (200, 260)]):
            td, tc = t_depth * 1_000_000, t_colour * 1_000_000
            tf = transform_stamped("world", "cam", np.eye(4), td, f)
            w._put("/tf", f.make("tf2_msgs/msg/TFMessage", transforms=[tf]), td)
            info = camera_info_from_intrinsics(K, frame_id="cam", stamp_ns=td, factory=f)
            w._put(TOPICS["info"], info, td)
            depth = image_from_depth(np.full((12, 16), 0.5 + i), frame_id="cam", stamp_ns=td)
            w._put(TOPICS["depth"], depth, td)
            w._put(TOPICS["color"], image_from_rgb(colours[i], frame_id="cam", stamp_ns=tc), tc)
    frames = list(BagSource(tmp_path / "s", sync=0.02))
    np.testing.assert_array_equal(frames[0].rgb, colours[0])  # 5 ms apart
    np.testing.assert_array_equal(frames[1].rgb, colours[1])  # 10 ms apart
    assert (frames[2].rgb == 128).all()  # 60 ms apart: no partner, grey
    assert [f.depth[0, 0] for f in frames] == [0.5, 1.5, 2.5]
