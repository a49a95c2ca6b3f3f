"""The compared methods behind one interface, each under the same per-frame budget.

Every method gets the same inputs: per-link model clouds (link frame, with mesh normals),
the initial ``world_T_part`` of each link, and per frame either one segment per link or
the whole object cloud (then each link registers against all of it). None is told a
joint's axis or type.

The same effort for every method (issue 29):

- **Rounds.** ``budget`` = 50 *rounds* per link per frame, a round being one pass of
  correspondence search over the frame's points followed by one estimate update.
- **Starts.** In the static protocol (one frame, per-link segments) every method spends its
  rounds the way artreg's static fit does (:class:`~artreg.RegistrationConfig` ``starts``,
  ``screen_rounds``): the link's start pose and the poses shifted by +-0.25 and +-0.5 of the
  link's length along its model's first principal axis each run the first 3 rounds of the
  method's own schedule; the one with the best fit score (artreg's: the fraction of segment
  points on the model's surface, then their mean distance, from the segment and the model
  alone, no ground truth) runs the other 35. With a whole cloud or several frames no
  method multi-starts (neither does artreg).
- **Compute.** The rule is equal rounds and equal starts, not equal time; every run records
  each method's time per frame side by side. A round costs what the method's update costs:
  ICP's is one kd-tree query of the segment (the cheapest), artreg's an unscented update of
  13 sigma points, FilterReg's a permutohedral-lattice filter, the particle filter's one
  query per particle and scene point. ICP and FilterReg also stop early once converged.

================  ==========================================================================
``artreg``        :func:`artreg.register`: ``budget`` filter updates on the frame (its
                  default :class:`~artreg.RegistrationConfig`), see :class:`ArtRegMethod`.
``icp-p2p``       Open3D point-to-point ICP, scene onto model, coarse-to-fine correspondence
                  distances (``icp_schedule``), ``budget`` iterations in all.
``icp-p2l``       The same with point-to-plane (model normals from the meshes).
``filterreg``     probreg FilterReg, scene onto model (3000 model points), point-to-point,
                  sigma^2 from (0.02 extent)^2 learned from the data, w = 0.05 outliers,
                  ``maxiter`` = the rounds (each stretch of them restarts sigma^2).
``pf``            Particle filter on SE(3): 200 particles and 300 scene points a round (what
                  it was tuned with), ``budget`` rounds of perturb-weigh-resample with noise
                  annealed from 2 % of the extent and 0.1 rad to 0.2 % and 0.01 rad,
                  truncated Gaussian likelihood of nearest-model-point distances (model
                  kd-tree). About 25x artreg's time per frame.
================  ==========================================================================

Distances in the settings are fractions of the object's size ``extent`` (the largest
model-cloud bounding-box diagonal), so the same settings serve a 10 cm and a 2 m object.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from artreg.registration import RegistrationConfig

__all__ = [
    "METHODS",
    "NOT_RUN",
    "SEQUENCE_MEASUREMENTS",
    "ArtRegMethod",
    "FilterRegMethod",
    "IcpMethod",
    "Method",
    "ModelInput",
    "ParticleFilterMethod",
    "check_sequence_measurement",
    "make_method",
]

# Methods the paper compares with that cannot run here, with the reason (a report row).
NOT_RUN: dict[str, str] = {
    "ancsh": "needs category-level weights trained on labelled PartNet-Mobility data "
    "(Li et al. 2020); the trained weights cannot be fetched here and training is out of scope",
}

Frame = Sequence[np.ndarray] | np.ndarray


@dataclass(frozen=True)
class ModelInput:
    """One link's model: points and unit normals in the link frame, (N, 3) each."""

    points: np.ndarray
    normals: np.ndarray


class Method(Protocol):
    """A tracker of several rigid links from point clouds."""

    name: str

    def track(
        self,
        models: Sequence[ModelInput],
        init_poses: Sequence[np.ndarray],
        frames: Iterable[Frame],
    ) -> list[list[np.ndarray]]:
        """Track every link through ``frames``; return per frame the list of ``world_T_part``.

        A frame is a list with one (M_i, 3) segment per link, or one (M, 3) whole cloud.
        """
        ...


