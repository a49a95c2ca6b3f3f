"""ROS 1 and ROS 2 bags in and out, through the pure-Python ``rosbags`` library (no ROS).

Reading (:class:`BagSource`) turns a bag into :class:`~artreg.recording.RecordedFrame` s, one
per depth image (or per PointCloud2 when the bag has no depth image), with the colour image of
the same header stamp (nearest within ``sync`` seconds), the camera intrinsics (CameraInfo;
a depth image needs it, a PointCloud2 does not: an organised one gives its own, an
unorganised one is tracked as a cloud), ``world_T_camera`` from TF, the latest joint states
and tactile pads at or before the stamp, and, in bags the simulator wrote, the ground truth.
A bag that cannot be opened is a ``ValueError`` naming it; a message that cannot be decoded
is skipped (a frame in :attr:`BagSource.skipped`, any other in :attr:`BagSource.notes`).
Topics get a role each:

=========== =========================== ==================================================
role        message type                found by default as
=========== =========================== ==================================================
depth       sensor_msgs/Image           an Image topic with "depth" in its name
color       sensor_msgs/Image           another Image topic (not depth, not ground truth)
cloud       sensor_msgs/PointCloud2     a PointCloud2 topic not under /artreg/tactile
info        sensor_msgs/CameraInfo      the CameraInfo topic (the depth topic's sibling)
joints      sensor_msgs/JointState      every JointState topic
tactile     sensor_msgs/PointCloud2     topics under /artreg/tactile/ (see artreg.ros.state)
tf          tf2_msgs/TFMessage          /tf and /tf_static
object_ids  sensor_msgs/Image (32SC1)   /artreg/ground_truth/object_ids (simulator truth)
link_ids    sensor_msgs/Image (32SC1)   /artreg/ground_truth/link_ids
robot_mask  sensor_msgs/Image (mono8)   /artreg/robot_mask (pixels on the robot)
=========== =========================== ==================================================

Ground-truth link poses travel as TF frames ``gt/<body id>:<link index>`` under the world.
Writing (:class:`BagWriter`) stores frames under these default topics (ROS 2 as SQLite
``.db3`` or MCAP); the depth image as ``64FC1`` by default, so a replayed bag gives
bit-identical depth; a frame holding only a cloud as an unorganised PointCloud2.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg.recording.frame import RecordedFrame
from artreg.recording.reader import SkippedFrame
from artreg.ros.frames import frame_from_messages
from artreg.ros.image import (
    camera_info_from_intrinsics,
    image_from_depth,
    image_from_labels,
    image_from_rgb,
    intrinsics_from_camera_info,
)
from artreg.ros.messages import MessageFactory, stamp_ns
from artreg.ros.pointcloud import pointcloud2_from_arrays
from artreg.ros.state import (
    joint_state_from_arrays,
    joint_state_to_arrays,
    tactile_from_pointcloud2,
    tactile_to_pointcloud2,
)
from artreg.ros.transforms import TransformBuffer, transform_stamped

__all__ = ["ROLES", "TOPICS", "BagSource", "BagWriter", "TopicError", "is_bag"]

#: Default topic of each role (what BagWriter writes; tactile pads go under its prefix).
TOPICS = {
    "color": "/camera/color/image_raw",
    "depth": "/camera/depth/image_raw",
    "info": "/camera/depth/camera_info",
    "cloud": "/camera/depth/points",
    "joints": "/joint_states",
    "tf": "/tf",
    "tactile": "/artreg/tactile/",
    "object_ids": "/artreg/ground_truth/object_ids",
    "link_ids": "/artreg/ground_truth/link_ids",
    "robot_mask": "/artreg/robot_mask",
}
WORLD_FRAME = "world"
CAMERA_FRAME = "camera_optical_frame"
GT_PREFIX = "gt/"

IMAGE = "sensor_msgs/msg/Image"
INFO = "sensor_msgs/msg/CameraInfo"
CLOUD = "sensor_msgs/msg/PointCloud2"
JOINTS = "sensor_msgs/msg/JointState"
TF = "tf2_msgs/msg/TFMessage"
#: role -> message type it needs
ROLES = {
    "depth": IMAGE,
    "color": IMAGE,
    "cloud": CLOUD,
    "info": INFO,
    "joints": JOINTS,
    "tactile": CLOUD,
    "tf": TF,
    "object_ids": IMAGE,
    "link_ids": IMAGE,
    "robot_mask": IMAGE,
}
_MULTI = ("joints", "tactile", "tf")  # roles that may have several topics


class TopicError(ValueError):
    """A requested topic is missing or of the wrong type, or a needed role has no topic."""


def is_bag(path: str | Path) -> bool:
    """True for a ROS 1 ``.bag`` file or a ROS 2 bag folder (``metadata.yaml`` inside)."""
    p = Path(path)
    return (p.is_file() and p.suffix == ".bag") or (p.is_dir() and (p / "metadata.yaml").exists())


def _listing(topics: dict[str, str]) -> str:
    return "; ".join(f"{t} ({m})" for t, m in sorted(topics.items())) or "no topics"


def _infer_role(topic: str, msgtype: str) -> str | None:
    if msgtype == TF:
        return "tf"
    if msgtype == INFO:
        return "info"
    if msgtype == JOINTS:
        return "joints"
    if msgtype == CLOUD:
        return "tactile" if topic.startswith(TOPICS["tactile"]) else "cloud"
    if msgtype == IMAGE:
        for role in ("object_ids", "link_ids", "robot_mask"):
            if topic == TOPICS[role]:
                return role
        return "depth" if "depth" in topic else "color"
    return None


def select_topics(
    available: dict[str, str], requested: Sequence[str] | None
) -> dict[str, list[str]]:
    """Topics per role, from the bag's ``{topic: msgtype}`` and ``--topics`` entries.

    Each entry is ``role=topic`` or a bare topic (role from its type and name). Without
    entries every topic gets its default role. TF topics are always used.

    Raises
    ------
    TopicError
        A requested topic is not in the bag or has the wrong type for its role, a single-topic
        role got several topics, or there is no depth image or cloud (or a depth image
        without CameraInfo); the message lists what the bag has.
    """
    roles: dict[str, list[str]] = defaultdict(list)
    if requested:
        for entry in requested:
            role, _, topic = entry.rpartition("=")
            if topic not in available:
                raise TopicError(
                    f"--topics: {topic!r} is not in the bag; it has: {_listing(available)}"
                )
            role = role or _infer_role(topic, available[topic]) or ""
            if role not in ROLES:
                raise TopicError(
                    f"--topics: {entry!r}: unknown role {role!r} (roles: {', '.join(ROLES)})"
                )
            if available[topic] != ROLES[role]:
                raise TopicError(
                    f"--topics: {topic!r} is a {available[topic]}, role {role!r} needs a "
                    f"{ROLES[role]}"
                )
            roles[role].append(topic)
        for topic, msgtype in available.items():
            if msgtype == TF and topic not in roles["tf"]:
                roles["tf"].append(topic)
        if "info" not in roles:
            infos = [t for t, m in available.items() if m == INFO]
            if len(infos) == 1:
                roles["info"] = infos
    else:
        for topic, msgtype in sorted(available.items()):
            inferred = _infer_role(topic, msgtype)
            if inferred is not None:
                roles[inferred].append(topic)
    for role, topics in roles.items():
        if role not in _MULTI and len(topics) > 1:
            raise TopicError(
                f"several {role} topics ({', '.join(topics)}): choose one with "
                f"--topics {role}=TOPIC; the bag has: {_listing(available)}"
            )
    if not roles.get("depth") and not roles.get("cloud"):
        raise TopicError(
            f"no depth image (sensor_msgs/Image) or PointCloud2 topic to track; "
            f"the bag has: {_listing(available)}"
        )
    if roles.get("depth") and not roles.get("info"):
        if roles.get("cloud"):  # the cloud needs no intrinsics: it is the primary instead
            roles.pop("depth")
        else:
            raise TopicError(
                f"no sensor_msgs/CameraInfo topic for the depth image (its intrinsics are "
                f"needed; give one with --topics info=TOPIC, or a PointCloud2 topic); the "
                f"bag has: {_listing(available)}"
            )
    if roles.get("depth"):
        roles.pop("cloud", None)  # a depth image is the primary when both are there
    return dict(roles)


class _Latest:
    """Stamped values of one topic, looked up as the latest at or before a time."""

    def __init__(self) -> None:
        self.stamps: list[int] = []
        self.values: list[Any] = []

    def add(self, stamp: int, value: Any) -> None:
        self.stamps.append(stamp)
        self.values.append(value)

    def sort(self) -> None:
        order = np.argsort(self.stamps, kind="stable")
        self.stamps = [self.stamps[i] for i in order]
        self.values = [self.values[i] for i in order]

    def at(self, stamp: int, max_age: int | None = None) -> Any:
        i = int(np.searchsorted(self.stamps, stamp, side="right")) - 1
        if i < 0 or (max_age is not None and stamp - self.stamps[i] > max_age):
            return None
        return self.values[i]


class BagSource:
    """A ROS 1 or ROS 2 bag read as :class:`RecordedFrame` s (see the module docstring).

    Iterating reads the bag twice (small topics and image stamps first, then the images),
    keeping in memory only the images waiting for their partner. A frame whose messages do
    not decode or convert is skipped, appended to :attr:`skipped` and passed to `on_skip`.

    Parameters
    ----------
    path : str or Path
        A ``.bag`` file (ROS 1) or a ROS 2 bag folder.
    topics : sequence of str, optional
        ``role=topic`` or bare topic entries (see :func:`select_topics`).
    world_frame : str, optional
        TF frame the poses are in; default: the root of the camera's TF tree.
    sync : float
        Colour and ground-truth images pair with a depth image within this many seconds;
        joint states and tactile pads are used up to this old.
    on_skip : callable(SkippedFrame), optional

    Raises
    ------
    FileNotFoundError
        No bag at `path`.
    TopicError
        See :func:`select_topics`.
    ValueError
        The bag cannot be opened.
    """

    def __init__(
        self,
        path: str | Path,
        topics: Sequence[str] | None = None,
        *,
        world_frame: str | None = None,
        sync: float = 0.02,
        on_skip: Callable[[SkippedFrame], None] | None = None,
    ) -> None:
        try:
            from rosbags.highlevel import AnyReader
        except ImportError:
            raise ImportError(
                "reading ROS bags needs the 'ros' extra: pip install 'artreg[ros]' (or rosbags)"
            ) from None
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"path: no bag at {self.path}")
        if not sync >= 0:
            raise ValueError(f"sync must be >= 0 seconds, got {sync!r}")
        self._AnyReader = AnyReader
        self.world_frame = world_frame
        self.sync_ns = round(sync * 1e9)
        self.skipped: list[SkippedFrame] = []
        self.notes: list[str] = []  # things worth saying once (e.g. no TF for the camera)
        self._on_skip = on_skip
        with self._open() as reader:
            try:
                self.available = {t: info.msgtype or "" for t, info in reader.topics.items()}
                self.counts = {t: info.msgcount for t, info in reader.topics.items()}
            except Exception as exc:  # an index that does not parse
                raise ValueError(
                    f"{self.path}: cannot list its topics ({type(exc).__name__}: {exc})"
                ) from None
        self.roles = select_topics(self.available, topics)
        self.primary = "depth" if "depth" in self.roles else "cloud"

    @contextmanager
    def _open(self) -> Iterator[Any]:
        """The opened reader; a bag that cannot be opened is a ValueError naming it."""
        try:
            reader = self._AnyReader([self.path])
            reader.open()
        except Exception as exc:  # rosbags raises its own error types per format (and YAML's)
            raise ValueError(
                f"{self.path}: cannot open it as a ROS bag ({type(exc).__name__}: {exc})"
            ) from None
        try:
            yield reader
        finally:
            reader.close()

    def _messages(self, reader: Any, connections: Sequence[Any]) -> Iterator[tuple[Any, bytes]]:
        """``(connection, raw bytes)`` of the bag's messages on `connections`, in time order.

        Storage that fails part-way (a truncated or damaged file) ends the messages there,
        with a note; failing before the first message is a ValueError naming the bag.
        """
        n = 0
        try:
            for conn, _, raw in reader.messages(connections=connections):
                yield conn, raw
                n += 1
        except Exception as exc:  # sqlite3, mcap and rosbag1 errors alike
            why = f"{type(exc).__name__}: {exc}"
            if n == 0:
                raise ValueError(f"{self.path}: no message can be read ({why})") from None
            note = f"{self.path} cannot be read past message {n} ({why}): the rest is missing"
            if note not in self.notes:
                self.notes.append(note)

    def __len__(self) -> int:
        """Messages on the primary topic (frames, before any is skipped)."""
        return int(self.counts[self.roles[self.primary][0]])

    def _skip(self, index: int, stamp: int | None, reason: str) -> None:
        s = SkippedFrame(index, None if stamp is None else stamp / 1e9, reason)
        self.skipped.append(s)
        if self._on_skip is not None:
            self._on_skip(s)

    def _first_pass(self, reader: Any) -> dict[str, Any]:
        """Small topics in full, and the stamps of every image/cloud message."""
        state: dict[str, Any] = {
            "tf": TransformBuffer(),
            "info": _Latest(),
            "joints": defaultdict(_Latest),
            "tactile": defaultdict(_Latest),
            "stamps": defaultdict(list),
        }
        small = {t for r in ("tf", "info", "joints", "tactile") for t in self.roles.get(r, [])}
        images = {
            t
            for r in ("depth", "color", "cloud", "object_ids", "link_ids", "robot_mask")
            for t in self.roles.get(r, [])
        }
        conns = [c for c in reader.connections if c.topic in small | images]
        read: dict[str, int] = defaultdict(int)
        for conn, raw in self._messages(reader, conns):
            topic = conn.topic
            read[topic] += 1
            try:
                msg = reader.deserialize(raw, conn.msgtype)
                if topic in images:
                    state["stamps"][topic].append(stamp_ns(msg.header))
                elif topic in self.roles.get("tf", []):
                    state["tf"].add_message(msg, static=topic.endswith("static"))
                elif topic in self.roles.get("info", []):
                    state["info"].add(stamp_ns(msg.header), intrinsics_from_camera_info(msg))
                elif topic in self.roles.get("joints", []):
                    state["joints"][topic].add(stamp_ns(msg.header), joint_state_to_arrays(msg))
                else:
                    name = (
                        topic[len(TOPICS["tactile"]) :]
                        if topic.startswith(TOPICS["tactile"])
                        else topic
                    )
                    state["tactile"][name].add(stamp_ns(msg.header), tactile_from_pointcloud2(msg))
            except Exception as exc:  # a corrupt small message: noted, the frames go on
                self.notes.append(f"{topic}: a message could not be read ({exc})")
                if topic in images:
                    state["stamps"][topic].append(None)
        for lat in [state["info"], *state["joints"].values(), *state["tactile"].values()]:
            lat.sort()
        # A damaged file can lose messages without an error: say so when its index listed more.
        for topic in sorted({c.topic for c in conns}):
            listed = int(self.counts.get(topic) or 0)
            if read[topic] < listed:
                self.notes.append(
                    f"{self.path}: {topic}: {read[topic]} of the {listed} messages the bag "
                    "lists could be read (the file is damaged)"
                )
        return state

    def _partners(self, stamps: dict[str, list[int | None]]) -> dict[tuple[str, int], list[int]]:
        """For each secondary image message (topic, its index), the primary indices it serves.

        Each primary takes, per secondary topic, the message with the nearest stamp if within
        ``sync`` (one sorted search for all primaries, not a scan per primary).
        """
        primary = self.roles[self.primary][0]
        wanted: dict[tuple[str, int], list[int]] = defaultdict(list)
        p = np.array([-1 if x is None else x for x in stamps.get(primary, [])], np.int64)
        self._needs: dict[int, set[tuple[str, int]]] = {i: set() for i in range(len(p))}
        for role in ("color", "object_ids", "link_ids", "robot_mask"):
            for topic in self.roles.get(role, []):
                c = np.array([-1 if x is None else x for x in stamps.get(topic, [])], np.int64)
                ok = np.flatnonzero(c >= 0)
                if ok.size == 0 or p.size == 0:
                    continue
                order = ok[np.argsort(c[ok], kind="stable")]
                sc = c[order]
                hi = np.clip(np.searchsorted(sc, p), 0, sc.size - 1)
                lo = np.clip(hi - 1, 0, sc.size - 1)
                near = np.where(np.abs(sc[lo] - p) <= np.abs(sc[hi] - p), lo, hi)
                match = (p >= 0) & (np.abs(sc[near] - p) <= self.sync_ns)
                for i in np.flatnonzero(match):
                    key = (topic, int(order[near[i]]))
                    wanted[key].append(int(i))
                    self._needs[int(i)].add(key)
        return wanted

    def __iter__(self) -> Iterator[RecordedFrame]:
        with self._open() as reader:
            state = self._first_pass(reader)
            wanted = self._partners(state["stamps"])
            primary = self.roles[self.primary][0]
            secondary = {
                t: r
                for r in ("color", "object_ids", "link_ids", "robot_mask")
                for t in self.roles.get(r, [])
            }
            conns = [c for c in reader.connections if c.topic == primary or c.topic in secondary]
            counters: dict[str, int] = defaultdict(int)
            held: dict[tuple[str, int], Any] = {}
            pending: dict[int, Any] = {}
            for conn, raw in self._messages(reader, conns):
                topic = conn.topic
                k = counters[topic]
                counters[topic] += 1
                if topic == primary:
                    pending[k] = (raw, conn.msgtype)
                elif (topic, k) in wanted:
                    held[(topic, k)] = (raw, conn.msgtype)
                else:
                    continue
                ready = [
                    i for i in sorted(pending) if all(n in held for n in self._needs.get(i, ()))
                ]
                for i in ready:
                    frame = self._assemble(reader, state, i, pending.pop(i), held, secondary)
                    for key in self._needs.get(i, set()):
                        users = wanted[key]
                        users.remove(i)
                        if not users:
                            held.pop(key, None)
                    if frame is not None:
                        yield frame
            for i in sorted(pending):  # partners announced but never read back
                self._skip(i, None, f"{primary}[{i}]: its colour / ground-truth image is missing")

    def _assemble(
        self,
        reader: Any,
        state: dict[str, Any],
        i: int,
        item: tuple[bytes, str],
        held: dict[tuple[str, int], Any],
        secondary: dict[str, str],
    ) -> RecordedFrame | None:
        primary = self.roles[self.primary][0]
        stamp = None
        try:
            msg = reader.deserialize(*item)
            stamp = stamp_ns(msg.header)
            images: dict[str, Any] = {}
            for topic, j in self._needs.get(i, set()):
                images[secondary[topic]] = reader.deserialize(*held[(topic, j)])
            k = state["info"].at(stamp) or (
                state["info"].values[0] if state["info"].values else None
            )
            if k is None and self.primary == "depth":
                raise ValueError("no CameraInfo message")
            age = self.sync_ns
            joints = [v for v in (lat.at(stamp, age) for lat in state["joints"].values()) if v]
            pads = {n: lat.at(stamp, age) for n, lat in state["tactile"].items()}
            return frame_from_messages(
                msg,
                k,
                color=images.get("color"),
                world_T_camera=self._pose(state["tf"], msg.header.frame_id.lstrip("/"), stamp),
                joints=joints,
                tactile={n: r for n, r in pads.items() if r is not None},
                ground_truth=self._ground_truth(state["tf"], stamp),
                object_ids=images.get("object_ids"),
                link_ids=images.get("link_ids"),
                robot_mask=images.get("robot_mask"),
                index=i,
            )
        except Exception as exc:  # any bad message: this frame is skipped, the rest go on
            self._skip(i, stamp, f"{primary}[{i}]: {type(exc).__name__}: {exc}")
            return None

    def _pose(self, tf: TransformBuffer, frame: str, stamp: int) -> NDArray[np.float64]:
        if frame not in tf.frames:
            note = f"no TF for the camera frame {frame!r}: poses are in the camera frame"
            if note not in self.notes:
                self.notes.append(note)
            return np.eye(4)
        world = self.world_frame or tf.root(frame)
        return tf.lookup(world, frame, stamp)

    def _ground_truth(self, tf: TransformBuffer, stamp: int) -> dict[str, NDArray[np.float64]]:
        out = {}
        for f in sorted(tf.frames):
            if f.startswith(GT_PREFIX):
                try:
                    out[f[len(GT_PREFIX) :]] = tf.lookup(self.world_frame or tf.root(f), f, stamp)
                except LookupError:
                    pass
        return out


class BagWriter:
    """Writes :class:`RecordedFrame` s as a ROS 1 (``.bag``) or ROS 2 (folder) bag.

    Per frame: ``/tf`` (world -> camera, and the ground-truth links), the colour and depth
    images, CameraInfo, optionally an organised coloured PointCloud2 of the depth, joint
    states, one tactile cloud per pad and the ground-truth label images, all stamped with
    the frame's time.

    Parameters
    ----------
    path : str or Path
        Must not exist. ``*.bag`` writes ROS 1, anything else a ROS 2 bag folder.
    depth_encoding : {"64FC1", "32FC1", "16UC1"}
        ``64FC1`` (default) keeps the depth exact.
    cloud : bool
        Also write ``/camera/depth/points`` (float32 x, y, z, packed rgb) beside the images.
        A frame that holds only a cloud (no image) is always written as that topic, an
        unorganised cloud in the camera frame (and CameraInfo only if it has intrinsics).
    storage : {"sqlite3", "mcap"}
        A ROS 2 bag's storage (``.db3`` files, the default before ROS 2 Iron, or ``.mcap``).
    """

    def __init__(
        self,
        path: str | Path,
        *,
        depth_encoding: str = "64FC1",
        cloud: bool = False,
        storage: str = "sqlite3",
    ) -> None:
        try:
            from rosbags.rosbag1 import Writer as Writer1
            from rosbags.rosbag2 import Writer as Writer2
        except ImportError:
            raise ImportError(
                "writing ROS bags needs the 'ros' extra: pip install 'artreg[ros]' (or rosbags)"
            ) from None
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"path: {self.path} exists already")
        if depth_encoding not in ("64FC1", "32FC1", "16UC1"):
            raise ValueError(
                f"depth_encoding must be 64FC1, 32FC1 or 16UC1, got {depth_encoding!r}"
            )
        if storage not in ("sqlite3", "mcap"):
            raise ValueError(f"storage must be 'sqlite3' or 'mcap', got {storage!r}")
        self.ros_version = 1 if self.path.suffix == ".bag" else 2
        self.factory = MessageFactory(self.ros_version)
        self.depth_encoding, self.cloud = depth_encoding, bool(cloud)
        if self.ros_version == 1:
            self._writer: Any = Writer1(self.path)
        else:
            from rosbags.rosbag2 import StoragePlugin

            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            self._writer = Writer2(self.path, version=9, storage_plugin=plugin)
        self._writer.open()
        self._conns: dict[str, Any] = {}
        self.frames = 0

    def _put(self, topic: str, msg: Any, stamp: int) -> None:
        if topic not in self._conns:
            self._conns[topic] = self._writer.add_connection(
                topic, msg.__msgtype__, typestore=self.factory.store
            )
        self._writer.write(self._conns[topic], stamp, self.factory.serialize(msg))

    def write(self, frame: RecordedFrame) -> None:
        """Write one frame's messages."""
        if not isinstance(frame, RecordedFrame):
            raise TypeError(f"frame must be a RecordedFrame, got {type(frame).__name__}")
        f, t = self.factory, round(frame.timestamp * 1e9)
        tfs = [transform_stamped(WORLD_FRAME, CAMERA_FRAME, frame.world_T_camera, t, f)]
        tfs += [
            transform_stamped(WORLD_FRAME, GT_PREFIX + k, T, t, f)
            for k, T in frame.ground_truth.items()
        ]
        self._put(TOPICS["tf"], f.make(TF, transforms=tfs), t)
        if frame.intrinsics is not None:
            info = camera_info_from_intrinsics(
                frame.intrinsics, frame_id=CAMERA_FRAME, stamp_ns=t, factory=f
            )
            self._put(TOPICS["info"], info, t)
        if frame.has_image:
            self._write_images(frame, t)
        else:
            assert frame.points is not None  # a frame has an image or a cloud
            msg = pointcloud2_from_arrays(
                frame.points, frame.point_colors, frame_id=CAMERA_FRAME, stamp_ns=t, factory=f
            )
            self._put(TOPICS["cloud"], msg, t)
        self._write_state(frame, t)
        self.frames += 1

    def _write_images(self, frame: RecordedFrame, t: int) -> None:
        """The colour and depth images (and with ``cloud`` their organised cloud)."""
        f, rgb, depth = self.factory, frame.rgb, frame.depth
        assert rgb is not None and depth is not None
        self._put(
            TOPICS["color"], image_from_rgb(rgb, frame_id=CAMERA_FRAME, stamp_ns=t, factory=f), t
        )
        msg = image_from_depth(
            depth, frame_id=CAMERA_FRAME, stamp_ns=t, encoding=self.depth_encoding, factory=f
        )
        self._put(TOPICS["depth"], msg, t)
        if self.cloud and frame.intrinsics is not None:
            self._put(TOPICS["cloud"], _organised_cloud(depth, rgb, frame.intrinsics, t, f), t)

    def _write_state(self, frame: RecordedFrame, t: int) -> None:
        """What a frame carries beside the camera: joints, tactile pads, masks."""
        f = self.factory
        if frame.joint_names:
            js = joint_state_from_arrays(
                frame.joint_names, frame.joint_positions, stamp_ns=t, factory=f
            )
            self._put(TOPICS["joints"], js, t)
        for name, reading in zip(frame.tactile_names, frame.tactile, strict=True):
            pad = tactile_to_pointcloud2(reading, frame_id=WORLD_FRAME, stamp_ns=t, factory=f)
            self._put(TOPICS["tactile"] + name, pad, t)
        if frame.robot_mask is not None:
            mask = frame.robot_mask.astype(np.uint8) * 255
            img = _mono8(mask, CAMERA_FRAME, t, f)
            self._put(TOPICS["robot_mask"], img, t)
        for role in ("object_ids", "link_ids"):
            labels = getattr(frame, role)
            if labels is not None:
                self._put(
                    TOPICS[role],
                    image_from_labels(labels, frame_id=CAMERA_FRAME, stamp_ns=t, factory=f),
                    t,
                )

    def close(self) -> None:
        """Finish the bag (writes its index / metadata)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _mono8(px: Any, frame_id: str, stamp: int, f: MessageFactory) -> Any:
    h, w = px.shape
    return f.make(
        IMAGE,
        header=f.header(stamp, frame_id),
        height=h,
        width=w,
        encoding="mono8",
        is_bigendian=0,
        step=w,
        data=np.ascontiguousarray(px, np.uint8).reshape(-1).copy(),
    )


def _organised_cloud(depth: Any, rgb: Any, k: Any, stamp: int, f: MessageFactory) -> Any:
    """The depth image as an organised camera-frame cloud (NaN where depth is invalid)."""
    v, u = np.mgrid[0 : k.height, 0 : k.width].astype(np.float64)
    z = np.where(depth > 0, depth, np.nan)
    pts = np.stack([(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z], axis=-1)
    return pointcloud2_from_arrays(
        pts, rgb / 255.0, frame_id=CAMERA_FRAME, stamp_ns=stamp, factory=f
    )
