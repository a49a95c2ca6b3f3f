"""The closed loop: track -> choose a push -> push one step -> repeat (paper Sec. 3.5, Fig. 2c).

Robot-agnostic: the parts' poses come from a
:class:`ControlObserver` (segmentation and the ArtReg tracker, on a
real robot or in the simulator), the actions run on ``artreg.robots`` arms and pads. The loop
ends when every part is within tolerance of its goal, as the tracker sees it, or when the step
budget is spent; whether the goal was really reached is for the caller to judge (in the
simulator, from its ground truth).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import se3
from artreg.control.drag import MAX_DRAG, execute_drag
from artreg.control.planner import (
    HingeStop,
    distances_to_goal,
    fold_choice,
    hinge_point,
    next_action,
    pull_distance,
    relative_yaw_error,
)
from artreg.control.push import (
    BearingPID,
    PushControlConfig,
    execute_goal_push,
    plan_fold_push,
    try_push,
)
from artreg.interaction.actions import ActionConfig, PartBox, PushAction, plan_hold_pull
from artreg.interaction.execution import ActionResult, execute_hold_pull
from artreg.robots.protocols import Arm, FreeSpaceArm, TactileSensor
from artreg.robots.robot import Robot

__all__ = [
    "STOP_REASONS",
    "ControlObserver",
    "ControlResult",
    "ControlStep",
    "LostFlagObserver",
    "ReregisterObserver",
    "SurfaceObserver",
    "run_to_goal",
]

Array = NDArray[np.float64]
#: Why the loop stops (:attr:`ControlResult.stop_reason`).
STOP_REASONS = (
    "goal reached",
    "part lost",
    "approach blocked",
    "goal out of reach",
    "budget spent",
)
#: Frames at rest the loop waits for a lost part to be found again before it stops.
LOST_PATIENCE = 5
#: With drags on, a hinged pair's part farther than this from its goal is grasped and
#: dragged towards it (at most 6 cm, :mod:`artreg.control.drag`) rather than pushed: the
#: pair is 20-28 cm long, the open gripper straddles what it pushes, and most pushes along
#: it were refused (BENCHMARKS.md, goal-driven control); nearer, pushes place it finer.
PAIR_DRAG_FAR = 0.04
#: Turns about the hinge (deg) tried as the dragged part's neighbour's motion.
DRAG_SWINGS = (0.0, -10.0, 10.0, -20.0, 20.0, -30.0, 30.0)
#: A far drag of a hinged pair's part also turns it (the wrist, :func:`execute_drag`'s
#: `turn`) by the angle between the line through the parts now and at the goal, when that
#: is more than `PAIR_TURN_MIN`, at most `PAIR_TURN_MAX` a drag (radians). A straight drag
#: cannot change the pair's heading: dragged one part after the other, the pair shuttled
#: with its heading far off (standard 613, 616, 619 at 730fc56).
PAIR_TURN_MIN = np.radians(5.0)
PAIR_TURN_MAX = np.radians(20.0)


class ControlObserver(Protocol):
    """Where the parts are, one tracked frame per call (e.g.
    :class:`~artreg.control.observer.SegmentTracker`)."""

    def track(self, motions: Sequence[Array] | Mapping[int, Sequence[Array]] = ()) -> list[Array]:
        """Take a frame; each part's ``world_T_part``. `motions`: candidate world-frame
        motions since the last frame, for every part or per part."""
        ...


# Optional capabilities of a control observer (:class:`~artreg.control.observer.SegmentTracker`
# has all three); the loop uses each where it is offered.


@runtime_checkable
class LostFlagObserver(Protocol):
    """An observer that says which parts it has lost: the loop does not act while one is."""

    @property
    def lost(self) -> list[bool]:
        """Per part: lost (its last frames did not explain it)."""
        ...


@runtime_checkable
class SurfaceObserver(Protocol):
    """An observer that gives the tracked parts' surface (pushes start where the pad meets
    it, not at the boxes' faces)."""

    def surface(self) -> Array:
        """Every part's model points where it is tracked now, world frame, (M, 3)."""
        ...


@runtime_checkable
class ReregisterObserver(Protocol):
    """An observer that can register its parts afresh on a new frame (the check before the
    loop stops)."""

    def reregister(self) -> list[Array] | None:
        """The parts' poses registered afresh, or None when that could not be done."""
        ...


@dataclass(frozen=True)
class ControlStep:
    """One action of the loop.

    Attributes
    ----------
    kind : {"push", "fold", "hold-pull", "drag"}
    part : int
    distances : (n,) float64
        Tracked distances to goal before the action.
    stopped_by : str or None
        As :class:`~artreg.interaction.execution.ActionResult`.
    theta : float
        Bearing of a push (0 for hold-pulls), radians.
    """

    kind: str
    part: int
    distances: Array
    stopped_by: str | None
    theta: float = 0.0