def _check_inputs(
    models: Sequence[ModelInput], init_poses: Sequence[np.ndarray]
) -> list[np.ndarray]:
    if len(models) == 0:
        raise ValueError("models must hold at least one link model")
    if len(init_poses) != len(models):
        raise ValueError(
            f"init_poses must have one pose per model ({len(models)}), got {len(init_poses)}"
        )
    poses = []
    for k, T in enumerate(init_poses):
        T = np.asarray(T, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f"init_poses[{k}] must have shape (4, 4), got {T.shape}")
        poses.append(T.copy())
    return poses


def _segments(frame: Frame, n_links: int) -> list[np.ndarray]:
    """The points each link registers against: its segment, or the whole cloud for all."""
    if isinstance(frame, np.ndarray):
        if frame.ndim != 2 or frame.shape[1] != 3:
            raise ValueError(f"frames: a whole cloud must have shape (M, 3), got {frame.shape}")
        return [frame] * n_links
    if len(frame) != n_links:
        raise ValueError(
            f"frames: a frame must hold one segment per link ({n_links}), got {len(frame)}"
        )
    return [np.asarray(s, dtype=np.float64).reshape(-1, 3) for s in frame]


def _extent(models: Sequence[ModelInput]) -> float:
    return max(float(np.linalg.norm(np.ptp(m.points, axis=0))) for m in models)


def _inverse(T: np.ndarray) -> np.ndarray:
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


def _symmetric(P: np.ndarray) -> np.ndarray:
    return 0.5 * (P + P.T)


class _PerLink:
    """Shared loop: each link is registered independently, frame after frame.

    A method's ``budget`` rounds of one frame are a schedule (its coarse-to-fine stages,
    annealing, ...) of which :meth:`_register` runs a stretch. With one frame and per-link
    segments (the static protocol) every link gets artreg's multi-start
    (:class:`~artreg.RegistrationConfig` ``starts`` / ``screen_rounds``, the same rule to
    spend the same rounds): the link's start and the starts shifted along its model's first
    principal axis each run the schedule's first ``screen_rounds`` rounds, the one with the
    best fit score (artreg's, computed from the segment and the model alone) runs the rest.
    """

    name = "per-link"
    min_points = 10  # fewer scene points than this: keep the previous estimate
    budget = 50
    multistart = True  # False: the single start (the setting before issue 29)

    def _register(
        self, k: int, scene: np.ndarray, world_T_part: np.ndarray, rounds: range, total: int
    ) -> np.ndarray:
        """Run rounds ``rounds`` of the ``total``-round schedule of link ``k`` on ``scene``."""
        raise NotImplementedError

    def _prepare(self, models: Sequence[ModelInput]) -> None:
        self.models = list(models)
        self.extent = _extent(models)

    def _fit(self, k: int, scene: np.ndarray, world_T_part: np.ndarray, starts: bool) -> np.ndarray:
        """The budget of one frame on link ``k``: multi-start screening first if ``starts``."""
        cfg = _MULTISTART
        n_starts = 1 + len(cfg.starts)
        if not (starts and self.multistart and 2 * n_starts * cfg.screen_rounds <= self.budget):
            return self._register(k, scene, world_T_part, range(self.budget), self.budget)
        from artreg import _core
        from artreg.registration import _fit_score, _starts

        total = self.budget - (n_starts - 1) * cfg.screen_rounds
        model = self.models[k]
        index = _core.ModelIndex(model.points, "kdtree")
        best: tuple[tuple[float, float], np.ndarray] | None = None
        for start in _starts(model.points, world_T_part, cfg.starts):
            pose = self._register(k, scene, start, range(cfg.screen_rounds), total)
            score = _fit_score(index, model.normals, scene, pose, self.extent, cfg)
            if best is None or score > best[0]:
                best = (score, pose)
        assert best is not None
        return self._register(k, scene, best[1], range(cfg.screen_rounds, total), total)

    def track(
        self,
        models: Sequence[ModelInput],
        init_poses: Sequence[np.ndarray],
        frames: Iterable[Frame],
    ) -> list[list[np.ndarray]]:
        """See :meth:`Method.track`."""
        poses = _check_inputs(models, init_poses)
        self._prepare(models)
        frames = list(frames)
        # artreg's static fit multi-starts on per-link segments of a single frame only
        starts = len(frames) == 1 and not isinstance(frames[0], np.ndarray)
        out = []
        for frame in frames:
            for k, scene in enumerate(_segments(frame, len(models))):
                if len(scene) >= self.min_points:
                    poses[k] = self._fit(k, scene, poses[k], starts)
            out.append([T.copy() for T in poses])
        return out


