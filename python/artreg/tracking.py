"""Pose tracking of one or several parts: the ArtReg manifold UKF on SE(3) (paper Sec. 3.3).

Each part has its own filter. A frame's update predicts (random walk, plus a known
world-frame motion when given) and then matches the scene points -- and tactile contact
points, with their own noise and gate -- to the nearest points of the part's model, and
measures each point's distance from the model's local surface there (by default; see
``TrackerConfig.measurement``) at every sigma point; the Kalman gain comes from the exact
push-through identity, so a frame of thousands of points costs about as much as one
nearest-neighbour search per point and linearisation. The covariance matches the errors
(NEES over seeded sequences), and says which directions a frame could not see
(``PoseEstimate.weak_directions``). The numerical work is Rust (``artreg._core``) and runs
with the GIL released.

Conventions: metres, radians, float64 arrays of shape ``(N, 3)``; poses are 4x4
``world_T_part``; covariances are 6x6 in the right tangent space at the estimate, ordered
``(v, w)`` (translation first).

Examples
--------
>>> import numpy as np
>>> from artreg import Tracker, TrackerConfig
>>> rng = np.random.default_rng(0)
>>> model = rng.uniform(-0.05, 0.05, size=(500, 3))          # part frame
>>> trk = Tracker(model, np.eye(4), config=TrackerConfig(search="kdtree"))
>>> est = trk.update(model + [0.002, 0.0, 0.0])              # the part moved 2 mm along x
>>> bool(abs(est.world_T_part[0, 3] - 0.002) < 1e-3), est.lost
(True, False)
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import _core
from artreg._inputs import as_core_array, is_open3d

__all__ = ["MultiEstimate", "MultiTracker", "PoseEstimate", "Tracker", "TrackerConfig"]

Array = NDArray[np.float64]

# The core's bounds (crates/artreg-core/src/tracker/mod.rs, MAX_VARIANCE and MAX_ITERATIONS):
# a standard deviation is at most sqrt(1e6), and an update runs at most 1000 linearisations.
_MAX_SIGMA = 1e3
_MAX_ITERATIONS = 1000
# MeasurementKind::Surface's neighbours, at most MAX_SURFACE_NEIGHBOURS (crates/artreg-core tracker)
_MAX_SURFACE_NEIGHBOURS = 64


def _points(x: Any, name: str) -> Any:
    """:func:`as_core_array`, with an empty sequence read as zero points ``(0, 3)``."""
    arr = as_core_array(x, name)
    if not isinstance(x, np.ndarray) and arr.ndim == 1 and arr.size == 0:
        return arr.reshape(0, 3)
    return arr


def _optional(x: Any, name: str) -> Any:
    return None if x is None else _points(x, name)


def _covariance(config: TrackerConfig, covariance: ArrayLike | None) -> Any:
    """The initial covariance given, else the config's."""
    return config.initial_covariance() if covariance is None else _points(covariance, "covariance")


def _check_config(config: Any) -> None:
    if not isinstance(config, TrackerConfig):
        raise TypeError(f"config must be a TrackerConfig, got {type(config).__name__}")