@dataclass
class ControlResult:
    """What the loop did.

    Attributes
    ----------
    reached : bool
        Every part within tolerance, as tracked.
    steps : list of ControlStep
    poses : (F, n, 4, 4) float64
        Tracked part poses, one row per observed frame (start first).
    distances : (n,) float64
        Tracked final distances to goal.
    blocked : int
        Planned actions the arm could not make (out of reach, or a finger would have come
        down on a part); they are not in `steps` and do not count against the budget.
    dropped : int
        Frames that failed to arrive (the observer raised ``OSError`` or ``RuntimeError``, e.g.
        a camera timeout): the last poses stood in for them and the loop went on.
    waited : int
        Frames taken at rest, no action, while the observer reported a part lost.
    halted : str or None
        "lost" when a part stayed lost for `LOST_PATIENCE` frames at rest: the loop stopped
        rather than push what it cannot see.
    rechecks : int
        Hinged pairs: times the tracks said every part was within tolerance but the parts'
        models registered afresh on a new frame (the observer's ``reregister()``) did not,
        and the loop went on from the re-registered poses.
    goals : (n, 4, 4) float64
        The goal poses the loop drove to.
    stop_reason : str
        Why the loop stopped: "goal reached" (every tracked part within tolerance), "part
        lost" (see `halted`), "approach blocked" (every part still off its goal out of the
        arm's reach, or every action refused), "goal out of reach" (a slide pulled past its
        goal: a pull cannot go back) or "budget spent".
    """

    reached: bool
    steps: list[ControlStep] = field(default_factory=list)
    poses: Array = field(default_factory=lambda: np.zeros((0, 0, 4, 4)))
    distances: Array = field(default_factory=lambda: np.zeros(0))
    blocked: int = 0
    dropped: int = 0
    waited: int = 0
    halted: str | None = None
    rechecks: int = 0
    goals: Array = field(default_factory=lambda: np.zeros((0, 4, 4)))
    stop_reason: str = ""


class _Guarded:
    """The observer, with a frame that fails to arrive (a sensor driver's OSError or
    RuntimeError) taken as a dropped frame: the last poses stand and the loop goes on. The
    first frame has nothing to stand in for it, so its error is the caller's."""

    def __init__(self, observer: Any) -> None:
        self.observer, self.dropped, self.last = observer, 0, None

    def track(self, motions: Any = ()) -> Any:
        try:
            self.last = self.observer.track(motions)
        except (OSError, RuntimeError):
            if self.last is None:
                raise
            self.dropped += 1
        return self.last


def _inner(observer: object) -> object:
    """The observer a :class:`_Guarded` wraps (its capabilities are the wrapped one's)."""
    return observer.observer if isinstance(observer, _Guarded) else observer


def _lost(observer: object, n: int) -> list[bool]:
    """Which parts the observer reports lost (none, when it does not say)."""
    observer = _inner(observer)
    if not isinstance(observer, LostFlagObserver):
        return [False] * n
    return [bool(x) for x in observer.lost]


def _translation(v: Array) -> Array:
    T = np.eye(4)
    T[:3, 3] = v
    return T


def _turn_about(point: Array, angle: float) -> Array:
    """World-frame motion turning by `angle` about the vertical through `point`."""
    T = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = point[:2] - T[:2, :2] @ point[:2]
    return T


class _Frames:
    """Progress callback of a push: track a frame, the commanded motion so far as candidate.

    A goal push is towards the goal within 45 deg (:func:`choose_direction`), so the straight
    line to the goal, `push`, is the candidate motion the tracker tries besides standing
    still (a 1.5 cm step nears the 2 cm gate); a fold turns the part about the hinge
    (`pivot`, `angle`). With a hinge, the other part may swing about it: `swing` adds turns
    about the hinge by these angles as candidates.
    """

    def __init__(
        self,
        observer: ControlObserver,
        frames: list[Array],
        push: Array,
        part: int,
        parts: int,
        pivot: Array | None = None,
        angle: float = 0.0,
        swing: Sequence[float] = (),
    ) -> None:
        self.observer, self.frames, self.push = observer, frames, push
        self.part, self.parts = part, parts
        self.pivot, self.angle, self.swing = pivot, angle, tuple(swing)

    def motions(self, fraction: float) -> dict[int, list[Array]]:
        """Candidates per part: the acted part's motion; the others' swings about the hinge."""
        mine = [_translation(self.push * fraction)] if np.any(self.push) else []
        others: list[Array] = []
        if self.pivot is not None:
            if self.angle:
                mine.append(_turn_about(self.pivot, self.angle * fraction))
            others = [_turn_about(self.pivot, a * fraction) for a in self.swing]
        if self.part == -1:
            # A pair pushed as one: the part the pad does not touch may lag (half the push)
            # or swing about the hinge as it follows.
            move = _translation(self.push * fraction)
            lag = [_translation(self.push * fraction / 2), *(M @ move for M in others)]
            return {k: [*mine, *lag] for k in range(self.parts)}
        return {k: (mine if self.part == k else others) for k in range(self.parts)}

    def __call__(self, fraction: float) -> None:
        self.frames.append(np.array(self.observer.track(self.motions(fraction))))