# The multi-start every method gets: artreg's own (starts, screening rounds, fit score).
_MULTISTART = RegistrationConfig()


def _stretch(total: int, stages: int, rounds: range) -> list[int]:
    """Rounds of each of ``stages`` equal stages of a ``total``-round schedule that fall in
    ``rounds``."""
    edges = np.linspace(0, total, stages + 1).round().astype(int)
    return [
        max(0, min(b, rounds.stop) - max(a, rounds.start)) for a, b in itertools.pairwise(edges)
    ]


@dataclass
class IcpMethod(_PerLink):
    """Open3D ICP of each link's segment onto its model (point-to-point or point-to-plane).

    The scene is the source and the model the target: every observed point finds a model
    point, which is right for partial views (the model's hidden side has no scene partner).
    ``icp_schedule`` splits the budget over decreasing correspondence distances (fractions
    of the object's extent) for capture range first and precision last.
    """

    plane: bool = False
    budget: int = 50
    icp_schedule: tuple[float, ...] = (0.2, 0.1, 0.05, 0.02, 0.01)

    def __post_init__(self) -> None:
        self.name = "icp-p2l" if self.plane else "icp-p2p"

    def _prepare(self, models: Sequence[ModelInput]) -> None:
        import open3d as o3d

        super()._prepare(models)
        self._targets = []
        for m in models:
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(m.points))
            pc.normals = o3d.utility.Vector3dVector(m.normals)
            self._targets.append(pc)

    def _register(
        self, k: int, scene: np.ndarray, world_T_part: np.ndarray, rounds: range, total: int
    ) -> np.ndarray:
        import open3d as o3d

        reg = o3d.pipelines.registration
        est = (
            reg.TransformationEstimationPointToPlane()
            if self.plane
            else reg.TransformationEstimationPointToPoint()
        )
        source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scene))
        part_T_world = _inverse(world_T_part)
        per_stage = _stretch(total, len(self.icp_schedule), rounds)
        for frac, iters in zip(self.icp_schedule, per_stage, strict=True):
            if iters == 0:
                continue
            criteria = reg.ICPConvergenceCriteria(
                relative_fitness=1e-7, relative_rmse=1e-7, max_iteration=int(iters)
            )
            res = reg.registration_icp(
                source, self._targets[k], frac * self.extent, part_T_world, est, criteria
            )
            if len(res.correspondence_set) >= 3:  # no match at this distance: keep the pose
                part_T_world = np.asarray(res.transformation)
        return _inverse(part_T_world)


@dataclass
class FilterRegMethod(_PerLink):
    """probreg FilterReg of each link's segment onto its model.

    The model is moved to the current estimate first, so FilterReg solves only the
    increment. The scene is the source (as for ICP): with the model as the source, its
    hidden side dragged static links by ~10 cm off their true pose in tuning. The GMM width
    starts at ``sigma0`` (fraction of the extent) and is learned from the data; ``w`` is
    the uniform outlier weight. Tuned on the generated objects over sigma0 in
    {auto, 0.01, 0.02, 0.03, 0.05}, w in {0, 0.05, 0.2}, learned or fixed sigma^2.
    """

    budget: int = 50
    sigma0: float = 0.02
    w: float = 0.05
    tol: float = 1e-6
    max_model_points: int = 3000
    name: str = field(default="filterreg", init=False)

    def _prepare(self, models: Sequence[ModelInput]) -> None:
        super()._prepare(models)
        rng = np.random.default_rng(0)
        # The permutohedral lattice's cost grows with the model: a fixed seeded subset.
        self._model_pts = [
            m.points[rng.choice(len(m.points), self.max_model_points, replace=False)]
            if len(m.points) > self.max_model_points
            else m.points
            for m in models
        ]

    def _register(
        self, k: int, scene: np.ndarray, world_T_part: np.ndarray, rounds: range, total: int
    ) -> np.ndarray:
        from probreg import filterreg

        model_w = self._model_pts[k] @ world_T_part[:3, :3].T + world_T_part[:3, 3]
        res = filterreg.registration_filterreg(
            scene,
            model_w,
            sigma2=(self.sigma0 * self.extent) ** 2,
            update_sigma2=True,
            w=self.w,
            objective_type="pt2pt",
            maxiter=len(rounds),  # a stretch restarts sigma^2 from sigma0
            tol=self.tol,
            min_sigma2=(1e-3 * self.extent) ** 2,
        )
        tf = res.transformation
        scene_to_model = np.eye(4)
        scene_to_model[:3, :3] = np.asarray(tf.rot)
        scene_to_model[:3, 3] = np.asarray(tf.t)
        if not np.all(np.isfinite(scene_to_model)):
            return world_T_part
        return _inverse(scene_to_model) @ world_T_part


