"""``artreg.register``: a known transform recovered from perturbed starts (as small_gicp's
registration test, with Open3D's ICP on the same fixture as the reference), the inputs users
have (float32, Open3D clouds), its fitness and RMSE against Open3D's evaluation, several
parts on their own segments on one or more threads, the benchmark's method calling it, and
bad input."""

from __future__ import annotations

import dataclasses
import threading

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import artreg
import artreg.registration
from artreg import RegistrationConfig, register, register_parts, register_segments
from support.scenes import l_shape

o3d = pytest.importorskip("open3d")


TRUTH = np.eye(4)
TRUTH[:3, :3] = Rotation.from_rotvec([0.3, -0.5, 0.8]).as_matrix()
TRUTH[:3, 3] = [0.4, -0.1, 0.7]


@pytest.fixture(scope="module")
def fixture() -> dict[str, np.ndarray]:
    """An L-shaped solid (16 x 12 x 5 cm, arms 4 cm wide; no symmetry): the model is 6000
    points of its outer surface with the faces' normals; the scene another 3000 points of
    it, moved by TRUTH, with 1 mm noise and 5 % outliers within 30 cm."""
    rng = np.random.default_rng(27)
    shape = l_shape(0.16, 0.12, 0.04, 0.05)
    model, normals = shape(rng, 6000)
    seen, _ = shape(rng, 3000)
    world = seen @ TRUTH[:3, :3].T + TRUTH[:3, 3]
    scene = world + rng.normal(0.0, 0.001, world.shape)
    outliers = TRUTH[:3, 3] + rng.uniform(-0.3, 0.3, (150, 3))
    return {"model": model, "normals": normals, "scene": np.vstack([scene, outliers])}


