"""The explanations of a view at rest (:mod:`artreg.interaction.views`), on constructed scenes.

The truth is the constructed motion of box-shaped models: a pair moved as one, turned on a
hinge, slid, a part that stayed or drifted, a stack whose lid turned on its pin or that
tipped over. Each explanation is a pure function of the models, the poses and the points.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from artreg import se3
from artreg.interaction import views
from artreg.interaction.observer import part_box
from artreg.interaction.views import PartModels, ViewConfig
from artreg.observe import ObserverConfig

CFG = ViewConfig()
TURNS = ObserverConfig().rest_turns
GATE = 0.02  # the trackers' default gate
MIN_POINTS = ObserverConfig().min_points


def _box_surface(ex, ey, ez, step=0.004):
    """Points on a box's top and four sides (a one-view model completed to the table), centred."""
    xs = np.linspace(-ex / 2, ex / 2, round(ex / step) + 1)
    ys = np.linspace(-ey / 2, ey / 2, round(ey / step) + 1)
    zs = np.linspace(-ez / 2, ez / 2, round(ez / step) + 1)
    top = np.array([(x, y, ez / 2) for x in xs for y in ys])
    sides = [(x, s * ey / 2, z) for x in xs for z in zs for s in (-1, 1)]
    sides += [(s * ex / 2, y, z) for y in ys for z in zs for s in (-1, 1)]
    return np.concatenate([top, np.array(sides)])


def _yaw(angle, about=(0.0, 0.0, 0.0)):
    """World motion: a turn by `angle` about the vertical through `about`."""
    T = se3.exp(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, angle])
    T[:3, 3] = np.asarray(about) - T[:3, :3] @ np.asarray(about)
    return T


def _shift(x, y):
    T = np.eye(4)
    T[:2, 3] = x, y
    return T


def _pair(rng):
    """Constructed models of a pair, no world: a 12 x 6 x 4 cm bar and a square 6 x 6 x 4 cm
    block beside it (whose turns by 90 degrees fit exactly as well); their start poses, the
    relative pose at the start, and a noisy scene of them at given poses."""
    models = [_box_surface(0.12, 0.06, 0.04), _box_surface(0.06, 0.06, 0.04)]
    start = [_shift(-0.06, 0.0), _shift(0.031, 0.0)]
    for T in start:
        T[2, 3] = 0.02
    m = PartModels(models, start, GATE, MIN_POINTS)
    refs = [se3.inverse(start[0]) @ start[1]]

    def scene(poses):
        return [
            p @ T[:3, :3].T + T[:3, 3] + rng.normal(scale=5e-4, size=p.shape)
            for p, T in zip(models, poses, strict=True)
        ]

    return m, start, refs, scene


def _turn_deg(A, B):
    return float(np.degrees(np.linalg.norm(se3.minus(A, B)[3:])))


def test_a_symmetric_parts_wrong_turn_is_replaced_by_the_rigid_explanation():
    m, start, refs, scene = _pair(np.random.default_rng(0))
    D = _shift(0.05, 0.02) @ _yaw(np.radians(20.0), (0.02, 0.01, 0.0))  # the pair moved as one
    truth = [D @ T for T in start]
    # The block's track fits a turn by 90 degrees of it as well as the truth: a false hinge.
    tracked = [truth[0], truth[1] @ _yaw(np.pi / 2)]
    chosen, fits = views.simplest(m, CFG, tracked, [], refs, scene(truth), slide=False)
    assert fits["chosen"] == "rigid"
    assert _turn_deg(se3.inverse(chosen[0]) @ chosen[1], refs[0]) < 1e-6
    assert np.linalg.norm(chosen[1][:3, 3] - truth[1][:3, 3]) < 1e-6


def test_a_real_hinge_turn_is_kept():
    m, start, refs, scene = _pair(np.random.default_rng(1))
    truth = [start[0], _yaw(np.radians(30.0), (0.0, 0.03, 0.0)) @ start[1]]  # hinged at a corner
    chosen, fits = views.simplest(m, CFG, truth, [], refs, scene(truth), slide=True)
    assert chosen[1] is truth[1] and chosen[0] is truth[0] and fits["chosen"] == "tracked"