def _diag6(translation_sigma: float, rotation_sigma: float) -> Array:
    t, r = translation_sigma**2, rotation_sigma**2
    return np.diag([t, t, t, r, r, r])


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of a tracker (metres, radians, per frame).

    Parameters
    ----------
    process_sigma_translation, process_sigma_rotation : float
        Standard deviations of the random-walk process noise per frame; ``Q`` is
        ``diag(st^2 I3, sr^2 I3)``, added once per frame. Every standard deviation given to
        the tracker is at most 1e3 (m or rad), every covariance entry at most 1e6.
    process_noise : array_like, optional
        A full 6x6 ``Q`` (symmetric positive definite); overrides the two sigmas.
    initial_sigma_translation, initial_sigma_rotation : float
        Initial covariance ``P0`` when a tracker is made without one.
    sensor_sigma : float
        Standard deviation of a camera point per coordinate. With ``measurement="quadric"`` a
        row's variance is ``sensor_sigma^2`` plus the model's own error there (how badly its
        local surface fits the model points, shared by the scene points matched to the same
        model point); in the other modes ``sensor_sigma^2 + s^2 / 12`` with ``s`` the model's
        mean point spacing.
    gate : float
        Camera points farther than this from the model at the current iterate are outliers.
    tactile_sigma, tactile_gate : float
        The same for tactile contact points.
    iterations : int
        Most linearisations per frame, 1 to 1000 (re-gating and re-matching; the data are
        not counted twice).
    step_tolerance : float
        A frame's iterations stop once one moved every model point by less than this (m,
        >= 0): the next would linearise at the same place and change nothing measurable
        (the iterated-EKF convergence test). 0 always runs ``iterations``. The default,
        0.1 mm, a tenth of the sensor sigma, keeps the accuracy of three full iterations on
        the tracker benchmark; a part at rest then costs one linearisation a frame
        (``PoseEstimate.iterations`` says how many ran).
    point_first : bool
        With ``measurement="quadric"`` and more than one iteration, the first takes
        ``"point"`` rows (re-matched at every sigma point) on at most 500 of the camera points
        (every k-th), to bring the iterate within reach of the surfaces' matches; the
        estimate and its covariance come from the quadric rows of the later iterations on
        every point. A quadric row is linear about its match, so an update alone sees a
        slide along the surface only about two model spacings far: a blade sliding 9 cm a
        frame out of its handle, or a thin two-sided sheet turning 2 degrees a frame, is
        otherwise left behind. Off by default: where parts move far less than a model
        spacing a frame it costs ~0.3 ms an update, and on the control trials' touching
        parts (an articulated pair pushed by an arm) it sent pushes the wrong way. The
        PartNet sequence protocol turns it on.
    min_inlier_fraction : float
        A frame with a lower inlier fraction counts towards losing the track.
    lost_after : int
        Consecutive low frames after which the track is lost.
    lost_translation_variance, lost_rotation_variance : float
        Caps on the variances while the track is lost (m^2, rad^2).
    alpha, beta, kappa : float
        Unscented-transform scaling; values that make a covariance weight negative are refused.
    search : {"grid", "kdtree"}
        Nearest-neighbour structure: an exact precomputed grid with a kd-tree fallback (fast,
        costs build time and memory), or a kd-tree only. Both give the same matches.
    grid_cell : float
        Grid cell side (m); the grid reaches one gate beyond the model. 5 mm was fastest for
        models of ~2000 points, 2-3 mm for ~20,000 (BENCHMARKS.md, "Tracker").
    measurement : {"quadric", "point", "plane", "surface"}
        What each inlier measures. ``"quadric"`` (the default): its signed distance from the
        model's local surface at its match, a quadric fitted to the match's 20 nearest model
        points on its side of the surface (not the far face of a thin sheet: a blade, a door
        panel), with ``model_normals`` as their normal, 1 row per point, with a robust
        (Student's t) weight against outliers within the gate, and a second row across the
        edge for points matched on the open edge of a one-view model (see ``point_first``
        for motions of many model spacings a frame). A point sliding along
        the surface does not change it, so the covariance does not claim what the view cannot
        see: a slab's slide along the only face in view, a cylinder's turn about its axis; a
        tactile contact on a face the camera cannot see (the slab's edge) then fixes that
        direction. Its covariance was checked against the errors by NEES over seeded
        sequences (``tests/test_tracker_consistency.py``; BENCHMARKS.md, "Covariance
        consistency"); a straight edge or a rim in view still claims a little of the slide
        along it (its quadrics tilt along it at random), so a box seen only through its top
        face between hidden ends, or a cylinder's turn with its rims in view, is reported
        better known than it is. ``"point"`` (paper eq. 12): its position against the
        matched model point, 3 rows per point. ``"plane"``: its signed distance from the
        model's tangent plane at the match (ICP's point-to-plane residual), 1 row per point,
        with the model normal (PCA of 12 model points, computed once) of the match at the
        current iterate used for every sigma point. Plane rows are free of the model's
        sampling along the surface, so they win where the model is coarse against the scene
        (large flat faces); tactile points get plane rows too. ``"surface"``: the same row
        with the match chosen on the surface: of the ``surface_neighbours`` nearest model
        points of the point at the current iterate, the one whose tangent plane passes
        nearest to it, its plane then fixed for every sigma point. Plane's nearest point
        often lies across an edge from the scene point, on a face the point is not on, which
        biases the pose along the directions the view constrains weakly; this one picks the
        point's own face.
    surface_neighbours : int
        Model points tried per scene point with ``measurement="surface"`` (1 to 64).
    surface_patch : float
        With ``measurement="surface"``, each model point stands for a disc of its tangent
        plane of this many mean model spacings in radius (>= 0; ``inf`` allowed): the match is
        the neighbour whose disc passes nearest, so a far neighbour's plane is not taken only
        because it is tilted through the point (on curved parts). 0 is the nearest point's
        plane, as in ``"plane"``.
    surface_sigma_matches : bool
        With ``measurement="surface"``, each sigma point picks its own match by the same rule
        (12 more searches per point) instead of all using the mean's.
    """

    process_sigma_translation: float = 0.003
    process_sigma_rotation: float = 0.03
    process_noise: ArrayLike | None = field(default=None, compare=False)
    initial_sigma_translation: float = 0.005
    initial_sigma_rotation: float = 0.05
    sensor_sigma: float = 0.001
    gate: float = 0.02
    tactile_sigma: float = 0.001
    tactile_gate: float = 0.01
    iterations: int = 3
    step_tolerance: float = 1e-4
    point_first: bool = False
    min_inlier_fraction: float = 0.3
    lost_after: int = 3
    lost_translation_variance: float = 0.05**2
    lost_rotation_variance: float = 0.5**2
    alpha: float = 1.0
    beta: float = 2.0
    kappa: float = 0.0
    search: str = "grid"
    grid_cell: float = 0.005
    measurement: str = "quadric"
    surface_neighbours: int = 8
    surface_patch: float = 1.0
    surface_sigma_matches: bool = False

    def __post_init__(self) -> None:
        for name in (
            "process_sigma_translation",
            "process_sigma_rotation",
            "initial_sigma_translation",
            "initial_sigma_rotation",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise TypeError(f"{name} must be a number, got {type(v).__name__}")
            if not (math.isfinite(v) and 0 < v <= _MAX_SIGMA):
                raise ValueError(
                    f"{name} must be finite, > 0 and <= {_MAX_SIGMA:g} (its square is a "
                    f"variance; got {v})"
                )
        for name, top in (
            ("iterations", _MAX_ITERATIONS),
            ("lost_after", None),
            ("surface_neighbours", _MAX_SURFACE_NEIGHBOURS),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise TypeError(f"{name} must be an int, got {type(v).__name__}")
            if v < 1 or (top is not None and v > top):
                accepted = ">= 1" if top is None else f"in [1, {top}]"
                raise ValueError(f"{name} must be {accepted} (got {v})")
        patch = self.surface_patch
        if isinstance(patch, bool) or not isinstance(patch, int | float):
            raise TypeError(f"surface_patch must be a number, got {type(patch).__name__}")
        if not patch >= 0:  # NaN too
            raise ValueError(f"surface_patch must be >= 0 (got {patch})")
        if not isinstance(self.point_first, bool):
            raise TypeError(f"point_first must be a bool, got {type(self.point_first).__name__}")
        if not isinstance(self.surface_sigma_matches, bool):
            raise TypeError(
                "surface_sigma_matches must be a bool, got "
                f"{type(self.surface_sigma_matches).__name__}"
            )
        if self.process_noise is not None:
            as_core_array(self.process_noise, "process_noise")  # TypeError naming it

    def process_covariance(self) -> Array:
        """The per-frame process noise ``Q`` (6x6)."""
        if self.process_noise is not None:
            return np.array(as_core_array(self.process_noise, "process_noise"), dtype=np.float64)
        return _diag6(self.process_sigma_translation, self.process_sigma_rotation)

    def initial_covariance(self) -> Array:
        """The default initial covariance ``P0`` (6x6)."""
        return _diag6(self.initial_sigma_translation, self.initial_sigma_rotation)

    def _native(self) -> dict[str, Any]:
        return {
            "process_noise": self.process_covariance(),
            "sensor_sigma": self.sensor_sigma,
            "gate": self.gate,
            "tactile_sigma": self.tactile_sigma,
            "tactile_gate": self.tactile_gate,
            "iterations": self.iterations,
            "step_tolerance": self.step_tolerance,
            "point_first": self.point_first,
            "min_inlier_fraction": self.min_inlier_fraction,
            "lost_after": self.lost_after,
            "lost_translation_variance": self.lost_translation_variance,
            "lost_rotation_variance": self.lost_rotation_variance,
            "alpha": self.alpha,
            "beta": self.beta,
            "kappa": self.kappa,
            "search": self.search,
            "grid_cell": self.grid_cell,
            "measurement": self.measurement,
            "surface_neighbours": self.surface_neighbours,
            "surface_patch": self.surface_patch,
            "surface_sigma_matches": self.surface_sigma_matches,
        }


@dataclass(frozen=True)
class PoseEstimate:
    """The filter's answer after one frame.

    Attributes
    ----------
    world_T_part : ndarray, shape (4, 4)
        Posterior pose.
    covariance : ndarray, shape (6, 6)
        Posterior covariance (right tangent at the pose, ``(v, w)``). With the default
        ``measurement="quadric"`` its NEES over seeded sequences lies in or below the
        chi-square band (BENCHMARKS.md, "Covariance consistency"); the other modes treat every
        residual as independent and are overconfident, most along what the view cannot see.
    inlier_fraction : float
        Points within their gate (camera and tactile) over all points given, at the last
        linearisation.
    mean_residual : float
        Mean distance of the inliers to their matched model points (m), at the last
        linearisation.
    nis : float
        Normalised innovation squared divided by its dimension (``3Q`` with
        ``measurement="point"``, else ``Q``); not a loss test.
    lost : bool
        The track is lost: its measurements are ignored until points return near its prediction.
    inliers, tactile_inliers : int
        Camera and tactile points used.
    iterations : int
        Linearisations run (0 when there was nothing to update with).
    information : ndarray, shape (6, 6)
        What this frame's measurements told the filter: ``inv(P+) - inv(P-)`` (the update's
        information matrix, as small_gicp's ``H``; ``(v, w)``), zero without an update.
    weak_directions : ndarray, shape (k, 6)
        What the view and the contacts of this frame could not see: an orthonormal basis of
        the tangent directions ``u`` (``(v, w)``, right perturbations of the pose: ``v`` in the
        part frame, ``w`` about the part's axes) along which the update removed less than
        half of the predicted variance of the component ``u . xi`` of the pose
        (:meth:`constrained` below 0.5), weakest first. A slab sliding along the one face in
        view gives ``x``, ``y`` and the turn about ``z`` (the axes ``(1, 0, 0, 0, 0, 0)``,
        ``(0, 1, 0, 0, 0, 0)``, ``(0, 0, 0, 0, 0, 1)`` for a part whose ``z`` is that face's
        normal); a cylinder, its turn about its axis. Equally unseen directions come out as
        the coordinate axes they contain (the basis is taken axis by axis). Empty when every
        direction was constrained; all six axes without an update (lost, or no inliers).
        Compared with what was known before the frame, so translation and rotation need no
        common unit: the span of the generalised eigenvectors of ``P+ x = lambda P- x`` with
        ``lambda > 0.5``.
    """

    world_T_part: Array
    covariance: Array
    inlier_fraction: float
    mean_residual: float
    nis: float
    lost: bool
    inliers: int
    tactile_inliers: int
    iterations: int
    information: Array
    weak_directions: Array

    def constrained(self, direction: ArrayLike) -> float:
        """How much this frame's measurements removed of the predicted variance along a
        tangent direction: 0 (nothing seen) to 1 (pinned).

        Parameters
        ----------
        direction : array_like, shape (6,)
            A right-tangent direction ``(v, w)`` at the pose (``v`` in the part frame); e.g.
            a world-frame translation ``d`` is ``(R.T @ d, 0, 0, 0)`` with ``R`` the pose's
            rotation. Its length does not matter.

        Returns
        -------
        float
            ``1 - (u' P+ u) / (u' P- u)`` with ``P- = inv(inv(P+) - information)``, the
            predicted covariance.
        """
        u = np.asarray(as_core_array(direction, "direction"), dtype=np.float64)
        if u.shape != (6,):
            raise ValueError(f"direction must have shape (6,), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("direction must be finite")
        if not np.any(u):
            raise ValueError("direction must not be zero")
        prior_info = np.linalg.inv(self.covariance) - self.information
        prior = u @ np.linalg.solve(prior_info, u)
        return float(np.clip(1.0 - (u @ self.covariance @ u) / prior, 0.0, 1.0))


class MultiEstimate(NamedTuple):
    """The answer of :meth:`MultiTracker.update`: one estimate per part and what no part claimed."""

    estimates: list[PoseEstimate]
    unclaimed: Array
    unclaimed_tactile: Array


class Tracker:
    """Tracks one part (rigid object or link) with the ArtReg UKF on SE(3).

    Parameters
    ----------
    model_points : array_like, shape (N, 3)
        The part's model in the part frame (copied; never modified).
    world_T_part : array_like, shape (4, 4)
        Initial pose.
    config : TrackerConfig, optional
        Settings.
    covariance : array_like, shape (6, 6), optional
        Initial covariance (symmetric positive definite); default ``config.initial_covariance()``.
    model_normals : array_like, shape (N, 3), optional
        Unit surface normals of the model points (part frame, same order, any sign; normalised
        here) for the ``"quadric"``, ``"plane"`` and ``"surface"`` measurements, e.g. the
        exact normals of a mesh the model was sampled from. Default: PCA normals of the
        neighbourhood (20 model points for ``"quadric"``, 12 for the others), which blur at
        edges and thin features. Unused in point mode.

    Raises
    ------
    TypeError
        An array is not float64 (lists are read as float64), or a setting has the wrong type.
    ValueError
        A wrong shape, NaN/inf, coordinates beyond 1e6 m, an empty model, a pose that is not
        a rigid motion, a covariance that is not symmetric positive definite, ``model_normals``
        not one per model point or with a zero normal, or a bad setting; the message names it.

    Notes
    -----
    Threads: different trackers can be updated from different threads at once (the filter
    step releases the GIL) and give exactly the results of a serial run. One tracker shared
    by several threads is safe: a per-tracker lock makes its calls (and a
    :class:`MultiTracker` update that includes it) take turns, so the frames are applied one
    at a time, in whatever order the threads arrive.
    """

    def __init__(
        self,
        model_points: ArrayLike,
        world_T_part: ArrayLike,
        config: TrackerConfig = TrackerConfig(),
        covariance: ArrayLike | None = None,
        model_normals: ArrayLike | None = None,
    ) -> None:
        _check_config(config)
        self._config = config
        self._lock = threading.Lock()
        self._native = _core.Tracker(
            _points(model_points, "model_points"),
            _points(world_T_part, "world_T_part"),
            _covariance(config, covariance),
            config._native(),
            _optional(model_normals, "model_normals"),
        )

    @classmethod
    def _wrap(cls, native: Any, config: TrackerConfig) -> Tracker:
        self = cls.__new__(cls)
        self._config = config
        self._lock = threading.Lock()
        self._native = native
        return self

    @classmethod
    def _from_index(
        cls,
        index: Any,
        world_T_part: ArrayLike,
        config: TrackerConfig = TrackerConfig(),
        covariance: ArrayLike | None = None,
        model_normals: ArrayLike | None = None,
    ) -> Tracker:
        """``Tracker(index.points, ...)`` on an ``artreg._core.ModelIndex`` of the model built
        once (of ``config.search``'s kind), shared with the other trackers on it: its kd-tree,
        spacing and PCA normals are not built again (``artreg.registration``'s phases of one
        part). The same results as the tracker that builds its own."""
        _check_config(config)
        native = _core.Tracker.from_index(
            index,
            _points(world_T_part, "world_T_part"),
            _covariance(config, covariance),
            config._native(),
            _optional(model_normals, "model_normals"),
        )
        return cls._wrap(native, config)

    @classmethod
    def from_segment(
        cls,
        points: ArrayLike,
        config: TrackerConfig = TrackerConfig(),
        *,
        up: ArrayLike = (0.0, 0.0, 1.0),
        complete: bool = True,
        support_height: float | None = None,
        covariance: ArrayLike | None = None,
    ) -> Tracker:
        """A tracker whose model is a first-frame segment (world frame).

        The part frame has its origin at the segment's centroid and its axes along the
        principal axes (major ``Vx``, middle ``Vy``, minor ``Vz``), right-handed, with ``Vz``
        pointing along ``up`` (away from the support plane); the initial pose is that frame.
        With ``complete`` the segment's outline, seen along ``up``, is extruded down to the
        support plane ``up . p = support_height`` (default: through the lowest point), which
        gives one-view models the side faces tactile contacts touch.

        Parameters
        ----------
        points : array_like, shape (N, 3)
            The segment, N >= 3.
        config : TrackerConfig, optional
            Settings.
        up : array_like, shape (3,)
            Support-plane normal, towards the camera.
        complete : bool
            Extrude the outline to the support plane.
        support_height : float, optional
            Height of the support plane along ``up``.
        covariance : array_like, shape (6, 6), optional
            Initial covariance.

        Returns
        -------
        Tracker
        """
        _check_config(config)
        if not isinstance(complete, bool | np.bool_):
            raise TypeError(f"complete must be a bool, got {type(complete).__name__}")
        if support_height is not None and (
            isinstance(support_height, bool) or not isinstance(support_height, int | float)
        ):
            raise TypeError(f"support_height must be a number, got {type(support_height).__name__}")
        native = _core.Tracker.from_segment(
            _points(points, "points"),
            _points(up, "up"),
            bool(complete),
            None if support_height is None else float(support_height),
            _covariance(config, covariance),
            config._native(),
        )
        return cls._wrap(native, config)

    @property
    def config(self) -> TrackerConfig:
        """The settings."""
        return self._config

    @property
    def world_T_part(self) -> Array:
        """The current pose (a copy), shape (4, 4)."""
        with self._lock:
            return self._native.world_T_part

    @property
    def covariance(self) -> Array:
        """The current covariance (a copy), shape (6, 6)."""
        with self._lock:
            return self._native.covariance

    @property
    def lost(self) -> bool:
        """Whether the track is lost."""
        with self._lock:
            return self._native.lost

    @property
    def model_points(self) -> Array:
        """The model points in the part frame (a copy), shape (N, 3)."""
        with self._lock:
            return self._native.model_points

    @property
    def spacing(self) -> float:
        """Mean nearest-neighbour spacing of the model points (m)."""
        with self._lock:
            return self._native.spacing

    def update(
        self,
        scene_points: ArrayLike,
        tactile_points: ArrayLike | None = None,
        increment: ArrayLike | None = None,
    ) -> PoseEstimate:
        """One whole filter step for a new frame.

        Predicts (process noise added once; ``increment``, a known world-frame motion
        ``world_T_world'`` such as a commanded push, is applied as ``increment @ pose``), then
        updates with this part's scene points and any tactile contact points.

        Parameters
        ----------
        scene_points : array_like, shape (N, 3)
            Camera points of this part (world frame); may be empty when tactile points are given.
        tactile_points : array_like, shape (M, 3), optional
            Tactile contact points (world frame).
        increment : array_like, shape (4, 4), optional
            Known world-frame motion since the last frame.

        Returns
        -------
        PoseEstimate

        Raises
        ------
        ValueError
            Wrong shapes, NaN/inf, no points at all (use :meth:`predict` for a frame without
            measurement), or an increment that is not a rigid motion.
        """
        scene = _points(scene_points, "scene_points")
        touch = _optional(tactile_points, "tactile_points")
        if np.size(scene) == 0 and (touch is None or np.size(touch) == 0):
            raise ValueError(
                "scene_points must not be empty when there are no tactile_points "
                "(call predict() for a frame without measurement)"
            )
        inc = _optional(increment, "increment")
        with self._lock:
            return PoseEstimate(*self._native.update(scene, touch, inc))

    def predict(self, increment: ArrayLike | None = None) -> None:
        """A frame with no measurement (occluded): time passes and the covariance grows.

        Parameters
        ----------
        increment : array_like, shape (4, 4), optional
            Known world-frame motion since the last frame.
        """
        inc = _optional(increment, "increment")
        with self._lock:
            self._native.predict(inc)

    def reset(self, world_T_part: ArrayLike, covariance: ArrayLike | None = None) -> None:
        """Re-initialise the state; the track is found again.

        Parameters
        ----------
        world_T_part : array_like, shape (4, 4)
        covariance : array_like, shape (6, 6), optional
            Default ``config.initial_covariance()``.
        """
        cov = self._config.initial_covariance() if covariance is None else covariance
        pose, cov = _points(world_T_part, "world_T_part"), _points(cov, "covariance")
        with self._lock:
            self._native.reset(pose, cov)


class MultiTracker:
    """Several parts tracked at once, with a point-level assignment.

    Every scene point goes to the single part whose predicted model is nearest, if within that
    part's gate; so a segment that merges two touching parts is split between them, the number
    of segments need not match the number of parts, and points no part claims are returned.
    The parts are updated in parallel with the GIL released. The trackers are shared, not
    copied: after an update each ``Tracker`` holds its new state.

    Parameters
    ----------
    trackers : sequence of Tracker
        At least one, each at most once.
    """

    def __init__(self, trackers: Sequence[Tracker]) -> None:
        if not isinstance(trackers, Sequence):
            raise TypeError(
                f"trackers must be a sequence of Tracker, got {type(trackers).__name__}"
            )
        trackers = list(trackers)
        if not trackers:
            raise ValueError("trackers must not be empty")
        for i, t in enumerate(trackers):
            if not isinstance(t, Tracker):
                raise TypeError(f"trackers[{i}] must be a Tracker, got {type(t).__name__}")
        if len({id(t) for t in trackers}) != len(trackers):
            raise ValueError("trackers must not contain the same Tracker twice")
        self._trackers = trackers

    @property
    def trackers(self) -> list[Tracker]:
        """The trackers, in order (the list is a copy; the trackers are not)."""
        return list(self._trackers)

    def update(
        self,
        segments: Sequence[ArrayLike] | Array,
        tactile_points: ArrayLike | None = None,
        increments: Sequence[ArrayLike | None] | None = None,
    ) -> MultiEstimate:
        """One filter step for every part.

        Parameters
        ----------
        segments : sequence of array_like (N_i, 3), or one array (N, 3)
            The frame's segmented points, in any order and number.
        tactile_points : array_like, shape (M, 3), optional
            Tactile contacts, assigned like the scene points with the tactile gates.
        increments : sequence of (4, 4) array_like or None, optional
            Known world-frame motion of each part (one entry per tracker).

        Returns
        -------
        MultiEstimate
            ``(estimates, unclaimed, unclaimed_tactile)``.
        """
        if isinstance(segments, np.ndarray) or is_open3d(segments):
            segs = [_points(segments, "segments")]
        elif not isinstance(segments, Sequence) or isinstance(segments, str | bytes):
            raise TypeError(
                f"segments must be a sequence of (N, 3) arrays or one array, "
                f"got {type(segments).__name__}"
            )
        else:
            items: Sequence[Any] = segments
            segs = [_points(s, f"segments[{i}]") for i, s in enumerate(items)]
        incs = None
        if increments is not None:
            if not isinstance(increments, Sequence):
                raise TypeError(
                    f"increments must be a sequence of (4, 4) arrays or None, "
                    f"got {type(increments).__name__}"
                )
            incs = [_optional(u, f"increments[{i}]") for i, u in enumerate(increments)]
            if len(incs) != len(self._trackers):
                raise ValueError(
                    f"increments must have one entry per tracker ({len(self._trackers)}), "
                    f"got {len(incs)}"
                )
        touch = _optional(tactile_points, "tactile_points")
        with ExitStack() as held:
            # Every part's lock, always in the same order, so two MultiTrackers sharing
            # trackers cannot deadlock.
            for t in sorted(self._trackers, key=id):
                held.enter_context(t._lock)
            ests, (unclaimed, unclaimed_tactile) = _core.tracker_multi_update(
                [t._native for t in self._trackers], segs, touch, incs
            )
        return MultiEstimate([PoseEstimate(*e) for e in ests], unclaimed, unclaimed_tactile)
