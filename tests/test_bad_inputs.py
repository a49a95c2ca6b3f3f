"""The bad-input catalogue of issue 10: one row per kind of bad input, across the public API.

Every row either expects an exception of a given type whose message names what was wrong,
or states the documented rule for an input that is accepted (README, "Robustness"). Every
row also checks that the caller's arrays came back unchanged (values and writeable flag).
Kinds already covered elsewhere (other dtypes and Open3D clouds: tests/test_inputs.py; wrong
shapes of se3 arguments, zero quaternions, bad ModelIndex kinds and cells, empty models, zero
gates) are not repeated.
"""

from __future__ import annotations

import json
import types
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from artreg import MultiTracker, Tracker, TrackerConfig, perception, se3
from artreg._core import ModelIndex
from artreg.bench.partnet import find_objects, load_object
from artreg.recording import Recording
from artreg.robots import CameraIntrinsics, RGBDFrame

RNG = np.random.default_rng(10)
MODEL = RNG.uniform(-0.03, 0.03, size=(150, 3))
KD = TrackerConfig(search="kdtree")
K = CameraIntrinsics(16, 12, 20.0, 20.0, 7.5, 5.5)


def _pose(t: tuple[float, float, float] = (0.0, 0.0, 0.0), R: Any = None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = t
    return T


def _strided(a: np.ndarray) -> np.ndarray:
    """A read-only, non-contiguous view holding the values of `a`."""
    big = np.zeros((a.shape[0] * 2, *a.shape[1:]))
    big[::2] = a
    view = big[::2]
    view.flags.writeable = False
    assert not view.flags.c_contiguous
    return view


def _readonly_fortran(a: np.ndarray) -> np.ndarray:
    f = np.asfortranarray(a)
    f.flags.writeable = False
    return f


def _trk(**kw: Any) -> Tracker:
    return Tracker(MODEL, np.eye(4), kw.pop("config", KD), **kw)


# --- documented rules for inputs that are accepted --------------------------------------


def _same_as_contiguous(f: Callable[..., Any]) -> Callable[[Any, tuple], None]:
    """Rule: any strides and read-only arrays are read as they are (same answer as a copy)."""

    def check(result: Any, args: tuple) -> None:
        again = f(*[np.ascontiguousarray(a) if isinstance(a, np.ndarray) else a for a in args])
        np.testing.assert_array_equal(np.asarray(result), np.asarray(again))

    return check


def _finite_estimate(result: Any, args: tuple) -> None:
    """Rule: degenerate but valid clouds give a finite estimate, no exception."""
    assert np.all(np.isfinite(result.world_T_part)) and np.all(np.isfinite(result.covariance))
    np.linalg.cholesky(result.covariance)


def _one_point_index(result: Any, args: tuple) -> None:
    idx, d2 = result
    q = args[0]
    np.testing.assert_array_equal(idx, np.zeros(len(q), dtype=np.int64))
    np.testing.assert_allclose(d2, ((q - [0.01, 0.02, 0.03]) ** 2).sum(axis=1), rtol=1e-12)


def _lowest_index_on_ties(result: Any, args: tuple) -> None:
    idx, d2 = result
    np.testing.assert_array_equal(idx, [0, 0])
    np.testing.assert_array_equal(d2, [1e-6, 0.0])  # five copies of one point: index 0 wins


def _no_parts(result: Any, args: tuple) -> None:
    assert result == []


def _huge_quaternion_normalised(result: Any, args: tuple) -> None:
    np.testing.assert_allclose(result, se3.from_quaternion([0.5, 0.5, 0.5, 0.5]), atol=1e-15)


def _skipped_and_reported(result: Any, args: tuple) -> None:
    rec: Recording = result
    frames = list(rec)
    assert frames == [] and len(rec.skipped) == 1 and "000000.npz" in rec.skipped[0].reason


# --- files --------------------------------------------------------------------------------


def _urdf_folder(tmp: Path, text: str) -> Path:
    folder = tmp / "obj_1"
    folder.mkdir()
    (folder / "mobility.urdf").write_text(text)
    return folder


_GOOD_JOINT = '<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>'


def _recording(tmp: Path, manifest: str | None, frame: bytes | None = None) -> Path:
    folder = tmp / "rec"
    (folder / "frames").mkdir(parents=True)
    if manifest is not None:
        (folder / "manifest.json").write_text(manifest)
    if frame is not None:
        (folder / "frames" / "000000.npz").write_bytes(frame)
    return folder


_MANIFEST = json.dumps(
    {
        "format": "artreg-recording",
        "schema_version": 1,
        "artreg_version": "0.1.0",
        "metadata": {},
        "frames": [{"file": "frames/000000.npz", "timestamp": 0.0}],
    }
)


@dataclass(frozen=True)
class Case:
    """One kind of bad input: ``call(*args())`` raises ``error`` naming ``words``, or, when
    ``error`` is None, returns a result that satisfies ``rule``."""

    call: Callable[..., Any]
    args: Callable[[Path], tuple]
    error: type[BaseException] | None
    words: tuple[str, ...] = ()
    rule: Callable[[Any, tuple], None] | None = None
    kw: dict[str, Any] = field(default_factory=dict)


def _nan_frame(_: Path) -> tuple:
    depth = np.full((12, 16), 0.5)
    depth[3, 4] = np.nan
    return (
        types.SimpleNamespace(
            rgb=np.zeros((12, 16, 3), np.uint8), depth=depth, intrinsics=K, world_T_camera=np.eye(4)
        ),
    )


CASES: dict[str, Case] = {
    # --- artreg.se3 ---------------------------------------------------------------------
    "se3-ragged-list": Case(se3.exp, lambda _: ([[0.0] * 6, [0.0] * 5],), TypeError, ("xi",)),
    "se3-none": Case(se3.log, lambda _: (None,), TypeError, ("T", "NoneType")),
    "se3-string": Case(se3.exp, lambda _: ("0 0 0 0 0 0",), TypeError, ("xi", "str")),
    "se3-complex-dtype": Case(
        se3.inverse, lambda _: (np.eye(4, dtype=complex),), TypeError, ("T", "complex")
    ),
    "se3-huge-tangent-1e300": Case(
        se3.exp, lambda _: (np.full(6, 1e300),), ValueError, ("xi", "not finite")
    ),
    "se3-overflowing-compose": Case(
        se3.compose,
        lambda _: (_pose((1.7e308, 0, 0)), _pose((1.7e308, 0, 0))),
        ValueError,
        ("T1, T2", "not finite"),
    ),
    "se3-reflection": Case(
        se3.transform_points,
        lambda _: (_pose(R=np.diag([1.0, 1.0, -1.0])), np.zeros(3)),
        ValueError,
        ("T is not a rotation", "det = -1"),
    ),
    "se3-nan-in-batch-item": Case(
        se3.minus,
        lambda _: (np.stack([np.eye(4), _pose((np.nan, 0, 0))]), np.eye(4)),
        ValueError,
        ("T1 must be finite", "item 1"),
    ),
    "se3-huge-quaternion-rule": Case(
        se3.from_quaternion,
        lambda _: (np.full(4, 1e300),),
        None,
        rule=_huge_quaternion_normalised,
    ),
    "se3-strided-readonly-rule": Case(
        se3.minus,
        lambda _: (_strided(se3.exp(RNG.normal(size=(5, 6)))), _readonly_fortran(np.eye(4))),
        None,
        rule=_same_as_contiguous(se3.minus),
    ),
    # --- Tracker construction -----------------------------------------------------------
    "tracker-model-1e300": Case(
        Tracker,
        lambda _: (MODEL * 1e300, np.eye(4), KD),
        ValueError,
        ("model_points", "within"),
    ),
    "tracker-pose-nan": Case(
        Tracker,
        lambda _: (MODEL, _pose((np.nan, 0, 0)), KD),
        ValueError,
        ("world_T_part", "finite"),
    ),
    "tracker-covariance-nan": Case(
        Tracker,
        lambda _: (MODEL, np.eye(4), KD, np.full((6, 6), np.nan)),
        ValueError,
        ("covariance", "finite"),
    ),
    "tracker-covariance-semidefinite": Case(
        Tracker,
        lambda _: (MODEL, np.eye(4), KD, np.diag([1e-4] * 5 + [0.0])),
        ValueError,
        ("covariance", "positive definite"),
    ),
    "tracker-covariance-shape": Case(
        Tracker,
        lambda _: (MODEL, np.eye(4), KD, np.eye(3)),
        ValueError,
        ("covariance", "(6, 6)"),
    ),
    "tracker-covariance-1e300": Case(
        Tracker,
        lambda _: (MODEL, np.eye(4), KD, np.eye(6) * 1e300),
        ValueError,
        ("covariance", "<= 1e6"),
    ),
    "reset-covariance-1e300": Case(
        lambda c: _trk().reset(np.eye(4), c),
        lambda _: (np.eye(6) * 1e300,),
        ValueError,
        ("covariance", "<= 1e6"),
    ),
    "config-process-noise-1e300": Case(
        lambda c: Tracker(MODEL, np.eye(4), c),
        lambda _: (TrackerConfig(search="kdtree", process_noise=np.eye(6) * 1e300),),
        ValueError,
        ("process_noise", "<= 1e6"),
    ),
    "config-sigma-1e300": Case(
        TrackerConfig,
        lambda _: (),
        ValueError,
        ("process_sigma_translation", "<= 1000"),
        kw={"process_sigma_translation": 1e300},
    ),
    "config-iterations-huge": Case(
        TrackerConfig,
        lambda _: (),
        ValueError,
        ("iterations", "[1, 1000]"),
        kw={"iterations": 2**64},
    ),
    "config-gate-huge-grid": Case(
        lambda c: Tracker(MODEL, np.eye(4), c),
        lambda _: (TrackerConfig(gate=1e20),),
        ValueError,
        ("gate: 1e20", "smaller gate"),
    ),
    "config-alpha-1e300": Case(
        lambda c: Tracker(MODEL, np.eye(4), c),
        lambda _: (TrackerConfig(alpha=1e300),),
        ValueError,
        ("alpha", "overflows"),
    ),
    "tracker-config-not-a-config": Case(
        Tracker,
        lambda _: (MODEL, np.eye(4), {"gate": 0.02}),
        TypeError,
        ("config", "TrackerConfig", "dict"),
    ),
    "tracker-model-normals-wrong-count": Case(
        lambda n: Tracker(MODEL, np.eye(4), KD, model_normals=n),
        lambda _: (np.tile([0.0, 0.0, 1.0], (len(MODEL) - 1, 1)),),
        ValueError,
        ("model_normals", "one normal per model point"),
    ),
    "tracker-model-normals-zero": Case(
        lambda n: Tracker(MODEL, np.eye(4), KD, model_normals=n),
        lambda _: (np.zeros((len(MODEL), 3)),),
        ValueError,
        ("model_normals", "no direction"),
    ),
    "tracker-model-normals-nan": Case(
        lambda n: Tracker(MODEL, np.eye(4), KD, model_normals=n),
        lambda _: (np.full((len(MODEL), 3), np.nan),),
        ValueError,
        ("model_normals",),
    ),
    "tracker-model-normals-bool": Case(
        lambda n: Tracker(MODEL, np.eye(4), KD, model_normals=n),
        lambda _: (np.ones((len(MODEL), 3), dtype=bool),),
        TypeError,
        ("model_normals", "real numbers"),
    ),
    "tracker-one-point-model-rule": Case(
        lambda m, s: Tracker(m, np.eye(4), KD).update(s),
        lambda _: (np.zeros((1, 3)), np.full((1, 3), 0.001)),
        None,
        rule=_finite_estimate,
    ),
    "tracker-duplicated-points-rule": Case(
        lambda m, s: Tracker(m, np.eye(4), TrackerConfig()).update(s),
        lambda _: (np.repeat(MODEL[:10], 20, axis=0), np.repeat(MODEL[:10], 3, axis=0)),
        None,
        rule=_finite_estimate,
    ),
    # --- TrackerConfig ------------------------------------------------------------------
    "config-negative-noise": Case(
        lambda c: Tracker(MODEL, np.eye(4), c),
        lambda _: (TrackerConfig(sensor_sigma=-0.001),),
        ValueError,
        ("sensor_sigma", "> 0"),
    ),
    "config-zero-process-noise": Case(
        TrackerConfig,
        lambda _: (),
        ValueError,
        ("process_sigma_rotation", "> 0"),
        kw={"process_sigma_rotation": 0.0},
    ),
    "config-asymmetric-process-noise": Case(
        lambda q: Tracker(MODEL, np.eye(4), TrackerConfig(process_noise=q)),
        lambda _: (np.eye(6) * 1e-4 + np.triu(np.full((6, 6), 1e-5), 1),),
        ValueError,
        ("process_noise", "symmetric"),
    ),
    "config-process-noise-str": Case(
        TrackerConfig,
        lambda _: (),
        TypeError,
        ("process_noise", "str"),
        kw={"process_noise": "diag"},
    ),
    "config-gate-str": Case(
        lambda c: Tracker(MODEL, np.eye(4), c),
        lambda _: (TrackerConfig(gate="2cm"),),  # type: ignore[arg-type]
        TypeError,
        ("gate", "number"),
    ),
    "config-iterations-zero": Case(
        TrackerConfig, lambda _: (), ValueError, ("iterations", "[1, 1000]"), kw={"iterations": 0}
    ),
    "config-search-int": Case(
        lambda c: Tracker(MODEL, np.eye(4), c),
        lambda _: (TrackerConfig(search=3),),  # type: ignore[arg-type]
        TypeError,
        ("search", "str"),
    ),
    # --- Tracker.from_segment -----------------------------------------------------------
    "segment-one-point": Case(
        Tracker.from_segment, lambda _: (MODEL[:1], KD), ValueError, ("points", "at least 3")
    ),
    "segment-support-far-below": Case(
        Tracker.from_segment,
        lambda _: (MODEL, KD),
        ValueError,
        ("support", "below"),
        kw={"support_height": -1e6},
    ),
    "segment-support-str": Case(
        Tracker.from_segment,
        lambda _: (MODEL, KD),
        TypeError,
        ("support_height", "str"),
        kw={"support_height": "table"},
    ),
    "segment-complete-str": Case(
        Tracker.from_segment,
        lambda _: (MODEL, KD),
        TypeError,
        ("complete", "bool"),
        kw={"complete": "no"},
    ),
    "segment-up-nan": Case(
        Tracker.from_segment,
        lambda _: (MODEL, KD),
        ValueError,
        ("up", "finite"),
        kw={"up": (np.nan, 0.0, 1.0)},
    ),
    "segment-all-duplicates": Case(
        Tracker.from_segment,
        lambda _: (np.zeros((10, 3)), KD),
        ValueError,
        ("points", "degenerate", "all 10 points are in one place"),
    ),
    "segment-collinear": Case(
        Tracker.from_segment,
        lambda _: (np.outer(np.linspace(0, 0.1, 30), [1.0, 2.0, 0.5]) + 0.3, KD),
        ValueError,
        ("points", "degenerate", "lie on a line"),
    ),
    "segment-two-distinct-points": Case(
        Tracker.from_segment,
        lambda _: (np.repeat([[0.0, 0.0, 0.0], [0.02, 0.01, 0.0]], 5, axis=0), KD),
        ValueError,
        ("points", "lie on a line"),
    ),
    "segment-readonly-fortran-rule": Case(
        lambda p: Tracker.from_segment(p, KD).model_points,
        lambda _: (_readonly_fortran(MODEL),),
        None,
        rule=_same_as_contiguous(lambda p: Tracker.from_segment(p, KD).model_points),
    ),
    # --- update / predict / reset -------------------------------------------------------
    "update-huge-coordinates": Case(
        lambda s: _trk().update(s),
        lambda _: (MODEL + 1e7,),
        ValueError,
        ("scene_points", "within"),
    ),
    "update-increment-far-away": Case(
        lambda u: _trk().update(MODEL, increment=u),
        lambda _: (_pose((1e300, 0, 0)),),
        ValueError,
        ("increment", "translation"),
    ),
    "predict-increment-shape": Case(
        lambda u: _trk().predict(u),
        lambda _: (np.eye(4)[:3],),
        ValueError,
        ("increment", "(4, 4)"),
    ),
    "reset-covariance-indefinite": Case(
        lambda c: _trk().reset(np.eye(4), c),
        lambda _: (np.diag([1.0, -1.0, 1, 1, 1, 1]),),
        ValueError,
        ("covariance", "positive definite"),
    ),
    "update-strided-readonly-rule": Case(
        lambda s: _trk().update(s).world_T_part,
        lambda _: (_strided(MODEL + 0.001),),
        None,
        rule=_same_as_contiguous(lambda s: _trk().update(s).world_T_part),
    ),
    # --- MultiTracker -------------------------------------------------------------------
    "multi-trackers-not-a-sequence": Case(
        MultiTracker, lambda _: (_trk(),), TypeError, ("trackers", "sequence")
    ),
    "multi-segments-none": Case(
        lambda s: MultiTracker([_trk()]).update(s),
        lambda _: (None,),
        TypeError,
        ("segments", "NoneType"),
    ),
    "multi-increments-not-a-sequence": Case(
        lambda s: MultiTracker([_trk()]).update(s, increments=np.eye(4)),  # type: ignore[arg-type]
        lambda _: ([MODEL],),
        TypeError,
        ("increments", "sequence", "ndarray"),
    ),
    "multi-segments-strided-rule": Case(
        lambda a, b: MultiTracker([_trk()]).update([a, b]).estimates[0].world_T_part,
        lambda _: (_strided(MODEL[:70]), _readonly_fortran(MODEL[70:])),
        None,
        rule=_same_as_contiguous(
            lambda a, b: MultiTracker([_trk()]).update([a, b]).estimates[0].world_T_part
        ),
    ),
    # --- nearest-neighbour search -------------------------------------------------------
    "nn-cell-bool": Case(
        ModelIndex,
        lambda _: (MODEL,),
        TypeError,
        ("cell", "bool"),
        kw={"kind": "grid", "cell": True},
    ),
    "nn-query-1e300": Case(
        lambda q: ModelIndex(MODEL).query(q),
        lambda _: (np.full((2, 3), 1e300),),
        ValueError,
        ("queries", "within"),
    ),
    "nn-one-point-model-rule": Case(
        lambda q: ModelIndex(np.array([[0.01, 0.02, 0.03]]), kind="grid").query(q),
        lambda _: (RNG.uniform(-1, 1, (20, 3)),),
        None,
        rule=_one_point_index,
    ),
    "nn-duplicates-lowest-index-rule": Case(
        lambda q: ModelIndex(np.zeros((5, 3)), kind="grid", cell=0.01).query(q),
        lambda _: (_readonly_fortran(np.array([[0.001, 0.0, 0.0], [0.0, 0.0, 0.0]])),),
        None,
        rule=_lowest_index_on_ties,
    ),
    # --- perception ---------------------------------------------------------------------
    "segment-not-a-frame": Case(perception.segment, lambda _: (None,), TypeError, ("frame",)),
    "segment-nan-depth": Case(perception.segment, _nan_frame, ValueError, ("frame.depth", "NaN")),
    "segment-config-dict": Case(
        lambda f: perception.segment(f, config={}),
        lambda _: (RGBDFrame(np.zeros((12, 16, 3), np.uint8), np.zeros((12, 16)), K, np.eye(4)),),
        TypeError,
        ("config", "SegmentationConfig"),
    ),
    "segment-empty-frame-rule": Case(
        perception.segment,
        lambda _: (RGBDFrame(np.zeros((12, 16, 3), np.uint8), np.zeros((12, 16)), K, np.eye(4)),),
        None,
        rule=_no_parts,
    ),
    "plane-two-points": Case(
        perception.fit_plane, lambda _: (np.zeros((2, 3)),), ValueError, ("points", "at least 3")
    ),
    "plane-duplicated-points": Case(
        perception.fit_plane,
        lambda _: (np.ones((40, 3)),),
        ValueError,
        ("points", "degenerate"),
    ),
    "voxels-huge-coordinates": Case(
        perception.voxel_groups,
        lambda _: (MODEL * 1e300, 0.003),
        ValueError,
        ("points", "within"),
    ),
    "voxels-zero-size": Case(
        perception.voxel_groups, lambda _: (MODEL, 0.0), ValueError, ("voxel_size", "> 0")
    ),
    "outliers-nan": Case(
        perception.statistical_inliers,
        lambda _: (np.r_[MODEL, [[np.nan, 0.0, 0.0]]],),
        ValueError,
        ("points", "NaN"),
    ),
    "robot-mask-str-state": Case(
        perception.robot_points_mask, lambda _: (MODEL, "panda"), TypeError, ("robot_state",)
    ),
    "regions-colours-mismatch": Case(
        perception.label_regions,
        lambda _: (MODEL, np.zeros((5, 3)), np.zeros(3)),
        ValueError,
        ("colors", "(150, 3)"),
    ),
    # --- files: PartNet objects and recordings ------------------------------------------
    "partnet-missing-folder": Case(
        load_object, lambda tmp: (tmp / "nowhere",), FileNotFoundError, ("folder", "nowhere")
    ),
    "partnet-missing-path": Case(
        find_objects, lambda tmp: (tmp / "nowhere",), FileNotFoundError, ("path", "nowhere")
    ),
    "partnet-corrupt-urdf": Case(
        load_object,
        lambda tmp: (_urdf_folder(tmp, "<robot><link name='a'>"),),
        ValueError,
        ("mobility.urdf", "not well-formed"),
    ),
    "partnet-joint-without-parent": Case(
        load_object,
        lambda tmp: (
            _urdf_folder(tmp, '<robot><joint name="j"><child link="b"/></joint></robot>'),
        ),
        ValueError,
        ("mobility.urdf", "'j'", "parent"),
    ),
    "partnet-bad-number": Case(
        load_object,
        lambda tmp: (
            _urdf_folder(tmp, f'<robot>{_GOOD_JOINT[:-8]}<axis xyz="1 0 x"/></joint></robot>'),
        ),
        ValueError,
        ("mobility.urdf", "bad value"),
    ),
    "recording-missing-folder": Case(
        Recording, lambda tmp: (tmp / "nowhere",), FileNotFoundError, ("folder", "nowhere")
    ),
    "recording-missing-manifest": Case(
        Recording,
        lambda tmp: (_recording(tmp, None),),
        FileNotFoundError,
        ("folder", "manifest.json"),
    ),
    "recording-corrupt-manifest": Case(
        Recording,
        lambda tmp: (_recording(tmp, '{"format": "artreg-rec'),),
        ValueError,
        ("manifest.json", "not valid JSON"),
    ),
    "recording-corrupt-frame-rule": Case(
        Recording,
        lambda tmp: (_recording(tmp, _MANIFEST, b"PK\x03\x04 truncated"),),
        None,
        rule=_skipped_and_reported,
    ),
}


def _arrays(x: Any) -> list[np.ndarray]:
    if isinstance(x, np.ndarray):
        return [x]
    if isinstance(x, list | tuple):
        return [a for item in x for a in _arrays(item)]
    return []


def test_the_catalogue_has_at_least_30_kinds() -> None:
    assert len(CASES) >= 30
    assert sum(c.rule is not None for c in CASES.values()) >= 8  # documented rules, tested


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input(name: str, tmp_path: Path) -> None:
    case = CASES[name]
    args = case.args(tmp_path)
    given = _arrays(list(args) + list(case.kw.values()))
    before = [(a.copy(), a.flags.writeable) for a in given]
    if case.error is not None:
        with pytest.raises(case.error) as info:
            case.call(*args, **case.kw)
        message = str(info.value)
        for word in case.words:
            assert word in message, (word, message)
    else:
        assert case.rule is not None
        case.rule(case.call(*args, **case.kw), args)
    for a, (copy, writeable) in zip(given, before, strict=True):
        np.testing.assert_array_equal(a, copy)  # NaN equals NaN here
        assert a.flags.writeable == writeable
