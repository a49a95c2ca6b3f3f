"""Plain data that crosses the robot seam: camera frames, clouds, meshes, arm and tactile state.

Pure numpy: a real robot driver fills these exactly as the simulator does (paper Sec. 4.1:
an eye-in-hand RGB-D camera, 3-axis taxel arrays on the second arm's fingers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # open3d is the `perception` extra; only `to_open3d` needs it
    import open3d

__all__ = [
    "ArmState",
    "CameraIntrinsics",
    "Mesh",
    "MoveResult",
    "PointCloud",
    "RGBDFrame",
    "TactileReading",
    "as_pose",
]


def _array(value: Any, name: str, shape: tuple[int | None, ...], dtype: Any) -> NDArray[Any]:
    """Return a C-contiguous copy of `value` with `dtype`, checking its shape (None = any)."""
    try:
        arr = np.array(value, dtype=dtype, copy=True, order="C")
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be array-like of {np.dtype(dtype).name}: {exc}") from None
    ok = arr.ndim == len(shape) and all(
        s is None or s == n for s, n in zip(shape, arr.shape, strict=False)
    )
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def as_pose(value: Any, name: str) -> NDArray[np.float64]:
    """A checked float64 copy of a 4x4 rigid transform; errors name the argument `name`.

    Raises ValueError unless the last row is [0, 0, 0, 1] and the rotation block is
    orthonormal with determinant +1 (tolerance 1e-6).
    """
    T = _array(value, name, (4, 4), np.float64)
    R = T[:3, :3]
    # Plain max-abs tests: np.allclose costs ~10x more, and arms check poses at 60 Hz.
    if np.abs(T[3] - _LAST_ROW).max() > 1e-9:
        raise ValueError(f"{name} must have last row [0, 0, 0, 1]")
    r = R.tolist()  # the 3x3 determinant by hand: np.cross / np.linalg.det cost ~100 us
    det = (
        r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
    )
    if np.abs(R.T @ R - _I3).max() > 1e-6 or det <= 0:
        raise ValueError(f"{name} must hold a rotation (orthonormal, det +1, tol 1e-6)")
    return T


_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
_I3 = np.eye(3)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics, OpenCV convention: pixel (col u, row v) has its centre at (u, v).

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v <= 0:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        for name in ("fx", "fy", "cx", "cy"):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
                raise TypeError(f"{name} must be a finite number, got {v!r}")
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError("fx and fy must be positive")

    @property
    def matrix(self) -> NDArray[np.float64]:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, factor: float) -> CameraIntrinsics:
        """The same field of view at `factor` times the resolution (e.g. 0.25 for fast tests)."""
        if not factor > 0:
            raise ValueError(f"factor must be positive, got {factor!r}")
        w, h = round(self.width * factor), round(self.height * factor)
        sx, sy = w / self.width, h / self.height
        # Pixel centres sit at integers, so the principal point scales about -0.5.
        return CameraIntrinsics(
            w, h, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5
        )


@dataclass(frozen=True, eq=False)
class PointCloud:
    """A coloured cloud in the world frame, remembering the pixel each point came from.

    Attributes
    ----------
    points : (N, 3) float64
        World-frame positions, metres.
    colors : (N, 3) float64
        RGB in [0, 1].
    pixels : (N, 2) int64
        (row, col) of each point in the frame it was taken from.
    """

    points: NDArray[np.float64]
    colors: NDArray[np.float64]
    pixels: NDArray[np.int64]

    def __post_init__(self) -> None:
        pts = _array(self.points, "points", (None, 3), np.float64)
        n = len(pts)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "colors", _array(self.colors, "colors", (n, 3), np.float64))
        object.__setattr__(self, "pixels", _array(self.pixels, "pixels", (n, 2), np.int64))

    def __len__(self) -> int:
        return len(self.points)

    def to_open3d(self) -> open3d.geometry.PointCloud:
        """Return an ``open3d.geometry.PointCloud`` with points and colours (needs open3d)."""
        import open3d as o3d

        pcd = o3d.geometry.PointCloud()
        pcd.points = o3d.utility.Vector3dVector(self.points)
        pcd.colors = o3d.utility.Vector3dVector(self.colors)
        return pcd


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One RGB-D image, registered: `rgb` and `depth` share `intrinsics`.

    Sensors' raw depth (uint16 millimetres) goes through :meth:`from_depth_image`, Open3D's
    ``RGBDImage`` through :meth:`from_open3d`; the constructor takes metres and refuses an
    integer depth image (raw units read as metres would be off by the depth scale).

    Attributes
    ----------
    rgb : (H, W, 3) uint8
    depth : (H, W) float64
        Metric depth along the optical axis (camera z), metres; 0.0 where invalid. Any
        float dtype is read as float64.
    intrinsics : CameraIntrinsics
    world_T_camera : (4, 4) float64
        Camera pose; camera frame x right, y down, z forward (OpenCV).
    timestamp : float
        Seconds (simulated time in ``artreg.sim``).

    A frame carries only what a real camera gives. The simulator's ground truth of a frame
    (which body and link each pixel shows) is a separate channel for benchmarks and trial
    scoring: :meth:`artreg.sim.SimCamera.truth`.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float64]
    intrinsics: CameraIntrinsics
    world_T_camera: NDArray[np.float64]
    timestamp: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise TypeError("intrinsics must be a CameraIntrinsics")
        h, w = self.intrinsics.height, self.intrinsics.width
        rgb = np.asarray(self.rgb)
        if rgb.dtype != np.uint8:
            raise TypeError(f"rgb must be uint8, got {rgb.dtype}")
        object.__setattr__(self, "rgb", _array(rgb, "rgb", (h, w, 3), np.uint8))
        raw = np.asarray(self.depth)
        if raw.dtype.kind in "iu":
            raise TypeError(
                f"depth has dtype {raw.dtype} (raw sensor units?): give metres, or use "
                "RGBDFrame.from_depth_image(rgb, depth, intrinsics, world_T_camera, "
                "depth_scale=1000.0) for millimetres (metres = raw / depth_scale)"
            )
        depth = _array(raw, "depth", (h, w), np.float64)
        if np.any(depth < 0):
            raise ValueError("depth must be >= 0 (0 marks invalid pixels)")
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "world_T_camera", as_pose(self.world_T_camera, "world_T_camera"))
        object.__setattr__(self, "timestamp", float(self.timestamp))

    @classmethod
    def from_depth_image(
        cls,
        rgb: Any,
        depth: Any,
        intrinsics: CameraIntrinsics,
        world_T_camera: Any,
        *,
        depth_scale: float = 1000.0,
        timestamp: float = 0.0,
    ) -> RGBDFrame:
        """A frame from a sensor's depth image in its own units (ROS / Open3D convention).

        Parameters
        ----------
        rgb : (H, W, 3) uint8
        depth : (H, W) array of any real dtype
            Raw depth, e.g. uint16 millimetres (ROS ``16UC1``, Kinect, RealSense). Pixels
            that are 0, negative or not finite are invalid.
        intrinsics : CameraIntrinsics
        world_T_camera : (4, 4)
        depth_scale : float
            Raw units per metre: metres = raw / depth_scale (1000 for millimetres, 1 for
            depth already in metres).
        timestamp : float

        Raises
        ------
        TypeError, ValueError
            A bad dtype, shape or scale; the message names the argument.
        """
        if isinstance(depth_scale, bool) or not isinstance(depth_scale, int | float):
            raise TypeError(f"depth_scale must be a number, got {type(depth_scale).__name__}")
        if not (math.isfinite(depth_scale) and depth_scale > 0):
            raise ValueError(f"depth_scale must be finite and > 0, got {depth_scale!r}")
        raw = np.asarray(depth)
        if raw.dtype.kind not in "fiu":
            raise TypeError(f"depth must be an array of real numbers, got dtype {raw.dtype}")
        metres = raw.astype(np.float64) / float(depth_scale)
        metres[~np.isfinite(metres) | (metres < 0)] = 0.0
        return cls(np.asarray(rgb), metres, intrinsics, world_T_camera, float(timestamp))

    @classmethod
    def from_open3d(
        cls,
        rgbd: Any,
        intrinsic: Any,
        world_T_camera: Any,
        *,
        depth_scale: float = 1000.0,
        timestamp: float = 0.0,
    ) -> RGBDFrame:
        """A frame from an Open3D RGB-D image (legacy or tensor; open3d is not imported).

        Parameters
        ----------
        rgbd : open3d.geometry.RGBDImage or open3d.t.geometry.RGBDImage
            Its depth in metres (float, what ``create_from_color_and_depth`` makes) or in raw
            units (integer, divided by `depth_scale`); its colour RGB (uint8, or float in
            [0, 1]) or the intensity that ``convert_rgb_to_intensity`` leaves (grey).
        intrinsic : open3d.camera.PinholeCameraIntrinsic, CameraIntrinsics or (3, 3) matrix
            The camera matrix (a bare matrix takes the image's size).
        world_T_camera : (4, 4)
            The camera's pose: the inverse of the ``extrinsic`` Open3D's
            ``PointCloud.create_from_rgbd_image`` takes.
        depth_scale : float
            Raw units per metre, for an integer depth image only.
        timestamp : float
        """
        colour, depth = (
            (rgbd.color.as_tensor().cpu().numpy(), rgbd.depth.as_tensor().cpu().numpy())
            if hasattr(rgbd.depth, "as_tensor")
            else (np.asarray(rgbd.color), np.asarray(rgbd.depth))
        )
        depth = depth.reshape(depth.shape[:2])
        h, w = depth.shape
        if colour.ndim == 3 and colour.shape[2] == 1:
            colour = colour[..., 0]
        if colour.ndim == 2:  # intensity: grey
            colour = np.repeat(colour[..., None], 3, axis=2)
        if colour.dtype != np.uint8:
            colour = np.clip(np.rint(np.asarray(colour, np.float64) * 255.0), 0, 255)
            colour = colour.astype(np.uint8)
        if isinstance(intrinsic, CameraIntrinsics):
            k = intrinsic
        else:
            matrix = np.asarray(
                intrinsic.intrinsic_matrix
                if hasattr(intrinsic, "intrinsic_matrix")
                else (intrinsic.cpu().numpy() if hasattr(intrinsic, "cpu") else intrinsic),
                dtype=np.float64,
            )
            if matrix.shape != (3, 3):
                raise ValueError(f"intrinsic must be a 3x3 camera matrix, got {matrix.shape}")
            size = (getattr(intrinsic, "width", w), getattr(intrinsic, "height", h))
            k = CameraIntrinsics(
                int(size[0]), int(size[1]), matrix[0, 0], matrix[1, 1], matrix[0, 2], matrix[1, 2]
            )
        scale = depth_scale if depth.dtype.kind in "iu" else 1.0
        return cls.from_depth_image(
            colour, depth, k, world_T_camera, depth_scale=scale, timestamp=timestamp
        )

    def camera_points(self, stride: int = 1) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Back-project the valid pixels into the camera frame.

        Parameters
        ----------
        stride : int
            Take every `stride`-th row and column.

        Returns
        -------
        points : (N, 3) float64
            Camera-frame points of the pixels with depth > 0.
        pixels : (N, 2) int64
            Their (row, col).
        """
        if not isinstance(stride, (int, np.integer)) or isinstance(stride, bool) or stride < 1:
            raise ValueError(f"stride must be a positive int, got {stride!r}")
        k = self.intrinsics
        rows, cols = np.nonzero(self.depth[::stride, ::stride] > 0)
        rows, cols = rows * stride, cols * stride
        z = self.depth[rows, cols]
        pts = np.stack([(cols - k.cx) / k.fx * z, (rows - k.cy) / k.fy * z, z], axis=1)
        return pts, np.stack([rows, cols], axis=1).astype(np.int64)

    def to_point_cloud(self, stride: int = 1) -> PointCloud:
        """The valid pixels as a coloured world-frame cloud.

        Parameters
        ----------
        stride : int
            Take every `stride`-th row and column (1 = all pixels).
        """
        pts, pix = self.camera_points(stride)
        T = self.world_T_camera
        world = pts @ T[:3, :3].T + T[:3, 3]
        colors = self.rgb[pix[:, 0], pix[:, 1]].astype(np.float64) / 255.0
        return PointCloud(world, colors, pix)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh: `vertices` (V, 3) float64 (frame stated where used), `faces` (F, 3)."""

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]

    def __post_init__(self) -> None:
        v = _array(self.vertices, "vertices", (None, 3), np.float64)
        f = _array(self.faces, "faces", (None, 3), np.int64)
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError("faces must index into vertices")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)

    def transformed(self, T: NDArray[np.float64]) -> Mesh:
        """This mesh with its vertices mapped by the 4x4 transform `T` (faces shared)."""
        T = as_pose(T, "T")
        # Both arrays are already checked: skip re-validating (arms pose ~20k vertices a call).
        out = object.__new__(Mesh)
        object.__setattr__(out, "vertices", self.vertices @ T[:3, :3].T + T[:3, 3])
        object.__setattr__(out, "faces", self.faces)
        return out


@dataclass(frozen=True, eq=False)
class ArmState:
    """Joint state and posed geometry of an arm at one instant.

    Attributes
    ----------
    name : str
    joint_positions : (J,) float64
        Radians (revolute) or metres (prismatic: the gripper fingers).
    link_poses : list of (4, 4) float64
        World pose of each link's collision frame, aligned with `link_meshes`.
    link_meshes : list of Mesh
        Collision meshes already posed in the world frame (for masking the robot out of clouds).
    world_T_ee : (4, 4) float64
        The end-effector (tool) frame.
    """

    name: str
    joint_positions: NDArray[np.float64]
    link_poses: list[NDArray[np.float64]]
    link_meshes: list[Mesh]
    world_T_ee: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))


@dataclass(frozen=True, eq=False)
class TactileReading:
    """One read of a taxel array (paper Sec. 4.1: 3-axis force per sensing point).

    Attributes
    ----------
    timestamp : float
    positions : (T, 3) float64
        World position of each taxel centre (on the pad's sensing face).
    normals : (T, 3) float64
        World outward normal of the pad at each taxel (pointing into what it touches).
    forces : (T, 3) float64
        Force the touched object exerts on each taxel, newtons, in the pad frame:
        (normal, shear1, shear2); normal > 0 means pressing.
    in_contact : bool
        True when the total normal force exceeds the sensor's threshold.
    """

    timestamp: float
    positions: NDArray[np.float64]
    normals: NDArray[np.float64]
    forces: NDArray[np.float64]
    in_contact: bool

    def contact_points(self, min_force: float = 0.05) -> NDArray[np.float64]:
        """World positions of the taxels pressed with at least `min_force` newtons (K, 3)."""
        return self.positions[self.forces[:, 0] >= min_force]


@dataclass(frozen=True)
class MoveResult:
    """Outcome of a Cartesian move.

    Attributes
    ----------
    reached : bool
        The target was reached (within the arm's tolerance) without a stop.
    stopped_by : str or None
        Name of the stop condition that ended the move early, or None.
    world_T_ee : (4, 4) float64
        End-effector pose at the end of the move.
    distance : float
        Straight-line distance travelled by the end effector, metres.
    duration : float
        Time the move took, seconds.
    """

    reached: bool
    stopped_by: str | None
    world_T_ee: NDArray[np.float64]
    distance: float
    duration: float
