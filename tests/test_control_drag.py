"""Dragging a hinged pair's part: grasp axis, which part leads, the neighbour's candidate
motions, against closed forms (no simulator). Whole trials that drag are counted in
tests/test_control_sim.py (hinged pairs drag in every trial there)."""

from __future__ import annotations

import numpy as np
import pytest

from artreg.control.drag import execute_drag, plan_drag
from artreg.control.loop import (
    DRAG_SWINGS,
    PAIR_TURN_MAX,
    PAIR_TURN_MIN,
    _drag_part,
    _dragged_with,
    _held_motion,
    _pair_turn,
)
from artreg.interaction.actions import ActionConfig, PartBox
from support.scenes import pose


def _pose(x, y, yaw_deg, z=0.02):
    return pose([0.0, 0.0, np.radians(yaw_deg)], [x, y, z])


@pytest.mark.parametrize("yaw", [0.0, 35.0, -120.0])
@pytest.mark.parametrize("across_axis", [0, 1])
def test_a_cube_is_grasped_across_the_line_to_its_neighbour(yaw, across_axis):
    # A cube's axes are equally long: the shorter-axis rule cannot say which way to close;
    # `across` picks the box axis along it, whichever it is, and the grasp stays centred.
    T = _pose(0.05, -0.03, yaw)
    box = PartBox(T, np.array([0.06, 0.0601, 0.06]), top_z=0.06)
    across = T[:3, across_axis] + 0.2 * T[:3, 1 - across_axis]  # 11 deg off the axis
    before = across.copy()
    point, closing, direction, distance = plan_drag(
        box, [0.2, 0.1, 0.0], ActionConfig(), 0.06, across
    )
    assert abs(float(closing @ T[:3, across_axis])) == pytest.approx(1.0)
    np.testing.assert_array_equal(across, before)  # the caller's array is not changed
    np.testing.assert_allclose(point[:2], T[:2, 3])
    g = np.array([0.2, 0.1]) - T[:2, 3]
    np.testing.assert_allclose(direction[:2], g / np.linalg.norm(g))
    assert distance == pytest.approx(0.06)  # capped


