"""Hinged pairs and goal symmetries in the controller, against closed forms (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from artreg.control.goal import GoalFit, consistent_goals
from artreg.control.loop import _pair_box
from artreg.control.planner import (
    HingeStop,
    fold_choice,
    hinge_point,
    next_action,
    relative_yaw_error,
)
from artreg.control.push import PushControlConfig, plan_fold_push, try_push
from artreg.interaction.actions import ActionConfig, PartBox, PushAction


def _pose(x, y, yaw_deg, z=0.02):
    a = np.radians(yaw_deg)
    T = np.eye(4)
    T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    T[:3, 3] = x, y, z
    return T


def _turn(T, pivot, deg):
    """T turned by deg about the vertical through pivot (world frame)."""
    M = _pose(0.0, 0.0, deg, 0.0)
    M[:2, 3] = pivot[:2] - M[:2, :2] @ pivot[:2]
    return M @ T


def _pair(yaw=30.0):
    """Two 12 cm parts end to end along their x axes, a hinge at their +y corner."""
    base = _pose(0.05, -0.02, yaw)
    goal = np.array([base, base @ _pose(0.12, 0.0, 0.0, 0.0)])
    pivot = (base @ np.r_[0.06, 0.03, 0.0, 1.0])[:3]
    return goal, pivot


@pytest.mark.parametrize("turn", [-35.0, 20.0, 60.0])
@pytest.mark.parametrize("which", [0, 1])
def test_the_hinge_is_the_fixed_point_of_the_relative_motion(turn, which):
    goal, pivot = _pair()
    now = goal.copy()
    now[which] = _turn(goal[which], pivot, turn)
    # The whole pair moved too: the hinge moves with it, and is found where it is now.
    carry = _pose(-0.07, 0.11, 25.0, 0.0)
    now = carry @ now
    true_pivot = (carry @ np.r_[pivot, 1.0])[:3]
    found = hinge_point(now, goal, fallback=true_pivot + np.array([0.03, 0.0, 0.0]))
    np.testing.assert_allclose(found[:2], true_pivot[:2], atol=1e-9)
    sign = 1.0 if which == 1 else -1.0
    assert np.degrees(relative_yaw_error(now, goal)) == pytest.approx(sign * turn)


def test_a_hinge_barely_turned_falls_back():
    goal, pivot = _pair()
    now = goal.copy()
    now[1] = _turn(goal[1], pivot, 1.0)  # under 3 deg: the fixed point is noise-dominated
    fallback = np.array([0.3, 0.2, 0.01])
    np.testing.assert_allclose(hinge_point(now, goal, fallback), fallback)
    with pytest.raises(ValueError, match="fallback"):
        hinge_point(now, goal, [0.0, 0.0])


@pytest.mark.parametrize("which", [0, 1])
def test_fold_turns_back_the_part_that_swung(which):
    goal, pivot = _pair()
    now = goal.copy()
    now[which] = _turn(goal[which], pivot, 25.0)
    part, angle = fold_choice(now, goal, pivot)
    assert part == which
    assert np.degrees(angle) == pytest.approx(-25.0)
    # The planner folds before pushing while the hinge is more than 10 deg off ...
    plan = next_action([0.0, 0.05], 0.01, "revolute", fold=(part, angle))
    assert (plan.kind, plan.part) == ("fold", which)
    # ... and not for a rigid object, or a hinge within tolerance.
    assert next_action([0.0, 0.05], 0.01, "rigid", fold=(part, angle)).kind == "push"
    assert next_action([0.0, 0.05], 0.01, "revolute", fold=(part, 0.1)).kind == "push"


@pytest.mark.parametrize("angle", [np.radians(12.0), np.radians(-30.0)])
def test_fold_push_meets_the_far_end_and_follows_its_arc(angle):
    T = _pose(0.1, 0.0, 0.0)
    box = PartBox(T, np.array([0.12, 0.06, 0.04]), top_z=0.04)
    pivot = np.array([0.04, 0.03, 0.02])  # the box's (-x, +y) corner
    cfg = ActionConfig()
    action = plan_fold_push(box, pivot, angle, action_config=cfg)
    # Far end: zeta inside the +x edge; pushed across the lever, the way the turn goes.
    assert action.point[0] == pytest.approx(0.16 - cfg.zeta)
    lever = action.point[:2] - pivot[:2]
    expected = np.sign(angle) * np.array([-lever[1], lever[0]])
    assert float(action.direction[:2] @ expected) > 0
    assert abs(action.direction[0]) < 1e-12  # across the part's length
    r = np.linalg.norm(lever)
    assert action.distance == pytest.approx(min(abs(angle) * r, 2 * PushControlConfig().step))


def test_a_push_whose_far_finger_lands_on_a_part_is_refused_before_the_arm_moves():
    box = PartBox(_pose(0.0, 0.0, 0.0), np.array([0.13, 0.06, 0.04]), top_z=0.04)
    cfg, acfg = PushControlConfig(), ActionConfig()
    # Along the 13 cm length: the far finger comes down 14 cm beyond the pad, 1.5 cm before
    # the face: on the part's far end.
    along = PushAction(np.array([-0.065, 0.0, 0.03]), np.array([1.0, 0.0, 0.0]), 0.03, 0.13)
    result = try_push(object(), [], along, [], cfg, acfg, pushed=[box])  # type: ignore[arg-type]
    assert result.stopped_by == "approach_blocked" and not result.contact


def test_symmetric_goal_turns_are_chosen_to_keep_the_pair_together():
    goal, _ = _pair()
    flipped = goal[1] @ _pose(0.0, 0.0, 180.0, 0.0)  # a cuboid fits its goal either way
    fits = [
        GoalFit(goal[0], 1.0, 0.0, (goal[0],)),
        GoalFit(flipped, 1.0, 0.0, (flipped, goal[1])),
    ]
    start = _pose(0.1, 0.1, 5.0, 0.0) @ goal  # the pair as a whole elsewhere, hinge closed
    np.testing.assert_allclose(consistent_goals(fits, start), goal, atol=1e-12)
    np.testing.assert_allclose(consistent_goals(fits[:1], start[:1]), goal[:1])


def test_pair_box_encloses_both_parts():
    goal, _ = _pair(yaw=-40.0)
    boxes = [PartBox(T, np.array([0.12, 0.06, 0.04]), top_z=0.04) for T in goal]
    pair = _pair_box(boxes)
    assert pair.extents[0] == pytest.approx(0.24, abs=1e-9)
    assert pair.extents[1] == pytest.approx(0.06, abs=1e-9)
    np.testing.assert_allclose(pair.center[:2], (goal[0, :2, 3] + goal[1, :2, 3]) / 2)
    assert abs(pair.axis(0) @ goal[0, :3, 0]) == pytest.approx(1.0)


def _registered(goal, pivot, turn):
    out = goal.copy()
    out[1] = _turn(goal[1], pivot, turn)
    return out


def _fold_against_stop(stop, goal, pivot, opens, slip, folds):
    """Closed-form hinge whose stop is the true goal angle (part 1 turns from it only the way
    `opens`, +-1), the goal registered `slip` deg past the stop: each fold turns the hinge by
    fold_choice's angle, clipped at the stop. Returns the measured errors after each fold."""
    registered = _registered(goal, pivot, -opens * slip)
    now = goal.copy()  # closed, at the stop
    seen = []
    for _ in range(folds):
        part, angle = fold_choice(now, registered, pivot, stop.closed)
        if abs(angle) <= np.radians(10.0):
            break
        before = relative_yaw_error(now, registered)
        opened = np.degrees(relative_yaw_error(now, goal))  # how far open, by the truth
        turn = np.degrees(angle) if part == 1 else -np.degrees(angle)  # of part 1 rel. part 0
        turn = max(turn, -opened) if opens > 0 else min(turn, -opened)
        hinge = (now[0] @ np.linalg.solve(goal[0], np.r_[pivot, 1.0]))[:3]
        now[1] = _turn(now[1], hinge, turn)
        stop.update(before, relative_yaw_error(now, registered), contact=True)
        seen.append(np.degrees(relative_yaw_error(now, registered)))
    return seen


