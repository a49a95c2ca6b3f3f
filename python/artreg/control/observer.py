"""The control loop's eyes: segment every frame, track each part with ArtReg.

Robot-agnostic (it reads the :class:`~artreg.robots.Robot`: frames, the arms' states for
masking the robot out, the tactile pads): :class:`SegmentTracker` implements the
:class:`~artreg.interaction.session.PartObserver` protocol for any number of parts. Before each
update every part runs the multi-start search of :mod:`artreg.observe` (the settings it
shares with the pair observer of exploration): the motions the caller commanded (a push
step, a turn about a hinge) and small turns and shifts about the part's own centre.

Lost and found: a frame *explains* a part when, after the update, at least ``min_points`` of
the frame's points are the part's inliers and they are at least the tracker's
``min_inlier_fraction`` of the points it was given. After the tracker's ``lost_after``
unexplained frames in a row (a frame that failed to segment is no evidence either way) the
part is flagged in :attr:`SegmentTracker.lost` and held at its last explained pose; while
lost, its search also tries starts at every segment's centre, and the first explained frame
clears the flag. (The search resets the trackers every frame, so their own ``lost`` flags
never trip.)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import viz
from artreg.interaction.actions import PartBox
from artreg.interaction.observer import support_height
from artreg.observe import ObserverConfig, best_start
from artreg.robots.robot import Robot

__all__ = ["SegmentTracker"]

Array = NDArray[np.float64]


def _to(P: Array, point: Array) -> Array:
    """World-frame translation in the plane carrying P's origin over `point`."""
    M = np.eye(4)
    M[:2, 3] = point[:2] - P[:2, 3]
    return M


