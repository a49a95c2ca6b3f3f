"""From one RGB-D frame to parts with frames (paper Sec. 3.4.1, the whole pipeline).

Stages: support plane (RANSAC on a pixel sample, applied to every pixel; the table's depth
noise measured against depth on it, :mod:`artreg.perception.noise`; points kept from 3.5
sigma of that noise above it, 2.5 sigma at a part's foot) -> robot bodies (ray cast against
the posed link meshes) -> boundary pixels (silhouettes, depth jumps and depth valleys, i.e.
narrow gaps and concave creases, left out of growing) -> voxel downsampling (voxel means;
3 mm, larger where the depth is noisier) -> the region-growing graph in one Rust pass: k
nearest neighbours, statistical outliers, normals, and the geometry, free-space and colour
test of every edge ->
region growing (connected components of the edges passing all three; faces seen edge-on do
not grow) -> small-region absorption (slivers of their own colour kept) -> colour merging
-> edge-on faces grown among themselves: a side face joins its region, an isolated edge-on
area is a part of its own (a stacked or toppled pair's lower part) -> leftovers: the voxels
still unlabelled (outliers included) re-linked within 2.5 voxels, a piece of another colour
than the one region it touches is a part (the strip a lid leaves of the part under it) ->
labels spread into the rest of the edge-on faces -> labels carried back to every
full-resolution pixel through its voxel, boundary pixels to the nearest labelled voxel; the
pixels farther than that from every region (a strip seen only as depth jumps) go through the
leftover step again, with the voxels' leftover parts, so that pieces of one part on both
sides of its lid are joined; what is still left, linked as image neighbours too (a face
seen edge-on steps in depth from pixel to pixel), may make new parts -> the part's foot:
pixels of the band's upper sigmas within a voxel of a part's voxels -> one :class:`Part`
per region.

Every length that noise can defeat (the band, the valley and free-space depths, the voxel
edge) is the larger of its tuned value and a multiple of the noise measured at the pixel's
depth, so the simulator's frames keep the tuned values and a noisier sensor's far pixels get
larger ones (BENCHMARKS.md, Perception: real Kinect frames).
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter

from artreg._core import cloud_knn_within, frame_points, frame_split, region_graph, voxel_means
from artreg.perception import regions
from artreg.perception._checks import as_matching, as_points, as_vector3
from artreg.perception.colour import colour_features
from artreg.perception.downsample import group_means
from artreg.perception.frames import _part_frames
from artreg.perception.gaps import boundary_pixels
from artreg.perception.noise import RangeNoise
from artreg.perception.parts import Part
from artreg.perception.plane import Plane, fit_plane
from artreg.perception.robot import robot_points_mask

#: The table's noise is measured in this many depth bins of at least ``_NOISE_MIN_SAMPLES``
#: sample blocks each (fewer blocks in all: no measurement, the fixed lengths apply).
_NOISE_BINS = 8
_NOISE_MIN_SAMPLES = 50


@dataclass(frozen=True)
class SegmentationConfig:
    """Parameters of :func:`segment` (metres, radians).

    Attributes
    ----------
    plane_distance : float
        RANSAC inlier distance; points nearer the table than this are the table's in the
        returned ``table`` mask, and the table's noise is measured on them.
    table_sigmas : float
        Points are kept from this many standard deviations of the table's own single-pixel
        noise at their depth above the plane (measured per frame, robustly, in depth bins:
        :mod:`artreg.perception.noise`). 3.5 sigma leaves ~2e-4 of the table's points, while
        a fixed 6 mm band cut a 6 mm strip off the foot of every part.
    min_table_band : float
        The band is at least this (metres), for noise-free depth.
    foot_sigmas : float
        Pixels of the band higher than this many sigma are kept for a part when they lie
        within ``foot_distance`` of its voxels (the part's foot; the arm's target keeps
        >= 97 % of a touched object's pixels, and the band held 2-3 % of them).
    foot_distance : float
        See ``foot_sigmas`` (times the scale of the nearest voxel).
    plane_iterations : int
        RANSAC hypotheses.
    plane_stride : int
        The plane is fitted on every ``plane_stride``-th pixel row and column.
    max_height : float
        Points farther above the table are ignored.
    robot_margin : float
        Points nearer a robot link mesh are the robot's.
    jump_factor : float
        Depth discontinuity between neighbour pixels, in pixel footprints (z / f).
    valley_depth : float
        A pixel this much deeper than the mean of the pixels ``valley_stencil`` away (along a
        row or column) is in a gap or a concave crease.
    valley_stencil : int
        Stencil half-width of the valley test, pixels.
    valley_noise_factor : float
        The valley test's depth is at least this many single-pixel noise sigmas at the
        pixel's depth (3.4: ``valley_depth`` in sigmas of the simulator's 0.9 mm, so its
        frames keep 3 mm; a Kinect's 2.7 mm at 1.5 m asks for 9 mm, where its 5 mm disparity
        steps made valleys all over a flat box).
    voxel_size : float
        Downsampling voxel edge (region growing runs on one point per voxel) where the
        depth is precise; see ``node_noise_factor``.
    node_noise_factor : float
        A voxel's edge is at least this many 3 x 3-mean noise sigmas at its depth, in steps
        of sqrt(2) from ``voxel_size`` (Rust: ``artreg._core.voxel_means``);
        the lengths counted in voxels (``max_edge_length``, ``leftover_radius``,
        ``foot_distance``) grow with it. On the simulator's frames (0.3 mm) the edge stays
        ``voxel_size``; on the Kinect frames (1.5-2.4 mm) it is 6-8.5 mm, where 3 mm nodes
        were too noisy for their normals.
    neighbours : int
        k of the neighbour graph (normals, outliers and edges).
    max_edge_length : float
        Longest neighbour edge, as a multiple of the larger of its two voxels' edges.
    outlier_std_ratio : float
        Statistical outlier threshold (standard deviations).
    max_normal_angle : float
        Smoothness test: largest angle between neighbour normals.
    max_tangent_offset : float
        Smoothness test: largest sine of an edge's elevation off the tangent plane.
    convex_margin : float
        Convexity test margin (see :mod:`artreg.perception.regions`).
    concave_tolerance : float
        Smooth edges turning concave by more than this are cut (see ``regions``).
    colour_threshold : float
        Per-edge colour distance limit (:mod:`artreg.perception.colour`).
    merge_colour_threshold : float
        Mean-colour distance under which adjacent regions are merged.
    brightness_weight : float
        Weight of log-brightness against chromaticity in colour distances.
    merge_brightness_weight : float
        Weight of log-brightness in the region-mean colour distance (faces of one part differ
        in shading by up to ~2x).
    gap_tolerance : float
        Free-space test: how far behind an edge the seen surface must be.
    gap_noise_factor : float
        The free-space test's depth is at least this many 3 x 3-mean noise sigmas at the
        sample's depth (5: ``gap_tolerance`` in sigmas of the simulator's 0.3 mm; both the
        sample, between two voxel means, and the seen depth, a 3 x 3 mean, are that noisy).
    min_region_points : int
        Regions with fewer voxels are absorbed by a neighbour (or dropped).
    min_facing : float
        Voxels whose |cos(normal, line of sight)| is lower (faces seen edge-on) do not grow
        regions; labels spread into them from the regions afterwards.
    min_alone : int
        An edge-on area of this many voxels that meets no region over enough convex edges is
        a part of its own (see :func:`artreg.perception.regions.adopt_edge_on`).
    attach_ratio : float
        An edge-on face joins a region it meets over ``attach_ratio * sqrt(size)`` convex
        edges.
    distinct_colour_threshold : float
        Regions of ``min_part_points`` to ``min_region_points`` voxels whose mean colour is
        this far from every big neighbour's are not absorbed (see
        :func:`artreg.perception.regions.distinct_small`).
    propagation_steps : int
        How many voxel hops labels spread into the faces seen edge-on.
    leftover_radius : float
        The leftover step (:func:`artreg.perception.regions.leftover_parts`) links unlabelled
        voxels this close, times the larger voxel's scale (2.5 voxels: a side face at half
        the wrist camera's resolution is
        sparser than the neighbour graph's longest edge) and, among the voxels, looks this
        far for the regions a piece touches (``2 * fill_distance`` for the pixels left over
        after filling).
    leftover_colour_threshold : float
        A leftover piece is a part when its mean colour is farther than this from the one
        region it touches (shading moves a face's mean colour by up to ~0.25 in low light,
        < 0.05 in normal light; a strip nearer its lid's colour than this, such as yellow
        under orange, 0.22 apart as painted, is not told apart).
    leftover_join_radius : float
        Leftover pieces of one colour this close are one part (both sides of a lid).
    leftover_pixel_link : float
        The pixels left over after filling are also linked to their 8 image neighbours
        whose points are this close: along a face seen edge-on, neighbour pixels' depths
        step by up to ~2.5 cm (the lower part of a stacked pair at the interaction trials'
        resolution), well beyond ``leftover_radius``.
    fill_distance : float
        Unlabelled points (boundaries, dropped slivers) within this distance of a labelled
        voxel take its label.
    min_part_points : int
        Regions with fewer voxels are not reported as parts.
    min_adopt_points : int
        Pixels left over after filling (farther than ``fill_distance`` from every region)
        join the one region of their colour that they touch from this many voxels on: a
        side face seen edge-on is a column of boundary pixels one pixel wide, which can
        reach back farther than ``fill_distance`` from the face that the camera sees.
    seed : int
        RANSAC seed.

    Notes
    -----
    The pipeline runs on one thread: its neighbour searches, graph and image tests are in
    the Rust core (``artreg._core``), and the NumPy products it makes are (N, 3) by (3, 3),
    which one BLAS thread serves best (see ``_one_blas_thread``).
    """

    plane_distance: float = 0.006
    table_sigmas: float = 3.5
    min_table_band: float = 0.001
    foot_sigmas: float = 2.5
    foot_distance: float = 0.003
    plane_iterations: int = 100
    plane_stride: int = 4
    max_height: float = 0.6
    robot_margin: float = 0.003
    jump_factor: float = 5.0
    valley_depth: float = 0.003
    valley_stencil: int = 4
    valley_noise_factor: float = 3.4
    voxel_size: float = 0.003
    node_noise_factor: float = 3.5
    neighbours: int = 8
    max_edge_length: float = 1.5
    outlier_std_ratio: float = 3.0
    max_normal_angle: float = np.deg2rad(20.0)
    max_tangent_offset: float = 0.35
    convex_margin: float = 0.05
    concave_tolerance: float = 0.15
    colour_threshold: float = 0.12
    merge_colour_threshold: float = 0.08
    brightness_weight: float = 0.2
    merge_brightness_weight: float = 0.05
    gap_tolerance: float = 0.0015
    gap_noise_factor: float = 5.0
    min_region_points: int = 50
    min_facing: float = 0.6
    min_alone: int = 130
    distinct_colour_threshold: float = 0.2
    attach_ratio: float = 0.4
    propagation_steps: int = 20
    leftover_radius: float = 0.0075
    leftover_colour_threshold: float = 0.35
    leftover_join_radius: float = 0.08
    leftover_pixel_link: float = 0.025
    fill_distance: float = 0.02
    min_part_points: int = 30
    min_adopt_points: int = 3
    seed: int = 0


@dataclass(frozen=True, eq=False)
class Segmentation:
    """Everything :func:`segment_frame` found.

    Attributes
    ----------
    parts : list of Part
        Largest first.
    labels : ndarray of int32, shape (H, W)
        Part index per pixel, -1 for table, robot, outliers and invalid depth.
    plane : Plane or None
        The support plane (its ``inliers`` refer to the pixel sample it was fitted on).
    table : ndarray of bool, shape (H, W)
        Pixels within ``plane_distance`` of the plane.
    timings : dict of str to float
        Seconds spent per stage.
    noise : RangeNoise or None
        The depth noise measured on the plane (None without a plane).
    """

    parts: list[Part]
    labels: NDArray[np.int32]
    plane: Plane | None
    table: NDArray[np.bool_]
    timings: dict[str, float] = field(default_factory=dict)
    noise: RangeNoise | None = None


def _check_frame(frame) -> None:
    for attr in ("rgb", "depth", "intrinsics", "world_T_camera"):
        if not hasattr(frame, attr):
            raise TypeError(f"frame must be an RGBDFrame (it has no attribute {attr!r})")
    depth = np.asarray(frame.depth)
    if depth.ndim != 2 or not np.issubdtype(depth.dtype, np.floating):
        raise ValueError(
            f"frame.depth must be a float (h, w) array, got {depth.dtype} {depth.shape}"
        )
    if np.isnan(depth).any():
        raise ValueError("frame.depth contains NaN (use 0.0 for invalid pixels)")


def label_regions(
    points: NDArray[np.float64],
    colors: NDArray[np.float64],
    viewpoint: NDArray[np.float64],
    config: SegmentationConfig = SegmentationConfig(),
    *,
    depth_view: tuple | None = None,
    timings: dict[str, float] | None = None,
) -> NDArray[np.intp]:
    """Region labels of an (already plane- and robot-free) cloud; -1 for dropped points.

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        World-frame points (one per voxel, or any cloud).
    colors : ndarray, shape (N, 3)
        RGB in [0, 1].
    viewpoint : ndarray, shape (3,)
        Camera position (normals face it).
    config : SegmentationConfig
    depth_view : tuple, optional
        ``(depth, fx, fy, cx, cy, camera_T_world)`` of the image the points came from; enables
        the free-space (gap) test. Without it only local geometry and colour separate parts.
    timings : dict, optional
        Filled with seconds per stage.

    Returns
    -------
    ndarray of intp, shape (N,)
        Region index (0 = largest) or -1.
    """
    pts = as_points("points", points, allow_empty=True)
    return _label_regions(
        pts, colors, viewpoint, config, np.ones(len(pts)), depth_view=depth_view, timings=timings
    )[0]


def _leftover(
    config,
    points,
    colors,
    ref_points,
    ref_labels,
    ref_colors,
    touch_radius,
    adopt,
    *,
    scale,
    links=None,
):
    """:func:`regions.leftover_parts` with the configured sizes and thresholds."""
    return regions.leftover_parts(
        points,
        colors,
        ref_points,
        ref_labels,
        ref_colors,
        radius=config.leftover_radius,
        scale=scale,
        touch_radius=touch_radius,
        join_radius=config.leftover_join_radius,
        adopt=adopt,
        links=links,
        min_size=config.min_part_points,
        min_adopt=config.min_adopt_points,
        colour_threshold=config.colour_threshold,
        threshold=config.leftover_colour_threshold,
        brightness_weight=config.merge_brightness_weight,
    )


def _edge_on_strips(
    config,
    labels,
    points,
    colors,
    scale,
    group,
    pixel_points,
    pixels,
    shape,
    ref_points,
    ref_labels,
    ref_cols,
):
    """Parts among the leftover nodes that the leftover step left unlabelled, linked as
    image neighbours too.

    A strip seen edge-on (the side face of a stacked pair's lower part, one to three pixels
    wide) is a chain of image neighbours whose depths step by 1-2.5 cm, each pixel sampling
    the face farther along its line of sight, so its voxels lie farther apart than
    ``leftover_radius`` (revolute-top trial seed 12: 62 pixels in pieces of at most 22
    voxels, under the 30 a part needs). Linked as pixels too, the still unlabelled nodes
    may make new parts only: nothing is adopted by a region here, so a frame in which no
    such part appears keeps the labels the leftover step gave it.

    Parameters
    ----------
    labels, points, colors, scale : ndarray, (M,), (M, 3), (M, 3), (M,)
        The leftover nodes (voxels of the pixels left over after filling), their labels
        from :func:`regions.leftover_parts`, their means and voxel scales.
    group, pixel_points, pixels : ndarray, (P,), (P, 3), (P, 2)
        Each leftover pixel's node, point and (row, column) in an image of ``shape``.
    ref_points, ref_labels, ref_cols : ndarray
        The regions' voxels, their labels and colours.

    Returns
    -------
    ndarray of intp, shape (M,)
        ``labels`` with the new parts numbered after every label in use.
    """
    todo = np.flatnonzero(labels < 0)
    if todo.size < config.min_part_points:
        return labels
    links = regions.pixel_links(pixels, group, pixel_points, shape, config.leftover_pixel_link)
    index = np.full(len(labels), -1, dtype=np.intp)
    index[todo] = np.arange(todo.size)
    links = index[links]
    links = links[(links >= 0).all(axis=1)]
    # The parts the leftover step just made count as regions: a strip of one of them is
    # not a second part.
    made = np.flatnonzero(labels >= 0)
    new = _leftover(
        config,
        points[todo],
        colors[todo],
        np.concatenate([ref_points, points[made]]),
        np.concatenate([ref_labels, labels[made]]),
        np.concatenate([ref_cols, colors[made]]),
        2.0 * config.fill_distance,
        adopt=False,
        links=links,
        scale=scale[todo],
    )
    out = labels.copy()
    out[todo] = new
    # A strip on the far side of a lid from a part the leftover step made, of its colour, is
    # that part (the part under a lid can show on both sides of it).
    first = int(ref_labels.max()) + 1 if ref_labels.size else 0
    strips, made_parts = np.unique(new[new >= 0]), np.unique(labels[labels >= first])
    if strips.size and made_parts.size:
        # Sorted: the strips are numbered after every label in use.
        pieces = np.concatenate([made_parts, strips])
        on = np.flatnonzero(np.isin(out, pieces))
        comp = np.searchsorted(pieces, out[on])
        group = regions.join_pieces(
            points[on],
            comp,
            colour_features(group_means(colors[on], comp), floor=1e-3),
            np.arange(pieces.size),
            config.leftover_join_radius,
            config.merge_brightness_weight,
        )
        # Each group takes its lowest number: a part the leftover step made, if it has one.
        owner = np.full(int(group.max()) + 1, pieces.max(), dtype=np.intp)
        np.minimum.at(owner, group, pieces)
        out[on] = owner[group[comp]]
    return out


def _label_regions(
    points, colors, viewpoint, config, scale, *, depth_view, timings, gap_noise=(0.0, 0.0, 0.0)
):
    """:func:`label_regions` of nodes of voxel scale ``scale`` (edge / ``voxel_size``), and
    which nodes are in regions :func:`regions.leftover_parts` made (see
    :func:`segment_frame`). ``gap_noise`` is the free-space test's ``(factor, a, b)``."""
    pts = as_points("points", points, allow_empty=True)
    cols = as_matching("colors", colors, pts.shape[0], 3)
    view = as_vector3("viewpoint", viewpoint)
    t = timings if timings is not None else {}
    n = pts.shape[0]
    if n <= config.neighbours:
        return np.full(n, -1, dtype=np.intp), np.zeros(n, dtype=bool)

    t0 = time.perf_counter()
    image = {}
    if depth_view is not None:
        depth, fx, fy, cx, cy, cam_T_world = depth_view
        image = dict(depth=depth, fx=fx, fy=fy, cx=cx, cy=cy, camera_t_world=cam_T_world)
    # Neighbours, outliers, normals and the edge tests in one Rust pass. The grid cell of
    # 1.5 voxels holds the k = 8 nearest of most voxels within the 27 cells around them.
    g = region_graph(
        pts,
        cols,
        scale,
        view,
        k=config.neighbours,
        cell=1.5 * config.voxel_size * float(np.median(scale)),
        max_edge=config.max_edge_length * config.voxel_size,
        outlier_std_ratio=config.outlier_std_ratio,
        min_normal_cos=float(np.cos(config.max_normal_angle)),
        max_tangent_offset=config.max_tangent_offset,
        convex_margin=config.convex_margin,
        concave_tolerance=config.concave_tolerance,
        colour_threshold=config.colour_threshold,
        brightness_weight=config.brightness_weight,
        min_facing=config.min_facing,
        gap_tolerance=config.gap_tolerance,
        gap_noise=gap_noise,
        **image,
    )
    edges = g["edges"].astype(np.intp, copy=False)
    geometric, coloured, free = g["geometric"], g["coloured"], g["free"]
    convexity, keep, grows = g["convexity"], g["keep"], g["grows"]
    t["graph"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    # Faces seen edge-on (|cos(normal, line of sight)| < min_facing) do not grow regions:
    # sparse and noisy, they are also where two parts' flush side walls meet, which would join
    # parts that their top faces show apart. They take their labels afterwards, spreading
    # from the faces that do grow. Every part resting on the table shows the camera a face.
    joined = geometric & free & coloured & grows[edges[:, 0]] & grows[edges[:, 1]]
    labels = regions.components(n, edges, joined)
    labels[~grows] = -1
    # A small region of its own colour is kept from absorption: a sliver of a
    # part that another part (of another colour) hides but for a strip.
    distinct = regions.distinct_small(
        labels,
        edges,
        cols,
        min_size=config.min_part_points,
        max_size=config.min_region_points,
        threshold=config.distinct_colour_threshold,
        brightness_weight=config.merge_brightness_weight,
    )
    # Low-light colour noise shatters a part into specks; absorbing them first leaves the
    # colour merge regions whose mean colours are worth comparing.
    labels = regions.absorb_small(labels, edges, convexity, config.min_region_points, keep=distinct)
    labels = regions.merge_similar_colour(
        labels,
        edges,
        geometric & free & ~coloured,
        cols,
        threshold=config.merge_colour_threshold,
        brightness_weight=config.merge_brightness_weight,
    )
    labels = regions.absorb_small(labels, edges, convexity, config.min_region_points, keep=distinct)
    labels = regions.adopt_edge_on(
        labels,
        edges,
        keep & ~grows,
        geometric & free & coloured,
        geometric & free,
        convexity,
        cols,
        min_size=config.min_region_points,
        min_alone=config.min_alone,
        attach_ratio=config.attach_ratio,
        convex_margin=config.convex_margin,
        threshold=config.merge_colour_threshold,
        brightness_weight=config.merge_brightness_weight,
    )
    # Outliers too: a side face seen edge-on at a low resolution is sparse enough to pass for
    # outliers, and the lower part of a stacked pair may show little else.
    todo = np.flatnonzero(labels < 0)
    new = _leftover(
        config,
        pts[todo],
        cols[todo],
        pts,
        labels,
        cols,
        config.leftover_radius,
        adopt=False,
        scale=scale[todo],
    )
    first_new = int(labels.max()) + 1  # leftover_parts numbers its regions from here
    labels[todo] = new
    labels = regions.propagate(labels, edges, geometric & free, config.propagation_steps)
    labels[~keep] = -1
    # Drop parts too small to track; a frame may have none left (e.g. everything in the dark).
    labelled = labels >= 0
    sizes = np.bincount(labels[labelled])
    small = np.zeros_like(labelled)
    small[labelled] = sizes[labels[labelled]] < config.min_part_points
    labels[small] = -1
    t["regions"] = time.perf_counter() - t0
    return regions.compact(labels), labels >= first_new


def build_parts(
    points: NDArray[np.float64],
    colors: NDArray[np.float64],
    pixels: NDArray[np.int64],
    labels: NDArray[np.intp],
    up: NDArray[np.float64],
) -> list[Part]:
    """One :class:`Part` per label >= 0 (label order), with its frame and bounding box."""
    on = np.flatnonzero(labels >= 0)
    if on.size == 0:
        return []
    lab = labels[on]
    # A stable sort by label: a radix sort when the labels fit 16 bits (~10x a timsort).
    key = lab.astype(np.int16) if lab.max() < 2**15 else lab
    idx = on[np.argsort(key, kind="stable")]
    # (np.take: a fancy index of an (N, 3) array costs ~7x more.)
    p = np.take(points, idx, axis=0)
    c = np.take(colors, idx, axis=0)
    px = np.take(pixels, idx, axis=0)
    # Label order; the labels are 0..L-1 (a missing one has no part).
    starts = np.flatnonzero(np.diff(labels[idx], prepend=-1))
    bounds = np.r_[starts, idx.size]
    up_v = as_vector3("up", up)
    norm = float(np.linalg.norm(up_v))
    if norm == 0:
        raise ValueError("up must be a non-zero vector")
    frames = _part_frames(as_points("points", p), bounds, up_v / norm, 30.0)
    mean_colors = np.add.reduceat(c, starts, axis=0) / np.diff(bounds)[:, None]
    return [
        Part(
            points=p[lo:hi],
            colors=c[lo:hi],
            pixels=px[lo:hi],
            centroid=f.centroid,
            axes=f.axes,
            world_T_part=f.world_T_part,
            obb_center=f.obb_center,
            obb_extents=f.obb_extents,
            mean_color=m,
        )
        for lo, hi, f, m in zip(bounds[:-1], bounds[1:], frames, mean_colors, strict=True)
    ]


def _back_project(depth, intrinsics, rows, cols):
    """Camera-frame points of the given pixels (OpenCV pinhole, pixel centres at integers)."""
    z = depth[rows, cols]
    return np.stack(
        [(cols - intrinsics.cx) / intrinsics.fx * z, (rows - intrinsics.cy) / intrinsics.fy * z, z],
        axis=1,
    )


def _one_blas_thread():
    """A context that runs BLAS on one thread, or does nothing without ``threadpoolctl``.

    The pipeline's BLAS products are (N, 3) by (3, 3) or (3,), which are memory-bound. In a
    frame with the robot's ray cast (Embree's worker threads), OpenBLAS on two threads made
    the whole frame cost 15-40 % more CPU time than on one (``benches/bench_perception.py``
    against ``OPENBLAS_NUM_THREADS=1``); without the ray cast it made no difference.
    """
    global _BLAS
    if _BLAS is None:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # an optional speed-up
            _BLAS = False
        else:
            _BLAS = ThreadpoolController()
    return _BLAS.limit(limits=1, user_api="blas") if _BLAS else contextlib.nullcontext()


_BLAS = None


def segment_frame(
    frame, robot_state=None, config: SegmentationConfig = SegmentationConfig()
) -> Segmentation:
    """Segment an RGB-D frame into parts; see :func:`segment` (this also returns labels,
    the plane, the table mask, the measured depth noise and per-stage timings).
    """
    with _one_blas_thread():
        return _segment_frame(frame, robot_state, config)


def _voxel_scale(levels):
    """Voxel edge over ``voxel_size`` of each level (``artreg_core::perception::level_size``)."""
    return np.sqrt(2.0) ** np.asarray(levels, dtype=np.float64)


def _segment_frame(frame, robot_state, config: SegmentationConfig) -> Segmentation:
    _check_frame(frame)
    if not isinstance(config, SegmentationConfig):
        raise TypeError(f"config must be a SegmentationConfig, got {type(config).__name__}")
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    depth = np.asarray(frame.depth, dtype=np.float64)
    rgb = np.asarray(frame.rgb)
    intr = frame.intrinsics
    h, w = depth.shape
    labels_img = np.full((h, w), -1, dtype=np.int32)
    world_T_camera = np.asarray(frame.world_T_camera, dtype=np.float64)
    rot, trans = world_T_camera[:3, :3], world_T_camera[:3, 3]
    empty = Segmentation([], labels_img, None, np.zeros((h, w), dtype=bool), timings)

    # The plane is fitted on every `plane_stride`-th pixel, then applied to all pixels in the
    # image domain (Rust: the heights, the noise and the masks in one pass).
    t0 = time.perf_counter()
    s = config.plane_stride
    rows, cols = np.nonzero(depth[::s, ::s] > 0)
    rows, cols = rows * s, cols * s
    if rows.size < 3:
        timings["total"] = time.perf_counter() - t_all
        return empty
    sample = _back_project(depth, intr, rows, cols) @ rot.T + trans
    plane = fit_plane(
        sample,
        distance_threshold=config.plane_distance,
        iterations=config.plane_iterations,
        viewpoint=trans,
        seed=config.seed,
    )
    # Without enough table to measure its noise against depth, the spread of the sample's
    # inliers (median absolute deviation / 0.6745: a Gaussian's sigma, robust to the few
    # object points within the inlier distance) is the noise at every depth.
    resid = np.abs(sample[plane.inliers] @ plane.normal + plane.d)
    fallback = float(np.median(resid)) / 0.6745 if resid.size else config.plane_distance
    split = frame_split(
        depth,
        intr.fx,
        intr.fy,
        intr.cx,
        intr.cy,
        rot.T @ plane.normal,
        float(plane.d + plane.normal @ trans),
        config.plane_distance,
        config.table_sigmas,
        config.min_table_band,
        config.foot_sigmas,
        config.max_height,
        s,
        _NOISE_BINS,
        _NOISE_MIN_SAMPLES,
        fallback,
    )
    table = split["table"]
    noise = RangeNoise(split["pixel_noise"], split["block_noise"], split["measured"])
    kept, foot = split["kept"], split["foot"]
    pts = frame_points(depth, intr.fx, intr.fy, intr.cx, intr.cy, world_T_camera, kept)
    f_pts = frame_points(depth, intr.fx, intr.fy, intr.cx, intr.cy, world_T_camera, foot)
    pix = np.stack(np.divmod(kept, w), axis=1)
    f_pix = np.stack(np.divmod(foot, w), axis=1)
    rgb_flat = rgb.reshape(-1, 3)
    # (np.take throughout: fancy indexing of (N, k) arrays costs 5-10x more in NumPy 2.)
    cols_rgb = np.take(rgb_flat, kept, axis=0) / 255.0
    keep_img = np.zeros(h * w, dtype=bool)
    keep_img[kept] = True
    keep_img = keep_img.reshape(h, w)
    timings["plane"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if robot_state is not None and len(pts):
        on_robot = robot_points_mask(
            np.concatenate([pts, f_pts]),
            robot_state,
            margin=config.robot_margin,
            viewpoint=trans,
            pixels=np.concatenate([pix, f_pix]),
        )
        on_robot, foot_on_robot = on_robot[: len(pts)], on_robot[len(pts) :]
        keep_img.ravel()[kept[on_robot]] = False
        off = ~on_robot
        pts, cols_rgb, pix = (np.compress(off, a, axis=0) for a in (pts, cols_rgb, pix))
        kept = kept[off]
        f_off = ~foot_on_robot
        f_pix, f_pts, foot = (
            np.compress(f_off, f_pix, axis=0),
            np.compress(f_off, f_pts, axis=0),
            foot[f_off],
        )
    timings["robot"] = time.perf_counter() - t0
    if len(pts) <= config.neighbours:
        timings["total"] = time.perf_counter() - t_all
        return Segmentation([], labels_img, plane, table, timings, noise)

    t0 = time.perf_counter()
    # Image work from here on is cropped to the kept pixels' bounding box (+1 pixel), a
    # fraction of the frame; the principal point moves with the crop.
    r0, c0 = max(int(pix[:, 0].min()) - 1, 0), max(int(pix[:, 1].min()) - 1, 0)
    r1, c1 = int(pix[:, 0].max()) + 2, int(pix[:, 1].max()) + 2
    crop_depth = depth[r0:r1, c0:c1]
    ccx, ccy = intr.cx - c0, intr.cy - r0
    rim = boundary_pixels(
        crop_depth,
        keep_img[r0:r1, c0:c1],
        intr.fx,
        intr.fy,
        ccx,
        ccy,
        jump_factor=config.jump_factor,
        valley_depth=config.valley_depth,
        valley_stencil=config.valley_stencil,
        valley_noise=(config.valley_noise_factor, *noise.pixel),
    ).ravel()[(pix[:, 0] - r0) * crop_depth.shape[1] + (pix[:, 1] - c0)]
    inner = np.flatnonzero(~rim)
    timings["boundaries"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    # Voxel means: averaging a voxel's pixels divides the depth noise and the low-light colour
    # noise before any normal or colour is compared; where the noise averages away less, the
    # voxels are larger.
    z_px = depth.ravel()[kept]
    node_edge = (config.node_noise_factor, *noise.block)
    group, vox_level, vox_pts, vox_cols = voxel_means(
        np.take(pts, inner, axis=0),
        np.take(cols_rgb, inner, axis=0),
        z_px[inner],
        config.voxel_size,
        node_edge,
    )
    vox_scale = _voxel_scale(vox_level)
    timings["downsample"] = time.perf_counter() - t0

    # The free-space test reads a 3x3 box-filtered depth: it divides the per-pixel noise by
    # three while a 2-pixel-wide gap keeps two thirds of its depth step.
    smooth_depth = uniform_filter(crop_depth, size=3, mode="nearest")
    cam_T_world = np.linalg.inv(world_T_camera)
    depth_view = (smooth_depth, intr.fx, intr.fy, ccx, ccy, cam_T_world)
    vox_labels, born = _label_regions(
        vox_pts,
        vox_cols,
        trans,
        config,
        vox_scale,
        depth_view=depth_view,
        timings=timings,
        gap_noise=(config.gap_noise_factor, *noise.block),
    )

    t0 = time.perf_counter()
    point_labels = np.full(len(pts), -1, dtype=np.intp)
    point_labels[inner] = vox_labels[group]
    # Boundary pixels, and points whose voxels fell out (outliers, slivers of steep side faces
    # seen edge-on, too sparse to grow), take the label of the nearest labelled voxel in reach.
    labelled = np.flatnonzero(vox_labels >= 0)
    todo = np.flatnonzero(point_labels < 0)
    lab_pts = np.take(vox_pts, labelled, axis=0)
    # (The searches' grid: twice the voxel spacing, whatever their reach.)
    cell = 2.0 * config.voxel_size * float(np.median(vox_scale))
    if labelled.size and todo.size:
        queries = np.take(pts, todo, axis=0)
        near, _ = cloud_knn_within(lab_pts, queries, 1, config.fill_distance, cell)
        hit = near[:, 0] >= 0
        point_labels[todo[hit]] = vox_labels[labelled[near[hit, 0]]]
    # What is still unlabelled lies farther than `fill_distance` from every region: a strip
    # of a stacked pair's lower part made of boundary pixels (its side faces seen edge-on
    # are all depth jumps) is one; it is a part of its own when it has the voxels for one.
    # The regions that leftover_parts made among the voxels join in, so that the pieces of
    # one part (the part under a lid can show on both sides of it) are joined.
    born_label = np.zeros(int(vox_labels.max()) + 2 if vox_labels.size else 1, dtype=bool)
    born_label[vox_labels[born]] = True
    born_label[-1] = True
    rest = np.flatnonzero(born_label[point_labels])  # label -1 reads the last entry
    ref = labelled[~born[labelled]]
    if ref.size and rest.size >= min(config.min_part_points, config.min_adopt_points):
        rest_px_pts = np.take(pts, rest, axis=0)
        rest_group, rest_level, rest_pts, rest_cols = voxel_means(
            rest_px_pts, np.take(cols_rgb, rest, axis=0), z_px[rest], config.voxel_size, node_edge
        )
        rest_scale = _voxel_scale(rest_level)
        ref_pts, ref_cols = np.take(vox_pts, ref, axis=0), np.take(vox_cols, ref, axis=0)
        rest_labels = _leftover(
            config,
            rest_pts,
            rest_cols,
            ref_pts,
            vox_labels[ref],
            ref_cols,
            2.0 * config.fill_distance,
            adopt=True,
            scale=rest_scale,
        )
        rest_labels = _edge_on_strips(
            config,
            rest_labels,
            rest_pts,
            rest_cols,
            rest_scale,
            rest_group,
            rest_px_pts,
            np.take(pix, rest, axis=0) - [r0, c0],
            crop_depth.shape,
            ref_pts,
            vox_labels[ref],
            ref_cols,
        )
        point_labels[rest] = rest_labels[rest_group]
    # The foot of every part: a band of ~3 mm above the table that the table's own noise
    # reaches too. Its pixels within `foot_distance` (times the voxel's scale) of a part's
    # voxels are that part's (a table pixel beside a part's foot is farther from its voxels,
    # which are >= 3.5 sigma above the table, than the foot's own pixels are).
    if labelled.size and len(f_pts):
        reach = config.foot_distance * float(vox_scale[labelled].max())
        near, dist = cloud_knn_within(lab_pts, f_pts, 1, reach, cell)
        near, dist = near[:, 0], dist[:, 0]
        on_foot = np.flatnonzero(near >= 0)
        # (Not from the regions the leftover step replaced: their numbers are stale.)
        vox = labelled[near[on_foot]]
        on_foot = on_foot[(dist[on_foot] < config.foot_distance * vox_scale[vox]) & ~born[vox]]
        pts = np.concatenate([pts, np.take(f_pts, on_foot, axis=0)])
        cols_rgb = np.concatenate([cols_rgb, np.take(rgb_flat, foot[on_foot], axis=0) / 255.0])
        pix = np.concatenate([pix, np.take(f_pix, on_foot, axis=0)])
        kept = np.concatenate([kept, foot[on_foot]])
        point_labels = np.concatenate([point_labels, vox_labels[labelled[near[on_foot]]]])
    # Largest first, without the numbers of the regions replaced above.
    point_labels = regions.compact(point_labels)
    timings["relabel"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    parts = build_parts(pts, cols_rgb, pix, point_labels, plane.normal)
    on = point_labels >= 0
    labels_img.ravel()[kept[on]] = point_labels[on]
    timings["parts"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_all
    return Segmentation(parts, labels_img, plane, table, timings, noise)


def segment(
    frame, robot_state=None, config: SegmentationConfig = SegmentationConfig()
) -> list[Part]:
    """Segment an RGB-D frame into parts with principal-axes frames (paper Sec. 3.4.1).

    Parameters
    ----------
    frame : artreg.robots.RGBDFrame
        A registered RGB-D frame (any camera; world pose of the camera included).
    robot_state : ArmState or sequence of ArmState, optional
        Arms whose posed link meshes are removed from the cloud.
    config : SegmentationConfig
        Thresholds and sizes.

    Returns
    -------
    list of Part
        Largest first; empty if nothing stands on the support plane.

    Raises
    ------
    TypeError
        If ``frame`` is not an RGB-D frame or ``config`` not a SegmentationConfig.
    ValueError
        If the frame's depth holds NaN.
    """
    return segment_frame(frame, robot_state, config).parts
