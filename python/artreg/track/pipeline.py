"""Segment and track a stream of recorded frames, one frame at a time.

The same code runs live (frames straight from a camera or the simulator) and on replay (a
recording folder or a bag), so a replay of recorded frames gives the live trajectories.

A frame is a :class:`~artreg.recording.RecordedFrame`, an :class:`~artreg.robots.RGBDFrame`
(a camera's), or a bare cloud: an (N, 3) array or an Open3D point cloud in the world frame
(non-finite points dropped; its time is the frame's number).

Per frame: :func:`artreg.perception.segment_frame` on the frame's RGB-D image (a cloud with
camera intrinsics is projected into one); a cloud without intrinsics (an unorganised
PointCloud2, a bare cloud) is segmented as a cloud (support plane, Euclidean clusters). On
the first frame with parts, one :class:`~artreg.Tracker` per part from its segment (model
completed down to the fitted support plane); afterwards a :class:`~artreg.MultiTracker`
update with every segment's points and the tactile contact points. A frame without parts,
or one the segmentation raises on, is a predict-only frame. The robot's body is removed
through the frame's ``robot_mask`` (a recording has joint positions, not the robot's
meshes, so the recorder masks the robot's pixels); frames without one are segmented whole.

With simulator ground truth in the frames (link poses and masks), each part is tied on its
first frame to the link most of its pixels show, and every later frame is scored as the
tracking error of docs/architecture.md ("Metrics"): the distance from the estimated origin
to the first-frame part frame carried by the link's true motion, in 3D and in the table
plane (XY).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import se3
from artreg._inputs import as_cloud, is_open3d
from artreg.recording.frame import RecordedFrame
from artreg.robots.types import RGBDFrame
from artreg.track._cloud import segment_cloud  # becomes artreg.perception's (issue 26)

__all__ = ["FrameResult", "FrameTracker", "PartState", "TrackConfig"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrackConfig:
    """Settings of :class:`FrameTracker`.

    Attributes
    ----------
    stride : int
        Every `stride`-th point of each segment goes to the tracker (the segment keeps all
        pixels; the filter needs far fewer).
    max_parts : int or None
        Track at most this many parts (the largest).
    min_force : float
        Taxels pressed with at least this many newtons are tactile contact points.
    tracker : artreg.TrackerConfig or None
        None: the default.
    segmentation : artreg.perception.SegmentationConfig or None
        None: the default.
    """

    stride: int = 2
    max_parts: int | None = None
    min_force: float = 0.05
    tracker: Any = None
    segmentation: Any = None

    def __post_init__(self) -> None:
        if isinstance(self.stride, bool) or not isinstance(self.stride, int) or self.stride < 1:
            raise ValueError(f"stride must be a positive int, got {self.stride!r}")
        if self.max_parts is not None and (
            isinstance(self.max_parts, bool)
            or not isinstance(self.max_parts, int)
            or self.max_parts < 1
        ):
            raise ValueError(f"max_parts must be a positive int or None, got {self.max_parts!r}")


@dataclass(frozen=True)
class PartState:
    """One part after one frame (a trajectory row).

    Attributes
    ----------
    world_T_part : (4, 4)
    covariance : (6, 6)
        Right tangent at the pose, ``(v, w)``.
    lost : bool
    inlier_fraction, mean_residual : float
        NaN on predict-only frames and on the first frame (no measurement update).
    gt_error, gt_error_xy : float or None
        Distance to the ground truth (m), when the frame carries it.
    gt_world_T_part : (4, 4) or None
        The true pose of the part frame (its first-frame pose carried by its link's true
        motion), when the frame carries ground truth.
    """

    world_T_part: Array
    covariance: Array
    lost: bool
    inlier_fraction: float
    mean_residual: float
    gt_error: float | None = None
    gt_error_xy: float | None = None
    gt_world_T_part: Array | None = None


@dataclass(frozen=True)
class FrameResult:
    """What one frame gave: its index and time, the segments and every part's state."""

    index: int
    timestamp: float
    segments: list[Any]
    parts: list[PartState]
    note: str | None = None
    ground_truth_links: list[str | None] = field(default_factory=list)


def _majority_link(frame: RecordedFrame, pixels: NDArray[np.int64]) -> str | None:
    if frame.object_ids is None or frame.link_ids is None or not len(pixels):
        return None
    body = frame.object_ids[pixels[:, 0], pixels[:, 1]].astype(np.int64)
    link = frame.link_ids[pixels[:, 0], pixels[:, 1]].astype(np.int64)
    ok = body >= 0
    if not ok.any():
        return None
    # One integer per (body, link) pair, so the most common pair is one bincount away.
    code = body[ok] * 4096 + (link[ok] + 1)
    values, counts = np.unique(code, return_counts=True)
    best = int(values[np.argmax(counts)])
    return f"{best // 4096}:{best % 4096 - 1}"