def _far_as_pair(box: Sequence[PartBox], G: Array, now: Array, config: PushControlConfig) -> bool:
    """Whether the pair's middle is more than two push steps from its goal's."""
    goal = [(G[k] @ se3.inverse(now[k]) @ np.r_[box[k].center, 1.0])[:2] for k in (0, 1)]
    mid = (box[0].center + box[1].center)[:2] / 2
    return bool(np.linalg.norm((goal[0] + goal[1]) / 2 - mid) > 2 * config.step)


def _fold_gain(now: Array, G: Array, pivot: Array, part: int, angle: float) -> float:
    """Change of `part`'s distance to its goal if turned by `angle` about `pivot`, metres."""
    M = _turn_about(pivot, angle)
    after = (M @ now[part])[:2, 3]
    return float(
        np.linalg.norm(after - G[part, :2, 3]) - np.linalg.norm(now[part, :2, 3] - G[part, :2, 3])
    )


def _opens(action: PushAction, boxes: Sequence[PartBox], pivot: Array, opening: float) -> float:
    """1 when `action` would turn the hinge further the way it is seen to open, else 0.

    The goal angle of a side hinge sits at its stop in the paper's pairs: one way the parts
    press together and move as one, the other way the hinge opens. `opening` is the sign of
    :func:`~artreg.control.planner.relative_yaw_error` seen while the hinge was open (0:
    not seen yet). A push at p along d turns the part it meets about the hinge by the sign
    of ``((p - c) x d)_z``; turning part 1 changes the relative yaw that way, part 0 the
    other way.
    """
    if not opening:
        return 0.0
    near = [float(np.linalg.norm(action.point[:2] - b.center[:2])) for b in boxes]
    k = int(np.argmin(near))
    lever = action.point[:2] - pivot[:2]
    torque = float(lever[0] * action.direction[1] - lever[1] * action.direction[0])
    change = np.sign(torque) * (1.0 if k == 1 else -1.0)
    return 1.0 if change == np.sign(opening) else 0.0


def _slid_with(held: Array, axis: Array, moved: Array) -> list[Array]:
    """Candidate motions of a slide's part whose neighbour was dragged (`held`, its world
    motion; `moved`, the hand's travel): turned and carried across the slide with it (a slide
    is rigid in rotation and across its axis), either carried along the axis too or left
    where it was along it (the table's friction holds it while the slide gives)."""
    turned = held[:3, :3] @ axis
    along = turned * float(np.r_[moved[:2], 0.0] @ turned)
    return [held, _translation(-along) @ held]


def _slide_drag_wanted(now: Array, goal: Array, axis: Array, config: PushControlConfig) -> bool:
    """Whether a slide's part is dragged to its goal rather than pulled: its goal lies back
    along the slide (closing it, which a pull cannot) or off the slide's line by more than
    half the tolerance (the whole pair must move, which a pull cannot)."""
    err = (goal[:3, 3] - now[:3, 3]) * np.array([1.0, 1.0, 0.0])
    along = float(err @ axis)
    return along <= config.tolerance / 2 or float(np.linalg.norm(err - along * axis)) > (
        config.tolerance / 2
    )


def _surface(observer: object) -> Array | None:
    """The tracked parts' points, when the observer offers them (:class:`SurfaceObserver`)."""
    observer = _inner(observer)
    return np.asarray(observer.surface()) if isinstance(observer, SurfaceObserver) else None


