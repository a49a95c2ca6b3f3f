"""Unit tests of the perception stages on synthetic, seeded clouds with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from artreg.perception import (
    PartCountBelief,
    SegmentationConfig,
    estimate_normals,
    fit_plane,
    label_regions,
    part_frame,
    robot_points_mask,
    segment,
    statistical_inliers,
    voxel_groups,
)
from artreg.perception.colour import colour_distance
from artreg.robots import Mesh


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q * np.sign(np.linalg.det(q))


def _box_surface(extents, n, rng, faces=(0, 1, 2, 3, 4, 5)) -> np.ndarray:
    """Uniform samples on the chosen faces of a centred box (face k: axis k // 2, sign)."""
    ext = np.asarray(extents, float)
    areas = np.array([np.prod(np.delete(ext, k // 2)) for k in faces])
    which = rng.choice(len(faces), size=n, p=areas / areas.sum())
    pts = (rng.random((n, 3)) - 0.5) * ext
    for i, k in enumerate(faces):
        sel = which == i
        pts[sel, k // 2] = (1 if k % 2 else -1) * ext[k // 2] / 2
    return pts


def _table_scene(rng, noise=0.0005):
    """A 0.6 x 0.6 m table (z = 0) with a box on it; returns points and the box mask."""
    table = np.c_[rng.uniform(-0.3, 0.3, (20000, 2)), np.zeros(20000)]
    box = _box_surface((0.1, 0.06, 0.05), 4000, rng, faces=(1, 3, 5)) + np.array([0, 0, 0.025])
    pts = np.vstack([table, box]) + rng.normal(0, noise, (24000, 3))
    return pts, np.r_[np.zeros(20000, bool), np.ones(4000, bool)]


# --- plane ------------------------------------------------------------------------------


def test_plane_recovers_a_known_plane_facing_the_camera():
    rng = np.random.default_rng(0)
    pts, on_box = _table_scene(rng)
    R = _rotation(rng)
    world = pts @ R.T + (0.1, -0.2, 0.3)
    camera = R @ np.array([0.0, 0.3, 0.6]) + (0.1, -0.2, 0.3)
    plane = fit_plane(world, viewpoint=camera, distance_threshold=0.003, seed=1)
    true_n = R[:, 2]
    assert np.degrees(np.arccos(plane.normal @ true_n)) < 0.2
    assert abs(plane.signed_distance(np.array([[0.1, -0.2, 0.3]]))[0]) < 5e-4
    assert plane.signed_distance(camera[None])[0] > 0
    # Table points are inliers; box tops (5 cm up) are not.
    assert plane.inliers[~on_box].mean() > 0.99
    assert plane.inliers[on_box].mean() < 0.1


def test_plane_is_deterministic_for_a_seed_and_leaves_input_alone():
    rng = np.random.default_rng(1)
    pts, _ = _table_scene(rng)
    before = pts.copy()
    a, b = fit_plane(pts, seed=7), fit_plane(pts, seed=7)
    np.testing.assert_array_equal(a.normal, b.normal)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    np.testing.assert_array_equal(pts, before)


# --- outliers, voxels, normals ----------------------------------------------------------------


def test_statistical_outliers_flags_isolated_points_only():
    rng = np.random.default_rng(2)
    surface = np.c_[rng.uniform(0, 0.1, (3000, 2)), rng.normal(0, 1e-4, 3000)]
    far = rng.uniform(-0.5, 0.5, (20, 3)) + np.array([0.0, 0.0, 0.3])
    keep = statistical_inliers(np.vstack([surface, far]), k=8, std_ratio=2.0)
    assert keep[:3000].mean() > 0.97
    assert not keep[3000:].any()


def test_voxel_groups_pick_one_real_point_per_voxel():
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 0.05, (5000, 3))
    reps, group = voxel_groups(pts, 0.01)
    assert len(reps) == len(np.unique(np.floor((pts - pts.min(0)) / 0.01), axis=0))
    np.testing.assert_array_equal(group[reps], np.arange(len(reps)))
    # Every point shares its representative's voxel.
    cell = np.floor((pts - pts.min(0)) / 0.01)
    np.testing.assert_array_equal(cell, cell[reps][group])


def test_normals_match_numpy_eigh_and_face_the_viewpoint():
    """The Rust closed-form eigen-solver against LAPACK's on random neighbourhoods."""
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(500, 3)) * (0.05, 0.03, 0.002) + (0.0, 0.0, 0.5)
    nbr = np.concatenate(
        [np.arange(500)[:, None], rng.integers(0, 500, size=(500, 8))], axis=1
    ).astype(np.int32)  # any integer dtype
    view = np.array([0.1, -0.2, 2.0])
    normals, curv = estimate_normals(pts, nbr, view)
    q = pts[nbr] - pts[nbr].mean(axis=1, keepdims=True)
    cov = q.transpose(0, 2, 1) @ q / nbr.shape[1]
    w, v = np.linalg.eigh(cov)
    sign = np.sign(np.einsum("ni,ni->n", v[:, :, 0], view - pts))
    np.testing.assert_allclose(normals, v[:, :, 0] * sign[:, None], atol=1e-8)
    np.testing.assert_allclose(curv, w[:, 0] / w.sum(axis=1), rtol=1e-9, atol=1e-12)


def test_cloud_knn_matches_a_kd_tree_whatever_the_cell():
    """Exact k nearest (self first) on a surface patch, a dense cluster and far points."""
    from scipy.spatial import cKDTree

    from artreg._core import cloud_knn

    rng = np.random.default_rng(14)
    pts = np.concatenate(
        [
            rng.uniform((-0.2, -0.2, 0.0), (0.2, 0.2, 0.004), size=(3000, 3)),
            0.5 + 0.002 * rng.random((300, 3)),
            rng.uniform(-2.0, 2.0, size=(20, 3)),
        ]
    )
    dist, idx = cKDTree(pts).query(pts, k=9)
    for cell in (0.0005, 0.003, 0.0045, 0.05, 3.0):
        nbr, d = cloud_knn(pts, 8, cell)
        np.testing.assert_array_equal(nbr, idx)
        np.testing.assert_allclose(d, dist, rtol=1e-12, atol=0.0)


def test_radius_searches_match_a_kd_tree():
    """``cloud_knn_within`` is cKDTree's bounded query (-1 for N) and ``cloud_pairs`` its
    ``query_pairs``, sorted, whatever the grid cell; bad arguments are ValueErrors, including
    a k whose results could not be allocated."""
    from scipy.spatial import cKDTree

    from artreg._core import cloud_knn_within, cloud_pairs

    rng = np.random.default_rng(15)
    ref = rng.uniform(-0.1, 0.1, size=(2000, 3))
    queries = rng.uniform(-0.12, 0.12, size=(500, 3))
    tree = cKDTree(ref)
    dist, idx = tree.query(queries, k=4, distance_upper_bound=0.01)
    idx = np.where(idx == len(ref), -1, idx)
    for cell in (None, 0.002, 0.05):
        near, d = cloud_knn_within(ref, queries, 4, 0.01, cell)
        np.testing.assert_array_equal(near, idx)
        np.testing.assert_allclose(d, dist, rtol=1e-12, atol=0.0)
    want = tree.query_pairs(0.008, output_type="ndarray")
    want = want[np.lexsort((want[:, 1], want[:, 0]))]
    np.testing.assert_array_equal(cloud_pairs(ref, 0.008), want)
    for k, radius in ((0, 0.01), (4, float("nan")), (4, -1.0), (10**12, 0.01)):
        with pytest.raises(ValueError, match=r"^(k|radius):"):
            cloud_knn_within(ref, queries, k, radius)


@pytest.mark.parametrize(
    ("args", "error", "words"),
    [
        ((np.zeros((5, 3)), 0, 0.003), ValueError, "k"),
        ((np.zeros((5, 3)), 5, 0.003), ValueError, "k"),
        ((np.zeros((5, 3)), -1, 0.003), ValueError, "k"),
        ((np.ones((5, 3)), 2, 0.0), ValueError, "cell"),
        ((np.ones((5, 3)), 2, float("nan")), ValueError, "cell"),
        ((np.full((5, 3), np.nan), 2, 0.003), ValueError, "points"),
        ((np.ones((5, 3), dtype=np.float32), 2, 0.003), TypeError, "points"),
        ((np.ones((5, 2)), 2, 0.003), ValueError, "points"),
    ],
)
def test_cloud_knn_bad_input_names_the_argument(args, error, words):
    from artreg._core import cloud_knn

    with pytest.raises(error, match=words):
        cloud_knn(*args)


def test_crosses_gap_sees_a_gap_and_a_hole_between_segment_ends():
    """Truth by construction: a wall 1 m in front of the camera (posed in the world) with a
    3-pixel slot 5 cm deeper and a hole; segments on the wall across the slot or the hole
    cross empty space, segments beside them do not, whatever the world pose."""
    from artreg.perception.gaps import crosses_gap

    h, w, f = 60, 80, 100.0
    depth = np.full((h, w), 1.0)
    depth[:, 40:43] = 1.05
    depth[10:14, 10:14] = 0.0
    world_T_camera = np.eye(4)
    world_T_camera[:3, :3] = _rotation(np.random.default_rng(19))
    world_T_camera[:3, 3] = (0.3, -0.2, 0.9)

    def on_wall(row, col):  # camera-frame point on the wall seen at pixel (row, col)
        return np.array([(col - 40.0) / f, (row - 30.0) / f, 1.0])

    segs = [
        ((30, 35), (30, 47), True),  # across the slot
        ((12, 6), (12, 18), True),  # across the hole
        ((30, 20), (30, 32), False),  # beside them
        ((50, 44), (50, 60), False),  # starts right of the slot
    ]
    cam = np.stack([[on_wall(*a), on_wall(*b)] for a, b, _ in segs])
    world = cam @ world_T_camera[:3, :3].T + world_T_camera[:3, 3]
    got = crosses_gap(
        world[:, 0], world[:, 1], depth, f, f, 40.0, 30.0, np.linalg.inv(world_T_camera)
    )
    np.testing.assert_array_equal(got, [t for _, _, t in segs])


def _boundaries_by_definition(depth, keep, fx, fy, cx, cy, factor, valley, st):
    """boundary_pixels' definition, pixel by pixel (a small image: the reference)."""
    h, w = depth.shape

    def point(r, c):
        z = depth[r, c]
        return np.array([(c - cx) / fx * z, (r - cy) / fy * z, z])

    out = np.zeros((h, w), dtype=bool)
    for r in range(h):
        for c in range(w):
            if not keep[r, c]:
                continue
            for rr, cc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                if not (0 <= rr < h and 0 <= cc < w):
                    continue
                foot = max(depth[r, c], depth[rr, cc]) / min(fx, fy)
                if not keep[rr, cc] or np.linalg.norm(point(r, c) - point(rr, cc)) > factor * foot:
                    out[r, c] = True
            for dr, dc in ((0, 1), (1, 0)):  # a valley here or at a row/column neighbour
                for s in (-1, 0, 1):
                    m = (r + s * dr, c + s * dc)
                    lo, hi = (m[0] - st * dr, m[1] - st * dc), (m[0] + st * dr, m[1] + st * dc)
                    if not all(0 <= a < h and 0 <= b < w for a, b in (lo, hi)):
                        continue
                    if keep[m] and keep[lo] and keep[hi]:
                        out[r, c] |= depth[m] - 0.5 * (depth[lo] + depth[hi]) > valley
    return out


def test_boundary_pixels_follow_their_definition():
    """A table at 0.7 m, a raised box (depth jumps), a 1-pixel gap in it (a valley), a
    crease, holes in ``keep`` (silhouettes) and noise, against the per-pixel definition."""
    from artreg.perception.gaps import boundary_pixels

    rng = np.random.default_rng(16)
    h, w = 40, 52
    depth = np.full((h, w), 0.7) + rng.normal(0, 0.0007, (h, w))
    depth[8:30, 10:40] = 0.65 + rng.normal(0, 0.0007, (22, 30))
    depth[8:30, 24] += 0.006  # a narrow gap
    depth[30:, 40:] += np.linspace(0, 0.02, 12)[None, :]  # a ramp: no valley
    keep = rng.random((h, w)) > 0.05
    keep[:, :3] = False
    args = (600.0, 580.0, 20.0, 18.5)
    got = boundary_pixels(depth, keep, *args, jump_factor=5.0, valley_depth=0.003, valley_stencil=4)
    truth = _boundaries_by_definition(depth, keep, *args, 5.0, 0.003, 4)
    assert truth.sum() > 200 and (~truth & keep).sum() > 500  # both kinds are there
    np.testing.assert_array_equal(got, truth)
    # Any strides (a crop of a bigger image) give the same mask.
    big = np.zeros((h + 4, w + 6))
    big[2 : h + 2, 3 : w + 3] = depth
    crop = boundary_pixels(
        big[2 : h + 2, 3 : w + 3],
        keep,
        *args,
        jump_factor=5.0,
        valley_depth=0.003,
        valley_stencil=4,
    )
    np.testing.assert_array_equal(crop, truth)


def test_plane_inlier_counts_match_a_direct_count():
    from artreg._core import plane_inlier_counts

    rng = np.random.default_rng(18)
    pts = np.vstack(
        [rng.uniform(-0.3, 0.3, (3000, 3)) * (1, 1, 0.01), rng.normal(0, 0.2, (500, 3))]
    )
    normals = rng.normal(size=(40, 3))
    normals[0] = (0.0, 0.0, 1.0)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = rng.normal(0, 0.01, 40)
    offsets[0] = 0.0  # the slab z in [-3, 3] mm
    got = plane_inlier_counts(pts, normals, offsets, 0.004)
    np.testing.assert_array_equal(got, (np.abs(pts @ normals.T + offsets) < 0.004).sum(axis=0))
    assert got[0] > 1000
    with pytest.raises(ValueError, match="offsets"):
        plane_inlier_counts(pts, normals, offsets[:3], 0.004)
    with pytest.raises(ValueError, match="normals"):
        plane_inlier_counts(pts, normals[:, :2], offsets, 0.004)


def test_graph_components_match_scipy_numbering_included():
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from artreg._core import graph_components

    rng = np.random.default_rng(15)
    for n, m in ((1, 0), (50, 0), (2000, 1500), (2000, 4000), (300, 3000)):
        edges = rng.integers(0, n, size=(m, 2)).astype(np.int64)
        graph = coo_matrix((np.ones(m), (edges[:, 0], edges[:, 1])), shape=(n, n))
        _, truth = connected_components(graph, directed=False)
        np.testing.assert_array_equal(graph_components(n, edges), truth)
    with pytest.raises(ValueError, match="edges"):
        graph_components(3, np.array([[0, 3]]))
    with pytest.raises(ValueError, match="edges"):
        graph_components(3, np.array([[0, 1, 2]]))
    with pytest.raises(TypeError, match="edges"):
        graph_components(3, np.array([[0.0, 1.0]]))
    with pytest.raises(ValueError, match="n"):
        graph_components(-1, np.zeros((0, 2), dtype=np.int64))


def test_cloud_normals_bad_input_names_the_argument():
    from artreg._core import cloud_normals

    pts = np.random.default_rng(0).normal(size=(6, 3))
    nbr = np.tile(np.arange(3, dtype=np.int64), (6, 1))
    with pytest.raises(TypeError, match="neighbours"):
        cloud_normals(pts, nbr.astype(np.float64), np.zeros(3))
    with pytest.raises(ValueError, match="neighbours"):
        cloud_normals(pts, nbr + 4, np.zeros(3))
    with pytest.raises(ValueError, match="neighbours"):
        cloud_normals(pts, nbr[:, :2], np.zeros(3))
    with pytest.raises(ValueError, match="viewpoint"):
        cloud_normals(pts, nbr, np.zeros(2))


def test_normals_of_a_sphere_are_radial_and_face_the_viewpoint():
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(5)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pts = 0.05 * d
    _, nbr = cKDTree(pts).query(pts, k=10)
    normals, curv = estimate_normals(pts, nbr, viewpoint=(0.0, 0.0, 0.0))
    # The viewpoint is the centre: normals point inwards, along -d.
    assert np.einsum("ij,ij->i", normals, -d).min() > 0.98
    assert curv.max() < 0.05


# --- frames ---------------------------------------------------------------------------------


def test_part_frame_of_a_full_cuboid_gives_its_axes_right_handed_and_up():
    rng = np.random.default_rng(6)
    extents = np.array([0.16, 0.08, 0.03])
    for _ in range(5):
        R = _rotation(rng)
        pts = _box_surface(extents, 20000, rng) @ R.T + rng.normal(0, 0.1, 3)
        up = R[:, 2] if rng.random() < 0.5 else -R[:, 2]
        f = part_frame(pts, up, rest_angle=0.0)
        for i in range(3):
            assert np.degrees(np.arccos(min(1.0, abs(f.axes[:, i] @ R[:, i])))) < 2.0
        assert np.linalg.det(f.axes) == pytest.approx(1.0)
        assert f.axes[:, 2] @ up > 0
        np.testing.assert_allclose(f.obb_extents, extents, atol=2e-3)
        np.testing.assert_allclose(f.world_T_part[:3, 3], pts.mean(0))


def test_part_frame_of_one_view_of_a_resting_cuboid_is_not_tilted_by_its_side_face():
    rng = np.random.default_rng(7)
    extents = np.array([0.16, 0.08, 0.05])
    # Top face and the long side facing a camera at +y: the raw eigenvectors tilt by ~10 deg.
    pts = _box_surface(extents, 20000, rng, faces=(3, 5)) + np.array([0.0, 0.0, 0.025])
    raw = part_frame(pts, (0.0, 0.0, 1.0), rest_angle=0.0)
    rest = part_frame(pts, (0.0, 0.0, 1.0))
    assert np.degrees(np.arccos(raw.axes[2, 2])) > 5.0
    for i, axis in enumerate(np.eye(3)):
        assert np.degrees(np.arccos(min(1.0, abs(rest.axes[:, i] @ axis)))) < 0.5


def test_part_frames_of_several_parts_at_once_are_each_parts_own():
    """Truth: the frame of each part alone (three boxes of other sizes, poses and point
    counts, one resting on the table, grouped in one array)."""
    from artreg.perception.frames import part_frames

    rng = np.random.default_rng(17)
    clouds = []
    for n, extents in (
        (3000, (0.16, 0.08, 0.05)),
        (500, (0.05, 0.03, 0.2)),
        (40, (0.1, 0.02, 0.02)),
    ):
        R = _rotation(rng)
        clouds.append(_box_surface(np.array(extents), n, rng) @ R.T + rng.normal(0, 0.1, 3))
    clouds.append(_box_surface(np.array((0.16, 0.08, 0.05)), 2000, rng, faces=(3, 5)))
    starts = np.cumsum([0] + [len(c) for c in clouds])
    up = (0.0, 0.0, 1.0)
    together = part_frames(np.vstack(clouds), starts, up)
    for cloud, f in zip(clouds, together, strict=True):
        alone = part_frame(cloud, up)
        for name in ("centroid", "axes", "eigenvalues", "world_T_part", "obb_center"):
            np.testing.assert_allclose(getattr(f, name), getattr(alone, name), atol=1e-12)
        np.testing.assert_allclose(f.obb_extents, alone.obb_extents, atol=1e-12)
    with pytest.raises(ValueError, match="starts"):
        part_frames(np.vstack(clouds), starts[::-1], up)
    with pytest.raises(ValueError, match="starts"):
        part_frames(np.vstack(clouds), np.r_[starts[:2], starts[1:]], up)


# --- regions ----------------------------------------------------------------------------------


def _coloured_box(extents, centre, rgb, rng, faces, spacing=0.003):
    """The faces of a box a camera at +y, +z sees, darker on the sides, ~1 point per 3 mm."""
    n = int(2 * (extents[0] * extents[1] + extents[2] * (extents[0] + extents[1])) / spacing**2)
    pts = _box_surface(extents, n, rng, faces=faces) + centre
    normal_z = np.isclose(pts[:, 2], centre[2] + extents[2] / 2)
    shade = np.where(normal_z, 1.0, 0.7)  # side faces darker: one part all the same
    return pts, np.clip(np.asarray(rgb)[None] * shade[:, None], 0, 1)


def test_region_growing_splits_touching_parts_of_different_colour_and_keeps_a_shaded_box():
    rng = np.random.default_rng(8)
    a, ca = _coloured_box((0.08, 0.06, 0.04), (0.0, 0.0, 0.02), (0.85, 0.1, 0.1), rng, (0, 3, 5))
    b, cb = _coloured_box((0.08, 0.06, 0.04), (0.08, 0.0, 0.02), (0.1, 0.3, 0.85), rng, (1, 3, 5))
    labels = label_regions(np.vstack([a, b]), np.vstack([ca, cb]), (0.0, 0.3, 0.6))
    la, lb = labels[: len(a)], labels[len(a) :]
    assert len(np.unique(labels[labels >= 0])) == 2
    assert np.mean(la == np.bincount(la[la >= 0]).argmax()) > 0.95
    assert np.mean(lb == np.bincount(lb[lb >= 0]).argmax()) > 0.95
    assert np.bincount(la[la >= 0]).argmax() != np.bincount(lb[lb >= 0]).argmax()


def test_region_growing_splits_same_colour_parts_at_a_step():
    rng = np.random.default_rng(9)
    green = (0.15, 0.65, 0.2)
    low, cl = _coloured_box((0.08, 0.06, 0.03), (0.0, 0.0, 0.015), green, rng, (0, 3, 5))
    # The taller part's face towards the lower one shows above the lower part's top.
    high, ch = _coloured_box((0.08, 0.06, 0.05), (0.08, 0.0, 0.025), green, rng, (0, 1, 3, 5))
    seen = (high[:, 0] > 0.0401) | (high[:, 2] > 0.03)
    high, ch = high[seen], ch[seen]
    labels = label_regions(np.vstack([low, high]), np.vstack([cl, ch]), (0.0, 0.3, 0.6))
    assert len(np.unique(labels[labels >= 0])) == 2


def test_colour_distance_keeps_colours_apart_and_shading_together_in_the_dark():
    rgb = np.array([[0.85, 0.12, 0.10], [0.12, 0.30, 0.85], [0.5, 0.5, 0.52]])
    other = np.array([[0.95, 0.50, 0.08], [0.55, 0.20, 0.70], [0.08, 0.08, 0.08]])
    threshold = SegmentationConfig().colour_threshold
    for gain in (1.0, 0.25):  # normal light, and the simulator's low light
        assert colour_distance(rgb * gain, other * gain).min() > 2 * threshold
        # A side face in shade (70 %) is the same colour as the top.
        assert colour_distance(rgb * gain, 0.7 * rgb * gain).max() < threshold


# --- belief -----------------------------------------------------------------------------------


def test_part_count_belief_follows_the_recent_majority_and_reports_stability():
    belief = PartCountBelief(window=5, consistent=3)
    assert belief.count is None and not belief.stable
    for n in (2, 2, 1):
        belief.update(n)
    assert belief.count == 2 and not belief.stable
    for n in (1, 1):
        belief.update(n)
    assert belief.count == 1 and belief.stable
    assert belief.history == (2, 2, 1, 1, 1)


# --- robot ------------------------------------------------------------------------------------


def _box_mesh(lo, hi) -> Mesh:
    c = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    f = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]  # fmt: skip
    return Mesh(c, np.array(f))


@pytest.mark.parametrize("viewpoint", [None, (0.0, 0.0, 1.0)])
def test_robot_mask_removes_points_on_the_mesh_and_keeps_those_beside_it(viewpoint):
    rng = np.random.default_rng(10)
    link = _box_mesh((-0.05, -0.05, 0.1), (0.05, 0.05, 0.2))
    on_top = np.c_[rng.uniform(-0.05, 0.05, (500, 2)), np.full(500, 0.2)]
    beside = np.c_[rng.uniform(0.06, 0.1, (500, 1)), rng.uniform(-0.05, 0.05, (500, 1)),
                   np.full(500, 0.1)]  # fmt: skip
    hit = robot_points_mask(np.vstack([on_top, beside]), [link], viewpoint=viewpoint)
    assert hit[:500].all() and not hit[500:].any()


def test_robot_mask_from_pixels_matches_the_geometry_of_a_box_seen_from_above():
    # A pinhole camera at z = 1 looking down on a box link (top face at z = 0.2) standing on
    # a table (z = 0): a pixel sees the top face when its ray meets it, else the table (the
    # rays diverge, so no side face is seen). One pixel sees a speck 10 cm above the box, and
    # a tenth of the pixels have no depth; the truth is the box's top face alone.
    link = _box_mesh((-0.05, -0.05, 0.1), (0.05, 0.05, 0.2))
    view = np.array([0.0, 0.0, 1.0])
    rows, cols = np.mgrid[0:61, 0:61]
    d = np.stack([(cols - 30) * 0.005, (rows - 30) * 0.005, -np.ones(rows.shape)], axis=-1)
    t = np.where(np.all(np.abs(0.8 * d[..., :2]) <= 0.05, axis=-1), 0.8, 1.0)
    t[31, 31] = 0.7
    pts = (view + t[..., None] * d).reshape(-1, 3)
    truth = (t == 0.8).ravel()
    keep = np.random.default_rng(12).random(len(pts)) > 0.1
    pix = np.stack([rows.ravel(), cols.ravel()], axis=1)[keep]
    coarse = robot_points_mask(pts[keep], [link], viewpoint=view, pixels=pix)
    full = robot_points_mask(pts[keep], [link], viewpoint=view)
    assert truth[keep].sum() > 400
    np.testing.assert_array_equal(coarse, truth[keep])
    np.testing.assert_array_equal(full, truth[keep])


# --- bad input ----------------------------------------------------------------------------


_R = np.random.default_rng(11).random((20, 3))


@pytest.mark.parametrize(
    ("call", "error", "name"),
    [
        (lambda: fit_plane(np.zeros((10, 2))), ValueError, "points"),
        (lambda: fit_plane(np.full((10, 3), np.nan)), ValueError, "points"),
        (lambda: fit_plane(np.zeros((0, 3))), ValueError, "points"),
        (lambda: fit_plane([["a", "b", "c"]] * 4), TypeError, "points"),
        (lambda: fit_plane(_R[:10], distance_threshold=-1), ValueError, "distance"),
        (lambda: fit_plane(_R[:10], viewpoint=(1, 2)), ValueError, "viewpoint"),
        (lambda: statistical_inliers(np.zeros((5, 4))), ValueError, "points"),
        (lambda: voxel_groups(_R[:5], 0.0), ValueError, "voxel_size"),
        (lambda: part_frame(_R[:5], (0, 0, 0)), ValueError, "up"),
        (lambda: robot_points_mask(_R[:5], 42), TypeError, "robot_state"),
        (lambda: robot_points_mask(_R[:5], [], pixels=np.zeros((5, 2), int)), ValueError, "pixels"),
        (
            lambda: robot_points_mask(
                _R[:5], [], viewpoint=(0, 0, 1), pixels=np.zeros((4, 2), int)
            ),
            ValueError,
            "pixels",
        ),
        (
            lambda: robot_points_mask(_R[:5], [], viewpoint=(0, 0, 1), pixels=np.zeros((5, 2))),
            TypeError,
            "pixels",
        ),
        (
            lambda: label_regions(_R, _R[:19], (0, 0, 1)),
            ValueError,
            "colors",
        ),
        (lambda: segment(np.zeros((4, 4))), TypeError, "frame"),
        (lambda: PartCountBelief().update(-1), ValueError, "count"),
    ],
)
def test_bad_input_raises_naming_the_argument(call, error, name):
    with pytest.raises(error, match=name):
        call()


def test_segment_rejects_a_bad_config_and_nan_depth():
    from artreg.robots import CameraIntrinsics, RGBDFrame

    k = CameraIntrinsics(8, 6, 5.0, 5.0, 3.5, 2.5)
    frame = RGBDFrame(np.zeros((6, 8, 3), np.uint8), np.ones((6, 8)), k, np.eye(4))
    with pytest.raises(TypeError, match="config"):
        segment(frame, config={"voxel_size": 0.1})
    assert segment(frame, config=SegmentationConfig()) == []


def test_a_part_seen_only_edge_on_is_a_region_of_its_own():
    """Only faces seen edge-on (nothing seeds a region): once an IndexError, then all
    dropped; an isolated wall seen edge-on is one part (the lower part of a stacked pair
    seen from its side shows nothing else)."""
    from artreg.perception import label_regions

    rng = np.random.default_rng(0)
    # A thin vertical wall right under the camera: every normal is across the line of sight.
    wall = np.column_stack(
        [np.zeros(1500), rng.uniform(-0.05, 0.05, 1500), rng.uniform(0.0, 0.05, 1500)]
    )  # ~1.8 mm spacing: as densely sampled as the 3 mm voxels of a real wall
    labels = label_regions(wall, np.full((1500, 3), 0.5), np.array([0.0, 0.0, 1.0]))
    assert labels.shape == (1500,) and set(np.unique(labels)) <= {-1, 0}
    assert (labels == 0).mean() > 0.9


def _patch(x0, x1, y0, y1, z=0.05, step=0.003):
    xs, ys = np.meshgrid(np.arange(x0, x1, step), np.arange(y0, y1, step))
    return np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, z)])


