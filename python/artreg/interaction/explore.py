"""Exploration trials in the simulated world: random pairs, explored, scored against the truth.

The trial runner behind ``artreg explore`` (it builds simulated worlds, so it may import
``artreg.sim``; see tests/test_import_layers.py). Each trial draws a random pair of parts (the
paper's shapes, random sizes, two colours), a random placement and yaw, and the requested
joint; it segments the first frame, then runs :func:`~artreg.interaction.session.explore_pair`
with the simulated arms and pads, and scores the result against the simulator's joint:
type, axis direction error and pivot error (distance between the estimated and true axis
lines, revolute joints).

Two observers give the parts' poses: ``"tracker"`` (segmentation and the ArtReg tracker on
the wrist camera's frames, the real pipeline) and ``"groundtruth"`` (the simulator's link
poses with tracker-like noise added: a stand-in that isolates the policy and the joint fit
from tracking errors).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import se3, viz
from artreg.interaction.actions import ActionConfig, PartBox
from artreg.interaction.joints import axis_angle_error, line_distance
from artreg.interaction.session import ExplorationResult, explore_pair

__all__ = ["TRUE_TYPES", "GroundTruthObserver", "TrackerObserver", "run_trial", "run_trials"]

Array = NDArray[np.float64]
#: The sim's joint names and the joint type each one is.
TRUE_TYPES = {
    "rigid": "rigid",
    "revolute": "revolute",
    "revolute-top": "revolute",
    "prismatic": "prismatic",
}
_SHAPES = ("cube", "cuboid", "oval", "butter", "sine", "triangle")
_COLOURS = ("red", "green", "blue", "yellow", "orange", "purple")
#: Tracked frames per 10 cm push: ~1.7 cm of motion between frames, within the gate.
PUSH_SEGMENTS = 6
#: The actions of a trial (and of the demo's exploration stage): tracked pushes, and
#: free-space travel to and from actions (straight tool lines from the camera arm's high view
#: fail at the reach limit and blocked hold-pulls).
EXPLORE_CONFIG = ActionConfig(segments=PUSH_SEGMENTS, free_travel=True)
#: The wrist camera's eye for the trials (looking at the origin; the image's up is -y):
#: lower and further out than the world's default view (eye (0, 0.25, 0.62)), so a base under
#: a lid shows more of its side face. From the default view at 320x240 a 5 cm cube base
#: under a 10-16 cm lid showed 25-51 pixels, under perception's ``min_part_points``, and the
#: first frame segmented into one part (revolute-top seeds 12 and 19); from this eye seed 19
#: segments, seed 12 does not. From lower still (eye (0, 0.38, 0.52)) both segment, but the
#: camera arm, which holds in hold-pulls, then blocked prismatic seed 6's one good pull.
TRIAL_EYE = (0.0, 0.32, 0.56)
#: The tracker's pose noise per part at a view at rest (one sigma per coordinate: 2 mm, 2
#: degrees), for the joint estimate's uncertainty. Its errors against the simulator at the
#: views at rest of revolute / revolute-top trials (seeds 0-19, 374 part-views) are heavy
#: tailed: median 0.5 degree and 0.8 mm, 90th percentile 4-20 degrees and 6-18 mm (a
#: symmetric part tracked turned, a base under a lid); 2 mm and 2 degrees lie between.
TRACKER_NOISE = np.r_[np.full(3, 2e-3), np.full(3, np.radians(2.0))]
#: One-sigma target of a trial's hinge estimate: issue 7's pivot target, 1 cm; above it the
#: hinge is turned further while the budget lasts. The axis is not checked: under this
#: isotropic noise (2 degrees of tilt too) its uncertainty comes out at 2-8 degrees where the
#: tracked axes of parts standing on the table were off by 0.1-1.3 (side hinges, seeds 0-19).
JOINT_TARGETS = (None, 0.01)
#: A slide shown by one pull is pulled once more when its axis sd (`estimate_joint` with
#: TRACKER_NOISE) is above this. From one slid view the sd says little (the jackknife leaves
#: the slide out): 9.7-39.7 degrees at prismatic seeds 0-18, whose axes were 0.1-4.2 off, and
#: 52 at seed 19 (8.0 off; its second pull, forced: 4.8 off, sd 5.3). Chosen on those seeds,
#: between 39.7 and 52 (45 degrees): it flags the worst fit only, not a 2-degree target that
#: every single pull misses (one more action on every trial).
SLIDE_TARGET = float(np.radians(45.0))
#: Stand-in tracking noise (one sigma per coordinate): 1 mm, 0.5 degree.
GT_NOISE = np.r_[np.full(3, 1e-3), np.full(3, np.radians(0.5))]


def _random_part(rng: np.random.Generator, colour: str) -> Any:
    from artreg.sim import ObjectSpec

    shape = str(rng.choice(_SHAPES))
    if shape == "cube":
        s = float(rng.uniform(0.05, 0.07))
        return ObjectSpec("cube", (s, s, s), colour)
    size = (
        float(rng.uniform(0.10, 0.16)),
        float(rng.uniform(0.05, 0.08)),
        float(rng.uniform(0.04, 0.055)),
    )
    return ObjectSpec(shape, size, colour)  # type: ignore[arg-type]


def random_pair(rng: np.random.Generator, joint: str) -> tuple[Any, Array]:
    """A random pair spec with `joint` and a random base pose on the table."""
    from artreg.sim import PairSpec

    c1, c2 = rng.choice(len(_COLOURS), size=2, replace=False)
    first = _random_part(rng, _COLOURS[c1])
    second = _random_part(rng, _COLOURS[c2])
    gap = 0.0 if joint == "revolute-top" else float(rng.uniform(0.0, 0.006))
    top = _stable_top_offset(first, second) if joint == "revolute-top" else None
    spec = PairSpec(first, second, joint=joint, gap=gap, top_offset=top)  # type: ignore[arg-type]
    yaw = float(rng.uniform(-np.pi, np.pi))
    centre, _ = spec.placement()
    # Put the pair's middle near the table centre, whatever its yaw.
    mid = np.array([centre[0] / 2, 0.0])
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s], [s, c]])
    xy = rng.uniform(-0.05, 0.05, 2) - Rz @ mid
    T = np.eye(4)
    T[:2, :2] = Rz
    T[:2, 3] = xy
    T[2, 3] = first.dims[2] / 2
    return spec, T


def _footprint_centroid(spec: Any) -> tuple[Array, float]:
    """Centroid (x, y) of a part's footprint in its frame, and its mass (kg)."""
    from artreg.sim.objects import DENSITY_KG_M3

    x, lo, hi = spec.profile()
    area = np.trapezoid(hi - lo, x)
    cx = np.trapezoid(x * (hi - lo), x) / area
    cy = np.trapezoid((hi**2 - lo**2) / 2, x) / area
    return np.array([cx, cy]), DENSITY_KG_M3 * spec.volume()


#: A stacked pair's centre of mass stays this far inside the base part's footprint (m).
STACK_MARGIN = 0.015


def _stable_top_offset(first: Any, second: Any, step: float = 0.005) -> float:
    """Where the top part's centre goes along the base's length: over the base's +x end (the
    default layout) unless the pair's centre of mass would then be within `STACK_MARGIN` of
    the base footprint's edge (a heavy lid over a triangle's tip tips the pair over while it
    settles); then inwards in `step`s until it is not."""
    x, lo, hi = first.profile()
    c1, m1 = _footprint_centroid(first)
    c2, m2 = _footprint_centroid(second)
    half = first.dims[0] / 2
    offset = half
    while offset > -half:
        com = (m1 * c1 + m2 * (c2 + np.array([offset, 0.0]))) / (m1 + m2)
        ok = abs(com[0]) <= half - STACK_MARGIN
        ok &= (
            np.interp(com[0], x, lo) + STACK_MARGIN
            <= com[1]
            <= np.interp(com[0], x, hi) - STACK_MARGIN
        )
        if ok:
            break
        offset -= step
    return float(offset)


