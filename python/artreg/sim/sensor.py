"""Depth-sensor models beyond Gaussian noise: a Kinect-like profile and the named profiles.

:class:`KinectNoise` turns an exact depth image (0 = nothing) into what a consumer depth
camera returns, with the effects published noise studies report:

- **Axial noise** growing quadratically with depth and steeply at grazing incidence.
  Nguyen, Izadi & Lovell (2012), "Modeling Kinect sensor noise for improved 3D
  reconstruction and tracking" (3DIMPVT), fitted on planes at 0.5-3 m:
  sigma_z(z, theta) = 0.0012 + 0.0019 (z - 0.4)^2 + 0.0001 / sqrt(z) * theta^2 / (pi/2 - theta)^2
  (metres; theta the angle between the camera ray and the surface normal); about 1.3 mm at
  0.5 m, 6 mm at 2 m, 14 mm at 3 m. Time-of-flight Kinects (Kinect v2, Azure Kinect) are
  less noisy at range (Microsoft specifies the Azure Kinect's random error as at most 17 mm
  standard deviation; Tölgyessy, Dekan, Chovanec & Hubinský 2021, "Evaluation of the Azure
  Kinect and its comparison to Kinect V1 and Kinect V2", Sensors 21(2):413, measure it
  well below that and report the same distance trend), so the default profile is the
  pessimistic one at the benchmark's 2-4 m.
- **Lateral noise at depth edges**: the edge of a surface wanders sideways. Nguyen et al.
  (2012): sigma_L(theta) = 0.8 + 0.035 theta / (pi/2 - theta) pixels. Modelled by
  re-sampling the exact depth of a pixel next to a depth edge from a pixel offset by
  N(0, sigma_L^2) in each image axis (rounded to whole pixels): the silhouette grows,
  shrinks and frays, and a point there may take the depth of the surface across the edge.
- **Invalid pixels at grazing incidence**: no depth where the ray meets the surface at more
  than ``grazing_deg`` from its normal (the returns are too weak; both Kinect studies
  report the holes beyond ~70-80 degrees).
- **Flying pixels** (mixed pixels) at depth discontinuities: a time-of-flight pixel that
  straddles a foreground and a background surface integrates both returns and reports a
  depth between them (Tölgyessy et al. 2021; Kinect v2: Fankhauser et al. 2015, "Kinect v2
  for mobile robot navigation: evaluation and modeling", ICAR). A pixel at a discontinuity
  (a depth jump to a 4-neighbour larger than ``edge_jump_px`` pixel footprints z / f, i.e.
  steeper than any surface the grazing cut keeps) becomes, with probability
  ``flying_rate``, z + a (z_n - z) with a ~ U(0, 1) and z_n the neighbour across the
  largest jump.
- **Quantisation**: depth is reported in whole ``quantisation`` steps (1 mm: the uint16
  millimetre depth images of the Kinect v2 and Azure Kinect SDKs and of ROS).

Every random draw comes from the generator passed to :meth:`KinectNoise.apply` (the
camera's, seeded by the trial), and the model is vectorised over the image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from artreg.robots.types import CameraIntrinsics

__all__ = ["SENSOR_PROFILES", "KinectNoise", "sensor_profile"]

Image = NDArray[np.float64]
ArrayLikeF = float | NDArray[np.float64]
# Incidence angles are clipped below pi/2 so the angle terms stay finite.
_MAX_THETA = math.radians(89.9)


@dataclass(frozen=True)
class KinectNoise:
    """A Kinect-like depth sensor (see the module doc for the model and its sources).

    Parameters
    ----------
    axial_base, axial_quad, axial_z0, axial_angle : float
        sigma_z(z, theta) = axial_base + axial_quad (z - axial_z0)^2
        + axial_angle / sqrt(z) * theta^2 / (pi/2 - theta)^2, metres (Nguyen et al. 2012).
    lateral_px, lateral_angle_px : float
        sigma_L(theta) = lateral_px + lateral_angle_px * theta / (pi/2 - theta), pixels.
    quantisation : float
        Depth step in metres (0: no quantisation).
    grazing_deg : float
        Pixels whose incidence angle exceeds this are invalid (0 < grazing_deg <= 90).
    flying_rate : float
        Probability in [0, 1] that a pixel at a depth discontinuity is a flying pixel.
    edge_jump_px : float
        A depth jump to a neighbour counts as a discontinuity when it exceeds this many
        pixel footprints (z / f).
    """

    axial_base: float = 0.0012
    axial_quad: float = 0.0019
    axial_z0: float = 0.4
    axial_angle: float = 0.0001
    lateral_px: float = 0.8
    lateral_angle_px: float = 0.035
    quantisation: float = 0.001
    grazing_deg: float = 78.0
    flying_rate: float = 0.5
    edge_jump_px: float = 10.0

    def __post_init__(self) -> None:
        for name in (f.name for f in fields(self)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
                raise TypeError(f"{name} must be a number, got {v!r}")
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if not 0 < self.grazing_deg <= 90:
            raise ValueError(f"grazing_deg must be in (0, 90], got {self.grazing_deg!r}")
        if self.flying_rate > 1:
            raise ValueError(f"flying_rate must be in [0, 1], got {self.flying_rate!r}")
        if self.edge_jump_px <= 0:
            raise ValueError(f"edge_jump_px must be > 0, got {self.edge_jump_px!r}")

    def axial_sigma(self, z: ArrayLikeF, theta: ArrayLikeF = 0.0) -> Image:
        """sigma_z (m) at depth `z` (m) and incidence angle `theta` (rad, < pi/2)."""
        z = np.asarray(z, dtype=np.float64)
        th = np.minimum(np.asarray(theta, dtype=np.float64), _MAX_THETA)
        angle = self.axial_angle / np.sqrt(np.maximum(z, 1e-9)) * th**2 / (np.pi / 2 - th) ** 2
        return self.axial_base + self.axial_quad * (z - self.axial_z0) ** 2 + angle

    def lateral_sigma(self, theta: ArrayLikeF = 0.0) -> Image:
        """sigma_L (pixels) at incidence angle `theta` (rad, < pi/2)."""
        th = np.minimum(np.asarray(theta, dtype=np.float64), _MAX_THETA)
        return self.lateral_px + self.lateral_angle_px * th / (np.pi / 2 - th)

    def apply(self, depth: Image, intrinsics: CameraIntrinsics, rng: np.random.Generator) -> Image:
        """The sensor's depth image for the exact `depth` (H, W), metres, 0 = nothing.

        Returns a new array (0 = invalid); `depth` is not changed.
        """
        z = np.asarray(depth, dtype=np.float64)
        if z.shape != (intrinsics.height, intrinsics.width):
            raise ValueError(
                f"depth must have shape {(intrinsics.height, intrinsics.width)}, got {z.shape}"
            )
        theta = incidence_angles(z, intrinsics)
        theta0 = np.nan_to_num(theta, nan=0.0)
        jump, neighbour, edge = _discontinuities(z, intrinsics, self.edge_jump_px)
        valid = z > 0
        out = z.copy()
        # Lateral noise: pixels at a depth edge (either side) read the exact depth a rounded
        # offset away.
        er, ec = np.nonzero(edge)
        sl = self.lateral_sigma(theta0[er, ec])
        dr = np.rint(rng.normal(0.0, 1.0, len(er)) * sl).astype(int)
        dc = np.rint(rng.normal(0.0, 1.0, len(er)) * sl).astype(int)
        rows = np.clip(er + dr, 0, z.shape[0] - 1)
        cols = np.clip(ec + dc, 0, z.shape[1] - 1)
        out[er, ec] = z[rows, cols]
        # Flying pixels: a mix of the two depths across a discontinuity.
        fr, fc = np.nonzero(jump & valid)
        fly = rng.random(len(fr)) < self.flying_rate
        a = rng.random(len(fr))
        mixed = z[fr, fc] + a * (neighbour[fr, fc] - z[fr, fc])
        out[fr[fly], fc[fly]] = mixed[fly]
        # Axial noise along the ray, at the incidence of the surface the pixel is on.
        ok = out > 0
        out[ok] += rng.normal(0.0, 1.0, int(ok.sum())) * self.axial_sigma(out[ok], theta0[ok])
        out[theta > math.radians(self.grazing_deg)] = 0.0  # NaN (undefined) compares False
        if self.quantisation > 0:
            out = np.rint(out / self.quantisation) * self.quantisation
        out[out <= 0] = 0.0
        return out


def _camera_points(z: Image, k: CameraIntrinsics) -> Image:
    """(H, W, 3) camera-frame points of a depth image (OpenCV axes)."""
    v, u = np.mgrid[0 : z.shape[0], 0 : z.shape[1]]
    return np.stack([(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z], axis=-1)


def _tangent(P: Image, z: Image, axis: int) -> Image:
    """Per pixel, the one-sided difference of `P` along image `axis` whose depth change is
    the smaller (the side of the pixel's own surface at an edge); NaN with no valid side."""
    n = z.shape[axis]
    fwd = np.full(P.shape, np.nan)
    lo, hi = [slice(None)] * 2, [slice(None)] * 2
    lo[axis], hi[axis] = slice(0, n - 1), slice(1, n)
    both = (z[tuple(lo)] > 0) & (z[tuple(hi)] > 0)
    fwd[tuple(lo)] = np.where(both[..., None], P[tuple(hi)] - P[tuple(lo)], np.nan)
    bwd = np.full(P.shape, np.nan)
    bwd[tuple(hi)] = fwd[tuple(lo)]
    af = np.where(np.isnan(fwd[..., 2]), np.inf, np.abs(fwd[..., 2]))
    ab = np.where(np.isnan(bwd[..., 2]), np.inf, np.abs(bwd[..., 2]))
    return np.where((af <= ab)[..., None], fwd, bwd)


def incidence_angles(depth: Image, intrinsics: CameraIntrinsics) -> Image:
    """Angle (rad) between each pixel's ray and its surface normal, from an exact depth
    image; NaN where a pixel has no valid neighbour along an image axis.

    The normal is the cross product of the image-axis tangents, each the one-sided
    difference on the pixel's own side of a depth edge, so a pixel at a silhouette gets
    its own surface's normal, not the jump's.
    """
    z = np.asarray(depth, dtype=np.float64)
    P = _camera_points(z, intrinsics)
    n = np.cross(_tangent(P, z, 1), _tangent(P, z, 0))
    cos = np.abs(np.einsum("ijk,ijk->ij", n, P)) / (
        np.linalg.norm(n, axis=-1) * np.linalg.norm(P, axis=-1)
    )
    with np.errstate(invalid="ignore"):
        theta = np.arccos(np.clip(cos, 0.0, 1.0))
    theta[z <= 0] = np.nan
    return theta


def _discontinuities(
    z: Image, k: CameraIntrinsics, jump_px: float
) -> tuple[NDArray[np.bool_], Image, NDArray[np.bool_]]:
    """(jump, neighbour, edge) per pixel: a depth jump larger than `jump_px` footprints to
    a valid 4-neighbour, that neighbour's depth (the largest such jump), and whether the
    pixel is next to any depth edge (such a jump, or a valid / invalid border)."""
    H, W = z.shape
    pad = np.pad(z, 1)
    best = np.zeros_like(z)
    neighbour = np.zeros_like(z)
    edge = np.zeros(z.shape, dtype=bool)
    footprint = 1.0 / min(k.fx, k.fy)
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        zn = pad[1 + dr : 1 + dr + H, 1 + dc : 1 + dc + W]
        both = (z > 0) & (zn > 0)
        d = np.abs(zn - z)
        big = both & (d > jump_px * footprint * np.maximum(z, zn))
        edge |= big | ((z > 0) != (zn > 0))
        take = big & (d > best)
        best[take] = d[take]
        neighbour[take] = zn[take]
    return best > 0, neighbour, edge


#: Named sensor profiles of the benchmarks (``--noise``): None is exact depth.
SENSOR_PROFILES: dict[str, KinectNoise | None] = {"none": None, "kinect": KinectNoise()}


def sensor_profile(name: str) -> KinectNoise | None:
    """The sensor model of a named profile (:data:`SENSOR_PROFILES`); ValueError otherwise."""
    if not isinstance(name, str) or name not in SENSOR_PROFILES:
        raise ValueError(f"noise must be one of {sorted(SENSOR_PROFILES)}, got {name!r}")
    return SENSOR_PROFILES[name]