RED, GREEN, BLUE = (0.8, 0.1, 0.1), (0.1, 0.8, 0.1), (0.1, 0.1, 0.8)


def _two_regions():
    """A red region (label 0) and a green one (label 1), 10 cm apart: (their nodes, labels,
    colours)."""
    reg_pts = np.vstack([_patch(0.0, 0.06, 0.0, 0.06), _patch(0.16, 0.22, 0.0, 0.06)])
    n0 = len(_patch(0.0, 0.06, 0.0, 0.06))
    reg_labels = np.r_[np.zeros(n0, np.intp), np.ones(len(reg_pts) - n0, np.intp)]
    return reg_pts, reg_labels, np.where(reg_labels[:, None] == 0, RED, GREEN)


def test_leftover_pieces_under_min_size_join_the_one_region_of_their_colour():
    """Truth by construction: with ``adopt``, a column of a few nodes beside the red region
    (a side face seen edge-on) in red joins it from ``min_adopt`` nodes on; in blue, or as
    the green region's colour beside the red one, or too small, it stays -1; and it is never
    a part of its own."""
    from artreg.perception.regions import leftover_parts

    red, green, blue = RED, GREEN, BLUE
    ref_pts, reg_labels, reg_cols = _two_regions()
    # A column of 6 nodes 3 mm apart, 1.5 cm beside the red region's edge.
    column = np.c_[np.full(6, -0.015), np.linspace(0.01, 0.025, 6), np.full(6, 0.05)]
    kw = dict(
        radius=0.0075,
        touch_radius=0.04,
        join_radius=0.08,
        adopt=True,
        min_size=30,
        colour_threshold=0.12,
        threshold=0.35,
        brightness_weight=0.05,
    )

    def run(colour, n=6, **extra):
        cols = np.tile(colour, (n, 1))
        return leftover_parts(column[:n], cols, ref_pts, reg_labels, reg_cols, **{**kw, **extra})

    assert (run(red, min_adopt=3) == 0).all()
    assert (run(red, n=2, min_adopt=3) == -1).all()
    assert (run(red) == -1).all()  # min_adopt defaults to min_size
    assert (run(blue, min_adopt=3) == -1).all()
    assert (run(green, min_adopt=3) == -1).all()
    assert (run(red, min_adopt=3, adopt=False) == -1).all()


