"""The push controller's geometry and PID against closed forms (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from artreg.control.planner import distances_to_goal, next_action, pull_distance
from artreg.control.push import (
    BearingPID,
    PushControlConfig,
    bearing,
    choose_direction,
    plan_goal_push,
    step_length,
)
from artreg.interaction.actions import ActionConfig, PartBox


def _box(yaw_deg=0.0, centre=(0.0, 0.0, 0.02), extents=(0.12, 0.06, 0.04)):
    a = np.radians(yaw_deg)
    T = np.eye(4)
    T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    T[:3, 3] = centre
    return PartBox(T, np.array(extents), top_z=centre[2] + extents[2] / 2)


@pytest.mark.parametrize("angle", [-170.0, -90.0, -30.0, 0.0, 45.0, 90.0, 179.0])
def test_bearing_is_the_signed_angle_from_d_to_the_goal(angle):
    rng = np.random.default_rng(0)
    d_angle = rng.uniform(-np.pi, np.pi)
    d = np.array([np.cos(d_angle), np.sin(d_angle), 0.3])  # the vertical part is ignored
    O = np.array([0.1, -0.2, 0.05])
    g = d_angle + np.radians(angle)
    T = O + 0.17 * np.array([np.cos(g), np.sin(g), 0.0])
    assert bearing(2.0 * d, O, T) == pytest.approx(np.radians(angle), abs=1e-12)


def test_bearing_has_no_singularity_where_the_slope_form_does():
    # The paper's slope form divides by O_x - P_x; a vertical O-P line is just +-pi/2 here.
    assert bearing([1.0, 0.0], [0.0, 0.0], [0.0, 1.0]) == pytest.approx(np.pi / 2)
    assert bearing([0.0, 1.0], [0.0, 0.0], [0.0, 1.0]) == 0.0
    with pytest.raises(ValueError, match="direction"):
        bearing([0.0, 0.0, 1.0], [0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="target"):
        bearing([1.0, 0.0], [0.0, 0.0], [np.nan, 0.0])


@pytest.mark.parametrize("yaw", [0.0, 30.0, -100.0])
def test_choose_direction_takes_the_axis_most_towards_the_goal(yaw):
    box = _box(yaw)
    rng = np.random.default_rng(1)
    for _ in range(20):
        target = np.r_[rng.uniform(-0.3, 0.3, 2), 0.02]
        options = choose_direction(box, target)
        dots = [s * box.axis(a)[:2] @ (target[:2] - box.center[:2]) for a, s in options]
        assert dots == sorted(dots, reverse=True)
        assert sorted(options) == [(0, -1.0), (0, 1.0), (1, -1.0), (1, 1.0)]
        # The best axis is within 45 deg of the goal direction.
        a, s = options[0]
        assert abs(bearing(s * box.axis(a), box.center, target)) <= np.pi / 4 + 1e-12


def test_pid_is_kp_e_plus_kd_delta_e_per_step_and_clipped():
    pid = BearingPID()
    c = pid.config
    assert (c.kp, c.ki, c.kd, c.max_shift) == (0.05, 0.0, 0.03, 0.03)
    assert pid(0.2) == pytest.approx(0.05 * 0.2)  # no derivative on the first step
    assert pid(0.1) == pytest.approx(0.05 * 0.1 + 0.03 * (0.1 - 0.2))
    assert pid(3.0) == 0.03 and pid(-3.0) == -0.03  # +-3 cm
    pid.reset()
    assert pid(-0.4) == pytest.approx(-0.02)
    with_i = BearingPID(PushControlConfig(ki=0.01))
    with_i(0.1)
    assert with_i(0.1) == pytest.approx(0.05 * 0.1 + 0.01 * 0.2)


def test_pid_forgets_its_history_when_the_push_direction_turns():
    pid = BearingPID()
    pid(0.3, [1.0, 0.0])
    assert pid(0.1, [np.cos(0.3), np.sin(0.3)]) == pytest.approx(0.005 + 0.03 * -0.2)
    assert pid(0.1, [0.0, 1.0]) == pytest.approx(0.005)  # 90 deg turn: derivative reset


def test_step_is_min_of_3cm_and_the_distance():
    assert step_length(0.10) == 0.03
    assert step_length(0.012) == 0.012
    with pytest.raises(ValueError, match="distance"):
        step_length(-1.0)
    with pytest.raises(TypeError, match="distance"):
        step_length("far")  # type: ignore[arg-type]


@pytest.mark.parametrize("yaw", [0.0, 37.0])
@pytest.mark.parametrize("axis,sign", [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)])
def test_push_enters_the_face_and_shifts_against_the_bearing(yaw, axis, sign):
    box = _box(yaw)
    d_true = sign * box.axis(axis)
    n = np.cross([0.0, 0.0, 1.0], d_true)
    depth = box.extents[axis] / 2
    # A goal 10 cm ahead and 3 cm to the left of d: theta > 0, so the point moves right.
    target = box.center + 0.10 * d_true + 0.03 * n
    theta_true = np.arctan2(0.03, 0.10)
    pid = BearingPID()
    action, theta, shift = plan_goal_push(box, target, pid, axis, sign)
    assert theta == pytest.approx(theta_true)
    assert shift == pytest.approx(-0.05 * theta_true)
    np.testing.assert_allclose(action.direction, d_true, atol=1e-12)
    rel = action.point - box.center
    assert rel @ d_true == pytest.approx(-depth)  # on the face d enters
    # plan_push keeps the point zeta (2 cm) inside the face's edge: 1 cm on a 6 cm face.
    reach = box.extents[1 - axis] / 2 - ActionConfig().zeta
    assert rel @ n == pytest.approx(np.clip(shift, -reach, reach))
    assert action.distance == pytest.approx(0.03)
    assert action.point[2] == pytest.approx(
        ActionConfig().pad_reach + ActionConfig().table_clearance
    )


def test_the_last_push_stops_at_the_goal():
    box = _box()
    action, _, _ = plan_goal_push(
        box, box.center + np.array([0.0, 0.015, 0.0]), BearingPID(), 1, 1.0
    )
    assert action.distance == pytest.approx(0.015)


@pytest.mark.parametrize(
    "ahead,aside,expected",
    [(0.02, 0.025, 0.02), (0.004, 0.03, 0.01), (0.05, 0.01, 0.03)],
)
def test_a_push_stops_at_the_goals_foot_on_its_line(ahead, aside, expected):
    # A goal `ahead` along d and `aside` of it: the step is min(3 cm, distance, ahead), but
    # at least MIN_PUSH (1 cm); a turning push at the edge is a whole step.
    box = _box(20.0)
    d = box.axis(1)
    target = box.center + ahead * d + aside * np.cross([0.0, 0.0, 1.0], d)
    action, _, _ = plan_goal_push(box, target, BearingPID(), 1, 1.0)
    assert action.distance == pytest.approx(expected)
    turning, _, _ = plan_goal_push(box, target, BearingPID(), 1, 1.0, turn=True)
    assert turning.distance == pytest.approx(min(0.03, np.hypot(ahead, aside)))


def test_planner_pushes_the_part_farthest_from_its_goal():
    assert next_action([0.05, 0.08], 0.02).part == 1
    assert next_action([0.05, 0.01], 0.02).part == 0
    assert next_action([0.01, 0.019], 0.02).kind == "done"
    assert next_action([0.05, 0.08], 0.02, blocked=[1]).part == 0
    plan = next_action([0.05, 0.01], 0.02, joint="prismatic")
    assert (plan.kind, plan.part, plan.hold) == ("hold-pull", 0, 1)
    with pytest.raises(ValueError, match="joint"):
        next_action([0.1], 0.02, joint="ball")


def test_distances_and_pull_distance_are_the_closed_forms():
    P = np.tile(np.eye(4), (2, 1, 1))
    G = P.copy()
    G[0, :3, 3] = [0.03, 0.04, 0.5]  # height does not count (paper Eq. 14 is in X-Y)
    np.testing.assert_allclose(distances_to_goal(P, G), [0.05, 0.0])
    assert pull_distance([0, 0, 0], [0.05, 0.02, 0], [2.0, 0, 0]) == pytest.approx(0.05)
    with pytest.raises(ValueError, match="axis"):
        pull_distance([0, 0, 0], [1, 0, 0], [0, 0, 0])


@pytest.mark.parametrize("yaw", [0.0, 63.0])
def test_a_drag_grasps_the_centre_across_the_short_axis_and_heads_for_the_goal(yaw):
    from artreg.control.drag import plan_drag

    box = _box(yaw)  # 12 x 6 cm: the fingers close along Vy
    config = ActionConfig()
    goal = box.center + np.array([0.03, -0.04, 0.0])  # 5 cm away
    point, closing, direction, distance = plan_drag(box, goal, config, max_distance=0.06)
    np.testing.assert_allclose(point[:2], box.center[:2], atol=1e-12)
    assert point[2] == pytest.approx(max(box.top - config.push_depth, 0.029))
    assert abs(closing @ box.axis(1)) == pytest.approx(1.0)
    np.testing.assert_allclose(direction, [0.6, -0.8, 0.0], atol=1e-12)
    assert distance == pytest.approx(0.05)
    far = box.center + np.array([0.0, 0.2, 0.0])
    assert plan_drag(box, far, config, max_distance=0.06)[3] == pytest.approx(0.06)


def test_the_fallback_runs_once_when_no_push_towards_the_goal_can_be_run():
    from artreg.control.push import execute_goal_push
    from artreg.interaction.execution import ActionResult

    class Unreachable:
        """An arm whose IK reaches no push start: try_push refuses before moving."""

        def reachable(self, world_T_ee):
            return False

        def __getattr__(self, name):
            raise AssertionError(f"the arm moved ({name})")

    class Pad:
        def pose(self):
            return np.eye(4)

    calls = []

    def fallback():
        calls.append(1)
        return ActionResult("drag", True, True, 0.05, None)

    box = _box(0.0)
    result, action, _ = execute_goal_push(
        Unreachable(),
        [Pad()],
        box,
        box.center + np.array([0.1, 0.02, 0.0]),
        BearingPID(),
        fallback=fallback,
    )
    assert calls == [1] and action is None and result.kind == "drag"
