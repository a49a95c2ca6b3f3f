"""Push and hold-pull geometry from part boxes, and the contact watch, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from artreg import se3
from artreg.interaction.actions import (
    ActionConfig,
    PartBox,
    plan_hold_pull,
    plan_push,
)
from artreg.interaction.execution import ContactWatch, pad_tool_pose
from artreg.robots import ArmState, TactileReading

CFG = ActionConfig()


def _box(x, y, yaw, extents=(0.16, 0.07, 0.05)):
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, extents[2] / 2)
    return PartBox(T, extents)


@pytest.mark.parametrize("yaw", [0.0, 0.6, -2.2, np.pi])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_push_is_along_vy_onto_the_face_near_the_far_edge(yaw, sign):
    box = _box(0.05, -0.02, yaw)
    other = box.center + 0.15 * box.axis(0)  # the other part lies along +Vx
    a = plan_push(box, sign, away_from=other)
    vx, vy = box.axis(0), box.axis(1)
    np.testing.assert_allclose(a.direction, sign * vy, atol=1e-12)
    local = a.point - box.center
    # On the face the push enters (half the width behind the centre along d)...
    assert local @ a.direction == pytest.approx(-0.035)
    # ...zeta inside the edge away from the other part...
    assert local @ vx == pytest.approx(-(0.08 - CFG.zeta))
    # ...at push_depth below the top, the fingertips above the table.
    assert a.point[2] == pytest.approx(0.05 - CFG.push_depth)
    assert a.distance == CFG.push_distance and a.depth == pytest.approx(0.07)


def test_push_height_keeps_the_fingertips_off_the_table():
    low = _box(0, 0, 0, (0.1, 0.05, 0.02))
    a = plan_push(low, 1.0)
    assert a.point[2] == pytest.approx(CFG.pad_reach + CFG.table_clearance)
    # Through the centre when no other part is given; offsets clip to zeta inside the edge.
    np.testing.assert_allclose(a.point[:2], [0.0, -0.025], atol=1e-12)
    b = plan_push(low, 1.0, offset=1.0)
    assert b.point[0] == pytest.approx(0.05 - CFG.zeta)


def test_a_square_part_is_pushed_across_the_line_to_the_other():
    cube = _box(0.0, 0.0, 0.0, (0.06, 0.06, 0.06))
    # Its principal axes are arbitrary: here Vx points at the other part's side.
    other = np.array([0.0, 0.12, 0.03])
    a = plan_push(cube, 1.0, away_from=other)
    assert abs(a.direction @ np.array([0.0, 1.0, 0.0])) < 1e-12  # across the line (x)
    assert a.point[1] < 0  # the edge away from the other part


@pytest.mark.parametrize("yaw", [0.0, 1.3, -2.9])
def test_hold_pull_sits_on_opposite_edges_and_pulls_away(yaw):
    b1 = _box(0.0, 0.0, yaw)
    u = b1.axis(0)
    b2 = PartBox(b1.world_T_box @ se3.exp([0.17, 0, 0, 0, 0, 0]), (0.14, 0.06, 0.05))
    a = plan_hold_pull(b1, b2)
    # Hold on part 1's top, zeta inside its edge away from part 2, pressing down.
    np.testing.assert_allclose(a.hold_point[:2], (b1.center - (0.08 - CFG.zeta) * u)[:2])
    assert a.hold_point[2] == pytest.approx(0.05)
    np.testing.assert_allclose(a.hold_direction, [0, 0, -1.0], atol=1e-12)
    assert a.hold_force == 8.0
    # Grasp part 2 zeta inside its far edge, closing across it; pull 5 cm away from part 1.
    np.testing.assert_allclose(a.grasp_point[:2], (b2.center + (0.07 - CFG.zeta) * u)[:2])
    assert abs(a.grasp_closing @ u) < 1e-12
    np.testing.assert_allclose(a.pull_direction, u, atol=1e-12)
    assert a.pull_distance == 0.05


@pytest.mark.parametrize("yaw", [0.0, 1.3, -2.9])
def test_a_pull_round_a_point_is_across_the_line_to_it_and_the_rest_is_unchanged(yaw):
    b1 = _box(0.0, 0.0, yaw)
    b2 = PartBox(b1.world_T_box @ se3.exp([0.04, 0.01, 0.05, 0, 0, 0.5]), (0.10, 0.06, 0.04))
    plain = plan_hold_pull(b1, b2)
    about = b1.center + np.array([0.01, -0.02, 0.3])  # its height is ignored
    a = plan_hold_pull(b1, b2, turn_about=about)
    r = (a.grasp_point - about)[:2]
    d = a.pull_direction
    assert np.linalg.norm(d) == pytest.approx(1.0) and d[2] == 0.0
    assert abs(d[:2] @ r) < 1e-12 and r[0] * d[1] - r[1] * d[0] > 0  # counter-clockwise
    for name in ("hold_point", "hold_direction", "grasp_point", "grasp_closing"):
        np.testing.assert_array_equal(getattr(a, name), getattr(plain, name))
    assert a.pull_distance == plain.pull_distance
    # The holding hand keeps its fingers across the pull away from part 1.
    assert plain.hold_closing is None
    np.testing.assert_allclose(a.hold_closing, np.cross(plain.pull_direction, [0, 0, -1.0]))
    # A grasp right over the point keeps the pull away from part 1.
    over = plan_hold_pull(b1, b2, turn_about=plain.grasp_point + np.array([0.0, 0.0, 0.1]))
    np.testing.assert_array_equal(over.pull_direction, plain.pull_direction)
    with pytest.raises(ValueError, match="turn_about"):
        plan_hold_pull(b1, b2, turn_about=[0.0, np.nan, 0.0])


def test_a_box_moves_with_its_part():
    box = _box(0.1, 0.0, 0.3)
    box = PartBox(box.world_T_box, box.extents, top_z=0.05)
    D = se3.exp([0.02, -0.01, 0.005, 0, 0, 0.4])
    moved = box.moved(D)
    np.testing.assert_allclose(moved.world_T_box, D @ box.world_T_box)
    assert moved.top == pytest.approx(0.05 + moved.center[2] - box.center[2])
    np.testing.assert_allclose(box.corners().mean(axis=0), box.center)


class _Sensor:
    def __init__(self, arm, offset, normal, touching=False, force=2.0):
        self.arm, self.offset, self.normal = arm, np.asarray(offset), np.asarray(normal)
        self.touching, self.force = touching, force

    def read(self):
        T = self.arm.ee
        c = T[:3, :3] @ self.offset + T[:3, 3]
        pts = c + np.array([[0, 0, 0.01], [0, 0, -0.01]])
        n = np.tile(T[:3, :3] @ self.normal, (2, 1))
        f = np.tile([self.force if self.touching else 0.0, 0, 0], (2, 1))
        return TactileReading(0.0, pts, n, f, self.touching)


class _Arm:
    name = "fake"

    def __init__(self, ee):
        self.ee, self.extra = ee, np.zeros(6)

    def state(self):
        return ArmState(self.name, np.zeros(9), [], [], self.ee.copy())

    def wrench(self):
        return self.extra


def test_pad_tool_pose_puts_the_pad_on_the_point_facing_the_push():
    rng = np.random.default_rng(0)
    arm = _Arm(se3.exp(rng.normal(size=6)))
    pad = _Sensor(arm, [0.0, -0.07, 0.0], [0.0, 1.0, 0.0])
    point, d = np.array([0.1, -0.2, 0.04]), np.array([0.6, 0.8, 0.0])
    arm.ee = pad_tool_pose(arm, pad, point, d)
    r = pad.read()
    np.testing.assert_allclose(r.positions.mean(axis=0), point, atol=1e-12)
    np.testing.assert_allclose(r.normals[0], d, atol=1e-12)
    np.testing.assert_allclose(arm.ee[:3, 2], [0, 0, -1.0], atol=1e-12)  # fingers down


def test_contact_watch_stops_on_loss_after_a_distance_and_on_unexpected_contact():
    arm = _Arm(np.eye(4))
    work, other = _Sensor(arm, [0, -0.07, 0], [0, 1, 0]), _Sensor(arm, [0, 0.07, 0], [0, -1, 0])
    watch = ContactWatch([work, other], 0, loss_distance=0.01, require_contact_within=0.03)
    assert not watch(arm)
    work.touching = True
    arm.ee = se3.exp([0, 0.005, 0, 0, 0, 0])
    assert not watch(arm) and watch.touched
    np.testing.assert_allclose(watch.contact_ee, [0, 0.005, 0])
    work.touching = False  # a bounce: lost for less than 1 cm is not lost
    arm.ee = se3.exp([0, 0.012, 0, 0, 0, 0])
    assert not watch(arm)
    arm.ee = se3.exp([0, 0.016, 0, 0, 0, 0])
    assert watch(arm) and watch.reason == "contact_lost"
    # Another pad touching, or a wrench beyond the working pad's own force, is unexpected.
    w2 = ContactWatch([work, other], 0)
    other.touching = True
    assert w2(arm) and w2.reason == "unexpected_contact"
    other.touching, work.touching = False, True
    w3 = ContactWatch([work, other], 0, unexpected_force=5.0)
    arm.extra = np.r_[0.0, 4.0 + 5.5, 0.0, 0, 0, 0]  # pad: 2 x 2 N; 5.5 N more elsewhere
    assert w3(arm) and w3.reason == "unexpected_contact"
    # No contact within the distance allowed: the push missed.
    w4 = ContactWatch([work, other], 0, require_contact_within=0.02)
    work.touching, arm.extra = False, np.zeros(6)
    arm.ee = np.eye(4)
    assert not w4(arm)
    arm.ee = se3.exp([0.03, 0, 0, 0, 0, 0])
    assert w4(arm) and w4.reason == "no_contact"


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="zeta"):
        ActionConfig(zeta=-0.01)
    with pytest.raises(TypeError, match="segments"):
        ActionConfig(segments=2.5)
    with pytest.raises(ValueError, match="extents"):
        PartBox(np.eye(4), (0.1, 0.1))
    with pytest.raises(ValueError, match="world_T_box"):
        PartBox(np.ones((4, 4)), (0.1, 0.1, 0.1))
    with pytest.raises(TypeError, match="box"):
        plan_push("box")
    with pytest.raises(ValueError, match="sign"):
        plan_push(_box(0, 0, 0), 0.5)
    with pytest.raises(ValueError, match="away_from"):
        plan_push(_box(0, 0, 0), 1.0, away_from=[1.0, 2.0])
    with pytest.raises(TypeError, match="pull_box"):
        plan_hold_pull(_box(0, 0, 0), None)
    with pytest.raises(TypeError, match="part"):
        PartBox.from_part(object())
    with pytest.raises(ValueError, match="sensors"):
        ContactWatch([])


def test_a_turned_box_is_the_same_box_with_vx_as_its_vy():
    box = _box(0.03, -0.02, 0.8, (0.16, 0.07, 0.05))
    t = box.turned()
    assert np.allclose(t.axis(1), box.axis(0)) and np.linalg.det(t.world_T_box[:3, :3]) > 0
    a, b = np.sort(box.corners(), axis=0), np.sort(t.corners(), axis=0)
    assert np.allclose(a, b)
    # Its push goes along the original Vx.
    assert abs(plan_push(t, 1.0, config=CFG).direction @ box.axis(0)) > 1 - 1e-9
