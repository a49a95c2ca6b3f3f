"""The pair observer's depth-image rules on closed-form depth images: "uncovered, not moved",
"not carried off", points under the other part at the start, and a lid's model without walls.

A camera 1 m above the table looks straight down on a box base (top 5 cm up) and a flat lid
(10 cm up) over part of it; every depth image is the nearest of those planes per pixel. The
base's model is what the first frame saw of it. When the lid moves over the seen stretch and
uncovers another, the base's new points lie centimetres from its model: a base that stayed
goes back to its old pose; a base that moved (its old place now open to the camera) keeps its
tracked pose.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from artreg import Tracker, TrackerConfig, se3
from artreg.interaction import views
from artreg.interaction.observer import part_tracker
from artreg.interaction.views import FirstView, PartModels, ViewConfig, covered
from artreg.robots import CameraIntrinsics

CFG = ViewConfig()
MIN_POINTS = 20
GATE = TrackerConfig().gate
MIN_INLIERS = TrackerConfig().min_inlier_fraction

K = CameraIntrinsics(width=320, height=240, fx=250.0, fy=250.0, cx=160.0, cy=120.0)
EYE = 1.0
#: Camera looking down: camera x = world x, camera y = -world y, camera z = -world z.
WORLD_T_CAMERA = np.array(
    [[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, EYE], [0, 0, 0, 1.0]], dtype=np.float64
)
BASE = (-0.10, 0.10, -0.05, 0.05, 0.05)  # x0, x1, y0, y1, top height


def _frame(boxes):
    """Depth image of horizontal rectangles (x0, x1, y0, y1, height) over the table (z 0)."""
    v, u = np.mgrid[0 : K.height, 0 : K.width].astype(np.float64)
    x, y = (u - K.cx) / K.fy, -(v - K.cy) / K.fy  # per unit depth, world frame
    top = np.zeros(u.shape)
    for x0, x1, y0, y1, h in boxes:
        d = EYE - h
        inside = (x * d >= x0) & (x * d <= x1) & (y * d >= y0) & (y * d <= y1)
        top = np.where(inside, np.maximum(top, h), top)
    return SimpleNamespace(depth=EYE - top, intrinsics=K, world_T_camera=WORLD_T_CAMERA)


def _top(x0, x1, step=0.004):
    """Points on the base's top face between x0 and x1."""
    xs, ys = np.meshgrid(np.arange(x0, x1 + 1e-9, step), np.arange(-0.05, 0.05 + 1e-9, step))
    return np.c_[xs.ravel(), ys.ravel(), np.full(xs.size, BASE[4])]


def _base(first_lid, now_boxes, moved_by):
    """The base's model, seen in the first frame where `first_lid` left it open; its pose at
    the last view at rest; its pose tracked `moved_by` (m, along x) off that now; the first
    and the current frame."""
    seen = _top(first_lid[1] + 0.004, BASE[1])  # the base's top beyond the lid's edge
    tracker = Tracker.from_segment(seen, support_height=0.0)
    rest = [tracker.world_T_part]
    m = PartModels([tracker.model_points], rest, GATE, MIN_POINTS)
    tracked = se3.exp(np.r_[moved_by, 0.0, 0.0, 0.0, 0.0, 0.0]) @ tracker.world_T_part
    return m, rest, [tracked], _frame([BASE, first_lid]), _frame(now_boxes)


def test_covered_counts_points_behind_the_surface_seen():
    frame = _frame([BASE])
    above = _top(-0.05, 0.05) + np.array([0.0, 0.0, 0.02])  # in front of the top face
    below = _top(-0.05, 0.05) - np.array([0.0, 0.0, 0.03])  # inside the box, behind its top face
    assert covered(frame, above, 0.01) == 0.0
    assert covered(frame, below, 0.01) == 1.0
    assert covered(frame, below, 0.04) == 0.0  # within the margin
    assert covered(frame, below + np.array([5.0, 0.0, 0.0]), 0.01) == 0.0  # outside the image


def test_a_base_uncovered_elsewhere_stays_where_it_was():
    # The lid covered x < 3 cm first; now it covers x > -3 cm: the strip the model has is
    # hidden, and the base shows x < -3 cm, 6 cm or more from any model point.
    lid_first = (-0.12, 0.03, -0.07, 0.07, 0.10)
    lid_now = (-0.03, 0.12, -0.07, 0.07, 0.10)
    m, rest, tracked, first, now = _base(lid_first, [BASE, lid_now], moved_by=-0.10)
    pts = _top(BASE[0], lid_now[0] - 0.004)
    assert views.uncovered(m, CFG, tracked, rest, [pts], now, first, MIN_INLIERS) == [0]


def test_a_base_that_moved_keeps_its_track():
    # The base really slid 10 cm to -x: its old place (x 3-10 cm) is open table now.
    lid_first = (-0.12, 0.03, -0.07, 0.07, 0.10)
    x0, x1, y0, y1, h = BASE
    moved = (x0 - 0.10, x1 - 0.10, y0, y1, h)
    m, rest, tracked, first, now = _base(lid_first, [moved], moved_by=-0.10)
    pts = _top(BASE[0], -0.03) - np.array([0.10, 0.0, 0.0])
    assert views.uncovered(m, CFG, tracked, rest, [pts], now, first, MIN_INLIERS) == []