class SegmentTracker:
    """Segmentation and one ArtReg tracker per part, on every frame of a camera.

    Parameters
    ----------
    robot : Robot
        Its camera's frames are segmented (the arms masked out); its pads' contact points
        join each update.
    parts : int
        How many parts to track: the largest segments of the first frame.
    config : ObserverConfig
        The multi-start search (shared with exploration's pair observer).
    segmentation : artreg.perception.SegmentationConfig, optional
    """

    def __init__(
        self,
        robot: Robot,
        parts: int = 1,
        config: ObserverConfig | None = None,
        segmentation: Any = None,
    ) -> None:
        if not isinstance(robot, Robot):
            raise TypeError(f"robot must be an artreg.robots.Robot, got {type(robot).__name__}")
        if isinstance(parts, bool) or not isinstance(parts, int) or parts < 1:
            raise ValueError(f"parts must be an int >= 1, got {parts!r}")
        self.robot, self.sensors = robot, list(robot.tactile)
        self.n = parts
        self.config = config or ObserverConfig()
        self.segmentation = segmentation
        self.support_height = 0.0  # the perceived support plane's height (world z)
        self.parts: list[Any] = []
        self.frame: Any = None
        self.trackers: list[Any] = []
        self.failed_frames = 0  # frames whose segmentation raised (the parts are predicted)
        self.last_error: str | None = None  # the last such error
        self._misses: list[int] = []  # unexplained frames in a row, per part
        self._held: list[Array] = []  # each part's last explained pose

    def _segmentation(self, frame: Any) -> Any:
        from artreg.perception import segment_frame
        from artreg.perception.segment import SegmentationConfig

        cfg = self.segmentation or SegmentationConfig()
        return segment_frame(frame, self.robot.arm_states(), cfg)

    def segment(self) -> tuple[Any, list[Any]]:
        """One frame and its `parts` largest segments, largest first."""
        frame = self.robot.camera.capture()
        found = self._segmentation(frame).parts
        if len(found) < self.n:
            raise RuntimeError(f"segmentation found {len(found)} part(s), not {self.n}")
        return frame, sorted(found, key=len, reverse=True)[: self.n]

    def start(self) -> list[PartBox]:
        """Segment the first frame, start a tracker on each part; their boxes.

        The support plane is perception's (the frame's RANSAC plane): each part's model is
        its segment with the outline extruded down to it.
        """
        from artreg import Tracker

        frame = self.robot.camera.capture()
        seg = self._segmentation(frame)
        if len(seg.parts) < self.n:
            raise RuntimeError(f"segmentation found {len(seg.parts)} part(s), not {self.n}")
        self.support_height = support_height(seg.plane)
        self.frame, self.parts = frame, sorted(seg.parts, key=len, reverse=True)[: self.n]
        self.trackers = [
            Tracker.from_segment(p.points, support_height=self.support_height) for p in self.parts
        ]
        self._misses = [0] * self.n
        self._held = [t.world_T_part for t in self.trackers]
        return [PartBox.from_part(p) for p in self.parts]

    def adopt(
        self, trackers: Sequence[Any], parts: Sequence[Any] = (), height: float = 0.0
    ) -> None:
        """Carry on with trackers started elsewhere (e.g. by an exploration), one per part,
        with the segments they were started from (for :meth:`reregister`) and the support
        plane's height.

        Raises
        ------
        ValueError
            Not one tracker per part, or `parts` given but not one per tracker.
        """
        if len(trackers) != self.n:
            raise ValueError(f"trackers must hold {self.n} tracker(s), got {len(trackers)}")
        if parts and len(parts) != self.n:
            raise ValueError(f"parts must hold {self.n} segment(s), got {len(parts)}")
        self.trackers = list(trackers)
        self.parts = list(parts)
        self.support_height = float(height)
        self._misses = [0] * self.n
        self._held = [t.world_T_part for t in self.trackers]

    @property
    def lost(self) -> list[bool]:
        """Per part: its last ``lost_after`` frames in a row did not explain it (module doc)."""
        return [m >= t.config.lost_after for m, t in zip(self._misses, self.trackers, strict=True)]

    def _scene(self) -> tuple[list[Array] | None, Array | None]:
        """The frame's segments (every second point; None when segmentation raised) and the
        tactile contact points."""
        frame = self.robot.camera.capture()
        try:
            found = self._segmentation(frame).parts
        except Exception as exc:
            # Whatever the segmentation raises on a frame (a dark or odd frame has raised
            # IndexError, ValueError and UnboundLocalError) is that frame's failure, not the
            # loop's: the parts are predicted, and the error is kept for the record.
            self.failed_frames += 1
            self.last_error = f"{type(exc).__name__}: {exc}"
            return None, None
        viz.active().frame(frame, found, self.sensors)  # a no-op unless --viz rerun
        touch = [s.read().contact_points() for s in self.sensors]
        pts = np.concatenate(touch) if touch else np.zeros((0, 3))
        return [p.points[::2] for p in found], (pts if len(pts) else None)

    def track(self, motions: Sequence[Array] | Mapping[int, Sequence[Array]] = ()) -> list[Array]:
        """Take a frame; each part's ``world_T_part``.

        `motions` are candidate world-frame motions since the last frame: one list for every
        part, or a mapping part -> list (a push moves the pushed part; trying its motion on
        a neighbour lets that neighbour's track jump onto the pushed part's points).
        """
        from artreg import MultiTracker

        segs, touch = self._scene()
        if not segs:
            # A frame that failed to segment says nothing; an empty one explains no part.
            for k, t in enumerate(self.trackers):
                t.predict()
                self._misses[k] += segs is not None
            return self._answer([t.world_T_part for t in self.trackers])
        points = np.concatenate(segs)
        label = np.repeat(np.arange(len(segs)), [len(g) for g in segs])
        claimed = self._claimed(points)
        min_points = self.config.min_points
        turns, shifts = self.config.turns_and_shifts(moving=bool(motions))
        for i, t in enumerate(self.trackers):
            mine = motions.get(i, ()) if isinstance(motions, Mapping) else motions
            P, C = t.world_T_part, t.covariance
            # Candidates are scored on the points no other part holds: a start that slides
            # this part onto its neighbour's points would otherwise fit "better".
            free = (claimed == i) | (claimed < 0)
            own = points[free]
            if self.lost[i]:
                # Re-acquisition, on points no other part holds (never a neighbour's): the
                # part may be back anywhere in view, so starts at each segment's free centre.
                centres = [points[free & (label == k)] for k in range(len(segs))]
                mine = [*mine, *(_to(P, c.mean(axis=0)) for c in centres if len(c) >= min_points)]
                if len(own) < min_points:
                    continue  # nothing of its own in view: it stays where it was last seen
            elif len(own) < min_points:
                own = points
            best = best_start(t, own, mine, turns, shifts, self.config.margin).start
            same = np.allclose(best, P)
            t.reset(best if not same else P, C if same else t.config.initial_covariance())
        ests = MultiTracker(self.trackers).update(segs, touch).estimates
        for k, (t, e) in enumerate(zip(self.trackers, ests, strict=True)):
            if e.inliers >= min_points and e.inlier_fraction >= t.config.min_inlier_fraction:
                self._misses[k] = 0
            else:
                self._misses[k] += 1
        viz.active().parts([e.world_T_part for e in ests], [e.covariance for e in ests])
        return self._answer([e.world_T_part for e in ests])

    def _answer(self, poses: list[Array]) -> list[Array]:
        """The poses to report: a lost part stays at its last explained pose (its tracker is
        put back there, so points that are not its own do not drag it away)."""
        lost = self.lost
        for k, t in enumerate(self.trackers):
            if lost[k]:
                t.reset(self._held[k], t.covariance)
                poses[k] = self._held[k].copy()
            elif self._misses[k] == 0:
                self._held[k] = poses[k].copy()
        return poses

    def _claimed(self, points: Array, reach: float = 0.008) -> NDArray[np.intp]:
        """Per point, the part whose model (at its last pose) lies within `reach`; -1 none."""
        from scipy.spatial import cKDTree

        best = np.full(len(points), np.inf)
        owner = np.full(len(points), -1, dtype=np.intp)
        if len(self.trackers) < 2:
            return owner
        for k, t in enumerate(self.trackers):
            T = t.world_T_part
            d, _ = cKDTree(t.model_points).query((points - T[:3, 3]) @ T[:3, :3])
            take = (d < reach) & (d < best)
            best[take], owner[take] = d[take], k
        return owner

    def reregister(self) -> list[Array] | None:
        """Put every tracker back onto a fresh frame's segment of its part; the new poses.

        The check before the loop stops (:func:`~artreg.control.loop.run_to_goal`): a track
        that drifted through a drag (revolute standard 612: tracked 0.4 / 1.4 cm from the
        goal, 5.8 / 5.4 cm by the simulator) is replaced by each part's model registered
        afresh (:func:`~artreg.control.goal.relocate`) onto the segment that matches the
        part's first-frame segment in colour and size
        (:func:`~artreg.control.goal.match_parts`). None, with the tracks kept, when the
        frame has too few parts or fails to segment, or the first-frame segments are not
        known (trackers :meth:`adopt`-ed).
        """
        from artreg.control.goal import match_parts, relocate

        if len(self.parts) != self.n:
            return None
        try:
            _, found = self.segment()
        except Exception as exc:  # as in _scene: a frame that fails to segment says nothing
            self.last_error = f"{type(exc).__name__}: {exc}"
            return None
        mapping = match_parts(found, self.parts)  # fresh segment -> tracked part
        ordered = [found[g] for g, _ in sorted(mapping.items(), key=lambda kv: kv[1])]
        poses = [np.array(P) for P in relocate(self.trackers, ordered)]
        self._misses = [0] * self.n
        self._held = [P.copy() for P in poses]
        return poses

    def surface(self) -> Array:
        """Every part's model points where the tracker has it now, world frame, (M, 3)."""
        if not self.trackers:
            return np.zeros((0, 3))
        out = []
        for t in self.trackers:
            T = t.world_T_part
            out.append(t.model_points @ T[:3, :3].T + T[:3, 3])
        return np.concatenate(out)
