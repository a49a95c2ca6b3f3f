"""TF and poses: ``geometry_msgs/Transform`` <-> 4x4 matrices, a small TF buffer, and the
tracker's pose and covariance in ROS conventions.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import se3
from artreg.robots.types import as_pose
from artreg.ros.messages import MessageFactory, stamp_ns

__all__ = [
    "TransformBuffer",
    "covariance_to_ros",
    "matrix_from_transform",
    "pose_to_ros",
    "transform_from_matrix",
    "transform_stamped",
]

Array = NDArray[np.float64]


def matrix_from_transform(msg: Any) -> Array:
    """4x4 matrix of a ``geometry_msgs/Transform`` (or ``Pose``: position / orientation)."""
    t = msg.translation if hasattr(msg, "translation") else msg.position
    q = msg.rotation if hasattr(msg, "rotation") else msg.orientation
    T = np.eye(4)
    T[:3, :3] = se3.from_quaternion([q.x, q.y, q.z, q.w])
    T[:3, 3] = t.x, t.y, t.z
    return T


def pose_to_ros(world_T_part: ArrayLike) -> tuple[Array, Array]:
    """Position (3,) and unit quaternion ``[x, y, z, w]`` (4,) of a 4x4 pose."""
    T = as_pose(world_T_part, "world_T_part")
    return T[:3, 3].copy(), se3.to_quaternion(T[:3, :3])


def transform_from_matrix(T: ArrayLike, factory: MessageFactory | None = None) -> Any:
    """A ``geometry_msgs/Transform`` of a 4x4 rigid transform."""
    f = factory or MessageFactory(2)
    p, q = pose_to_ros(T)
    return f.make(
        "geometry_msgs/msg/Transform",
        translation=f.make("geometry_msgs/msg/Vector3", x=p[0], y=p[1], z=p[2]),
        rotation=f.make("geometry_msgs/msg/Quaternion", x=q[0], y=q[1], z=q[2], w=q[3]),
    )


def transform_stamped(
    parent: str, child: str, T: ArrayLike, stamp: int, factory: MessageFactory | None = None
) -> Any:
    """A ``geometry_msgs/TransformStamped`` ``parent_T_child`` at `stamp` ns."""
    f = factory or MessageFactory(2)
    return f.make(
        "geometry_msgs/msg/TransformStamped",
        header=f.header(stamp, parent),
        child_frame_id=child,
        transform=transform_from_matrix(T, f),
    )


def covariance_to_ros(world_T_part: ArrayLike, covariance: ArrayLike) -> Array:
    """The tracker's covariance as ``geometry_msgs/PoseWithCovariance`` means it.

    artreg's covariance lives in the right tangent space at the pose, ``(v, w)`` in the part
    frame (``T' = T Exp(xi)``). ROS's is position error in the parent frame and rotation error
    about the parent's fixed axes, in the same (x, y, z, rx, ry, rz) order. To first order
    ``T Exp(xi)`` moves the position by ``R v`` and turns by ``R w`` in the parent frame, so
    the ROS covariance is ``B P B^T`` with ``B = diag(R, R)``.

    Returns
    -------
    (6, 6) float64; ``.ravel()`` gives the message's 36 numbers (row-major).
    """
    T = as_pose(world_T_part, "world_T_part")
    P = np.array(covariance, dtype=np.float64, copy=True)
    if P.shape != (6, 6):
        raise ValueError(f"covariance must have shape (6, 6), got {P.shape}")
    B = np.zeros((6, 6))
    B[:3, :3] = B[3:, 3:] = T[:3, :3]
    return B @ P @ B.T


class TransformBuffer:
    """TF frames over time, looked up without interpolation.

    Each edge (parent -> child) keeps its transforms sorted by stamp; a lookup at time t uses,
    per edge, the latest transform at or before t (static transforms hold at every time).

    Examples
    --------
    >>> buf = TransformBuffer()                       # doctest: +SKIP
    >>> buf.add_message(tf_msg)                       # doctest: +SKIP
    >>> world_T_cam = buf.lookup("world", "camera", t_ns)  # doctest: +SKIP
    """

    def __init__(self) -> None:
        self._parent: dict[str, str] = {}
        self._times: dict[str, list[int]] = {}
        self._poses: dict[str, list[Array]] = {}
        self._static: dict[str, Array] = {}

    @property
    def frames(self) -> set[str]:
        """Every frame seen, parents and children."""
        return set(self._parent) | set(self._parent.values())

    def add(self, parent: str, child: str, parent_T_child: Array, stamp: int, static: bool) -> None:
        """Add one edge transform (4x4)."""
        if self._parent.get(child, parent) != parent:
            # TF forbids two parents; the newer one wins, as tf2 does.
            self._times.pop(child, None)
            self._poses.pop(child, None)
            self._static.pop(child, None)
        self._parent[child] = parent
        if static:
            self._static[child] = parent_T_child
            return
        times = self._times.setdefault(child, [])
        poses = self._poses.setdefault(child, [])
        i = bisect.bisect_right(times, stamp)
        times.insert(i, stamp)
        poses.insert(i, parent_T_child)

    def add_message(self, msg: Any, static: bool = False) -> None:
        """Add every transform of a ``tf2_msgs/TFMessage``."""
        self.add_transforms(msg.transforms, static)

    def add_transforms(self, transforms: Iterable[Any], static: bool = False) -> None:
        """Add ``geometry_msgs/TransformStamped`` messages."""
        for t in transforms:
            parent = t.header.frame_id.lstrip("/")
            child = t.child_frame_id.lstrip("/")
            self.add(parent, child, matrix_from_transform(t.transform), stamp_ns(t.header), static)

    def _edge(self, child: str, stamp: int) -> Array:
        if child in self._static:
            return self._static[child]
        times = self._times[child]
        i = bisect.bisect_right(times, stamp) - 1
        if i < 0:
            raise LookupError(
                f"no transform {self._parent[child]} -> {child} at or before t = {stamp} ns "
                f"(the first is at {times[0]} ns)"
            )
        return self._poses[child][i]

    def _chain(self, frame: str) -> list[str]:
        chain = [frame]
        while chain[-1] in self._parent:
            chain.append(self._parent[chain[-1]])
            if len(chain) > 1000:
                raise LookupError(f"TF has a loop above {frame!r}")
        return chain

    def root(self, frame: str) -> str:
        """The topmost ancestor of `frame`."""
        return self._chain(frame.lstrip("/"))[-1]

    def lookup(self, target: str, source: str, stamp: int) -> Array:
        """``target_T_source`` at `stamp` ns.

        Raises
        ------
        LookupError
            The frames are not connected, or an edge has no transform yet at `stamp`.
        """
        target, source = target.lstrip("/"), source.lstrip("/")
        up_s, up_t = self._chain(source), self._chain(target)
        common = next((f for f in up_s if f in set(up_t)), None)
        if common is None:
            raise LookupError(
                f"frames {target!r} and {source!r} are not connected in TF "
                f"(known frames: {sorted(self.frames)})"
            )

        def to_common(chain: list[str]) -> Array:
            T = np.eye(4)
            for f in chain[: chain.index(common)]:
                T = self._edge(f, stamp) @ T
            return T

        return se3.inverse(to_common(up_t)) @ to_common(up_s)
