"""One exploration of a two-part object: observe, decide, act, observe, update the belief.

Robot-agnostic: the arms and pads come in as ``artreg.robots`` Protocols and the parts'
poses from a :class:`PartObserver` (segmentation plus the tracker on a real robot or in the
simulator). The camera rides on the holding arm (paper Sec. 4.1), so the observer is asked
for frames while a push runs (that arm stands still) but not during a hold-pull: the
iteration then has one frame before and one after, taken once both arms are home.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from artreg import se3
from artreg.interaction.actions import ActionConfig, PartBox, plan_hold_pull
from artreg.interaction.approach import are_stacked, plan_clear_push
from artreg.interaction.belief import KinematicBelief
from artreg.interaction.execution import ActionResult, execute_hold_pull, execute_push
from artreg.interaction.joints import (
    JointEstimate,
    estimate_joint,
    hinge_inliers,
    relative_poses,
    resolve_hinge_ambiguities,
    to_urdf,
)
from artreg.interaction.policy import Decision, GreedyPolicy
from artreg.robots.robot import Robot

__all__ = [
    "ExplorationResult",
    "LookAlikeObserver",
    "PartObserver",
    "RestingPartObserver",
    "StepRecord",
    "ViewCheckObserver",
    "explore_pair",
    "resting_on_other",
]

Array = NDArray[np.float64]


class PartObserver(Protocol):
    """Where the parts are: segmentation once, then one tracked frame per call."""

    def start(self) -> list[PartBox]:
        """Segment the scene; return the two parts' boxes and start tracking them."""
        ...

    def track(self, motions: Sequence[Array] = ()) -> list[Array]:
        """Take a frame; return each part's ``world_T_part``.

        `motions` are candidate world-frame motions of any part since the last frame (the
        commanded push or pull): a tracker whose part jumped tries them besides standing
        still, since a 5 cm pull outruns its gate.
        """
        ...


# Optional capabilities of an observer: the exploration uses each where it is offered.


@runtime_checkable
class LookAlikeObserver(Protocol):
    """An observer that knows which poses each part's view fits as well as the true one."""

    def look_alikes(self) -> list[Array]:
        """Per part, (M, 4, 4) part-frame transforms (identity first) to poses its view fits
        as well, such as a cube's quarter turns; a revolute estimate then picks, per view,
        the look-alikes that make the views one hinge
        (:func:`~artreg.interaction.joints.resolve_hinge_ambiguities`)."""
        ...


@runtime_checkable
class RestingPartObserver(Protocol):
    """An observer that can tell a part resting on the other (a lid on its base)."""

    def resting_part(self) -> int | None:
        """The part resting on the other at the start, None side by side: a hold-pull of
        such a pair pulls round the held part (:func:`resting_on_other`)."""
        ...


@runtime_checkable
class ViewCheckObserver(Protocol):
    """An observer that can tell a view at rest its parts' models no longer explain."""

    def explains_view(self) -> bool:
        """False when the last view at rest is not what the parts' models, at their tracked
        poses, look like (the pair fell over, or left the view): the exploration then
        stops (:attr:`ExplorationResult.fell`)."""
        ...


@dataclass(frozen=True)
class StepRecord:
    """One action of an exploration.

    Attributes
    ----------
    decision : Decision
    result : ActionResult
    verdict : str
    belief : str
        After the action.
    frames : int
        Frames observed in the iteration (before, during and after).
    spent : bool
        The action counts against the budget: False when its approach was blocked and
        nothing moved (the hand never reached the part).
    """

    decision: Decision
    result: ActionResult
    verdict: str
    belief: str
    frames: int
    spent: bool = True


