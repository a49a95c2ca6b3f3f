"""The goal-driven push controller (paper Sec. 3.5; docs/architecture.md "Interaction and control").

One push step: from the part's oriented bounding box and its goal position, choose the push
direction ``d`` among +-Vx, +-Vy (the one most nearly towards the goal), measure the signed
bearing ``theta = atan2(d x (T - O), d . (T - O))`` between ``d`` and the goal, let a PID on
``theta`` (kp 0.05, ki 0, kd 0.03, derivative per push step, output clipped to +-3 cm) shift
the push point along the face the pad meets, and push ``min(3 cm, distance to goal)``.

The paper measures theta from the slopes m and -1/m of two lines, which is unsigned and
singular when the O-P line is vertical; the signed atan2 form is the same angle with its sign
and no singularity. The push direction is kept along a box axis so the tactile pad meets the
face flat (the paper: "to ensure the maximum area of the tactile sensor array is in contact").

Geometry and PID are pure (testable without a robot); :func:`execute_goal_push` runs one step
through the ``artreg.robots`` Protocols with the interaction package's push execution, whose
contact watch stops a push on loss of tactile contact (the caller re-plans from a fresh view)
or on unexpected contact (the arm halts and backs off before going home).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.interaction.actions import ActionConfig, PartBox, PushAction, plan_push
from artreg.interaction.execution import ActionResult, execute_push, pad_tool_pose
from artreg.robots.protocols import Arm, ReachQueryArm, TactileSensor

__all__ = [
    "BearingPID",
    "PushControlConfig",
    "bearing",
    "choose_direction",
    "execute_goal_push",
    "on_surface",
    "plan_fold_push",
    "plan_goal_push",
    "step_length",
    "try_push",
]

Array = NDArray[np.float64]
_UP = np.array([0.0, 0.0, 1.0])
#: Shortest goal push (m), however little of the goal lies ahead along the push.
MIN_PUSH = 0.01


def _number(value: object, name: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (positive and v == 0):
        raise ValueError(f"{name} must be {'> 0' if positive else '>= 0'}, got {value!r}")
    return v


def _xy(value: ArrayLike, name: str) -> Array:
    """The horizontal (x, y) part of a 2- or 3-vector."""
    v = np.asarray(value, dtype=np.float64)
    if v.shape not in ((2,), (3,)) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a finite 2- or 3-vector, got shape {v.shape}")
    return v[:2].copy()


@dataclass(frozen=True)
class PushControlConfig:
    """Gains and limits of the push controller (paper Sec. 3.5).

    Attributes
    ----------
    kp, ki, kd : float
        PID gains on the bearing theta, metres of push-point shift per radian (paper:
        0.05, 0.0, 0.03, tuned empirically).
    max_shift : float
        The PID output is clipped to +-this (3 cm).
    step : float
        Push distance per step (3 cm); a step never pushes past the goal.
    tolerance : float
        A part within this XY distance of its goal is done (2 cm).
    opening : float
        Inner width of the open gripper (the 2F-140's 14 cm stroke): the pads sit on the
        fingers' inner faces, so the far finger comes down this far beyond the pushing pad.
    """

    kp: float = 0.05
    ki: float = 0.0
    kd: float = 0.03
    max_shift: float = 0.03
    step: float = 0.03
    tolerance: float = 0.02
    opening: float = 0.14

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "max_shift"):
            _number(getattr(self, name), name)
        for name in ("step", "tolerance", "opening"):
            _number(getattr(self, name), name, positive=True)


def bearing(direction: ArrayLike, origin: ArrayLike, target: ArrayLike) -> float:
    """Signed bearing ``theta = atan2(d x (T - O), d . (T - O))`` in the table plane.

    Parameters
    ----------
    direction : array_like, shape (2,) or (3,)
        Push direction d (only its horizontal part counts; need not be unit length).
    origin : array_like, shape (2,) or (3,)
        The box centre O.
    target : array_like, shape (2,) or (3,)
        The goal position T.

    Returns
    -------
    float
        Radians in (-pi, pi]; positive when the goal lies to the left of d (counter-clockwise
        seen from above); 0 when T = O.
    """
    d = _xy(direction, "direction")
    if np.linalg.norm(d) < 1e-12:
        raise ValueError("direction has no horizontal part")
    g = _xy(target, "target") - _xy(origin, "origin")
    return float(np.arctan2(d[0] * g[1] - d[1] * g[0], d @ g))


def choose_direction(box: PartBox, target: ArrayLike) -> list[tuple[int, float]]:
    """Push directions along the box axes, best first: the largest ``d . (T - O)`` leads.

    Parameters
    ----------
    box : PartBox
    target : array_like, shape (2,) or (3,)
        Goal position.

    Returns
    -------
    list of (axis, sign)
        All four of +-Vx (axis 0), +-Vy (axis 1), sorted by ``d . (T - O)``, descending, so a
        caller whose best push is out of reach takes the next.
    """
    if not isinstance(box, PartBox):
        raise TypeError(f"box must be a PartBox, got {type(box).__name__}")
    g = _xy(target, "target") - box.center[:2]
    options = []
    for axis in (0, 1):
        a = box.axis(axis)[:2]
        a = a / max(float(np.linalg.norm(a)), 1e-12)
        for sign in (1.0, -1.0):
            options.append((axis, sign, float(sign * a @ g)))
    options.sort(key=lambda o: -o[2])
    return [(a, s) for a, s, _ in options]


class BearingPID:
    """PID on the bearing theta (paper Eq. 12); the output is the push point's shift, metres.

    The derivative and integral are per push step (not per second): a step is the unit the
    controller acts in, and the time a push takes varies with the arm's approach.

    Parameters
    ----------
    config : PushControlConfig, optional
    """

    def __init__(self, config: PushControlConfig | None = None) -> None:
        self.config = PushControlConfig() if config is None else config
        if not isinstance(self.config, PushControlConfig):
            raise TypeError(f"config must be a PushControlConfig, got {type(config).__name__}")
        self.reset()

    def reset(self) -> None:
        """Forget the history (a new part or a new push direction)."""
        self._previous: float | None = None
        self._integral = 0.0
        self._direction: Array | None = None

    def __call__(self, theta: float, direction: ArrayLike | None = None) -> float:
        """The clipped output ``kp e + ki sum(e) + kd (e - e_prev)`` for ``e = theta - 0``.

        With `direction` (the push direction theta was measured against), a direction more
        than 45 deg from the last one resets the history first: bearings against different
        directions do not difference into a rate.
        """
        e = _finite(theta, "theta")
        if direction is not None:
            d = _xy(direction, "direction")
            d = d / max(float(np.linalg.norm(d)), 1e-12)
            if self._direction is not None and float(d @ self._direction) < np.cos(np.pi / 4):
                self.reset()
            self._direction = d
        de = 0.0 if self._previous is None else e - self._previous
        self._previous = e
        self._integral += e
        c = self.config
        u = c.kp * e + c.ki * self._integral + c.kd * de
        return float(np.clip(u, -c.max_shift, c.max_shift))


def _finite(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def step_length(distance: float, config: PushControlConfig | None = None) -> float:
    """Push distance for a part `distance` from its goal: ``min(step, distance)``."""
    config = PushControlConfig() if config is None else config
    return min(config.step, _number(distance, "distance"))


def plan_goal_push(
    box: PartBox,
    target: ArrayLike,
    pid: BearingPID,
    axis: int,
    sign: float,
    action_config: ActionConfig | None = None,
    turn: bool = False,
) -> tuple[PushAction, float, float]:
    """One controller push: along ``sign * V[axis]``, point shifted by the PID on theta.

    A push at a point offset to the left of the centre (along ``z x d``) turns the part
    clockwise and bends its path to the right (the friction force at the table resists the
    off-centre load), so a goal to the left (theta > 0) moves the push point to the right:
    the shift is ``-u`` along ``z x d`` for PID output ``u``.

    Parameters
    ----------
    box : PartBox
        The part, as tracked now.
    target : array_like, shape (2,) or (3,)
        Its goal position.
    pid : BearingPID
        Updated with this step's theta.
    axis : {0, 1}
        Push along Vx (0) or Vy (1), e.g. from :func:`choose_direction`.
    sign : {+1, -1}
    action_config : ActionConfig, optional
        Push geometry; its ``push_distance`` is replaced by the step length.
    turn : bool
        Push at the far edge instead (``zeta`` inside it, on the side the PID would shift
        to): the most turn per push, for when the direction towards the goal cannot be
        pushed and the part must first turn another axis towards it.

    Returns
    -------
    action : PushAction
    theta : float
        The bearing, radians.
    shift : float
        The push point's offset along ``z x d`` from the face centre, metres (before
        :func:`plan_push` clips it to ``zeta`` inside the face's edge).
    """
    if not isinstance(pid, BearingPID):
        raise TypeError(f"pid must be a BearingPID, got {type(pid).__name__}")
    if axis not in (0, 1):
        raise ValueError(f"axis must be 0 (Vx) or 1 (Vy), got {axis!r}")
    if sign not in (1, -1, 1.0, -1.0):
        raise ValueError(f"sign must be +1 or -1, got {sign!r}")
    action_config = ActionConfig() if action_config is None else action_config
    turned = box if axis == 1 else box.turned()
    d = float(sign) * turned.axis(1)
    theta = bearing(d, turned.center, target)
    distance = float(np.linalg.norm(_xy(target, "target") - turned.center[:2]))
    shift = -pid(theta, d)
    if turn:
        shift = -float(np.sign(theta)) * float(turned.extents[0])
    n = np.cross(_UP, d)
    vx = turned.axis(0)
    along = shift * float(n @ vx) / max(float(np.linalg.norm(n) * np.linalg.norm(vx)), 1e-12)
    # Never past the goal's foot on the push line: a 3 cm push with the goal 2 cm ahead
    # and 2 cm aside carries the part past it, the next bearing flips and the pushes go
    # back and forth across the goal. At least MIN_PUSH, which still moves the part. A
    # turning push is a whole step: its job is the turn, which a short push hardly makes.
    ahead = float(d[:2] @ (_xy(target, "target") - turned.center[:2])) / float(
        np.linalg.norm(d[:2])
    )
    step = step_length(distance, pid.config)
    if not turn:
        step = min(step, max(ahead, MIN_PUSH))
    config = replace(action_config, push_distance=max(step, 1e-3))
    return plan_push(turned, sign, config=config, offset=along), theta, shift


def plan_fold_push(
    box: PartBox,
    pivot: ArrayLike,
    angle: float,
    config: PushControlConfig | None = None,
    action_config: ActionConfig | None = None,
) -> PushAction:
    """A push that turns a hinged part by `angle` about the vertical through `pivot`.

    The pad meets the part at its far end (``zeta`` inside the edge farthest from the
    pivot: the longest lever), on the face across the lever, and pushes along the far end's
    path, ``|angle| * r`` for lever length ``r`` (at most two steps: a turn moves the far end
    along its arc, which the tracker follows as a turn about the hinge; at least 5 mm).

    Parameters
    ----------
    box : PartBox
        The part to turn.
    pivot : (3,) array_like
        A point on the hinge axis, world frame.
    angle : float
        Signed turn, radians (counter-clockwise seen from above is positive).
    config : PushControlConfig, optional
        Its ``step`` caps the push.
    action_config : ActionConfig, optional

    Returns
    -------
    PushAction
    """
    if not isinstance(box, PartBox):
        raise TypeError(f"box must be a PartBox, got {type(box).__name__}")
    config = PushControlConfig() if config is None else config
    action_config = ActionConfig() if action_config is None else action_config
    c = _xy(pivot, "pivot")
    a = _finite(angle, "angle")
    lever = box.center[:2] - c
    # The lever runs along the box axis most nearly away from the pivot; push across it.
    along = [abs(float(box.axis(k)[:2] @ lever)) for k in (0, 1)]
    push_axis = 0 if along[1] >= along[0] else 1
    turned = box if push_axis == 1 else box.turned()
    vx, vy = turned.axis(0)[:2], turned.axis(1)[:2]
    far = 1.0 if float(vx @ lever) >= 0 else -1.0
    swing = np.sign(a) * np.array([-lever[1], lever[0]])  # z x lever, turned with the angle
    sign = 1.0 if float(vy @ swing) >= 0 else -1.0
    reach = max(turned.extents[0] / 2 - action_config.zeta, 0.0)
    action = plan_push(turned, sign, config=action_config, offset=far * reach)
    # The far end's arc length for the turn, measured at the point the pad meets.
    r = float(np.linalg.norm(action.point[:2] - c))
    distance = float(np.clip(abs(a) * r, 0.005, 2 * config.step))
    return replace(action, distance=distance)


def _inside(box: PartBox, point: Array, margin: float) -> bool:
    """Whether `point` lies within `box` grown by `margin` in the table plane."""
    local = box.world_T_box[:3, :3].T @ (np.asarray(point, dtype=np.float64) - box.center)
    return bool(np.all(np.abs(local[:2]) <= box.extents[:2] / 2 + margin))


def on_surface(
    action: PushAction, surface: ArrayLike | None, half_width: float = 0.015
) -> PushAction:
    """`action` with its point moved along the push to where the pad first meets `surface`.

    A box face is not the part's face: a one-view box is off by millimetres, and curved
    profiles (oval, sine, triangle) lie behind their box; a short push planned on the box
    then ends before the pad reaches the part. The pad's strip (`half_width` either side of
    the push line) meets the tracked model points first at the smallest ``(q - p) . d``;
    the point moves there when that is between 2 cm before and 4 cm beyond the plan (else
    the plan stands).

    Parameters
    ----------
    action : PushAction
    surface : (M, 3) array_like or None
        The parts' points, world frame (e.g. ``SegmentTracker.surface()``).
    half_width : float
        Half the pad's width, metres.
    """
    if surface is None:
        return action
    q = np.asarray(surface, dtype=np.float64).reshape(-1, 3)
    d = action.direction
    n = np.cross(_UP, d)
    rel = q - action.point
    ahead = rel @ d
    # Points behind the planned face by more than 2 cm are the space the pad comes through
    # (another part there blocks the push, which try_push checks), not this face.
    strip = (np.abs(rel @ n) <= half_width) & (ahead >= -0.02)
    if not np.any(strip):
        return action
    s = float(np.min(ahead[strip]))
    if s > 0.04:
        return action
    point = action.point + s * d
    point[2] = action.point[2]
    return replace(action, point=point, depth=min(action.depth, 0.02))


def try_push(
    arm: Arm,
    sensors: Sequence[TactileSensor],
    action: PushAction,
    boxes: Sequence[PartBox],
    config: PushControlConfig,
    action_config: ActionConfig,
    on_progress: Callable[[float], None] | None = None,
    surface: ArrayLike | None = None,
    pushed: Sequence[PartBox] = (),
) -> ActionResult:
    """Run `action` with whichever pad can make it; "approach_blocked" when none can.

    With `surface` (the parts' points), the push starts from where the pad meets them
    (:func:`on_surface`).

    Checked before the arm moves: neither finger may come down inside a part (the pushing
    pad starts ``pre_contact`` before the face, the far finger `opening` beyond it): the
    far finger is checked against `boxes` and `pushed`, the pad against `boxes` (the other
    parts; the pushed part's own box may overlap the start a little, a one-view box being
    larger than the part); and,
    when the arm answers ``reachable(world_T_ee)`` (an IK query, as the simulated arm
    does), the start pose must be reachable. Pad 0 is tried first, then pad 1 (the hand
    turned half a turn about the vertical: the wrist's other side of its range).
    """
    action = on_surface(action, surface)
    start = action.point - action_config.pre_contact * action.direction
    far = start + config.opening * action.direction
    if any(_inside(b, start, 0.01) for b in boxes) or any(
        _inside(b, far, 0.01) for b in (*boxes, *pushed)
    ):
        return ActionResult("push", False, False, 0.0, "approach_blocked")
    result = ActionResult("push", False, False, 0.0, "approach_blocked")
    for pad in range(min(2, len(sensors))):
        if isinstance(arm, ReachQueryArm):
            T = pad_tool_pose(arm, sensors[pad], start, action.direction)
            if not arm.reachable(T):
                continue
        result = execute_push(arm, sensors, action, action_config, on_progress, pad=pad)
        if result.stopped_by != "approach_blocked":
            break
    return result


def execute_goal_push(
    arm: Arm,
    sensors: Sequence[TactileSensor],
    box: PartBox,
    target: ArrayLike,
    pid: BearingPID,
    action_config: ActionConfig | None = None,
    on_progress: Callable[[float], None] | None = None,
    obstacles: Sequence[PartBox] = (),
    onto: Callable[[PushAction], PushAction | None] | None = None,
    surface: ArrayLike | None = None,
    prefer: Callable[[PushAction], float] | None = None,
    fallback: Callable[[], ActionResult] | None = None,
) -> tuple[ActionResult, PushAction | None, float]:
    """Plan and run one push step; take the next direction when the arm cannot reach one.

    Parameters
    ----------
    arm, sensors : Arm, sequence of TactileSensor
        The tactile arm and its pads (pad 0 pushes).
    box : PartBox
    target : array_like
        Goal position of the part.
    pid : BearingPID
        One per part; it resets itself when the push direction turns.
    action_config : ActionConfig, optional
    on_progress : callable(float), optional
        Called during the push (the caller tracks the parts).
    obstacles : sequence of PartBox
        The other parts: a push whose fingers would come down inside one of them is skipped.
    onto : callable(PushAction) -> PushAction or None, optional
        Moves a planned push onto the face the pad really meets (`box` enclosing several
        parts); None skips that push.
    surface : (M, 3) array_like, optional
        The parts' points: each push starts where the pad meets them (:func:`on_surface`).
    prefer : callable(PushAction) -> float, optional
        A penalty per planned push (0 is best): pushes are tried by penalty, then by how
        nearly they point at the goal (a hinged pair prefers pushes that keep it closed).
    fallback : callable() -> ActionResult, optional
        Another action (e.g. :func:`~artreg.control.drag.execute_drag`), run in place of
        the turning pushes when no push towards the goal can be run, and when no push can
        be run at all; the returned action is then None unless a push ran after it.

    Returns
    -------
    result : ActionResult
        Of the last push tried. ``stopped_by`` "contact_lost" asks the caller to re-plan from
        a fresh view; "unexpected_contact" means the arm halted and backed off.
    action : PushAction or None
        The push that ran (None when no direction could be reached).
    theta : float
        Its bearing.
    """
    result = ActionResult("push", False, False, 0.0, "approach_blocked")
    config = ActionConfig() if action_config is None else action_config
    g = _xy(target, "target") - box.center[:2]
    options = []
    for rank, (axis, sign) in enumerate(choose_direction(box, target)[:3]):
        if float(sign * box.axis(axis)[:2] @ g) <= 0.0:
            break  # pushing away from the goal
        # Each option updates its own copy of the PID: only the push that runs counts.
        trial = copy.deepcopy(pid)
        action, theta, _ = plan_goal_push(box, target, trial, axis, sign, action_config)
        if rank > 0 and abs(theta) > np.radians(30.0):
            # The better direction may be out of reach: this one, far off the goal, turns
            # the part most when pushed at its edge (its next push may then be the better).
            action, theta, _ = plan_goal_push(
                box, target, copy.deepcopy(pid), axis, sign, action_config, turn=True
            )
        if onto is not None:
            moved = onto(action)
            if moved is None:
                continue
            action = moved
        penalty = 0.0 if prefer is None else float(prefer(action))
        turning = rank > 0 and abs(theta) > np.radians(30.0)
        options.append((penalty, rank, action, theta, trial, turning))
    for _, _, action, theta, trial, turning in sorted(options, key=lambda o: o[:2]):
        if turning and fallback is not None:
            result, fallback = fallback(), None
            if result.stopped_by != "approach_blocked":
                return result, None, theta
        result = try_push(
            arm, sensors, action, obstacles, pid.config, config, on_progress, surface, [box]
        )
        if result.stopped_by != "approach_blocked":
            pid.__dict__.update(trial.__dict__)
            return result, action, theta
    if fallback is not None:
        result = fallback()
    return result, None, 0.0
