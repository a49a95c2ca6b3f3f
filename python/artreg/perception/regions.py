"""Region growing as connected components of a neighbour graph (paper Sec. 3.4.1).

PCL's region growing (Rusu 2008) grows from seeds across neighbours that pass a smoothness
and a colour test, then merges regions of similar colour. Growing from seeds across passing
edges until no seed is left is exactly the connected components of the graph of passing
edges, so the whole step is one pass of edge tests and one union-find, in Rust
(``artreg._core.region_graph`` builds the k-nearest-neighbour graph of the voxels and tests
every edge; ``graph_components`` labels the components): no per-point Python loop. The
functions here work on regions: absorbing, merging, adopting and spreading labels.

Geometry test of an edge (i, j), with unit offset x = (p_i - p_j) / |p_i - p_j|:

- smooth: the normals agree within ``max_normal_angle`` and x lies in the tangent plane
  (|n . x| small, n the mean normal), which cuts steps between parallel faces; or
- convex: (n_i - n_j) . x > 0 by a margin (the LCCP criterion, Stein et al. 2014):
  the faces of one box meet at convex edges, while two touching parts meet in a concave
  crease, which is what keeps touching parts of one colour apart; so a smooth edge that
  turns concave by more than a tolerance is cut too.

Colour test: the distance of :mod:`artreg.perception.colour` between the ends' colours.
Free-space test: :func:`artreg.perception.gaps.crosses_gap`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from artreg._core import cloud_knn_within, cloud_pairs, graph_components, spread_labels
from artreg.perception.colour import colour_features, feature_distance
from artreg.perception.downsample import group_means


def knn_edges(
    neighbours: NDArray[np.intp], distances: NDArray[np.float64], max_distance: float
) -> NDArray[np.intp]:
    """Undirected edges (i < j) of a k-nearest-neighbour graph, capped in length.

    Each pair is kept from the list of its lower-indexed point only, which makes the edges
    unique without a sort; a pair where only the higher-indexed point lists the other is
    dropped (rare on a surface sampled evenly, and harmless to connectivity).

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
    ok = (distances.ravel() <= max_distance) & (dst > src) & (dst < n)
    return np.stack([src[ok], dst[ok]], axis=1).astype(np.intp)


def components(n: int, edges: NDArray[np.intp], keep: NDArray[np.bool_]) -> NDArray[np.intp]:
    """Connected-component label of each of ``n`` nodes over the kept edges, numbered by
    their lowest node (as ``scipy.sparse.csgraph.connected_components``; union-find in Rust,
    without the sparse matrix: ~10x cheaper on the pipeline's ~25k edges)."""
    kept = np.compress(keep, edges, axis=0).astype(np.int64, copy=False)
    return graph_components(n, kept).astype(np.intp)


def compact(labels: NDArray[np.intp]) -> NDArray[np.intp]:
    """Relabel to 0..R-1 by decreasing region size (ties: by old label); -1 stays -1."""
    out = np.full(labels.shape, -1, dtype=np.intp)
    valid = labels >= 0
    if not valid.any():
        return out
    # Counting beats sorting: labels are small integers (at most the node count).
    lab = labels[valid]
    counts = np.bincount(lab)
    uniq = np.flatnonzero(counts)
    order = uniq[np.lexsort((uniq, -counts[uniq]))]
    rank = np.full(counts.size, -1, dtype=np.intp)
    rank[order] = np.arange(order.size)
    out[valid] = rank[lab]
    return out


def _region_pairs(labels, edges, mask=None, weights=None):
    """Distinct region pairs (a < b) joined by the masked edges (all without a mask), with
    their (weighted) counts."""
    if mask is None:
        la, lb = labels[edges[:, 0]], labels[edges[:, 1]]
    else:
        masked = np.compress(mask, edges, axis=0)
        la, lb = labels[masked[:, 0]], labels[masked[:, 1]]
    ok = np.flatnonzero((la != lb) & (la >= 0) & (lb >= 0))
    la, lb = la[ok], lb[ok]
    lo, hi = np.minimum(la, lb), np.maximum(la, lb)
    n = int(labels.max()) + 1
    key, inverse = np.unique(lo.astype(np.int64) * n + hi, return_inverse=True)
    if weights is None:
        w = None
    else:
        w = (weights if mask is None else weights[mask])[ok]
    return key // n, key % n, np.bincount(inverse, weights=w, minlength=key.size)


