"""Stacked pairs: the lower part, hidden under its lid but for a strip, is a part of its own.

Scenes: the revolute-top pairs of the interaction trials (``artreg.trials.scenes``:
``random_pair(rng, "revolute-top")``, two colours, settled, seen by the wrist camera at half
resolution, 320 x 240, as ``run_trial`` sees them), seeds 200-219 (the segmentation's
leftover step was tuned on seeds 0-19 and checked on 100-129). The lower part shows 52-1813
pixels (18 of them >= 100). Truth is the renderer's mask.

Run alone: ``.venv/bin/python -m pytest tests/test_perception_stacked.py -q`` (~6 s of CPU).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("artreg.sim")

from artreg.perception import segment_frame
from artreg.sim import AZURE_KINECT, World
from artreg.trials.scenes import random_pair

SEEDS = range(200, 220)
#: A part counts when the camera sees this many of its pixels (as in test_perception_scenes).
MIN_VISIBLE_PIXELS = 100


def _stacked(seed: int) -> dict:
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
    spec, pose = random_pair(rng, "revolute-top")
    with World(seed=seed, intrinsics=AZURE_KINECT.scaled(0.5)) as world:
        obj = world.add_object(spec, pose)
        world.settle()
        frame, truth = world.camera.capture_with_truth()
        labels = segment_frame(frame, [a.state() for a in world.arms.values()]).labels
        body = obj.body_id
    valid = frame.depth > 0
    link = np.where(valid & (truth.object_ids == body), truth.link_ids, -2)
    links, seen = np.unique(link[link > -2], return_counts=True)
    found = int(labels.max()) + 1
    # Per segment, the link most of its pixels show (-2: table or arm).
    majority = [int(np.bincount(link[labels == k] + 2).argmax()) - 2 for k in range(found)]
    iou = {}
    for lk in links:
        gt = link == lk
        best = 0.0
        for k in range(found):
            seg = labels == k
            best = max(best, (gt & seg).sum() / (gt | seg).sum())
        iou[int(lk)] = best
    return {
        "seen": dict(zip(links.tolist(), seen.tolist(), strict=True)),
        "iou": iou,
        "majority": majority,
    }


@pytest.fixture(scope="module")
def stacked_results():
    return [_stacked(seed) for seed in SEEDS]


def test_both_parts_of_a_stacked_pair_are_found(stacked_results):
    """Each part the camera sees >= 100 pixels of (the lower one: 106-1813 here) is what most
    pixels of one segment show, and the lower parts' mean IoU is >= 0.7 (a 106-pixel strip
    scores 0.42 at this resolution, most of its pixels on its outline). Before the leftover
    step 2 of these 18 lower parts (and 4 of 17 on seeds 0-19) were dropped or merged into
    the lid."""
    lower = []
    for seed, r in zip(SEEDS, stacked_results, strict=True):
        for lk, n in r["seen"].items():
            if n >= MIN_VISIBLE_PIXELS:
                assert lk in r["majority"], (seed, r)
                if lk == -1:  # the base link is the lower part
                    lower.append(r["iou"][lk])
    assert len(lower) >= 15  # the lower part really is in view in most scenes
    assert np.mean(lower) >= 0.7, lower


def test_every_segment_is_a_part_of_its_own(stacked_results):
    """No segment is table, arm or a second piece of a part already found (a part under a
    lid can show on both sides of it); a lower part under 100 pixels may be found too."""
    for seed, r in zip(SEEDS, stacked_results, strict=True):
        assert all(m >= -1 for m in r["majority"]), (seed, r)
        assert len(set(r["majority"])) == len(r["majority"]), (seed, r)


def test_a_lower_part_seen_only_as_an_edge_on_strip_is_a_part_of_its_own():
    """The interaction trial's first frame of revolute-top seed 12 (the wrist camera at
    ``TRIAL_EYE``, 320 x 240): a blue cube under a green oval lid shows the camera only a
    1-3 pixel wide strip of its side face (62 pixels), whose neighbour pixels' depths step by
    1-2.5 cm. It is one segment whose pixels are the cube's, and the lid's segment is the
    lid's; before the leftover step linked pixels as image neighbours the frame was one
    segment. Truth: the renderer's link masks."""
    from artreg.sim import look_at
    from artreg.trials.scenes import TRIAL_EYE

    seed = 12
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
    spec, pose = random_pair(rng, "revolute-top")
    with World(seed=seed, intrinsics=AZURE_KINECT.scaled(0.5)) as world:
        assert world.point_camera(look_at(TRIAL_EYE, (0.0, 0.0, 0.0), up=(0.0, -1.0, 0.0)))
        obj = world.add_object(spec, pose)
        world.settle()
        frame, truth = world.camera.capture_with_truth()
        labels = segment_frame(frame, [a.state() for a in world.arms.values()]).labels
        body = obj.body_id
    on = (frame.depth > 0) & (truth.object_ids == body)
    base, lid = on & (truth.link_ids == -1), on & (truth.link_ids == 0)
    assert 40 <= base.sum() <= 100  # the scene still shows only a strip of the lower part
    assert labels.max() == 1  # two segments
    for mask in (base, lid):
        k = int(np.bincount(labels[mask] + 1).argmax()) - 1
        seg = labels == k
        assert k >= 0
        assert (seg & mask).sum() >= 0.9 * mask.sum()  # the segment holds the part ...
        assert (seg & mask).sum() >= 0.95 * seg.sum()  # ... and little else