@dataclass
class ExplorationResult:
    """What an exploration found.

    Attributes
    ----------
    joint_type : {"rigid", "revolute", "prismatic"}
    final : bool
        The belief became final within the budget.
    steps : list of StepRecord
    estimate : JointEstimate
        The joint of type `joint_type` fitted to the views at rest (before the first action
        and after each; a hinge to those of them one hinge explains, `used`), in part 0's
        frame.
    poses : (K, 2, 4, 4) float64
        Every tracked ``world_T_part`` of both parts, in frame order.
    boxes : list of PartBox
        The parts' boxes at the start.
    rest_poses : (I + 1, 2, 4, 4) float64
        The views at rest the estimate is fitted to: before the first action, after each
        (for a revolute estimate, with each part's look-alike pose the fit chose, if the
        observer is a :class:`LookAlikeObserver`).
    used : (I + 1,) bool
        Which of `rest_poses` the estimate is fitted to (a hinge: the views one hinge
        explains, :func:`~artreg.interaction.joints.hinge_inliers`; other types: all).
    fell : bool
        The observer found the view after the last action unexplained by the parts' models
        (``explains_view``): the pair fell over, or left the view. That action's verdict is
        void, the exploration stopped there, and the estimate is fitted to the views before
        it (`rest_poses` leaves that view out; the start's view alone is given twice).
    stop_reason : str
        Why the exploration stopped: the policy's reason ("revolute is final", "budget of 8
        actions spent", "16 attempts, most of them blocked", ...) or "the view no longer
        fits the parts (fell over?)".
    """

    joint_type: str
    final: bool
    steps: list[StepRecord]
    estimate: JointEstimate
    poses: Array
    boxes: list[PartBox] = field(default_factory=list)
    rest_poses: Array | None = None
    used: NDArray[np.bool_] | None = None
    fell: bool = False
    stop_reason: str = ""

    def urdf(self, parent: str = "part0", child: str = "part1", name: str = "joint") -> str:
        """The estimated joint as a URDF ``<robot>`` (part 0 the parent, at the first view)."""
        rest = self.poses[:1] if self.rest_poses is None else self.rest_poses[:1]
        ref = relative_poses(rest[:, 0], rest[:, 1])[0]
        return to_urdf(self.estimate, ref, parent=parent, child=child, name=name)

    @property
    def start_pose(self) -> Array:
        """Part 0's ``world_T_part`` at the first view at rest (the start's)."""
        return self.poses[0, 0] if self.rest_poses is None else self.rest_poses[0, 0]

    @property
    def final_pose(self) -> Array:
        """Part 0's ``world_T_part`` at the last view at rest: where the estimate's axis is
        put into the world (:meth:`JointEstimate.in_world`)."""
        return self.poses[-1, 0] if self.rest_poses is None else self.rest_poses[-1, 0]

    @property
    def actions(self) -> int:
        """Number of actions spent (those whose hand was blocked on the way and moved
        nothing are not; :attr:`attempts` counts every one)."""
        return sum(s.spent for s in self.steps)

    @property
    def attempts(self) -> int:
        """Number of actions tried, blocked ones included."""
        return len(self.steps)


def resting_on_other(observer: PartObserver, boxes: Sequence[PartBox]) -> int | None:
    """The part resting on the other at the start, or None: by the observer's points
    (:class:`RestingPartObserver`, if it is one) and by the boxes' footprints
    (:func:`are_stacked`).

    Either alone also holds for some pairs side by side: the boxes for seeds 11 and 30 of
    every class, the points for seeds 20, 31 and 33 (a taller part's low side face hidden).
    Both miss some stacked pairs (a base seen as a strip gets a box that can miss its lid's
    footprint): None then, and the hold-pull pulls away from the held part as side by side.
    """
    if not isinstance(observer, RestingPartObserver):
        return None
    if len(boxes) != 2 or not are_stacked(boxes[0], boxes[1]):
        return None
    part = observer.resting_part()
    return part if part in (0, 1) else None


def _moved(a: Array, b: Array, translation: float, rotation: float) -> bool:
    xi = se3.minus(b, a)
    return bool(np.linalg.norm(xi[:3]) >= translation or np.linalg.norm(xi[3:]) >= rotation)