def _first_face(point: Array, direction: Array, boxes: Sequence[PartBox]) -> float | None:
    """How far along `direction` from `point` the line first enters one of `boxes` (plane)."""
    best = None
    for b in boxes:
        R = b.world_T_box[:2, :2]
        o = R.T @ (point[:2] - b.center[:2])
        d = R.T @ direction[:2]
        half = b.extents[:2] / 2
        lo, hi = -np.inf, np.inf
        for k in (0, 1):
            if abs(d[k]) < 1e-12:
                if abs(o[k]) > half[k]:
                    lo, hi = np.inf, -np.inf
                continue
            a, c = (-half[k] - o[k]) / d[k], (half[k] - o[k]) / d[k]
            lo, hi = max(lo, min(a, c)), min(hi, max(a, c))
        if lo <= hi and hi >= 0 and (best is None or max(lo, 0.0) < best):
            best = max(lo, 0.0)
    return best


def _onto(action: PushAction, boxes: Sequence[PartBox]) -> PushAction | None:
    """A push planned on a box around several parts, moved onto the part face it meets."""
    s = _first_face(action.point, action.direction, boxes)
    if s is None:
        return None
    point = action.point + s * action.direction
    return replace(action, point=point, depth=0.02)  # the face is found, give 1 cm of slack


def _pair_box(boxes: Sequence[PartBox]) -> PartBox:
    """One box around both parts of a pair: principal axes of their corners in the plane."""
    corners = np.vstack([b.corners() for b in boxes])
    xy = corners[:, :2] - corners[:, :2].mean(axis=0)
    _, vecs = np.linalg.eigh(xy.T @ xy)
    vx = np.r_[vecs[:, 1], 0.0]
    vy = np.r_[-vx[1], vx[0], 0.0]
    R = np.column_stack([vx, vy, [0.0, 0.0, 1.0]])
    local = (corners - corners.mean(axis=0)) @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = corners.mean(axis=0) + R @ ((lo + hi) / 2)
    return PartBox(T, hi - lo, max(b.top for b in boxes))


def _junction(boxes: Sequence[PartBox]) -> Array:
    """Between a pair's parts: the middle of the facing ends (a side hinge's neighbourhood)."""
    a, b = boxes[0].center, boxes[1].center
    ends = []
    for box, other in ((boxes[0], b), (boxes[1], a)):
        line = other - box.center
        k = int(np.argmax([abs(box.axis(j)[:2] @ line[:2]) for j in (0, 1)]))
        axis = box.axis(k) * (1.0 if box.axis(k) @ line >= 0 else -1.0)
        ends.append(box.center + box.extents[k] / 2 * axis)
    return (ends[0] + ends[1]) / 2


def _drag_part(box: Sequence[PartBox], targets: Sequence[Array], far: Sequence[int]) -> int:
    """Which of a pair's `far` parts to drag: the one ahead of its neighbour along its own
    drag (the neighbour trails behind on the hinge; dragged the other way it is pushed and
    buckles the hinge)."""
    lead = []
    for k in far:
        d = (targets[k] - box[k].center)[:2]
        ahead = (box[k].center - box[1 - k].center)[:2]
        lead.append(float(d @ ahead) / max(float(np.linalg.norm(d)), 1e-9))
    return int(far[int(np.argmax(lead))])


def _held_motion(moved: Array, grasp: Array, turn: float) -> Array:
    """World-frame motion of a dragged part: turned by `turn` about the vertical through
    the grasp point, then carried by `moved`."""
    return _translation(np.r_[moved[:2], 0.0]) @ _turn_about(grasp, turn)


def _dragged_with(
    moved: Array, pivot: Array, grasp: Array | None = None, turn: float = 0.0
) -> list[Array]:
    """Candidate motions of the neighbour of a part dragged by `moved` (and turned by `turn`
    about `grasp`): the hinge moves with the held part, the neighbour turns about it by
    :data:`DRAG_SWINGS` from turning with the held part, or, after a turned drag, also from
    keeping its heading (the table's friction holds it while the wrist turns its
    neighbour)."""
    held = _held_motion(moved, pivot if grasp is None else grasp, turn)
    hinge = (held @ np.r_[pivot[:3], 1.0])[:3]
    bases = [held] if not turn else [held, _translation(hinge - pivot[:3])]
    return [_turn_about(hinge, np.radians(a)) @ M for M in bases for a in DRAG_SWINGS]


def _pair_turn(now: Array, G: Array) -> float:
    """How far to turn a hinged pair towards its goal heading: the angle from the line
    between the parts' origins now to the goal's, clipped to :data:`PAIR_TURN_MAX`; 0 under
    :data:`PAIR_TURN_MIN`. Radians, counter-clockwise. The line, not a part's yaw: a
    symmetric part's goal yaw is ambiguous, the line between two parts is not."""
    a = now[1, :2, 3] - now[0, :2, 3]
    b = G[1, :2, 3] - G[0, :2, 3]
    angle = float(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))
    if abs(angle) < PAIR_TURN_MIN:
        return 0.0
    return float(np.clip(angle, -PAIR_TURN_MAX, PAIR_TURN_MAX))


