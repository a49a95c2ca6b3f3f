"""The Rust tracker against an independent NumPy/SciPy reference of the same algorithm, and the
reference's push-through gain against the naive 3Q x 3Q solve."""

from __future__ import annotations

import numpy as np
import pytest

from artreg import Tracker, TrackerConfig
from support import reference_ukf as ref
from support import scenes


def _reference(model: np.ndarray, T0: np.ndarray, cfg: TrackerConfig) -> ref.ReferenceTracker:
    """The NumPy reference with `cfg`'s settings (those the reference implements)."""
    return ref.ReferenceTracker(
        model,
        T0,
        cfg.initial_covariance(),
        cfg.process_covariance(),
        sensor_sigma=cfg.sensor_sigma,
        gate=cfg.gate,
        tactile_sigma=cfg.tactile_sigma,
        tactile_gate=cfg.tactile_gate,
        iterations=cfg.iterations,
        measurement=cfg.measurement,
        step_tolerance=cfg.step_tolerance,
        point_first=cfg.point_first,
    )


@pytest.mark.parametrize("q", [1, 20, 200])
def test_reference_push_through_equals_the_naive_solve(q: int) -> None:
    rng = np.random.default_rng(q)
    lam, wm, wc = ref.weights()
    A = rng.normal(size=(6, 6))
    P = (A @ A.T + 0.1 * np.eye(6)) * 1e-4
    L = np.linalg.cholesky((6 + lam) * P)
    xi = np.vstack([np.zeros(6), L.T, -L.T])
    T = ref.exp(rng.normal(0, 0.3, 6))
    model = rng.uniform(-0.1, 0.1, size=(q, 3))
    h = np.stack([ref.act(T @ ref.exp(v), model).ravel() for v in xi], axis=1)
    y = ref.act(T @ ref.exp(rng.normal(0, 0.01, 6)), model).ravel() + rng.normal(0, 1e-3, 3 * q)
    r = rng.uniform(0.5e-6, 4e-6, 3 * q)
    k_nu, p_post, nis = ref.push_through(xi, wm, wc, h, y, r, np.zeros(13))
    k_nu_n, p_post_n, nis_n = ref.naive_gain(xi, wm, wc, h, y, r)
    np.testing.assert_allclose(k_nu, k_nu_n, rtol=1e-9, atol=0)
    assert np.abs(p_post - p_post_n).max() <= 1e-9 * np.abs(P).max()
    assert abs(nis - nis_n) <= 1e-9 * nis_n


CASES = [
    (seed, shape, iterations, tactile, increment)
    for seed, shape in enumerate(["box", "cylinder", "l_shape"])
    for iterations, tactile, increment in [(1, False, False), (3, True, True)]
]