class FrameTracker:
    """Segments and tracks frames one at a time (see the module docstring).

    Parameters
    ----------
    config : TrackConfig, optional
    """

    def __init__(self, config: TrackConfig | None = None) -> None:
        from artreg.perception import SegmentationConfig
        from artreg.tracking import TrackerConfig

        self.config = config or TrackConfig()
        if not isinstance(self.config, TrackConfig):
            raise TypeError(f"config must be a TrackConfig, got {type(config).__name__}")
        self._seg_config = self.config.segmentation or SegmentationConfig()
        self._trk_config = self.config.tracker or TrackerConfig()
        self.trackers: list[Any] = []
        self.links: list[str | None] = []
        self._gt_T_part: list[Array | None] = []
        self.frames = 0

    @property
    def started(self) -> bool:
        """Whether the parts have been found (the trackers exist)."""
        return bool(self.trackers)

    def _state(self, frame: RecordedFrame, i: int, row: tuple[Any, ...]) -> PartState:
        """Part ``i``'s state, with its ground truth when the frame has it."""
        T, P, lost, frac, res = row
        key, rel = self.links[i], self._gt_T_part[i]
        if key is None or rel is None or key not in frame.ground_truth:
            return PartState(T, P, bool(lost), float(frac), float(res))
        truth = frame.ground_truth[key] @ rel
        d = T[:3, 3] - truth[:3, 3]
        e, exy = float(np.linalg.norm(d)), float(np.linalg.norm(d[:2]))
        return PartState(T, P, bool(lost), float(frac), float(res), e, exy, truth)

    def _as_frame(self, frame: Any) -> tuple[RecordedFrame, bool]:
        """The frame as a RecordedFrame, and whether it was a bare cloud."""
        if isinstance(frame, RecordedFrame):
            return frame, False
        if isinstance(frame, RGBDFrame):
            rec = RecordedFrame(
                timestamp=frame.timestamp,
                world_T_camera=frame.world_T_camera,
                intrinsics=frame.intrinsics,
                rgb=frame.rgb,
                depth=frame.depth,
                index=self.frames,
            )
            return rec, False
        if not (is_open3d(frame) or isinstance(frame, np.ndarray)):
            raise TypeError(
                "frame must be a RecordedFrame, an RGBDFrame or a cloud (an (N, 3) array or "
                f"an Open3D PointCloud), got {type(frame).__name__}"
            )
        cloud = as_cloud(frame, "frame")
        pts = np.asarray(cloud.points)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"frame: a cloud must have shape (N, 3), got {pts.shape}")
        ok = np.isfinite(pts).all(axis=1)
        colours = None if cloud.colors is None else cloud.colors[ok]
        rec = RecordedFrame(
            timestamp=float(self.frames),
            world_T_camera=np.eye(4),
            points=pts[ok],
            point_colors=colours,
            index=self.frames,
        )
        return rec, True

    def _segment(self, frame: RecordedFrame, bare: bool) -> tuple[list[Any], Any]:
        """The frame's parts and support plane: from its image, or from its cloud."""
        from artreg.perception import segment_frame

        if frame.has_image or frame.intrinsics is not None:
            seg = segment_frame(frame.to_rgbd(), None, self._seg_config)
            return seg.parts, seg.plane
        assert frame.points is not None  # a frame has an image or points
        T = frame.world_T_camera
        world = frame.points @ T[:3, :3].T + T[:3, 3]
        # A bare cloud's sensor position is unknown: the plane faces where most points are.
        cloud = segment_cloud(world, frame.point_colors, viewpoint=None if bare else T[:3, 3])
        return cloud.parts, cloud.plane

    def step(self, frame: RecordedFrame | RGBDFrame | Any) -> FrameResult:
        """Segment and track one frame (see the module docstring for what a frame is).

        Raises
        ------
        TypeError
            `frame` is none of the above.
        ValueError
            A bare cloud of the wrong shape.
        """
        from artreg.tracking import MultiTracker, Tracker

        frame, bare = self._as_frame(frame)
        self.frames += 1
        note = None
        try:
            segments, plane = self._segment(frame, bare)
        except (IndexError, ValueError) as exc:
            segments, plane, note = [], None, f"segmentation failed: {exc}"
        if self.config.max_parts is not None:
            segments = segments[: self.config.max_parts]
        if not self.trackers:
            if not segments or plane is None:
                return FrameResult(frame.index, frame.timestamp, segments, [], note or "no parts")
            for p in segments:
                try:
                    trk = Tracker.from_segment(
                        p.points,
                        self._trk_config,
                        up=plane.normal,
                        support_height=-float(plane.d),
                    )
                except ValueError as exc:  # e.g. a degenerate segment: no frame to track
                    note = f"a segment of {len(p.points)} points was not tracked: {exc}"
                    continue
                self.trackers.append(trk)
                key = _majority_link(frame, p.pixels)
                self.links.append(key)
                gt = frame.ground_truth.get(key) if key is not None else None
                self._gt_T_part.append(None if gt is None else se3.inverse(gt) @ trk.world_T_part)
            if not self.trackers:
                return FrameResult(frame.index, frame.timestamp, segments, [], note)
            states = [
                self._state(frame, i, (t.world_T_part, t.covariance, False, np.nan, np.nan))
                for i, t in enumerate(self.trackers)
            ]
            return FrameResult(
                frame.index, frame.timestamp, segments, states, note, list(self.links)
            )
        stride = self.config.stride
        segs = [p.points[::stride] for p in segments if len(p.points[::stride])]
        touch = frame.contact_points(self.config.min_force)
        if segs or len(touch):
            ests = (
                MultiTracker(self.trackers)
                .update(segs if segs else [np.zeros((0, 3))], touch if len(touch) else None)
                .estimates
            )
            rows = [
                (e.world_T_part, e.covariance, e.lost, e.inlier_fraction, e.mean_residual)
                for e in ests
            ]
        else:
            for t in self.trackers:
                t.predict()
            rows = [(t.world_T_part, t.covariance, t.lost, np.nan, np.nan) for t in self.trackers]
            note = note or "no parts: predicted"
        states = [self._state(frame, i, row) for i, row in enumerate(rows)]
        return FrameResult(frame.index, frame.timestamp, segments, states, note, list(self.links))
