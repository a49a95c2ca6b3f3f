"""Perception against the simulator's ground truth: its own scenes, the arm in view, axes.

Scenes: ``artreg.sim.scenes.random_scene`` (1-7 parts, touching articulated pairs, stacked
pairs, same-colour pairs with a step or a gap, both arms loaded), 12 seeded scenes per
condition; ``benches/bench_perception.py --accuracy`` runs 100 per condition.

Arm: ``artreg.sim.scenes.random_scene(arm_touching=True)`` rests the tactile arm's pad on an
object's side and aims the wrist camera at it past the hand (the arm fills ~50k pixels).
Both arms' posed collision meshes are given to perception; the figures are of the whole
pipeline, against the renderer's mask.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("artreg.sim")

import pybullet

from artreg.perception import fit_plane, robot_points_mask, segment, segment_frame
from artreg.sim import ObjectSpec, World
from artreg.sim.scenes import random_scene

ARM_SEEDS = range(6)
SCENE_CONDITIONS = [("plain", "normal"), ("challenging", "normal"), ("plain", "low")]
SCENES_PER_CONDITION = 12


def sim_scene_result(seed: int, background: str, lighting: str, dump=None):
    """(true part count, found count, IoU per true part) of one ``random_scene``, or None
    when the scene fails to load. Truth is the scene's parts in the renderer's mask. With
    ``dump`` (a directory), a miscounted scene's RGB, depth, truth and labels are written
    there as ``<seed>-<lighting>.npz``."""
    from test_perception_scenes import score

    try:
        scene = random_scene(seed, background=background, lighting=lighting)
    except pybullet.error:
        return None
    try:
        frame, seen = scene.world.camera.capture_with_truth()
        states = [a.state() for a in scene.world.arms.values()]
        parts = [b * 1000 + link + 1 for b, link in scene.parts]
    finally:
        scene.close()
    # The scene's parts only (not the arms).
    keep = np.isin(seen.object_ids * 1000 + seen.link_ids + 1, parts)
    truth = type(seen)(
        seen.timestamp, np.where(keep, seen.object_ids, -1), np.where(keep, seen.link_ids, -1)
    )
    labels = segment_frame(frame, states).labels
    result = score(frame.depth, truth, labels)
    if dump is not None and result[0] != result[1]:
        dump.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            dump / f"{seed}-{lighting}.npz",
            rgb=frame.rgb,
            depth=frame.depth,
            object_ids=truth.object_ids,
            link_ids=truth.link_ids,
            labels=labels,
        )
    return result


@pytest.fixture(scope="module")
def sim_scene_results():
    """Per condition, the results of its seeded scenes (scenes that fail to load left out)."""
    out = {}
    for i, condition in enumerate(SCENE_CONDITIONS):
        runs = [
            sim_scene_result(60000 + 1000 * i + k, *condition) for k in range(SCENES_PER_CONDITION)
        ]
        out[condition] = [r for r in runs if r is not None]
    return out


def test_sim_scenes_part_count_right_in_94_percent_and_in_each_condition(sim_scene_results):
    """A regression guard on 36 scenes, below what they measure (36 of 36 right; 32 before
    the leftover step, whose misses were lower parts of stacked pairs that the upper part
    hides but for a strip): at most two misses pooled, at most one per condition, low light
    included. The issue's 95 % per condition is measured over 100 fresh scenes each by
    ``benches/bench_perception.py --accuracy`` (BENCHMARKS.md)."""
    right = {c: [n_t == n_f for n_t, n_f, _ in runs] for c, runs in sim_scene_results.items()}
    pooled = [ok for oks in right.values() for ok in oks]
    assert len(pooled) >= len(SCENE_CONDITIONS) * (SCENES_PER_CONDITION - 1)
    assert np.mean(pooled) >= 0.94, right
    for condition, oks in right.items():
        assert len(oks) - sum(oks) <= 1, (condition, oks)


@pytest.mark.parametrize("condition", SCENE_CONDITIONS, ids=lambda c: f"{c[0]}-{c[1]}")
def test_sim_scenes_mean_part_iou_at_least_0_9(sim_scene_results, condition):
    ious = np.concatenate([pp for _, _, pp in sim_scene_results[condition]])
    assert ious.mean() >= 0.9, ious.mean()


def _arm_scene(seed: int) -> dict:
    scene = random_scene(seed, arm_touching=True)
    try:
        world = scene.world
        frame, seen = world.camera.capture_with_truth()
        states = [arm.state() for arm in world.arms.values()]
        arm_ids = list(world.arm_body_ids.values())
        touched = scene.touched.body_id
    finally:
        scene.close()
    cloud = frame.to_point_cloud()
    truth = seen.object_ids[cloud.pixels[:, 0], cloud.pixels[:, 1]]
    on_arm, on_object = np.isin(truth, arm_ids), truth == touched
    viewpoint = frame.world_T_camera[:3, 3]
    # The robot step alone, on the points off the table.
    plane = fit_plane(cloud.points[::4], viewpoint=viewpoint, seed=0)
    above = plane.signed_distance(cloud.points) > 0.006
    removed = np.zeros(len(cloud), dtype=bool)
    removed[above] = robot_points_mask(cloud.points[above], states, viewpoint=viewpoint)
    # The same with the points' pixels: rays cast on a coarse grid, refined at the outline.
    coarse = robot_points_mask(
        cloud.points[above], states, viewpoint=viewpoint, pixels=cloud.pixels[above]
    )
    full = removed[above]
    remaining = above & ~removed
    # The whole pipeline: every valid pixel the renderer's mask gives the touched object
    # (its unoccluded points, down to the table) against the parts' pixels.
    labels = segment_frame(frame, states).labels[cloud.pixels[:, 0], cloud.pixels[:, 1]]
    in_parts = labels >= 0
    return {
        "arm_share_remaining": (remaining & on_arm).sum() / remaining.sum(),
        "arm_share_in_parts": (in_parts & on_arm).sum() / in_parts.sum(),
        # The renderer's mask gives the (hidden) table -1: the band above the plane.
        "table_share_in_parts": (in_parts & (truth < 0)).sum() / in_parts.sum(),
        "object_kept": (on_object & in_parts).sum() / on_object.sum(),
        "arm_points": int(on_arm.sum()),
        "coarse_differs": (coarse != full).mean(),
        "coarse_misses": int((full & ~coarse).sum()),
        "coarse_adds_off_arm": int((coarse & ~full & ~on_arm[above]).sum()),
    }


@pytest.fixture(scope="module")
def arm_results():
    return [_arm_scene(seed) for seed in ARM_SEEDS]


def test_arm_in_view_is_removed(arm_results):
    for r in arm_results:
        assert r["arm_points"] > 10000  # the arm is really in view
        assert r["arm_share_remaining"] <= 0.01, r
        assert r["arm_share_in_parts"] <= 0.01, r
        assert r["table_share_in_parts"] <= 0.01, r


def test_coarse_ray_cast_differs_from_the_full_one_only_by_a_few_arm_points(arm_results):
    # Over seeds 0-29 (``benches/bench_perception.py --arm --scenes 30``) it differs on
    # <= 0.024 % of the points and misses none; every point it adds is the arm's in the
    # renderer's mask (its depth noise put it more than the margin in front of the mesh).
    for r in arm_results:
        assert r["coarse_differs"] <= 0.001, r
        assert r["coarse_misses"] == 0, r
        assert r["coarse_adds_off_arm"] == 0, r


def test_object_touched_by_the_arm_keeps_its_points(arm_results):
    for r in arm_results:
        assert r["object_kept"] >= 0.97, r


@pytest.mark.parametrize("yaw", np.linspace(-1.5, 1.5, 7))
def test_cuboid_axes_within_2_degrees_right_handed_and_up(yaw):
    with World(seed=int(10 * yaw) + 20, arms=False) as world:
        pose = np.eye(4)
        c, s = np.cos(yaw), np.sin(yaw)
        pose[:2, :2] = [[c, -s], [s, c]]
        pose[:3, 3] = (0.3 * s * 0.2, 0.02, 0.025)
        obj = world.add_object(ObjectSpec("cuboid", size=(0.16, 0.08, 0.05), color="blue"), pose)
        world.settle(0.3)
        parts = segment(world.camera.capture())
        truth = obj.base_pose()[:3, :3]
    assert len(parts) == 1
    axes = parts[0].axes
    for i in range(3):
        assert np.degrees(np.arccos(min(1.0, abs(axes[:, i] @ truth[:, i])))) < 2.0
    assert np.linalg.det(axes) == pytest.approx(1.0)
    assert axes[:, 2] @ np.array([0.0, 0.0, 1.0]) > 0.99  # away from the table (z = 0 up)
    np.testing.assert_allclose(parts[0].world_T_part[:3, :3], axes)
