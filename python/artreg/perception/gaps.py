"""Free-space test of neighbour edges against the depth image.

Two touching parts of one colour at one height are one smooth surface to every local test
except this one: where a gap (>= 3 mm) separates them, the camera sees *past* the segment
joining points on either side. Sampling the segment, projecting the samples into the depth
image and finding a surface markedly behind a sample (or no depth at all) marks the edge as
crossing empty space. Voxel downsampling does not hurt the test, since the depth image keeps
its full resolution.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from artreg._core import depth_boundaries, segment_gaps
from artreg.perception._checks import as_transform, positive, positive_int


def crosses_gap(
    start: NDArray[np.float64],
    end: NDArray[np.float64],
    depth: NDArray[np.float64],
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    camera_T_world: NDArray[np.float64],
    *,
    tolerance: float = 0.003,
    samples: int = 5,
    tolerance_noise: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> NDArray[np.bool_]:
    """Which segments ``start[i] -> end[i]`` pass in front of a farther surface or a hole.

    Parameters
    ----------
    start, end : ndarray, shape (E, 3)
        Segment end points in the world frame.
    depth : ndarray, shape (H, W)
        Depth image (camera z, metres, 0 = invalid) the points were measured in.
    fx, fy, cx, cy : float
        Pinhole intrinsics of ``depth`` (OpenCV: pixel centres at integers).
    camera_T_world : ndarray, shape (4, 4)
        Maps world points into the camera frame (inverse of ``world_T_camera``).
    tolerance : float
        How far behind a sample the seen surface must lie to count as a gap, metres.
    samples : int
        Interior samples per segment (the end points themselves are not tested).
    tolerance_noise : (float, float, float)
        ``(factor, a, b)``: at a sample of depth z the tolerance is
        ``max(tolerance, factor * (a + b z^2))`` (``a + b z^2`` the depth noise there, see
        :class:`artreg.perception.noise.RangeNoise`); zeros keep it fixed.

    Returns
    -------
    ndarray of bool, shape (E,)
    """
    tol = positive("tolerance", tolerance)
    cam = as_transform("camera_T_world", camera_T_world)
    d = np.asarray(depth, dtype=np.float64)
    if d.ndim != 2:
        raise ValueError(f"depth must have shape (h, w), got {d.shape}")
    if start.shape != end.shape or start.ndim != 2 or start.shape[1:] != (3,):
        raise ValueError(
            f"start and end must both have shape (e, 3), got {start.shape}, {end.shape}"
        )
    if start.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    r, t = cam[:3, :3], cam[:3, 3]
    # The samples, their pixels and the depth test in one Rust pass over the edges (NumPy's
    # arithmetic; ~10 full-length temporaries per sample before).
    return segment_gaps(
        start @ r.T + t,
        end @ r.T + t,
        d,
        float(fx),
        float(fy),
        float(cx),
        float(cy),
        tol,
        positive_int("samples", samples),
        _noise_triple("tolerance_noise", tolerance_noise),
    )


def boundary_pixels(
    depth: NDArray[np.float64],
    keep: NDArray[np.bool_],
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    *,
    jump_factor: float = 5.0,
    valley_depth: float = 0.003,
    valley_stencil: int = 4,
    valley_noise: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> NDArray[np.bool_]:
    """Kept pixels on a silhouette, a depth discontinuity or a depth valley.

    A kept pixel is a boundary pixel when one of its 4-neighbours is not kept (table, robot,
    invalid) or lies farther from it in 3D than ``jump_factor`` pixel footprints (z / f).
    A valley is a pixel deeper than the mean of the two pixels ``valley_stencil`` away along a
    row or a column by more than ``valley_depth``: a narrow gap between two parts (seen
    obliquely, a 3 mm gap is one pixel of the far part's wall, ~4 mm deeper) or the concave
    crease where a part meets a taller one (the wide stencil turns the kink into a step of
    ~4 mm at 0.6 m; the per-pixel noise of this difference is 1.2 sigma ~ 1 mm). A planar ramp,
    even a steep one seen edge-on, has no valley, so unlike a tighter jump threshold this
    does not eat side faces. The valley pixel and its two neighbours are marked, which leaves
    a band of >= 3 pixels between the parts' remaining points.
    Leaving these pixels and their 4-neighbours out of region growing erodes every part by
    two pixels, which widens each gap between parts by at least two pixels (a 3 mm gap at
    0.7 m becomes >= 6 mm), so that the voxel neighbour graph has no edge across it.

    Parameters
    ----------
    depth : ndarray, shape (H, W)
        Depth image (camera z, metres, 0 = invalid).
    keep : ndarray of bool, shape (H, W)
        Pixels still in play (above the table, not the robot).
    fx, fy, cx, cy : float
        Pinhole intrinsics.
    jump_factor : float
        Discontinuity threshold in pixel footprints.
    valley_depth : float
        Valley threshold, metres.
    valley_stencil : int
        Pixels between a valley and the two it is compared with.
    valley_noise : (float, float, float)
        ``(factor, a, b)``: at a pixel of depth z the valley threshold is
        ``max(valley_depth, factor * (a + b z^2))``; zeros keep it fixed.

    Returns
    -------
    ndarray of bool, shape (H, W)
    """
    d = np.asarray(depth, dtype=np.float64)
    k = np.asarray(keep, dtype=bool)
    if d.ndim != 2 or k.shape != d.shape:
        raise ValueError(f"depth and keep must be (h, w) images of one shape: {d.shape}, {k.shape}")
    factor = positive("jump_factor", jump_factor)
    valley = positive("valley_depth", valley_depth)
    st = positive_int("valley_stencil", valley_stencil)
    # One pass in Rust on squared lengths (the NumPy formulation it replaced made a dozen
    # full-size temporaries: ~5x the CPU time on a 640 x 480 crop).
    noise = _noise_triple("valley_noise", valley_noise)
    return depth_boundaries(
        d, k, float(fx), float(fy), float(cx), float(cy), factor, valley, st, noise
    )


def _noise_triple(name: str, value: tuple[float, float, float]) -> tuple[float, float, float]:
    """``(factor, a, b)`` as floats, or a ValueError naming ``name``."""
    try:
        factor, a, b = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be three numbers (factor, a, b), got {value!r}") from exc
    return factor, a, b