def merge_similar_colour(
    labels: NDArray[np.intp],
    edges: NDArray[np.intp],
    candidates: NDArray[np.bool_],
    colors: NDArray[np.float64],
    *,
    threshold: float,
    brightness_weight: float,
    min_fraction: float = 0.2,
    min_edges: int = 5,
) -> NDArray[np.intp]:
    """Merge adjacent regions whose mean colours are within ``threshold``.

    Per-edge colour tests are noisy in low light; a region's mean colour (RGB averaged over
    hundreds of pixels) is not, so it is compared without the dark floor the per-point
    features need, which would otherwise pull a dark side face's hue towards grey. Only
    regions joined by ``candidates`` edges (those that passed geometry and free space but
    failed the per-edge colour test) are merged, and only when these make at least
    ``min_fraction`` of all the edges between the two, and at least ``min_edges``: a
    colour-noise split is crossed by edges that pass geometry, a crease or a gap between two
    parts by a few stray ones.

    Returns
    -------
    ndarray of intp
        Compact labels (see :func:`compact`).
    """
    labels = compact(labels)
    if labels.max() < 1:
        return labels
    a, b, n_cand = _region_pairs(labels, edges, candidates)
    if a.size == 0:
        return labels
    r = int(labels.max()) + 1
    a_all, b_all, n_all = _region_pairs(labels, edges)
    total = n_all[np.searchsorted(a_all * r + b_all, a * r + b)]
    valid = labels >= 0
    mean = colour_features(
        group_means(np.compress(valid, colors, axis=0), labels[valid]), floor=1e-3
    )
    close = (feature_distance(mean[a], mean[b], brightness_weight) <= threshold) & (
        n_cand >= np.maximum(min_fraction * total, min_edges)
    )
    graph = coo_matrix((np.ones(int(close.sum())), (a[close], b[close])), shape=(r, r))
    _, group = connected_components(graph, directed=False)
    out = labels.copy()
    out[valid] = group[labels[valid]]
    return compact(out)


def absorb_small(
    labels: NDArray[np.intp],
    edges: NDArray[np.intp],
    convexity: NDArray[np.float64],
    min_size: int,
    *,
    rounds: int = 3,
    keep: NDArray[np.bool_] | None = None,
) -> NDArray[np.intp]:
    """Give each region under ``min_size`` nodes to the neighbour it meets most convexly.

    Small regions are slivers where normals blend along an edge of a part and specks that
    colour noise broke off (PCL's region growing RGB absorbs them too). The neighbour is
    chosen by the edges joining the two, whatever the tests said, a convex edge counting 100
    times a plain one, so a sliver goes to the part it folds over and not to the one it meets
    in a concave crease. A small region with no big neighbour is dropped (-1). Nodes marked
    in ``keep`` (see :func:`distinct_small`) count as big: their regions stay.
    """
    labels = compact(labels)
    weight = np.where(convexity > 0.0, 100.0, 1.0)
    for _ in range(rounds):
        if labels.max() < 0:
            return labels
        valid = labels >= 0
        small = _small(labels, valid, min_size, keep)
        if not small.any():
            break
        a, b, score = _region_pairs(labels, edges, weights=weight)
        src = np.concatenate([a, b])
        dst = np.concatenate([b, a])
        score = np.concatenate([score, score])
        ok = small[src] & ~small[dst]
        if not ok.any():
            break
        src, dst, score = src[ok], dst[ok], score[ok]
        order = np.lexsort((dst, -score, src))
        first = np.ones(order.size, dtype=bool)
        first[1:] = src[order[1:]] != src[order[:-1]]
        mapping = np.arange(small.size)
        mapping[src[order[first]]] = dst[order[first]]
        labels = labels.copy()
        labels[valid] = mapping[labels[valid]]
        labels = compact(labels)
    if labels.max() < 0:
        return labels
    valid = labels >= 0
    small = _small(labels, valid, min_size, keep)
    labels = labels.copy()
    labels[valid & small[np.maximum(labels, 0)]] = -1
    return compact(labels)


def _small(labels, valid, min_size, keep):
    small = np.bincount(labels[valid]) < min_size
    if keep is not None:
        small &= np.bincount(labels[valid], weights=~keep[valid]) > 0
    return small


