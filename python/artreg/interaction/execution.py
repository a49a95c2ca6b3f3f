"""Run push and hold-pull actions on arms, through the ``artreg.robots`` Protocols only.

Paper Sec. 3.4.2: the tactile arm pushes with a finger pad; for a hold-pull the camera arm
presses part 1 down with its wrist force sensor (~8 N) while the tactile arm grasps part 2
from above, closes until its pads touch and pulls. Tactile contact is watched throughout: a
push or pull stops when contact is lost or when something other than the working pad touches
the hand (read off the wrist wrench), and the arm backs off along the way it came.

Every motion is a straight ``move_linear``; moves to an action go up to a safe height first,
then across, then down, so they do not sweep through the scene. Nothing here knows the
simulator: a real arm implementing ``Arm`` / ``TactileSensor`` runs the same code.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from artreg.interaction.actions import ActionConfig, HoldPullAction, PushAction
from artreg.robots.protocols import Arm, FreeSpaceArm, TactileSensor

# The motion helpers (`shifted`, `travel_to`, `retreat`, `grasp_pose`, `both_pads`) are public for
# the other actions built on them (`artreg.control.drag`).
__all__ = [
    "ActionResult",
    "ContactWatch",
    "both_pads",
    "execute_hold_pull",
    "execute_push",
    "grasp_pose",
    "pad_tool_pose",
    "retreat",
    "shifted",
    "travel_to",
]

Array = NDArray[np.float64]
_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class ActionResult:
    """What happened when an action ran.

    Attributes
    ----------
    kind : {"push", "hold-pull"}
    completed : bool
        The whole push / pull distance was travelled in contact.
    contact : bool
        The working pad touched the part (a push that never touches tells nothing).
    travelled : float
        Metres pushed or pulled while in contact (from first contact for pushes).
    stopped_by : str or None
        "contact_lost", "unexpected_contact", "no_contact", "approach_blocked", "hold_failed",
        "grasp_failed" or None.
    hold_force : float
        Hold-pulls: force the holding arm measured along its pressing direction, N.
    """

    kind: str
    completed: bool
    contact: bool
    travelled: float
    stopped_by: str | None
    hold_force: float = 0.0


class ContactWatch:
    """A ``move_linear`` stop condition watching the tactile pads and the wrist wrench.

    Fires when, after first contact, the working pad has travelled `loss_distance` without
    contact (a part that slides on when the arm pauses, or bounces off, is met again within
    it; a part that turned away is not); when the wrench exceeds the working pad's own force by
    `unexpected_force` N (something else touches the hand or fingers) or any other pad is in
    contact; or, with `require_contact_within`, when no contact came in that distance.

    Parameters
    ----------
    sensors : sequence of TactileSensor
        The arm's pads.
    working : int
        Index of the pad expected to touch.
    loss_distance : float
        Metres of tool travel without contact that count as contact lost.
    unexpected_force : float
        Newtons of wrench beyond the working pad's force that count as unexpected contact.
    require_contact_within : float or None
        Metres of end-effector travel without contact after which the move stops.
    """

    def __init__(
        self,
        sensors: Sequence[TactileSensor],
        working: int = 0,
        loss_distance: float = 0.01,
        unexpected_force: float = 5.0,
        require_contact_within: float | None = None,
    ) -> None:
        self.sensors = list(sensors)
        if not self.sensors:
            raise ValueError("sensors must hold at least one TactileSensor")
        if not 0 <= working < len(self.sensors):
            raise ValueError(f"working must index into sensors, got {working}")
        self.working = working
        self.loss_distance = float(loss_distance)
        self.unexpected_force = float(unexpected_force)
        self.require_contact_within = require_contact_within
        self.touched = False
        self.reason: str | None = None
        self._last_touch: Array | None = None
        self._start: Array | None = None
        self.contact_ee: Array | None = None  # tool position at first contact

    def __call__(self, arm: Arm) -> bool:
        """Check once (called by the arm at every control tick); True stops the move."""
        ee = arm.state().world_T_ee[:3, 3]
        if self._start is None:
            self._start = ee.copy()
        readings = [s.read() for s in self.sensors]
        work = readings[self.working]
        others = any(r.in_contact for i, r in enumerate(readings) if i != self.working)
        pad_force = float(np.linalg.norm(work.forces.sum(axis=0)))
        extra = float(np.linalg.norm(arm.wrench()[:3])) - pad_force
        if others or extra > self.unexpected_force:
            self.reason = "unexpected_contact"
            return True
        if work.in_contact:
            if not self.touched:
                self.contact_ee = ee.copy()
            self.touched, self._last_touch = True, ee.copy()
            return False
        if self._last_touch is not None:
            if np.linalg.norm(ee - self._last_touch) > self.loss_distance:
                self.reason = "contact_lost"
                return True
            return False
        limit = self.require_contact_within
        if limit is not None and np.linalg.norm(ee - self._start) > limit:
            self.reason = "no_contact"
            return True
        return False


def pad_tool_pose(arm: Arm, sensor: TactileSensor, point: Array, direction: Array) -> Array:
    """Tool pose putting `sensor`'s face centre at `point`, facing `direction`, fingers down.

    The pad's place on the hand is read off the sensor (its taxel positions and normals) and
    the arm's current tool pose, so no arm model is needed.

    Parameters
    ----------
    arm : Arm
    sensor : TactileSensor
        A pad on `arm`'s fingers.
    point : (3,) float
        World position for the pad's face centre.
    direction : (3,) float
        Horizontal unit direction the pad faces (the push direction).

    Returns
    -------
    (4, 4) float64
        ``world_T_ee`` for ``move_linear``.
    """
    ee = arm.state().world_T_ee
    reading = sensor.read()
    ee_R = ee[:3, :3].T
    centre_e = ee_R @ (reading.positions.mean(axis=0) - ee[:3, 3])
    normal_e = ee_R @ reading.normals.mean(axis=0)
    z_e = np.array([0.0, 0.0, 1.0])  # the tool axis, which points down the fingers
    normal_e -= (normal_e @ z_e) * z_e
    normal_e /= np.linalg.norm(normal_e)
    d = np.asarray(direction, dtype=np.float64)
    B_e = np.column_stack([normal_e, z_e, np.cross(normal_e, z_e)])
    B_w = np.column_stack([d, _DOWN, np.cross(d, _DOWN)])
    T = np.eye(4)
    T[:3, :3] = B_w @ B_e.T
    T[:3, 3] = np.asarray(point, dtype=np.float64) - T[:3, :3] @ centre_e
    return T


def shifted(T: Array, offset: Array) -> Array:
    """`T` translated by the world-frame `offset` (a copy; the rotation is kept)."""
    out = T.copy()
    out[:3, 3] = out[:3, 3] + offset
    return out


def _free_move(arm: Arm, target: Array) -> bool | None:
    """A joint-space move where the arm offers one (:class:`FreeSpaceArm`); None if not."""
    return bool(arm.move_free(target).reached) if isinstance(arm, FreeSpaceArm) else None


#: A travel ends at its target when the descent stops this near it with nothing touched (m).
APPROACH_TOLERANCE = 0.005


def travel_to(arm: Arm, target: Array, height: float, speed: float, free: bool = False) -> bool:
    """Up to `height` above the target, across, then down onto it; False if blocked.

    The descent goes at most 0.1 m/s, watching for contact. With `free`, the arm first
    tries a free-space (joint-space) move to `height` above the target: from a far start,
    such as the camera arm's view, a straight tool line runs at the edge of the reach or
    through a reconfiguration per-tick IK cannot follow. Otherwise, or when that is blocked,
    the tool crosses in straight lines at the higher of the start and `height` above the
    target. When the straight route is blocked and free space was not tried, the arm goes
    back to its start and tries the free-space move then (a planner's fallback): the line
    from a pose left at an action's end can run through a reconfiguration too.
    """
    here = arm.state().world_T_ee.copy()
    low = target.copy()
    low[2, 3] = target[2, 3] + height
    ok = _free_move(arm, low) if free else None
    if ok is False:  # blocked on the way: back to the start, then the straight route
        retreat(arm, here, height, speed, free=True)
    if not ok and not _straight_above(arm, here, low, speed):
        if free or not isinstance(arm, FreeSpaceArm):
            return False
        retreat(arm, here, height, speed, free=True)
        if not _free_move(arm, low):
            return False
    descent = arm.move_linear(target, speed=min(speed, 0.1), stop="unexpected_contact")
    # A descent that touched nothing and ended a few millimetres short (an arm's IK at the
    # edge of its reach settles 2-3 mm off) is where an action can start: its pre-contact
    # gap and a grasp's finger clearance are centimetres.
    off = np.linalg.norm(descent.world_T_ee[:3, 3] - target[:3, 3])
    return bool(descent.reached or (descent.stopped_by is None and off <= APPROACH_TOLERANCE))


def _straight_above(arm: Arm, here: Array, low: Array, speed: float) -> bool:
    """Up from `here`, then across in a straight tool line to above `low`, at the higher of
    the two; False if the arm did not get there."""
    safe = max(here[2, 3], low[2, 3])
    up, high = here.copy(), low.copy()
    up[2, 3] = high[2, 3] = safe
    return all(arm.move_linear(T, speed=speed).reached for T in (up, high))


def retreat(arm: Arm, home: Array, height: float, speed: float, free: bool = False) -> None:
    """Back up vertically by `height`, then go to `home` (with `free`, by a free-space
    move where the arm offers one; else through the same safe height)."""
    here = arm.state().world_T_ee
    up = shifted(here, np.array([0.0, 0.0, height]))
    arm.move_linear(up, speed=min(speed, 0.1))
    if free and _free_move(arm, home):
        return
    above_home = home.copy()
    above_home[2, 3] = max(home[2, 3], up[2, 3])
    arm.move_linear(above_home, speed=speed)
    arm.move_linear(home, speed=speed)


def execute_push(
    arm: Arm,
    sensors: Sequence[TactileSensor],
    action: PushAction,
    config: ActionConfig | None = None,
    on_progress: Callable[[float], None] | None = None,
    pad: int = 0,
) -> ActionResult:
    """Push with pad `pad` from ``pre_contact`` before the face, ``distance`` past it.

    Parameters
    ----------
    arm : Arm
        The arm carrying the pads.
    sensors : sequence of TactileSensor
        Its pads.
    action : PushAction
    config : ActionConfig, optional
    on_progress : callable(float), optional
        Called after each of ``config.segments`` push moves with the fraction done (the
        caller tracks the parts there); the arm stands still meanwhile.
    pad : int
        Index of the pushing pad in `sensors`.

    Returns
    -------
    ActionResult
        The arm ends back where it started (its home for this action).
    """
    if not isinstance(action, PushAction):
        raise TypeError(f"action must be a PushAction, got {type(action).__name__}")
    config = ActionConfig() if config is None else config
    if not isinstance(config, ActionConfig):
        raise TypeError(f"config must be an ActionConfig, got {type(config).__name__}")
    sensors = list(sensors)
    if not 0 <= pad < len(sensors):
        raise ValueError(f"pad must index into sensors, got {pad}")
    home = arm.state().world_T_ee.copy()
    free = config.free_travel
    arm.open_gripper()
    d = action.direction
    contact_T = pad_tool_pose(arm, sensors[pad], action.point, d)
    start = shifted(contact_T, -config.pre_contact * d)
    if not travel_to(arm, start, config.approach_height, config.travel_speed, free):
        retreat(arm, home, config.approach_height, config.travel_speed, free)
        return ActionResult("push", False, False, 0.0, "approach_blocked")
    # Contact must come before the pad reaches the part's middle (plus 1 cm of slack).
    reach = config.pre_contact + action.depth / 2 + 0.01
    watch = ContactWatch(sensors, pad, require_contact_within=reach)
    total = config.pre_contact + action.distance
    target = start
    stopped = None
    for k in range(1, config.segments + 1):
        target = shifted(start, total * k / config.segments * d)
        result = arm.move_linear(target, speed=config.speed, stop=watch)
        if result.stopped_by is not None:
            stopped = watch.reason or result.stopped_by
            break
        if on_progress is not None:
            on_progress(k / config.segments)
    end = arm.state().world_T_ee[:3, 3]
    travelled = 0.0
    if watch.contact_ee is not None:
        travelled = max(float((end - watch.contact_ee) @ d), 0.0)
    # Back off along the push line before lifting, so the pad does not drag the part.
    arm.move_linear(shifted(arm.state().world_T_ee, -0.02 * d), speed=config.speed)
    retreat(arm, home, config.approach_height, config.travel_speed, free)
    completed = stopped is None and watch.touched
    return ActionResult("push", completed, watch.touched, travelled, stopped)


def grasp_pose(point: Array, closing: Array) -> Array:
    """Tool pointing down, fingers closing along `closing` (tool y), at `point`."""
    y = np.asarray(closing, dtype=np.float64)
    x = np.cross(y, _DOWN)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, _DOWN])
    T[:3, 3] = point
    return T


def execute_hold_pull(
    holder: Arm,
    puller: Arm,
    puller_sensors: Sequence[TactileSensor],
    action: HoldPullAction,
    config: ActionConfig | None = None,
) -> ActionResult:
    """Hold part 1 with `holder`, grasp part 2 with `puller`, pull, release, go home.

    The holding arm carries the camera, so nothing is tracked meanwhile (paper): the caller
    observes before and after, once both arms are home.

    Parameters
    ----------
    holder : Arm
        Presses along the action's hold direction with its wrist force sensor.
    puller : Arm
        Grasps from above and pulls.
    puller_sensors : sequence of TactileSensor
        The puller's pads (both must touch for a grasp).
    action : HoldPullAction
    config : ActionConfig, optional

    Returns
    -------
    ActionResult
    """
    if not isinstance(action, HoldPullAction):
        raise TypeError(f"action must be a HoldPullAction, got {type(action).__name__}")
    config = ActionConfig() if config is None else config
    if not isinstance(config, ActionConfig):
        raise TypeError(f"config must be an ActionConfig, got {type(config).__name__}")
    sensors = list(puller_sensors)
    h_home = holder.state().world_T_ee.copy()
    p_home = puller.state().world_T_ee.copy()
    height, speed = config.approach_height, config.travel_speed
    free = config.free_travel

    def finish(stopped: str | None, travelled: float, force: float, contact: bool) -> ActionResult:
        puller.open_gripper()
        retreat(puller, p_home, height, speed, free)
        retreat(holder, h_home, height, speed, free)
        done = stopped is None and travelled >= 0.9 * action.pull_distance
        return ActionResult("hold-pull", done, contact, travelled, stopped, force)

    # Hold: closed fingers, tool along the pressing direction, starting 1.5 cm above.
    holder.close_until_contact(max_force=20.0)  # nothing between the fingers: they close
    above = action.hold_point - 0.015 * action.hold_direction
    closing = _hold_closing(action)
    # The closed hand is the same turned half round: where the straight move falls short of
    # one wrist turn (seed 808 of the goal-driven trials), the other may be reached.
    if not any(
        travel_to(holder, grasp_pose(above, c), height, speed, free) for c in (closing, -closing)
    ):
        return finish("approach_blocked", 0.0, 0.0, False)
    if not holder.hold(action.hold_force) and not _press(holder, action):
        return finish("hold_failed", 0.0, 0.0, False)
    force = float(-(holder.wrench()[:3] @ action.hold_direction))
    # Grasp from above with the gripper wide open, then close until both pads touch.
    puller.open_gripper()
    grasp = grasp_pose(action.grasp_point, action.grasp_closing)
    if not travel_to(puller, grasp, height, speed, free):
        grasp = grasp_pose(action.grasp_point, -action.grasp_closing)  # the other wrist turn
        if not travel_to(puller, grasp, height, speed, free):
            return finish("approach_blocked", 0.0, force, False)
    if not puller.close_until_contact(max_force=config.grip_force):
        return finish("grasp_failed", 0.0, force, False)
    start = puller.state().world_T_ee[:3, 3].copy()
    watch = ContactWatch(sensors, 0, unexpected_force=np.inf)  # pulling loads the whole hand
    pulled = puller.move_linear(
        shifted(grasp, action.pull_distance * action.pull_direction),
        speed=config.speed,
        stop=both_pads(sensors, watch),
    )
    travelled = float((puller.state().world_T_ee[:3, 3] - start) @ action.pull_direction)
    stopped = pulled.stopped_by and (watch.reason or pulled.stopped_by)
    return finish(stopped, max(travelled, 0.0), force, True)


#: The guarded press behind a failed ``Arm.hold``: it backs off this far, then approaches at
#: this speed for at most this depth, stopping at the hold force.
_PRESS_BACK, _PRESS_SPEED, _PRESS_DEPTH = 0.003, 0.002, 0.01


def _press(holder: Arm, action: HoldPullAction) -> bool:
    """Press the part with a guarded straight move; True once the hold force is reached.

    ``Arm.hold``'s force loop needs the force to stay within 0.5 N of the target for 0.1 s.
    On a stiff contact (both closed fingertips on a part pressed onto the table: ~160 N/mm
    in simulation, seen with the heavier shifted-centre-of-mass parts) its steps of a quarter
    of a millimetre swing the force between 0 and ~30 N and it never settles, although the
    part is pressed. A slow approach that stops at the hold force (2 mm/s: ~5 N a control
    tick on such a contact) holds the part as well, and the arm then stays where it stopped.
    """
    d = action.hold_direction
    here = holder.state().world_T_ee
    back = shifted(here, -_PRESS_BACK * d)
    holder.move_linear(back, speed=0.01)

    def pressed(arm: Arm) -> bool:
        return float(-(arm.wrench()[:3] @ d)) >= action.hold_force

    moved = holder.move_linear(
        shifted(back, (_PRESS_BACK + _PRESS_DEPTH) * d), speed=_PRESS_SPEED, stop=pressed
    )
    return moved.stopped_by is not None


def _hold_closing(action: HoldPullAction) -> Array:
    """Fingers of the holding hand: the action's `hold_closing`, else across the pull."""
    if action.hold_closing is not None:
        return action.hold_closing
    c = np.cross(action.pull_direction, _DOWN)
    return c / np.linalg.norm(c)


def both_pads(sensors: Sequence[TactileSensor], watch: ContactWatch) -> Callable[[Arm], bool]:
    """Stop a pull when either pad loses contact (a grasp needs both) for 3 checks in a row."""
    misses = [0]

    def stop(arm: Arm) -> bool:
        if all(s.read().in_contact for s in sensors):
            misses[0] = 0
            return False
        misses[0] += 1
        if misses[0] >= 3:
            watch.reason = "contact_lost"
            return True
        return False

    return stop