@dataclass
class ParticleFilterMethod(_PerLink):
    """A particle filter on SE(3) with kd-tree nearest-model-point likelihoods.

    Particles are ``world_T_part`` hypotheses perturbed on the right by a random rotation
    vector and translation (in the part frame). Each round scores every particle by a
    truncated Gaussian of the distances from ``n_scene`` scene points (moved into the
    particle's part frame) to their nearest model points, resamples systematically, and
    anneals the perturbation and the likelihood width geometrically from ``sigma0`` to
    ``sigma1`` (fractions of the extent; rotations in radians) over the rounds. The
    estimate is the weighted mean of the last round's particles.
    """

    budget: int = 50
    # The counts the schedules below were tuned with (issue 29: the filter runs at them, not
    # at the 100 x 150 it once ran at to cost less). ~35 s a frame on a two-link dishwasher
    # with 40000-point models, artreg ~1.3 s.
    n_particles: int = 200
    n_scene: int = 300
    # Tuned on the generated objects (3 poses each, mean / median ADI) with 200 particles x
    # 300 points: these 1.20 / 1.06 cm; (0.05, 0.002), (0.25, 0.01), (0.05, 0.004) 2.48 /
    # 1.54; wider or sharper schedules 1.86-2.10; 100 x 200 with the latter 2.72 / 1.84.
    sigma_t: tuple[float, float] = (0.02, 0.002)
    sigma_r: tuple[float, float] = (0.1, 0.01)
    sigma_obs: tuple[float, float] = (0.02, 0.004)
    seed: int = 0
    name: str = field(default="pf", init=False)

    def _prepare(self, models: Sequence[ModelInput]) -> None:
        super()._prepare(models)
        self._trees = [cKDTree(m.points) for m in models]
        self._rng = np.random.default_rng(self.seed)

    def _register(
        self, k: int, scene: np.ndarray, world_T_part: np.ndarray, rounds: range, total: int
    ) -> np.ndarray:
        rng, n, ext = self._rng, self.n_particles, self.extent
        pts = scene[rng.choice(len(scene), min(self.n_scene, len(scene)), replace=False)]
        R = np.broadcast_to(world_T_part[:3, :3], (n, 3, 3)).copy()
        t = np.broadcast_to(world_T_part[:3, 3], (n, 3)).copy()
        w = np.full(n, 1.0 / n)
        anneal = np.linspace(0.0, 1.0, max(total, 1))[rounds.start : rounds.stop]

        def geo(pair: tuple[float, float], a: float) -> float:
            return pair[0] * (pair[1] / pair[0]) ** a

        for a in anneal:
            st, sr, so = (
                geo(self.sigma_t, a) * ext,
                geo(self.sigma_r, a),
                geo(self.sigma_obs, a) * ext,
            )
            dR = Rotation.from_rotvec(rng.normal(0.0, sr, (n, 3))).as_matrix()
            dt = rng.normal(0.0, st, (n, 3))
            t = t + np.einsum("nij,nj->ni", R, dt)  # right perturbation: in the part frame
            R = R @ dR
            # scene point s in particle i's part frame: R_i^T (s - t_i)
            local = np.einsum("nji,nmj->nmi", R, pts[None, :, :] - t[:, None, :])
            d, _ = self._trees[k].query(local.reshape(-1, 3), k=1)
            d2 = np.minimum(d.reshape(n, -1) ** 2, (3.0 * so) ** 2)  # truncated: outliers
            logw = -d2.sum(axis=1) / (2.0 * so**2)
            w = np.exp(logw - logw.max())
            w /= w.sum()
            # systematic resampling
            idx = np.searchsorted(np.cumsum(w), (rng.random() + np.arange(n)) / n)
            idx = np.minimum(idx, n - 1)
            R, t = R[idx], t[idx]
        out = np.eye(4)
        out[:3, :3] = Rotation.from_matrix(R).mean().as_matrix()
        out[:3, 3] = t.mean(axis=0)
        return out