def _starts(n: int, t: float, deg: float, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        d, ax = rng.normal(size=3), rng.normal(size=3)
        P = np.eye(4)
        P[:3, :3] = Rotation.from_rotvec(np.radians(deg) * ax / np.linalg.norm(ax)).as_matrix()
        P[:3, 3] = t * d / np.linalg.norm(d)
        out.append(TRUTH @ P)
    return out


def _error(T: np.ndarray) -> tuple[float, float]:
    """Translation (m) and rotation (deg) of T against TRUTH."""
    D = np.linalg.inv(TRUTH) @ T
    angle = np.linalg.norm(Rotation.from_matrix(D[:3, :3]).as_rotvec())
    return float(np.linalg.norm(D[:3, 3])), float(np.degrees(angle))


def _pcd(points: np.ndarray, normals: np.ndarray | None = None):  # type: ignore[no-untyped-def]
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if normals is not None:
        pcd.normals = o3d.utility.Vector3dVector(normals)
    return pcd


# Starts 1-8 cm and 5-45 degrees off, two each.
STARTS = [T for k, (t, deg) in enumerate([(0.01, 5), (0.03, 15), (0.05, 30), (0.08, 45)])
          for T in _starts(2, t, deg, seed=k)]  # fmt: skip


def test_register_recovers_a_known_transform_from_perturbed_starts(fixture) -> None:
    """From every start ``register`` ends within 0.2 mm and 0.15 degrees of the truth
    (measured 0.05 mm, 0.094 degrees from each: 1 mm noise on 3000 points). The reference,
    Open3D's point-to-plane ICP (scene onto the model, 5 cm correspondences, 50 iterations),
    ends within 0.5 mm and 0.3 degrees from the same starts (measured 0.10 mm, 0.16-0.22
    degrees): the fixture's minimum is where TRUTH puts it, and register's rotation is no
    worse than ICP's."""
    reg = o3d.pipelines.registration
    model, scene = _pcd(fixture["model"], fixture["normals"]), _pcd(fixture["scene"])
    for init in STARTS:
        r = register(fixture["model"], fixture["scene"], init, model_normals=fixture["normals"])
        t, deg = _error(r.world_T_part)
        assert t < 0.2e-3 and deg < 0.15, (_error(init), t, deg)
        assert r.converged and not r.lost and r.iterations == RegistrationConfig().rounds
        # 150 of the 3150 scene points are outliers; the rest lie within 4 mm (0.02 x extent)
        assert 0.94 < r.fitness < 0.96
        np.linalg.cholesky(r.covariance)
        icp = reg.registration_icp(
            scene,
            model,
            0.05,
            np.linalg.inv(init),
            reg.TransformationEstimationPointToPlane(),
            reg.ICPConvergenceCriteria(max_iteration=50),
        )
        t_icp, deg_icp = _error(np.linalg.inv(np.asarray(icp.transformation)))
        assert t_icp < 0.5e-3 and deg_icp < 0.3, (t_icp, deg_icp)
        assert deg <= deg_icp, (deg, deg_icp)


def test_fitness_and_rmse_are_open3ds_evaluation_at_the_pose(fixture) -> None:
    r = register(fixture["model"], fixture["scene"], STARTS[0], model_normals=fixture["normals"])
    extent = float(np.linalg.norm(np.ptp(fixture["model"], axis=0)))
    threshold = RegistrationConfig().inlier_distance * extent
    ev = o3d.pipelines.registration.evaluate_registration(
        _pcd(fixture["scene"]), _pcd(fixture["model"]), threshold, np.linalg.inv(r.world_T_part)
    )
    assert r.fitness == pytest.approx(ev.fitness, abs=1e-12)
    assert r.inlier_rmse == pytest.approx(ev.inlier_rmse, rel=1e-9)


def test_open3d_clouds_and_float32_give_what_the_float64_arrays_give(fixture) -> None:
    model, normals, scene = fixture["model"], fixture["normals"], fixture["scene"]
    cfg = RegistrationConfig(rounds=12, starts=())
    init = STARTS[3]
    want = register(model, scene, init, cfg, model_normals=normals).world_T_part
    # a legacy cloud carries its normals
    legacy = register(_pcd(model, normals), _pcd(scene), init, cfg).world_T_part
    np.testing.assert_array_equal(legacy, want)
    # a tensor cloud holds float32: the same as the float32 values read as float64
    t_model = o3d.t.geometry.PointCloud(o3d.core.Tensor(model.astype(np.float32)))
    t_model.point.normals = o3d.core.Tensor(normals.astype(np.float32))
    t_scene = o3d.t.geometry.PointCloud(o3d.core.Tensor(scene.astype(np.float32)))
    as64 = [a.astype(np.float32).astype(np.float64) for a in (model, normals, scene)]
    want32 = register(as64[0], as64[2], init, cfg, model_normals=as64[1]).world_T_part
    np.testing.assert_array_equal(register(t_model, t_scene, init, cfg).world_T_part, want32)
    m32, s32 = model.astype(np.float32), scene.astype(np.float32)
    before = m32.copy(), s32.copy()
    got = register(m32, s32, init, cfg, model_normals=normals.astype(np.float32))
    np.testing.assert_array_equal(got.world_T_part, want32)
    # nothing the caller gave is changed, and the result shares no memory with it
    np.testing.assert_array_equal(m32, before[0])
    np.testing.assert_array_equal(s32, before[1])
    for out in (got.world_T_part, got.covariance):
        assert not any(np.shares_memory(out, a) for a in (m32, s32, model, scene, init))


def test_without_init_the_centroids_are_matched_first(fixture) -> None:
    # The model is centred at its origin and the scene about TRUTH's translation: the
    # default start is the identity rotation there, 0.8 rad from the truth's, within reach.
    r = register(fixture["model"], fixture["scene"], model_normals=fixture["normals"])
    t, deg = _error(r.world_T_part)
    assert t < 0.2e-3 and deg < 0.15


def test_levels_match_every_kth_scene_point_and_all_of_them_when_they_are_few(fixture) -> None:
    """``coarse_points`` / ``plane_points`` thin the scene those levels match to every
    ``ceil(M / n)``-th point: with ``n`` at least the scene's ``M`` points the fit is the one
    on every point, bit for bit; with fewer (the coarse levels on 150 of the 3150 points,
    every 21st) it still ends within the known transform's tolerance."""
    model, scene, normals = fixture["model"], fixture["scene"], fixture["normals"]
    base = RegistrationConfig(coarse_points=0, plane_points=0)
    every = register(model, scene, STARTS[-1], base, model_normals=normals)
    many = dataclasses.replace(base, coarse_points=len(scene), plane_points=len(scene))
    same = register(model, scene, STARTS[-1], many, model_normals=normals)
    np.testing.assert_array_equal(same.world_T_part, every.world_T_part)
    few = dataclasses.replace(base, coarse_points=150)
    thinned = register(model, scene, STARTS[-1], few, model_normals=normals)
    assert not np.array_equal(thinned.world_T_part, every.world_T_part)
    t, deg = _error(thinned.world_T_part)
    assert t < 0.2e-3 and deg < 0.15, (t, deg)


def test_a_level_ends_at_its_first_round_that_moves_the_model_less_than_the_tolerance(
    fixture,
) -> None:
    """``level_tolerance``: a tolerance no round can miss (the whole extent) leaves one round
    a level (10 of the 50), and one no round can meet (1e-9 of the extent, 0.2 nm) every round."""
    model, scene, normals = fixture["model"], fixture["scene"], fixture["normals"]
    for tol, rounds in ((1.0, 10), (1e-9, 50), (0.0, 50)):
        cfg = RegistrationConfig(starts=(), level_tolerance=tol)
        r = register(model, scene, STARTS[0], cfg, model_normals=normals)
        assert r.iterations == rounds, (tol, r.iterations)


def test_too_few_rounds_are_reported_as_not_converged(fixture) -> None:
    cfg = RegistrationConfig(rounds=2, levels=2, starts=())
    r = register(fixture["model"], fixture["scene"], STARTS[-1], cfg)
    assert r.iterations == 2 and not r.converged
    assert _error(r.world_T_part)[0] > 0.2e-3


def test_parts_on_their_own_segments_get_what_register_gives_each_on_any_thread_count(
    fixture, monkeypatch
) -> None:
    """``register_segments`` of three parts (the fixture's model, a half-size copy of it and
    its first 2000 points, each with its own segment and start): every part's result is the
    one serial ``register`` of that part gives (the truth: no threads), bit for bit, pose and
    covariance alike, with 1 thread and with 2 (which fit the parts on two worker threads)."""
    rng = np.random.default_rng(3)
    model, normals, scene = fixture["model"], fixture["normals"], fixture["scene"]
    models = [model, 0.5 * model, model[:2000]]
    model_normals = [normals, normals, normals[:2000]]
    moves = [artreg.se3.exp(rng.normal(0.0, 0.3, 6)) for _ in models]
    segments = [
        artreg.se3.transform_points(moves[0], scene),
        artreg.se3.transform_points(moves[1], 0.5 * scene[::2]),
        artreg.se3.transform_points(moves[2], scene[1000:]),
    ]
    inits = [M @ T for M, T in zip(moves, STARTS[3:6], strict=True)]
    extent = float(np.linalg.norm(np.ptp(model, axis=0)))
    cfg = RegistrationConfig(extent=extent)
    truth = [
        register(m, seg, T, cfg, model_normals=n)
        for m, seg, T, n in zip(models, segments, inits, model_normals, strict=True)
    ]
    fit = artreg.registration._fit_segment
    ran_on: set[str] = set()

    def recorded(*args, **kwargs):  # type: ignore[no-untyped-def]
        ran_on.add(threading.current_thread().name)
        return fit(*args, **kwargs)

    monkeypatch.setattr(artreg.registration, "_fit_segment", recorded)
    for threads in (1, 2):
        ran_on.clear()
        got = register_segments(
            models, segments, inits, dataclasses.replace(cfg, threads=threads),
            model_normals=model_normals,
        )  # fmt: skip
        assert len(ran_on) == threads, ran_on
        for a, b in zip(got, truth, strict=True):
            np.testing.assert_array_equal(a.world_T_part, b.world_T_part)
            np.testing.assert_array_equal(a.covariance, b.covariance)
            assert (a.fitness, a.inlier_rmse, a.converged, a.iterations, a.lost) == (
                b.fitness, b.inlier_rmse, b.converged, b.iterations, b.lost
            )  # fmt: skip


def test_a_part_builds_one_model_index_and_fits_what_trackers_with_their_own_give(
    fixture, monkeypatch
) -> None:
    """One ``ModelIndex`` a part serves its three phases' trackers, the starts' scores and
    the result; the fit is bit for bit the one whose trackers build their own index (the
    truth: ``Tracker(points, ...)``), with the mesh normals and with the PCA ones."""
    model, normals, scene = fixture["model"], fixture["normals"], fixture["scene"]

    def fits() -> list[artreg.RegistrationResult]:
        return [register(model, scene, STARTS[2], model_normals=n) for n in (normals, None)]

    def own_index(cls, index, world_T_part, config, covariance=None, model_normals=None):  # type: ignore[no-untyped-def]
        return artreg.Tracker(index.points, world_T_part, config, covariance, model_normals)

    with monkeypatch.context() as m:
        m.setattr(artreg.Tracker, "_from_index", classmethod(own_index))
        truth = fits()
    built = []
    index_type = artreg.registration._core.ModelIndex

    def counted(*args):  # type: ignore[no-untyped-def]
        built.append(args)
        return index_type(*args)

    monkeypatch.setattr(artreg.registration._core, "ModelIndex", counted)
    for a, b in zip(fits(), truth, strict=True):
        np.testing.assert_array_equal(a.world_T_part, b.world_T_part)
        np.testing.assert_array_equal(a.covariance, b.covariance)
        assert (a.fitness, a.inlier_rmse, a.iterations) == (b.fitness, b.inlier_rmse, b.iterations)
    assert len(built) == 2  # one a fit


def test_threads_zero_follows_rayon_num_threads_else_the_cores_and_never_exceeds_the_parts(
    monkeypatch,
) -> None:
    threads = artreg.registration._threads
    monkeypatch.setenv("RAYON_NUM_THREADS", "1")
    assert threads(0, 4) == 1
    monkeypatch.setenv("RAYON_NUM_THREADS", "3")
    assert (threads(0, 4), threads(0, 2), threads(2, 4), threads(1, 4)) == (3, 2, 2, 1)
    monkeypatch.delenv("RAYON_NUM_THREADS")
    assert threads(0, 1000) == artreg.registration._cores() and threads(8, 1) == 1


@pytest.mark.parametrize(
    ("segments", "error", "words"),
    [
        ([np.ones((5, 3))], ValueError, ["segments", "one cloud per model (2)"]),
        ([np.ones((5, 3)), np.ones((2, 3))], ValueError, ["segments[1]", "at least 3"]),
        (np.ones((5, 3)), TypeError, ["segments", "sequence"]),
    ],
)
def test_register_segments_names_the_bad_segment(segments, error, words) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error) as info:
        register_segments([np.ones((5, 3))] * 2, segments, [np.eye(4)] * 2)
    for w in words:
        assert w in str(info.value), (w, str(info.value))