def _fold(
    observer: ControlObserver,
    frames: list[Array],
    box: Sequence[PartBox],
    G: Array,
    pivot: Array,
    arm: Arm,
    sensors: Sequence[TactileSensor],
    config: PushControlConfig,
    action_config: ActionConfig,
    closed: float = 0.0,
) -> tuple[ActionResult, int, Array]:
    """Turn one part of a hinged pair about `pivot`, the other if that one is out of reach."""
    part, angle = fold_choice(frames[-1], G, pivot, closed)
    result = ActionResult("push", False, False, 0.0, "approach_blocked")
    for k, a in ((part, angle), (1 - part, -angle)):
        action = plan_fold_push(box[k], pivot, a, config, action_config)
        r = float(np.linalg.norm((action.point - pivot)[:2]))
        turn = float(np.sign(a) * action.distance / max(r, 1e-3))
        track = _Frames(observer, frames, np.zeros(3), k, 2, pivot, turn, (turn,))
        result = try_push(
            arm,
            sensors,
            action,
            [box[1 - k]],
            config,
            action_config,
            track,
            _surface(observer),
            [box[k]],
        )
        if result.stopped_by != "approach_blocked":
            done = turn * (result.travelled / max(action.distance, 1e-9) if result.contact else 0)
            return result, k, _turn_about(pivot, done)
    return result, part, np.eye(4)


#: An arm farther than this from its home at the start of the loop (m) is moved back there.
HOME_TOLERANCE = 0.01


def _back_home(arm: Arm, home: Array) -> None:
    """Put `arm` back at the pose it had when the loop began, if an action left it away.

    Every action returns to where its arm was when it started; a return that stopped short
    (straight tool lines at the edge of the reach) would otherwise make the next action's
    start a little further off, and over a trial the arms drifted up and into poses from
    which no grasp could be reached. Up first (clear of the parts), then a free-space move
    where the arm offers one, else a straight line.
    """
    here = arm.state().world_T_ee
    if np.linalg.norm(here[:3, 3] - home[:3, 3]) <= HOME_TOLERANCE and (
        np.linalg.norm(se3.log(se3.inverse(home) @ here)[3:]) <= np.radians(2.0)
    ):
        return
    up = here.copy()
    up[2, 3] = max(here[2, 3], home[2, 3])
    arm.move_linear(up)
    if isinstance(arm, FreeSpaceArm) and arm.move_free(home).reached:
        return
    arm.move_linear(home)