#: A part's box whose minor axis is further than this from the vertical (deg) is rebuilt
#: upright (:func:`part_box`).
MAX_BOX_TILT = 30.0


def part_box(part: Any) -> PartBox:
    """The box actions are planned from: the segment's OBB, or, when that OBB is tilted
    (its minor axis more than `MAX_BOX_TILT` from the vertical), an upright box around the
    segment's points standing on the table (z = 0).

    A part resting on the table has a vertical minor axis. Seen mostly from the side -- a
    base whose top is hidden under a lid shows a strip of side face -- the points' principal
    axes tilt with that face, and the OBB's footprint is not the part's: pushes planned on it
    came down onto the lid. The upright box takes the points' horizontal principal axes and
    spans them and the height from the table to their top.
    """
    box = PartBox.from_part(part)
    vz = box.axis(2)
    if abs(vz[2]) >= np.cos(np.radians(MAX_BOX_TILT)):
        return box
    pts = np.asarray(part.points, dtype=np.float64)
    xy = pts[:, :2] - pts[:, :2].mean(axis=0)
    _, _, Vt = np.linalg.svd(xy, full_matrices=False)
    vx = np.r_[Vt[0], 0.0]
    vy = np.r_[-Vt[0][1], Vt[0][0], 0.0]
    u, v = pts @ vx, pts @ vy
    top = float(pts[:, 2].max())
    T = np.eye(4)
    T[:3, :3] = np.column_stack([vx, vy, [0.0, 0.0, 1.0]])
    T[:3, 3] = ((u.max() + u.min()) / 2) * vx + ((v.max() + v.min()) / 2) * vy
    T[2, 3] = top / 2
    return PartBox(T, np.array([u.max() - u.min(), v.max() - v.min(), top]), top)


#: A first frame segmented into one part is split in two by colour when its points fall into
#: two chromaticity clusters at least this far apart (each of at least perception's
#: ``min_part_points``). The pairs' two colours and a one-colour segment's two clusters, as
#: ``benches/bench_first_view.py`` reports them: 0.15-0.93 apart (orange and yellow the
#: nearest) and 0.003-0.004 (revolute-top seeds 40-79).
COLOUR_SPLIT = 0.08


def colour_clusters(colors: Array) -> tuple[NDArray[np.intp], float]:
    """Two chromaticity clusters of `colors` (2-means, started at the extremes along the
    principal direction): each point's cluster (0 or 1) and the clusters' distance."""
    chroma = _chroma(colors)
    centred = chroma - chroma.mean(axis=0)
    along = centred @ np.linalg.svd(centred, full_matrices=False)[2][0]
    centres = chroma[[along.argmin(), along.argmax()]]
    for _ in range(20):
        label = np.linalg.norm(chroma[:, None] - centres[None], axis=2).argmin(axis=1)
        if np.bincount(label, minlength=2).min() == 0:
            break
        centres = np.array([chroma[label == k].mean(axis=0) for k in (0, 1)])
    return label, float(np.linalg.norm(centres[0] - centres[1]))


def _split_by_colour(part: Any, min_points: int) -> list[Any]:
    """`part` as two parts, one per chromaticity cluster (:func:`colour_clusters`), or
    ``[part]`` when the clusters are nearer than `COLOUR_SPLIT` or one has fewer than
    `min_points` points.

    Perception merges a region into its neighbour across a colour edge when the two colours
    are near (a strip of orange base under a yellow lid: revolute-top seeds 55 and 74); the
    trials' pairs have two colours, and the observer tells the parts apart by colour anyway.
    """
    from artreg.perception.segment import build_parts

    label, distance = colour_clusters(part.colors)
    if distance < COLOUR_SPLIT or np.bincount(label, minlength=2).min() < min_points:
        return [part]
    # The trials' table is level: its normal is the world's vertical.
    return build_parts(part.points, part.colors, part.pixels, label, np.array([0.0, 0.0, 1.0]))


def _segment_first(world: Any) -> tuple[list[Any], Any]:
    """The segments of a new frame, at least two (the pair's parts first), and the frame."""
    from artreg.perception import segment
    from artreg.perception.segment import SegmentationConfig

    frame = world.camera.capture()
    parts = segment(frame, [a.state() for a in world.arms.values()])
    if len(parts) == 1:
        parts = _split_by_colour(parts[0], SegmentationConfig().min_part_points)
    if len(parts) < 2:
        raise RuntimeError(f"segmentation found {len(parts)} part(s), not 2")
    return parts, frame


class GroundTruthObserver:
    """Stand-in observer: the simulator's link poses with tracker-like noise.

    The parts and their boxes still come from segmenting the first frame; each part's frame
    is then carried by its link's true motion, plus Gaussian noise (`noise`, per coordinate,
    right-perturbation) per frame.
    """

    def __init__(self, world: Any, obj: Any, rng: np.random.Generator, noise: Array = GT_NOISE):
        self.world, self.obj, self.rng, self.noise = world, obj, rng, noise
        self.links: list[int] = []
        self.link_T_part: list[Array] = []

    def start(self) -> list[PartBox]:
        segments, frame = _segment_first(self.world)
        parts = segments[:2]
        poses = self.obj.link_poses()
        self.links = [_majority_link(frame, p) for p in parts]
        self.link_T_part = [
            se3.inverse(poses[k]) @ p.world_T_part for k, p in zip(self.links, parts, strict=True)
        ]
        return [part_box(p) for p in parts]

    def track(self, motions: Sequence[Array] = ()) -> list[Array]:
        poses = self.obj.link_poses()
        out = []
        for k, T in zip(self.links, self.link_T_part, strict=True):
            P = poses[k] @ T
            U, _, Vt = np.linalg.svd(P[:3, :3])  # pybullet's rotations are orthonormal to 1e-6
            P[:3, :3] = U @ Vt
            out.append(se3.plus(P, self.rng.normal(size=6) * self.noise))
        return out


def _fractions(motion: Array, step: float) -> list[Array]:
    """`motion` and, if it is longer than `step`, the shorter motions along it every `step`."""
    xi = se3.log(motion)
    n = int(np.ceil(np.linalg.norm(xi[:3]) / step))
    return [se3.exp(xi * k / n) for k in range(1, n)] + [motion] if n > 1 else [motion]


def _relative(poses: Sequence[Array]) -> Array:
    """``part1_T_part2`` from the two parts' poses."""
    return se3.inverse(poses[0]) @ poses[1]


def _majority_link(frame: Any, part: Any) -> int:
    ids = frame.link_ids[part.pixels[:, 0], part.pixels[:, 1]]
    return int(np.bincount(ids + 1).argmax()) - 1


def _tilt_only(D: Array) -> Array:
    """The smallest rotation taking the vertical where rotation `D` takes it (no yaw)."""
    z = D[:, 2]
    axis = np.cross([0.0, 0.0, 1.0], z)
    n = np.linalg.norm(axis)
    if n < 1e-12:
        return np.eye(3)
    angle = np.arctan2(n, z[2])
    return se3.exp(np.r_[0.0, 0.0, 0.0, axis / n * angle])[:3, :3]


