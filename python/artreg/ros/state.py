"""``sensor_msgs/JointState`` and tactile pads as messages.

ROS has no standard taxel-array message, so a pad travels as a ``PointCloud2`` in the world
frame, one point per taxel, FLOAT64 fields ``x y z`` (taxel centre), ``normal_x normal_y
normal_z`` (pad normal), ``force_normal force_shear1 force_shear2`` (N, pad frame) and
``in_contact`` (the pad's contact flag, 0 or 1, on every taxel): any ROS tool can show it as a
cloud, and these functions read it back exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.robots.types import TactileReading
from artreg.ros.messages import MessageFactory, stamp_ns
from artreg.ros.pointcloud import pointcloud2_from_arrays, structured_from_pointcloud2

__all__ = [
    "TACTILE_FIELDS",
    "joint_state_from_arrays",
    "joint_state_to_arrays",
    "tactile_from_pointcloud2",
    "tactile_to_pointcloud2",
]

TACTILE_FIELDS = (
    "normal_x",
    "normal_y",
    "normal_z",
    "force_normal",
    "force_shear1",
    "force_shear2",
    "in_contact",
)


def joint_state_to_arrays(msg: Any) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    """Names and positions (J,) of a JointState (velocities and efforts are not used)."""
    names = tuple(str(n) for n in msg.name)
    pos = np.array(msg.position, dtype=np.float64, copy=True).reshape(-1)
    if pos.size != len(names):
        raise ValueError(f"position has {pos.size} entries for {len(names)} joint names")
    return names, pos


def joint_state_from_arrays(
    names: tuple[str, ...] | list[str],
    positions: ArrayLike,
    *,
    stamp_ns: int = 0,
    factory: MessageFactory | None = None,
) -> Any:
    """A JointState with `names` and `positions` (no velocities or efforts)."""
    pos = np.array(positions, dtype=np.float64, copy=True).reshape(-1)
    if pos.size != len(names):
        raise ValueError(f"positions has {pos.size} entries for {len(names)} names")
    f = factory or MessageFactory(2)
    return f.make(
        "sensor_msgs/msg/JointState",
        header=f.header(stamp_ns, ""),
        name=[str(n) for n in names],
        position=pos,
        velocity=np.zeros(0),
        effort=np.zeros(0),
    )


def tactile_to_pointcloud2(
    reading: TactileReading,
    *,
    frame_id: str = "world",
    stamp_ns: int = 0,
    factory: MessageFactory | None = None,
) -> Any:
    """One pad's reading as a PointCloud2 (see the module docstring)."""
    if not isinstance(reading, TactileReading):
        raise TypeError(f"reading must be a TactileReading, got {type(reading).__name__}")
    n = len(reading.positions)
    cols = np.column_stack([reading.normals, reading.forces, np.full(n, float(reading.in_contact))])
    extra: dict[str, ArrayLike] = {name: cols[:, i] for i, name in enumerate(TACTILE_FIELDS)}
    return pointcloud2_from_arrays(
        reading.positions,
        frame_id=frame_id,
        stamp_ns=stamp_ns,
        factory=factory,
        dtype="f8",
        extra=extra,
    )


def tactile_from_pointcloud2(msg: Any) -> TactileReading:
    """A TactileReading from a pad's PointCloud2 (timestamp from its header, seconds)."""
    rec = structured_from_pointcloud2(msg).reshape(-1)
    names = set(rec.dtype.names or ())
    missing = [k for k in ("x", "y", "z", *TACTILE_FIELDS) if k not in names]
    if missing:
        raise ValueError(f"fields: a tactile cloud needs {missing} (it has {sorted(names)})")

    def cols(*keys: str) -> NDArray[np.float64]:
        return np.stack([rec[k] for k in keys], axis=-1).astype(np.float64).reshape(-1, len(keys))

    contact = rec["in_contact"]
    return TactileReading(
        timestamp=stamp_ns(msg.header) / 1e9,
        positions=cols("x", "y", "z"),
        normals=cols("normal_x", "normal_y", "normal_z"),
        forces=cols("force_normal", "force_shear1", "force_shear2"),
        in_contact=bool(contact.size and contact.max() > 0.5),
    )