def run_to_goal(
    observer: ControlObserver,
    boxes: Sequence[PartBox],
    goal_T_parts: ArrayLike,
    robot: Robot,
    joint: str = "rigid",
    config: PushControlConfig | None = None,
    action_config: ActionConfig | None = None,
    max_steps: int = 40,
    progress: Callable[[str], None] | None = None,
    drag_fallback: bool = False,
) -> ControlResult:
    """Drive every part to its goal pose by pushes (or hold-pulls, prismatic pairs).

    Parameters
    ----------
    observer : ControlObserver
        Already started (its ``start()`` returned `boxes`); ``track()`` gives the poses.
    boxes : sequence of PartBox
        Each part's box at the start, carried along by the tracked motion.
    goal_T_parts : (n, 4, 4) array_like
        Goal poses of the part frames (from :func:`artreg.control.goal.goal_poses`).
    robot : Robot
        Its tool arm pushes, grasps and pulls with its pads; its camera arm holds during
        hold-pulls (prismatic pairs).
    joint : {"rigid", "revolute", "prismatic"}
    config : PushControlConfig, optional
    action_config : ActionConfig, optional
    max_steps : int
        Action budget (actions that ran; at most three times as many are planned).
    progress : callable(str), optional
        A line per step.
    drag_fallback : bool
        Single objects and hinged pairs: where no push towards the goal can be run (out of
        reach, or a finger would come down on the part), grasp and drag the part towards it
        (:mod:`artreg.control.drag`; not in the paper) instead of turning it by pushes.
        Hinged pairs also drag every part farther than :data:`PAIR_DRAG_FAR` from its goal
        (the part ahead of its neighbour first, grasped across the line to it, turned on
        the way towards the goal's heading of the line between the parts,
        :func:`_pair_turn`) and push only nearer. Before a pair's loop stops, the parts are
        registered afresh on a new frame (the observer's ``reregister()``, when it has
        one), and it stops only if those poses are within tolerance too. Slides: a part
        whose goal lies back along the slide or off its line, or whose hold-pulls the arms
        cannot make, is dragged.

    Returns
    -------
    ControlResult
    """
    config = PushControlConfig() if config is None else config
    action_config = ActionConfig() if action_config is None else action_config
    G = np.asarray(goal_T_parts, dtype=np.float64)
    boxes = list(boxes)
    if G.shape != (len(boxes), 4, 4):
        raise ValueError(f"goal_T_parts must have shape ({len(boxes)}, 4, 4), got {G.shape}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0:
        raise ValueError(f"max_steps must be an int >= 0, got {max_steps!r}")
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be an artreg.robots.Robot, got {type(robot).__name__}")
    arm, sensors, holder = robot.tool_arm, robot.tactile, robot.camera_arm
    source, observer = observer, _Guarded(observer)
    frames = [np.array(observer.track())]
    start = frames[0].copy()
    pids = [BearingPID(config) for _ in boxes]
    pair_pid = BearingPID(config)
    steps: list[ControlStep] = []
    homes = [(a, a.state().world_T_ee.copy()) for a in (arm, holder)]
    blocked: list[int] = []
    no_drag: set[int] = set()  # pair parts whose drag was refused since the last action ran
    no_pull: set[int] = set()  # slide parts whose hold-pull was refused since then
    attempts = n_blocked = 0
    opening = 0.0  # the way a hinge is seen to open (sign of the relative yaw error)
    stop = HingeStop()  # the goal's angle as the hinge's stop shows it (a misregistered goal)
    waited, halted = 0, None
    reason = "budget spent"
    checked, rechecks = False, 0  # the tracks re-registered since the last action ran
    while len(steps) < max_steps and attempts < 3 * max_steps:
        attempts += 1
        for a, home in homes:
            _back_home(a, home)
        if any(_lost(source, len(boxes))):
            # A part the observer cannot see is not pushed: wait at rest for it to be found
            # again (then plan from that view), or stop.
            for _ in range(LOST_PATIENCE):
                frames.append(np.array(observer.track()))
                waited += 1
                if not any(_lost(source, len(boxes))):
                    break
            else:
                halted = "lost"
                reason = "part lost"
                break
        now = frames[-1]
        dist = distances_to_goal(now, G)
        box = [b.moved(now[k] @ se3.inverse(start[k])) for k, b in enumerate(boxes)]
        fold = pivot = prefer = None
        if joint == "revolute":
            pivot = hinge_point(now, G, _junction(box))
            fold = fold_choice(now, G, pivot, stop.closed)
            near = dist[fold[0]] < 2 * config.step
            if near and _fold_gain(now, G, pivot, *fold) > -config.tolerance / 2:
                # Near its goal, a turn that would not bring the part nearer is not wanted
                # (a symmetric part's angle is ambiguous by its symmetry): push instead.
                fold = None
            e = relative_yaw_error(now, G) - stop.closed
            if abs(e) > np.radians(8.0):
                opening = float(np.sign(e))

            def prefer(
                a: PushAction, b: list[PartBox] = box, c: Array = pivot, o: float = opening
            ) -> float:
                return _opens(a, b, c, o)

        plan = next_action(dist, config.tolerance, joint, blocked, fold)
        if plan.kind == "done" and joint == "revolute" and not checked:
            # Before stopping on the tracks, a hinged pair's parts are registered afresh on
            # a new frame (drags can leave a track centimetres off; the tracks agreeing with
            # the goal is no proof): the loop stops only if those poses agree too.
            checked = True
            fresh = source.reregister() if isinstance(source, ReregisterObserver) else None
            if fresh is not None:
                frames.append(np.array(fresh))
                if np.any(distances_to_goal(frames[-1], G) > config.tolerance):
                    rechecks += 1
                    continue
        if plan.kind == "done":
            reason = "goal reached"
            break
        i, kind = plan.part, plan.kind
        # The goal of the box centre: where the part's goal pose carries it.
        target = (G[i] @ se3.inverse(now[i]) @ np.r_[box[i].center, 1.0])[:3]
        others: list[Array] = []  # candidate motions of the parts not acted on
        drags = joint == "revolute" and drag_fallback
        far = [k for k in range(len(boxes)) if drags and dist[k] > PAIR_DRAG_FAR]
        far = [k for k in far if k not in no_drag]
        if plan.kind == "push" and far and i in far:
            assert pivot is not None
            goals = [(G[k] @ se3.inverse(now[k]) @ np.r_[box[k].center, 1.0])[:3] for k in (0, 1)]
            i = _drag_part(box, goals, far)
            line = box[1 - i].center - box[i].center
            turn = _pair_turn(now, G)
            result, moved = execute_drag(
                arm,
                sensors,
                box[i],
                goals[i],
                action_config,
                across=np.r_[-line[1], line[0], 0.0],
                turn=turn,
            )
            if result.stopped_by == "approach_blocked":
                no_drag.add(i)
                n_blocked += 1
                continue
            kind, theta = "drag", 0.0
            # the part turned by the fraction of the planned drag (plan_drag's distance) that ran
            planned = min(float(np.linalg.norm((goals[i] - box[i].center)[:2])), MAX_DRAG)
            done = turn * min(float(np.linalg.norm(moved)) / max(planned, 1e-9), 1.0)
            grasp = box[i].center
            motion = _held_motion(moved, grasp, done) if result.contact else np.eye(4)
            others = _dragged_with(moved, pivot, grasp, done) if result.contact else []
        elif plan.kind == "fold":
            assert pivot is not None
            result, i, motion = _fold(
                observer, frames, box, G, pivot, arm, sensors, config, action_config, stop.closed
            )
            theta = 0.0
        elif (
            plan.kind == "push"
            and joint == "revolute"
            and -1 not in blocked
            and abs(relative_yaw_error(now, G) - stop.closed) < np.radians(5.0)
            and _far_as_pair(box, G, now, config)
        ):
            # Far from the goal with the hinge closed, a hinged pair is pushed as one body,
            # across its length through its middle (a push on one part's end opens the hinge).
            pair = _pair_box(box)
            goal_mid = np.mean(
                [(G[k] @ se3.inverse(now[k]) @ np.r_[box[k].center, 1.0])[:3] for k in (0, 1)],
                axis=0,
            )
            toward = goal_mid - pair.center
            toward[2] = 0.0
            push = toward / max(np.linalg.norm(toward), 1e-9) * config.step
            result, action, theta = execute_goal_push(
                arm,
                sensors,
                pair,
                goal_mid,
                pair_pid,
                action_config,
                _Frames(
                    observer, frames, push, -1, 2, pivot, 0.0, (np.radians(-10), np.radians(10))
                ),
                box,
                functools.partial(_onto, boxes=box),
                _surface(source),
                prefer,
            )
            if action is not None:
                push = action.direction * action.distance
            motion = _translation(push if result.contact else np.zeros(3))
            i = -1
        elif plan.kind == "push":
            toward = target - box[i].center
            toward[2] = 0.0
            push = toward / max(np.linalg.norm(toward), 1e-9) * min(config.step, dist[i])
            # A hinged pair's other part may swing about the hinge while this one is pushed.
            swing = (np.radians(-10.0), np.radians(10.0)) if pivot is not None else ()
            dragged: list[Array] = []
            across = None
            if pivot is not None:  # grasped across the line to the neighbour
                line = box[1 - i].center - box[i].center
                across = np.r_[-line[1], line[0], 0.0]

            def drag(
                b: PartBox = box[i],
                t: Array = target,
                out: list[Array] = dragged,
                a: Array | None = across,
            ) -> ActionResult:
                result, moved = execute_drag(arm, sensors, b, t, action_config, across=a)
                out.append(moved)
                return result

            result, action, theta = execute_goal_push(
                arm,
                sensors,
                box[i],
                target,
                pids[i],
                action_config,
                _Frames(observer, frames, push, i, len(boxes), pivot, 0.0, swing),
                [b for k, b in enumerate(box) if k != i],
                surface=_surface(source),
                prefer=prefer,
                fallback=drag if joint in ("rigid", "revolute") and drag_fallback else None,
            )
            if action is not None:
                push = action.direction * action.distance
            elif dragged and result.kind == "drag":
                push = dragged[-1]
                kind = "drag"
                if pivot is not None and result.contact:
                    others = _dragged_with(push, pivot)
            motion = _translation(push if result.contact else np.zeros(3))
        else:
            hold, pull = box[plan.hold], box[i]
            # The hold goes where the held part's tracked points are (a triangle has none on
            # its box's centre line near the ends); after a hold that failed (the hand met no
            # top it could press), hold and grasp zeta further inside the parts each time.
            missed = sum(s.part == i and s.stopped_by == "hold_failed" for s in steps)
            inside = replace(action_config, zeta=action_config.zeta * (1 + missed))
            act = plan_hold_pull(hold, pull, inside, _surface(source))
            amount = pull_distance(now[i][:3, 3], G[i][:3, 3], act.pull_direction)
            if drag_fallback and (
                i in no_pull or _slide_drag_wanted(now[i], G[i], act.pull_direction, config)
            ):
                # The part must go back along the slide (a pull cannot close it) or across it
                # (an exploration's pushes carry the whole pair, and turn it), or the arms
                # cannot make the hold-pull from here: it is dragged to its goal, turned
                # towards the pair's goal heading on the way.
                turn = _pair_turn(now, G)
                result, moved = execute_drag(arm, sensors, box[i], target, action_config, turn=turn)
                if result.stopped_by == "approach_blocked":
                    blocked.append(i)
                    n_blocked += 1
                    if len(set(blocked)) == 2:
                        reason = "approach blocked"
                        break
                    continue
                kind, theta = "drag", 0.0
                planned = min(float(np.linalg.norm((target - box[i].center)[:2])), MAX_DRAG)
                done = turn * min(float(np.linalg.norm(moved)) / max(planned, 1e-9), 1.0)
                if result.contact:
                    motion = _held_motion(moved, box[i].center, done)
                    others = _slid_with(motion, act.pull_direction, moved)
                blocked.clear()
                no_drag.clear()
                no_pull.clear()
                checked = False
                seen = {k: [motion] if k == i else others for k in range(len(boxes))}
                frames.append(np.array(observer.track({k: m for k, m in seen.items() if m})))
                frames.append(np.array(observer.track()))
                steps.append(ControlStep(kind, i, dist, result.stopped_by, theta))
                if progress is not None:
                    after = distances_to_goal(frames[-1], G)
                    progress(
                        f"step {len(steps)}: drag part {i} -> "
                        f"{', '.join(f'{100 * x:.1f}' for x in after)} cm"
                        + (f" ({result.stopped_by})" if result.stopped_by else "")
                    )
                continue
            if amount <= config.tolerance / 2:
                # Past the goal along the axis: a pull cannot go back, so nothing helps.
                blocked.append(i)
                steps.append(ControlStep("hold-pull", i, dist, "overshot"))
                if len(set(blocked)) == 2:
                    reason = "goal out of reach"
                    break
                continue
            act = replace(act, pull_distance=amount)
            result = execute_hold_pull(holder, arm, sensors, act, action_config)
            if result.stopped_by == "approach_blocked":
                # Over a short pair (two cubes) the arms' wrists meet above it: once more
                # with the hold and the grasp half as far inside their far edges.
                near = replace(inside, zeta=inside.zeta / 2)
                act = plan_hold_pull(hold, pull, near, _surface(source))
                act = replace(act, pull_distance=amount)
                result = execute_hold_pull(holder, arm, sensors, act, action_config)
            if result.stopped_by == "approach_blocked" and drag_fallback:
                # Neither hold-pull could be made: the next round drags the part instead.
                no_pull.add(i)
                n_blocked += 1
                continue
            theta = 0.0
            motion = _translation(act.pull_direction * (result.travelled if result.contact else 0))
        if result.stopped_by == "approach_blocked":
            # Nothing was touched (the arm did not reach, or the checks before moving
            # refused): not a step of the budget; the next plan skips what is blocked.
            blocked.append(i)
            n_blocked += 1
            if set(blocked) >= {j for j in range(len(boxes)) if dist[j] > config.tolerance}:
                # Every part still off its goal is out of the arm's reach from here: nothing
                # the arm does will change that, so stop instead of spending the budget.
                reason = "approach blocked"
                break
            continue
        else:
            blocked.clear()  # something moved: what was out of reach may not be now
            no_drag.clear()
            no_pull.clear()
            checked = False
        # Two frames at rest after the action: the first with the commanded motion as a
        # candidate start (a push or pull can outrun the tracker's gate), the second settles.
        seen = {k: [motion] if i in (k, -1) else others for k in range(len(boxes))}
        frames.append(np.array(observer.track({k: m for k, m in seen.items() if m})))
        frames.append(np.array(observer.track()))
        was = stop.closed
        if plan.kind == "fold":
            stop.update(
                relative_yaw_error(now, G), relative_yaw_error(frames[-1], G), result.contact
            )
        steps.append(ControlStep(kind, i, dist, result.stopped_by, theta))
        if progress is not None:
            after = distances_to_goal(frames[-1], G)
            progress(
                f"step {len(steps)}: {kind} part {i} -> "
                f"{', '.join(f'{100 * x:.1f}' for x in after)} cm"
                + (f" ({result.stopped_by})" if result.stopped_by else "")
                + (
                    f"; the hinge's stop is {np.degrees(stop.closed):.0f} deg off the goal's angle"
                    if stop.closed != was
                    else ""
                )
            )
    final = distances_to_goal(frames[-1], G)
    return ControlResult(
        halted is None and bool(np.all(final <= config.tolerance)),
        steps,
        np.array(frames),
        final,
        n_blocked,
        observer.dropped,
        waited,
        halted,
        rechecks,
        G.copy(),
        reason,
    )