@dataclass
class ArtRegMethod:
    """ArtReg: one manifold UKF on SE(3) per link (:class:`artreg.Tracker`).

    One frame (the static protocol) is :func:`artreg.register`'s annealed fit with the
    ``registration`` settings (its ``rounds`` are the method's ``budget``, its ``extent`` the
    object's): with per-link segments each link is registered on its segment
    (:func:`artreg.register_segments`, the links side by side on the registration's
    ``threads``; a link with fewer than 3 points keeps its pose), with the whole cloud
    :func:`artreg.register_parts` shares the points among the links.

    A sequence of several frames is tracked the way a robot's loop uses the filter: one
    persistent filter per link and one filter step per frame, the ``budget`` spent as
    iterations of that step's measurement update (re-linearisations that do not count the
    frame twice), with the ``sequence`` settings (``sequence_relative`` holds
    :class:`artreg.TrackerConfig` lengths as fractions of the object's extent,
    ``sequence_absolute`` the other fields). Restarting the annealed fit on every frame
    instead would throw away what the filter knows about the motion.

    With ``model_normals`` the point-to-plane rows use the models' mesh normals (the ones
    ``icp-p2l`` gets) instead of the tracker's PCA normals of 12 model points, which blur at
    edges and thin features.
    """

    budget: int = 50
    registration: RegistrationConfig = field(default_factory=RegistrationConfig)
    sequence_relative: dict[str, float] = field(default_factory=dict)
    sequence_absolute: dict[str, Any] = field(default_factory=dict)
    model_normals: bool = True
    name: str = field(default="artreg", init=False)

    def sequence_config(self, extent: float) -> Any:
        """The :class:`artreg.TrackerConfig` of the sequence protocol on an object of size
        ``extent`` (m), ``budget`` iterations a frame."""
        from artreg import TrackerConfig

        # The poses of a sequence are far apart (a blade slides 9 cm a frame): the first
        # iteration takes point rows to reach them (TrackerConfig.point_first), and the budget
        # is spent in full (no convergence stop).
        kw: dict[str, Any] = {"point_first": True, "step_tolerance": 0.0}
        kw.update({k: v * extent for k, v in self.sequence_relative.items()})
        kw.update(self.sequence_absolute)
        kw["iterations"] = max(1, self.budget)
        return TrackerConfig(**kw)

    def track(
        self,
        models: Sequence[ModelInput],
        init_poses: Sequence[np.ndarray],
        frames: Iterable[Frame],
    ) -> list[list[np.ndarray]]:
        """See :meth:`Method.track`."""

        poses = _check_inputs(models, init_poses)
        extent = _extent(models)
        frames = list(frames)
        if len(frames) > 1:
            return self._track_sequence(models, poses, frames, extent)
        if len(frames) == 1:
            return [self._fit_static(models, poses, frames[0], extent)]
        return []

    def _normals(self, model: ModelInput) -> np.ndarray | None:
        return model.normals if self.model_normals else None

    def _fit_static(
        self, models: Sequence[ModelInput], poses: list[np.ndarray], frame: Frame, extent: float
    ) -> list[np.ndarray]:
        """One frame: the registration of every link (see the class doc)."""
        from artreg.registration import register_parts, register_segments

        config = dataclasses.replace(self.registration, rounds=self.budget, extent=extent)
        if isinstance(frame, np.ndarray):
            normals = [self._normals(m) for m in models]
            clouds = [m.points for m in models]
            results = register_parts(clouds, frame, poses, config, model_normals=normals)
            return [r.world_T_part for r in results]
        segments = _segments(frame, len(models))
        # a link with too few points to register keeps its pose
        seen = [k for k, seg in enumerate(segments) if len(seg) >= 3]
        out = [T.copy() for T in poses]
        if seen:
            results = register_segments(
                [models[k].points for k in seen],
                [segments[k] for k in seen],
                [poses[k] for k in seen],
                config,
                model_normals=[self._normals(models[k]) for k in seen],
            )
            for k, r in zip(seen, results, strict=True):
                out[k] = r.world_T_part
        return out

    def _track_sequence(
        self,
        models: Sequence[ModelInput],
        poses: list[np.ndarray],
        frames: list[Frame],
        extent: float,
    ) -> list[list[np.ndarray]]:
        """One persistent filter per link, one filter step per frame (see the class doc)."""
        from artreg import MultiTracker, Tracker

        cfg = self.sequence_config(extent)
        trackers = [
            Tracker(m.points, T, config=cfg, model_normals=self._normals(m))
            for m, T in zip(models, poses, strict=True)
        ]
        multi = MultiTracker(trackers)
        out = []
        for frame in frames:
            if isinstance(frame, np.ndarray):
                multi.update(frame)
            else:
                for trk, seg in zip(trackers, _segments(frame, len(models)), strict=True):
                    if len(seg) >= 3:
                        trk.update(seg)
                    else:  # too few points: time passes without a measurement
                        trk.predict()
            out.append([np.array(t.world_T_part) for t in trackers])
        return out