def test_leftover_parts_keep_a_strip_of_its_own_colour_and_join_its_pieces():
    """Truth by construction: a red region (label 0) and a green one (label 1), 10 cm apart;
    unlabelled strips beside them. A strip of another colour beside one region is a new
    part, two such pieces on either side of a region are one, a strip of the region's own
    colour (its side face), a strip between two regions and a speck under ``min_size`` are
    not."""
    from artreg.perception.regions import leftover_parts

    red, blue = RED, BLUE
    ref_pts, reg_labels, reg_cols = _two_regions()
    strips = {
        "blue left of red": (_patch(-0.012, -0.003, 0.0, 0.06), blue),
        "blue right of red": (_patch(0.063, 0.072, 0.0, 0.06), blue),
        "red beside red": (_patch(0.0, 0.06, -0.012, -0.003), red),
        "blue speck beside green": (_patch(0.16, 0.172, -0.009, -0.003), blue),
    }
    pts = np.vstack([p for p, _ in strips.values()])
    cols = np.vstack([np.tile(c, (len(p), 1)) for p, c in strips.values()])
    which = np.repeat(np.arange(len(strips)), [len(p) for p, _ in strips.values()])
    kw = dict(
        radius=0.0075,
        touch_radius=0.0075,
        join_radius=0.08,
        min_size=30,
        colour_threshold=0.12,
        threshold=0.35,
        brightness_weight=0.05,
    )
    before = (pts.copy(), cols.copy())
    out = leftover_parts(pts, cols, ref_pts, reg_labels, reg_cols, **kw)
    np.testing.assert_array_equal(pts, before[0])  # the inputs are left alone
    np.testing.assert_array_equal(cols, before[1])
    assert (which == 3).sum() < 30  # the speck is under min_size
    assert set(out[which == 0]) == set(out[which == 1]) == {2}  # numbered after the regions
    assert (out[which >= 2] == -1).all()
    # With no region at all, every piece of min_size is a part (numbered from 0).
    no_regions = np.full(len(reg_labels), -1, dtype=np.intp)
    out_alone = leftover_parts(pts, cols, ref_pts, no_regions, reg_cols, **kw)
    assert set(out_alone[which == 0]) == set(out_alone[which == 1]) == {0}
    assert set(out_alone[which == 2]) == {1} and (out_alone[which == 3] == -1).all()
    # A blue strip between the red and the green region (both within reach) is theirs.
    between = _patch(0.063, 0.157, 0.0, 0.009)
    out = leftover_parts(
        between,
        np.tile(blue, (len(between), 1)),
        ref_pts,
        reg_labels,
        reg_cols,
        **{**kw, "touch_radius": 0.02},
    )
    assert (out == -1).all()


