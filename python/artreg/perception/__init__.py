"""Perception: from a raw RGB-D frame to parts with frames (paper Sec. 3.4.1).

:func:`segment` runs the whole pipeline; each stage is usable on its own:
:func:`fit_plane` (RANSAC support plane), :func:`robot_points_mask` (robot bodies from their
posed link meshes), :func:`statistical_inliers` (outliers), :func:`voxel_groups`
(downsampling that keeps pixel indices), :func:`estimate_normals`, :func:`label_regions`
(region growing and colour merging), :func:`part_frame` / :func:`part_frames` (principal
axes and oriented bounding box, of one part or many) and :class:`PartCountBelief` (how
many parts, across frames). :class:`RangeNoise` is the depth noise against range that
:func:`segment_frame` measures on the support plane and scales its lengths by.

Needs the ``perception`` extra (scipy; open3d for the robot-body distance queries). The
frame split, voxel means, the region-growing graph (neighbours, outliers, normals, edge
tests), components, boundary pixels and RANSAC scores run in the Rust core (``artreg._core``,
``crates/artreg-core/src/perception/``).
"""

from artreg.perception.colour import colour_distance
from artreg.perception.downsample import group_means, voxel_groups, voxel_index
from artreg.perception.frames import PartFrame, part_frame, part_frames
from artreg.perception.noise import RangeNoise
from artreg.perception.normals import estimate_normals
from artreg.perception.outliers import statistical_inliers
from artreg.perception.parts import Part, PartCountBelief
from artreg.perception.plane import Plane, above_plane_mask, fit_plane
from artreg.perception.robot import robot_points_mask
from artreg.perception.segment import (
    Segmentation,
    SegmentationConfig,
    build_parts,
    label_regions,
    segment,
    segment_frame,
)

__all__ = [
    "Part",
    "PartCountBelief",
    "PartFrame",
    "Plane",
    "RangeNoise",
    "Segmentation",
    "SegmentationConfig",
    "above_plane_mask",
    "build_parts",
    "colour_distance",
    "estimate_normals",
    "fit_plane",
    "group_means",
    "label_regions",
    "part_frame",
    "part_frames",
    "robot_points_mask",
    "segment",
    "segment_frame",
    "statistical_inliers",
    "voxel_groups",
    "voxel_index",
]
