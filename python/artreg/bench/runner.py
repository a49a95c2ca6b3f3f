"""The PartNet-Mobility protocols as independent, seeded trials on any executor.

A trial is one object at one sampled joint configuration; it renders its frames, runs every
method on the same inputs and returns one record per method. Trials share nothing, so they
run as a sweep (:mod:`artreg.sweep`, :func:`trial_tasks`) on a local process pool or a Dask
cluster and give the same records (timings aside) whatever ran them.

The camera's depth comes from a named sensor profile (``noise``,
:data:`artreg.sim.SENSOR_PROFILES`): ``"none"`` is the paper's exact depth, ``"kinect"`` the
Kinect-like model of :class:`artreg.sim.KinectNoise`, drawn from a generator seeded by the
trial.

Protocols (paper Sec. 4.5):

- ``static``: each movable joint at a seeded fraction in [0, 1] of its range; one frame;
  every method starts from the link poses at fraction 0 and spends its whole budget on it.
- ``sequence``: the joints move linearly from 0 to those fractions over ``SEQUENCE_FRAMES``
  frames at 5 Hz; every method tracks frame to frame with ``budget // SEQUENCE_FRAMES``
  rounds a frame, so a trial costs the same budget in both protocols. ``artreg`` tracks with
  the ``sequence_measurement`` rows (:class:`artreg.TrackerConfig`'s ``measurement``; ``None``:
  its default).
"""

from __future__ import annotations

import contextlib
import functools
import tempfile
import time
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from artreg.sweep import Task

__all__ = [
    "SEQUENCE_FRAMES",
    "SEQUENCE_RATE_HZ",
    "RenderedTrial",
    "TrialSpec",
    "object_folder",
    "plan_trials",
    "render_trial",
    "run_trial",
    "trial_tasks",
]

SEQUENCE_FRAMES = 10
SEQUENCE_RATE_HZ = 5.0
# A trial counts as converged when every link's ADI is within this fraction of the object's
# size (3 cm on a 1.5 m object): a tolerance for "found the pose", not a quality figure.
CONVERGED_FRACTION = 0.02

Protocol = Literal["static", "sequence"]
SegmentsMode = Literal["mask", "none"]


@dataclass(frozen=True)
class TrialSpec:
    """Everything a trial needs; plain data, so it pickles to any worker.

    ``source`` is an object folder, or ``generated:<category>:<seed>`` for an object the
    worker writes itself (so a remote worker needs no shared file system for those).
    """

    source: str
    pose_index: int
    fractions: tuple[float, ...]
    methods: tuple[str, ...]
    protocol: Protocol = "static"
    segments: SegmentsMode = "mask"
    seed: int = 0
    scale: float = 1.0
    n_model_points: int = 10000
    max_scene_points: int = 2000
    budget: int = 50
    noise: str = "none"
    sequence_measurement: str | None = None


@contextlib.contextmanager
def object_folder(source: str) -> Iterator[Path]:
    """The folder of a trial's object, for as long as the ``with`` block runs.

    A ``generated:<category>:<seed>`` object is written into a fresh temporary folder that
    is removed on leaving the block (generation takes milliseconds; a folder kept per
    worker process was left behind by every pool worker that exited, hundreds per day).
    """
    if not source.startswith("generated:"):
        yield Path(source)
        return
    from artreg.bench.generated import generate_object

    _, category, seed = source.split(":")
    with tempfile.TemporaryDirectory(prefix="artreg-bench-gen-") as root:
        yield generate_object(category, root, int(seed))


@functools.lru_cache(maxsize=4)
def _clouds(source: str, scale: float, n_points: int, seed: int) -> list[Any]:
    """The model clouds of an object (cached per worker: every pose of an object reuses them)."""
    from artreg.bench.partnet import load_object, model_clouds

    with object_folder(source) as folder:
        return model_clouds(load_object(folder, scale=scale), n_points=n_points, seed=seed)


def _name_seed(name: str) -> int:
    # A stable per-object seed: Python's hash() of a str changes between processes.
    return zlib.crc32(name.encode())


def plan_trials(
    sources: Sequence[str],
    methods: Sequence[str],
    poses: int = 10,
    protocol: Protocol = "static",
    segments: SegmentsMode = "mask",
    seed: int = 0,
    **kwargs: Any,
) -> list[TrialSpec]:
    """The trials of a run: ``poses`` seeded joint configurations per object.

    Each movable joint draws its own fraction in [0, 1), from a generator seeded by
    ``seed`` and the object's name, so an object's configurations do not depend on which
    other objects are in the run. ``kwargs`` go to :class:`TrialSpec`.
    """
    if protocol not in ("static", "sequence"):
        raise ValueError(f"protocol must be 'static' or 'sequence', got {protocol!r}")
    if segments not in ("mask", "none"):
        raise ValueError(f"segments must be 'mask' or 'none', got {segments!r}")
    if not isinstance(poses, int) or poses < 1:
        raise ValueError(f"poses must be a positive int, got {poses!r}")
    from artreg.bench.methods import METHODS, check_sequence_measurement
    from artreg.bench.partnet import load_object
    from artreg.sim.sensor import sensor_profile

    sensor_profile(kwargs.get("noise", "none"))  # ValueError naming `noise`
    check_sequence_measurement(kwargs.get("sequence_measurement"))
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        raise ValueError(f"methods must be a non-empty subset of {METHODS}, got {list(methods)}")
    specs = []
    for source in sources:
        with object_folder(source) as folder:
            obj = load_object(folder, scale=kwargs.get("scale", 1.0))
        rng = np.random.default_rng([seed, _name_seed(obj.name)])
        fr = rng.random((poses, len(obj.movable_joints)))
        for k in range(poses):
            specs.append(
                TrialSpec(
                    source,
                    k,
                    tuple(float(u) for u in fr[k]),
                    tuple(methods),
                    protocol,
                    segments,
                    seed,
                    **kwargs,
                )
            )
    # Pose-major order: a run stopped early has covered every object with fewer poses.
    return sorted(specs, key=lambda s: s.pose_index)


