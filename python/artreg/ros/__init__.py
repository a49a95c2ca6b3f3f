"""ROS without ROS: bags and messages through the pure-Python ``rosbags`` library.

Conversions between ROS messages and artreg's arrays (each reads any object with the
message's field names: ``rosbags`` dataclasses, ``rclpy`` or ``rospy`` messages; each builder
makes ``rosbags`` messages of ROS 1 or ROS 2 through a :class:`MessageFactory`):

- ``sensor_msgs/PointCloud2``: :func:`pointcloud2_to_arrays` / :func:`pointcloud2_from_arrays`
  (organised or not, with or without packed colour, either byte order, any padding), and
  :func:`intrinsics_from_organised_cloud` (the pinhole camera behind an organised cloud);
- ``sensor_msgs/Image``: :func:`depth_from_image`, :func:`rgb_from_image`,
  :func:`labels_from_image` and their inverses; ``CameraInfo``:
  :func:`intrinsics_from_camera_info` / :func:`camera_info_from_intrinsics`;
- ``sensor_msgs/JointState``: :func:`joint_state_to_arrays` / :func:`joint_state_from_arrays`;
- TF: :func:`matrix_from_transform`, :func:`transform_from_matrix`, :class:`TransformBuffer`;
  the tracker's pose and covariance in ROS conventions: :func:`pose_to_ros`,
  :func:`covariance_to_ros`;
- tactile pads as PointCloud2 (:mod:`artreg.ros.state`).

:func:`frame_from_messages` makes one instant's messages an artreg frame (bag replay and a
live node share it). Bags: :class:`BagSource` reads ROS 1 / ROS 2 bags as
:class:`~artreg.recording.RecordedFrame` s, :class:`BagWriter` writes them (see
:mod:`artreg.ros.bag` for topics and roles).

The conversion modules need numpy only; bags and message builders need the ``ros`` extra
(``pip install 'artreg[ros]'``).
"""

from artreg.ros.bag import ROLES, TOPICS, BagSource, BagWriter, TopicError, is_bag, select_topics
from artreg.ros.frames import frame_from_messages
from artreg.ros.image import (
    camera_info_from_intrinsics,
    depth_from_image,
    image_from_depth,
    image_from_labels,
    image_from_rgb,
    intrinsics_from_camera_info,
    labels_from_image,
    rgb_from_image,
)
from artreg.ros.messages import MessageFactory, stamp_ns, typestore
from artreg.ros.pointcloud import (
    CloudArrays,
    cloud_dtype,
    intrinsics_from_organised_cloud,
    pointcloud2_from_arrays,
    pointcloud2_to_arrays,
    structured_from_pointcloud2,
)
from artreg.ros.state import (
    joint_state_from_arrays,
    joint_state_to_arrays,
    tactile_from_pointcloud2,
    tactile_to_pointcloud2,
)
from artreg.ros.transforms import (
    TransformBuffer,
    covariance_to_ros,
    matrix_from_transform,
    pose_to_ros,
    transform_from_matrix,
    transform_stamped,
)

__all__ = [
    "ROLES",
    "TOPICS",
    "BagSource",
    "BagWriter",
    "CloudArrays",
    "MessageFactory",
    "TopicError",
    "TransformBuffer",
    "camera_info_from_intrinsics",
    "cloud_dtype",
    "covariance_to_ros",
    "depth_from_image",
    "frame_from_messages",
    "image_from_depth",
    "image_from_labels",
    "image_from_rgb",
    "intrinsics_from_camera_info",
    "intrinsics_from_organised_cloud",
    "is_bag",
    "joint_state_from_arrays",
    "joint_state_to_arrays",
    "labels_from_image",
    "matrix_from_transform",
    "pointcloud2_from_arrays",
    "pointcloud2_to_arrays",
    "pose_to_ros",
    "rgb_from_image",
    "select_topics",
    "stamp_ns",
    "structured_from_pointcloud2",
    "tactile_from_pointcloud2",
    "tactile_to_pointcloud2",
    "transform_from_matrix",
    "transform_stamped",
    "typestore",
]
