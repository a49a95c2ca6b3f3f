"""Region growing as connected components of a kd-tree neighbour graph (paper Sec. 3.4.1).

PCL's region growing (Rusu 2008) grows from seeds across neighbours that pass a smoothness
and a colour test, then merges regions of similar colour. Growing from seeds across passing
edges until no seed is left is exactly the connected components of the graph of passing
edges, so the whole step is a handful of vectorised edge tests and one
``scipy.sparse.csgraph.connected_components`` call: no per-point Python loop.

Geometry test of an edge (i, j), with unit offset x = (p_j - p_i) / |p_j - p_i|:

- smooth: the normals agree within ``max_normal_angle`` and x lies in the tangent plane
  (|n . x| small), which cuts steps between parallel faces; or
- convex: (n_i - n_j) . (p_i - p_j) > 0 by a margin (the LCCP criterion, Stein et al. 2014):
  the faces of one box meet at convex edges, while two touching parts meet in a concave
  crease, which is what keeps touching parts of one colour apart.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from artreg.perception.colour import feature_distance


def knn_edges(
    neighbours: NDArray[np.intp], distances: NDArray[np.float64], max_distance: float
) -> NDArray[np.intp]:
    """Undirected edges (i < j, unique) of a k-nearest-neighbour graph, capped in length.

    Parameters
    ----------
    neighbours, distances : ndarray, shape (N, k)
        Output of ``cKDTree.query(points, k)`` (column 0 being each point itself).
    max_distance : float
        Longer neighbour pairs are not edges (metres).

    Returns
    -------
    ndarray of intp, shape (E, 2)
    """
    n, k = neighbours.shape
    src = np.repeat(np.arange(n), k)
    dst = neighbours.ravel()
    ok = (distances.ravel() <= max_distance) & (dst != src) & (dst < n)
    a, b = src[ok], dst[ok]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = np.unique(lo.astype(np.int64) * n + hi)
    return np.stack([key // n, key % n], axis=1).astype(np.intp)


def geometry_test(
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    edges: NDArray[np.intp],
    *,
    max_normal_angle: float,
    max_tangent_offset: float,
    convex_margin: float,
) -> NDArray[np.bool_]:
    """Edges passing the smoothness-or-convexity test (see the module docstring).

    Parameters
    ----------
    points, normals : ndarray, shape (N, 3)
    edges : ndarray, shape (E, 2)
    max_normal_angle : float
        Radians between the two normals for a smooth edge.
    max_tangent_offset : float
        Largest |n . x| (sine of the edge's elevation off the tangent plane) for a smooth edge.
    convex_margin : float
        Least (n_i - n_j) . x_ij for a convex edge, with x_ij the unit offset i - j.
    """
    i, j = edges[:, 0], edges[:, 1]
    ni, nj = normals[i], normals[j]
    x = points[i] - points[j]
    x /= np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)
    cos = np.einsum("ij,ij->i", ni, nj)
    navg = ni + nj
    navg /= np.maximum(np.linalg.norm(navg, axis=1, keepdims=True), 1e-12)
    smooth = (cos >= np.cos(max_normal_angle)) & (
        np.abs(np.einsum("ij,ij->i", navg, x)) <= max_tangent_offset
    )
    convex = np.einsum("ij,ij->i", ni - nj, x) > convex_margin
    return smooth | convex


def colour_test(
    features: NDArray[np.float64],
    edges: NDArray[np.intp],
    *,
    threshold: float,
    brightness_weight: float,
) -> NDArray[np.bool_]:
    """Edges whose end colours (features of :func:`colour_features`) are within threshold."""
    return (
        feature_distance(features[edges[:, 0]], features[edges[:, 1]], brightness_weight)
        <= threshold
    )


def components(n: int, edges: NDArray[np.intp], keep: NDArray[np.bool_]) -> NDArray[np.intp]:
    """Connected-component label of each of ``n`` nodes over the kept edges."""
    e = edges[keep]
    graph = coo_matrix((np.ones(len(e), dtype=np.int8), (e[:, 0], e[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.astype(np.intp)


def compact(labels: NDArray[np.intp]) -> NDArray[np.intp]:
    """Relabel to 0..R-1 by decreasing region size (ties: by old label); -1 stays -1."""
    out = np.full(labels.shape, -1, dtype=np.intp)
    valid = labels >= 0
    if not valid.any():
        return out
    uniq, inv, counts = np.unique(labels[valid], return_inverse=True, return_counts=True)
    order = np.lexsort((uniq, -counts))
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    out[valid] = rank[inv]
    return out


def _region_pairs(labels, edges, mask):
    """Distinct region pairs (a < b) joined by the masked edges, with their edge counts."""
    la, lb = labels[edges[mask, 0]], labels[edges[mask, 1]]
    ok = (la != lb) & (la >= 0) & (lb >= 0)
    lo, hi = np.minimum(la[ok], lb[ok]), np.maximum(la[ok], lb[ok])
    n = int(labels.max()) + 1
    key, counts = np.unique(lo.astype(np.int64) * n + hi, return_counts=True)
    return key // n, key % n, counts


def merge_similar_colour(
    labels: NDArray[np.intp],
    edges: NDArray[np.intp],
    candidates: NDArray[np.bool_],
    features: NDArray[np.float64],
    *,
    threshold: float,
    brightness_weight: float,
) -> NDArray[np.intp]:
    """Merge adjacent regions whose mean colours are within ``threshold``.

    Per-edge colour tests are noisy in low light; a region's mean colour is not. Only regions
    joined by ``candidates`` edges (those that passed geometry and free space but failed the
    per-edge colour test) are merged, so a concave crease or a gap still separates parts.

    Returns
    -------
    ndarray of intp
        Compact labels (see :func:`compact`).
    """
    labels = compact(labels)
    if labels.max() < 1:
        return labels
    a, b, _ = _region_pairs(labels, edges, candidates)
    if a.size == 0:
        return labels
    r = int(labels.max()) + 1
    valid = labels >= 0
    counts = np.bincount(labels[valid], minlength=r).astype(np.float64)
    mean = (
        np.stack(
            [np.bincount(labels[valid], weights=features[valid, c], minlength=r) for c in range(4)],
            axis=1,
        )
        / counts[:, None]
    )
    close = feature_distance(mean[a], mean[b], brightness_weight) <= threshold
    graph = coo_matrix((np.ones(int(close.sum())), (a[close], b[close])), shape=(r, r))
    _, group = connected_components(graph, directed=False)
    out = labels.copy()
    out[valid] = group[labels[valid]]
    return compact(out)


def absorb_small(
    labels: NDArray[np.intp],
    edges: NDArray[np.intp],
    allowed: NDArray[np.bool_],
    min_size: int,
    *,
    rounds: int = 3,
) -> NDArray[np.intp]:
    """Give each region under ``min_size`` nodes to the big neighbour it shares most edges with.

    Small regions are mostly slivers where normals blend along an edge of one part (PCL's
    region growing RGB does the same). A small region with no ``allowed`` edge to a big one
    (an isolated speck) is dropped (-1).
    """
    labels = compact(labels)
    for _ in range(rounds):
        if labels.max() < 0:
            break
        size = np.bincount(labels[labels >= 0])
        small = size < min_size
        if not small.any():
            break
        a, b, cnt = _region_pairs(labels, edges, allowed)
        # Both directions: small region -> big neighbour, keep the best-connected one.
        src = np.concatenate([a, b])
        dst = np.concatenate([b, a])
        cnt = np.concatenate([cnt, cnt])
        ok = small[src] & ~small[dst]
        if not ok.any():
            break
        src, dst, cnt = src[ok], dst[ok], cnt[ok]
        order = np.lexsort((dst, -cnt, src))
        first = np.ones(order.size, dtype=bool)
        first[1:] = src[order[1:]] != src[order[:-1]]
        mapping = np.arange(size.size)
        mapping[src[order[first]]] = dst[order[first]]
        valid = labels >= 0
        labels = labels.copy()
        labels[valid] = mapping[labels[valid]]
        labels = compact(labels)
    if labels.max() < 0:
        return labels
    size = np.bincount(labels[labels >= 0])
    labels = labels.copy()
    labels[(labels >= 0) & (size[np.maximum(labels, 0)] < min_size)] = -1
    return compact(labels)