def explore_pair(
    observer: PartObserver,
    robot: Robot,
    *,
    consistent: int = 3,
    max_actions: int = 8,
    config: ActionConfig | None = None,
    first: int | None = None,
    heading: Array | None = None,
    report: Callable[[str], None] | None = None,
    settle_frames: int = 3,
    track_during_push: bool = True,
    noise: Array | None = None,
    targets: tuple[float | None, float | None] | None = None,
    slide_target: float | None = None,
    verdict_noise: Array | None = None,
) -> ExplorationResult:
    """Explore a two-part object until the kinematic belief is final (paper Sec. 3.4).

    Parameters
    ----------
    observer : PartObserver
    robot : Robot
        Its tool arm pushes, and grasps and pulls, with its pads (index 0 pushes); its
        camera arm holds during hold-pulls, and comes back to where it started (the view)
        after each.
    consistent : int
        Consistent iterations that make the belief final.
    max_actions : int
        Action budget.
    config : ActionConfig, optional
    first : int, optional
        The part pushed first; default the one whose top is higher (a part on top of the
        other), else the smaller.
    heading : (3,) float, optional
        First push heading (world); default away from the pusher's tool, horizontally.
    report : callable(str), optional
        Called with a line after every action (the belief so far).
    settle_frames : int
        Frames taken at rest after each action (and at the start); the last is the
        iteration's "after" view, from which the verdict and the joint fit are made.
    track_during_push : bool
        Track the parts while a push runs (``config.segments`` frames); False observes only
        before and after, as for hold-pulls (the observer then gets the whole push as a
        candidate motion).
    noise : (6,) array_like, optional
        The observer's one-sigma pose noise per part at a view at rest (m, m, m, rad, rad,
        rad), for the joint estimate's uncertainty (:func:`estimate_joint`).
    targets : (float or None, float or None), optional
        Axis (rad) and pivot (m) one-sigma targets, with `noise` (None: not checked): once
        the belief is a final "revolute", the hinge is turned further
        (:meth:`GreedyPolicy.refine`, within the budget) while the estimate's axis or pivot
        uncertainty is above its target.
    slide_target : float, optional
        Radians, with `noise` (None: not checked): once the belief is a final "prismatic"
        whose slide one pull alone has shown, the slide is pulled once more
        (:meth:`GreedyPolicy.refine`) when the estimate's axis uncertainty is above this. With
        one slid view the jackknife of the fit leaves the slide out, so that uncertainty is
        large whatever the view (9.7-52 degrees, prismatic seeds 0-19), and the largest went
        with a view nothing checks (prismatic seed 19: 52 degrees, the axis 8 degrees off; a
        second pull gave 5.3 and 4.8).
    verdict_noise : (6,) array_like, optional
        The noise per part of the change from one view at rest to the next (same units as
        `noise`), for each action's verdict, which compares the views before and after it
        (:class:`KinematicBelief`); default `noise`. A tracker's error at a view is mostly
        a bias the next view keeps, so this is smaller than `noise` (the pipeline's
        :attr:`~artreg.pipeline.ExploreSettings.verdict_noise`).

    Returns
    -------
    ExplorationResult
    """
    config = ActionConfig() if config is None else config
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be an artreg.robots.Robot, got {type(robot).__name__}")
    pusher, pusher_sensors, holder = robot.tool_arm, robot.tactile, robot.camera_arm
    if isinstance(settle_frames, bool) or not isinstance(settle_frames, int) or settle_frames < 1:
        raise ValueError(f"settle_frames must be an int >= 1, got {settle_frames!r}")
    boxes = observer.start()
    if len(boxes) != 2:
        raise ValueError(f"observer.start() must find 2 parts, found {len(boxes)}")
    start_boxes = list(boxes)
    on_top = resting_on_other(observer, boxes)
    poses = [np.array(observer.track())]
    for _ in range(settle_frames - 1):
        poses.append(np.array(observer.track()))
    static = [poses[-1]]  # at rest, arms home: one per iteration boundary
    if first is None:
        tops = [b.top for b in boxes]
        if abs(tops[0] - tops[1]) > 0.01:
            first = int(np.argmax(tops))
        else:
            first = int(np.argmin([b.extents[0] * b.extents[1] for b in boxes]))
    ee = pusher.state().world_T_ee[:3, 3]
    if heading is None:
        mid = (boxes[0].center + boxes[1].center) / 2
        heading = mid - ee
    # Pull the part whose grasp point (its edge away from the other) is nearer the pulling
    # arm; the other arm holds the other part, so the arms stay on their own sides.
    grasps = [plan_hold_pull(boxes[1 - i], boxes[i], config).grasp_point for i in (0, 1)]
    pull = int(np.argmin([np.linalg.norm((g - ee)[:2]) for g in grasps]))
    policy = GreedyPolicy(first=first, heading=heading, pull=pull, max_actions=max_actions)
    belief = KinematicBelief(consistent, noise=noise if verdict_noise is None else verdict_noise)
    steps: list[StepRecord] = []
    thr = belief.thresholds
    if slide_target is not None and noise is None:
        raise ValueError("slide_target needs noise")
    if (targets is None and slide_target is None) != (noise is None):
        raise ValueError("noise and targets must be given together")
    if slide_target is not None and not (
        isinstance(slide_target, (int, float))
        and not isinstance(slide_target, bool)
        and slide_target >= 0
    ):
        raise ValueError(f"slide_target must be a non-negative number, got {slide_target!r}")
    alts = observer.look_alikes() if isinstance(observer, LookAlikeObserver) else None
    stop_reason = ""
    while True:
        decision = policy.decide(belief)
        if decision.kind == "stop" and belief.final and targets is not None:
            why, widened = _uncertain(np.array(static), belief.joint_type(), alts, noise, targets)
            if why:
                decision = policy.refine(belief, why, widened)
        if decision.kind == "stop" and belief.final and slide_target is not None:
            why = _slide_uncertain(np.array(static), belief, noise, slide_target)
            if why:
                decision = policy.refine(belief, why)
        if decision.kind == "stop":
            stop_reason = decision.reason
            if report is not None:
                report(f"stop: {decision.reason}")
            break
        k = decision.part
        frames = [poses[-1]]
        if decision.kind == "push":
            assert decision.heading is not None
            box = boxes[k]
            sign = 1.0 if box.axis(1) @ decision.heading >= 0 else -1.0
            # The planned push, or another face or point of the part where the hand gets
            # down and through clear of the other part (a lid overhanging its base).
            action, _ = plan_clear_push(box, sign, [boxes[1 - k]], config, decision.heading)
            done = replace(decision, heading=action.direction)
            step = config.push_distance / config.segments

            def on_progress(
                _: float, d: Array = action.direction, s: float = step, out: list = frames
            ) -> None:
                shift = np.eye(4)
                shift[:3, 3] = s * d
                out.append(np.array(observer.track([shift])))

            progress = on_progress if track_during_push else None
            result = execute_push(pusher, pusher_sensors, action, config, progress)
            shift = np.eye(4)
            shift[:3, 3] = (step if track_during_push else result.travelled) * action.direction
            frames.append(np.array(observer.track([shift])))
        else:
            # A part on top of the other is pulled round the held part's centre: a pin lies
            # where they overlap, and a pull away from the held part runs through it.
            about = boxes[1 - k].center if on_top is not None else None
            hold = plan_hold_pull(boxes[1 - k], boxes[k], config, turn_about=about)
            done = decision
            result = execute_hold_pull(holder, pusher, pusher_sensors, hold, config)
            shift = np.eye(4)
            shift[:3, 3] = result.travelled * hold.pull_direction
            frames.append(np.array(observer.track([shift])))
        # Frames at rest with both arms home: the tracker converges on a clear view.
        for _ in range(settle_frames - 1):
            frames.append(np.array(observer.track()))
        static.append(frames[-1])
        # A view the parts' models no longer explain (a push knocked the pair over: six of
        # 120 revolute-top seeds) tells nothing about the joint, and actions planned on the
        # parts' boxes no longer reach them: stop, and fit the views before.
        fell = isinstance(observer, ViewCheckObserver) and not observer.explains_view()
        stack = np.array(frames)
        # A push is informative when the tracked parts moved, whichever surface of the hand
        # touched (the verdict rests on the observed motion; the pads guard the action). A
        # hold-pull is informative exactly when the grasp held: nothing moving is then an
        # answer, and parts bumped by an approach that never grasped are not.
        shifted = any(
            _moved(stack[0, i], stack[-1, i], thr.min_translation / 3, thr.min_rotation / 3)
            for i in range(2)
        )
        # A push whose hand was stopped on its way down never pushed: whatever it bumped
        # moved in no controlled way, and its verdict is void (the motion is still tracked).
        moved = result.contact if decision.kind == "hold-pull" else shifted
        if result.stopped_by == "approach_blocked":
            moved = False
        rest = np.array(static[-2:])
        rel = relative_poses(rest[:, 0], rest[:, 1])
        if decision.kind == "hold-pull" and result.stopped_by == "contact_lost":
            # A pull that lost the part after starting a relative slide too short for a
            # verdict (prismatic seed 6: 1.2 cm, the simulated slide moved 1.19 cm) was cut
            # short, not resisted: void, so the policy pulls again (the other part). A pull
            # that lost the part with no relative slide (a rigid pair resisting) stays an
            # answer.
            slid = float(np.linalg.norm(rel[1, :3, 3] - rel[0, :3, 3]))
            if thr.min_translation / 3 <= slid < thr.min_translation:
                moved = False
        # A hand stopped on its way to the part that moved nothing did not act: it does not
        # spend the budget (the policy varies the action next).
        spent = not (result.stopped_by == "approach_blocked" and not shifted)
        if fell:
            moved = False
        # The verdict compares the views at rest before and after: frames during a push see
        # the hand and the parts moving, and track them less well.
        b = belief.update(decision.kind, k, rel, moved)
        # The policy's "the other way" and "the same way" mean the push as it went: the
        # heading asked for only picks the sign of the part's Vy, and once the pair has turned
        # (a push turns it) the heading's negation can give that sign again.
        policy.record(done, spent)
        poses.extend(frames[1:])
        boxes = [boxes[i].moved(stack[-1, i] @ se3.inverse(stack[0, i])) for i in range(2)]
        it = belief.history[-1]
        steps.append(StepRecord(decision, result, it.verdict, b, len(frames), spent))
        if report is not None:
            report(
                f"{len(steps)}: {decision.kind} part {k} ({decision.reason}) -> "
                f"{it.verdict} (turn {np.degrees(it.rotation):.1f} deg, "
                f"slide {100 * it.translation:.1f} cm, {result.stopped_by or 'ok'}"
                f"{'' if spent else ', not counted'}); "
                f"belief {b}{' (final)' if belief.final else ''}"
            )
        if fell:
            static.pop()
            stop_reason = "the view no longer fits the parts (fell over?)"
            if report is not None:
                report(f"stop: {stop_reason}")
            break
    kind = belief.joint_type()
    # A pair that fell at the first action leaves the start's view alone: nothing was seen
    # move, so the fit is of that view against itself (a rigid joint over no range).
    views = static if len(static) >= 2 else static * 2
    est, rest, used = _fit(np.array(views), kind, alts, noise)
    return ExplorationResult(
        kind,
        belief.final,
        steps,
        est,
        np.array(poses),
        start_boxes,
        rest,
        used,
        fell,
        stop_reason,
    )


