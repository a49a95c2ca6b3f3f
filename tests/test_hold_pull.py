"""Hold-pulls (issue 8, slides): where the hold goes on the part, a hold over a heavy end, and
the control loop's retries, against closed-form geometry and the simulator's ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from artreg.control import loop
from artreg.control.push import PushControlConfig
from artreg.interaction.actions import HOLD_WIDTH, ActionConfig, PartBox, plan_hold_pull
from artreg.interaction.execution import ActionResult
from support.robot import stub_robot

CFG = ActionConfig()
L, W, H = 0.12, 0.06, 0.04


def _frame(x: float, y: float, yaw: float, z: float = H / 2) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def _pair(yaw: float) -> tuple[PartBox, PartBox]:
    """Part 1 at (0.02, -0.01), part 2 13 cm further along part 1's Vx."""
    T1 = _frame(0.02, -0.01, yaw)
    T2 = T1 @ _frame(0.13, 0.0, 0.0, 0.0)
    return PartBox(T1, (L, W, H), H), PartBox(T2, (L, W, H), H)


def _top_grid(box: PartBox, inside) -> np.ndarray:
    """A 2 mm grid of top-face points where ``inside(x, y)`` (part frame), plus side points."""
    x, y = np.meshgrid(
        np.arange(-L / 2, L / 2 + 1e-9, 0.002), np.arange(-W / 2, W / 2 + 1e-9, 0.002)
    )
    x, y = x.ravel(), y.ravel()
    keep = inside(x, y)
    local = np.column_stack([x[keep], y[keep], np.full(keep.sum(), H / 2)])
    side = local[::7] - [0.0, 0.0, H / 2]  # half-way down: not the top, to be ignored
    pts = np.vstack([local, side])
    return pts @ box.world_T_box[:3, :3].T + box.center


