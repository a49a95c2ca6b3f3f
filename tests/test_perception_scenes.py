"""Issue 5's scene tests: segmentation of seeded random simulated scenes vs ground truth.

Ground truth is the renderer's mask: a part is an (object id, link id) pair, so each part of
an articulated pair counts. Parts are matched to segments by the Hungarian method on IoU
(over valid-depth pixels of the full 640 x 480 mask); an unmatched part scores IoU 0.

Scenes: 1-7 objects from ``artreg.sim.objects`` (every shape, random sizes, colours and yaw),
including touching articulated pairs of two colours, same-colour pairs with a visible step
(heights differing by >= 1.5 cm) and same-colour pairs of equal height with a 3-5 mm gap.
120 scenes, split over the three conditions (40 each: plain, challenging background, low
light); ``benches/bench_perception.py --accuracy`` runs 100 per condition and the
``artreg.sim.scenes`` generator.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

sim = pytest.importorskip("artreg.sim")

from artreg.perception import segment_frame  # noqa: E402
from artreg.sim import COLORS, SHAPES, ObjectSpec, PairSpec, World  # noqa: E402
from artreg.sim.objects import DEFAULT_SIZES  # noqa: E402

CONDITIONS = [("plain", "normal"), ("challenging", "normal"), ("plain", "low")]
# The workspace the default wrist view sees whole (table frame, metres).
X_RANGE, Y_RANGE = (-0.22, 0.22), (-0.16, 0.14)


def _yaw_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def _spec(rng, shape=None, colour=None, height=None) -> ObjectSpec:
    shape = shape or str(rng.choice(SHAPES))
    L, W, H = (np.array(DEFAULT_SIZES[shape]) * rng.uniform(0.6, 1.0, 3)).round(4)
    if shape == "cube":
        L = W = H
    if height is not None:
        H = height
    return ObjectSpec(shape, size=(L, W, H), color=colour or str(rng.choice(list(COLORS))))


def _pair(rng) -> PairSpec:
    """A touching articulated pair: two colours, one colour with a step, or one with a gap."""
    kind = rng.choice(["two-colour", "step", "gap"])
    joint = str(rng.choice(["rigid", "revolute", "prismatic"]))
    shapes = ("cuboid", "cube", "butter", "oval")
    a, b = (str(s) for s in rng.choice(shapes, 2))
    if kind == "two-colour":
        ca, cb = (str(c) for c in rng.choice(list(COLORS), 2, replace=False))
        return PairSpec(_spec(rng, a, ca), _spec(rng, b, cb), joint=joint)
    colour = str(rng.choice(list(COLORS)))
    if kind == "step":
        ha, hb = rng.permutation([0.03, 0.05])
        return PairSpec(_spec(rng, a, colour, ha), _spec(rng, b, colour, hb), joint=joint)
    h = float(rng.uniform(0.03, 0.05))
    gap = float(rng.uniform(0.003, 0.005))
    return PairSpec(_spec(rng, a, colour, h), _spec(rng, b, colour, h), joint=joint, gap=gap)


def _footprint(spec) -> tuple[float, float]:
    """(x offset of the footprint centre in the base frame, radius) of a spec."""
    if isinstance(spec, ObjectSpec):
        L, W, _ = spec.dims
        return 0.0, 0.5 * np.hypot(L, W)
    La, Wa, _ = spec.first.dims
    Lb, Wb, _ = spec.second.dims
    length = La + spec.gap + Lb
    return (spec.gap + Lb) / 2, 0.5 * np.hypot(length, max(Wa, Wb))


def random_scene(rng: np.random.Generator) -> list[tuple[object, np.ndarray]]:
    """1-7 non-overlapping objects (about a third of them pairs) with their base poses."""
    n = int(rng.integers(1, 8))
    placed: list[tuple[np.ndarray, float]] = []
    out = []
    for _ in range(n):
        spec = _pair(rng) if rng.random() < 0.35 else _spec(rng)
        off, radius = _footprint(spec)
        for _ in range(100):
            yaw = float(rng.uniform(-np.pi, np.pi))
            centre = np.array([rng.uniform(*X_RANGE), rng.uniform(*Y_RANGE)])
            if all(np.linalg.norm(centre - c) > radius + r + 0.01 for c, r in placed):
                break
        else:
            continue  # no room left: the scene keeps the objects placed so far
        base = centre - off * np.array([np.cos(yaw), np.sin(yaw)])
        first = spec if isinstance(spec, ObjectSpec) else spec.first
        placed.append((centre, radius))
        out.append((spec, _yaw_pose(base[0], base[1], first.dims[2] / 2, yaw)))
    return out


#: A part counts when the camera sees at least this many of its pixels (~1.7 cm^2 at 0.7 m,
#: under the smallest part segmentation reports): the lower part of a stacked pair can hide
#: under the upper one but for a sliver of a few dozen pixels.
MIN_VISIBLE_PIXELS = 100


def score(depth, truth, labels: np.ndarray) -> tuple[int, int, np.ndarray]:
    """(true part count, found part count, IoU per true part after Hungarian matching).

    `truth` is the frame's :class:`~artreg.sim.FrameTruth`. True parts are those with at least
    ``MIN_VISIBLE_PIXELS`` valid pixels.
    """
    valid = depth > 0
    ids, links = truth.object_ids, truth.link_ids
    truth = np.where(ids >= 0, ids * 1000 + links + 1, -1)
    ids, seen = np.unique(truth[valid & (truth >= 0)], return_counts=True)
    ids = ids[seen >= MIN_VISIBLE_PIXELS]
    found = int(labels.max()) + 1
    iou = np.zeros((len(ids), max(found, 1)))
    for a, g in enumerate(ids):
        gt = valid & (truth == g)
        inter = np.bincount(labels[gt & (labels >= 0)], minlength=found)
        sizes = np.bincount(labels[valid & (labels >= 0)], minlength=found)
        iou[a, :found] = inter / (gt.sum() + sizes - inter)
    rows, cols = linear_sum_assignment(-iou)
    per_part = np.zeros(len(ids))
    per_part[rows] = iou[rows, cols]
    return len(ids), found, per_part


def render_scene(background: str, lighting: str, seed: int):
    """Build a seeded random scene in a fresh World, let it settle and capture one frame
    and its truth.

    A fresh World per scene (~70 ms): pybullet reuses the ids of removed bodies, and the tiny
    renderer then still draws the removed bodies' shapes under the new ids, so removing and
    re-adding objects in one World corrupts the ground-truth masks.
    """
    rng = np.random.default_rng(seed)
    with World(seed=seed, background=background, lighting=lighting, arms=False) as world:
        for spec, pose in random_scene(rng):
            world.add_object(spec, pose)
        world.settle(0.3)
        return world.camera.capture_with_truth()


def run_condition(background: str, lighting: str, n_scenes: int, seed: int) -> dict:
    """Segment ``n_scenes`` seeded random scenes; return the count rate and mean part IoU."""
    counts_ok, ious, failures = [], [], []
    for k in range(n_scenes):
        frame, truth = render_scene(background, lighting, seed * 1000 + k)
        n_true, n_found, per_part = score(frame.depth, truth, segment_frame(frame).labels)
        counts_ok.append(n_true == n_found)
        ious.extend(per_part)
        if n_true != n_found:
            failures.append((k, n_true, n_found))
    return {
        "count_rate": float(np.mean(counts_ok)),
        "mean_iou": float(np.mean(ious)),
        "parts": len(ious),
        "failures": failures,
    }


@pytest.fixture(scope="module", params=CONDITIONS, ids=lambda c: f"{c[0]}-{c[1]}")
def condition_results(request):
    background, lighting = request.param
    return run_condition(
        background, lighting, n_scenes=40, seed=50 + CONDITIONS.index(request.param)
    )


def test_part_count_right_in_95_percent_of_scenes(condition_results):
    assert condition_results["count_rate"] >= 0.95, condition_results


def test_mean_part_iou_at_least_0_9(condition_results):
    assert condition_results["mean_iou"] >= 0.9, condition_results