def _fit(
    static: Array,
    kind: str,
    alts: list[Array] | None,
    noise: Array | None,
    robust: bool = True,
) -> tuple[JointEstimate, Array, NDArray[np.bool_]]:
    """The joint of type `kind` fitted to the views at rest, the views (for a hinge, with
    each part's look-alike pose the fit chose, given the look-alikes) and which of them
    the fit used (a hinge, if `robust`: those one hinge explains, :func:`hinge_inliers`;
    else all)."""
    rest = static
    rel = relative_poses(rest[:, 0], rest[:, 1])
    used = np.ones(len(rest), dtype=bool)
    if kind == "revolute" and len(rest) >= 3:
        if alts is not None:
            c0, c1 = resolve_hinge_ambiguities(rel, *alts)
            rest = np.stack([rest[:, 0] @ alts[0][c0], rest[:, 1] @ alts[1][c1]], axis=1)
            rel = relative_poses(rest[:, 0], rest[:, 1])
    est = estimate_joint(rel, kind=kind, noise=noise)
    if robust and kind == "revolute" and len(rest) >= 3:
        # A view whose track went wrong (a base tracked from a strip of side face, a lid
        # from a few points) moves every view's pivot in a least-squares fit. The views
        # one hinge explains replace all only when they fix the pivot better: judged by a
        # hinge the views hardly fix, a view is not clearly off (revolute-top seed 11,
        # 40 degrees of arc, pivot sd 13 cm: two views left out took the pivot 3.1 -> 20.8
        # mm off and its sd to 25 cm; seed 13: 10.0 -> 0.9 mm, sd 8.7 -> 5.0 mm).
        keep = hinge_inliers(rel)
        if not keep.all():
            fewer = estimate_joint(rel[keep], kind=kind, noise=noise)
            if fewer.pivot_std < est.pivot_std:
                est, used = fewer, keep
    return est, rest, used


