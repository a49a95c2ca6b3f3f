"""A ROS 2 node that segments and tracks parts live with artreg, and publishes their poses.

How it is tested, plainly: this file is NOT run by artreg's tests, and no ROS install exists
where they run. What it relies on is: every message it reads or builds goes through the same
functions ``artreg track`` uses to replay bags (``artreg.ros.frame_from_messages``,
``pose_to_ros``, ``covariance_to_ros``, the PointCloud2 / Image / CameraInfo conversions),
and the tracking is ``artreg.track.FrameTracker``, the pipeline whose replay of a recorded
simulated run is tested to give the live run's trajectories (tests/test_track.py,
tests/test_ros_*.py). The rclpy wiring below (subscriptions, time synchronisation, TF lookup,
publishers) is standard ROS 2 code that has not been run here.

Subscribes (remap as needed)::

    /camera/depth/image_raw      sensor_msgs/Image (16UC1, 32FC1 or 64FC1)
    /camera/color/image_raw      sensor_msgs/Image (rgb8 / bgr8), registered with the depth
    /camera/depth/camera_info    sensor_msgs/CameraInfo

and looks up ``world_frame <- depth frame`` in TF at each image's stamp. Publishes, per part
``i``, ``/artreg/parts/<i>/pose`` (geometry_msgs/PoseWithCovarianceStamped, in
``world_frame``; the covariance converted to ROS's convention by ``covariance_to_ros``).

Run (in a sourced ROS 2 workspace with artreg installed, ``pip install 'artreg[perception]'``)::

    python3 examples/ros2_tracker_node.py --ros-args -p world_frame:=world

The robot's body is not masked here: keep the arm out of the camera's view, or add the
arm's link meshes and ``artreg.perception.robot_points_mask`` (see ``artreg.perception``).
"""

from __future__ import annotations

from typing import Any


def main() -> None:
    """Spin the node until shut down."""
    # rclpy and friends are imported here, so nothing imports ROS by importing this file.
    import message_filters
    import rclpy
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from rclpy.node import Node
    from rclpy.time import Time
    from sensor_msgs.msg import CameraInfo, Image
    from tf2_ros import Buffer, TransformException, TransformListener

    from artreg.ros import (
        covariance_to_ros,
        frame_from_messages,
        matrix_from_transform,
        pose_to_ros,
    )
    from artreg.track import FrameTracker

    class TrackerNode(Node):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__("artreg_tracker")
            self.world_frame = self.declare_parameter("world_frame", "world").value
            self.tracker = FrameTracker()
            self.tf = Buffer()
            self.listener = TransformListener(self.tf, self)
            self.pubs: list[Any] = []
            subs = [
                message_filters.Subscriber(self, Image, "/camera/depth/image_raw"),
                message_filters.Subscriber(self, Image, "/camera/color/image_raw"),
                message_filters.Subscriber(self, CameraInfo, "/camera/depth/camera_info"),
            ]
            self.sync = message_filters.ApproximateTimeSynchronizer(subs, 10, 0.02)
            self.sync.registerCallback(self.on_frame)

        def on_frame(self, depth: Any, color: Any, info: Any) -> None:
            try:
                tf = self.tf.lookup_transform(
                    self.world_frame, depth.header.frame_id, Time.from_msg(depth.header.stamp)
                )
            except TransformException as exc:
                self.get_logger().warning(f"no TF for this frame, skipped: {exc}")
                return
            world_T_camera = matrix_from_transform(tf.transform)
            try:
                frame = frame_from_messages(depth, info, color=color, world_T_camera=world_T_camera)
            except (TypeError, ValueError) as exc:  # a bad message: skip it, say why
                self.get_logger().warning(f"frame skipped: {exc}")
                return
            result = self.tracker.step(frame)
            while len(self.pubs) < len(result.parts):
                topic = f"/artreg/parts/{len(self.pubs)}/pose"
                self.pubs.append(self.create_publisher(PoseWithCovarianceStamped, topic, 10))
            for pub, part in zip(self.pubs, result.parts, strict=False):
                msg = PoseWithCovarianceStamped()
                msg.header.stamp = depth.header.stamp
                msg.header.frame_id = self.world_frame
                p, q = pose_to_ros(part.world_T_part)
                msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = p
                o = msg.pose.pose.orientation
                o.x, o.y, o.z, o.w = q
                cov = covariance_to_ros(part.world_T_part, part.covariance)
                msg.pose.covariance = [float(c) for c in cov.ravel()]
                pub.publish(msg)

    rclpy.init()
    node = TrackerNode()
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