class TrackerObserver:
    """The real pipeline: segment each wrist-camera frame, track every part with ArtReg.

    The two parts have different colours (so do the paper's pairs), and each frame's
    segmented points (robot bodies removed) are given to the part whose colour they are
    nearer in chromaticity, point by point -- so a segment that merges the two parts is split
    between them, and a tracker never latches onto its neighbour. Each part's tracker is then
    updated with its own points, plus the tactile contact points nearest its model. A part's
    model is made the same way: the first frame's segmented points of its colour, plus what
    the other frames of that view at the start (`START_FRAMES` in all) show of it that those
    lack.

    Before the update every part tries candidate starts besides its last pose: the commanded
    motion in 1 cm steps (a pull or a push step outruns the 2 cm gate, and may have carried
    the part only part of the way), the shift of its points' centroid since the last frame
    (however the part moved), and small turns and shifts about its centre (a pushed part
    turns; at rest, more and larger ones, to climb out of a local minimum the push left it
    in); a start replaces the last pose only when its trial update fits clearly better
    (inlier fraction minus mean residual over the gate, by `MARGIN`). At a view at rest a
    part whose points are surface its model never saw, uncovered where the part stayed, goes
    back to its old pose (:meth:`_uncovered`); views at rest then get the simplest
    explanation that fits as well (:meth:`_simplest`).

    Lost and found: a frame *explains* a part when the part has at least `MIN_POINTS` points
    of its own and the best start fits them with an inlier fraction of at least the tracker's
    ``min_inlier_fraction``. An unexplained frame leaves the part where it was (predicted, the
    search's trial updates undone); after the tracker's ``lost_after`` unexplained frames in a
    row the part is flagged in :attr:`lost`, and the first explained frame clears the flag.
    (The search resets the trackers every frame, so their own ``lost`` flags never trip.)
    """

    #: Turns (deg) and shifts (m) tried about a part's centre, while moving and at rest.
    MOVING = ((0.0, -8.0, 8.0), (0.0,))
    AT_REST = ((0.0, -4.0, 4.0, -10.0, 10.0, -20.0, 20.0), (0.0, -0.01, 0.01))
    #: How much better (inlier fraction minus residual over gate) a start must fit than the
    #: last pose (tried first) to replace it: near-ties keep the track where it was.
    MARGIN = 0.01
    #: A simpler hypothesis of a view at rest is kept when its fit (mean truncated distance)
    #: is at most this fraction worse than the tracked poses' (see :meth:`_simplest`).
    FIT_MARGIN = 0.1
    #: A part's old pose fits its points "as well" as its tracked pose with this much
    #: slack (m) besides `FIT_MARGIN` (see :meth:`_stayed`).
    STILL_SLACK = 2e-4
    #: A part tracked tilted further than this from its start (deg) is stood up again
    #: (see :meth:`_upright`). Upright parts are tracked within 0.1-1.3 degrees of the
    #: vertical (side hinges, seeds 0-19); a part left tilted beyond issue 7's 5-degree
    #: axis target can put the hinge's axis off it: revolute-top seed 12's base, tracked
    #: 9.8 degrees tilted at two views, put the axis 7.6 degrees off. Set between that and
    #: seed 11's lid, tracked 7.7 degrees tilted once (at 5 degrees it was stood up, and
    #: the trial's later actions tipped the pair over); 10 before.
    MAX_TILT = 8.0
    #: A part tracked tipped by at most this (deg), fitting clearly better than upright, is
    #: tipped indeed: a pushed pair leaning over (see :meth:`_upright`); beyond it lie the
    #: 60-120 degree rolls of a mostly hidden part's one-view model.
    MAX_TIP = 45.0
    #: A hypothesis of a view at rest must also fit each part's own points within twice
    #: `FIT_MARGIN` plus this (m) of its tracked pose's fit (see :meth:`_simplest`).
    PART_SLACK = 5e-4
    #: A hypothesis that carries a part more than this far (deg, m) from its pose at the last
    #: view at rest is a different explanation from "it stayed" (see :meth:`_carried_off`).
    CARRIED_TURN = 1.0
    CARRIED_SHIFT = 2e-3
    #: Fewer points than this give a part no update (it is predicted).
    MIN_POINTS = 20
    #: A view at rest whose points lie farther than this (m, mean truncated distance,
    #: :meth:`_fit`) from the parts' models at their tracked poses is not explained (see
    #: :meth:`explains_view`).
    UNEXPLAINED_FIT = 0.006
    #: Model points this close below the highest are the top face (m), and a top face
    #: whose sides differ by less than `SQUARE` (m) is square (see :meth:`look_alikes`).
    TOP_BAND = 0.005
    SQUARE = 0.01
    #: A point is covered in a depth image when the surface seen at its pixel is this much
    #: (m) nearer; a part is taken as covered when this fraction of its points in the image
    #: are (see :meth:`_uncovered`).
    HIDDEN_DEPTH = 0.01
    HIDDEN = 0.8
    #: Frames captured at the start view. A part's model is its points of the first (split
    #: by colour, as tracked frames are) plus the points of the others farther than
    #: `NEW_SURFACE` (m) from it: a face seen edge-on segments in some frames and not others
    #: (depth noise), and a tracked frame showing a face the model lacks pulls the model
    #: onto it (revolute-top seed 14: 3.4 degrees, 7 mm at a view where nothing had moved).
    START_FRAMES = 3
    NEW_SURFACE = 0.004
    #: A point with a point of the other part's first frame this near (m) horizontally,
    #: higher by `HIDDEN_DEPTH`, lay under it (see :meth:`_seen_first`).
    UNDER = 0.005

    def __init__(self, world: Any, obj: Any, sensors: Sequence[Any] = ()) -> None:
        self.world, self.obj, self.sensors = world, obj, list(sensors)
        self.trackers: list[Any] = []
        self.links: list[int] = []
        self.failed_frames = 0  # frames the segmentation raised on (counted, then predicted)
        self._refs: list[Array] = []  # relative poses at the start and before the last action
        self._rest: list[Array] = []  # the poses at the last view at rest
        self._moving = False
        self._moving_frames = 0  # frames in motion in the last action
        self._centroids: list[Array | None] = []
        self.fits: list[dict[str, Any]] = []  # per view at rest: the hypotheses' fits
        self._misses: list[int] = []  # unexplained frames in a row, per part
        self.rest_fits: list[float] = []  # per view at rest with points: its fit (:meth:`_fit`)
        self._resting: int | None = None  # the part resting on the other (:meth:`resting_part`)

    def start(self) -> list[PartBox]:
        from scipy.spatial import cKDTree

        segments, frame = _segment_first(self.world)
        parts = segments[:2]
        self._first, self._frame = frame, frame  # the frame the models are made from; the last
        self.links = [_majority_link(frame, p) for p in parts]
        self._colours = np.array([np.median(_chroma(p.colors), axis=0) for p in parts])
        # The models' points are given to the parts as every tracked frame's are: by colour.
        clouds = self._split(segments, step=1)
        for _ in range(self.START_FRAMES - 1):
            captured = self._capture()
            if captured is None:
                continue
            for i, pts in enumerate(self._split(captured[1], step=1)):
                if len(pts):
                    far = cKDTree(clouds[i]).query(pts)[0] > self.NEW_SURFACE
                    clouds[i] = np.concatenate([clouds[i], pts[far]])
        self._frame = self._first
        self._first_seen = [(cKDTree(c[:, :2]), c[:, 2]) for c in clouds]
        self.trackers = [self._model(i, c) for i, c in enumerate(clouds)]
        self._models = [t.model_points for t in self.trackers]
        self._trees = [cKDTree(m) for m in self._models]
        self._centroids = [p.points.mean(axis=0) for p in parts]
        self._misses = [0] * len(parts)
        self._starts = [t.world_T_part for t in self.trackers]
        self._resting = _resting_part(clouds)
        return [part_box(p) for p in parts]

    def look_alikes(self) -> list[Array]:
        """Per part, the part-frame transforms (identity first) to poses its one-view model
        fits as well as the true one: turns about the vertical through its top face's centre,
        by 180 degrees, and by 90 and 270 too when the top face is square (a cube).

        Read off the model at its start pose (its vertical is fixed in the part frame while
        the part stands on the table); a 1 cm difference in the top face's sides is square.
        """
        out = []
        for model, T in zip(self._models, self._starts, strict=True):
            world = model @ T[:3, :3].T + T[:3, 3]
            top = world[world[:, 2] > world[:, 2].max() - self.TOP_BAND]
            lo, hi = top[:, :2].min(axis=0), top[:, :2].max(axis=0)
            centre = np.r_[(lo + hi) / 2, 0.0]
            square = abs((hi - lo)[0] - (hi - lo)[1]) < self.SQUARE
            alts = [np.eye(4)]
            for deg in (90.0, 180.0, 270.0) if square else (180.0,):
                W = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, np.radians(deg)])
                W[:3, 3] = centre - W[:3, :3] @ centre
                alts.append(se3.inverse(T) @ W @ T)
            out.append(np.array(alts))
        return out

    def resting_part(self) -> int | None:
        """The part that rests on the other at the start (a lid on its base), or None for
        parts side by side (see :func:`_resting_part`)."""
        return self._resting

    def explains_view(self) -> bool:
        """Whether the parts' models, at their tracked poses, explain the last view at rest:
        its points lie within `UNEXPLAINED_FIT` of them on average (:meth:`_fit`).

        Over 40 seeds a class (stacked 120), every view at rest of a pair left standing fits
        within 4.5 mm (stacked; side hinges 2.5, slides 2.3, rigid pairs 1.9), and each of the
        six pairs knocked over fits 8.0 mm or worse from the view after the push that tipped
        it: its models, tracked upright (:meth:`_upright`), no longer look like it
        (``benches/bench_interaction.py`` prints both). True before any view at rest, and
        for a view without points.
        """
        return not self.rest_fits or self.rest_fits[-1] <= self.UNEXPLAINED_FIT

    @property
    def lost(self) -> list[bool]:
        """Per part: its last ``lost_after`` frames in a row did not explain it (class doc)."""
        return [m >= t.config.lost_after for m, t in zip(self._misses, self.trackers, strict=True)]

    def _capture(self) -> tuple[Any, list[Any]] | None:
        """A new frame and its segments (robot bodies removed), or None if segmentation fails."""
        from artreg.perception import segment

        frame = self.world.camera.capture()
        self._frame = frame
        try:
            return frame, segment(frame, [a.state() for a in self.world.arms.values()])
        except (IndexError, ValueError):
            # Seen while perception was being revised; a frame lost is a frame predicted.
            self.failed_frames += 1
            return None

    def _split(self, parts: Sequence[Any], step: int) -> list[Array]:
        """Every `step`-th point of the segments, given to the part nearer in chromaticity."""
        if not parts:
            return [np.zeros((0, 3)) for _ in self._colours]
        points = np.concatenate([p.points[::step] for p in parts])
        chroma = _chroma(np.concatenate([p.colors[::step] for p in parts]))
        d = np.linalg.norm(chroma[:, None, :] - self._colours[None, :, :], axis=2)
        owner = d.argmin(axis=1)
        return [points[owner == i] for i in range(len(self._colours))]

    def _scene(self) -> tuple[list[Array], Array | None]:
        """Each part's points of a new frame (by colour), and the tactile contact points."""
        captured = self._capture()
        if captured is None:
            return [], None
        frame, parts = captured
        viz.active().frame(frame, parts, self.sensors)  # a no-op unless --viz rerun
        touch = [s.read().contact_points() for s in self.sensors]
        pts = np.concatenate(touch) if touch else np.zeros((0, 3))
        if not parts:
            return [], (pts if len(pts) else None)
        return self._split(parts, step=2), (pts if len(pts) else None)

    @staticmethod
    def _local(P: Array, turns: Sequence[float], shifts: Sequence[float]) -> list[Array]:
        """World-frame motions turning about P's vertical through its origin and shifting."""
        out = []
        for deg in turns:
            R = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, np.radians(deg)])
            M = np.eye(4)
            M[:3, :3] = R[:3, :3]
            M[:3, 3] = P[:3, 3] - R[:3, :3] @ P[:3, 3]
            for dx in shifts:
                for dy in shifts if dx == 0 else (0.0,):
                    S = np.eye(4)
                    S[:2, 3] = dx, dy
                    out.append(S @ M)
        return out

    def _touch(self, touch: Array | None, i: int) -> Array | None:
        """The tactile points nearer part `i`'s model (at its current pose) than the other's."""
        if touch is None:
            return None
        d = [
            tree.query((touch - T[:3, 3]) @ T[:3, :3])[0]
            for tree, T in zip(self._trees, (t.world_T_part for t in self.trackers), strict=True)
        ]
        mine = touch[d[i] <= d[1 - i]]
        return mine if len(mine) else None

    def track(self, motions: Sequence[Array] = ()) -> list[Array]:
        segs, touch = self._scene()
        segs = [self._seen_first(i, pts) for i, pts in enumerate(segs)]
        turns, shifts = self.AT_REST if not motions else self.MOVING
        # A motion longer than the gate (a 5 cm pull) may have carried a part only part of
        # the way (a dragged pair, a slipping grasp): try it in 1 cm steps.
        gate = self.trackers[0].config.gate
        steps = [f for M in motions for f in _fractions(M, gate / 2)]
        out = []
        for i, t in enumerate(self.trackers):
            own = segs[i] if segs else np.zeros((0, 3))
            if len(own) < self.MIN_POINTS:
                self._misses[i] += 1
                t.predict()
                out.append(t.world_T_part)
                continue
            P, C = t.world_T_part, t.covariance
            moves = [np.eye(4), *steps]
            last = self._centroids[i]
            centre = own.mean(axis=0)
            if last is not None:
                shift = np.eye(4)
                shift[:2, 3] = (centre - last)[:2]
                if np.linalg.norm(shift[:2, 3]) > gate / 4:
                    moves.append(shift)
            self._centroids[i] = centre
            best, best_score, best_inliers = P, -np.inf, 0.0
            for M in moves:
                for L in self._local(M @ P, turns, shifts):
                    start = L @ M @ P
                    t.reset(start, t.config.initial_covariance())
                    t.update(own)
                    est = t.update(own)
                    score = est.inlier_fraction - est.mean_residual / gate
                    if score > best_score + (self.MARGIN if best_score > -np.inf else 0.0):
                        best, best_score, best_inliers = start, score, est.inlier_fraction
            if best_inliers < t.config.min_inlier_fraction:
                # No start explains these points (the part is gone, or they are not its
                # own): stay where it was, as a frame without points would.
                self._misses[i] += 1
                t.reset(P, C)
                t.predict()
                out.append(t.world_T_part)
                continue
            self._misses[i] = 0
            t.reset(best, C if best is P else t.config.initial_covariance())
            out.append(t.update(own, self._touch(touch, i)).world_T_part)
        viz.active().parts(out, [t.covariance for t in self.trackers])
        if motions:
            if not self._moving:  # an action starts: the last view at rest is its "before"
                self._moving = True
                self._refs = [self._refs[0], _relative(self._rest)]
                self._moving_frames = 0
            self._moving_frames += 1
            return out
        self._moving = False
        if segs and len(self._rest) == len(out):
            out = self._uncovered(out, segs)
        if segs and self._refs:
            upright = self._upright(out, segs)
            if upright is not out:
                for t, T in zip(self.trackers, upright, strict=True):
                    t.reset(T, t.covariance)
                out = upright
        if not self._refs:
            self._refs = [_relative(out)]
        elif segs:
            # One frame in motion: a hold-pull (the camera rides on the holding arm, so
            # nothing is seen during it), the action that slides a prismatic pair; a push
            # (seen throughout) moves such a pair as one, across its slide.
            chosen = self._simplest(out, segs, slide=self._moving_frames <= 1)
            if chosen is not out:
                for t, T in zip(self.trackers, chosen, strict=True):
                    t.reset(T, t.covariance)
                out = chosen
        self._rest = out
        if segs and sum(len(p) for p in segs):
            self.rest_fits.append(self._fit(out, segs))
        return out

    def _seen_first(self, i: int, pts: Array) -> Array:
        """Part `i`'s points but those under the other part at the start, hidden by it in
        the first frame (the one the models are made from); all of them when fewer than
        `MIN_POINTS` would be left.

        Surface a model never saw (a base's top under the lid at the start, uncovered when
        the lid turns) has no model points to match: fitted anyway, it pulls the part's pose
        until some model surface covers it -- a base tracked 16-102 degrees off (revolute-top
        seeds 28, 44, 46, 55, 77). Only surface under the other part is left out: side by
        side, a part that slid shows surface the other hid from the camera's slant in the
        first frame where its model did see some (leaving out every point the first frame
        hid, prismatic seeds 0-39 had axes 1.30 / 4.07 degrees off, mean / max, and one type
        wrong; leaving out those under the other part, 1.08 / 3.42 and none wrong).
        """
        if len(pts) < self.MIN_POINTS:
            return pts
        out = ~self._under_other(i, pts)
        return pts[out] if out.sum() >= self.MIN_POINTS else pts

    def _under_other(self, i: int, pts: Array) -> NDArray[np.bool_]:
        """Which world points of part `i` lay under the other part at the start: hidden
        in the first frame, with a point of the other part's first frames within `UNDER`
        horizontally and higher by `HIDDEN_DEPTH`."""
        tree, z = self._first_seen[1 - i]
        d, idx = tree.query(pts[:, :2], distance_upper_bound=self.UNDER)
        above = d < self.UNDER
        above[above] = z[idx[above]] > pts[above, 2] + self.HIDDEN_DEPTH
        if above.any():
            above &= _hidden_in(self._first, pts, self.HIDDEN_DEPTH)[1]
        return above

    def _model(self, i: int, cloud: Array) -> Any:
        """Part `i`'s tracker, its model `cloud` (world, the start frames' points of it)
        with its outline extruded down to the table, less the extruded points that lie under
        the other part (:meth:`_under_other`).

        The extrusion makes the side faces tactile contacts touch. Under the other part it
        makes walls that are not there: a lid's walls run on down through its base, and
        along the edge of a lid that hides the base's top the base gets a wall across it,
        which the base's top, uncovered when the lid turns, cannot fit (revolute-top seed
        23: the base tracked 34.6 degrees off after the lid turned 81).
        """
        from artreg import Tracker

        t = Tracker.from_segment(cloud, support_height=0.0)
        T, model = t.world_T_part, t.model_points
        keep = ~self._under_other(i, model @ T[:3, :3].T + T[:3, 3])
        if keep.all() or keep.sum() < self.MIN_POINTS:
            return t
        return Tracker(model[keep], T)

    def _uncovered(self, poses: list[Array], segs: Sequence[Array]) -> list[Array]:
        """Each part at its pose of the last view at rest where its points are surface its
        model never saw, uncovered while the surface it did see got covered.

        A part's model is what the start frames saw of it. A base under a lid is seen as a
        strip of side face; when the lid turns on its pin it covers that strip and uncovers
        another stretch of the base, centimetres from any model point (revolute-top seed 10:
        none of the base's 92 points within the gate of its 45-point model where it stayed). The
        tracker then slides the model onto the new points (68 mm off), and the hinge fit
        sees a base that moved. Three tests, all on the depth images, say "it stayed and
        the view of it changed": at the old pose (1) fewer than ``min_inlier_fraction`` of
        the part's points are within the gate of its model; (2) at least `HIDDEN` of its
        model points that fall in the image lie behind the surface seen now (by
        `HIDDEN_DEPTH`: something nearer covers them); and (3) at least `HIDDEN` of its
        points, carried by the old pose into the first frame, lay behind the surface seen
        there (covered then, so the model could not have them). A part that moved leaves
        its old place open to the camera, failing (2).
        """
        cfg = self.trackers[0].config
        out = list(poses)
        for i, (T, old, pts) in enumerate(zip(poses, self._rest, segs, strict=True)):
            if len(pts) < self.MIN_POINTS or T is old:
                continue
            local = (pts - old[:3, 3]) @ old[:3, :3]
            inliers = float(np.mean(self._trees[i].query(local)[0] < cfg.gate))
            if inliers >= cfg.min_inlier_fraction:
                continue
            S = self._starts[i]
            model_now = self._models[i] @ old[:3, :3].T + old[:3, 3]
            seen_first = local @ S[:3, :3].T + S[:3, 3]
            if (
                _covered(self._frame, model_now, self.HIDDEN_DEPTH) >= self.HIDDEN
                and _covered(self._first, seen_first, self.HIDDEN_DEPTH) >= self.HIDDEN
            ):
                out[i] = old
                self.trackers[i].reset(old, self.trackers[i].covariance)
        return out

    def _fit(self, poses: Sequence[Array], segs: Sequence[Array]) -> float:
        """Mean distance of each part's points to its model, truncated at the gate."""
        gate = self.trackers[0].config.gate
        d = [
            np.minimum(tree.query((pts - T[:3, 3]) @ T[:3, :3], distance_upper_bound=gate)[0], gate)
            for tree, T, pts in zip(self._trees, poses, segs, strict=True)
        ]
        return float(np.concatenate(d).mean())

    def _part_fit(self, i: int, T: Array, pts: Array) -> float:
        """Mean distance of part `i`'s points to its model at pose `T`, truncated at the gate."""
        if not len(pts):
            return 0.0
        gate = self.trackers[0].config.gate
        d = self._trees[i].query((pts - T[:3, 3]) @ T[:3, :3], distance_upper_bound=gate)[0]
        return float(np.minimum(d, gate).mean())

    def _upright(self, poses: list[Array], segs: Sequence[Array]) -> list[Array]:
        """Parts tracked tilted by more than `MAX_TILT` from their start, stood up again --
        on the table, or on the other part when that one is confidently tipped.

        Every part rests on the table (or on the part under it) and is pushed or pulled
        across it, so it turns only about the vertical of what it stands on. A tilt beyond
        `MAX_TILT` is mostly a tracking failure: a part mostly hidden under another is tracked
        from a strip of side face, and its one-view model rolls onto its side to fit the
        points a turned lid uncovers (60-120 degrees, seen in revolute-top trials). Such a
        part gets the best-fitting (:meth:`_part_fit`) upright pose: its start orientation
        turned about the vertical by the tracked yaw or its yaw at the last view at rest,
        each plus the `AT_REST` turns, its position refitted.

        But a push can tip a whole pair over (revolute-top seed 4: the stacked pair leant
        26 degrees; the lid's tilt was tracked within 0.1 degree, the hidden base's 20 degrees
        further). A part is *confidently tipped* when its tilt is at most `MAX_TIP` and its
        tracked pose fits its own points clearly better (`FIT_MARGIN` plus `STILL_SLACK`)
        than its best upright pose (seed 4's lid: 1.3 mm against 8.0 mm). Every joint here
        keeps the parts' verticals together (pins and hinges are vertical, slides
        horizontal), so the pair tipped as one: the hypothesis "tipped with part j" keeps
        part j's pose and leaves each other part as tracked within `MAX_TILT` of j's
        vertical, or stands it up on j (:meth:`_stood_up`). It replaces "upright" (every part
        tilted beyond `MAX_TILT` stood up on the table; smaller tilts are left as tracked for
        the joint fit to see) only when it fits all the points (:meth:`_fit`) clearly better,
        by `FIT_MARGIN` -- a hidden base's tilt is not evidence enough to tip a well-seen lid
        (revolute-top seed 6: a 24 degree base fitting 3.4 mm on 33 points, its upright lid
        1.5 mm on 920).
        """
        tilted = {}  # part -> (its tilt since the start, its best pose on the table, fit)
        for i, (T, pts) in enumerate(zip(poses, segs, strict=True)):
            D = T[:3, :3] @ self._starts[i][:3, :3].T  # world-frame rotation since the start
            if D[2, 2] < np.cos(np.radians(self.MAX_TILT)) and len(pts) >= self.MIN_POINTS:
                tilted[i] = (D, *self._stood_up(i, poses, pts, np.eye(3), None))
        if not tilted:
            return poses
        # Confidently tipped: within `MAX_TIP`, and fitting clearly better than on the table.
        ratios = {}
        for i, (D, _, upright) in tilted.items():
            fit = self._part_fit(i, poses[i], segs[i])
            tip = np.degrees(np.arccos(np.clip(D[2, 2], -1.0, 1.0)))
            if tip <= self.MAX_TIP and fit * (1.0 + self.FIT_MARGIN) + self.STILL_SLACK < upright:
                ratios[i] = fit / upright
        table = list(poses)  # the pair upright: every tilted part stood on the table
        for i, (_, best, _) in tilted.items():
            table[i] = best
        out, out_fit = table, self._fit(table, segs)
        # Every joint here keeps the parts' verticals together (pins and hinges are
        # vertical, slides horizontal): a pair tipped over tipped as one. A part's tilt is
        # kept only when the pair tipped with it fits all the points clearly better.
        for j in sorted(ratios, key=ratios.__getitem__):
            R = _tilt_only(tilted[j][0])
            tipped = list(poses)
            for i, (T, pts) in enumerate(zip(poses, segs, strict=True)):
                D = T[:3, :3] @ self._starts[i][:3, :3].T
                if i == j or len(pts) < self.MIN_POINTS:
                    continue
                if (R.T @ D)[2, 2] < np.cos(np.radians(self.MAX_TILT)):
                    tipped[i] = self._stood_up(i, poses, pts, R, j)[0]
            fit = self._fit(tipped, segs)
            if fit * (1.0 + self.FIT_MARGIN) < out_fit:
                out, out_fit = tipped, fit
        return out

    def _stood_up(
        self, i: int, poses: list[Array], pts: Array, R: Array, j: int | None
    ) -> tuple[Array, float]:
        """Part `i`'s best-fitting pose standing on the table (`j` None, `R` the identity) or
        on part `j`, tipped by `R` (world frame), and its fit (:meth:`_part_fit`).

        The start orientation, tipped by `R` and turned about the support's vertical by the
        tracked yaw or the yaw at the last view at rest, each plus the `AT_REST` turns; its
        position refitted (:meth:`_shift_fit`) from the tracked one -- on the table at its
        start height; on part `j` also from where part `j`'s motion since the last view at
        rest carries it (a tipped-over part's tracked position can be centimetres off).
        """
        S, T = self._starts[i], poses[i]
        rest = self._rest if len(self._rest) == len(poses) else []
        yaws = []
        for P in (T, *rest[i : i + 1]):
            Dr = R.T @ P[:3, :3] @ S[:3, :3].T
            yaws.append(np.arctan2(Dr[1, 0] - Dr[0, 1], Dr[0, 0] + Dr[1, 1]))
        at = [np.r_[T[:2, 3], S[2, 3]]] if j is None else [T[:3, 3]]
        if j is not None and rest:
            at.append((poses[j] @ se3.inverse(rest[j]) @ rest[i])[:3, 3])
        best, best_fit = T, np.inf
        for yaw in yaws:
            for deg in self.AT_REST[0]:
                c, s_ = np.cos(yaw + np.radians(deg)), np.sin(yaw + np.radians(deg))
                Z = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
                for p in at:
                    U = np.eye(4)
                    U[:3, :3], U[:3, 3] = R @ Z @ S[:3, :3], p
                    moved = [U if k == i else P for k, P in enumerate(poses)]
                    cand = self._shift_fit(moved, i, pts)[i]
                    if j is None:
                        cand[2, 3] = S[2, 3]
                    f = self._part_fit(i, cand, pts)
                    if f < best_fit:
                        best, best_fit = cand, f
        return best, best_fit

    def _stayed(self, poses: list[Array], segs: Sequence[Array]) -> list[Array]:
        """Each part at its pose of the last view at rest, where that fits its own points as
        well as the tracked pose (within `FIT_MARGIN`, plus `STILL_SLACK`).

        A part the action did not move should not move in the track. A part mostly hidden
        (a base under a lid that turned on its pin) is tracked from a few points whose
        visible outline changes with the lid, and its track could drift by tens of degrees
        at rest; scored on its own points (not diluted by the other part's many), its old
        pose tells whether it stayed.
        """
        if len(self._rest) != len(poses):
            return poses
        out = list(poses)
        for i, (T, old, pts) in enumerate(zip(poses, self._rest, segs, strict=True)):
            if len(pts) < self.MIN_POINTS:
                continue
            now, then = self._part_fit(i, T, pts), self._part_fit(i, old, pts)
            if then <= now * (1.0 + self.FIT_MARGIN) + self.STILL_SLACK:
                out[i] = old
        return out

    def _carried_off(
        self, h: Sequence[Array], poses: Sequence[Array], segs: Sequence[Array]
    ) -> bool:
        """Hypothesis `h` moves a part whose points fit its pose at the last view at rest as
        well as (within `FIT_MARGIN`, plus `STILL_SLACK`) the pose `h` carries it to.

        A push on one part moves the other only through the joint, so "the other part
        stayed" is the physical default, and its points still fitting its old pose are
        evidence for it. A part seen by few points (a cube base under a lid, a strip of side
        face) fits "carried round with the turned lid" as well as "stayed"; without this
        preference the rigid explanation, tried first as the simplest, wins and a real hinge
        turn is read as no motion. Only parts `h` carries (``h[i] is not poses[i]``) by more
        than `CARRIED_TURN` / `CARRIED_SHIFT` from their old pose are checked. A part with
        fewer than `MIN_POINTS` points in view is carried off by any such `h`: nothing seen
        says it moved (revolute-top seed 7: a cube base wholly under a lid that turned 69
        degrees was carried round with it, and tracked 69 degrees off from then on).
        """
        if len(self._rest) != len(poses):
            return False
        for i, (T, pts) in enumerate(zip(h, segs, strict=True)):
            if T is poses[i]:
                continue
            old = self._rest[i]
            d = se3.minus(np.asarray(T), old)
            turn, shift = np.degrees(np.linalg.norm(d[3:])), np.linalg.norm(T[:3, 3] - old[:3, 3])
            if turn <= self.CARRIED_TURN and shift <= self.CARRIED_SHIFT:
                continue
            if len(pts) < self.MIN_POINTS:
                return True  # nothing seen of it says it moved: it stayed
            then, there = self._part_fit(i, old, pts), self._part_fit(i, np.asarray(T), pts)
            if then <= there * (1.0 + self.FIT_MARGIN) + self.STILL_SLACK:
                return True
        return False

    def _shift_fit(self, poses: list[Array], i: int, own: Array, steps: int = 20) -> list[Array]:
        """Part `i`'s translation refined with its rotation held (point-to-point steps, until
        a step moves it less than 0.1 mm: nearest-point matches slide slowly along faces)."""
        gate = self.trackers[0].config.gate
        T = poses[i].copy()
        model = self._models[i]
        for _ in range(steps):
            d, idx = self._trees[i].query((own - T[:3, 3]) @ T[:3, :3], distance_upper_bound=gate)
            ok = d < gate
            if ok.sum() < self.MIN_POINTS:
                return poses
            step = (own[ok] - (model[idx[ok]] @ T[:3, :3].T + T[:3, 3])).mean(axis=0)
            T[:3, 3] += step
            if np.linalg.norm(step) < 1e-4:
                break
        out = list(poses)
        out[i] = T
        return out

    def _simplest(
        self, poses: list[Array], segs: Sequence[Array], slide: bool = True
    ) -> list[Array]:
        """The simplest explanation of a view at rest that fits as well as the tracked poses.

        One-view models of near-symmetric parts fit a wrong turn about as well as the right
        one, so after an action a part's tracked orientation can be off by 5-20 degrees --
        a relative turn that is not there. So the hypotheses "the pair kept its relative
        pose" (rigid: one part carried by the other's tracked pose, each way round) and "the
        pair kept its relative orientation" (a slide: one part's rotation from the other's,
        its translation refitted) are scored against the tracked poses on this frame's points
        (:meth:`_fit`), and the simplest whose fit is within `FIT_MARGIN` of the tracked
        poses' is kept. The references are the relative poses at the start and before the
        last action. Without `slide` only the rigid hypotheses are tried (after a push: a
        symmetric part, such as a cube on a pin, that turned and slid fits "kept its
        orientation" as well as the turn). Before those, a part that stayed where it was
        goes back there (:meth:`_stayed`), and a hypothesis that carries a part away from
        where its points say it stayed is passed over (:meth:`_carried_off`).
        """
        poses = self._stayed(poses, segs)
        tracked = self._fit(poses, segs)
        limit = tracked * (1.0 + self.FIT_MARGIN)
        T1, T2 = poses
        rigid, turned = [], []
        for ref in self._refs:
            rigid += [[T1, T1 @ ref], [T2 @ se3.inverse(ref), T2]]
            if slide:
                R2, R1 = T2.copy(), T1.copy()
                R2[:3, :3] = T1[:3, :3] @ ref[:3, :3]
                R1[:3, :3] = T2[:3, :3] @ ref[:3, :3].T
                turned += [
                    self._shift_fit([T1, R2], 1, segs[1]),
                    self._shift_fit([R1, T2], 0, segs[0]),
                ]
        self.fits.append({"tracked": tracked})
        # Each part's own fit too: a part seen by few points (a base under a lid) barely
        # moves the mean over both, so "it was carried by the other" would pass unseen.
        own = [
            self._part_fit(i, T, pts) for i, (T, pts) in enumerate(zip(poses, segs, strict=True))
        ]
        own_limit = [f * (1.0 + 2 * self.FIT_MARGIN) + self.PART_SLACK for f in own]
        for name, group in (("rigid", rigid), ("slide", turned)):
            if not group:
                break
            scores = [self._fit(h, segs) for h in group]
            self.fits[-1][name] = min(scores)
            for k in np.argsort(scores, kind="stable"):
                if scores[k] > limit:
                    break
                h = group[k]
                if self._carried_off(h, poses, segs):
                    continue
                if all(
                    self._part_fit(i, h[i], pts) <= own_limit[i] or h[i] is poses[i]
                    for i, pts in enumerate(segs)
                ):
                    self.fits[-1]["chosen"] = name
                    return [np.asarray(T) for T in h]
        self.fits[-1]["chosen"] = "tracked"
        return poses


