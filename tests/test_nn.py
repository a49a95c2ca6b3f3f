"""artreg._core.ModelIndex against scipy.spatial.cKDTree and NumPy brute force.

Seeded clouds of the shapes a tracker meets (uniform, clustered, a flat planar patch,
duplicated points, a single point), queried near the surface, exactly on model points and far
outside the grid. Both kinds are exact: distances equal the references', indices are a
nearest point and, where the nearest is unique, the same one; ties go to the lowest index.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from scipy.spatial import cKDTree

from artreg._core import ModelIndex

RNG_SEED = 20261213
KINDS = [("kdtree", 0.002), ("grid", 0.004), ("grid", 0.009)]


def clouds(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    uniform = rng.uniform([-0.1, -0.08, -0.05], [0.1, 0.08, 0.05], size=(800, 3))
    centres = rng.uniform(-0.1, 0.1, size=(6, 3))
    clustered = centres[rng.integers(0, 6, 800)] + rng.normal(0.0, 0.004, size=(800, 3))
    i, j = np.meshgrid(np.arange(20), np.arange(20))
    lattice = np.stack([i.ravel() * 0.006 - 0.06, j.ravel() * 0.006 - 0.06], axis=1)
    flat = np.vstack([lattice, rng.uniform(-0.06, 0.06, size=(200, 2))])
    planar = np.column_stack([flat, np.full(len(flat), 0.0125)])
    duplicated = np.repeat(uniform[:250], 3, axis=0)
    duplicated = np.vstack([duplicated, np.tile([0.01, 0.02, 0.03], (40, 1))])
    duplicated = duplicated[rng.permutation(len(duplicated))]
    single = np.array([[0.03, -0.02, 0.01]])
    return {
        "uniform": uniform,
        "clustered": clustered,
        "planar": planar,
        "duplicated": duplicated,
        "single": single,
    }


def tracker_queries(points: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    near = points[rng.integers(0, len(points), 600)] + rng.normal(0.0, 0.005, size=(600, 3))
    exact = points[rng.integers(0, len(points), 50)]
    around = rng.uniform(-0.15, 0.15, size=(200, 3))
    far = rng.uniform(-1.0, 1.0, size=(50, 3)) * 10.0 ** rng.uniform(0, 3, size=(50, 1))
    return np.ascontiguousarray(np.vstack([near, exact, around, far]))


def check_against_brute_force(points: np.ndarray, queries: np.ndarray, idx, d2) -> None:
    assert idx.dtype == np.int64 and d2.dtype == np.float64
    assert idx.shape == d2.shape == (len(queries),)
    brute = ((queries[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
    best = brute.min(axis=1)
    np.testing.assert_allclose(d2, best, rtol=1e-12, atol=0.0)
    rows = np.arange(len(queries))
    np.testing.assert_allclose(brute[rows, idx], best, rtol=1e-12, atol=0.0)
    # The lowest index among the (numerically) tied nearest points.
    tied = brute <= best[:, None] * (1.0 + 1e-12)
    np.testing.assert_array_equal(idx, tied.argmax(axis=1))


@pytest.mark.parametrize("kind,cell", KINDS)
@pytest.mark.parametrize("name", ["uniform", "clustered", "planar", "duplicated", "single"])
def test_query_equals_brute_force(name: str, kind: str, cell: float) -> None:
    points = clouds(RNG_SEED)[name]
    rng = np.random.default_rng(RNG_SEED + 1)
    queries = tracker_queries(points, rng)
    index = ModelIndex(points, kind=kind, cell=cell)
    idx, d2 = index.query(queries)
    check_against_brute_force(points, queries, idx, d2)


@pytest.mark.parametrize("kind,cell", KINDS)
def test_query_matches_ckdtree_on_a_large_surface_model(kind: str, cell: float) -> None:
    rng = np.random.default_rng(RNG_SEED + 2)
    # 8000 points on the surface of a 0.2 x 0.15 x 0.1 m box, tracker-like queries.
    n = 8000
    half = np.array([0.1, 0.075, 0.05])
    pts = rng.uniform(-half, half, size=(n, 3))
    axis = rng.integers(0, 3, n)
    pts[np.arange(n), axis] = np.where(rng.random(n) < 0.5, -1.0, 1.0) * half[axis]
    queries = tracker_queries(pts, rng)
    idx, d2 = ModelIndex(pts, kind=kind, cell=cell).query(queries)
    ref_d, ref_i = cKDTree(pts).query(queries)
    np.testing.assert_allclose(d2, ref_d**2, rtol=1e-12, atol=1e-30)
    unique = np.abs(d2 - ((pts[ref_i] - queries) ** 2).sum(axis=1)) == 0.0
    assert unique.mean() > 0.99
    np.testing.assert_array_equal(idx[unique], ref_i[unique])


def test_mean_spacing_matches_ckdtree() -> None:
    for name, points in clouds(RNG_SEED + 3).items():
        index = ModelIndex(points)
        if len(points) < 2:
            assert index.mean_spacing() == 0.0
            continue
        d, _ = cKDTree(points).query(points, k=2)
        # Column 1 is the nearest other point (a duplicate at distance 0 counts).
        np.testing.assert_allclose(index.mean_spacing(), d[:, 1].mean(), rtol=1e-12, err_msg=name)


def test_strided_and_fortran_inputs_give_the_same_answer() -> None:
    points = clouds(RNG_SEED + 4)["uniform"]
    queries = tracker_queries(points, np.random.default_rng(5))
    want = ModelIndex(points[::2].copy(), kind="grid", cell=0.005).query(queries)
    got = ModelIndex(points[::2], kind="grid", cell=0.005).query(np.asfortranarray(queries))
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    wide = np.zeros((len(queries), 6))
    wide[:, ::2] = queries
    got = ModelIndex(points[::2], kind="grid", cell=0.005).query(wide[:, ::2])
    np.testing.assert_array_equal(got[0], want[0])


def test_properties_and_empty_queries() -> None:
    points = clouds(RNG_SEED)["clustered"]
    kd = ModelIndex(points)
    grid = ModelIndex(points, kind="grid", cell=0.004)
    assert (kd.kind, kd.cell) == ("kdtree", None)
    assert (grid.kind, grid.cell) == ("grid", 0.004)
    assert len(kd) == len(points) and grid.nbytes > kd.nbytes > 0
    np.testing.assert_array_equal(kd.points, points)
    assert "grid" in repr(grid)
    idx, d2 = grid.query(np.zeros((0, 3)))
    assert idx.shape == d2.shape == (0,)
    assert idx.dtype == np.int64 and d2.dtype == np.float64


def test_concurrent_queries_from_threads_agree() -> None:
    points = clouds(RNG_SEED)["uniform"]
    index = ModelIndex(points, kind="grid", cell=0.005)
    queries = tracker_queries(points, np.random.default_rng(9))
    want = index.query(queries)
    results: list[tuple[np.ndarray, np.ndarray]] = []

    def work() -> None:
        results.append(index.query(queries))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 4
    for idx, d2 in results:
        np.testing.assert_array_equal(idx, want[0])
        np.testing.assert_array_equal(d2, want[1])


GOOD = np.zeros((4, 3))


@pytest.mark.parametrize(
    "kwargs,exc,words",
    [
        ({"points": GOOD.astype(np.float32)}, TypeError, ["points", "float64"]),
        ({"points": GOOD.astype(np.int64)}, TypeError, ["points", "float64"]),
        ({"points": GOOD.tolist()}, TypeError, ["points"]),
        ({"points": np.zeros((4, 2))}, ValueError, ["points", "(N, 3)", "(4, 2)"]),
        ({"points": np.zeros(3)}, ValueError, ["points", "(N, 3)"]),
        ({"points": np.zeros((2, 4, 3))}, ValueError, ["points", "(N, 3)"]),
        ({"points": np.zeros((0, 3))}, ValueError, ["points", "empty"]),
        ({"points": np.array([[0.0, np.nan, 0.0]])}, ValueError, ["points", "finite", "row 0"]),
        ({"points": np.array([[0.0, 0, 0], [np.inf, 0, 0]])}, ValueError, ["points", "row 1"]),
        ({"points": GOOD, "kind": "octree"}, ValueError, ["kind", "octree"]),
        ({"points": GOOD, "kind": 3}, TypeError, ["kind"]),
        ({"points": GOOD, "kind": "grid", "cell": 0.0}, ValueError, ["cell", "> 0"]),
        ({"points": GOOD, "kind": "grid", "cell": -0.002}, ValueError, ["cell", "> 0"]),
        ({"points": GOOD, "kind": "grid", "cell": float("nan")}, ValueError, ["cell"]),
        ({"points": GOOD, "kind": "grid", "cell": "2mm"}, TypeError, ["cell"]),
        (
            {"points": np.array([[0.0, 0, 0], [0.3, 0.3, 0.3]]), "kind": "grid", "cell": 1e-5},
            ValueError,
            ["cell", "memory cap"],
        ),
    ],
)
def test_bad_construction_raises_naming_the_argument(kwargs, exc, words) -> None:
    with pytest.raises(exc) as info:
        ModelIndex(**kwargs)
    for w in words:
        assert w in str(info.value), (w, str(info.value))


@pytest.mark.parametrize(
    "queries,exc,words",
    [
        (np.zeros((5, 3), dtype=np.float32), TypeError, ["queries", "float64"]),
        ([[0.0, 0.0, 0.0]], TypeError, ["queries"]),
        (np.zeros(3), ValueError, ["queries", "(N, 3)", "(3,)"]),
        (np.zeros((5, 4)), ValueError, ["queries", "(N, 3)"]),
        (np.array([[0.0, 0.0, 0.0], [0.0, np.nan, 0.0]]), ValueError, ["queries", "row 1"]),
        (np.array([[np.inf, 0.0, 0.0]]), ValueError, ["queries", "finite"]),
    ],
)
def test_bad_queries_raise_naming_the_argument(queries, exc, words) -> None:
    for kind in ("kdtree", "grid"):
        with pytest.raises(exc) as info:
            ModelIndex(GOOD + np.arange(4)[:, None] * 0.01, kind=kind).query(queries)
        for w in words:
            assert w in str(info.value), (w, str(info.value))


def test_margin_widens_the_grid_and_stays_exact() -> None:
    """``margin`` grows the grid (more memory) and the answers to queries about 8 cm out stay
    the brute-force ones; a negative or non-numeric margin is refused by name."""
    rng = np.random.default_rng(RNG_SEED + 7)
    points = rng.uniform(-0.05, 0.05, size=(400, 3))
    far = rng.normal(size=(300, 3))
    far = 0.05 + 0.08 * far / np.linalg.norm(far, axis=1, keepdims=True)
    narrow = ModelIndex(points, kind="grid", cell=0.01)
    wide = ModelIndex(points, kind="grid", cell=0.01, margin=0.1)
    assert wide.nbytes > narrow.nbytes
    d2 = ((far[:, None, :] - points[None, :, :]) ** 2).sum(-1)
    for index in (narrow, wide):
        idx, got = index.query(far)
        np.testing.assert_array_equal(got, d2[np.arange(len(far)), idx])
        np.testing.assert_allclose(got, d2.min(axis=1), rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="margin"):
        ModelIndex(points, kind="grid", margin=-1.0)
    with pytest.raises(TypeError, match="margin"):
        ModelIndex(points, kind="grid", margin="wide")  # type: ignore[arg-type]


def test_normals_equal_a_numpy_pca_up_to_sign() -> None:
    """Each point's normal is the least-spread direction of it and its 11 nearest others
    (NumPy eigh on SciPy's neighbours); on a plane the normal is the plane's."""
    rng = np.random.default_rng(RNG_SEED + 8)
    points = rng.uniform(-0.05, 0.05, size=(500, 3))
    _, idx = cKDTree(points).query(points, k=12)
    hood = points[idx] - points[idx].mean(axis=1, keepdims=True)
    want = np.linalg.eigh(np.einsum("nki,nkj->nij", hood, hood))[1][:, :, 0]
    got = ModelIndex(points).normals()
    np.testing.assert_allclose(np.abs(np.sum(got * want, axis=1)), 1.0, rtol=0, atol=1e-9)
    flat = np.c_[points[:, :2], np.zeros(len(points))]
    n = ModelIndex(flat, kind="grid", cell=0.01).normals()
    np.testing.assert_allclose(np.abs(n[:, 2]), 1.0, rtol=0, atol=1e-12)