@pytest.mark.parametrize(("opens", "slip"), [(1, 25.0), (-1, 20.0)])
def test_folds_against_the_stop_take_the_stop_as_the_goal_angle(opens, slip):
    goal, pivot = _pair()
    stop = HingeStop()
    seen = _fold_against_stop(stop, goal, pivot, opens, slip, folds=10)
    # Two folds that could not turn the hinge, then no more: the error measured at the stop
    # (the registration's slip) is taken as the closed hinge's.
    np.testing.assert_allclose(seen, [opens * slip] * 2)
    assert np.degrees(stop.closed) == pytest.approx(opens * slip)
    registered = _registered(goal, pivot, -opens * slip)
    part, angle = fold_choice(goal, registered, pivot, stop.closed)
    assert angle == pytest.approx(0.0, abs=1e-9)
    assert next_action([0.0, 0.05], 0.01, "revolute", fold=(part, angle)).kind == "push"
    # Without the check, the same folds go on against the stop for the whole budget.
    assert len(_fold_against_stop(HingeStop(patience=99), goal, pivot, opens, slip, 10)) == 10


def test_a_hinge_open_from_its_stop_folds_back_to_the_goal_angle():
    goal, pivot = _pair()
    stop = HingeStop()
    assert _fold_against_stop(stop, goal, pivot, 1, 0.0, folds=10) == []  # at the goal
    # Opened 30 deg, registered right: the first fold closes it, the check stays out of it.
    now = goal.copy()
    now[1] = _turn(goal[1], pivot, 30.0)
    part, angle = fold_choice(now, goal, pivot, stop.closed)
    after = now.copy()
    after[part] = _turn(now[part], pivot, np.degrees(angle))
    stop.update(relative_yaw_error(now, goal), relative_yaw_error(after, goal), contact=True)
    assert stop.closed == 0.0
    assert relative_yaw_error(after, goal) == pytest.approx(0.0, abs=1e-9)


def test_folds_that_close_the_hinge_or_ran_without_contact_keep_the_goal_angle():
    stop = HingeStop()
    for before, after in ((0.5, 0.2), (0.2, 0.03), (0.4, 0.1)):  # each removes most of it
        stop.update(before, after, contact=True)
    assert stop.closed == 0.0
    for _ in range(3):
        stop.update(0.4, 0.4, contact=False)  # the pad met nothing: no evidence of a stop
    assert stop.closed == 0.0
    # Stuck folds the two ways are not one stop; nor is a hinge left far open.
    stop.update(0.4, 0.38, contact=True)
    stop.update(-0.4, -0.38, contact=True)
    assert stop.closed == 0.0
    stop.update(1.0, 0.95, contact=True)
    stop.update(0.95, 0.9, contact=True)
    assert stop.closed == 0.0  # 52 deg: more than a registration slip
    with pytest.raises(ValueError, match="patience"):
        HingeStop(patience=0)
    with pytest.raises(ValueError, match="kept"):
        HingeStop(kept=1.5)
