"""The pair observer: segmentation and the ArtReg tracker on every frame of a robot's camera.

:class:`PairObserver` implements the :class:`~artreg.interaction.session.PartObserver`
protocol for the two parts of an object being explored, reading only what a real robot
gives through :class:`~artreg.robots.Robot`: RGB-D frames (with their camera pose), the arms'
states (their bodies are masked out of each frame) and the tactile pads. The support plane
comes from perception (the first frame's RANSAC plane), not from a known table.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import viz
from artreg.interaction import views
from artreg.interaction.actions import PartBox
from artreg.interaction.views import FirstView, PartModels, ViewConfig
from artreg.observe import ObserverConfig, best_start, motion_steps
from artreg.robots.robot import Robot
from artreg.tracking import Tracker

__all__ = [
    "PairObserver",
    "chroma",
    "colour_clusters",
    "part_box",
    "part_tracker",
    "split_by_colour",
    "support_height",
]

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

#: A part's box whose minor axis is further than this from the vertical (deg) is rebuilt
#: upright (:func:`part_box`).
MAX_BOX_TILT = 30.0
#: A first frame segmented into one part is split in two by colour when its points fall into
#: two chromaticity clusters at least this far apart (each of at least perception's
#: ``min_part_points``). The pairs' two colours and a one-colour segment's two clusters, as
#: ``benches/bench_first_view.py`` reports them: 0.15-0.93 apart (orange and yellow the
#: nearest) and 0.003-0.004 (stacked seeds 40-79).
COLOUR_SPLIT = 0.08
#: A support plane whose normal is further than this (deg) from the world's vertical is not
#: the table the actions assume (world z is the vertical).
MAX_TABLE_TILT = 10.0


def chroma(rgb: Array) -> Array:
    """Chromaticity ``rgb / (r + g + b)``: a part's colour, nearly free of its shading."""
    return rgb / np.maximum(rgb.sum(axis=1, keepdims=True), 1e-6)


def support_height(plane: Any) -> float:
    """Height (world z) of a perceived support plane at the world's origin.

    Raises
    ------
    RuntimeError
        No plane was found, or its normal is further than `MAX_TABLE_TILT` from world z.
    """
    if plane is None:
        raise RuntimeError("segmentation found no support plane")
    n = np.asarray(plane.normal, dtype=np.float64)
    if n[2] < np.cos(np.radians(MAX_TABLE_TILT)):
        tilt = float(np.degrees(np.arccos(np.clip(n[2], -1.0, 1.0))))
        raise RuntimeError(
            f"the support plane is tilted {tilt:.1f} deg from world z (at most "
            f"{MAX_TABLE_TILT:g}): the world frame's z must be the vertical"
        )
    return float(-plane.d / n[2])