def _frames(
    spec: TrialSpec, scene: Any, models: list[Any], rng: np.random.Generator
) -> tuple[list[Any], list[list[np.ndarray]]]:
    """The frames given to the methods and the true link poses at each frame."""
    target = np.asarray(spec.fractions)
    steps = (
        [1.0]
        if spec.protocol == "static"
        else list(np.arange(1, SEQUENCE_FRAMES + 1) / SEQUENCE_FRAMES)
    )
    frames, truth = [], []
    for a in steps:
        scene.set_joint_fractions(list(a * target))
        cap = scene.capture(spec.max_scene_points, rng)
        frames.append(cap.cloud if spec.segments == "none" else cap.segments)
        truth.append(cap.world_T_links)
    return frames, truth


@dataclass
class RenderedTrial:
    """A trial's inputs (the same for every method) and its ground truth."""

    obj: Any
    models: list[Any]
    init: list[np.ndarray]
    frames: list[Any]
    truth: list[list[np.ndarray]]
    joint_values: list[float]
    extent: float


def render_trial(spec: TrialSpec) -> RenderedTrial:
    """Render a trial's frames and read its ground truth (no method is run)."""
    from artreg.bench.methods import ModelInput
    from artreg.bench.partnet import load_object
    from artreg.bench.scene import ObjectScene
    from artreg.sim.sensor import sensor_profile

    clouds = _clouds(spec.source, spec.scale, spec.n_model_points, spec.seed)
    models = [ModelInput(c.points, c.normals) for c in clouds]
    extent = max(float(np.linalg.norm(np.ptp(c.points, axis=0))) for c in clouds)
    with object_folder(spec.source) as folder:  # the simulator reads the URDF and meshes
        obj = load_object(folder, scale=spec.scale)
        trial_seed = [spec.seed, _name_seed(obj.name), spec.pose_index]
        scene = ObjectScene(obj, seed=int(np.random.SeedSequence(trial_seed).generate_state(1)[0]))
        try:
            # leaves the joints at 0; the sensor's draws have their own stream of the trial's
            scene.aim(
                [c.points for c in clouds],
                noise=sensor_profile(spec.noise),
                rng=np.random.default_rng([*trial_seed, 1]),
            )
            init = scene.link_poses()
            frames, truth = _frames(spec, scene, models, np.random.default_rng(trial_seed))
            values = scene.set_joint_fractions(list(spec.fractions))
        finally:
            scene.close()
    return RenderedTrial(obj, models, init, frames, truth, values, extent)


def run_trial(spec: TrialSpec) -> list[dict[str, Any]]:
    """Run one trial; return one record per method (see :mod:`artreg.bench.report`)."""
    from artreg.bench.methods import make_method
    from artreg.bench.metrics import adi

    r = render_trial(spec)
    obj, models, init, frames, truth, values, extent = (
        r.obj, r.models, r.init, r.frames, r.truth, r.joint_values, r.extent
    )  # fmt: skip
    rounds = spec.budget if spec.protocol == "static" else max(1, spec.budget // SEQUENCE_FRAMES)
    records = []
    for name in spec.methods:
        method = make_method(
            name, budget=rounds, seed=spec.seed, sequence_measurement=spec.sequence_measurement
        )
        t0 = time.perf_counter()
        est = method.track(models, init, frames)
        elapsed = time.perf_counter() - t0
        per_frame = [
            [adi(m.points, g, e) for m, g, e in zip(models, gts, ests, strict=True)]
            for gts, ests in zip(truth, est, strict=True)
        ]
        final = per_frame[-1]
        records.append(
            {
                "object": obj.name,
                "category": obj.category,
                "paper_category": obj.paper_category,
                "source": spec.source,
                "pose_index": spec.pose_index,
                "joint_fractions": list(spec.fractions),
                "joint_values": values,
                "joint_types": [j.type for j in obj.movable_joints],
                "links": [link.name for link in obj.mesh_links],
                "moving": [obj.moves(link.name) for link in obj.mesh_links],
                "noise": spec.noise,
                "method": name,
                "protocol": spec.protocol,
                "segments": spec.segments,
                "adi_m": final,
                "adi_mean_m": float(np.mean(final)),
                "adi_per_frame_m": per_frame if spec.protocol == "sequence" else None,
                "scene_points": [len(f) for f in frames[-1]]
                if spec.segments == "mask"
                else [len(frames[-1])],
                "extent_m": extent,
                "time_s": elapsed,
                "time_per_frame_s": elapsed / len(frames),
                "converged": bool(max(final) <= CONVERGED_FRACTION * extent),
                "est_world_T_links": [T.tolist() for T in est[-1]],
                "gt_world_T_links": [np.asarray(T).tolist() for T in truth[-1]],
                "init_world_T_links": [np.asarray(T).tolist() for T in init],
                "spec": asdict(spec),
            }
        )
    return records


def trial_tasks(specs: Sequence[TrialSpec]) -> list[Task]:
    """The sweep tasks of `specs` (:func:`run_trial` each), in their order."""
    return [Task(f"{s.source} pose {s.pose_index}", (s,)) for s in specs]
