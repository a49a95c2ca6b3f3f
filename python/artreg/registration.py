"""Register a model cloud onto a scene cloud: the static fit behind the PartNet figures.

:func:`register` finds the pose ``world_T_part`` that puts a model (points in its own frame)
onto a scene (points in the world frame), as Open3D's ``registration_icp`` or small_gicp's
``align`` do, and returns with it the covariance of the pose, the fitness (inlier fraction)
and the inlier RMSE. :func:`register_parts` fits several parts to one shared cloud,
:func:`register_segments` several parts each to its own segment (side by side on a thread
pool, ``RegistrationConfig.threads``).

The fit is the ArtReg filter (:class:`artreg.Tracker`) given the same frame ``rounds`` times:
a static frame is a sequence of identical measurements. Its random-walk process noise is
what lets the filter keep moving towards a far pose, and also what limits its precision, so
the rounds run in ``levels`` whose process-noise sigmas fall geometrically by ``anneal`` in
all (each round's noise beyond the tracker's own enters through the covariance given to
:meth:`artreg.Tracker.reset`, which is what a tracker with that noise would predict, without
rebuilding the model's index at every level). The levels come in three phases:

- ``coarse_levels`` levels match point to point (capture range),
- then point to plane (the model's normals; precision),
- and the last ``polish_levels`` match each point to the model surface it lies on
  (``TrackerConfig(measurement="surface")``, the final precision near edges).

A phase has one tracker a part; the three trackers of a part, the starts' scores and the
result share one model index (its kd-tree, spacing and PCA normals built once).

With one part's scene the fit starts from several poses (``starts``): ``init``, and ``init``
shifted along the model's first principal axis by fractions of its length, which reach
slides a single start cannot (a blade's middle matching the visible blade is a local
minimum). Each start runs the first ``screen_rounds`` rounds; the one whose fit scores best
(from the scene and the model alone) runs the rest; the rounds add up to ``rounds``. A thin
part's levels have their process noise clipped so the spread a round gives its points stays
within ``thin_cap`` of its thickness.

Lengths in :class:`RegistrationConfig` are fractions of the object's size ``extent`` (the
model's bounding-box diagonal unless given), so one setting serves a 10 cm and a 2 m object.
The defaults are the PartNet benchmark's settings (``artreg bench partnet``; BENCHMARKS.md
has the figures, and the comments below how each was chosen).

Examples
--------
>>> import numpy as np
>>> import artreg
>>> rng = np.random.default_rng(0)
>>> model = rng.uniform([-0.06, -0.04, -0.02], [0.06, 0.04, 0.02], size=(2000, 3))
>>> truth = artreg.se3.exp([0.01, -0.02, 0.005, 0.05, -0.1, 0.2])
>>> scene = artreg.se3.transform_points(truth, model)
>>> result = artreg.register(model, scene)
>>> bool(np.abs(result.world_T_part - truth).max() < 1e-3), result.converged
(True, True)
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import _core
from artreg._inputs import as_cloud, as_core_array
from artreg.tracking import MultiTracker, PoseEstimate, Tracker, TrackerConfig

__all__ = [
    "RegistrationConfig",
    "RegistrationResult",
    "register",
    "register_parts",
    "register_segments",
]

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

# --- Why the defaults are what they are (the benchmark's tuning; mean / median ADI, cm) -----
# Point-to-point settings, chosen on the generated objects with 40000-point models, 4 poses
# each: these with process rotation 0.15 rad 0.65 / 0.21; 5 stages x 0.05 anneal 0.77 / 0.28;
# rotation noise 0.2 rad, P0 0.5 rad, anneal 0.01: 0.89 / 0.32; 3 iterations per update
# 1.26 / 0.54 (and 3x the cost); a 2 cm gate (the tracker's default) loses doors opened
# beyond ~25 degrees. Then the point-to-plane measurement and the rotation noise, on the real
# objects at seed 7 (2 poses each, 48 links; the report uses seed 0),
# `benches/tune_artreg_partnet.py --seed 7 --poses 2`: point 0.537 / 0.147; plane 0.384 /
# 0.052; plane, rotation noise 0.05 rad (these) 0.283 / 0.049; the same with anneal 0.005
# 0.297 / 0.050; 0.01 x extent translation noise and/or 0.2 x extent P0 or a 0.3 x extent
# gate lose the long blade slide further (up to 41 cm on it); rotation noise 0.03 with P0
# 0.1 rad loses an eyeglasses temple; a 2 % gate for the last 2 levels: no change. One link
# (a knife blade slid 97 cm) is lost by all of them (~10 cm).
# Then (issue 6, after the report's seed-0 run, looking at its failures): the doors it lost
# by 3-8 cm were sent into wrong basins by the first update, whose sigma points spread
# +-25 cm in translation on a 2 m object (P0 = 0.05 x extent) - e.g. a dishwasher door's
# front face locked onto an inner layer 9 cm behind it. P0 0.02 x extent with process
# translation noise 0.01 x extent (these), with the meshes' normals in the plane rows, on
# seed 7 (20 trials, 48 links): 0.356 / 0.037 cm against 0.414 / 0.051 for the previous
# setting (0.420 / 0.057 with PCA normals); on 23 hard seed-0 trials (doors beyond ~60
# degrees, long slides) 1.17 vs 1.52 cm mean, though three links got worse (a box lid at
# 138 degrees 0.02 -> 4.1 cm). P0 0.02 alone 0.424 / 0.051; with 3 coarse levels 0.398 /
# 0.046 (`benches/tune_artreg_partnet.py --variants chosen,p0-5,p0-2,p0-2-c3`).
_RELATIVE = {
    "initial_sigma_translation": 0.02,
    "process_sigma_translation": 0.01,
    "gate": 0.2,
}
_ABSOLUTE: dict[str, Any] = {
    "initial_sigma_rotation": 0.3,
    "process_sigma_rotation": 0.05,
    "sensor_sigma": 0.001,
    "iterations": 1,
    "search": "kdtree",
    "measurement": "plane",
}
# The first levels match point to point with the point-to-point settings' rotation noise
# (capture), the rest point to plane (precision). Chosen after the report's run (seed 0) of
# point to plane alone lost three links by 39-58 cm (a box lid opened 138 degrees, a
# dishwasher door 74, an eyeglasses frame): these 5 levels brought them to 0.02, 0.03 and
# 1.1 cm. On seed 7 (above) they give 0.420 / 0.057 (point to plane alone 0.283 / 0.049,
# which has no such case there).
_COARSE_LEVELS = 5
_COARSE: dict[str, Any] = {"measurement": "point", "process_sigma_rotation": 0.15}
# Multi-start (issue 6): besides `init`, starts shifted along the link's first principal
# axis by these fractions of its length; 3 screening rounds each, the best fit score
# continues; the same 50 rounds in all (the schedule is laid out over 50 - 4 x 3 = 38).
# Chosen for the long knife slides the single start lost (a local minimum: the model's
# middle on the visible blade). On 30 hard seed-0 trials (Knife_101085, Knife_101057,
# Microwave_7310, all 10 poses; `benches/tune_artreg_partnet.py --seed 0 --poses 10 --only
# ...`) 0.658 / 0.048 cm single start, 0.127 / 0.041 these ("ms5"), 0.301 / 0.041 with a
# 0.2 % inlier distance ("ms5-t2"), 0.426 / 0.046 with two starts at +-0.4 ("ms3").
_STARTS = (0.25, -0.25, 0.5, -0.5)
# Scene points the coarse and the plane levels match (issue 26, register in 0.3 s a frame
# with 10k-point models): a round searches 13 x the points it matches (one search per sigma
# point), which made 50 rounds on 2000-point segments 1.3 s a frame; the polish level
# still matches every point (the final precision). Chosen on the development objects at
# seed 7 (2 poses each, 48 links, 10k-point models, the Kinect sensor model;
# `benches/tune_artreg_partnet.py --points 10000 --noise kinect --variants
# chosen,cp500,cp250-pp500,...`), moving links mean / median ADI (cm), CPU a frame beside
# other jobs (0.35 s for these on a quiet machine): all points 2.875 / 0.549, 1.32 s;
# coarse 500 0.843 / 0.535, 0.67 s; coarse 250 and plane 500
# (these) 0.830 / 0.540, 0.31 s; coarse 250 and plane 1000 0.832 / 0.534, 0.41 s. The
# quadric rows in the plane levels (one search a point) fitted better (coarse 250: 0.710 /
# 0.497) but cost 0.46 s a frame: their patches' fit, ~0.1 s a 10k-point model, is paid
# for every link; the polish level's surface match there 0.827 / 0.557 at 0.29 s.
# An early end of a level (`level_tolerance`, off by default): once a round moves the model
# by less than 1e-3 x extent the level's other rounds are skipped, 0.35 -> 0.23 s a frame on
# the same trials (quiet machine), but 29 of the 48 links end farther off and 19 nearer
# (all links 0.871 / 0.561 -> 0.889 / 0.600 cm); 1e-4 and 3e-4 skip almost nothing.
_COARSE_POINTS = 250
_PLANE_POINTS = 500
# The last level runs at this fraction of the first level's process-noise sigmas (issue 6,
# the converged floor). With 0.02 (the setting before) the last levels' prior outweighed the
# data in the weakly seen directions: each update was a heavily damped Gauss-Newton step, a
# link that did not move was pushed off its start by the coarse levels and not brought back,
# and a door was still moving when the rounds ran out (0.42 -> 0.11 cm over the last 20
# rounds; point-to-plane ICP 0.03). A tighter gate in the last levels changed nothing (the
# gate does not bind there). Seed 7, 20 trials, 48 links (`benches/tune_artreg_partnet.py
# --seed 7 --poses 2 --variants chosen,an05,an07,an1,an14,an2`): 0.02 0.170 / 0.042; 0.05
# 0.143 / 0.027; 0.07 0.143 / 0.024; 0.1 0.106 / 0.024 (this); 0.14 0.127 / 0.034; 0.2
# 0.143 / 0.037. On 40 seed-7 trials of the hard objects (Dishwasher_11622,
# Dishwasher_12553, Box_100189, Eyeglasses_101293, 10 poses, `--only ...`): 0.272 / 0.043
# -> 0.214 / 0.031. With 0.1, sensor sigma 0.5 mm 0.106 / 0.025, 3 coarse levels 0.120 /
# 0.024, 2 screening rounds 0.122 / 0.024.
_ANNEAL = 0.1
# The point-to-plane levels of a thin link keep the spread a round gives its points within
# this fraction of its thickness (issue 6). With the anneal at 0.1 eyeglasses temples (1.3
# cm thick, ~0.9 m from their frame's origin: the first plane level's 14 mrad rotation sigma
# spreads their far end by ~1.2 cm) ended ~0.2 cm off where the anneal 0.02 had left them at
# ~0.005 cm: per-round traces showed a roll about the temple's long axis (~80 mrad with ~13
# mm of translation across it) that the plane levels hardly corrected and, at 0.02,
# corrected in 3 rounds. On the seed-7 trials this clips only the eyeglasses' links (the
# next thinnest, a 2 cm dishwasher part, is not reached): seed 7, 2 poses, 48 links 0.106 /
# 0.024 -> 0.100 / 0.022 (eyeglasses 0.077 / 0.032 -> 0.054 / 0.023; 0.2 / 0.5: 0.073 /
# 0.027, 0.068 / 0.032); Eyeglasses_101284 and _101293 at 10 poses each (60 links) 0.164 /
# 0.044 -> 0.146 / 0.033, paired one-sided Wilcoxon p = 0.007, links above 0.15 cm 12 -> 8.
# The coarse levels' roll is not cured: a cap there too (1.0, or 2.0, from level 0 or 2)
# brought Eyeglasses_101284 pose 0's temples to 0.01 cm but lost a temple's capture on
# Eyeglasses_101293 pose 0 (0.09 -> 0.7-0.9 cm).
_THIN_CAP = 0.3
# The last level matches on the surface (issue 6, the converged floor): of a scene point's 8
# nearest model points, the one whose tangent plane passes nearest to it, its plane kept for
# every sigma point. The nearest model point of a scene point within about half the model's
# spacing of an edge often lies on the other face, whose plane the point is off by up to
# that much; on a weakly seen axis (Microwave_7310's body slides along its top face, where
# the view gives 40 against 1600 of information) those rows set where the fit ends, 0.3-0.6
# cm from the truth. Only the last level: in every plane level the surface match, whose
# planes do not move with the sigma points, lets a link the coarse levels left ~1 cm off
# settle in a wrong minimum (a table link 0.45 cm off). Seed 7, 2 poses, 48 links
# (`benches/tune_artreg_partnet.py --seed 7 --poses 2 --variants po0,po1-sf8,...`): nearest
# plane (po0) 0.100 / 0.022; these (po1-sf8) 0.084 / 0.004; last 2 / 3 levels 0.107 / 0.158
# mean; every plane level 0.160 / 0.005; 4 neighbours (last 2 levels) 0.093 / 0.008.
# Microwave_7310 at 10 seed-7 poses: 0.157 / 0.071 -> 0.085 / 0.005; Dishwasher_11622,
# Dishwasher_12553, Box_100189, Eyeglasses_101293 at 10 (100 links): 0.216 / 0.031 -> 0.191
# / 0.006. Not kept: each sigma point choosing its own surface match
# (surface_sigma_matches, po1-sm8), a tie on seed 7 (the 184 links of these sets: 0.150 /
# 0.0053 against these 0.159 / 0.0046, 88 links lower and 96 higher, p = 0.095 for these
# lower) at 13 % more CPU a frame. It keeps Table_22339's base where these push it ~0.3 cm
# off in some poses (seed 7, 10 poses: 0.024 cm nearest plane, 0.057 these, 0.028 it). Both
# were run on seed 0 (then the published run; development data by artreg.splits), where it
# is worse (0.160 / 0.006 against 0.126 / 0.004 cm).
# Its rotation noise is 0.01 rad (x the level's factor 0.1: 1 mrad), not the plane levels'
# 0.05 (issue 6, the converged floor of Box_100189's lid on seed 0, ~0.03 mm above
# point-to-plane ICP's). The unscented transform's predicted residual is the mean over the
# sigma points, and a rotation spread of sigma per axis about the part frame's origin moves
# a model-frame point q on average to (1 - sigma^2) q: the fit settles where the model
# shrunk by sigma^2 about that origin matches the points, not where h(mean) = 0. At 5 mrad
# and ~1.5 m from a lid's hinge that is ~0.04 mm. A Gauss-Newton fit of the surface match
# with the points scaled by 1 - 2.5e-5 reproduces the lid's seed-0 ADI at 0.05 rad
# (0.045-0.133 mm against the filter's 0.050-0.134), and without the scale the 0.01 rad
# filter's (0.016-0.136 against 0.017-0.135 mm). The translation spread adds no such term
# (the kept plane's h is linear in it). The cost: a rotation the view sees weakly moves
# less in this level (on the lid the ~2000 plane rows at 1 mm outweigh a 1 mrad prior by
# ~1000, on a thin blade's roll far less). Seed 7 (`benches/tune_artreg_partnet.py
# --variants chosen,po1-sf8-r02,po1-sf8-r01,po1-sf8-r005`), 2 poses, 48 links: 0.05 rad
# ("po1-sf8") 0.084 / 0.004; 0.02 0.083 / 0.003; 0.01 (these) 0.082 / 0.003, 35 links
# lower and 13 higher (paired one-sided Wilcoxon p = 2.4e-5); 0.005 0.082 / 0.003; no
# category worse. Box_100189 at 10 seed-7 poses: 0.006 / 0.005 -> 0.005 / 0.003 (0.005:
# 0.004 / 0.003); the 100 links of the hard 10-pose set: 0.191 / 0.006 -> 0.190 / 0.005,
# 76 lower and 24 higher (p = 1.3e-7).
_POLISH_LEVELS = 1
_POLISH: dict[str, Any] = {
    "measurement": "surface",
    "surface_neighbours": 8,
    "surface_patch": math.inf,
    "surface_sigma_matches": False,
    "process_sigma_rotation": 0.01,
}
_PROCESS_SIGMAS = ("process_sigma_translation", "process_sigma_rotation")


@dataclass(frozen=True)
class RegistrationConfig:
    """Settings of :func:`register` (see the module docstring for the fit they drive).

    Parameters
    ----------
    rounds : int
        Filter updates in all (every start's screening included), >= 1.
    levels : int
        Annealing levels the rounds are spread over (at most ``rounds``).
    anneal : float
        The last level's process-noise sigmas over the first level's, in (0, 1].
    relative : mapping of str to float
        :class:`~artreg.TrackerConfig` lengths as fractions of ``extent``: the initial and
        process translation sigmas and the gate.
    absolute : mapping of str to any
        Other :class:`~artreg.TrackerConfig` fields of the levels, as given (the process
        sigmas are those of the first level).
    coarse_levels : int
        Levels at the start that run with ``coarse`` replacing fields of ``absolute``.
    coarse : mapping of str to any
        The coarse levels' fields (point to point, for capture range).
    polish_levels : int
        Levels at the end that run with ``polish`` replacing fields of ``absolute`` (never
        among the coarse ones).
    polish : mapping of str to any
        The polish levels' fields (the surface match, for the final precision).
    starts : tuple of float
        Shifts of ``init`` along the model's first principal axis, as fractions of its
        length along it, tried besides ``init`` itself; ``()`` for a single start. Only a
        part with its own scene (not :func:`register_parts`) and only when ``rounds`` leaves
        at least half of them after the screening.
    screen_rounds : int
        Rounds each start runs before the best one is kept.
    coarse_points : int
        The coarse levels (and the starts' screening) match at most about this many scene
        points, every ``ceil(M / coarse_points)``-th of the ``M`` given; 0 for all of them.
    plane_points : int
        The same for the levels between the coarse and the polish ones.
    level_tolerance : float
        With a segment per part, a level's remaining rounds are skipped once one of them
        moved the model by less than this fraction of ``extent`` (RMS over the model
        points); 0 runs every round.
    score_inlier, score_reach : float
        The score of a start (fractions of ``extent``): the fraction of scene points within
        ``score_inlier`` of the model along its nearest point's normal and within
        ``score_reach`` of that point (rounded to 2 digits), then minus their mean distance.
    thin_cap : float
        A part's point-to-plane levels keep the spread a round gives its points within this
        fraction of its thickness (its extent along its least principal axis); 0 for none.
    thin_cap_coarse : float
        The same for the coarse levels from level ``thin_coarse_from`` on (0: none).
    thin_coarse_from : int
        See ``thin_cap_coarse``.
    extent : float, optional
        The object's size (m) the fractions refer to; default the model's bounding-box
        diagonal (the largest over the parts in :func:`register_parts`).
    inlier_distance : float
        A scene point is an inlier of the result's ``fitness`` and ``inlier_rmse`` when its
        nearest model point (at the result's pose) is within this fraction of ``extent``.
    tolerance : float
        The fit has converged when its last round moved the model's points by less than this
        fraction of ``extent`` (RMS over the model points).
    threads : int
        Threads that fit the parts of :func:`register_segments` side by side (each part's
        fit is its own: the results are the same whatever the number); 1 fits them one
        after another. 0 (the default) takes as many as the Rust core's own parallel loops
        (:func:`register_parts`' shared cloud): ``RAYON_NUM_THREADS`` when it is set (the
        benchmark's sweep workers set 1), else every core this process may run on, as
        Open3D's parallel loops do unless told otherwise; a library call is expected to use
        the machine. Never more than there are parts: a single part (:func:`register`) runs
        in the calling thread.
    """

    rounds: int = 50
    levels: int = 10
    anneal: float = _ANNEAL
    relative: Mapping[str, float] = field(default_factory=lambda: dict(_RELATIVE))
    absolute: Mapping[str, Any] = field(default_factory=lambda: dict(_ABSOLUTE))
    coarse_levels: int = _COARSE_LEVELS
    coarse: Mapping[str, Any] = field(default_factory=lambda: dict(_COARSE))
    polish_levels: int = _POLISH_LEVELS
    polish: Mapping[str, Any] = field(default_factory=lambda: dict(_POLISH))
    starts: tuple[float, ...] = _STARTS
    screen_rounds: int = 3
    score_inlier: float = 0.005
    score_reach: float = 0.02
    coarse_points: int = _COARSE_POINTS
    plane_points: int = _PLANE_POINTS
    level_tolerance: float = 0.0
    thin_cap: float = _THIN_CAP
    thin_cap_coarse: float = 0.0
    thin_coarse_from: int = 0
    extent: float | None = None
    inlier_distance: float = 0.02
    tolerance: float = 1e-4
    threads: int = 0

    def __post_init__(self) -> None:
        for name in ("rounds", "levels", "screen_rounds"):
            _integer(self, name, 1)
        for name in (
            "threads",
            "coarse_levels",
            "polish_levels",
            "thin_coarse_from",
            "coarse_points",
            "plane_points",
        ):
            _integer(self, name, 0)
        if not (_number(self, "anneal") and 0 < self.anneal <= 1):
            raise ValueError(f"anneal must be in (0, 1], got {self.anneal!r}")
        for name in ("score_inlier", "score_reach", "inlier_distance", "tolerance"):
            value = getattr(self, name)
            if not (_number(self, name) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        for name in ("thin_cap", "thin_cap_coarse", "level_tolerance"):
            value = getattr(self, name)
            if not (_number(self, name) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.extent is not None and not (_number(self, "extent") and self.extent > 0):
            raise ValueError(f"extent must be a finite number > 0 or None, got {self.extent!r}")
        starts = tuple(self.starts)
        if not all(isinstance(s, int | float) and math.isfinite(s) for s in starts):
            raise ValueError(f"starts must be finite numbers, got {self.starts!r}")
        object.__setattr__(self, "starts", starts)
        for name in ("relative", "absolute", "coarse", "polish"):
            value = getattr(self, name)
            if not isinstance(value, Mapping):
                raise TypeError(f"{name} must be a mapping, got {type(value).__name__}")
            object.__setattr__(self, name, dict(value))  # a copy: the caller's stays theirs
        # Every phase's settings make a valid tracker (the core's errors name the field); on
        # a 1 cm object, so that a grid search the settings ask for stays tiny.
        for overrides in ({}, self.coarse, self.polish):
            cfg = self.tracker_config(0.01, overrides=overrides)
            _core.Tracker(np.zeros((1, 3)), np.eye(4), np.eye(6), cfg._native(), None)

    def tracker_config(
        self, extent: float, factor: float = 1.0, overrides: Mapping[str, Any] | None = None
    ) -> TrackerConfig:
        """The :class:`~artreg.TrackerConfig` of a level on an object of size ``extent`` (m):
        the process-noise sigmas times ``factor``, ``overrides`` replacing absolute fields."""
        kw: dict[str, Any] = {k: v * extent for k, v in self.relative.items()}
        kw.update(self.absolute)
        kw.update(overrides or {})
        for key in _PROCESS_SIGMAS:
            kw[key] = kw.get(key, getattr(TrackerConfig, key)) * factor
        return TrackerConfig(**kw)


def _number(config: RegistrationConfig, name: str) -> bool:
    v = getattr(config, name)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise TypeError(f"{name} must be a number, got {type(v).__name__}")
    return math.isfinite(v)


def _integer(config: RegistrationConfig, name: str, low: int) -> None:
    v = getattr(config, name)
    if isinstance(v, bool) or not isinstance(v, int):
        raise TypeError(f"{name} must be an int, got {type(v).__name__}")
    if v < low:
        raise ValueError(f"{name} must be >= {low}, got {v}")


@dataclass(frozen=True)
class RegistrationResult:
    """What :func:`register` found.

    Attributes
    ----------
    world_T_part : ndarray, shape (4, 4)
        The pose that maps model points onto the scene (``scene ~ world_T_part @ model``).
    covariance : ndarray, shape (6, 6)
        The filter's covariance of the pose after the last round (right tangent at the pose,
        ``(v, w)``). Overconfident by design (the residuals are treated as independent).
    fitness : float
        Fraction of the scene points within ``inlier_distance`` of their nearest model point
        at the pose (Open3D's fitness with the scene as the source).
    inlier_rmse : float
        Root mean square of those inliers' distances (m); inf when there is none.
    converged : bool
        The last round moved the model by less than ``tolerance`` (and the track is not lost).
    iterations : int
        Filter updates run (every start's screening included).
    lost : bool
        The last update found too few points within its gate (the fit failed).
    """

    world_T_part: Array
    covariance: Array
    fitness: float
    inlier_rmse: float
    converged: bool
    iterations: int
    lost: bool


@dataclass
class _Part:
    """One part's model and where its fit stands."""

    points: Array
    normals: Array | None
    pose: Array
    covariance: Array
    previous: Array  # the pose before the last round (convergence)
    estimate: PoseEstimate | None = None
    iterations: int = 0
    # The model's indices by search (`_index`), shared by its trackers, starts and scores.
    indices: dict[tuple[Any, ...], Any] = field(default_factory=dict)


def _index(part: _Part, config: TrackerConfig | None = None) -> Any:
    """The part's model index for trackers of ``config``, built once for all of them (its
    kd-tree, spacing and PCA normals); without ``config`` any of the part's indices (all are
    exact, ties to the lowest model index: the same matches), for the starts' scores and the
    results."""
    if config is None and part.indices:
        return next(iter(part.indices.values()))
    key: tuple[Any, ...] = ("kdtree",)
    if config is not None and config.search != "kdtree":  # reaching the gates, as a tracker's
        key = (config.search, config.grid_cell, max(config.gate, config.tactile_gate))
    if key not in part.indices:
        part.indices[key] = _core.ModelIndex(part.points, *key)
    return part.indices[key]


# A round: every part's tracker for its level (shared across the level's rounds), the
# MultiTracker over them when the parts share one cloud, each part's extra process
# covariance for the round, how many scene points it matches at most (0: all), and its level.
_Round = tuple[list[Tracker], MultiTracker | None, list[Array], int, int]


def _points(x: Any, name: str, minimum: int) -> Array:
    """A checked (N, 3) float64 array of at least ``minimum`` finite points (a copy is not
    needed: the trackers copy what they keep)."""
    arr = as_core_array(x, name)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    if len(arr) < minimum:
        raise ValueError(f"{name} must hold at least {minimum} points, got {len(arr)}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite (it holds NaN or inf)")
    return arr


def _model(model: Any, normals: Any, name: str) -> tuple[Array, Array | None]:
    cloud = as_cloud(model, name)
    points = _points(cloud.points, name, 1)
    given = cloud.normals if normals is None else as_core_array(normals, f"{name}_normals")
    if given is not None and np.shape(given) != points.shape:
        raise ValueError(
            f"{name}_normals must have one normal per model point, shape {points.shape}, "
            f"got {np.shape(given)}"
        )
    return points, given


def _extent(models: Sequence[Array]) -> float:
    return max(float(np.linalg.norm(np.ptp(m, axis=0))) for m in models)


def _pose(x: Any, name: str) -> Array:
    from artreg.robots.types import as_pose  # numpy only

    return as_pose(as_core_array(x, name), name)


def register(
    model: Any,
    scene: Any,
    init: ArrayLike | None = None,
    config: RegistrationConfig = RegistrationConfig(),
    *,
    model_normals: ArrayLike | None = None,
) -> RegistrationResult:
    """Find the pose that puts ``model`` onto ``scene``.

    Parameters
    ----------
    model : array_like (N, 3) or Open3D PointCloud
        The model's points in its own frame (any real dtype; an Open3D cloud, legacy or
        tensor, with its normals if it has them). Never modified.
    scene : array_like (M, 3) or Open3D PointCloud
        The scene's points (world frame), M >= 3: the part's own segment. Points far from
        the model (beyond the gate, 0.2 x extent) are outliers. Never modified.
    init : array_like, shape (4, 4), optional
        Initial guess of ``world_T_part``; default the identity rotation with the model's
        centroid on the scene's.
    config : RegistrationConfig, optional
    model_normals : array_like (N, 3), optional
        Unit normals of the model points (any sign) for the point-to-plane levels, e.g. a
        mesh's; default the cloud's own, else PCA normals of 12 model points.

    Returns
    -------
    RegistrationResult

    Raises
    ------
    TypeError
        An argument is not numbers or an Open3D cloud, or ``config`` is not a
        RegistrationConfig.
    ValueError
        A wrong shape, NaN/inf, fewer than 3 scene points, or an ``init`` that is not a rigid
        motion; the message names the argument.
    """
    points, normals = _model(model, model_normals, "model")
    segment = _points(as_cloud(scene, "scene").points, "scene", 3)
    if init is None:
        start = np.eye(4)
        start[:3, 3] = segment.mean(axis=0) - points.mean(axis=0)
    else:
        start = _pose(init, "init")
    return _fit([(points, normals)], [start], [segment], config)[0]


def register_parts(
    models: Sequence[Any],
    scene: Any,
    inits: Sequence[ArrayLike],
    config: RegistrationConfig = RegistrationConfig(),
    *,
    model_normals: Sequence[ArrayLike | None] | None = None,
) -> list[RegistrationResult]:
    """Fit several parts to one cloud at once (a :class:`~artreg.MultiTracker` shares the
    scene's points among them: each point goes to the part whose model is nearest).

    Parameters
    ----------
    models : sequence of array_like (N_i, 3) or Open3D PointCloud
        Each part's model in its own frame (with normals when an Open3D cloud has them).
    scene : array_like (M, 3) or Open3D PointCloud
        The whole cloud (world frame), M >= 3.
    inits : sequence of (4, 4) array_like
        Each part's initial ``world_T_part``.
    config : RegistrationConfig, optional
        ``starts`` do not apply (a single start per part).
    model_normals : sequence of (N_i, 3) array_like or None, optional
        Each model's normals (see :func:`register`).

    Returns
    -------
    list of RegistrationResult
        One per part; a part's fitness and RMSE count the scene points nearest to it.
    """
    parts, poses = _parts(models, inits, model_normals)
    cloud = _points(as_cloud(scene, "scene").points, "scene", 3)
    return _fit(parts, poses, cloud, config)


def register_segments(
    models: Sequence[Any],
    segments: Sequence[Any],
    inits: Sequence[ArrayLike],
    config: RegistrationConfig = RegistrationConfig(),
    *,
    model_normals: Sequence[ArrayLike | None] | None = None,
) -> list[RegistrationResult]:
    """Fit several parts, each to its own segment: :func:`register` of every part, the parts
    on ``config.threads`` threads side by side.

    Each part's result is the one :func:`register` gives it with the same ``config`` (the
    same ``extent``: by default the largest model's here, the part's own there).

    Parameters
    ----------
    models : sequence of array_like (N_i, 3) or Open3D PointCloud
        Each part's model in its own frame (with normals when an Open3D cloud has them).
    segments : sequence of array_like (M_i, 3) or Open3D PointCloud
        Each part's own scene points (world frame), M_i >= 3.
    inits : sequence of (4, 4) array_like
        Each part's initial ``world_T_part``.
    config : RegistrationConfig, optional
    model_normals : sequence of (N_i, 3) array_like or None, optional
        Each model's normals (see :func:`register`).

    Returns
    -------
    list of RegistrationResult
        One per part, in order.
    """
    parts, poses = _parts(models, inits, model_normals)
    if isinstance(segments, str | bytes) or not isinstance(segments, Sequence):
        raise TypeError(f"segments must be a sequence of clouds, got {type(segments).__name__}")
    if len(segments) != len(parts):
        raise ValueError(
            f"segments must have one cloud per model ({len(parts)}), got {len(segments)}"
        )
    clouds = [
        _points(as_cloud(seg, f"segments[{i}]").points, f"segments[{i}]", 3)
        for i, seg in enumerate(segments)
    ]
    return _fit(parts, poses, clouds, config)


def _parts(
    models: Sequence[Any],
    inits: Sequence[ArrayLike],
    model_normals: Sequence[ArrayLike | None] | None,
) -> tuple[list[tuple[Array, Array | None]], list[Array]]:
    """The checked models (with their normals) and initial poses of several parts."""
    if isinstance(models, str | bytes) or not isinstance(models, Sequence) or not models:
        raise TypeError("models must be a non-empty sequence of model clouds")
    normals = [None] * len(models) if model_normals is None else list(model_normals)
    if len(normals) != len(models):
        raise ValueError(
            f"model_normals must have one entry per model ({len(models)}), got {len(normals)}"
        )
    pairs = enumerate(zip(models, normals, strict=True))
    parts = [_model(m, n, f"models[{i}]") for i, (m, n) in pairs]
    if len(inits) != len(parts):
        raise ValueError(f"inits must have one pose per model ({len(parts)}), got {len(inits)}")
    return parts, [_pose(T, f"inits[{i}]") for i, T in enumerate(inits)]


def _fit(
    models: Sequence[tuple[Array, Array | None]],
    inits: Sequence[Array],
    scene: Array | Sequence[Array],
    config: RegistrationConfig,
) -> list[RegistrationResult]:
    """The annealed fit of every part; ``scene`` is one shared cloud or one segment a part."""
    if not isinstance(config, RegistrationConfig):
        raise TypeError(f"config must be a RegistrationConfig, got {type(config).__name__}")
    shared = isinstance(scene, np.ndarray)
    extent = config.extent or _extent([p for p, _ in models])
    p0 = config.tracker_config(extent).initial_covariance()
    parts = [
        _Part(p, n, T.copy(), p0.copy(), T.copy()) for (p, n), T in zip(models, inits, strict=True)
    ]
    n_starts = 1 + len(config.starts)
    # a budget too small to spend at most half of it on screening keeps the single start
    multistart = (
        n_starts > 1 and not shared and 2 * n_starts * config.screen_rounds <= config.rounds
    )
    rounds = config.rounds - (n_starts - 1) * config.screen_rounds if multistart else config.rounds
    if shared:
        assert isinstance(scene, np.ndarray)
        for trackers, multi, extra, at_most, _ in _schedule(parts, config, extent, rounds, True):
            assert multi is not None  # built for every round when the parts share the cloud
            for part, trk, q in zip(parts, trackers, extra, strict=True):
                trk.reset(part.pose, _symmetric(part.covariance + q))
            seen = _thinned(scene, at_most)
            for part, e in zip(parts, multi.update(seen).estimates, strict=True):
                _advance(part, e)
        return _results(parts, [scene] * len(parts), config, extent, shared=True)
    segments = list(scene)
    threads = _threads(config.threads, len(parts))

    def fit(k: int) -> _Part:
        return _fit_segment(parts[k], segments[k], config, extent, rounds, multistart)

    if threads == 1:
        fitted = [fit(k) for k in range(len(parts))]
    else:  # the filter steps release the GIL; every part has its own trackers
        with ThreadPoolExecutor(threads, thread_name_prefix="artreg-register") as pool:
            fitted = list(pool.map(fit, range(len(parts))))
    return _results(fitted, segments, config, extent, shared=False)


def _threads(threads: int, parts: int) -> int:
    """The threads ``RegistrationConfig.threads`` asks for, for ``parts`` parts."""
    if threads == 0:
        env = os.environ.get("RAYON_NUM_THREADS", "")
        threads = int(env) if env.isdigit() and int(env) > 0 else _cores()
    return max(1, min(threads, parts))


def _cores() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _fit_segment(
    part: _Part,
    segment: Array,
    config: RegistrationConfig,
    extent: float,
    rounds: int,
    multistart: bool,
) -> _Part:
    """One part's fit on its own segment: the starts' screening (``multistart``), then the
    best start's remaining rounds; ``rounds`` are those of one start."""
    schedule = _schedule([part], config, extent, rounds, shared=False)
    settled = config.level_tolerance * extent
    done = 0
    if multistart:
        done = config.screen_rounds
        index = _index(part)
        normals = part.normals if part.normals is not None else index.normals()
        best: tuple[tuple[float, float], _Part] | None = None
        for i, start in enumerate(_starts(part.points, part.pose, config.starts)):
            trial = replace(
                part, pose=start, covariance=part.covariance.copy(), previous=start.copy()
            )
            _run(schedule[:done], 0, segment, trial, settled)
            score = _fit_score(index, normals, segment, trial.pose, extent, config)
            log.debug("start %d: score %s", i, score)
            if best is None or score > best[0]:
                best = (score, trial)
        assert best is not None
        part = best[1]
        part.iterations = (1 + len(config.starts)) * done
    _run(schedule[done:], 0, segment, part, settled)
    return part


def _symmetric(P: Array) -> Array:
    return 0.5 * (P + P.T)


def _advance(part: _Part, e: PoseEstimate) -> None:
    part.previous = part.pose
    part.pose, part.covariance = np.asarray(e.world_T_part), np.asarray(e.covariance)
    part.estimate = e
    part.iterations += 1


def _thinned(scene: Array, at_most: int) -> Array:
    """Every ``ceil(M / at_most)``-th of the ``M`` scene points (all of them for 0)."""
    step = -(-len(scene) // at_most) if at_most > 0 else 1
    return scene[::step] if step > 1 else scene


def _run(schedule: Sequence[_Round], k: int, segment: Array, part: _Part, settled: float) -> None:
    """Part ``k``'s rounds of ``schedule`` on its own segment; a level's remaining rounds are
    skipped once one of them moves the model by less than ``settled`` (RMS, m; 0: never)."""
    skip_level = None
    moments = _moments(part.points) if settled > 0 else None
    for trackers, _, extra, at_most, level in schedule:
        if level == skip_level:
            continue
        trk = trackers[k]
        trk.reset(part.pose, _symmetric(part.covariance + extra[k]))
        _advance(part, trk.update(_thinned(segment, at_most)))
        if moments is not None and _rms_motion_of(moments, part.previous, part.pose) < settled:
            skip_level = level


def _schedule(
    parts: Sequence[_Part], config: RegistrationConfig, extent: float, rounds: int, shared: bool
) -> list[_Round]:
    """The fit round by round: ``rounds`` rounds over the levels, in the three phases.

    A round at factor ``f`` needs ``f^2 Q``; each level's tracker predicts with its own
    factor's ``Q``, so the rest goes into the covariance given to ``reset()``. One tracker
    per part and phase: a level only changes that extra noise, not the tracker.
    """
    levels = max(1, min(config.levels, rounds))
    factors = [config.anneal ** (s / max(levels - 1, 1)) for s in range(levels)]
    per_level = np.diff(np.linspace(0, rounds, levels + 1).round()).astype(int)
    coarse = min(config.coarse_levels, levels)
    polish = min(config.polish_levels, levels - coarse)
    phases: tuple[tuple[bool, Mapping[str, Any], range, int], ...] = (
        (True, config.coarse, range(coarse), config.coarse_points),
        (False, {}, range(coarse, levels - polish), config.plane_points),
        (False, config.polish, range(levels - polish, levels), 0),
    )
    plan: list[_Round] = []
    for is_coarse, overrides, lv, at_most in phases:
        if len(lv) == 0:
            continue
        cap = config.thin_cap_coarse if is_coarse else config.thin_cap
        clip_from = config.thin_coarse_from if is_coarse else 0
        configs, extras = [], []
        for part in parts:
            clip = _thin_clip(part.points, config, extent, cap, overrides) if cap > 0 else np.inf
            f = [min(x, clip) if i >= clip_from else x for i, x in enumerate(factors)]
            configs.append(config.tracker_config(extent, f[-1], overrides))
            q0 = config.tracker_config(extent, overrides=overrides).process_covariance()
            extras.append([(x**2 - f[-1] ** 2) * q0 for x in f])
        trackers = [
            Tracker._from_index(_index(p, c), p.pose, config=c, model_normals=p.normals)
            for p, c in zip(parts, configs, strict=True)
        ]
        multi = MultiTracker(trackers) if shared else None
        plan += [(trackers, multi, [extra[i] for extra in extras], at_most, i) for i in lv]
    return [r for r, n in zip(plan, per_level, strict=True) for _ in range(n)]


def _thin_clip(
    points: Array,
    config: RegistrationConfig,
    extent: float,
    cap: float,
    overrides: Mapping[str, Any],
) -> float:
    """The largest process-noise factor at which the spread a round gives a part's points
    stays within ``cap`` x the part's thickness (its model's extent along its least
    principal axis).

    The spread is ``sqrt(st^2 + (sr r)^2)``, with ``st`` / ``sr`` the translation / rotation
    sigmas and ``r`` the RMS distance of the model points from the part frame's origin (a
    rotation of the right perturbation turns the points about it). On a thin plate (an
    eyeglasses temple, ~1.3 cm thick and ~0.9 m long from its frame's origin) a spread near
    the thickness smears the sigma points' residuals over both faces, and the roll about the
    plate's long axis is then hardly corrected.
    """
    cfg = config.tracker_config(extent, overrides=overrides)
    centred = points - points.mean(axis=0)
    thickness = float(np.ptp(centred @ np.linalg.svd(centred, full_matrices=False)[2][2]))
    reach = float(np.sqrt((points**2).sum(axis=1).mean()))
    spread = float(np.hypot(cfg.process_sigma_translation, cfg.process_sigma_rotation * reach))
    # A single flat sheet (a mesh's back panel) has no other face to smear over; without
    # this its clip would be 0 and so would its process noise (issue 29: Refrigerator_10144).
    if thickness <= 1e-9 * extent:
        return np.inf
    return cap * thickness / spread if spread > 0 else np.inf


def _starts(points: Array, world_T_part: Array, shifts: Sequence[float]) -> list[Array]:
    """The given pose, then the pose shifted along the model's first principal axis (its
    longest direction, from the model alone) by each fraction of the model's length along
    that axis."""
    centred = points - points.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    length = float(np.ptp(centred @ axis))
    out = [world_T_part.copy()]
    for f in shifts:
        T = world_T_part.copy()
        T[:3, 3] += world_T_part[:3, :3] @ (f * length * axis)
        out.append(T)
    return out


def _local(scene: Array, world_T_part: Array) -> Array:
    """Scene points in the part frame."""
    R, t = world_T_part[:3, :3], world_T_part[:3, 3]
    return scene @ R + (-R.T @ t)


def _fit_score(
    index: Any,
    normals: Array,
    segment: Array,
    world_T_part: Array,
    extent: float,
    config: RegistrationConfig,
) -> tuple[float, float]:
    """How well the segment fits the model at a pose, from the two alone: (fraction of
    segment points within ``score_inlier`` x extent of the model along the nearest model
    point's normal and no farther than ``score_reach`` x extent from it; minus their mean
    distance), compared lexicographically after rounding the fraction to 2 digits (so
    near-equal fractions fall to the residual)."""
    local = _local(segment, world_T_part)
    idx, d2 = index.query(local)
    plane = np.abs(np.einsum("ij,ij->i", local - index.points[idx], normals[idx]))
    inlier = (np.sqrt(d2) < config.score_reach * extent) & (plane < config.score_inlier * extent)
    frac = float(inlier.mean())
    resid = float(plane[inlier].mean()) if inlier.any() else np.inf
    return round(frac, 2), -resid


def _results(
    parts: Sequence[_Part],
    scenes: Sequence[Array],
    config: RegistrationConfig,
    extent: float,
    shared: bool,
) -> list[RegistrationResult]:
    """Each part's pose with its fitness, RMSE and convergence."""
    dists = [
        np.sqrt(_index(p).query(_local(s, p.pose))[1]) for p, s in zip(parts, scenes, strict=True)
    ]
    # With a shared cloud each point counts for the part it lies nearest to.
    owner = np.argmin(np.stack(dists), axis=0) if shared else None
    out = []
    for k, (part, d) in enumerate(zip(parts, dists, strict=True)):
        mine = d if owner is None else d[owner == k]
        inliers = mine[mine <= config.inlier_distance * extent]
        moved = _rms_motion(part.points, part.previous, part.pose)
        lost = bool(part.estimate.lost) if part.estimate is not None else False
        out.append(
            RegistrationResult(
                world_T_part=part.pose.copy(),
                covariance=part.covariance.copy(),
                fitness=float(len(inliers) / len(mine)) if len(mine) else 0.0,
                inlier_rmse=float(np.sqrt(np.mean(inliers**2))) if len(inliers) else np.inf,
                converged=bool(moved < config.tolerance * extent and not lost),
                iterations=part.iterations,
                lost=lost,
            )
        )
    return out


def _moments(points: Array) -> tuple[Array, Array]:
    """The mean and the second moment ``mean(p p^T)`` of the points (for ``_rms_motion_of``)."""
    return points.mean(axis=0), points.T @ points / len(points)


def _rms_motion_of(moments: tuple[Array, Array], before: Array, after: Array) -> float:
    """:func:`_rms_motion` from the points' moments: with ``D = before^-1 after = (R, t)``,
    ``mean |(R - I) p + t|^2 = tr(A^T A M) + 2 t . (A c) + |t|^2``, ``A = R - I``."""
    c, M = moments
    delta = np.linalg.solve(before, after)
    A, t = delta[:3, :3] - np.eye(3), delta[:3, 3]
    return float(np.sqrt(max(np.trace(A.T @ A @ M) + 2.0 * t @ (A @ c) + t @ t, 0.0)))


def _rms_motion(points: Array, before: Array, after: Array) -> float:
    """RMS distance the model points moved between two poses."""
    delta = np.linalg.solve(before, after)  # before^-1 after: the motion in the part frame
    moved = points @ (delta[:3, :3] - np.eye(3)).T + delta[:3, 3]
    return float(np.sqrt((moved**2).sum(axis=1).mean()))
