"""The Python API of the tracker: defaults, input validation, no mutation of caller arrays."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

import artreg.tracking
from artreg import MultiTracker, PoseEstimate, Tracker, TrackerConfig, _core

RNG = np.random.default_rng(0)
MODEL = RNG.uniform(-0.05, 0.05, size=(300, 3))
KD = TrackerConfig(search="kdtree")


def test_module_docstring_example_runs() -> None:
    result = doctest.testmod(artreg.tracking)
    assert result.attempted > 0 and result.failed == 0


def test_python_defaults_equal_the_rust_defaults() -> None:
    rust = _core.tracker_default_config()
    py = TrackerConfig()._native()
    assert rust.keys() == py.keys()
    for key, value in rust.items():
        if isinstance(value, str):
            assert py[key] == value, key
        else:
            np.testing.assert_allclose(py[key], value, rtol=1e-15, err_msg=key)


def test_estimate_fields_and_types() -> None:
    trk = Tracker(MODEL, np.eye(4), KD)
    est = trk.update(MODEL)
    assert isinstance(est, PoseEstimate)
    assert est.world_T_part.shape == (4, 4) and est.world_T_part.dtype == np.float64
    assert est.covariance.shape == (6, 6)
    np.testing.assert_array_equal(est.covariance, est.covariance.T)
    assert np.all(np.linalg.eigvalsh(est.covariance) > 0)
    assert est.inlier_fraction == 1.0 and est.inliers == len(MODEL) and est.tactile_inliers == 0
    assert est.iterations == KD.iterations and not est.lost
    np.testing.assert_array_equal(trk.world_T_part, est.world_T_part)
    assert trk.model_points.shape == MODEL.shape and trk.spacing > 0


def test_inputs_are_never_modified_and_any_strides_are_read() -> None:
    model = np.asfortranarray(MODEL.copy())
    pose = np.eye(4)
    scene = np.repeat(MODEL, 2, axis=0)[::2] + 0.001  # a strided view
    touch = MODEL[:5].copy()
    copies = [a.copy() for a in (model, pose, scene, touch)]
    trk = Tracker(model, pose, KD)
    trk.update(scene, touch, np.eye(4))
    for a, c in zip((model, pose, scene, touch), copies, strict=True):
        np.testing.assert_array_equal(a, c)
    ref = Tracker(MODEL, np.eye(4), KD).update(np.ascontiguousarray(scene), touch, np.eye(4))
    np.testing.assert_array_equal(trk.world_T_part, ref.world_T_part)


def test_predict_grows_the_covariance_by_q_and_applies_the_increment() -> None:
    trk = Tracker(MODEL, np.eye(4), KD)
    p0 = trk.covariance
    inc = np.eye(4)
    inc[:3, 3] = [0.1, 0.0, 0.0]
    trk.predict(inc)
    np.testing.assert_allclose(trk.covariance, p0 + KD.process_covariance(), rtol=1e-14)
    np.testing.assert_allclose(trk.world_T_part, inc)


BAD_CONSTRUCT = [
    ({"model_points": MODEL[:, :2]}, ValueError, "model_points must have shape"),
    ({"model_points": MODEL.astype(bool)}, TypeError, "model_points must be an array of real"),
    (
        {"model_points": np.vstack([MODEL, [np.nan, 0, 0]])},
        ValueError,
        "model_points must be finite",
    ),
    ({"model_points": np.empty((0, 3))}, ValueError, "model_points must not be empty"),
    ({"world_T_part": np.eye(3)}, ValueError, "world_T_part must have shape"),
    ({"world_T_part": np.diag([1.0, 1.0, 2.0, 1.0])}, ValueError, "world_T_part is not a rotation"),
    ({"covariance": -np.eye(6)}, ValueError, "covariance"),
    ({"covariance": np.eye(6) + np.triu(np.ones((6, 6)), 1)}, ValueError, "symmetric"),
    ({"config": TrackerConfig(gate=0.0)}, ValueError, "gate"),
    ({"config": TrackerConfig(tactile_sigma=float("nan"))}, ValueError, "tactile_sigma"),
    ({"config": TrackerConfig(min_inlier_fraction=2.0)}, ValueError, "min_inlier_fraction"),
    ({"config": TrackerConfig(alpha=1e-3)}, ValueError, "negative covariance weight"),
    ({"config": TrackerConfig(search="octree")}, ValueError, "search must be"),
    ({"config": TrackerConfig(measurement="planar")}, ValueError, "measurement must be"),
    ({"config": TrackerConfig(measurement=1)}, TypeError, "measurement must be a str"),  # type: ignore[arg-type]
    ({"config": TrackerConfig(grid_cell=0.0)}, ValueError, "grid_cell"),
    ({"config": TrackerConfig(process_noise=np.zeros((6, 6)))}, ValueError, "process_noise"),
    ({"config": TrackerConfig(lost_rotation_variance=-1.0)}, ValueError, "lost_rotation_variance"),
]


@pytest.mark.parametrize(("change", "error", "message"), BAD_CONSTRUCT)
def test_bad_construction_names_the_argument(change, error, message) -> None:
    args = {"model_points": MODEL, "world_T_part": np.eye(4), "config": KD, "covariance": None}
    args.update(change)
    with pytest.raises(error, match=message):
        Tracker(**args)


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("process_sigma_translation", 0.0, ValueError),
        ("initial_sigma_rotation", float("inf"), ValueError),
        ("iterations", 1.5, TypeError),
        ("lost_after", True, TypeError),
    ],
)
def test_bad_config_fields_raise_at_construction(field, value, error) -> None:
    with pytest.raises(error, match=field):
        TrackerConfig(**{field: value})


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"scene_points": MODEL[:, :2]}, ValueError, "scene_points must have shape"),
        ({"scene_points": MODEL.astype(complex)}, TypeError, "scene_points must be an array of"),
        (
            {"scene_points": np.array([[0.0, np.inf, 0.0]])},
            ValueError,
            "scene_points must be finite",
        ),
        ({"scene_points": np.empty((0, 3))}, ValueError, "scene_points must not be empty"),
        ({"tactile_points": np.array([[np.nan, 0.0, 0.0]])}, ValueError, "tactile_points must be"),
        ({"tactile_points": np.zeros(3)}, ValueError, "tactile_points must have shape"),
        ({"increment": np.eye(3)}, ValueError, "increment must have shape"),
        ({"increment": 2 * np.eye(4)}, ValueError, "increment"),
    ],
)
def test_bad_update_arguments_name_the_argument(kwargs, error, message) -> None:
    trk = Tracker(MODEL, np.eye(4), KD)
    before = trk.world_T_part, trk.covariance
    args = {"scene_points": MODEL}
    args.update(kwargs)
    with pytest.raises(error, match=message):
        trk.update(**args)
    # A refused call leaves the state as it was.
    np.testing.assert_array_equal(trk.world_T_part, before[0])
    np.testing.assert_array_equal(trk.covariance, before[1])


def test_tactile_only_update_is_allowed() -> None:
    trk = Tracker(MODEL, np.eye(4), KD)
    est = trk.update(np.empty((0, 3)), MODEL[:10])
    assert est.tactile_inliers == 10 and est.inliers == 0


def test_from_segment_builds_the_part_frame() -> None:
    rng = np.random.default_rng(1)
    seg = rng.uniform([-0.1, -0.03, 0.04], [0.1, 0.03, 0.04], size=(2000, 3))  # a top face
    trk = Tracker.from_segment(seg, KD, support_height=0.0)
    T = trk.world_T_part
    np.testing.assert_allclose(T[:3, 3], seg.mean(axis=0), atol=1e-12)
    assert abs(T[0, 0]) > 0.99 and T[2, 2] > 0.99  # Vx along the long side, Vz up
    assert len(trk.model_points) > len(seg)  # the extruded walls
    plain = Tracker.from_segment(seg, KD, complete=False)
    assert len(plain.model_points) == len(seg)
    with pytest.raises(ValueError, match="at least 3"):
        Tracker.from_segment(seg[:2], KD)
    with pytest.raises(ValueError, match="up"):
        Tracker.from_segment(seg, KD, up=(0.0, 0.0, 0.0))


def test_multitracker_validates_and_shares_its_trackers() -> None:
    a = Tracker(MODEL, np.eye(4), KD)
    with pytest.raises(ValueError, match="must not be empty"):
        MultiTracker([])
    with pytest.raises(TypeError, match=r"trackers\[1\]"):
        MultiTracker([a, "b"])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="same Tracker twice"):
        MultiTracker([a, a])
    far = np.eye(4)
    far[:3, 3] = [1.0, 0.0, 0.0]
    b = Tracker(MODEL, far, KD)
    mt = MultiTracker([a, b])
    with pytest.raises(ValueError, match="one entry per tracker"):
        mt.update([MODEL], increments=[None])
    with pytest.raises(ValueError, match=r"segments\[1\] must be finite"):
        mt.update([MODEL, np.array([[np.nan, 0.0, 0.0]])])
    clutter = np.array([[5.0, 5.0, 5.0]])
    out = mt.update([MODEL + far[:3, 3], clutter, MODEL])
    assert len(out.estimates) == 2
    np.testing.assert_array_equal(out.unclaimed, clutter)
    assert out.unclaimed_tactile.shape == (0, 3)
    assert out.estimates[0].inliers == len(MODEL) and out.estimates[1].inliers == len(MODEL)
    np.testing.assert_array_equal(a.world_T_part, out.estimates[0].world_T_part)
    np.testing.assert_array_equal(b.world_T_part, out.estimates[1].world_T_part)
