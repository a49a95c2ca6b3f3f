"""Tracking accuracy against the ground truth of seeded generated scenes, judged over many
seeds: partial one-view clouds with depth-like noise and outliers, the visuo-tactile
observability case, several objects with shuffled and merged segments, and lost/found."""

from __future__ import annotations

import numpy as np
import pytest

from artreg import MultiTracker, Tracker, TrackerConfig
from support import reference_ukf as ref
from support import scenes

SEEDS = range(6)


def _run(sc: scenes.Scene, clouds: list[np.ndarray], T0: np.ndarray, cfg: TrackerConfig):
    trk = Tracker(sc.model, T0, cfg)
    adi = []
    for k in range(1, len(clouds)):
        est = trk.update(clouds[k])
        assert not est.lost
        adi.append(scenes.adi(sc.model, sc.poses[k], est.world_T_part))
    return np.array(adi)


@pytest.fixture(scope="module")
def partial_runs() -> dict[str, list[np.ndarray]]:
    """ADI per frame of every (shape, seed) run with 3 and with 1 iteration, on identical frames:
    one view, 800 points, 1 mm noise along the ray, 10% outliers, 2 mm and ~0.015 rad of motion
    per frame, start 3 mm / 0.02 rad off."""
    out: dict[str, list[np.ndarray]] = {"3": [], "1": []}
    for shape in ["box", "cylinder", "l_shape"]:
        for seed in SEEDS:
            sc = scenes.make_scene(seed, shape, frames=30)
            clouds = [sc.view(k, n=800) for k in range(30)]
            rng = np.random.default_rng(1000 + seed)
            T0 = sc.poses[0] @ ref.exp(rng.normal(0, [0.003] * 3 + [0.02] * 3))
            for it in ("3", "1"):
                out[it].append(_run(sc, clouds, T0, TrackerConfig(iterations=int(it))))
    return out


def test_partial_noisy_clouds_reach_about_2mm_adi(partial_runs) -> None:
    runs = partial_runs["3"]
    mean = float(np.mean([r.mean() for r in runs]))
    final = np.array([r[-1] for r in runs])
    assert mean < 0.002, f"mean ADI {mean * 1e3:.2f} mm over {len(runs)} runs"
    assert np.median(final) < 0.0015, f"median final ADI {np.median(final) * 1e3:.2f} mm"
    assert final.max() < 0.005, f"worst final ADI {final.max() * 1e3:.2f} mm"


def test_three_iterations_beat_one(partial_runs) -> None:
    three = np.array([r.mean() for r in partial_runs["3"]])
    one = np.array([r.mean() for r in partial_runs["1"]])
    # Paired over the same frames: never worse on average at this slow motion (the surface
    # rows are nearly linear in the pose, so one linearisation is close)...
    assert three.mean() <= one.mean(), (three.mean(), one.mean())
    # ... and much better when the frame moves several gate-widths of the rows' robust weights
    # (5 mm and 0.04 rad a frame, 30 % outliers): re-linearising re-weights the rows at a
    # better iterate (BENCHMARKS.md, "Covariance consistency").
    runs = {3: [], 1: []}
    for shape in ["box", "cylinder", "l_shape"]:
        for seed in range(3):
            sc = scenes.make_scene(seed, shape, frames=15, step=0.005, turn=0.04)
            clouds = [sc.view(k, n=800, outliers=0.3) for k in range(15)]
            rng = np.random.default_rng(1000 + seed)
            T0 = sc.poses[0] @ ref.exp(rng.normal(0, [0.003] * 3 + [0.02] * 3))
            for it in runs:
                runs[it].append(_run(sc, clouds, T0, TrackerConfig(iterations=it)).mean())
    three, one = np.array(runs[3]), np.array(runs[1])
    assert three.mean() < 0.5 * one.mean(), (three.mean(), one.mean())
    assert (three < one).mean() >= 0.7, (three, one)


def _bar_scene(seed: int, frames: int) -> scenes.Scene:
    """A 20 x 6 x 4 cm bar on the table (z = 0), a camera straight above: only the top face is
    seen, head-on. The bar slides along x by 1.5 mm per frame (a push) with a little y and yaw."""
    rng = np.random.default_rng(seed)
    sampler = scenes.box((0.10, 0.03, 0.02))
    model, _ = sampler(rng, 6000)
    phase = rng.uniform(0, 2 * np.pi, 2)
    poses = [
        scenes.pose(
            [0.0, 0.0, 0.02 * np.sin(0.2 * k + phase[0])],
            [0.0015 * k, 0.002 * np.sin(0.25 * k + phase[1]), 0.02],
        )
        for k in range(frames)
    ]
    return scenes.Scene(sampler, poses, np.array([0.0, 0.0, 0.8]), model, rng)


def _contacts(sc: scenes.Scene, k: int, rng: np.random.Generator) -> np.ndarray:
    """The contacts of a 4 x 5 taxel pad (2 x 2.5 cm, the pusher) on the bar's -x end face, 1 mm
    noise."""
    y, z = np.meshgrid(np.linspace(-0.0125, 0.0125, 5), np.linspace(-0.01, 0.01, 4))
    p = np.c_[np.full(y.size, -0.10), y.ravel(), z.ravel()]
    return scenes.transform(sc.poses[k], p) + rng.normal(0, 0.001, p.shape)