def test_a_drag_across_nothing_is_refused_by_name():
    box = PartBox(_pose(0.0, 0.0, 0.0), np.array([0.12, 0.06, 0.04]), top_z=0.04)
    with pytest.raises(ValueError, match="across"):
        plan_drag(box, [0.1, 0.0, 0.0], ActionConfig(), across=[0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="across"):
        plan_drag(box, [0.1, 0.0, 0.0], ActionConfig(), across=[1.0, np.nan, 0.0])


def test_the_part_ahead_of_its_neighbour_is_dragged():
    # Parts end to end along x; both 10 cm from their goals, the goals towards +x: part 1
    # (at +x) leads, part 0 would push it. Goals towards -x: part 0 leads.
    boxes = [PartBox(_pose(x, 0.0, 0.0), np.array([0.12, 0.06, 0.04]), 0.04) for x in (0.0, 0.12)]
    ahead = [b.center + np.array([0.1, 0.02, 0.0]) for b in boxes]
    behind = [b.center - np.array([0.1, 0.02, 0.0]) for b in boxes]
    assert _drag_part(boxes, ahead, [0, 1]) == 1
    assert _drag_part(boxes, behind, [0, 1]) == 0
    assert _drag_part(boxes, ahead, [0]) == 0  # only one part is far: that one


def test_the_neighbour_is_tried_carried_by_the_hinge_and_turned_about_it():
    # The held part translates by `moved`; the neighbour's true motion is that translation
    # followed by a turn about the moved hinge. Each candidate must keep the hinge point
    # where the held part carried it, and one must be the true motion for a listed turn.
    pivot = np.array([0.06, 0.03, 0.02])
    moved = np.array([0.04, -0.02, 0.0])
    neighbour = _pose(0.12, 0.0, 10.0)
    hinge_after = pivot + moved
    turn = DRAG_SWINGS[3]
    M = _pose(0.0, 0.0, turn, 0.0)
    M[:2, 3] = hinge_after[:2] - M[:2, :2] @ hinge_after[:2]
    truth = M @ _pose(*moved[:2], 0.0, 0.0) @ neighbour
    candidates = _dragged_with(moved, pivot)
    assert len(candidates) == len(DRAG_SWINGS)
    for C in candidates:
        np.testing.assert_allclose((C @ np.r_[pivot, 1.0])[:2], hinge_after[:2], atol=1e-12)
    assert min(np.abs(C @ neighbour - truth).max() for C in candidates) < 1e-12


def test_a_turned_drag_carries_the_hinge_with_the_held_part():
    # Held part turned by 20 deg about the grasp, then moved: every neighbour candidate keeps
    # the hinge where that rigid motion of the held part puts it (closed form), and the
    # zero swing is the pair moved as one rigid body.
    pivot = np.array([0.06, 0.03, 0.02])
    grasp = np.array([0.0, 0.0, 0.02])
    moved = np.array([0.04, -0.02, 0.0])
    turn = np.radians(20.0)
    c, s = np.cos(turn), np.sin(turn)
    hinge_after = np.array([[c, -s], [s, c]]) @ (pivot[:2] - grasp[:2]) + grasp[:2] + moved[:2]
    candidates = _dragged_with(moved, pivot, grasp, turn)
    for C in candidates:
        np.testing.assert_allclose((C @ np.r_[pivot, 1.0])[:2], hinge_after[:2], atol=1e-12)
    held = _held_motion(moved, grasp, turn)
    np.testing.assert_allclose(candidates[DRAG_SWINGS.index(0.0)], held, atol=1e-12)
    np.testing.assert_allclose(held[:2, 3], grasp[:2] + moved[:2] - held[:2, :2] @ grasp[:2])


@pytest.mark.parametrize("heading", [0.0, 12.0, -40.0, 100.0])
def test_the_pair_turn_is_the_angle_between_the_lines_clipped(heading):
    # Goal line along +x; the pair's line now at `heading` deg: the turn is -heading,
    # clipped to PAIR_TURN_MAX, and none under PAIR_TURN_MIN. Part yaws play no part.
    now = np.array([_pose(0.3, 0.1, 77.0), _pose(0.0, 0.0, -5.0)])
    a = np.radians(heading)
    now[1, :2, 3] = now[0, :2, 3] + 0.12 * np.array([np.cos(a), np.sin(a)])
    G = np.array([_pose(0.0, 0.0, 0.0), _pose(0.12, 0.0, 90.0)])
    want = np.clip(-a, -PAIR_TURN_MAX, PAIR_TURN_MAX) if abs(a) >= PAIR_TURN_MIN else 0.0
    assert _pair_turn(now, G) == pytest.approx(want, abs=1e-12)


def test_a_drag_turn_out_of_range_is_refused_by_name():
    box = PartBox(_pose(0.0, 0.0, 0.0), np.array([0.12, 0.06, 0.04]), top_z=0.04)
    for bad in (np.nan, 1.0):
        with pytest.raises(ValueError, match="turn"):
            execute_drag(None, [], box, [0.1, 0.0, 0.0], turn=bad)  # type: ignore[arg-type]


class _FingerArm:
    """A kinematic arm whose descent stops short when an open finger (7 cm either side of
    the tool along its y axis) would come down inside `neighbour`'s footprint, as the
    simulated hand's stalls on a slide pair's other part."""

    def __init__(self, neighbour: PartBox) -> None:
        from artreg.robots.types import ArmState

        self._state = ArmState
        self.neighbour = neighbour
        self.T = _pose(0.3, 0.3, 0.0, 0.4)
        self.descents: list[np.ndarray] = []

    def state(self):
        return self._state("fake", np.zeros(9), [], [], self.T.copy())

    def _finger_on_neighbour(self, T) -> bool:
        inv = np.linalg.inv(self.neighbour.world_T_box)
        for side in (-0.07, 0.07):
            p = inv @ np.r_[T[:3, 3] + side * T[:3, 1], 1.0]
            if np.all(np.abs(p[:2]) <= self.neighbour.extents[:2] / 2):
                return True
        return False

    def move_linear(self, world_T_ee_target, speed=0.05, stop=None):
        from artreg.robots.types import MoveResult

        T = np.asarray(world_T_ee_target, dtype=np.float64)
        if T[2, 3] < 0.05:
            self.descents.append(T[:3, 1].copy())
            if self._finger_on_neighbour(T):
                return MoveResult(False, None, self.T.copy(), 0.0, 0.0)
        d = float(np.linalg.norm(T[:3, 3] - self.T[:3, 3]))
        self.T = T.copy()
        return MoveResult(True, None, self.T.copy(), d, 0.0)

    def open_gripper(self) -> None:
        pass

    def close_until_contact(self, max_force=10.0) -> bool:
        return True

    def hold(self, force_n) -> bool:
        return True

    def wrench(self):
        return np.zeros(6)


class _TouchingPad:
    def read(self):
        from artreg.robots.types import TactileReading

        return TactileReading(0.0, np.zeros((1, 3)), [[0.0, 0.0, 1.0]], [[2.0, 0.0, 0.0]], True)


@pytest.mark.parametrize("yaw", [0.0, 30.0])
def test_a_drag_whose_fingers_would_land_on_the_neighbour_grasps_across_the_other_axis(yaw):
    # A slide pair side by side across their short axes: closing across the short axis puts
    # a finger on the neighbour (the descent stalls), so the drag must close across the
    # long axis, which the open hand spans (10 cm < GRASP_WIDTH), and then drag.
    from artreg.control.drag import GRASP_WIDTH

    T = _pose(0.0, 0.0, yaw)
    box = PartBox(T, np.array([0.10, 0.06, 0.04]), top_z=0.04)
    neighbour = PartBox(
        _pose(*(T[:2, 3] + 0.065 * T[:2, 1]), yaw), np.array([0.10, 0.06, 0.04]), 0.04
    )
    arm = _FingerArm(neighbour)
    result, moved = execute_drag(arm, [_TouchingPad()] * 2, box, [0.1, 0.0, 0.0])
    assert result.stopped_by is None and result.contact
    assert abs(float(arm.descents[-1] @ T[:3, 0])) == pytest.approx(1.0)  # across the long axis
    assert [abs(float(d @ T[:3, 1])) for d in arm.descents[:2]] == pytest.approx([1.0, 1.0])
    assert np.linalg.norm(moved) > 0.05
    # A part too long for the open hand across its long axis: nothing else to try.
    wide = PartBox(T, np.array([GRASP_WIDTH + 0.01, 0.06, 0.04]), top_z=0.04)
    arm = _FingerArm(neighbour)
    result, moved = execute_drag(arm, [_TouchingPad()] * 2, wide, [0.1, 0.0, 0.0])
    assert result.stopped_by == "approach_blocked" and not result.contact
    assert len(arm.descents) == 2 and not np.any(moved)


class _RecordingArm:
    """A kinematic arm that goes wherever it is told and records how."""

    def __init__(self, T, free: bool) -> None:
        self.T, self.moves = np.array(T, dtype=np.float64), []
        if free:
            self.move_free = self._move_free

    def state(self):
        from artreg.robots.types import ArmState

        return ArmState("fake", np.zeros(9), [], [], self.T.copy())

    def move_linear(self, world_T_ee_target, speed=0.05, stop=None):
        return self._go("linear", world_T_ee_target)

    def _move_free(self, world_T_ee_target):
        return self._go("free", world_T_ee_target)

    def _go(self, how, T):
        from artreg.robots.types import MoveResult

        self.moves.append((how, np.array(T, dtype=np.float64)))
        self.T = np.array(T, dtype=np.float64)
        return MoveResult(True, None, self.T.copy(), 0.0, 0.0)


@pytest.mark.parametrize("free", [True, False])
def test_an_arm_an_action_left_away_from_home_is_put_back_from_above(free):
    from artreg.control.loop import HOME_TOLERANCE, _back_home

    home = _pose(0.15, -0.25, 90.0, 0.38)
    near = home.copy()
    near[:3, 3] += [0.6 * HOME_TOLERANCE, 0.0, 0.0]  # within the tolerance: left alone
    arm = _RecordingArm(near, free)
    _back_home(arm, home)
    assert arm.moves == []
    away = _pose(0.17, -0.26, 80.0, 0.30)  # below home and turned: up first, then home
    arm = _RecordingArm(away, free)
    _back_home(arm, home)
    (how_up, up), (how, last) = arm.moves
    assert how_up == "linear" and up[2, 3] == pytest.approx(home[2, 3])
    np.testing.assert_allclose(up[:2, 3], away[:2, 3])
    assert how == ("free" if free else "linear")
    np.testing.assert_allclose(last, home)
    np.testing.assert_allclose(arm.T, home)


class _NoCrossingArm(_RecordingArm):
    """A kinematic arm whose straight tool lines across (not up or down) are blocked, as
    per-tick IK is on a line through a reconfiguration; joint-space moves go anywhere."""

    def move_linear(self, world_T_ee_target, speed=0.05, stop=None):
        from artreg.robots.types import MoveResult

        T = np.asarray(world_T_ee_target, dtype=np.float64)
        if np.linalg.norm(T[:2, 3] - self.T[:2, 3]) > 1e-9:
            self.moves.append(("blocked", T.copy()))
            return MoveResult(False, None, self.T.copy(), 0.0, 0.0)
        return self._go("linear", T)


@pytest.mark.parametrize("free", [True, False])
def test_a_blocked_straight_approach_falls_back_to_a_free_space_move(free):
    from artreg.interaction.execution import travel_to

    start = _pose(0.15, -0.25, 90.0, 0.38)
    target = _pose(0.05, 0.08, 0.0, 0.03)
    arm = _NoCrossingArm(start, free)
    reached = travel_to(arm, target, 0.1, 0.2)
    if not free:  # no free-space move to fall back on: blocked
        assert not reached and not any(how == "free" for how, _ in arm.moves)
        return
    assert reached
    np.testing.assert_allclose(arm.T, target)
    hows = [how for how, _ in arm.moves]
    # Up, blocked across; back to the start; joint space to above the target; down onto it.
    assert hows.index("blocked") < hows.index("free")
    above = next(T for how, T in arm.moves if how == "free" and T[0, 3] == target[0, 3])
    assert above[2, 3] == pytest.approx(target[2, 3] + 0.1)
    assert arm.moves[-1][0] == "linear"


class _ShortDescentArm(_RecordingArm):
    """A kinematic arm whose descents end `short` metres above the target, stopped by
    `stopped_by` (None: the move ran out without reaching, as IK at the edge of the reach)."""

    def __init__(self, T, short, stopped_by):
        super().__init__(T, False)
        self.short, self.stopped_by = short, stopped_by

    def move_linear(self, world_T_ee_target, speed=0.05, stop=None):
        from artreg.robots.types import MoveResult

        T = np.array(world_T_ee_target, dtype=np.float64)
        if stop != "unexpected_contact":
            return self._go("linear", T)
        T[2, 3] += self.short
        self.T = T
        return MoveResult(False, self.stopped_by, T.copy(), 0.0, 0.0)


@pytest.mark.parametrize(
    ("short", "stopped_by", "reached"),
    [(0.003, None, True), (0.008, None, False), (0.003, "unexpected_contact", False)],
)
def test_a_descent_ending_millimetres_short_with_nothing_touched_arrives(
    short, stopped_by, reached
):
    from artreg.interaction.execution import APPROACH_TOLERANCE, travel_to

    assert short < APPROACH_TOLERANCE or not reached
    arm = _ShortDescentArm(_pose(0.15, -0.25, 90.0, 0.38), short, stopped_by)
    assert travel_to(arm, _pose(0.05, 0.08, 0.0, 0.03), 0.1, 0.2) is reached