def _resting_part(clouds: Sequence[Array]) -> int | None:
    """Of two parts' start points (world), the one resting on the other, or None.

    The higher-topped part rests on the other when even its lowest point is above half the
    other's top: a lid's side faces end at its base's top, while a taller part standing
    beside another mostly shows side face down to the table. Not always: at side-by-side
    seeds 20, 31 and 33 of every class the taller part's low side face is hidden. The
    parts' one-view boxes fail elsewhere (a base seen as a strip under its lid gets a box
    that can miss the lid's footprint, and neighbours' boxes can overlap), so
    :func:`~artreg.interaction.session.resting_on_other` asks both.
    """
    if len(clouds) != 2 or not all(len(c) for c in clouds):
        return None
    tops = [float(c[:, 2].max()) for c in clouds]
    upper = int(np.argmax(tops))
    return upper if float(clouds[upper][:, 2].min()) > tops[1 - upper] / 2 else None


def _hidden_in(
    frame: Any, points: Array, margin: float
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Per world point: whether it falls inside `frame`'s image, and whether its pixel there
    sees a valid surface nearer than the point by more than `margin` (hidden behind it)."""
    C = se3.inverse(frame.world_T_camera)
    q = points @ C[:3, :3].T + C[:3, 3]
    k = frame.intrinsics
    z = np.maximum(q[:, 2], 1e-9)
    u = np.rint(k.fx * q[:, 0] / z + k.cx).astype(np.int64)
    v = np.rint(k.fy * q[:, 1] / z + k.cy).astype(np.int64)
    inside = (q[:, 2] > 0) & (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
    hidden = np.zeros(len(points), dtype=bool)
    d = frame.depth[v[inside], u[inside]]
    hidden[inside] = (d > 0) & (d < z[inside] - margin)
    return inside, hidden


def _covered(frame: Any, points: Array, margin: float) -> float:
    """Fraction of world `points` inside `frame`'s image whose pixel sees a surface nearer
    than the point by more than `margin` (0.0 when none falls in the image)."""
    inside, hidden = _hidden_in(frame, points, margin)
    return float(hidden[inside].mean()) if inside.any() else 0.0


def _chroma(rgb: Array) -> Array:
    """Chromaticity ``rgb / (r + g + b)``: a part's colour, nearly free of its shading."""
    return rgb / np.maximum(rgb.sum(axis=1, keepdims=True), 1e-6)


@dataclass(frozen=True)
class TrialOutcome:
    """One scored trial (the row written to results.json, see :meth:`row`)."""

    row: dict[str, Any]
    result: ExplorationResult | None


def _score(
    joint: str, obj: Any, res: ExplorationResult, at_start: Any | None = None
) -> dict[str, Any]:
    """Axis and pivot errors against the simulator's joint: its joint now against the
    estimate put into the world at the last view at rest; given `at_start` (the simulator's
    joint at the start), that against the estimate at the start's view. A pair knocked over
    is scored so: the fall moved its joint after the views the estimate was fitted to."""
    true_type = TRUE_TYPES[joint]
    out: dict[str, Any] = {"axis_error_deg": None, "pivot_error_m": None}
    info = obj.joint_info()[0] if at_start is None else at_start
    if res.joint_type == true_type and true_type != "rigid":
        pose = res.final_pose if at_start is None else res.start_pose
        point, axis = res.estimate.in_world(pose)
        out["axis_error_deg"] = float(np.degrees(axis_angle_error(axis, info.axis)))
        if true_type == "revolute":
            out["pivot_error_m"] = float(line_distance(point, axis, info.origin, info.axis))
    return out


@contextmanager
def trial_world(joint: str, seed: int) -> Iterator[tuple[Any, Any, Any, np.random.Generator]]:
    """The simulated world of trial `seed` of `joint`, its pair settled on the table.

    Yields ``(world, obj, spec, rng)``: the world (its camera arm at `TRIAL_EYE`), the pair's
    simulated object and spec, and the trial's generator, drawn from already for the pair.
    """
    from artreg.sim import AZURE_KINECT, World, look_at

    if joint not in TRUE_TYPES:
        raise ValueError(f"joint must be one of {tuple(TRUE_TYPES)}, got {joint!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    spec, pose = random_pair(rng, joint)
    # Half the wrist camera's resolution: a 6 cm part still spans ~30 pixels, at a quarter
    # of the rendering and segmentation time.
    with World(seed=int(seed), intrinsics=AZURE_KINECT.scaled(0.5)) as world:
        if not world.point_camera(look_at(TRIAL_EYE, (0.0, 0.0, 0.0), up=(0.0, -1.0, 0.0))):
            raise RuntimeError(f"the camera arm does not reach the trial view {TRIAL_EYE}")
        obj = world.add_object(spec, pose)
        world.settle()
        yield world, obj, spec, rng


def run_trial(
    joint: str,
    seed: int,
    observer: str = "tracker",
    report: Callable[[str], None] | None = None,
    consistent: int = 3,
    max_actions: int = 8,
) -> TrialOutcome:
    """Build a random pair with `joint`, explore it, score it against the simulator.

    Parameters
    ----------
    joint : {"rigid", "revolute", "revolute-top", "prismatic"}
    seed : int
        Seeds the object, its placement and the world.
    observer : {"tracker", "groundtruth"}
    report : callable(str), optional
        Receives the belief after every action.
    consistent, max_actions : int
        Passed to :func:`explore_pair`.
    """
    from artreg.sim import TABLE_SIZE

    if observer not in ("tracker", "groundtruth"):
        raise ValueError(f"observer must be 'tracker' or 'groundtruth', got {observer!r}")
    with trial_world(joint, seed) as (world, obj, spec, rng):
        row: dict[str, Any] = {
            "seed": int(seed),
            "true_joint": TRUE_TYPES[joint],
            "sim_joint": joint,
            "observer": observer,
            "shapes": [spec.first.shape, spec.second.shape],
        }
        start_links, start_joint = obj.link_poses(), obj.joint_info()[0]
        if observer == "tracker":
            obs: Any = TrackerObserver(world, obj, world.tactile)
        else:
            obs = GroundTruthObserver(world, obj, rng)
        try:
            res = explore_pair(
                obs,
                world.arms["tactile"],
                world.tactile,
                world.arms["camera"],
                consistent=consistent,
                max_actions=max_actions,
                report=report,
                config=EXPLORE_CONFIG,
                settle_frames=2,
                noise=TRACKER_NOISE if observer == "tracker" else GT_NOISE,
                targets=JOINT_TARGETS,
                slide_target=SLIDE_TARGET if observer == "tracker" else None,
            )
        except RuntimeError as exc:  # segmentation did not find the two parts
            row.update(inferred_joint=None, final=False, actions=0, error=str(exc))
            row.update(axis_error_deg=None, pivot_error_m=None)
            return TrialOutcome(row, None)
        row.update(
            inferred_joint=res.joint_type,
            final=res.final,
            actions=res.actions,
            attempts=res.attempts,
            action_kinds=[s.decision.kind for s in res.steps],
            verdicts=[s.verdict for s in res.steps],
            stopped_by=[s.result.stopped_by for s in res.steps],
            range=list(res.estimate.range),
            urdf=res.urdf(),
        )
        row["sim_ok"] = _on_table(obj, TABLE_SIZE)
        row["tilt_deg"] = _largest_tilt(start_links, obj.link_poses())
        row["knocked_over"] = row["tilt_deg"] > KNOCKED_OVER
        row.update(_score(joint, obj, res, start_joint if row["knocked_over"] else None))
        # The observer's own finding (`ExplorationResult.fell`), against that truth, and the
        # worst fit of a view at rest it judged by.
        row["fell_seen"] = res.fell
        fits = getattr(obs, "rest_fits", None)
        row["worst_rest_fit_m"] = float(max(fits)) if fits else None
        # Where the simulated joint ended (rad or m from its start at 0): a joint type found
        # while the joint never moved is a lucky call, not a detection.
        q = obj.joint_positions()
        row["true_joint_value"] = float(q[0]) if len(q) else 0.0
    return TrialOutcome(row, res)


#: A pair whose links ended tilted further than this (deg) from their start was knocked over
#: (the trackers' prior is a pair standing on the table: see `TrackerObserver._upright`).
KNOCKED_OVER = 30.0


def _tilt_deg(T: Array, S: Array) -> float:
    """Angle (deg) between the world vertical carried by pose `T` and by pose `S`."""
    return float(np.degrees(np.arccos(np.clip((T[:3, :3] @ S[:3, :3].T)[2, 2], -1.0, 1.0))))


def _largest_tilt(start: dict[int, Array], now: dict[int, Array]) -> float:
    """Largest angle (deg) between a link's vertical at the start and now, over the links."""
    return max(_tilt_deg(now[k], T) for k, T in start.items())


def _on_table(obj: Any, table: Sequence[float]) -> bool:
    """Every link of the object is still over the table and not below it: False flags a
    simulation that blew up (pybullet's joint constraints can fling a pushed pair away)."""
    xyz = np.array([T[:3, 3] for T in obj.link_poses().values()])
    half = np.asarray(table, dtype=np.float64) / 2
    return bool(np.all(np.abs(xyz[:, :2]) <= half) and np.all(xyz[:, 2] > -0.05))


def plot_trial(outcome: TrialOutcome, path: Path) -> None:
    """PNG of the tracked parts: box outlines at the start and end, the origins' paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = outcome.result
    fig, ax = plt.subplots(figsize=(5, 5))
    if res is not None:
        for i, colour in enumerate(("tab:red", "tab:blue")):
            track = res.poses[:, i, :3, 3]
            ax.plot(track[:, 0], track[:, 1], ".-", color=colour, ms=3, label=f"part {i}")
            box = res.boxes[i]
            for T, style in ((res.poses[0, i], "-"), (res.poses[-1, i], "--")):
                moved = box.moved(T @ se3.inverse(res.poses[0, i]))
                c = moved.corners()[[0, 2, 6, 4, 0]]  # the bottom face, in order
                ax.plot(c[:, 0], c[:, 1], style, color=colour, lw=1)
        if res.joint_type == "revolute":
            p, _ = res.estimate.in_world(res.final_pose)
            ax.plot(p[0], p[1], "k*", ms=10, label="estimated pivot")
    row = outcome.row
    ax.set_title(
        f"seed {row['seed']}: true {row['true_joint']}, inferred {row.get('inferred_joint')}"
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run_trials(
    joint: str,
    trials: int,
    seed: int,
    out: Path,
    observer: str = "tracker",
    echo: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run `trials` seeded trials, write ``results.json`` and one PNG per trial into `out`."""
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for i in range(trials):
        s = seed + i
        echo(f"trial {i} (seed {s}, {joint})")
        outcome = run_trial(joint, s, observer, report=lambda line: echo("  " + line))
        rows.append(outcome.row)
        plot_trial(outcome, out / f"trial_{i:03d}.png")
        row = outcome.row
        fell = (
            ", then the view no longer fit the parts (fell over?)" if row.get("fell_seen") else ""
        )
        echo(f"  -> inferred {row['inferred_joint']} in {row['actions']} actions{fell}")
    summary = summarise(rows)
    (out / "results.json").write_text(json.dumps({"summary": summary, "trials": rows}, indent=1))
    return summary


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Accuracy, mean actions and the joint errors over trial rows."""
    right = [r["inferred_joint"] == r["true_joint"] for r in rows]
    axis = [r["axis_error_deg"] for r in rows if r.get("axis_error_deg") is not None]
    pivot = [r["pivot_error_m"] for r in rows if r.get("pivot_error_m") is not None]

    def stats(v: list[float]) -> dict[str, float] | None:
        return {"mean": float(np.mean(v)), "max": float(np.max(v))} if v else None

    return {
        "trials": len(rows),
        "accuracy": float(np.mean(right)) if rows else 0.0,
        "mean_actions": float(np.mean([r["actions"] for r in rows])) if rows else 0.0,
        "final": int(sum(bool(r.get("final")) for r in rows)),
        # Trials whose simulated pair ended off the table (the simulation blew up).
        "sim_failed": int(sum(r.get("sim_ok") is False for r in rows)),
        # Trials whose pair a push knocked over (it no longer stands as it started).
        "knocked_over": int(sum(bool(r.get("knocked_over")) for r in rows)),
        # Trials whose observer found the view after an action unexplained, and stopped.
        "fell_seen": int(sum(bool(r.get("fell_seen")) for r in rows)),
        "axis_error_deg": stats(axis),
        "pivot_error_m": stats(pivot),
    }