def distinct_small(
    labels: NDArray[np.intp],
    edges: NDArray[np.intp],
    colors: NDArray[np.float64],
    *,
    min_size: int,
    max_size: int,
    threshold: float,
    brightness_weight: float,
) -> NDArray[np.bool_]:
    """Nodes of regions of ``min_size`` to ``max_size`` nodes whose mean colour is farther
    than ``threshold`` from that of every region of ``max_size`` or more they touch.

    A colour-noise speck has its part's colour; a sliver of a part under another one of a
    different colour (the lower part of a stacked pair, hidden but for a strip) does not, and
    would otherwise be absorbed into it.
    """
    out = np.zeros(len(labels), dtype=bool)
    valid = labels >= 0
    if not valid.any():
        return out
    sizes = np.bincount(labels[valid])
    cand = (sizes >= min_size) & (sizes < max_size)
    if not cand.any():
        return out
    a, b, _ = _region_pairs(labels, edges)
    mean = colour_features(
        group_means(np.compress(valid, colors, axis=0), labels[valid]), floor=1e-3
    )
    # Only big neighbours count: specks around a sliver are its own part's noise.
    big = sizes >= max_size
    near = feature_distance(mean[a], mean[b], brightness_weight) <= threshold
    close = np.zeros(sizes.size, dtype=bool)
    close[a[near & big[b]]] = True
    close[b[near & big[a]]] = True
    meets = np.zeros(sizes.size, dtype=bool)
    meets[a[big[b]]] = True
    meets[b[big[a]]] = True
    ok = cand & ~close & meets
    out[valid] = ok[labels[valid]]
    return out