def test_pixel_links_are_the_8_neighbour_pairs_within_reach():
    """Against brute force over all pixel pairs: a pair is linked when the pixels are 8-
    neighbours, their points within ``max_distance`` and their nodes differ; every such
    node pair appears, and no other."""
    from artreg.perception.regions import pixel_links

    rng = np.random.default_rng(17)
    h, w = 9, 11
    flat = rng.choice(h * w, size=60, replace=False)
    pixels = np.stack([flat // w, flat % w], axis=1).astype(np.int64)
    nodes = rng.integers(0, 25, size=60).astype(np.intp)
    points = rng.uniform(0.0, 0.05, size=(60, 3))
    got = pixel_links(pixels, nodes, points, (h, w), 0.03)
    want = set()
    for a in range(60):
        for b in range(60):
            step = np.abs(pixels[a] - pixels[b])
            near = np.linalg.norm(points[a] - points[b]) <= 0.03
            if a != b and step.max() == 1 and near and nodes[a] != nodes[b]:
                want.add((min(nodes[a], nodes[b]), max(nodes[a], nodes[b])))
    assert {(min(a, b), max(a, b)) for a, b in got.tolist()} == want
    assert len(want) > 5  # the draw does hold linked pairs
    assert pixel_links(pixels[:0], nodes[:0], points[:0], (h, w), 0.03).shape == (0, 2)