def _slide_uncertain(
    static: Array,
    belief: KinematicBelief,
    noise: Array | None,
    slide_target: float,
) -> str:
    """Why a final slide shown by one pull only wants a second pull, in words (empty: it
    does not): the fitted slide axis's uncertainty is above `slide_target` (rad)."""
    if belief.joint_type() != "prismatic":
        return ""
    slid = [it for it in belief.history if it.action == "hold-pull" and it.verdict == "prismatic"]
    if len(slid) != 1:
        return ""
    est, _, _ = _fit(static, "prismatic", None, noise)
    # NaN (unknown) is not good enough either.
    if est.axis_std_deg <= np.degrees(slide_target):
        return ""
    return f"axis sd {est.axis_std_deg:.1f} deg"


def _uncertain(
    static: Array,
    kind: str,
    alts: list[Array] | None,
    noise: Array | None,
    targets: tuple[float | None, float | None],
) -> tuple[str, bool]:
    """Why the hinge estimate (:func:`_fit`) is not yet good enough, in words (empty: it
    is, or it is no hinge), and whether the last view widened the arc of the earlier ones.

    Over a small arc a pivot is fixed by a few degrees of tracked turn, and a square
    part's look-alikes fit about as well as its tracked poses: the noise-propagated
    uncertainty is then large, and falls as the arc widens.
    """
    if kind != "revolute":
        return "", True
    # All views: while they disagree (a track gone wrong at some), the least-squares fit's
    # uncertainty stays up and the hinge is turned further; the estimate of the views the
    # robust fit keeps can meet the target from fewer, wrong, views (revolute-top seed 11:
    # 3 fewer pushes, pivot 3.1 -> 13.0 mm when this check used the robust fit).
    est, rest, _ = _fit(static, kind, alts, noise, robust=False)
    rel = relative_poses(rest[:, 0], rest[:, 1])
    turns = se3.log(se3.compose(rel, se3.inverse(rel[0])))[:, 3:] @ est.axis
    widened = bool(turns[-1] > turns[:-1].max() or turns[-1] < turns[:-1].min())
    out = []
    # NaN (unknown) is not good enough either.
    if targets[0] is not None and not est.axis_std_deg <= np.degrees(targets[0]):
        out.append(f"axis sd {est.axis_std_deg:.1f} deg")
    if targets[1] is not None and not est.pivot_std <= targets[1]:
        out.append(f"pivot sd {100 * est.pivot_std:.1f} cm")
    return ", ".join(out), widened