def test_a_slide_keeps_the_relative_orientation_and_refits_the_translation():
    m, start, refs, scene = _pair(np.random.default_rng(2))
    truth = [start[0], _shift(0.05, 0.0) @ start[1]]  # pulled 5 cm along the bar's axis
    tracked = [truth[0], _shift(0.003, -0.002) @ truth[1] @ _yaw(np.pi / 2)]
    chosen, fits = views.simplest(m, CFG, tracked, [], refs, scene(truth), slide=True)
    assert fits["chosen"] == "slide"
    assert _turn_deg(se3.inverse(chosen[0]) @ chosen[1], refs[0]) < 1e-6
    assert np.linalg.norm(chosen[1][:3, 3] - truth[1][:3, 3]) < 1e-3


def _roll(angle, about):
    """World motion: a turn by `angle` about the horizontal x line through `about`."""
    T = se3.exp(np.r_[0.0, 0.0, 0.0, angle, 0.0, 0.0])
    T[:3, 3] = np.asarray(about) - T[:3, :3] @ np.asarray(about)
    return T


def test_a_part_tracked_rolled_over_is_stood_up_and_a_small_tilt_is_kept():
    m, start, _, scene = _pair(np.random.default_rng(3))
    truth = [start[0], _yaw(np.radians(30.0), (0.0, 0.03, 0.0)) @ start[1]]
    centre0 = start[0][:3, 3]
    rolled = [_roll(np.radians(40.0), centre0) @ truth[0], truth[1]]
    chosen = views.upright(m, CFG, rolled, start, scene(truth), TURNS)
    assert chosen[1] is rolled[1]  # upright already: untouched
    assert _turn_deg(chosen[0], truth[0]) < 2.0
    assert np.linalg.norm(chosen[0][:3, 3] - truth[0][:3, 3]) < 2e-3
    tilted = [_roll(np.radians(CFG.max_tilt / 2), centre0) @ truth[0], truth[1]]
    assert views.upright(m, CFG, tilted, start, scene(truth), TURNS) is tilted


def test_a_part_that_stayed_goes_back_to_its_old_pose_and_one_that_moved_does_not():
    m, start, _, scene = _pair(np.random.default_rng(4))
    truth = [start[0], _yaw(np.radians(30.0), (0.0, 0.03, 0.0)) @ start[1]]
    drifted = [_shift(0.004, 0.0) @ _yaw(np.radians(6.0), start[0][:3, 3]) @ truth[0], truth[1]]
    chosen = views.stayed(m, CFG, drifted, start, scene(truth))
    assert chosen[0] is start[0] and chosen[1] is truth[1]
    moved = [_shift(0.02, 0.0) @ start[0], truth[1]]
    chosen = views.stayed(m, CFG, moved, start, scene(moved))
    assert chosen[0] is moved[0]


def test_a_box_seen_from_the_side_is_rebuilt_upright_around_its_points():
    rng = np.random.default_rng(5)
    # A 10 x 6 x 5 cm block's -y side face and a 1 cm strip of its top: principal axes tilt.
    u = rng.uniform(-0.05, 0.05, 400)
    side = np.column_stack([u, np.full(400, -0.03), rng.uniform(0.0, 0.05, 400)])
    top = np.column_stack([u[:100], rng.uniform(-0.03, -0.02, 100), np.full(100, 0.05)])
    pts = np.concatenate([side, top]) @ _yaw(0.7)[:3, :3].T
    c = pts.mean(axis=0)
    _, _, Vt = np.linalg.svd(pts - c)
    axes = Vt.T * np.sign(np.linalg.det(Vt))
    local = (pts - c) @ axes
    lo, hi = local.min(axis=0), local.max(axis=0)
    part = SimpleNamespace(
        points=pts, axes=axes, obb_center=c + axes @ ((lo + hi) / 2), obb_extents=hi - lo
    )
    assert abs(axes[2, 2]) < np.cos(np.radians(30.0))  # the segment's own box is tilted
    box = part_box(part)
    assert np.allclose(box.axis(2), [0.0, 0.0, 1.0])
    assert box.top == pytest.approx(0.05) and box.corners()[:, 2].min() == pytest.approx(0.0)
    inside = (pts - box.center) @ box.world_T_box[:3, :3]
    assert np.all(np.abs(inside) <= box.extents / 2 + 1e-9)
    # Its long side runs along the block's length.
    assert abs(box.axis(0) @ _yaw(0.7)[:3, 0]) > 0.99