def adopt_edge_on(
    labels: NDArray[np.intp],
    edges: NDArray[np.intp],
    side: NDArray[np.bool_],
    joined: NDArray[np.bool_],
    allowed: NDArray[np.bool_],
    convexity: NDArray[np.float64],
    colors: NDArray[np.float64],
    *,
    min_size: int,
    min_alone: int,
    attach_ratio: float,
    convex_margin: float,
    threshold: float,
    brightness_weight: float,
    rounds: int = 3,
) -> NDArray[np.intp]:
    """Regions for the faces seen edge-on: a part's side face, or a part of its own.

    Faces seen edge-on (``side``) do not grow regions with the faces seen face-on, but grow
    among themselves over the ``joined`` edges. An edge-on component of ``min_size`` nodes
    or more is then:

    - a side face of the one region it meets over at least ``attach_ratio * sqrt(size)``
      convex ``allowed`` edges (a box's convex edge between its top and a side face runs
      along the whole face, so the count grows as the face's side, the square root of its
      node count) with a similar mean colour: it joins that region. Rounds repeat this, so
      a second side face joins through the first (a box's vertical edge);
    - a part of its own when it meets no region so and has ``min_alone`` nodes: a part whose
      faces are all seen edge-on (the lower part of a stacked pair seen from its side, a
      pair that toppled) meets the other part in a concave crease, over a few stray edges;
    - otherwise (several regions: flush side walls of two parts, one plane to every local
      test; or too small to stand alone) left -1, for :func:`propagate` to split.

    Returns
    -------
    ndarray of intp
        Labels; new regions numbered after the existing ones (not compacted).
    """
    out = labels.copy()
    i, j = edges[:, 0], edges[:, 1]
    comp = components(len(labels), edges, joined & side[i] & side[j])
    comp[~side | (labels >= 0)] = -1
    on = comp >= 0
    if not on.any():
        return out
    # Low-light colour noise breaks an edge-on face into pieces: merge pieces of one colour
    # first (as for the regions), so that a face is judged whole.
    comp = merge_similar_colour(
        comp,
        edges,
        allowed & ~joined,
        colors,
        threshold=threshold,
        brightness_weight=brightness_weight,
    )
    on = comp >= 0
    sizes = np.bincount(comp[on])
    comp[on] = np.where(sizes[comp[on]] >= min_size, comp[on], -1)
    on = comp >= 0
    if not on.any():
        return out
    _, comp[on] = np.unique(comp[on], return_inverse=True)
    n_comp = int(comp.max()) + 1
    sizes = np.bincount(comp[on])
    need = np.maximum(attach_ratio * np.sqrt(sizes), 1.0)
    comp_mean = colour_features(group_means(np.compress(on, colors, axis=0), comp[on]), floor=1e-3)
    convex = allowed & (convexity > convex_margin)
    ec = np.concatenate([comp[i[convex]], comp[j[convex]]])
    other = np.concatenate([j[convex], i[convex]])
    mine = ec >= 0
    ec, other = ec[mine], other[mine]
    done = np.zeros(n_comp, dtype=bool)
    for _ in range(rounds):
        lab = out >= 0
        if not lab.any():
            break
        n_reg = int(out.max()) + 1
        ra = out[other]
        ok = (ra >= 0) & ~done[ec]
        counts = np.bincount(ec[ok] * n_reg + ra[ok], minlength=n_comp * n_reg)
        attached = counts.reshape(n_comp, n_reg) >= need[:, None]
        ci, ri = np.nonzero(attached)
        if ci.size == 0:
            break
        reg_mean = colour_features(
            group_means(np.compress(lab, colors, axis=0), out[lab]), floor=1e-3
        )
        far = feature_distance(comp_mean[ci], reg_mean[ri], brightness_weight) > threshold
        attached[ci[far], ri[far]] = False
        adopt = np.flatnonzero((attached.sum(axis=1) == 1) & ~done)
        if adopt.size == 0:
            break
        target = np.argmax(attached[adopt], axis=1)
        mapping = np.full(n_comp, -1, dtype=np.intp)
        mapping[adopt] = target
        take = on & (mapping[np.maximum(comp, 0)] >= 0)
        out[take] = mapping[comp[take]]
        done[adopt] = True
        # A component meeting several regions is settled too: propagation splits it.
        done |= attached.sum(axis=1) > 1
    # A part of its own is isolated: the whole edge-on area around it (the component and
    # every edge-on node still unlabelled that allowed edges reach, such as the pieces that
    # low-light colour noise broke a face into) meets no region over enough convex edges.
    free_side = side & (out < 0)
    area = components(len(labels), edges, allowed & free_side[i] & free_side[j])
    area[~free_side] = -1
    lab = out >= 0
    n_reg = int(out.max()) + 1 if lab.any() else 0
    width = max(n_reg, 1)
    n_area = int(area.max()) + 1
    ea = np.concatenate([area[i[convex]], area[j[convex]]])
    ra = np.concatenate([out[j[convex]], out[i[convex]]])
    ok = (ea >= 0) & (ra >= 0)
    met = np.bincount(ea[ok] * width + ra[ok], minlength=n_area * width).reshape(n_area, width)
    area_size = np.bincount(area[area >= 0], minlength=n_area)
    met_any = np.any(met >= np.maximum(attach_ratio * np.sqrt(area_size), 1.0)[:, None], axis=1)
    # The area of each component (its nodes are all in one area).
    first = np.full(n_comp, -1, dtype=np.intp)
    first[comp[on]] = np.flatnonzero(on)
    comp_area = area[first]
    alone = np.flatnonzero(~done & ~met_any[comp_area] & (sizes >= min_alone))
    mapping = np.full(n_comp, -1, dtype=np.intp)
    mapping[alone] = n_reg + np.arange(alone.size)
    take = on & (mapping[np.maximum(comp, 0)] >= 0)
    out[take] = mapping[comp[take]]
    return out


def propagate(
    labels: NDArray[np.intp], edges: NDArray[np.intp], allowed: NDArray[np.bool_], steps: int
) -> NDArray[np.intp]:
    """Spread labels into unlabelled nodes along ``allowed`` edges, one hop per step.

    Every step is one pass over the edges (a breadth-first front from all labelled nodes at
    once, reading the labels as they were before the step): an unlabelled second end takes
    its edge's first end's label, then an unlabelled first end its second end's; a later
    write wins. Where two fronts meet, the first to arrive keeps the node (Rust:
    ``artreg._core.spread_labels``).
    """
    e = np.compress(allowed, edges, axis=0).astype(np.int64, copy=False)
    out = spread_labels(np.asarray(labels, dtype=np.int64), e, int(steps))
    return out.astype(np.intp, copy=False)