def _triangle_half_span(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sim's triangle (base along y = -W/2, apex (0, W/2)): y range at x = u."""
    hi = -W / 2 + W * (1.0 - np.abs(u) / (L / 2))
    return np.full_like(u, -W / 2), hi


def _local(box: PartBox, p: np.ndarray) -> np.ndarray:
    return (p - box.center) @ box.world_T_box[:3, :3]


@pytest.mark.parametrize("yaw", [0.0, 0.9, -2.4])
def test_a_tapering_part_is_held_where_its_top_is_wide_enough(yaw):
    b1, b2 = _pair(yaw)
    pts = _top_grid(b1, lambda x, y: (y >= -W / 2) & (y <= _triangle_half_span(x)[1]))
    plain = _local(b1, plan_hold_pull(b1, b2).hold_point)
    # The box's line zeta inside the far (-x) end has no material on it: the hand would
    # come down beside the part.
    assert plain[1] > _triangle_half_span(np.array([plain[0]]))[1][0]
    held = _local(b1, plan_hold_pull(b1, b2, hold_points=pts).hold_point)
    u = np.array([held[0]])
    bottom, top = (v[0] for v in _triangle_half_span(u))
    assert held[0] < 0  # still on the end away from part 2 ...
    assert held[0] <= -(L / 2) * (1 - (HOLD_WIDTH + 0.01) / W)  # ... and near it
    # On the part, with room for the closed fingertips either side (truth: the profile).
    assert bottom + 0.01 <= held[1] <= top - 0.01
    assert held[1] == pytest.approx((bottom + top) / 2, abs=0.004)
    assert held[2] == pytest.approx(H / 2)  # on the top face


@pytest.mark.parametrize("yaw", [0.0, 1.3])
def test_a_rectangular_part_is_held_on_its_box_line_whatever_else_is_seen(yaw):
    b1, b2 = _pair(yaw)
    everywhere = lambda x, y: np.ones_like(x, dtype=bool)  # noqa: E731
    pts = _top_grid(b1, everywhere)
    plain = plan_hold_pull(b1, b2).hold_point
    with_points = plan_hold_pull(b1, b2, hold_points=pts).hold_point
    np.testing.assert_allclose(with_points, plain, atol=1e-3)
    # Part 2's points lie outside part 1's footprint: they change nothing.
    both = np.vstack([pts, _top_grid(b2, everywhere)])
    np.testing.assert_array_equal(plan_hold_pull(b1, b2, hold_points=both).hold_point, with_points)
    # Points of part 2 only: nothing on part 1 to go by, the box's line stands.
    np.testing.assert_array_equal(
        plan_hold_pull(b1, b2, hold_points=_top_grid(b2, everywhere)).hold_point, plain
    )


def test_bad_hold_points_are_named():
    b1, b2 = _pair(0.0)
    for bad in (np.zeros((4, 2)), np.zeros(3), np.full((2, 3), np.nan)):
        with pytest.raises(ValueError, match="hold_points"):
            plan_hold_pull(b1, b2, hold_points=bad)


class _Still:
    """An observer whose parts stay where they are unless the test moves them."""

    def __init__(self, poses: list[np.ndarray]) -> None:
        self.poses = poses

    def track(self, motions=()):
        return [T.copy() for T in self.poses]


def _run_slide(observer, boxes, goal, tolerance, **kwargs):
    """The control loop on a slide pair, four actions at most, with no robot to move."""
    config = PushControlConfig(tolerance=tolerance)
    return loop.run_to_goal(
        observer, boxes, goal, stub_robot(), joint="prismatic", config=config, max_steps=4, **kwargs
    )


def test_a_blocked_hold_pull_is_retried_nearer_the_edges_and_a_failed_hold_further_inside(
    monkeypatch,
):
    # Part 1 at the goal; part 2 5 cm short of it along the slide (+x).
    b1, b2 = _pair(0.0)
    observer = _Still([b1.world_T_box.copy(), b2.world_T_box.copy()])
    goal = np.array([b1.world_T_box, _frame(0.02 + 0.18, -0.01, 0.0)])
    outcomes = iter(["approach_blocked", "hold_failed", None])
    actions = []

    def execute(holder, arm, sensors, action, config):
        actions.append(action)
        stopped = next(outcomes)
        if stopped is not None:
            return ActionResult("hold-pull", False, False, 0.0, stopped)
        observer.poses[1][:3, 3] += action.pull_distance * action.pull_direction
        return ActionResult("hold-pull", True, True, action.pull_distance, None, 8.0)

    monkeypatch.setattr(loop, "execute_hold_pull", execute)
    res = _run_slide(observer, [b1, b2], goal, 0.02)
    assert res.reached and [s.stopped_by for s in res.steps] == ["hold_failed", None]
    # Closed form: the hold zeta' inside part 1's far (-x) edge, the grasp zeta' inside part
    # 2's far (+x) edge, with zeta' = zeta, then zeta / 2 (the arms met), then 2 zeta (the
    # hold failed once).
    for action, zeta in zip(actions, (CFG.zeta, CFG.zeta / 2, 2 * CFG.zeta), strict=True):
        assert action.hold_point[0] == pytest.approx(0.02 - (L / 2 - zeta))
        assert action.grasp_point[0] == pytest.approx(0.15 + (L / 2 - zeta))
    assert actions[-1].pull_distance == pytest.approx(0.05)


@pytest.mark.parametrize("drag_fallback", [True, False])
def test_a_slide_part_whose_hold_pulls_are_both_blocked_is_dragged_instead(
    monkeypatch, drag_fallback
):
    # Part 2 5 cm short of its goal along the slide: a pull would do, but the arms cannot
    # make it (both hold-pulls approach-blocked). With the drag fallback the loop grasps the
    # part and drags it to the goal (the drag moves it, as the simulator's would); without
    # it, the part is out of reach and the loop stops saying so.
    b1, b2 = _pair(0.0)
    observer = _Still([b1.world_T_box.copy(), b2.world_T_box.copy()])
    goal = np.array([b1.world_T_box, _frame(0.02 + 0.18, -0.01, 0.0)])
    pulls, drags = [], []

    def hold_pull(holder, arm, sensors, action, config):
        pulls.append(action)
        return ActionResult("hold-pull", False, False, 0.0, "approach_blocked")

    def drag(arm, sensors, box, target, config=None, max_distance=0.06, across=None, turn=0.0):
        drags.append(np.asarray(target, dtype=np.float64))
        moved = np.asarray(target, dtype=np.float64) - box.center
        moved[2] = 0.0
        observer.poses[1][:3, 3] += moved
        return ActionResult("drag", True, True, float(np.linalg.norm(moved)), None), moved

    monkeypatch.setattr(loop, "execute_hold_pull", hold_pull)
    monkeypatch.setattr(loop, "execute_drag", drag)
    res = _run_slide(observer, [b1, b2], goal, 0.01, drag_fallback=drag_fallback)
    assert len(pulls) == 2  # the planned hold-pull and its retry nearer the edges
    if drag_fallback:
        assert res.reached and [(s.kind, s.part) for s in res.steps] == [("drag", 1)]
        np.testing.assert_allclose(drags[0][:2], goal[1][:2, 3], atol=1e-9)
    else:
        assert not res.reached and not drags and res.stop_reason == "approach blocked"


@pytest.mark.slow
def test_a_hold_over_the_heavy_end_presses_on_until_the_force_is_reached():
    # The 500 g weight of part 1 sits under the hold (com slot 0, x = -L/3 = the hold's
    # line): the contact is so stiff that Arm.hold's 0.25 mm steps swing the force between
    # 0 and ~30 N and never settle. The hold-pull presses on and still opens the slide.
    pytest.importorskip("pybullet")
    from artreg.interaction.execution import execute_hold_pull
    from artreg.sim import ObjectSpec, PairSpec, World

    spec = PairSpec(
        ObjectSpec("cuboid", size=(L, W, H), color="red", com_slot=0),
        ObjectSpec("cuboid", size=(L, W, H), color="blue"),
        joint="prismatic",
    )
    with World(seed=0) as world:
        obj = world.add_object(spec, _frame(-0.08, 0.0, 0.0))
        world.settle(0.2)
        before = obj.link_poses()
        boxes = [PartBox(before[k], (L, W, H), H) for k in (-1, 0)]
        action = plan_hold_pull(*boxes, CFG)
        assert action.hold_point[0] == pytest.approx(-0.08 - L / 3, abs=1e-6)  # over the weight
        holder, puller = world.arms["camera"], world.arms["tactile"]
        # The precondition the test is about: Arm.hold alone fails here.
        home = holder.state().world_T_ee.copy()
        over = np.eye(4)
        over[:3, :3] = np.column_stack([(-1.0, 0, 0), (0, 1.0, 0), (0, 0, -1.0)])
        over[:3, 3] = action.hold_point + np.array([0.0, 0.0, 0.015])
        assert holder.teleport(over)
        holder.close_until_contact(20.0)
        assert not holder.hold(CFG.hold_force)
        assert holder.teleport(home)
        world.settle(0.2)
        start = obj.link_poses()
        result = execute_hold_pull(holder, puller, world.tactile, action, CFG)
        after = obj.link_poses()
    assert result.stopped_by is None and result.completed
    assert CFG.hold_force <= result.hold_force <= 3 * CFG.hold_force
    # Truth: the slide opened by the pull along it; the held part stayed.
    slid = after[0][:3, 3] - start[0][:3, 3]
    assert slid @ action.pull_direction == pytest.approx(CFG.pull_distance, abs=0.006)
    assert np.linalg.norm((after[-1] - start[-1])[:3, 3]) < 0.005


@pytest.mark.parametrize("turn", [0.0, 0.5, -0.6])
def test_a_square_part_is_pulled_along_the_slide_not_a_face_normal(turn):
    # A cube's principal axes lie anywhere in its top: it is grasped across two faces and
    # pulled along the pair's slide - a long part 1's major axis, or (part 1 square too) the
    # line between the centres. Part 2's centre sits 3 mm off part 1's axis (a box error).
    T1 = _frame(0.02, -0.01, 0.3)
    T2 = T1 @ _frame(0.10, 0.003, turn, 0.0)
    cube = PartBox(T2, (0.06, 0.058, 0.06), 0.06)
    long1 = PartBox(T1, (L, W, H), H)
    a = plan_hold_pull(long1, cube)
    np.testing.assert_allclose(a.pull_direction, long1.axis(0), atol=1e-12)
    # The fingers close across a pair of the cube's faces.
    faces = np.abs([a.grasp_closing @ cube.axis(0), a.grasp_closing @ cube.axis(1)])
    assert max(faces) == pytest.approx(1.0, abs=1e-9)
    square1 = PartBox(T1, (0.06, 0.06, 0.06), 0.06)
    line = cube.center - square1.center
    np.testing.assert_allclose(
        plan_hold_pull(square1, cube).pull_direction, line / np.linalg.norm(line), atol=1e-12
    )
    # An elongated part 2 is still pulled along its own major axis.
    long2 = PartBox(T2, (L, W, H), H)
    np.testing.assert_allclose(
        plan_hold_pull(long1, long2).pull_direction, long2.axis(0), atol=1e-12
    )
