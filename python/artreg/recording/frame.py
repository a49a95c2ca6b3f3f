"""One recorded sensor frame: what a recording folder and a ROS bag both turn into.

Pure numpy (the ``artreg.robots`` types): no simulator, no ROS. Every array given is copied,
so a frame never shares memory with what its caller passed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg.robots.types import CameraIntrinsics, RGBDFrame, TactileReading, as_pose

__all__ = ["RecordedFrame", "project_points"]

Array = NDArray[np.float64]


def _copy(value: Any, name: str, shape: tuple[int | None, ...], dtype: Any) -> NDArray[Any]:
    """A C-contiguous copy of `value` as `dtype` with `shape` (None = any); finite floats."""
    try:
        arr = np.array(value, dtype=dtype, copy=True, order="C")
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be array-like of {np.dtype(dtype).name}: {exc}") from None
    if arr.ndim != len(shape) or any(
        s is not None and s != n for s, n in zip(shape, arr.shape, strict=False)
    ):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


@dataclass(frozen=True, eq=False)
class RecordedFrame:
    """A camera frame with what was measured beside it at the same instant.

    A frame holds an RGB-D image (``rgb``, ``depth``, ``intrinsics``) or a cloud (``points``,
    optionally ``point_colors``), or both; :meth:`to_rgbd` gives the segmentation's input.

    Attributes
    ----------
    timestamp : float
        Seconds.
    world_T_camera : (4, 4) float64
        Camera pose, OpenCV axes (x right, y down, z forward).
    intrinsics : CameraIntrinsics or None
        Needed for ``rgb`` / ``depth``, and for :meth:`to_rgbd` of a cloud.
    rgb : (H, W, 3) uint8 or None
    depth : (H, W) float64 or None
        Metres along the optical axis; 0.0 where invalid.
    points : (N, 3) float64 or None
        A cloud in the camera frame (finite points only).
    point_colors : (N, 3) float64 or None
        RGB in [0, 1] of each point.
    tactile : tuple of TactileReading
        One reading per pad (world frame), named by ``tactile_names``.
    tactile_names : tuple of str
    joint_names : tuple of str
        Joint names, e.g. ``"tactile/panda_joint1"``.
    joint_positions : (J,) float64
        Radians or metres, aligned with ``joint_names``.
    ground_truth : mapping of str to (4, 4) float64
        Simulator truth, ``"<body id>:<link index>"`` -> ``world_T_link``; empty on a robot.
    object_ids, link_ids : (H, W) int32 or None
        Simulator ground-truth masks (see ``RGBDFrame``).
    robot_mask : (H, W) bool or None
        Pixels on the robot, as the recorder knew them (the simulator from its body ids; a
        robot from its posed link meshes, e.g. ``artreg.perception.robot_points_mask``);
        :meth:`to_rgbd` leaves them out (depth 0), so replay needs no robot model.
    index : int
        Position in its recording (set by readers; -1 for a frame not read from one).
    """

    timestamp: float
    world_T_camera: Array
    intrinsics: CameraIntrinsics | None = None
    rgb: NDArray[np.uint8] | None = None
    depth: Array | None = None
    points: Array | None = None
    point_colors: Array | None = None
    tactile: tuple[TactileReading, ...] = ()
    tactile_names: tuple[str, ...] = ()
    joint_names: tuple[str, ...] = ()
    joint_positions: Array = field(default_factory=lambda: np.zeros(0))
    ground_truth: Mapping[str, Array] = field(default_factory=dict)
    object_ids: NDArray[np.int32] | None = None
    link_ids: NDArray[np.int32] | None = None
    robot_mask: NDArray[np.bool_] | None = None
    index: int = -1

    def __post_init__(self) -> None:
        s = object.__setattr__
        if isinstance(self.timestamp, bool) or not isinstance(
            self.timestamp, (int, float, np.integer, np.floating)
        ):
            raise TypeError(f"timestamp must be a number, got {type(self.timestamp).__name__}")
        if not np.isfinite(self.timestamp):
            raise ValueError("timestamp must be finite")
        s(self, "timestamp", float(self.timestamp))
        s(self, "world_T_camera", as_pose(self.world_T_camera, "world_T_camera"))
        if self.intrinsics is not None and not isinstance(self.intrinsics, CameraIntrinsics):
            raise TypeError("intrinsics must be a CameraIntrinsics or None")
        has_image = self.rgb is not None or self.depth is not None
        if has_image:
            if self.rgb is None or self.depth is None or self.intrinsics is None:
                raise ValueError("rgb, depth and intrinsics must be given together")
            h, w = self.intrinsics.height, self.intrinsics.width
            if np.asarray(self.rgb).dtype != np.uint8:
                raise TypeError(f"rgb must be uint8, got {np.asarray(self.rgb).dtype}")
            s(self, "rgb", _copy(self.rgb, "rgb", (h, w, 3), np.uint8))
            depth = _copy(self.depth, "depth", (h, w), np.float64)
            if np.any(depth < 0):
                raise ValueError("depth must be >= 0 (0 marks invalid pixels)")
            s(self, "depth", depth)
        if self.points is not None:
            s(self, "points", _copy(self.points, "points", (None, 3), np.float64))
            if self.point_colors is not None:
                n = len(self.points)
                s(self, "point_colors", _copy(self.point_colors, "point_colors", (n, 3), float))
        elif self.point_colors is not None:
            raise ValueError("point_colors needs points")
        if not has_image and self.points is None:
            raise ValueError("a frame needs an RGB-D image (rgb, depth, intrinsics) or points")
        tactile = tuple(self.tactile)
        for i, r in enumerate(tactile):
            if not isinstance(r, TactileReading):
                raise TypeError(f"tactile[{i}] must be a TactileReading, got {type(r).__name__}")
        names = tuple(str(n) for n in self.tactile_names) or tuple(
            f"pad{i}" for i in range(len(tactile))
        )
        if len(names) != len(tactile):
            raise ValueError(
                f"tactile_names must name every reading ({len(tactile)}), got {len(names)}"
            )
        s(self, "tactile", tuple(_copy_reading(r, i) for i, r in enumerate(tactile)))
        s(self, "tactile_names", names)
        jn = tuple(str(n) for n in self.joint_names)
        jp = _copy(self.joint_positions, "joint_positions", (len(jn),), np.float64)
        s(self, "joint_names", jn)
        s(self, "joint_positions", jp)
        gt = {
            str(k): as_pose(v, f"ground_truth[{k!r}]") for k, v in dict(self.ground_truth).items()
        }
        s(self, "ground_truth", gt)
        for name, dtype in (("object_ids", np.int32), ("link_ids", np.int32), ("robot_mask", bool)):
            v = getattr(self, name)
            if v is not None:
                if self.intrinsics is None:
                    raise ValueError(f"{name} needs intrinsics")
                k = self.intrinsics
                if name == "robot_mask" and np.asarray(v).dtype != np.bool_:
                    raise TypeError(f"robot_mask must be bool, got {np.asarray(v).dtype}")
                s(self, name, _copy(v, name, (k.height, k.width), dtype))
        # Frozen all the way down: what a frame hands out (to writers, trackers) cannot
        # change it.
        for name in (
            "world_T_camera",
            "rgb",
            "depth",
            "points",
            "point_colors",
            "joint_positions",
            "object_ids",
            "link_ids",
            "robot_mask",
        ):
            v = getattr(self, name)
            if v is not None:
                v.flags.writeable = False
        for v in self.ground_truth.values():
            v.flags.writeable = False

    @property
    def has_image(self) -> bool:
        """Whether the frame holds an RGB-D image (else only a cloud)."""
        return self.depth is not None

    def contact_points(self, min_force: float = 0.05) -> Array:
        """World positions of every pad's taxels pressed with at least `min_force` N, (K, 3)."""
        if not self.tactile:
            return np.zeros((0, 3))
        return np.concatenate([r.contact_points(min_force) for r in self.tactile])

    def to_rgbd(self) -> RGBDFrame:
        """The frame as an :class:`~artreg.robots.RGBDFrame` (what segmentation reads).

        A cloud-only frame is projected through ``intrinsics`` (nearest point per pixel,
        grey where it has no colours); the ground-truth masks come along when present, and
        the pixels of ``robot_mask`` get depth 0 (invalid: not segmented).

        Raises
        ------
        ValueError
            A cloud-only frame without intrinsics.
        """
        if self.depth is not None and self.rgb is not None:
            rgb, depth = self.rgb, self.depth
        else:
            if self.intrinsics is None:
                raise ValueError(
                    "intrinsics: a cloud-only frame needs camera intrinsics to become an image"
                )
            assert self.points is not None
            rgb, depth = project_points(self.points, self.point_colors, self.intrinsics)
        if self.robot_mask is not None:
            depth = np.where(self.robot_mask, 0.0, depth)
        assert self.intrinsics is not None  # checked with the image, or above
        return RGBDFrame(
            rgb=rgb,
            depth=depth,
            intrinsics=self.intrinsics,
            world_T_camera=self.world_T_camera,
            timestamp=self.timestamp,
        )


