"""From the messages of one instant to a :class:`~artreg.recording.RecordedFrame`.

The one place a depth image (or a PointCloud2) with its CameraInfo, colour image, pose,
joint states and tactile pads becomes artreg's frame: bag replay (:class:`artreg.ros.BagSource`)
and a live ROS node (``examples/ros2_tracker_node.py``) both call :func:`frame_from_messages`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from artreg.recording.frame import RecordedFrame
from artreg.robots.types import CameraIntrinsics, TactileReading
from artreg.ros.image import (
    depth_from_image,
    image_pixels,
    intrinsics_from_camera_info,
    labels_from_image,
    rgb_from_image,
)
from artreg.ros.messages import stamp_ns
from artreg.ros.pointcloud import intrinsics_from_organised_cloud, pointcloud2_to_arrays

__all__ = ["frame_from_messages"]

_GREY = 128


def frame_from_messages(
    primary: Any,
    info: Any,
    *,
    color: Any = None,
    world_T_camera: ArrayLike | None = None,
    joints: Sequence[tuple[Sequence[str], ArrayLike]] = (),
    tactile: Mapping[str, TactileReading] | None = None,
    ground_truth: Mapping[str, ArrayLike] | None = None,
    object_ids: Any = None,
    link_ids: Any = None,
    robot_mask: Any = None,
    index: int = -1,
) -> RecordedFrame:
    """Build a frame from one instant's messages.

    Parameters
    ----------
    primary : sensor_msgs/Image (depth) or sensor_msgs/PointCloud2
        A cloud in the camera frame: organised with the camera's size it becomes the depth
        image (z; NaN -> 0), otherwise a cloud-only frame (projected when segmented).
        Without `info` an organised cloud that is a pinhole image gives its own intrinsics
        (:func:`artreg.ros.intrinsics_from_organised_cloud`); any other cloud becomes a
        cloud-only frame without intrinsics (segmented as a cloud).
    info : sensor_msgs/CameraInfo, CameraIntrinsics or None
        Needed for a depth image.
    color : sensor_msgs/Image, optional
        Registered with the depth image; grey without it (or the cloud's own colours).
    world_T_camera : (4, 4), optional
        From TF; identity (poses in the camera frame) by default.
    joints : sequence of (names, positions)
        One entry per JointState (see :func:`artreg.ros.joint_state_to_arrays`).
    tactile : mapping of pad name to TactileReading, optional
    ground_truth : mapping of "<body>:<link>" to (4, 4), optional
    object_ids, link_ids : sensor_msgs/Image (32SC1), optional
    robot_mask : sensor_msgs/Image (mono8, non-zero on the robot), optional
    index : int

    Returns
    -------
    RecordedFrame
        Timestamp from the primary message's header.

    Raises
    ------
    ValueError, TypeError
        A message that does not convert (the message says which field).
    """
    is_image = hasattr(primary, "encoding")
    if info is None and is_image:
        raise ValueError("info: a depth image needs its CameraInfo (the camera intrinsics)")
    cloud = None if is_image else pointcloud2_to_arrays(primary)
    if info is None:
        assert cloud is not None
        k = intrinsics_from_organised_cloud(cloud.points)
    else:
        k = info if isinstance(info, CameraIntrinsics) else intrinsics_from_camera_info(info)
    kw: dict[str, Any] = {
        "timestamp": stamp_ns(primary.header) / 1e9,
        "intrinsics": k,
        "index": index,
        "world_T_camera": np.eye(4) if world_T_camera is None else world_T_camera,
    }
    if cloud is None:  # an Image
        kw["depth"] = depth_from_image(primary)
        shape = kw["depth"].shape
        kw["rgb"] = (
            np.full((*shape, 3), _GREY, np.uint8) if color is None else rgb_from_image(color)
        )
    else:
        pts, cols = cloud
        if k is not None and pts.ndim == 3 and pts.shape[:2] == (k.height, k.width):
            z = pts[..., 2]
            kw["depth"] = np.where(np.isfinite(z) & (z > 0), z, 0.0)
            if color is not None:
                kw["rgb"] = rgb_from_image(color)
            elif cols is not None:
                kw["rgb"] = np.clip(np.rint(np.nan_to_num(cols) * 255), 0, 255).astype(np.uint8)
            else:
                kw["rgb"] = np.full((k.height, k.width, 3), _GREY, np.uint8)
        else:
            flat = pts.reshape(-1, 3)
            ok = np.isfinite(flat).all(axis=1)
            kw["points"] = flat[ok]
            if cols is not None:
                kw["point_colors"] = cols.reshape(-1, 3)[ok]
    for name, msg in (("object_ids", object_ids), ("link_ids", link_ids)):
        if msg is not None:
            kw[name] = labels_from_image(msg)
    if robot_mask is not None:
        if str(robot_mask.encoding) != "mono8":
            raise ValueError(f"robot_mask: encoding {robot_mask.encoding!r} is not mono8")
        kw["robot_mask"] = image_pixels(robot_mask) > 0
    names: list[str] = []
    positions = []
    for n, q in joints:
        names += list(n)
        positions.append(np.asarray(q, dtype=np.float64).reshape(-1))
    if names:
        kw["joint_names"] = tuple(names)
        kw["joint_positions"] = np.concatenate(positions)
    if tactile:
        pads = sorted(tactile.items())
        kw["tactile_names"] = tuple(n for n, _ in pads)
        kw["tactile"] = tuple(r for _, r in pads)
    if ground_truth:
        kw["ground_truth"] = dict(ground_truth)
    return RecordedFrame(**kw)