def _stack(models, heights):
    """Constructed models of a stack, no world: `models` centred over the origin at
    `heights` (base first), at rest at their start poses; the relative pose at the start."""
    start = [_shift(0.0, 0.0), _shift(0.0, 0.0)]
    start[0][2, 3], start[1][2, 3] = heights
    return PartModels(models, start, GATE, MIN_POINTS), start, [se3.inverse(start[0]) @ start[1]]


def test_a_hidden_base_stays_when_its_lid_turns_on_the_pin():
    """A square 6 x 6 x 4 cm base, seen only by a strip of one side face, under a 12 x 6 x 4
    cm bar on a pin at the base's centre. The bar turned 90 degrees, the base stayed (truth);
    the base is tracked turned with the bar, which its strip fits exactly as well (a square's
    quarter turn about its centre). "The pair kept its relative pose" fits too, but it
    carries the base off the pose its points still fit: the hinge turn must be kept."""
    rng = np.random.default_rng(5)
    models = [_box_surface(0.06, 0.06, 0.04), _box_surface(0.12, 0.06, 0.04)]
    m, start, refs = _stack(models, (0.02, 0.06))
    quarter = _yaw(np.pi / 2)
    truth = [start[0], quarter @ start[1]]
    strip = models[0][np.isclose(models[0][:, 1], -0.03) & (models[0][:, 2] < 0.015)]
    segs = [
        strip + start[0][:3, 3] + rng.normal(scale=5e-4, size=strip.shape),
        models[1] @ truth[1][:3, :3].T
        + truth[1][:3, 3]
        + rng.normal(scale=5e-4, size=models[1].shape),
    ]
    assert len(segs[0]) >= MIN_POINTS
    tracked = [quarter @ start[0], truth[1]]
    chosen, _ = views.simplest(m, CFG, tracked, start, refs, segs, slide=False)
    assert _turn_deg(chosen[0], start[0]) < 1e-6 and np.allclose(chosen[0], start[0])
    assert chosen[1] is truth[1]
    # Without the preference the carried base would be chosen: both fit equally.
    assert abs(m.part_fit(0, start[0], segs[0]) - m.part_fit(0, tracked[0], segs[0])) < 1e-4


def test_a_tipped_over_stack_keeps_its_tilt_and_its_lid_is_stood_up_on_its_base():
    """A 12 x 6 x 4 cm base under a 10 x 4 x 3 cm lid on a pin at its centre. The lid turned
    30 degrees on the pin, then the pair tipped 25 degrees about the base's -y bottom edge
    (truth, as revolute-top seed 4 did in the simulator). The base is tracked right; the
    lid is tracked rolled 20 degrees further. The base's tilt fits far better than any
    upright pose: it is kept, and the lid is stood up on the tipped base, not the table."""
    rng = np.random.default_rng(6)
    models = [_box_surface(0.12, 0.06, 0.04), _box_surface(0.10, 0.04, 0.03)]
    m, start, _ = _stack(models, (0.02, 0.055))
    tip = _roll(np.radians(25.0), (0.0, -0.03, 0.0))
    truth = [tip @ start[0], tip @ _yaw(np.radians(30.0)) @ start[1]]
    segs = [
        m @ T[:3, :3].T + T[:3, 3] + rng.normal(scale=5e-4, size=m.shape)
        for m, T in zip(models, truth, strict=True)
    ]
    tracked = [truth[0], _roll(np.radians(20.0), truth[1][:3, 3]) @ truth[1]]
    assert np.degrees(np.arccos(tracked[1][2, 2])) > 40.0  # 45 degrees off the table's vertical
    chosen = views.upright(m, CFG, tracked, start, segs, TURNS)
    assert chosen[0] is tracked[0]
    assert _turn_deg(chosen[1], truth[1]) < 2.0
    assert np.linalg.norm(chosen[1][:3, 3] - truth[1][:3, 3]) < 2e-3
    # Standing both on the table (the rule before) leaves the base's and the lid's poses
    # 25 degrees off: the table's vertical is not theirs.
    level = views.upright(m, ViewConfig(max_tip=0.0), tracked, start, segs, TURNS)
    assert _turn_deg(level[0], truth[0]) > 20.0 and _turn_deg(level[1], truth[1]) > 20.0