def _copy_reading(r: TactileReading, i: int) -> TactileReading:
    pos = _copy(r.positions, f"tactile[{i}].positions", (None, 3), np.float64)
    n = len(pos)
    return TactileReading(
        timestamp=float(r.timestamp),
        positions=pos,
        normals=_copy(r.normals, f"tactile[{i}].normals", (n, 3), np.float64),
        forces=_copy(r.forces, f"tactile[{i}].forces", (n, 3), np.float64),
        in_contact=bool(r.in_contact),
    )


def project_points(
    points: Array, colors: Array | None, intrinsics: CameraIntrinsics
) -> tuple[NDArray[np.uint8], Array]:
    """Render a camera-frame cloud into an image: nearest point per pixel.

    Parameters
    ----------
    points : (N, 3) float64
        Camera frame (OpenCV axes); points behind the camera or outside the image are left out.
    colors : (N, 3) float64 in [0, 1], or None
        None gives grey (128) pixels.
    intrinsics : CameraIntrinsics

    Returns
    -------
    rgb : (H, W, 3) uint8
    depth : (H, W) float64
        0.0 where no point falls.
    """
    k = intrinsics
    pts = np.asarray(points, dtype=np.float64)
    z = pts[:, 2]
    front = z > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.rint(k.fx * pts[:, 0] / z + k.cx)
        v = np.rint(k.fy * pts[:, 1] / z + k.cy)
    ok = front & (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
    idx = np.flatnonzero(ok)
    flat = v[idx].astype(np.int64) * k.width + u[idx].astype(np.int64)
    # Nearest first, then the first occurrence of each pixel wins: a z-buffer without a loop.
    order = np.lexsort((z[idx], flat))
    flat, idx = flat[order], idx[order]
    first = np.r_[True, flat[1:] != flat[:-1]]
    flat, idx = flat[first], idx[first]
    depth = np.zeros(k.height * k.width)
    depth[flat] = z[idx]
    rgb = np.full((k.height * k.width, 3), 128, dtype=np.uint8)
    if colors is not None:
        c = np.asarray(colors, dtype=np.float64)[idx]
        rgb[flat] = np.clip(np.rint(c * 255.0), 0, 255).astype(np.uint8)
    return rgb.reshape(k.height, k.width, 3), depth.reshape(k.height, k.width)
