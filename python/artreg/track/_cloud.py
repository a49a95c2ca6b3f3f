"""Parts of a cloud without an image: the stand-in :class:`~artreg.track.FrameTracker` uses
for unorganised clouds until ``artreg.perception.segment_cloud`` (issue 26) replaces it.

Support plane by RANSAC (:func:`artreg.perception.fit_plane`), the points above its noise
band, Euclidean clusters of those (connected components of the neighbour pairs closer than
``cluster_distance``, as PCL's ``EuclideanClusterExtraction``), and one
:class:`~artreg.perception.Part` per cluster of at least ``min_points``, largest first.
The pipeline reads only ``.parts`` and ``.plane`` of what this returns, so swapping in the
perception module's function is the one import in ``pipeline.py``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["CloudSegmentation", "segment_cloud"]


class CloudSegmentation(NamedTuple):
    """The parts (largest first) and the support plane (None without one)."""

    parts: list[Any]
    plane: Any


def segment_cloud(
    points: NDArray[np.float64],
    colors: NDArray[np.float64] | None = None,
    *,
    viewpoint: NDArray[np.float64] | None = None,
    plane_distance: float = 0.008,
    table_sigmas: float = 4.5,
    min_band: float = 0.002,
    max_height: float = 0.5,
    cluster_distance: float = 0.01,
    neighbours: int = 10,
    min_points: int = 30,
    seed: int = 0,
) -> CloudSegmentation:
    """Segment a world-frame cloud (N, 3) into the parts standing on its support plane.

    The band above the plane that is left out is ``table_sigmas`` robust standard deviations
    of the plane's inliers' distances, within ``[min_band, plane_distance]``; ``viewpoint``
    (the sensor's position) orients the plane's normal, else the side most points are on.
    """
    from artreg._core import cloud_knn, graph_components
    from artreg.perception import above_plane_mask, build_parts, fit_plane
    from artreg.perception.regions import compact, knn_edges

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) < 3:
        return CloudSegmentation([], None)
    try:
        plane = fit_plane(pts, distance_threshold=plane_distance, viewpoint=viewpoint, seed=seed)
    except ValueError:  # degenerate: no plane, no parts
        return CloudSegmentation([], None)
    height = pts @ plane.normal + plane.d
    inlier = height[plane.inliers]
    sigma = 1.4826 * float(np.median(np.abs(inlier - np.median(inlier)))) if inlier.size else 0.0
    band = float(np.clip(table_sigmas * sigma, min_band, plane_distance))
    keep = np.flatnonzero(above_plane_mask(pts, plane, min_height=band, max_height=max_height))
    if len(keep) < max(min_points, 2):
        return CloudSegmentation([], plane)
    above = pts[keep]
    k = min(neighbours, len(above) - 1)
    nbr, dist = cloud_knn(above, k, cluster_distance)
    edges = knn_edges(nbr, dist, cluster_distance)
    labels = graph_components(len(above), edges.astype(np.int64)).astype(np.intp)
    sizes = np.bincount(labels)
    labels[sizes[labels] < min_points] = -1
    labels = compact(labels)
    cols = np.full((len(pts), 3), 0.5) if colors is None else np.asarray(colors, np.float64)
    parts = build_parts(
        above, cols[keep], np.zeros((len(above), 2), np.int64), labels, plane.normal
    )
    return CloudSegmentation(parts, plane)
