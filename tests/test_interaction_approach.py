"""Pushes planned clear of the other part (a lid over its base), against brute-force sampling.

The truth: the fingers' footprints, sampled on a grid along the whole descent and push, never
fall inside another part's box (tested point by point in the box's own frame, independently
of the planner's separating-axis test), and the pad stays on the pushed part's face.
"""

from __future__ import annotations

import numpy as np
import pytest

from artreg.interaction.actions import ActionConfig, PartBox, plan_push
from artreg.interaction.approach import HandGeometry, free_travel, plan_clear_push

CFG = ActionConfig()
HAND = HandGeometry()


def _box(x, y, yaw, extents, z0=0.0):
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z0 + extents[2] / 2)
    return PartBox(T, extents)


def _finger_points(action, s):
    """Sample points of both fingers' footprints with the hand moved `s` past the start."""
    d = action.direction
    across = np.cross([0.0, 0.0, 1.0], d)
    start = action.point - CFG.pre_contact * d + s * d
    u = np.linspace(0.0, HAND.finger_thickness, 4)
    v = np.linspace(-HAND.finger_width / 2, HAND.finger_width / 2, 7)
    grid = u[:, None, None] * d + v[None, :, None] * across
    pad = (start - grid).reshape(-1, 3)  # behind the pad's face
    far = (start + (HAND.opening * d) + grid).reshape(-1, 3)
    return pad, far


def _inside(points, box, margin=0.0):
    local = (points - box.center) @ box.world_T_box[:3, :3]
    return np.all(np.abs(local[:, :2]) <= box.extents[:2] / 2 + margin, axis=1)


def _hits(action, pushed, others, upto):
    """Brute force: does a finger come over a box taller than the fingertips, moving 0..upto?"""
    bottom = action.point[2] - CFG.pad_reach
    for s in np.linspace(0.0, upto, 24):
        pad, far = _finger_points(action, s)
        for pts, boxes in ((pad, others), (far, [pushed, *others])):
            for b in boxes:
                if b.top > bottom + 1e-3 and np.any(_inside(pts, b)):
                    return True
    return False


def test_a_lone_part_gets_the_planned_push():
    box = _box(0.02, -0.01, 0.7, (0.14, 0.06, 0.05))
    far_away = _box(0.5, 0.5, 0.0, (0.06, 0.06, 0.05))
    planned = plan_push(box, 1.0, away_from=far_away.center, config=CFG)
    action, free = plan_clear_push(box, 1.0, [far_away], CFG)
    assert np.array_equal(action.point, planned.point)
    assert np.array_equal(action.direction, planned.direction)
    assert free == pytest.approx(CFG.pre_contact + CFG.push_distance)
    assert not _hits(action, box, [far_away], free)


@pytest.mark.parametrize("yaw", [0.0, 0.9, -2.4])
def test_a_base_under_an_overhanging_lid_is_pushed_where_the_hand_gets_down(yaw):
    # An 11 x 6 x 5 cm base under a 7 x 12 cm lid laid across it, a little off its middle:
    # the base shows 1 cm at its -x end and 3 cm at its +x end (in its own frame).
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    base = _box(0.0, 0.0, yaw, (0.11, 0.06, 0.05))
    lid_xy = R @ np.array([-0.01, 0.0])
    lid = _box(lid_xy[0], lid_xy[1], yaw, (0.07, 0.12, 0.045), z0=0.05)
    planned = plan_push(base, 1.0, away_from=lid.center, config=CFG)
    assert free_travel(planned, base, [lid], CFG) == 0.0
    assert _hits(planned, base, [lid], 0.0)  # the brute force agrees: blocked on the way down
    action, free = plan_clear_push(base, 1.0, [lid], CFG)
    assert free >= CFG.pre_contact + 0.02
    assert not _hits(action, base, [lid], free)
    # The pad is on one of the base's faces, below its top, entering the base.
    local = (action.point - base.center) @ base.world_T_box[:3, :3]
    on_face = np.isclose(np.abs(local[:2]), base.extents[:2] / 2, atol=1e-9)
    assert on_face.any() and action.point[2] < base.top
    d_local = action.direction @ base.world_T_box[:3, :3]
    k = int(np.argmax(on_face))
    assert d_local[k] * np.sign(local[k]) < -0.99


def test_a_lid_is_pushed_above_its_base():
    base = _box(0.0, 0.0, 0.3, (0.14, 0.08, 0.05))
    lid = _box(0.0, 0.0, 0.3, (0.10, 0.05, 0.045), z0=0.05)  # wholly over the base
    action, free = plan_clear_push(lid, 1.0, [base], CFG)
    assert free == pytest.approx(CFG.pre_contact + CFG.push_distance)
    # The fingertips stay above the base's top, the pad below the lid's.
    assert action.point[2] - CFG.pad_reach >= base.top + CFG.table_clearance - 1e-9
    assert action.point[2] < lid.top
    assert not _hits(action, lid, [base], free)


def test_nothing_clear_returns_the_planned_push_with_no_free_travel():
    base = _box(0.0, 0.0, 0.0, (0.06, 0.06, 0.05))
    lid = _box(0.0, 0.0, 0.0, (0.30, 0.30, 0.045), z0=0.05)  # a roof over everything
    planned = plan_push(base, -1.0, away_from=lid.center, config=CFG)
    action, free = plan_clear_push(base, -1.0, [lid], CFG)
    assert free == 0.0
    assert np.array_equal(action.point, planned.point)


def test_bad_input_is_named():
    box = _box(0.0, 0.0, 0.0, (0.1, 0.06, 0.05))
    with pytest.raises(TypeError, match="others"):
        plan_clear_push(box, 1.0, [np.eye(4)], CFG)
    with pytest.raises(ValueError, match="finger_width"):
        HandGeometry(finger_width=-0.01)
    with pytest.raises(TypeError, match="opening"):
        HandGeometry(opening="wide")


def test_side_by_side_parts_keep_the_planned_push_when_the_hand_gets_down():
    box = _box(0.0, 0.0, 0.0, (0.10, 0.06, 0.05))
    # A long part beyond the push, in the far finger's way 10 cm on.
    ahead = _box(0.25, 0.20, 0.0, (0.60, 0.06, 0.05))
    planned = plan_push(box, 1.0, away_from=ahead.center, config=CFG)
    free = free_travel(planned, box, [ahead], CFG)
    assert 0.0 < free < CFG.pre_contact + CFG.push_distance
    assert _hits(planned, box, [ahead], CFG.pre_contact + CFG.push_distance)
    action, got = plan_clear_push(box, 1.0, [ahead], CFG)
    assert np.array_equal(action.point, planned.point) and got == free