def leftover_parts(
    points: NDArray[np.float64],
    colors: NDArray[np.float64],
    region_points: NDArray[np.float64],
    region_labels: NDArray[np.intp],
    region_colors: NDArray[np.float64],
    *,
    radius: float,
    touch_radius: float,
    join_radius: float,
    adopt: bool = False,
    links: NDArray[np.intp] | None = None,
    scale: NDArray[np.float64] | None = None,
    min_size: int,
    min_adopt: int | None = None,
    colour_threshold: float,
    threshold: float,
    brightness_weight: float,
) -> NDArray[np.intp]:
    """Parts of their own among the nodes every other step left unlabelled.

    The lower part of a stacked pair (a box under its hinged lid) can show the camera only a
    strip: a few face-on voxels, too few to grow a region and adopted by no big region of
    their colour, and side faces seen edge-on, too sparse for the neighbour graph (at half
    the wrist camera's resolution a side face's voxels lie farther apart than the graph's
    longest edge, and many pass for outliers), or only boundary pixels (at full resolution
    its side faces seen edge-on are depth jumps). Nothing else claims them, but together
    they are a part. The unlabelled nodes (``points``; a few hundred) are linked anew within
    ``radius`` by the edges whose end colours pass ``colour_threshold``; a component of
    ``min_size`` nodes or more becomes a new region when its mean colour is farther than
    ``threshold`` from that of every region with a node within ``touch_radius`` of it, and
    there is at most one such region. A component of a nearby region's colour is that
    region's unlabelled side face: it stays -1.
    New components of one colour (within 0.1) less than ``join_radius`` apart are one region:
    the part under a lid can show on both sides of it. With ``adopt``, a component of the
    colour of the one region it touches takes that region's label (instead of -1); a
    component adopted needs only ``min_adopt`` nodes (default ``min_size``): it makes no
    part, and a side face seen edge-on, one pixel wide, is a column of a few voxels.
    ``links`` are further node pairs to link (colour-tested as the others): the pixels of a
    face seen edge-on are neighbours in the image, but each one samples the face at another
    depth along its line of sight, so their points can lie farther apart than ``radius``.

    Parameters
    ----------
    points, colors : ndarray, shape (M, 3)
        The unlabelled nodes.
    region_points : ndarray, shape (T, 3)
        The nodes of the existing regions (and possibly unlabelled ones, label -1).
    region_labels : ndarray of intp, shape (T,)
        Label of each of ``region_points`` (-1: none).
    region_colors : ndarray, shape (T, 3)
        RGB of each of ``region_points``.
    links : ndarray of intp, shape (P, 2), optional
        Node pairs linked whatever their distance (see above), e.g. from
        :func:`pixel_links`.
    scale : ndarray, shape (M,), optional
        Each node's voxel scale: two nodes are linked within ``radius`` times the larger
        (default 1).

    Returns
    -------
    ndarray of intp, shape (M,)
        New region indices, numbered after ``region_labels.max()``, an adopting region's
        label, or -1.
    """
    out = np.full(len(points), -1, dtype=np.intp)
    smallest = min(min_size, min_adopt) if adopt and min_adopt is not None else min_size
    if len(points) < smallest:
        return out
    if scale is None:
        pairs = cloud_pairs(points, radius)
    else:
        # Within the largest reach, then each pair within its own.
        pairs = cloud_pairs(points, radius * float(scale.max()))
        d = np.take(points, pairs[:, 0], axis=0) - np.take(points, pairs[:, 1], axis=0)
        reach = radius * np.maximum(scale[pairs[:, 0]], scale[pairs[:, 1]])
        pairs = pairs[np.einsum("ij,ij->i", d, d) <= reach * reach]
    if links is not None and len(links):
        pairs = np.concatenate([pairs, np.asarray(links, dtype=pairs.dtype).reshape(-1, 2)])
    feats = colour_features(colors)
    fa, fb = np.take(feats, pairs[:, 0], axis=0), np.take(feats, pairs[:, 1], axis=0)
    ok = feature_distance(fa, fb, brightness_weight) <= colour_threshold
    comp = components(len(points), pairs, ok)
    sizes = np.bincount(comp)
    sel = np.flatnonzero(sizes[comp] >= smallest)
    if sel.size == 0:
        return out
    kept, comp_sel = np.unique(comp[sel], return_inverse=True)
    n_comp = int(comp_sel.max()) + 1
    # Components under min_size may only be adopted: they are never a part.
    similar = sizes[kept] < min_size
    lab = region_labels >= 0
    start = int(region_labels.max()) + 1 if lab.any() else 0
    comp_mean = colour_features(group_means(np.take(colors, sel, axis=0), comp_sel), floor=1e-3)
    if lab.any():
        # The 8 nearest region points within reach: enough to find the regions a component
        # meets (each of its nodes asks), without a search over the labelled nodes alone.
        queries = np.take(points, sel, axis=0)
        near, _ = cloud_knn_within(region_points, queries, 8, touch_radius, radius)
        hit = near >= 0
        who = np.broadcast_to(comp_sel[:, None], hit.shape)[hit]
        reg = region_labels[near[hit]]
        who, reg = who[reg >= 0], reg[reg >= 0]
        key = np.unique(who.astype(np.int64) * start + reg)
        pc, pr = key // start, key % start
        reg_cols = np.compress(lab, region_colors, axis=0)
        reg_mean = colour_features(group_means(reg_cols, region_labels[lab]), floor=1e-3)
        close = feature_distance(comp_mean[pc], reg_mean[pr], brightness_weight) <= threshold
        similar[pc[close]] = True
        # A component between two regions is not a part hidden under one: it is their side
        # faces in the shade, joined (in low light their hue is noise) and shifted in hue.
        touches = np.bincount(pc, minlength=n_comp)
        similar |= touches > 1
    new = np.flatnonzero(~similar)
    mapping = np.full(n_comp, -1, dtype=np.intp)
    if adopt and lab.any():
        # A component of the colour of the one region it touches is a piece of that region
        # (a side face, or a piece of a face that the arm's finger cut off).
        own = close & (touches[pc] == 1)
        mapping[pc[own]] = pr[own]
    mapping[new] = start + join_pieces(
        np.take(points, sel, axis=0), comp_sel, comp_mean, new, join_radius, brightness_weight
    )
    out[sel] = mapping[comp_sel]
    return out