@pytest.mark.parametrize("model_kind", ["given", "segment"])
def test_tactile_contacts_make_the_unseen_translation_observable(model_kind: str) -> None:
    """The end faces are hidden (an occluder keeps |x| <= 6 cm in view after the first frame), so
    the camera cannot see the bar slide along x; contacts on the -x end face can. The x error
    must drop at least 5x with them, with the given model and with a model built from the
    first-frame segment (completed by extrusion to the table)."""
    frames = 25
    window = (np.array([-0.06, -1.0, -1.0]), np.array([0.06, 1.0, 1.0]))
    ratios, tactile_err = [], []
    for seed in SEEDS:
        sc = _bar_scene(seed, frames)
        rng = np.random.default_rng(500 + seed)
        clouds = [sc.view(k, n=600, outliers=0.05, window=window) for k in range(frames)]
        touches = [_contacts(sc, k, rng) for k in range(frames)]
        errs = {}
        for use_touch in (False, True):
            if model_kind == "given":
                trk = Tracker(sc.model, sc.poses[0])
            else:
                segment = sc.view(0, n=1500, outliers=0.0)
                trk = Tracker.from_segment(segment, support_height=0.0)
            gt_T_part = ref.inv(sc.poses[0]) @ trk.world_T_part
            e = []
            for k in range(1, frames):
                est = trk.update(clouds[k], touches[k] if use_touch else None)
                truth = sc.poses[k] @ gt_T_part
                e.append(abs(est.world_T_part[0, 3] - truth[0, 3]))
            errs[use_touch] = float(np.mean(e))
        ratios.append(errs[False] / errs[True])
        tactile_err.append(errs[True])
    assert min(ratios) >= 5.0, f"x-error ratios camera-only / visuo-tactile: {ratios}"
    assert np.mean(tactile_err) < 0.003, f"visuo-tactile x error {np.mean(tactile_err)}"


def _multi_scene(seed: int, frames: int):
    """3-7 objects (boxes and cylinders) on a table in front of the camera; objects 0 and 1
    touch (side by side) and move together, the others move on their own."""
    rng = np.random.default_rng(seed)
    n = 3 + seed % 5
    half = (0.04, 0.03, 0.025)
    out = []
    for i in range(n):
        x = -0.3 + 0.13 * i if i > 1 else -0.3 + 2 * half[0] * i
        start = scenes.pose([0.0, 0.0, 0.0], [x, 0.1, 0.03])
        shape = "box" if i < 2 or i % 2 == 0 else "cylinder"
        sc = scenes.make_scene(
            100 * seed + i, shape, frames=frames, start=start, step=0.0015, turn=0.01
        )
        if shape == "box":
            sc.sampler = scenes.box(half)
            sc.model, _ = sc.sampler(rng, 1500)
        out.append(sc)
    out[1].poses = [P @ ref.inv(out[0].poses[0]) @ out[1].poses[0] for P in out[0].poses]
    return out


@pytest.mark.parametrize("seed", range(5))
def test_several_objects_with_shuffled_and_merged_segments(seed: int) -> None:
    frames = 20
    objs = _multi_scene(seed, frames)
    rng = np.random.default_rng(seed)
    trackers = [
        Tracker(
            o.model,
            o.poses[0] @ ref.exp(rng.normal(0, [0.002] * 3 + [0.01] * 3)),
            TrackerConfig(gate=0.015),
        )
        for o in objs
    ]
    mt = MultiTracker(trackers)
    finals = []
    for k in range(1, frames):
        views = [o.view(k, n=400, outliers=0.0) for o in objs]
        segments = [np.vstack([views[0], views[1]]), *views[2:]]
        clutter = np.c_[rng.uniform(-0.4, 0.6, 50), rng.uniform(0.5, 0.7, 50), np.zeros(50)]
        segments.append(clutter)
        order = rng.permutation(len(segments))
        out = mt.update([segments[i] for i in order])
        assert len(out.estimates) == len(objs)
        claimed = {tuple(p) for p in out.unclaimed}
        assert all(tuple(p) in claimed for p in clutter), "clutter was claimed"
        for i, est in enumerate(out.estimates):
            assert not est.lost, f"frame {k}: object {i} lost"
            err = scenes.adi(objs[i].model, objs[i].poses[k], est.world_T_part)
            assert err < 0.006, f"frame {k}: object {i} ADI {err * 1e3:.1f} mm"
            if k == frames - 1:
                finals.append(err)
    assert np.mean(finals) < 0.002 and max(finals) < 0.004, finals


def test_lost_then_reacquired_near_the_prediction() -> None:
    sc = scenes.make_scene(3, "box", frames=2, step=0.0, turn=0.0)
    trk = Tracker(sc.model, sc.poses[0], TrackerConfig(lost_after=3))
    for _ in range(3):
        assert not trk.update(sc.view(0, n=500)).lost
    far = sc.view(0, n=500) + np.array([1.0, 0.0, 0.0])
    lost = [trk.update(far).lost for _ in range(6)]
    assert lost == [False, False, True, True, True, True]
    P_lost = trk.covariance
    assert P_lost[0, 0] > 3 * TrackerConfig().process_covariance()[0, 0]
    moved = sc.poses[0] @ ref.exp(np.array([0.006, -0.004, 0.0, 0.0, 0.0, 0.04]))
    back = scenes.Scene(sc.sampler, [moved], sc.camera, sc.model, sc.rng)
    ests = [trk.update(back.view(0, n=500)) for _ in range(4)]
    assert not any(e.lost for e in ests)
    assert scenes.adi(sc.model, moved, ests[-1].world_T_part) < 0.0015