def part_box(part: Any, height: float = 0.0) -> PartBox:
    """The box actions are planned from: the segment's OBB, or, when that OBB is tilted
    (its minor axis more than `MAX_BOX_TILT` from the vertical), an upright box around the
    segment's points standing on the support plane at `height`.

    A part resting on the table has a vertical minor axis. Seen mostly from the side -- a
    base whose top is hidden under a lid shows a strip of side face -- the points' principal
    axes tilt with that face, and the OBB's footprint is not the part's: pushes planned on it
    came down onto the lid. The upright box takes the points' horizontal principal axes and
    spans them and the height from the support to their top.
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
    T[2, 3] = (top + height) / 2
    return PartBox(T, np.array([u.max() - u.min(), v.max() - v.min(), top - height]), top)


def colour_clusters(colors: Array) -> tuple[NDArray[np.intp], float]:
    """Two chromaticity clusters of `colors` (2-means, started at the extremes along the
    principal direction): each point's cluster (0 or 1) and the clusters' distance."""
    c = chroma(colors)
    centred = c - c.mean(axis=0)
    along = centred @ np.linalg.svd(centred, full_matrices=False)[2][0]
    centres = c[[along.argmin(), along.argmax()]]
    for _ in range(20):
        label = np.linalg.norm(c[:, None] - centres[None], axis=2).argmin(axis=1)
        if np.bincount(label, minlength=2).min() == 0:
            break
        centres = np.array([c[label == k].mean(axis=0) for k in (0, 1)])
    return label, float(np.linalg.norm(centres[0] - centres[1]))


def split_by_colour(part: Any, min_points: int, up: Array) -> list[Any]:
    """`part` as two parts, one per chromaticity cluster (:func:`colour_clusters`), or
    ``[part]`` when the clusters are nearer than `COLOUR_SPLIT` or one has fewer than
    `min_points` points. `up` is the support plane's normal (the parts' frames' Vz).

    Perception merges a region into its neighbour across a colour edge when the two colours
    are near (a strip of orange base under a yellow lid: stacked seeds 55 and 74); the pair
    observer tells the parts apart by colour anyway.
    """
    from artreg.perception.segment import build_parts

    label, distance = colour_clusters(part.colors)
    if distance < COLOUR_SPLIT or np.bincount(label, minlength=2).min() < min_points:
        return [part]
    return build_parts(part.points, part.colors, part.pixels, label, np.asarray(up, float))


def part_tracker(
    first: FirstView, i: int, height: float, cfg: ViewConfig, min_points: int
) -> Tracker:
    """Part `i`'s tracker: its start points (``first.clouds[i]``, world) with their outline
    extruded down to the support plane at `height`, less the extruded points that lie under
    the other part (:meth:`~artreg.interaction.views.FirstView.under_other`).

    The extrusion makes the side faces tactile contacts touch. Under the other part it makes
    walls that are not there: a lid's walls run on down through its base, and along the edge
    of a lid that hides the base's top the base gets a wall across it, which the base's top,
    uncovered when the lid turns, cannot fit (stacked seed 23: the base tracked 34.6 degrees
    off after the lid turned 81).
    """
    t = Tracker.from_segment(first.clouds[i], support_height=height)
    T, model = t.world_T_part, t.model_points
    keep = ~first.under_other(i, model @ T[:3, :3].T + T[:3, 3], cfg)
    if keep.all() or keep.sum() < min_points:
        return t
    return Tracker(model[keep], T)


class PairObserver:
    """The two parts of an object, segmented and tracked on every frame of the robot's camera.

    The two parts have different colours (so do the paper's pairs), and each frame's
    segmented points (robot bodies removed) are given to the part whose colour they are
    nearer in chromaticity, point by point -- so a segment that merges the two parts is split
    between them, and a tracker never latches onto its neighbour. Each part's tracker is then
    updated with its own points, plus the tactile contact points nearest its model. A part's
    model is made the same way: the first frame's segmented points of its colour, plus what
    the other frames of that view at the start (``config.start_frames`` in all) show of it
    that those lack, with its outline extruded down to the support plane.

    Before the update every part runs the multi-start search of :mod:`artreg.observe`: the
    commanded motions in steps of half the gate (a pull or a push step outruns the gate, and
    may have carried the part only part of the way), the shift of its points' centroid since
    the last frame (however the part moved), and small turns and shifts about its centre.
    Views at rest then get the simplest explanation that fits as well
    (:mod:`~artreg.interaction.views`).

    Lost and found: a frame *explains* a part when the part has at least
    ``config.min_points`` points of its own and the best start fits them with an inlier
    fraction of at least the tracker's ``min_inlier_fraction``. An unexplained frame leaves
    the part where it was (predicted); after the tracker's ``lost_after`` unexplained frames
    in a row the part is flagged in :attr:`lost`, and the first explained frame clears it.

    Parameters
    ----------
    robot : Robot
        The camera, the arms (masked out of frames) and the tool arm's tactile pads.
    config : ObserverConfig
        The multi-start search and the model's start frames.
    views : ViewConfig
        The thresholds of the explanations of a view at rest.
    segmentation : artreg.perception.SegmentationConfig, optional
    """

    def __init__(
        self,
        robot: Robot,
        config: ObserverConfig | None = None,
        views: ViewConfig | None = None,
        segmentation: Any = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise TypeError(f"robot must be an artreg.robots.Robot, got {type(robot).__name__}")
        self.robot = robot
        self.config = config or ObserverConfig()
        self.views = views or ViewConfig()
        self.segmentation = segmentation
        self.trackers: list[Tracker] = []
        self.parts: list[Any] = []  # the start frame's two segments
        self.support_height = 0.0  # the perceived support plane's height (world z)
        self.failed_frames = 0  # frames the segmentation raised on (counted, then predicted)
        self.frame: Any = None  # the last frame captured
        self.fits: list[dict[str, Any]] = []  # per view at rest: the hypotheses' fits
        self.rest_fits: list[float] = []  # per view at rest with points: its fit
        self._models: PartModels | None = None
        self._refs: list[Array] = []  # relative poses at the start and before the last action
        self._rest: list[Array] = []  # the poses at the last view at rest
        self._moving = False
        self._moving_frames = 0  # frames in motion in the last action
        self._centroids: list[Array | None] = []
        self._misses: list[int] = []  # unexplained frames in a row, per part
        self._resting: int | None = None
        self._colours = np.zeros((0, 3))
        self._first: FirstView | None = None  # the frame the models are made from

    # -- the PartObserver protocol --------------------------------------------------------

    def start(self) -> list[PartBox]:
        """Segment the first frame into the two parts, make their models from the start
        view's frames, start a tracker on each; their boxes.

        Raises
        ------
        RuntimeError
            The first frame does not show two parts, or no level support plane.
        """
        from scipy.spatial import cKDTree

        from artreg.perception.segment import SegmentationConfig

        frame = self.robot.camera.capture()
        seg = self._segment(frame)
        self.support_height = support_height(seg.plane)
        parts = seg.parts
        min_part = (self.segmentation or SegmentationConfig()).min_part_points
        if len(parts) == 1:
            parts = split_by_colour(parts[0], min_part, seg.plane.normal)
        if len(parts) < 2:
            raise RuntimeError(f"segmentation found {len(parts)} part(s), not 2")
        self.parts = parts[:2]
        self.frame = frame
        self._colours = np.array([np.median(chroma(p.colors), axis=0) for p in self.parts])
        # The models' points are given to the parts as every tracked frame's are: by colour,
        # from every segment.
        clouds = self._split(parts, step=1)
        for _ in range(self.config.start_frames - 1):
            captured = self._capture()
            if captured is None:
                continue
            for i, pts in enumerate(self._split(captured[1], step=1)):
                if len(pts):
                    far = cKDTree(clouds[i]).query(pts)[0] > self.config.new_surface
                    clouds[i] = np.concatenate([clouds[i], pts[far]])
        self.frame = frame
        self._first = first = FirstView(frame, clouds)
        self.trackers = [
            part_tracker(first, i, self.support_height, self.views, self.config.min_points)
            for i in range(2)
        ]
        starts = [t.world_T_part for t in self.trackers]
        self._models = PartModels(
            [t.model_points for t in self.trackers],
            starts,
            self.trackers[0].config.gate,
            self.config.min_points,
        )
        self._centroids = [p.points.mean(axis=0) for p in self.parts]
        self._misses = [0] * 2
        self._resting = views.resting_part(clouds, self.support_height)
        return [part_box(p, self.support_height) for p in self.parts]

    def track(self, motions: Sequence[Array] = ()) -> list[Array]:
        """Take a frame; each part's ``world_T_part`` (see the class doc)."""
        m = self._check_started()
        segs, touch = self._scene()
        first = self._first
        assert first is not None
        segs = [
            first.seen_first(i, pts, self.views, self.config.min_points)
            for i, pts in enumerate(segs)
        ]
        turns, shifts = self.config.turns_and_shifts(moving=bool(motions))
        gate = m.gate
        steps = [f for M in motions for f in motion_steps(M, gate / 2)]
        out = []
        for i, t in enumerate(self.trackers):
            own = segs[i] if segs else np.zeros((0, 3))
            if len(own) < self.config.min_points:
                self._misses[i] += 1
                t.predict()
                out.append(t.world_T_part)
                continue
            P, C = t.world_T_part, t.covariance
            moves = list(steps)  # the identity is tried first (best_start)
            last = self._centroids[i]
            centre = own.mean(axis=0)
            if last is not None:
                shift = np.eye(4)
                shift[:2, 3] = (centre - last)[:2]
                if np.linalg.norm(shift[:2, 3]) > gate / 4:
                    moves.append(shift)
            self._centroids[i] = centre
            found = best_start(t, own, moves, turns, shifts, self.config.margin)
            if found.inlier_fraction < t.config.min_inlier_fraction:
                # No start explains these points (the part is gone, or they are not its
                # own): stay where it was, as a frame without points would.
                self._misses[i] += 1
                t.reset(P, C)
                t.predict()
                out.append(t.world_T_part)
                continue
            self._misses[i] = 0
            t.reset(found.start, t.config.initial_covariance())
            out.append(t.update(own, self._touch(touch, i)).world_T_part)
        viz.active().parts(out, [t.covariance for t in self.trackers])
        if motions:
            if not self._moving:  # an action starts: the last view at rest is its "before"
                self._moving = True
                self._refs = [self._refs[0], views.relative(self._rest)]
                self._moving_frames = 0
            self._moving_frames += 1
            return out
        return self._at_rest(out, segs)

    def look_alikes(self) -> list[Array]:
        """Per part, the part-frame transforms (identity first) to poses its one-view model
        fits as well (:func:`~artreg.interaction.views.look_alikes`)."""
        return views.look_alikes(self._check_started(), self.views)

    def resting_part(self) -> int | None:
        """The part resting on the other at the start (a lid on its base), or None for parts
        side by side (:func:`~artreg.interaction.views.resting_part`)."""
        return self._resting

    def explains_view(self) -> bool:
        """Whether the parts' models, at their tracked poses, explain the last view at rest:
        its points lie within ``views.unexplained_fit`` of them on average. True before any
        view at rest, and for a view without points."""
        return not self.rest_fits or self.rest_fits[-1] <= self.views.unexplained_fit

    @property
    def lost(self) -> list[bool]:
        """Per part: its last ``lost_after`` frames in a row did not explain it (class doc)."""
        return [m >= t.config.lost_after for m, t in zip(self._misses, self.trackers, strict=True)]

    @property
    def models(self) -> PartModels:
        """The parts' models and start poses (after :meth:`start`)."""
        return self._check_started()

    # -- frames -----------------------------------------------------------------------------

    def _segment(self, frame: Any) -> Any:
        from artreg.perception import segment_frame
        from artreg.perception.segment import SegmentationConfig

        cfg = self.segmentation or SegmentationConfig()
        return segment_frame(frame, self.robot.arm_states(), cfg)

    def _capture(self) -> tuple[Any, list[Any]] | None:
        """A new frame and its segments (robot bodies removed), or None if segmentation fails."""
        frame = self.frame = self.robot.camera.capture()
        try:
            seg = self._segment(frame)
        except (IndexError, ValueError) as exc:
            # A frame lost is a frame predicted; the count is reported.
            self.failed_frames += 1
            log.warning("segmentation failed on a frame (%s: %s)", type(exc).__name__, exc)
            return None
        return frame, seg.parts

    def _split(self, parts: Sequence[Any], step: int) -> list[Array]:
        """Every `step`-th point of the segments, given to the part nearer in chromaticity."""
        if not parts:
            return [np.zeros((0, 3)) for _ in self._colours]
        points = np.concatenate([p.points[::step] for p in parts])
        c = chroma(np.concatenate([p.colors[::step] for p in parts]))
        d = np.linalg.norm(c[:, None, :] - self._colours[None, :, :], axis=2)
        owner = d.argmin(axis=1)
        return [points[owner == i] for i in range(len(self._colours))]

    def _scene(self) -> tuple[list[Array], Array | None]:
        """Each part's points of a new frame (by colour), and the tactile contact points."""
        captured = self._capture()
        if captured is None:
            return [], None
        frame, parts = captured
        pads = self.robot.tactile
        viz.active().frame(frame, parts, pads)  # a no-op unless --viz rerun
        touch = [s.read().contact_points() for s in pads]
        pts = np.concatenate(touch) if touch else np.zeros((0, 3))
        if not parts:
            return [], (pts if len(pts) else None)
        return self._split(parts, step=2), (pts if len(pts) else None)

    def _touch(self, touch: Array | None, i: int) -> Array | None:
        """The tactile points nearer part `i`'s model (at its current pose) than the other's."""
        if touch is None:
            return None
        m = self._check_started()
        d = [
            tree.query((touch - T[:3, 3]) @ T[:3, :3])[0]
            for tree, T in zip(m.trees, (t.world_T_part for t in self.trackers), strict=True)
        ]
        mine = touch[d[i] <= d[1 - i]]
        return mine if len(mine) else None

    # -- models -----------------------------------------------------------------------------

    def _check_started(self) -> PartModels:
        if self._models is None:
            raise RuntimeError("call start() first")
        return self._models

    # -- views at rest ----------------------------------------------------------------------

    def _at_rest(self, out: list[Array], segs: list[Array]) -> list[Array]:
        """The explanations of a view at rest (:mod:`~artreg.interaction.views`) applied to
        the tracked poses `out`."""
        m = self._check_started()
        self._moving = False
        if segs and len(self._rest) == len(out):
            back = views.uncovered(
                m,
                self.views,
                out,
                self._rest,
                segs,
                self.frame,
                self._first.frame if self._first is not None else self.frame,
                self.trackers[0].config.min_inlier_fraction,
            )
            for i in back:
                out[i] = self._rest[i]
                self.trackers[i].reset(out[i], self.trackers[i].covariance)
        if segs and self._refs:
            stood = views.upright(m, self.views, out, self._rest, segs, self.config.rest_turns)
            if stood is not out:
                self._reset(stood)
                out = stood
        if not self._refs:
            self._refs = [views.relative(out)]
        elif segs:
            # One frame in motion: a hold-pull (the camera rides on the holding arm, so
            # nothing is seen during it), the action that slides a prismatic pair; a push
            # (seen throughout) moves such a pair as one, across its slide.
            chosen, fits = views.simplest(
                m, self.views, out, self._rest, self._refs, segs, slide=self._moving_frames <= 1
            )
            self.fits.append(fits)
            if chosen is not out:
                self._reset(chosen)
                out = chosen
        self._rest = out
        if segs and sum(len(p) for p in segs):
            self.rest_fits.append(m.fit(out, segs))
        return out

    def _reset(self, poses: Sequence[Array]) -> None:
        for t, T in zip(self.trackers, poses, strict=True):
            t.reset(T, t.covariance)

    def surface(self) -> Array:
        """Both parts' model points where the trackers have them now, world frame, (M, 3)."""
        out = []
        for t in self.trackers:
            T = t.world_T_part
            out.append(t.model_points @ T[:3, :3].T + T[:3, 3])
        return np.concatenate(out) if out else np.zeros((0, 3))
