"""Grasp-and-drag: where no push towards the goal can be made (single objects, hinged pairs).

The push controller pushes along the part's box axes with the pad on an inner finger face,
so the open gripper straddles the part: a push along a part longer than ~11.5 cm would put
the far finger down on it, and pushes whose start lies beyond the tactile arm's reach are
refused. When the direction towards the goal is one of those, the controller's only pushes
are far off the goal, made at an edge to turn the part; with the centre of mass shifted the
turns hardly come (BENCHMARKS.md, goal-driven control, single/com). A drag does what the
pull of a hold-pull does without the holding arm: grasp the part from above across its
short axis, slide it along the table straight towards the goal, release. It is not in the
paper (whose objects are pushed only); the loop uses it where no push towards the goal can
be run, and for a hinged pair's part more than 4 cm from its goal (20-28 cm long, a pair
had most pushes refused; the neighbour follows on the hinge, :mod:`artreg.control.loop`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.interaction.actions import ActionConfig, PartBox
from artreg.interaction.execution import (
    ActionResult,
    ContactWatch,
    both_pads,
    grasp_pose,
    retreat,
    shifted,
    travel_to,
)
from artreg.robots.protocols import Arm, TactileSensor

__all__ = ["execute_drag", "plan_drag"]

Array = NDArray[np.float64]


#: Longest drag (m), :func:`plan_drag`'s and :func:`execute_drag`'s default.
MAX_DRAG = 0.06


def plan_drag(
    box: PartBox,
    target: ArrayLike,
    config: ActionConfig,
    max_distance: float = MAX_DRAG,
    across: ArrayLike | None = None,
) -> tuple[Array, Array, Array, float]:
    """Where to grasp, which way to close, and the drag (direction, distance).

    The grasp is at the box centre (seen from above), the pads a push depth below the top
    (clear of the table), the fingers closing across the box's shorter horizontal axis, or,
    with `across`, along the box axis most nearly along it (a hinged pair's part is grasped
    across the line to its neighbour, so neither finger comes down on the neighbour, also
    for a cube, whose axes are about equally long); the drag runs straight towards
    `target`, at most `max_distance` (the tracker follows the part from the frames after
    the drag with the drag as a candidate motion, and a shorter drag lands nearer where it
    was meant to).

    Returns
    -------
    point : (3,) float64
    closing : (3,) float64
        Unit, horizontal.
    direction : (3,) float64
        Unit, horizontal.
    distance : float
        Metres.
    """
    g = np.asarray(target, dtype=np.float64)[:2] - box.center[:2]
    distance = min(float(np.linalg.norm(g)), float(max_distance))
    direction = np.r_[g / max(float(np.linalg.norm(g)), 1e-12), 0.0]
    if across is None:
        short = int(np.argmin(box.extents[:2]))
    else:
        a = np.asarray(across, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a[:2]) < 1e-9:
            raise ValueError(f"across must be a finite 3-vector with a horizontal part, got {a!r}")
        short = int(np.argmax([abs(float(box.axis(k)[:2] @ a[:2])) for k in (0, 1)]))
    closing = box.axis(short).copy()
    closing[2] = 0.0
    closing /= max(float(np.linalg.norm(closing)), 1e-12)
    point = box.center.copy()
    lowest = config.support_z + config.pad_reach + config.table_clearance
    point[2] = max(box.top - config.push_depth, lowest)
    return point, closing, direction, distance


#: Widest part the open gripper closes across (m): its inner faces are 14 cm apart
#: (:class:`artreg.interaction.approach.HandGeometry`), less a centimetre a side for a
#: one-view box's error.
GRASP_WIDTH = 0.12


def _closings(box: PartBox, closing: Array) -> list[Array]:
    """The planned closing, its other wrist turn, then across it (horizontally) if the part
    fits the open hand that way: a finger coming down on a neighbour beside the planned
    axis (a slide pair's parts lie along either) stops the descent short, and the other
    way keeps both fingers on the part's own sides."""
    ways = [closing, -closing]
    other = np.array([-closing[1], closing[0], 0.0])
    # The box's width along `other`: its extents projected (a one-view box may be tilted).
    width = sum(abs(float(box.axis(j) @ other)) * float(box.extents[j]) for j in range(3))
    if width <= GRASP_WIDTH:
        ways += [other, -other]
    return ways


def execute_drag(
    arm: Arm,
    sensors: Sequence[TactileSensor],
    box: PartBox,
    target: ArrayLike,
    config: ActionConfig | None = None,
    max_distance: float = MAX_DRAG,
    across: ArrayLike | None = None,
    turn: float = 0.0,
) -> tuple[ActionResult, Array]:
    """Grasp the part from above, drag it towards `target` (turning it by `turn` about the
    vertical through the grasp on the way), release, go home.

    Parameters
    ----------
    arm : Arm
        The tactile arm (its pads must both touch for a grasp, and stay touching).
    sensors : sequence of TactileSensor
    box : PartBox
        The part as tracked now.
    target : (3,) array_like
        Where its box centre should go.
    config : ActionConfig, optional
    max_distance : float
        Longest drag, metres.
    across : (3,) array_like, optional
        Close the fingers along the box axis most nearly along this (:func:`plan_drag`).
    turn : float
        Radians, counter-clockwise seen from above, at most 0.6 (35 deg) either way: the
        wrist turns the held part while the hand slides (a hinged pair's heading, which a
        straight drag cannot change, :mod:`artreg.control.loop`). The part turns by the
        fraction of the drag that ran: ``turn * travelled / distance``.

    Returns
    -------
    result : ActionResult
        Kind "drag"; ``stopped_by`` "approach_blocked" (grasp pose out of reach),
        "grasp_failed", or the contact watch's reason when the pads let go.
    motion : (3,) float64
        The hand's travel while it held the part (zero when it never grasped).
    """
    config = ActionConfig() if config is None else config
    if not (isinstance(turn, (int, float)) and np.isfinite(turn) and abs(turn) <= 0.6):
        raise ValueError(f"turn must be a finite angle within +-0.6 rad, got {turn!r}")
    point, closing, direction, distance = plan_drag(box, target, config, max_distance, across)
    home = arm.state().world_T_ee.copy()
    height, speed, free = config.approach_height, config.travel_speed, config.free_travel

    def finish(stopped: str | None, travelled: float, contact: bool) -> tuple[ActionResult, Array]:
        arm.open_gripper()
        retreat(arm, home, height, speed, free)
        done = stopped is None and travelled >= 0.9 * distance
        return ActionResult("drag", done, contact, travelled, stopped), travelled * direction

    arm.open_gripper()
    for k, way in enumerate(_closings(box, closing)):
        if k:  # the last approach left the hand where it was blocked: start again from home
            retreat(arm, home, height, speed, free=True)
        grasp = grasp_pose(point, way)
        if travel_to(arm, grasp, height, speed, free):
            break
    else:
        return finish("approach_blocked", 0.0, False)
    if not arm.close_until_contact(max_force=config.grip_force):
        return finish("grasp_failed", 0.0, False)
    start = arm.state().world_T_ee[:3, 3].copy()
    watch = ContactWatch(sensors, 0, unexpected_force=np.inf)  # dragging loads the hand
    goal = shifted(grasp, distance * direction)
    if turn:
        c, sn = np.cos(turn), np.sin(turn)
        goal[:3, :3] = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]]) @ goal[:3, :3]
    moved = arm.move_linear(goal, speed=config.speed, stop=both_pads(sensors, watch))
    travelled = max(float((arm.state().world_T_ee[:3, 3] - start) @ direction), 0.0)
    return finish(moved.stopped_by and (watch.reason or moved.stopped_by), travelled, True)
