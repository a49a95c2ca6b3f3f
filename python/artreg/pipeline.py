"""The whole job on any robot: record the goal, find out how the object moves, drive it back.

Three calls, in the order a robot runs them (paper Secs. 3.4-3.5 and 4.3)::

    from artreg.pipeline import PipelineConfig, capture_goal, explore_object, drive_to_goal
    from artreg.robots import Robot

    robot = Robot(camera, camera_arm, tool_arm, tactile_pads)  # your driver's objects
    config = PipelineConfig()
    goal = capture_goal(robot, config)           # segment the object where it should be
    # ... the object is moved away (by a person, or by the exploration itself) ...
    found = explore_object(robot, goal, config)  # push / hold-pull: rigid, revolute, prismatic
    result = drive_to_goal(robot, goal, found, config)
    print(found.joint_type, result.reached, result.stop_reason)

The number of parts comes from perception (the goal frame's segments: one part, or the
two largest), the joint type from the exploration, and every threshold and budget from
`config` keyed by what was found, never by the truth: the simulated trials
(:mod:`artreg.trials`) and ``artreg demo`` run exactly these calls with the default config.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import se3
from artreg.control.goal import consistent_goals, goal_poses, match_parts
from artreg.control.loop import ControlResult, run_to_goal
from artreg.control.observer import SegmentTracker
from artreg.control.push import PushControlConfig
from artreg.interaction.actions import ActionConfig, PartBox
from artreg.interaction.observer import PairObserver, split_by_colour, support_height
from artreg.interaction.session import ExplorationResult, explore_pair
from artreg.interaction.views import ViewConfig
from artreg.observe import ObserverConfig
from artreg.robots.robot import Robot
from artreg.robots.types import RGBDFrame

__all__ = [
    "ControlSettings",
    "Exploration",
    "ExploreSettings",
    "Goal",
    "PipelineConfig",
    "capture_goal",
    "drive_to_goal",
    "explore_object",
    "loop_settings",
]

Array = NDArray[np.float64]
log = logging.getLogger(__name__)


def _frozen(d: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(dict(d))


@dataclass(frozen=True)
class ExploreSettings:
    """The exploration stage (:func:`~artreg.interaction.session.explore_pair`).

    Attributes
    ----------
    actions : ActionConfig
        Push and hold-pull geometry: tracked frames per 10 cm push (``segments``: 6 gives
        ~1.7 cm of motion between frames, within the tracker's gate) and free-space travel
        to and from actions (straight tool lines from the camera arm's view fail at the reach
        limit and block hold-pulls). Its ``support_z`` is replaced by the perceived support
        plane's height.
    max_actions, consistent, settle_frames : int
        The action budget, the consistent iterations that make the belief final, and the
        frames at rest after each action.
    pose_noise : (6,) tuple of float
        The tracker's pose noise per part at a view at rest (m, m, m, rad, rad, rad), for the
        joint estimate's uncertainty: 2 mm and 2 degrees, between the median (0.8 mm, 0.5
        degree) and the 90th percentile (6-18 mm, 4-20 degrees) of the tracked errors at the
        views at rest of hinge trials (seeds 0-19, development).
    verdict_noise : (6,) tuple of float
        The noise per part of the *change* of a view at rest into the next (same units), for
        the verdicts (:class:`~artreg.interaction.belief.KinematicBelief`): an action's
        verdict compares the views before and after it, and most of a view's error against
        the truth (`pose_noise`) is a bias the next view keeps (the same model, the same
        look-alike turn), which every model's free pose absorbs. Orientation 1 degree: the
        rms change of the relative orientation, per axis and view, about the axes the joint
        cannot turn about, is 0.14 (slides), 0.34 (side hinges) and 1.29 degrees (stacked
        hinges; 0.91 per part), and 0 for rigid pairs. Position 2 mm, as `pose_noise`
        (left there: the change off the joint's path, 0.2-1.5 mm rms relative, is 9.8 mm
        for stacked lids, heavy-tailed -- median 2.1, 90th percentile 30 mm -- and no one
        value fits both; at 1 mm more pushes' tracked shifts read as slides). Development
        trials (stacked seeds 0-29, the other classes' 0-25; ``benches/bench_joint_refit.py
        --changes``).
    pivot_target : float
        One-sigma target of a hinge's pivot (m): the hinge is turned further while the
        estimate's pivot is more uncertain, within the budget.
    slide_target : float
        A slide shown by one pull is pulled once more when its axis sd is above this
        (radians): from one slid view the sd says little (9.7-39.7 degrees at slides of seeds
        0-18, whose axes were 0.1-4.2 off; 52 at seed 19, 8.0 off); 45 degrees flags the worst
        fits only.
    """

    actions: ActionConfig = field(
        default_factory=lambda: ActionConfig(segments=6, free_travel=True)
    )
    max_actions: int = 8
    consistent: int = 3
    settle_frames: int = 2
    pose_noise: tuple[float, ...] = (2e-3, 2e-3, 2e-3, *(float(np.radians(2.0)),) * 3)
    verdict_noise: tuple[float, ...] = (2e-3, 2e-3, 2e-3, *(float(np.radians(1.0)),) * 3)
    pivot_target: float = 0.01
    slide_target: float = float(np.radians(45.0))


@dataclass(frozen=True)
class ControlSettings:
    """The goal-driven control stage (:func:`~artreg.control.loop.run_to_goal`), keyed by
    the joint type the exploration found ("rigid" for a single object).

    Attributes
    ----------
    push_segments : int
        Tracked frames during a 3 cm push: 1.5 cm between frames, inside the 2 cm gate.
    max_steps : mapping of str to int
        Action budget per joint type.
    tolerance : mapping of str to float
        The loop drives the tracked parts to within this of their goal (m): a single object
        to 1 cm, so the tracker's error and a last push's slide still land inside the 2 cm
        success radius; a hinged pair to 1.5 cm (both parts inside 1 cm at once costs many
        pushes that trade one part's error for the other's); a slide to 1 cm (a part past
        its goal along the slide is dragged back).
    drag_fallback : bool
        Grasp and drag a part where no push towards its goal can be run (and hinged pairs
        while far from the goal).
    free_travel : tuple of str
        Joint types whose actions travel in joint space (no IK per control tick).
    """

    push_segments: int = 2
    max_steps: Mapping[str, int] = field(
        default_factory=lambda: _frozen({"rigid": 25, "revolute": 40, "prismatic": 12})
    )
    tolerance: Mapping[str, float] = field(
        default_factory=lambda: _frozen({"rigid": 0.01, "revolute": 0.015, "prismatic": 0.01})
    )
    drag_fallback: bool = True
    free_travel: tuple[str, ...] = ("revolute",)


@dataclass(frozen=True)
class PipelineConfig:
    """One configuration for the whole job, on a real robot and in every simulated trial.

    Attributes
    ----------
    observer : ObserverConfig
        The multi-start tracking both stages' observers share.
    views : ViewConfig
        The exploration observer's explanations of a view at rest.
    explore : ExploreSettings
    control : ControlSettings
    segmentation : artreg.perception.SegmentationConfig or None
        None: perception's defaults.
    """

    observer: ObserverConfig = field(default_factory=ObserverConfig)
    views: ViewConfig = field(default_factory=ViewConfig)
    explore: ExploreSettings = field(default_factory=ExploreSettings)
    control: ControlSettings = field(default_factory=ControlSettings)
    segmentation: Any = None


@dataclass(frozen=True, eq=False)
class Goal:
    """The object in its goal configuration, as one segmented frame saw it.

    Attributes
    ----------
    frame : RGBDFrame
    parts : list of artreg.perception.Part
        One part, or the two largest segments (largest first): the part count comes from
        perception.
    support_height : float
        The support plane's height (world z), from the frame's RANSAC plane.
    """

    frame: RGBDFrame
    parts: list[Any]
    support_height: float


@dataclass(eq=False)
class Exploration:
    """What the exploration found, and the observer whose trackers carry on into control.

    Attributes
    ----------
    joint_type : {"rigid", "revolute", "prismatic"}
        "rigid" for a single part (nothing to explore).
    result : ExplorationResult or None
        None for a single part.
    observer : PairObserver or SegmentTracker
    boxes : list of PartBox
        The parts' boxes where the exploration left them.
    """

    joint_type: str
    result: ExplorationResult | None
    observer: Any
    boxes: list[PartBox]

    @property
    def parts(self) -> int:
        """How many parts were explored."""
        return len(self.boxes)


def capture_goal(robot: Robot, config: PipelineConfig | None = None) -> Goal:
    """Segment one frame of the object where it stands: its goal configuration.

    A frame with one segment of two clear colours is split into two parts (a pair whose
    parts perception merged); more than two segments keep the two largest.

    Raises
    ------
    RuntimeError
        Nothing stands on a level support plane in the frame.
    """
    from artreg.perception import segment_frame
    from artreg.perception.segment import SegmentationConfig

    config = config or PipelineConfig()
    seg_cfg = config.segmentation or SegmentationConfig()
    frame = robot.camera.capture()
    seg = segment_frame(frame, robot.arm_states(), seg_cfg)
    height = support_height(seg.plane)  # raises without a level plane
    assert seg.plane is not None
    parts = sorted(seg.parts, key=len, reverse=True)
    if not parts:
        raise RuntimeError("segmentation found no part on the support plane")
    if len(parts) == 1:
        parts = split_by_colour(parts[0], seg_cfg.min_part_points, seg.plane.normal)
    return Goal(frame, parts[:2], height)


def explore_object(
    robot: Robot,
    goal: Goal,
    config: PipelineConfig | None = None,
    report: Callable[[str], None] | None = None,
) -> Exploration:
    """Find how the object's parts are joined, by pushes and hold-pulls (paper Sec. 3.4).

    A single part (the goal's count) is rigid: it is only segmented and tracked. Two parts
    are explored with the pair observer until the kinematic belief is final or the budget
    is spent.
    """
    config = config or PipelineConfig()
    if len(goal.parts) == 1:
        single = SegmentTracker(robot, 1, config.observer, config.segmentation)
        boxes = single.start()
        return Exploration("rigid", None, single, boxes)
    ex = config.explore
    observer = PairObserver(robot, config.observer, config.views, config.segmentation)
    actions = replace(ex.actions, support_z=goal.support_height)
    result = explore_pair(
        observer,
        robot,
        consistent=ex.consistent,
        max_actions=ex.max_actions,
        config=actions,
        report=report,
        settle_frames=ex.settle_frames,
        noise=np.asarray(ex.pose_noise, dtype=np.float64),
        verdict_noise=np.asarray(ex.verdict_noise, dtype=np.float64),
        targets=(None, ex.pivot_target),
        slide_target=ex.slide_target,
    )
    first, last = result.poses[0], result.poses[-1]
    boxes = [b.moved(last[k] @ se3.inverse(first[k])) for k, b in enumerate(result.boxes)]
    return Exploration(result.joint_type, result, observer, boxes)


def drive_to_goal(
    robot: Robot,
    goal: Goal,
    found: Exploration,
    config: PipelineConfig | None = None,
    progress: Callable[[str], None] | None = None,
) -> ControlResult:
    """Push (or hold-pull, or drag) every part to its goal pose (paper Sec. 3.5).

    The exploration's trackers carry on. Each goal segment is paired with a tracked part by
    colour and size (:func:`~artreg.control.goal.match_parts`), each part's goal pose is its
    model registered onto its goal segment, and before driving every part is registered
    afresh on the current view (the exploration's actions can leave a track centimetres
    off). Tolerance and budget are those of the joint type found.
    """
    config = config or PipelineConfig()
    joint = found.joint_type
    n = found.parts
    if len(goal.parts) != n:
        raise ValueError(f"the goal has {len(goal.parts)} part(s), the exploration {n}")
    observer = SegmentTracker(robot, n, config.observer, config.segmentation)
    start_parts = found.observer.parts
    observer.adopt(found.observer.trackers, start_parts, goal.support_height)
    mapping = match_parts(goal.parts, start_parts)
    # A symmetric part's goal is ambiguous; the pair's relative yaw picks its equivalent. The
    # reference is the relative yaw where the exploration started, not where it left the
    # pair: its actions open a hinge by tens of degrees.
    ref = (
        found.result.poses[0]
        if found.result is not None
        else [t.world_T_part for t in observer.trackers]
    )
    goal_T = consistent_goals(goal_poses(observer.trackers, goal.parts, mapping), ref)
    if observer.reregister() is not None:
        log.info("tracks re-registered on the current view")
    else:
        log.info("kept the exploration's tracks (%s)", observer.last_error or "no fresh view")
    boxes = found.boxes
    if found.result is not None:
        # The boxes of the start, carried by each part's tracked motion since.
        first, now = found.result.poses[0], observer.track()
        boxes = [b.moved(now[k] @ se3.inverse(first[k])) for k, b in enumerate(found.result.boxes)]
    settings = loop_settings(config, joint, goal.support_height)
    return run_to_goal(observer, boxes, goal_T, robot, progress=progress, **settings)


def loop_settings(config: PipelineConfig, joint: str, support_height: float) -> dict[str, Any]:
    """The control loop's keyword arguments (:func:`~artreg.control.loop.run_to_goal`) for
    the joint type found: tolerance, budget and action geometry, from `config`."""
    ctl = config.control
    return {
        "joint": joint,
        "config": PushControlConfig(tolerance=ctl.tolerance[joint]),
        "action_config": ActionConfig(
            segments=ctl.push_segments,
            free_travel=joint in ctl.free_travel,
            support_z=support_height,
        ),
        "max_steps": ctl.max_steps[joint],
        "drag_fallback": ctl.drag_fallback,
    }
