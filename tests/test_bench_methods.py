"""Every method recovers a known small motion of a partial view, through one interface."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from artreg.bench.methods import METHODS, ArtRegMethod, ModelInput, make_method
from artreg.bench.metrics import adi
from artreg.bench.partnet import sample_surface


def _unit_cube() -> tuple[np.ndarray, np.ndarray]:
    """The unit cube's corners and triangles (outward winding)."""
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    faces = np.array(
        [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    )  # fmt: skip
    return corners, faces


def _l_solid() -> tuple[np.ndarray, np.ndarray]:
    """An L-shaped solid (no symmetry), ~0.4 m across: vertices and triangles."""
    corners, faces = _unit_cube()
    a = corners * [0.4, 0.1, 0.1]
    b = corners * [0.1, 0.3, 0.1] + [0.0, 0.1, 0.0]
    return np.vstack([a, b]), np.vstack([faces, faces + 8])


def _box_model(rng: np.random.Generator, n: int = 4000) -> ModelInput:
    """The L-shaped solid as a model cloud with face normals, centred on its points' mean."""
    pts, nrm = sample_surface(*_l_solid(), n, rng, "all")
    return ModelInput(pts - pts.mean(axis=0), nrm)


def _motion(rng: np.random.Generator, t: float, deg: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(
        np.radians(deg) * Rotation.random(random_state=rng).as_rotvec() / np.pi
    ).as_matrix()
    T[:3, 3] = rng.normal(0.0, t / np.sqrt(3), 3)
    return T


@pytest.mark.parametrize("name", METHODS)
def test_method_recovers_a_small_motion_of_a_partial_view(name: str) -> None:
    rng = np.random.default_rng(7)
    model = _box_model(rng)
    start = np.eye(4)
    start[:3, 3] = [0.2, -0.1, 0.5]
    truth = start @ _motion(rng, 0.03, 8.0)  # ~3 cm and up to 8 degrees away
    # the camera sees the faces turned towards (1, 1, 1) (a partial view), 1 mm noise
    world = model.points @ truth[:3, :3].T + truth[:3, 3]
    facing = (model.normals @ truth[:3, :3].T) @ (np.ones(3) / np.sqrt(3)) > 0.2
    scene = world[facing][:600] + rng.normal(0.0, 0.001, (min(600, int(facing.sum())), 3))
    before = adi(model.points, truth, start)
    est = make_method(name, budget=30, seed=0).track([model], [start], [[scene]])
    assert len(est) == 1 and len(est[0]) == 1
    after = adi(model.points, truth, est[0][0])
    # from > 1 cm ADI to within 2 mm (twice the sensor noise)
    assert before > 0.01
    assert after < 0.002, (name, before, after)


def test_methods_take_whole_clouds_and_reject_bad_frames() -> None:
    rng = np.random.default_rng(0)
    model = _box_model(rng)
    m = make_method("icp-p2p")
    whole = model.points[:500] + np.array([0.0, 0.0, 0.01])
    out = m.track([model, model], [np.eye(4), np.eye(4)], [whole])
    assert len(out[0]) == 2
    with pytest.raises(ValueError, match="frames"):
        m.track([model, model], [np.eye(4), np.eye(4)], [[whole]])
    with pytest.raises(ValueError, match="init_poses"):
        m.track([model], [np.eye(4), np.eye(4)], [[whole]])
    with pytest.raises(ValueError, match="method"):
        make_method("ancsh")


def test_artreg_tracks_a_turning_one_view_model_frame_to_frame() -> None:
    # The tracking tables' setting: the model is the first frame's view of the object, and
    # as the object turns the camera sees faces that model lacks. A persistent filter keeps
    # the motion it has seen; point-to-plane ICP, restarted from the last pose, drifts. Each
    # frame samples the surface afresh, as a camera does (frames drawn from the model's own
    # points would match point to point exactly, which no camera gives).
    rng = np.random.default_rng(11)
    full = _box_model(rng)
    centre = sample_surface(*_l_solid(), 4000, np.random.default_rng(11), "all")[0].mean(axis=0)
    view = np.ones(3) / np.sqrt(3)
    first = full.normals @ view > 0.2
    model = ModelInput(full.points[first], full.normals[first])
    start = np.eye(4)
    start[:3, 3] = [0.2, -0.1, 0.5]
    step = _motion(rng, 0.006, 6.0)  # ~6 mm and up to 6 degrees a frame, 12 frames
    truths, frames, T = [], [], start
    for _ in range(12):
        T = T @ step
        pts, nrm = sample_surface(*_l_solid(), 4000, rng, "all")
        world = (pts - centre) @ T[:3, :3].T + T[:3, 3]
        facing = (nrm @ T[:3, :3].T) @ view > 0.2
        idx = rng.choice(np.flatnonzero(facing), 600, replace=False)
        truths.append(T)
        frames.append([world[idx] + rng.normal(0.0, 0.001, (600, 3))])
    assert adi(full.points, truths[-1], start) > 0.05  # it travels far
    errors = {}
    for name in ("artreg", "icp-p2l"):
        est = make_method(name, budget=5, seed=0).track([model], [start], frames)
        assert len(est) == len(frames)
        errors[name] = [adi(full.points, t, e[0]) for t, e in zip(truths, est, strict=True)]
    # Within a sensor sigma on average (the last frames see one face of the model, which
    # leaves its slide along that face to the face's outline: a few mm at worst)...
    assert np.mean(errors["artreg"]) < 0.001, errors
    # ... and never as far off as ICP gets.
    assert max(errors["artreg"]) < max(errors["icp-p2l"]), errors


def _adi_brute(points: np.ndarray, gt: np.ndarray, est: np.ndarray) -> float:
    a = points @ gt[:3, :3].T + gt[:3, 3]
    b = points @ est[:3, :3].T + est[:3, 3]
    return float(np.linalg.norm(a[:, None] - b[None], axis=2).min(axis=1).mean())


def test_artreg_point_to_plane_beats_point_to_point_on_generated_objects() -> None:
    # Coarse models (2000 points on ~1 m objects, ~2 cm apart) of the generated objects, one
    # seeded pose of each category: matching scene points to the nearest model *point*
    # leaves an error of the order of the spacing, matching them to its tangent plane does
    # not. The benchmark's ArtReg settings, every level with the one measurement, but the
    # translation P0 / process noise of 0.05 / 0.005 x extent it used before issue 6: with
    # its present 0.02 / 0.01 the point-to-point fit catches up on these coarse models
    # (20 rounds: point 1.68 cm, plane 1.58 cm mean), the plane's precision no longer shows.
    # Likewise the anneal of 0.02 it used before (with the present 0.1 the last levels'
    # process noise hides it too on these coarse models: point 1.99, plane 1.69 cm mean),
    # and no thin-link clip (it came later still; with its 0.3 here: point 2.23, plane 1.77),
    # and no surface-match last level (later again; it would put the point fit's last level
    # on planes too), and every scene point in every level (the thinned coarse and plane
    # levels came last: on these 600-point scenes the plane fit on 300 of them lost a link).
    import dataclasses

    from artreg.bench.runner import plan_trials, render_trial

    sources = [f"generated:{c}:3" for c in ("drawer", "dishwasher", "blade", "eyeglasses")]
    specs = plan_trials(sources, ["artreg"], seed=5, poses=1, n_model_points=2000)
    errors: dict[str, list[float]] = {"point": [], "plane": []}
    for spec in specs:
        r = render_trial(dataclasses.replace(spec, max_scene_points=600))
        for kind, errs in errors.items():
            m = make_method("artreg", budget=20)
            assert isinstance(m, ArtRegMethod)
            reg = dataclasses.replace(
                m.registration,
                absolute={**m.registration.absolute, "measurement": kind},
                relative={
                    **m.registration.relative,
                    "initial_sigma_translation": 0.05,
                    "process_sigma_translation": 0.005,
                },
                coarse_levels=0,
                anneal=0.02,
                thin_cap=0.0,
                polish_levels=0,
                coarse_points=0,
                plane_points=0,
            )
            m = dataclasses.replace(m, registration=reg)
            est = m.track(r.models, r.init, r.frames)[-1]
            errs += [
                _adi_brute(mod.points[::2], gt, e)
                for mod, gt, e in zip(r.models, r.truth[-1], est, strict=True)
            ]
    assert np.mean(errors["plane"]) < 0.75 * np.mean(errors["point"]), errors
    assert np.median(errors["plane"]) < np.median(errors["point"]), errors


def test_artreg_plane_rows_use_the_model_normals_it_is_given() -> None:
    # Given the tracker's own PCA normals as the model's normals, ArtReg computes what it does
    # with PCA normals (to rounding: given normals are normalised again); given the mesh's
    # exact normals it computes something else (the normals reach the trackers).
    import dataclasses

    from artreg._core import ModelIndex

    rng = np.random.default_rng(3)
    model = _box_model(rng)
    start = np.eye(4)
    truth = _motion(rng, 0.02, 5.0)
    world = model.points @ truth[:3, :3].T + truth[:3, 3]
    facing = (model.normals @ truth[:3, :3].T) @ (np.ones(3) / np.sqrt(3)) > 0.2
    scene = world[facing][:400]
    pca = ModelInput(model.points, ModelIndex(model.points, "kdtree").normals())
    m = make_method("artreg", budget=10)
    plain = dataclasses.replace(m, model_normals=False).track([model], [start], [[scene]])
    same = m.track([pca], [start], [[scene]])
    exact = m.track([model], [start], [[scene]])
    np.testing.assert_allclose(same[0][0], plain[0][0], rtol=0, atol=1e-12)
    assert np.abs(exact[0][0] - plain[0][0]).max() > 1e-9


def test_artreg_tracks_the_sequence_protocol_on_a_metre_sized_object() -> None:
    # The sequence settings' search grid scales with the object: a fixed 5 mm cell over a
    # ~1.2 m generated dishwasher (plus a gate) is over the tracker's memory cap and was
    # refused. Tracked frame to frame, the door (49 cm ADI from its start at the last frame)
    # is followed: every link within 5 % of the object's size at every frame (coarse
    # 2000-point models, ~2 cm apart, and 400 scene points: a few cm is their floor).
    import dataclasses

    from artreg.bench.runner import plan_trials, render_trial

    (spec,) = plan_trials(
        ["generated:dishwasher:3"], ["artreg"], seed=5, poses=1, n_model_points=2000,
        protocol="sequence",
    )  # fmt: skip
    r = render_trial(dataclasses.replace(spec, max_scene_points=400))
    est = make_method("artreg", budget=50).track(r.models, r.init, r.frames)
    assert len(est) == len(r.frames) > 1
    starts = zip(r.models, r.init, r.truth[-1], strict=True)
    moved = max(_adi_brute(m.points[::4], gt, s) for m, s, gt in starts)
    assert moved > 0.2 * r.extent
    for frame, truth in zip(est, r.truth, strict=True):
        for m, gt, e in zip(r.models, truth, frame, strict=True):
            assert _adi_brute(m.points[::4], gt, e) < 0.05 * r.extent


def test_artreg_multi_start_recovers_a_slide_past_the_single_start_capture_range() -> None:
    # A generated knife (uniform box blade, ~1 m) slid 57 cm: from the joint-0 pose the fit
    # stops short in a basin where the blade's middle matches; the multi-start (shifts along
    # the blade's own principal axis, the same total rounds) reaches the simulator's truth.
    import dataclasses

    from artreg.bench.runner import TrialSpec, render_trial

    spec = TrialSpec(
        "generated:blade:0", 0, (0.6,), ("artreg",), n_model_points=4000, max_scene_points=800
    )
    r = render_trial(spec)
    multi = make_method("artreg")  # the benchmark's settings: a multi-start
    assert isinstance(multi, ArtRegMethod) and len(multi.registration.starts) >= 2
    single = dataclasses.replace(
        multi, registration=dataclasses.replace(multi.registration, starts=())
    )
    errs = {}
    for name, method in (("single", single), ("multi", multi)):
        est = method.track(r.models, r.init, r.frames)[-1]
        pairs = zip(r.models, r.truth[-1], est, strict=True)
        errs[name] = [adi(m.points, g, e) for m, g, e in pairs]
    blade_slide = float(np.linalg.norm(r.truth[-1][0][:3, 3] - r.init[0][:3, 3]))
    assert blade_slide > 0.5
    assert errs["single"][0] > 0.03 * r.extent, errs  # out of the single start's reach
    assert errs["multi"][0] < 0.01 * r.extent, errs
    assert errs["multi"][1] < 0.01 * r.extent, errs  # the handle stays put
    # a budget too small for the screening keeps the single start: the same fit as one
    small = [
        dataclasses.replace(m, budget=10).track(r.models, r.init, r.frames)[-1][0]
        for m in (multi, single)
    ]
    np.testing.assert_array_equal(small[0], small[1])


def test_artreg_thin_clip_bounds_a_plates_spread_by_its_thickness() -> None:
    """The clip on a thin plate's noise factor is cap x thickness over the spread of one
    round at factor 1 (translation sigma and rotation sigma x RMS distance from the frame
    origin, here a plate 1 cm thick at 0.4 m from it); a thick solid is not clipped."""
    from artreg.registration import RegistrationConfig, _thin_clip

    rng = np.random.default_rng(3)
    corners, faces = _unit_cube()
    plate = corners * [0.01, 0.2, 0.8]  # the frame's origin at a corner, as at a hinge
    pts, _ = sample_surface(plate, faces, 20000, rng, "all")
    config = RegistrationConfig()
    extent = 1.0
    clip = _thin_clip(pts, config, extent, 0.3, {})
    cfg = config.tracker_config(extent)
    # RMS distance from the origin of points uniform on the box's surface, face by face in
    # closed form: on a face a coordinate either spans [0, a] (E = a^2 / 3) or is 0 or a
    size = np.array([0.01, 0.2, 0.8])
    area, moment = 0.0, 0.0
    for fixed in range(3):
        free = [i for i in range(3) if i != fixed]
        a = float(np.prod(size[free]))
        for value in (0.0, size[fixed]):
            area += a
            moment += a * (value**2 + sum(size[i] ** 2 / 3 for i in free))
    rms = np.sqrt(moment / area)
    spread = np.hypot(cfg.process_sigma_translation, cfg.process_sigma_rotation * rms)
    # the least principal axis of the sampled points tilts by up to ~5e-4 rad off x, which
    # adds up to 5e-4 x 0.8 m to the 1 cm thickness along it (<= 4 %)
    assert clip == pytest.approx(0.3 * 0.01 / spread, rel=0.05)
    assert clip < 0.3  # the plane levels of such a plate are clipped
    thick = _thin_clip(_box_model(rng).points, config, 0.4, 0.3, {})
    assert thick > 1.0  # the 10 cm L-solid keeps the shared schedule
    # A single flat sheet (zero thickness) is not frozen: it keeps the shared schedule, and
    # artreg registers it (its clip once set its process noise to 0, a ValueError).
    sheet = np.column_stack([rng.random(3000) * 0.5, rng.random(3000) * 0.3, np.zeros(3000)])
    assert _thin_clip(sheet, config, 0.6, 0.3, {}) == np.inf
    from artreg import register

    moved = np.eye(4)
    moved[:3, 3] = [0.01, -0.005, 0.004]
    res = register(sheet, sheet @ moved[:3, :3].T + moved[:3, 3], np.eye(4), config)
    assert np.all(np.isfinite(res.world_T_part))


def test_artreg_polish_runs_the_last_levels_with_its_measurement(monkeypatch) -> None:
    """With ``polish_levels`` the last levels' trackers (and only theirs) get the polish
    settings, the coarse ones their own; the fit of a partial view still converges (exact
    points of the faces a camera sees, the mesh normals)."""
    import dataclasses

    import artreg.registration
    from artreg import Tracker

    rng = np.random.default_rng(2)
    model = _box_model(rng)
    start = np.eye(4)
    truth = start @ _motion(rng, 0.01, 3.0)
    world = model.points @ truth[:3, :3].T + truth[:3, 3]
    facing = (model.normals @ truth[:3, :3].T) @ (np.ones(3) / np.sqrt(3)) > 0.2
    scene = world[facing][:800]
    made: list[str] = []
    updates: list[str] = []

    class Recording(Tracker):
        @classmethod
        def _from_index(cls, *args, **kwargs):  # type: ignore[no-untyped-def]
            made.append(kwargs["config"].measurement)  # the registration's trackers share an index
            return super()._from_index(*args, **kwargs)

        def update(self, *args, **kwargs):  # type: ignore[no-untyped-def]
            updates.append(self.config.measurement)
            return super().update(*args, **kwargs)

    m = make_method("artreg", budget=30)
    assert isinstance(m, ArtRegMethod)
    reg = dataclasses.replace(m.registration, starts=(), polish_levels=2)
    m = dataclasses.replace(m, registration=reg)
    monkeypatch.setattr(artreg.registration, "Tracker", Recording)
    est = m.track([model], [start], [[scene]])[0][0]
    assert made == ["point", "plane", "surface"]
    # 30 rounds over 10 levels of 3: 5 coarse, 3 plane, 2 surface
    assert updates == ["point"] * 15 + ["plane"] * 9 + ["surface"] * 6
    assert adi(model.points, truth, est) < 2e-4


@pytest.mark.parametrize("sigma", [0.03, 0.01])
def test_surface_rows_rotation_spread_shrinks_the_model_by_its_variance(sigma: float) -> None:
    """Why the surface level's rotation noise is low (``RegistrationConfig.polish``): the
    unscented transform's predicted residual is the sigma points' mean, and a rotation
    spread of ``sigma`` per axis about the part frame's origin takes a model point ``q`` on
    average to ``(1 - sigma^2) q``, so the fit puts the model where, shrunk so about that
    origin, it meets the points. Exact points on a plate ``d`` from the origin, the filter
    at the true pose: one update moves the part by ``-sigma^2 d`` along the plate's normal
    (closed form, second order in ``sigma``; the estimated plate ends ``sigma^2 d`` nearer
    the origin than the points), where ``h(mean) = 0`` would keep it still. (At 0.05 rad
    the higher orders take ~20 % off: 2.0 mm against 2.5.)"""
    from artreg import Tracker, TrackerConfig

    rng = np.random.default_rng(4)
    d = 1.0
    model = np.column_stack([rng.uniform(-0.3, 0.3, (4000, 2)), np.full(4000, d)])
    normals = np.tile([0.0, 0.0, 1.0], (4000, 1))
    scene = np.column_stack([rng.uniform(-0.25, 0.25, (1500, 2)), np.full(1500, d)])
    cfg = TrackerConfig(
        measurement="surface",
        surface_patch=float("inf"),
        search="kdtree",
        sensor_sigma=0.001,
        process_sigma_translation=1e-9,
        process_sigma_rotation=1e-9,
    )
    cov = np.diag([1e-4] * 3 + [sigma**2] * 3)
    trk = Tracker(model, np.eye(4), config=cfg, covariance=cov, model_normals=normals)
    moved = np.asarray(trk.update(scene).world_T_part)[2, 3]
    assert moved == pytest.approx(-(sigma**2) * d, rel=0.1), moved


def test_baselines_get_artregs_starts_and_continue_the_best_fitting_one() -> None:
    """Every baseline's static fit screens artreg's starts for 3 rounds of its schedule and
    runs the rest (of the same 50 rounds) from the start whose pose the segment fits."""
    from artreg import RegistrationConfig
    from artreg.bench.methods import _PerLink
    from artreg.registration import _starts

    rng = np.random.default_rng(3)
    model = _box_model(rng)
    init = np.eye(4)
    shifted = _starts(model.points, init, RegistrationConfig().starts)
    assert len(shifted) == 5
    truth = shifted[3]  # the segment lies where the third shifted start puts the model
    scene = (model.points @ truth[:3, :3].T + truth[:3, 3])[model.normals[:, 2] > 0.5]
    calls: list[tuple[np.ndarray, range, int]] = []

    class Still(_PerLink):  # a method whose rounds do not move the pose
        def _register(self, k, scene, world_T_part, rounds, total):
            calls.append((world_T_part.copy(), rounds, total))
            return world_T_part

    (out,) = Still().track([model], [init], [[scene]])
    assert [c[1] for c in calls] == [range(3)] * 5 + [range(3, 38)]
    assert all(c[2] == 38 for c in calls)  # 5 x 3 + 35 = 50 rounds, as artreg spends them
    for (pose, _, _), start in zip(calls, shifted, strict=False):
        np.testing.assert_array_equal(pose, start)
    np.testing.assert_array_equal(calls[-1][0], truth)
    np.testing.assert_array_equal(out[0], truth)
    # Two frames (the sequence protocol): no screening, the whole budget a frame.
    calls.clear()
    Still().track([model], [init], [[scene], [scene]])
    assert [c[1] for c in calls] == [range(50)] * 2


@pytest.mark.parametrize(("total", "stages", "cut"), [(38, 5, 3), (50, 5, 0), (7, 3, 5), (4, 5, 2)])
def test_a_stretch_of_a_schedule_counts_the_rounds_of_each_stage_in_it(total, stages, cut):
    from artreg.bench.methods import _stretch

    edges = np.linspace(0, total, stages + 1).round().astype(int)
    stage_of = np.searchsorted(edges, np.arange(total), side="right") - 1  # brute force
    for rounds in (range(cut), range(cut, total)):
        expected = [int(np.sum(stage_of[list(rounds)] == s)) for s in range(stages)]
        assert _stretch(total, stages, rounds) == expected


def test_the_sequence_measurement_reaches_artreg_s_tracker_config() -> None:
    from artreg import TrackerConfig

    default = make_method("artreg").sequence_config(1.0).measurement
    assert default == TrackerConfig().measurement
    for kind in ("quadric", "point", "plane"):
        m = make_method("artreg", sequence_measurement=kind)
        assert m.sequence_config(1.0).measurement == kind
    # the other methods take the argument and ignore it
    assert isinstance(
        make_method("icp-p2l", sequence_measurement="point"), type(make_method("icp-p2l"))
    )
    with pytest.raises(ValueError, match="sequence_measurement"):
        make_method("artreg", sequence_measurement="surface")
    # the CLI offers exactly these
    from artreg.bench.methods import SEQUENCE_MEASUREMENTS
    from artreg.cli import build_parser

    args = build_parser().parse_args(["bench", "partnet"])
    assert args.sequence_measurement is None
    for kind in SEQUENCE_MEASUREMENTS:
        args = build_parser().parse_args(["bench", "partnet", "--sequence-measurement", kind])
        assert args.sequence_measurement == kind