def pixel_links(
    pixels: NDArray[np.int64],
    nodes: NDArray[np.intp],
    points: NDArray[np.float64],
    shape: tuple[int, int],
    max_distance: float,
) -> NDArray[np.intp]:
    """Node pairs of 8-neighbour pixels whose points are within ``max_distance``.

    Parameters
    ----------
    pixels : ndarray of int, shape (M, 2)
        (row, column) of each pixel, all distinct and inside ``shape``.
    nodes : ndarray of intp, shape (M,)
        The node (e.g. voxel) each pixel belongs to.
    points : ndarray, shape (M, 3)
        Each pixel's point.
    shape : (int, int)
        The image's height and width.
    max_distance : float
        Longest link between two neighbour pixels' points (metres).

    Returns
    -------
    ndarray of intp, shape (P, 2)
        Distinct-node pairs (a pair may repeat).
    """
    h, w = shape
    index = np.full((h, w), -1, dtype=np.intp)
    index[pixels[:, 0], pixels[:, 1]] = np.arange(len(pixels))
    out = [np.empty((0, 2), dtype=np.intp)]
    # Each neighbour pair once: right, down, down-right, down-left.
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r, c = pixels[:, 0] + dr, pixels[:, 1] + dc
        inside = np.flatnonzero((r < h) & (c >= 0) & (c < w))
        other = index[r[inside], c[inside]]
        a, b = inside[other >= 0], other[other >= 0]
        d = np.take(points, a, axis=0) - np.take(points, b, axis=0)
        near = np.einsum("ij,ij->i", d, d)
        ok = (near <= max_distance**2) & (nodes[a] != nodes[b])
        out.append(np.stack([nodes[a[ok]], nodes[b[ok]]], axis=1))
    return np.concatenate(out)


def join_pieces(points, comp, comp_mean, new, join_radius, brightness_weight, threshold=0.1):
    """Group numbers (0..G-1) of the ``new`` components: pieces of one colour less than
    ``join_radius`` apart are one part (the part under a lid can show on both sides of it)."""
    if new.size < 2:
        return np.arange(new.size)
    pieces = [np.compress(comp == c, points, axis=0) for c in new]
    a, b = np.triu_indices(new.size, 1)
    near = feature_distance(comp_mean[new[a]], comp_mean[new[b]], brightness_weight) <= threshold
    # A short loop over the few candidate pairs of pieces (each query is one Rust call).
    for k in np.flatnonzero(near):
        hit, _ = cloud_knn_within(pieces[a[k]], pieces[b[k]], 1, join_radius)
        near[k] = bool((hit >= 0).any())
    graph = coo_matrix((np.ones(int(near.sum())), (a[near], b[near])), shape=(new.size,) * 2)
    _, group = connected_components(graph, directed=False)
    # Number the groups in order of their first piece.
    _, first = np.unique(group, return_index=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return rank[group]
