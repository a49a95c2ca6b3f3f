"""Simulated RGB-D camera: pybullet's tiny renderer, made metric and exact.

Three details make the cloud agree with ray casts to well under 0.1 mm (docs/architecture.md,
"pybullet facts"): the projection matrix is built from the OpenCV intrinsics; the tiny
renderer samples pixel (u, v) at x_ndc = 2u/W - 1, y_ndc = 1 - 2(v + 1)/H, which the
projection absorbs; and the depth buffer d is linearised as z = f n / (f - (f - n) d).

Depth noise (a time-of-flight sensor like the Azure Kinect, whose depth is independent of
the lighting): per valid pixel, z_noisy = z + N(0, sigma(z)^2) with
sigma(z) = sigma_base + sigma_quad * z^2, independent between pixels and frames, drawn from
the camera's own seeded generator; pixels outside the working range are invalid (0).
Low light (paper Sec. 4.3) darkens the colour image and adds sensor noise to it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from artreg.robots.types import CameraIntrinsics, RGBDFrame, as_pose
from artreg.sim.sensor import KinectNoise

__all__ = [
    "AZURE_KINECT",
    "DepthNoise",
    "FrameTruth",
    "LowLight",
    "SimCamera",
    "projection_matrix",
]

#: Azure-Kinect-like (NFOV depth, ~65 x 51 degrees) at 640 x 480.
AZURE_KINECT = CameraIntrinsics(640, 480, 504.0, 504.0, 319.5, 239.5)

# OpenCV camera (x right, y down, z forward) -> OpenGL camera (x right, y up, z backward).
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class DepthNoise:
    """Depth noise model: sigma(z) = sigma_base + sigma_quad * z^2, Gaussian along the ray.

    Defaults give ~1 mm at 0.7 m (the Azure Kinect's random error is 1-2 mm at this range).
    """

    sigma_base: float = 0.0005
    sigma_quad: float = 0.001

    def __post_init__(self) -> None:
        if not (self.sigma_base >= 0 and self.sigma_quad >= 0):
            raise ValueError("sigma_base and sigma_quad must be >= 0")

    def sigma(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Standard deviation (m) of the depth noise at depth `z` (m)."""
        return self.sigma_base + self.sigma_quad * np.asarray(z) ** 2

    def apply(
        self, depth: NDArray[np.float64], intrinsics: CameraIntrinsics, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """The noisy depth image of the exact `depth` (a new array; 0 = nothing stays 0)."""
        del intrinsics  # independent per pixel
        out = np.array(depth, dtype=np.float64)
        valid = out > 0
        out[valid] += rng.normal(0.0, 1.0, int(valid.sum())) * self.sigma(out[valid])
        return out


@dataclass(frozen=True)
class LowLight:
    """Low-light colour model: rgb' = clip(gain * rgb + N(0, noise^2)), per channel and pixel."""

    gain: float = 0.25
    noise: float = 6.0


@dataclass(frozen=True, eq=False)
class FrameTruth:
    """The simulator's ground truth for one captured frame, kept apart from the frame.

    The pipeline is given :class:`~artreg.robots.RGBDFrame` s, which carry nothing a real
    camera would not; benchmarks and trial scoring ask the camera for this instead
    (:meth:`SimCamera.truth`, :meth:`SimCamera.capture_with_truth`).

    Attributes
    ----------
    timestamp : float
        The frame's timestamp.
    object_ids : (H, W) int32
        Body id per pixel; -1 for nothing and for hidden bodies (the table).
    link_ids : (H, W) int32
        Link index per pixel; -1 for a body's base (and where `object_ids` is -1).
    """

    timestamp: float
    object_ids: NDArray[np.int32]
    link_ids: NDArray[np.int32]


def projection_matrix(k: CameraIntrinsics, near: float, far: float) -> NDArray[np.float64]:
    """OpenGL projection (row-major) that puts pixel (u, v) where the tiny renderer samples it."""
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * k.fx / k.width
    P[0, 2] = 1.0 - 2.0 * k.cx / k.width
    P[1, 1] = 2.0 * k.fy / k.height
    # The renderer samples row v at y_ndc = 1 - 2(v + 1)/H: one row below the pixel centre.
    P[1, 2] = 2.0 * (k.cy + 1.0) / k.height - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return P


class SimCamera:
    """An RGB-D camera in a pybullet world (implements ``artreg.robots.Camera``).

    Built by ``World``: ``world.camera`` rides on the camera arm's wrist, and
    ``world.free_camera(...)`` makes one at a fixed pose.

    Parameters
    ----------
    client : int
        pybullet physics client.
    intrinsics : CameraIntrinsics
    pose : callable returning (4, 4)
        Gives ``world_T_camera`` at capture time (the wrist mount follows the arm).
    rng : numpy.random.Generator
        Source of depth and colour noise.
    noise : DepthNoise, KinectNoise or None
        The depth sensor's model (:class:`DepthNoise`, or :class:`artreg.sim.KinectNoise`
        for edges, grazing angles, flying pixels and quantisation too); None renders exact
        depth.
    low_light : LowLight or None
    clock : callable returning float
        Simulated time for the frame's timestamp.
    hidden_ids : iterable of int
        Bodies reported as -1 in the truth's ``object_ids`` (the table).
    depth_range : (float, float)
        Valid depths in metres; outside it depth is 0 (the Azure Kinect NFOV: 0.25-2.88 m).
    """

    def __init__(
        self,
        client: int,
        intrinsics: CameraIntrinsics,
        pose: Callable[[], NDArray[np.float64]],
        rng: np.random.Generator,
        noise: DepthNoise | KinectNoise | None = None,
        low_light: LowLight | None = None,
        clock: Callable[[], float] = lambda: 0.0,
        hidden_ids: Iterable[int] = (),
        depth_range: tuple[float, float] = (0.25, 2.88),
    ) -> None:
        if not isinstance(intrinsics, CameraIntrinsics):
            raise TypeError("intrinsics must be a CameraIntrinsics")
        near, far = depth_range
        if not 0 < near < far:
            raise ValueError(f"depth_range must be 0 < near < far, got {depth_range!r}")
        self.client = client
        self.intrinsics = intrinsics
        self._pose = pose
        self.rng = rng
        self.noise = noise
        self.low_light = low_light
        self._clock = clock
        self.hidden_ids = frozenset(hidden_ids)
        self.depth_range = (float(near), float(far))
        # A near plane well inside the blind range, so a body too close to measure hides what
        # is behind it (invalid pixels) instead of being clipped away; float32 depth still
        # resolves ~3 um at 0.7 m.
        self._near, self._far = 0.01, 1.2 * far
        self._truth: FrameTruth | None = None

    @property
    def world_T_camera(self) -> NDArray[np.float64]:
        """Current camera pose (OpenCV axes)."""
        return self._pose()

    def render(self) -> tuple[NDArray[np.uint8], NDArray[np.float64], NDArray[np.int32]]:
        """Exact render: rgb (H, W, 3), linear depth (H, W) (0 = nothing), raw segmentation."""
        k = self.intrinsics
        view = np.linalg.inv(self.world_T_camera @ _CV_TO_GL)
        proj = projection_matrix(k, self._near, self._far)
        _, _, rgba, dbuf, seg = p.getCameraImage(
            k.width,
            k.height,
            viewMatrix=view.T.ravel().tolist(),  # pybullet takes column-major matrices
            projectionMatrix=proj.T.ravel().tolist(),
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
            shadow=0,
            lightDirection=[0.4, 0.3, 1.0],
            lightAmbientCoeff=0.55,
            lightDiffuseCoeff=0.45,
            lightSpecularCoeff=0.05,
            physicsClientId=self.client,
        )
        rgb = np.ascontiguousarray(np.reshape(rgba, (k.height, k.width, 4))[:, :, :3], np.uint8)
        d = np.reshape(dbuf, (k.height, k.width)).astype(np.float64)
        n, f = self._near, self._far
        depth = f * n / (f - (f - n) * d)
        depth[d >= 1.0] = 0.0
        return rgb, depth, np.reshape(seg, (k.height, k.width)).astype(np.int32)

    def capture(self) -> RGBDFrame:
        """Render one frame with the noise models applied (its truth: :meth:`truth`)."""
        return self.capture_with_truth()[0]

    def truth(self) -> FrameTruth:
        """Ground truth of the last captured frame (for scoring; never given to the pipeline).

        Raises
        ------
        RuntimeError
            Nothing has been captured yet.
        """
        if self._truth is None:
            raise RuntimeError("no frame captured yet")
        return self._truth

    def capture_with_truth(self) -> tuple[RGBDFrame, FrameTruth]:
        """Render one frame with the noise models applied, and its ground truth."""
        world_T_camera = as_pose(self.world_T_camera, "world_T_camera")
        rgb, depth, seg = self.render()
        if self.noise is not None:
            depth = self.noise.apply(depth, self.intrinsics, self.rng)
        lo, hi = self.depth_range
        depth[(depth < lo) | (depth > hi)] = 0.0
        if self.low_light is not None:
            dark = rgb * self.low_light.gain + self.rng.normal(0.0, self.low_light.noise, rgb.shape)
            rgb = np.clip(np.rint(dark), 0, 255).astype(np.uint8)
        background = seg < 0
        object_ids = np.where(background, -1, seg & 0xFFFFFF).astype(np.int32)
        link_ids = np.where(background, -1, (seg >> 24) - 1).astype(np.int32)
        if self.hidden_ids:
            hidden = np.isin(object_ids, list(self.hidden_ids))
            object_ids[hidden] = -1
            link_ids[hidden] = -1
        frame = RGBDFrame(
            rgb=rgb,
            depth=depth,
            intrinsics=self.intrinsics,
            world_T_camera=world_T_camera,
            timestamp=self._clock(),
        )
        self._truth = FrameTruth(frame.timestamp, object_ids, link_ids)
        return frame, self._truth