# Sequences (tracking frame to frame, one filter step a frame, the budget as iterations),
# chosen on the simulated tracking tables (`artreg bench tracking --seed 1 --trials 3`, mean
# XY error cm single / multiple / articulated, 5 iterations a frame): the tracker's defaults
# 0.12 / 0.06 / 0.17; these (the defaults on a 10 cm object, extent ~0.17 m, with twice the
# process noise) 0.10 / 0.06 / 0.14; the static fit (artreg.register) restarted on every frame
# 1.58 / 1.35 / 2.47. BENCHMARKS.md quotes other seeds.
ARTREG_SEQUENCE_RELATIVE: dict[str, float] = {
    "initial_sigma_translation": 0.03,
    "process_sigma_translation": 0.035,
    "gate": 0.12,
    # The search grid's cell, ~5 mm (the tracker's default, fastest) on the tables' ~17 cm
    # objects; a fixed 5 mm cell on a 2 m object needs a grid over the memory cap (the
    # tracker refuses it). The search is exact whatever the cell.
    "grid_cell": 0.03,
}
ARTREG_SEQUENCE_ABSOLUTE: dict[str, Any] = {
    "process_sigma_rotation": 0.06,
    "sensor_sigma": 0.001,
}

METHODS: tuple[str, ...] = ("artreg", "filterreg", "icp-p2p", "icp-p2l", "pf")

# The measurement rows artreg can track a sequence with (TrackerConfig.measurement; "surface"
# is the static fit's final stage and needs its patch settings).
SEQUENCE_MEASUREMENTS: tuple[str, ...] = ("quadric", "point", "plane")


def check_sequence_measurement(value: str | None) -> None:
    """Raise ValueError unless ``value`` is one of :data:`SEQUENCE_MEASUREMENTS` or ``None``."""
    if value is not None and value not in SEQUENCE_MEASUREMENTS:
        raise ValueError(
            f"sequence_measurement must be one of {SEQUENCE_MEASUREMENTS} or None (the "
            f"tracker's default), got {value!r}"
        )


def make_method(
    name: str, budget: int = 50, seed: int = 0, sequence_measurement: str | None = None
) -> Method:
    """Build a method by its benchmark name (see :data:`METHODS`).

    ``sequence_measurement`` (one of :data:`SEQUENCE_MEASUREMENTS`, ``None`` for
    :class:`artreg.TrackerConfig`'s default) sets artreg's measurement rows in the sequence
    protocol; the other methods ignore it.
    """
    check_sequence_measurement(sequence_measurement)
    if name == "artreg":
        absolute = dict(ARTREG_SEQUENCE_ABSOLUTE)
        if sequence_measurement is not None:
            absolute["measurement"] = sequence_measurement
        return ArtRegMethod(
            budget=budget,
            sequence_relative=dict(ARTREG_SEQUENCE_RELATIVE),
            sequence_absolute=absolute,
        )
    if name == "icp-p2p":
        return IcpMethod(plane=False, budget=budget)
    if name == "icp-p2l":
        return IcpMethod(plane=True, budget=budget)
    if name == "filterreg":
        return FilterRegMethod(budget=budget)
    if name == "pf":
        return ParticleFilterMethod(budget=budget, seed=seed)
    raise ValueError(f"method must be one of {METHODS}, got {name!r}")