def test_the_benchmark_method_is_register_on_a_generated_object() -> None:
    """The PartNet benchmark's artreg method and ``register`` (the benchmark's settings, the
    object's extent, the mesh normals) give the same poses on a generated object, per link
    and for the whole cloud (``register_parts``)."""
    from artreg.bench.methods import make_method
    from artreg.bench.runner import plan_trials, render_trial

    for segments in ("mask", "none"):
        (spec,) = plan_trials(
            ["generated:drawer:1"], ["artreg"], seed=3, poses=1, n_model_points=2000,
            segments=segments,
        )  # fmt: skip
        r = render_trial(dataclasses.replace(spec, max_scene_points=500))
        est = make_method("artreg", budget=40).track(r.models, r.init, r.frames)[0]
        cfg = RegistrationConfig(rounds=40, extent=r.extent)
        (frame,) = r.frames
        if segments == "mask":
            want = [
                register(m.points, seg, T, cfg, model_normals=m.normals).world_T_part
                for m, T, seg in zip(r.models, r.init, frame, strict=True)
            ]
        else:
            results = register_parts(
                [m.points for m in r.models], frame, r.init, cfg,
                model_normals=[m.normals for m in r.models],
            )  # fmt: skip
            want = [x.world_T_part for x in results]
        for a, b in zip(est, want, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("args", "kwargs", "error", "words"),
    [
        ((np.zeros((5, 2)), np.zeros((5, 3))), {}, ValueError, ["model", "(N, 3)"]),
        ((np.ones((5, 3)), np.ones((2, 3))), {}, ValueError, ["scene", "at least 3"]),
        ((np.ones((5, 3)), np.full((5, 3), np.nan)), {}, ValueError, ["scene", "finite"]),
        ((np.ones((5, 3)), np.ones((5, 3)), 2 * np.eye(4)), {}, ValueError, ["init"]),
        ((np.ones((5, 3), bool), np.ones((5, 3))), {}, TypeError, ["model", "bool"]),
        ((np.ones((5, 3)), "scan.pcd"), {}, TypeError, ["scene", "str"]),
        ((np.ones((5, 3)), np.ones((5, 3)), None, {"rounds": 5}), {}, TypeError, ["config"]),
        ((np.ones((5, 3)), np.ones((5, 3))), {"model_normals": np.ones((4, 3))}, ValueError,
         ["model_normals", "one normal per model point"]),
    ],
)  # fmt: skip
def test_bad_input_names_the_argument(args, kwargs, error, words) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error) as info:
        register(*args, **kwargs)
    for w in words:
        assert w in str(info.value), (w, str(info.value))


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("rounds", 0, ValueError),
        ("coarse_points", -1, ValueError),
        ("level_tolerance", -1e-3, ValueError),
        ("plane_points", 2.5, TypeError),
        ("anneal", 0.0, ValueError),
        ("starts", (np.nan,), ValueError),
        ("absolute", {"measurement": "planes"}, ValueError),
        ("coarse", {"gate": "far"}, TypeError),
        ("relative", [1.0], TypeError),
        ("threads", -1, ValueError),
        ("threads", 2.0, TypeError),
        ("threads", True, TypeError),
    ],
)
def test_bad_settings_are_refused_when_the_config_is_made(field, value, error) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error):
        RegistrationConfig(**{field: value})


def test_a_bad_thread_count_is_named() -> None:
    with pytest.raises(ValueError, match="threads must be >= 0, got -1"):
        RegistrationConfig(threads=-1)
    with pytest.raises(TypeError, match="threads must be an int, got float"):
        RegistrationConfig(threads=2.0)


def test_module_docstring_example_runs() -> None:
    import doctest

    import artreg.registration

    result = doctest.testmod(artreg.registration)
    assert result.attempted > 0 and result.failed == 0


def test_register_is_exported_and_the_core_does_not_import_open3d() -> None:
    import subprocess
    import sys

    assert artreg.register is register
    code = "import sys, artreg; print(sorted({'open3d', 'scipy'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