@pytest.mark.parametrize(("seed", "shape", "iterations", "tactile", "increment"), CASES)
@pytest.mark.parametrize(
    ("search", "measurement"),
    [
        ("kdtree", "point"),
        ("grid", "point"),
        ("grid", "plane"),
        ("kdtree", "quadric"),
        ("grid", "quadric"),
    ],
)
def test_rust_tracker_equals_the_numpy_reference(
    seed: int,
    shape: str,
    iterations: int,
    tactile: bool,
    increment: bool,
    search: str,
    measurement: str,
) -> None:
    sc = scenes.make_scene(seed, shape, frames=6)
    rng = np.random.default_rng(seed)
    cfg = TrackerConfig(search=search, iterations=iterations, measurement=measurement)
    T0 = sc.poses[0] @ ref.exp(rng.normal(0, [0.003] * 3 + [0.02] * 3))
    trk = Tracker(sc.model, T0, cfg)
    rt = _reference(sc.model, T0, cfg)
    for k in range(1, 6):
        cloud = sc.view(k, n=600)
        touch = scenes.transform(sc.poses[k], sc.model[:8]) if tactile else None
        inc = sc.poses[k] @ ref.inv(sc.poses[k - 1]) if increment else None
        est = trk.update(cloud, touch, inc)
        T_ref, P_ref = rt.update(cloud, touch, inc)
        np.testing.assert_allclose(est.world_T_part, T_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(
            est.covariance, P_ref, rtol=1e-8, atol=1e-8 * np.abs(P_ref).max()
        )
        assert est.nis == pytest.approx(rt.nis / rt.dim, rel=1e-8)
        assert est.iterations == rt.used
        if measurement != "quadric":  # 3 rows per point, or 1; quadric adds boundary rows
            assert rt.dim == (3 if measurement == "point" else 1) * (
                est.inliers + est.tactile_inliers
            )


@pytest.mark.parametrize("shape", ["box", "cylinder"])
def test_rust_tracker_equals_the_reference_on_a_model_with_a_boundary(shape: str) -> None:
    """Half of the model (a one-view model's open edge): the quadric rows of the points
    matched on its boundary gain their tangential rows, in both implementations alike."""
    sc = scenes.make_scene(4, shape, frames=6)
    model = sc.model[sc.model[:, 0] > -0.01]
    rng = np.random.default_rng(4)
    T0 = sc.poses[0] @ ref.exp(rng.normal(0, [0.003] * 3 + [0.02] * 3))
    cfg = TrackerConfig(search="kdtree")
    trk = Tracker(model, T0, cfg)
    rt = _reference(model, T0, cfg)
    assert np.any(rt.patches[4] != 0), "no boundary found"
    boundary_rows = 0
    for k in range(1, 6):
        cloud = sc.view(k, n=600)
        est = trk.update(cloud)
        T_ref, P_ref = rt.update(cloud)
        np.testing.assert_allclose(est.world_T_part, T_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(
            est.covariance, P_ref, rtol=1e-8, atol=1e-8 * np.abs(P_ref).max()
        )
        assert est.nis == pytest.approx(rt.nis / rt.dim, rel=1e-8)
        boundary_rows += rt.dim - est.inliers
    assert boundary_rows > 20, boundary_rows


@pytest.mark.parametrize(("seed", "shape"), list(enumerate(["box", "cylinder", "l_shape"])))
def test_rust_tracker_equals_the_reference_with_a_first_point_iteration(
    seed: int, shape: str
) -> None:
    """``point_first``: the first of three iterations takes point rows, the later ones quadric
    rows, alike in both implementations; the point iteration is never the last."""
    sc = scenes.make_scene(seed, shape, frames=6)
    rng = np.random.default_rng(seed)
    cfg = TrackerConfig(point_first=True)
    T0 = sc.poses[0] @ ref.exp(rng.normal(0, [0.003] * 3 + [0.02] * 3))
    trk = Tracker(sc.model, T0, cfg)
    rt = _reference(sc.model, T0, cfg)
    for k in range(1, 6):
        cloud = sc.view(k, n=600)
        est = trk.update(cloud)
        T_ref, P_ref = rt.update(cloud)
        np.testing.assert_allclose(est.world_T_part, T_ref, rtol=0, atol=1e-10)
        np.testing.assert_allclose(
            est.covariance, P_ref, rtol=1e-8, atol=1e-8 * np.abs(P_ref).max()
        )
        assert est.iterations == rt.used >= 2


@pytest.mark.parametrize("point_first", [True, False])
def test_a_part_at_rest_stops_iterating_early(point_first: bool) -> None:
    """``step_tolerance``: once the track has settled on a part at rest, an update without
    ``point_first`` stops before its third iteration; with it, never before its first quadric one;
    in both implementations alike."""
    sc = scenes.make_scene(0, "box", frames=2)
    cfg = TrackerConfig(point_first=point_first)
    trk = Tracker(sc.model, sc.poses[0], cfg)
    rt = _reference(sc.model, sc.poses[0], cfg)
    rng = np.random.default_rng(5)
    used = []
    for _ in range(12):
        cloud = sc.view(0, n=600) + rng.normal(0.0, 1e-5, (1, 3))  # fresh noise, same pose
        est = trk.update(cloud)
        T_ref, _ = rt.update(cloud)
        np.testing.assert_allclose(est.world_T_part, T_ref, rtol=0, atol=1e-10)
        assert est.iterations == rt.used
        used.append(est.iterations)
    if point_first:  # the point rows' iterate lies off the quadric rows' optimum
        assert min(used) >= 2, used
    else:  # the next view's noise moves the estimate by about the tolerance
        assert max(used[2:]) < 3, used
