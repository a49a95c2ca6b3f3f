"""Building ROS messages without ROS: the ``rosbags`` type stores for ROS 1 and ROS 2.

Reading needs none of this: the conversion functions read any object with the message's
field names (``rosbags`` dataclasses, ``rclpy`` or ``rospy`` messages alike). Building a
message needs its class; :class:`MessageFactory` takes them from a ``rosbags`` type store and
papers over the two differences that matter here (ROS 1 headers carry ``seq``; ROS 1
``CameraInfo`` spells ``D K R P`` in capitals).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

__all__ = ["MessageFactory", "field", "stamp_ns", "typestore"]


@lru_cache(maxsize=4)
def typestore(ros_version: int = 2) -> Any:
    """The ``rosbags`` type store of ROS 2 Humble (`ros_version` 2) or ROS 1 Noetic (1)."""
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    except ImportError:
        raise ImportError(
            "ROS bag support needs the 'ros' extra: pip install 'artreg[ros]' (or rosbags)"
        ) from None
    if ros_version not in (1, 2):
        raise ValueError(f"ros_version must be 1 or 2, got {ros_version!r}")
    store = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    if "tf2_msgs/msg/TFMessage" not in store.types:
        # rosbags' Noetic store lacks tf2_msgs, which ROS 1 publishes /tf with.
        store.register(
            get_types_from_msg(
                "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"
            )
        )
    return store


def field(msg: Any, name: str) -> Any:
    """Field `name` of `msg`, also under its ROS 1 capital spelling (CameraInfo's ``K``)."""
    if hasattr(msg, name):
        return getattr(msg, name)
    if hasattr(msg, name.upper()):
        return getattr(msg, name.upper())
    raise TypeError(f"msg has no field {name!r} (a {type(msg).__name__})")


def stamp_ns(header: Any) -> int:
    """A header's stamp in nanoseconds (``sec``/``nanosec``; ROS 1 ``secs``/``nsecs``)."""
    t = header.stamp
    if hasattr(t, "nanosec"):
        return int(t.sec) * 1_000_000_000 + int(t.nanosec)
    return int(t.secs) * 1_000_000_000 + int(t.nsecs)


class MessageFactory:
    """Makes messages of one ROS version from a ``rosbags`` type store.

    Parameters
    ----------
    ros_version : {1, 2}
    """

    def __init__(self, ros_version: int = 2) -> None:
        self.ros_version = ros_version
        self.store = typestore(ros_version)
        self._seq = 0

    def cls(self, msgtype: str) -> Any:
        """The message class of `msgtype` (e.g. ``"sensor_msgs/msg/Image"``)."""
        return self.store.types[msgtype]

    def time(self, ns: int) -> Any:
        """A ``builtin_interfaces/Time`` of `ns` nanoseconds."""
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return self.cls("builtin_interfaces/msg/Time")(sec=sec, nanosec=nsec)

    def header(self, ns: int, frame_id: str) -> Any:
        """A ``std_msgs/Header`` (ROS 1 headers get a running ``seq``)."""
        Header = self.cls("std_msgs/msg/Header")
        if self.ros_version == 1:
            self._seq += 1
            return Header(seq=self._seq, stamp=self.time(ns), frame_id=frame_id)
        return Header(stamp=self.time(ns), frame_id=frame_id)

    def make(self, msgtype: str, **fields: Any) -> Any:
        """A `msgtype` message; field names in ROS 2 spelling, renamed for ROS 1 as needed."""
        cls = self.cls(msgtype)
        names = set(cls.__dataclass_fields__)
        out = {}
        for k, v in fields.items():
            out[k if k in names or k.upper() not in names else k.upper()] = v
        return cls(**out)

    def serialize(self, msg: Any) -> bytes:
        """Bytes of `msg` as a bag of this ROS version stores them (ROS 1 or CDR)."""
        msgtype = msg.__msgtype__
        if self.ros_version == 1:
            return bytes(self.store.serialize_ros1(msg, msgtype))
        return bytes(self.store.serialize_cdr(msg, msgtype))