def _pair():
    """Base (a top strip) and lid (a flat square) models, both at rest at their start."""
    base = Tracker.from_segment(_top(0.0, BASE[1]), support_height=0.0)
    xs, ys = np.meshgrid(np.arange(-0.04, 0.04, 0.004), np.arange(-0.04, 0.04, 0.004))
    lid_pts = np.c_[xs.ravel(), ys.ravel(), np.full(xs.size, 0.10)]
    lid = Tracker.from_segment(lid_pts, support_height=BASE[4])
    rest = [t.world_T_part for t in (base, lid)]
    m = PartModels([t.model_points for t in (base, lid)], rest, GATE, MIN_POINTS)
    return m, rest, lid_pts


def test_a_part_seen_nowhere_is_not_carried_off_by_the_other():
    m, rest, lid_pts = _pair()
    turn = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, np.radians(30.0)])  # about the world z
    base0, lid0 = rest
    poses = [base0, turn @ lid0]  # the lid turned; the base (unseen) predicted where it was
    carried = [turn @ base0, poses[1]]  # "they kept their relative pose"
    lid_now = (lid_pts - lid0[:3, 3]) @ turn[:3, :3].T + lid0[:3, 3]
    unseen = [np.zeros((0, 3)), lid_now]
    assert views.carried_off(m, CFG, carried, poses, rest, unseen)
    # Seen where the hypothesis carries it, the base is not carried off ...
    base_pts = (m.models[0] @ base0[:3, :3].T + base0[:3, 3]) @ turn[:3, :3].T
    assert not views.carried_off(m, CFG, carried, poses, rest, [base_pts, lid_now])
    # ... and carried less than carried_turn, unseen, it is not either.
    tiny = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, np.radians(0.5 * CFG.carried_turn)])
    assert not views.carried_off(m, CFG, [tiny @ base0, poses[1]], poses, rest, unseen)


def _lid_top(x0, x1, y0, y1, h, step=0.004):
    xs, ys = np.meshgrid(np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step))
    return np.c_[xs.ravel(), ys.ravel(), np.full(xs.size, h)]


def test_points_under_the_other_part_at_the_start_are_left_out_of_the_update():
    # The lid covered x < 3 cm of the base's top in the first frame; the base's points now
    # span its whole top. Those under the lid's first place are surface the model never saw.
    lid_first = (-0.12, 0.03, -0.07, 0.07, 0.10)
    lid_seen = _lid_top(*lid_first)
    first = FirstView(_frame([BASE, lid_first]), [np.zeros((0, 3)), lid_seen])
    pts = _top(BASE[0], BASE[1])
    kept = first.seen_first(0, pts, CFG, MIN_POINTS)
    # Within a pixel (4 mm here) of the lid's edge either way; beyond, exactly by the edge.
    far = np.abs(pts[:, 0] - lid_first[1]) > 0.005
    expected = pts[far & (pts[:, 0] > lid_first[1])]
    edge = pts[~far]
    assert len(edge) < 0.1 * len(pts)
    got = {tuple(p) for p in kept}
    assert {tuple(p) for p in expected} <= got
    assert got <= {tuple(p) for p in np.r_[expected, edge]}
    # Fewer than MIN_POINTS left: every point is kept (a part is not starved of its update).
    few = np.r_[pts[pts[:, 0] < 0.0], pts[pts[:, 0] > 0.09][: MIN_POINTS - 1]]
    np.testing.assert_array_equal(first.seen_first(0, few, CFG, MIN_POINTS), few)


def test_points_hidden_but_not_under_the_other_part_are_kept():
    # The same first frame, but the other part's first points lie 20 cm away: whatever hid
    # the base's points from the camera, it was not the other part lying over them.
    lid_first = (-0.12, 0.03, -0.07, 0.07, 0.10)
    elsewhere = _lid_top(-0.40, -0.30, -0.07, 0.07, 0.10)
    first = FirstView(_frame([BASE, lid_first]), [np.zeros((0, 3)), elsewhere])
    pts = _top(BASE[0], BASE[1])
    assert covered(first.frame, pts, 0.01) > 0.5  # most of them were hidden
    np.testing.assert_array_equal(first.seen_first(0, pts, CFG, MIN_POINTS), pts)


def test_a_lid_model_has_no_walls_through_the_base_under_it():
    # The lid's top (10 cm up) is seen over the base's (5 cm up) and beyond its end (x <
    # -10 cm). Extruded down to the table, the lid's outline gives walls through the base
    # (under the base's top seen from the lid's edge on, x > 3 cm) that are not there, and
    # walls over the open table beyond the base's end that may be.
    lid_first = (-0.12, 0.03, -0.07, 0.07, 0.10)
    base_seen = _top(lid_first[1], BASE[1])  # the camera looks straight down
    lid_seen = _lid_top(*lid_first)
    first = FirstView(_frame([BASE, lid_first]), [base_seen, lid_seen])

    def world(t):
        T = t.world_T_part
        return t.model_points @ T[:3, :3].T + T[:3, 3]

    full = world(Tracker.from_segment(lid_seen, support_height=0.0))
    pruned = world(part_tracker(first, 1, 0.0, CFG, MIN_POINTS))
    low = BASE[4] - CFG.hidden_depth  # below the base's top by more than the margin

    def through_base(m):  # the wall at the lid's edge over the base, below its top
        edge = lid_seen[:, 0].max()
        return (m[:, 0] > edge - 0.001) & (np.abs(m[:, 1]) < 0.05) & (m[:, 2] < low)

    def over_table(m):  # the wall at the lid's far end, over the open table
        return m[:, 0] < lid_first[0] + 0.001

    assert through_base(full).sum() > 20 and not through_base(pruned).any()
    assert over_table(pruned).sum() == over_table(full).sum() > 20
    # Nothing else goes: the top face seen stays whole.
    top = lambda m: m[:, 2] > lid_first[4] - 1e-6  # noqa: E731
    assert top(pruned).sum() == top(full).sum()
