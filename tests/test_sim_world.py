"""Worlds are independent, seeded and reproducible, in one process and across processes."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pybullet as p
import pytest

from artreg.sim import AZURE_KINECT, ObjectSpec, PairSpec, World

SMALL = AZURE_KINECT.scaled(0.25)


def _drop_and_look(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Drop a cube from 5 cm with a seeded yaw, let it settle, and look at it."""
    with World(seed=seed, intrinsics=SMALL) as world:
        yaw = np.random.default_rng(seed).uniform(-np.pi, np.pi)
        T = np.eye(4)
        T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
        T[:3, 3] = (0.0, 0.0, 0.08)
        cube = world.add_object(ObjectSpec("cube"), T)
        world.step(1.0)
        return cube.base_pose(), world.camera.capture().depth


def test_two_worlds_in_one_process_do_not_interact():
    with World(seed=0, arms=False) as a, World(seed=0, arms=False) as b:
        cube = a.add_object(ObjectSpec("cube"))
        a.step(0.5)
        assert a.client != b.client and b.objects == []
        depth_a, depth_b = a.camera.capture().depth, b.camera.capture().depth
        assert (depth_a != depth_b).any()  # the cube is only in a
        b.add_object(ObjectSpec("cube"))
        b.step(0.5)
        np.testing.assert_allclose(cube.base_pose(), b.objects[0].base_pose(), atol=1e-12)


def test_a_run_repeats_exactly():
    pose1, depth1 = _drop_and_look(3)
    pose2, depth2 = _drop_and_look(3)
    np.testing.assert_array_equal(pose1, pose2)
    np.testing.assert_array_equal(depth1, depth2)
    assert pose1[2, 3] == pytest.approx(0.03, abs=2e-3)  # it came to rest on the table


def test_worlds_in_a_process_pool_match_serial_runs():
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        parallel = list(pool.map(_drop_and_look, [1, 2]))
    for seed, (pose, depth) in zip([1, 2], parallel, strict=True):
        serial_pose, serial_depth = _drop_and_look(seed)
        np.testing.assert_array_equal(pose, serial_pose)
        np.testing.assert_array_equal(depth, serial_depth)


def test_step_rejects_negative_time_and_close_is_idempotent():
    world = World(seed=0, arms=False)
    with pytest.raises(ValueError, match="seconds"):
        world.step(-1.0)
    world.close()
    world.close()
    with pytest.raises(TypeError, match="seed"):
        World(seed=1.5)


def test_bad_world_arguments_are_named(tmp_path):
    with World(seed=0, arms=False) as world:
        for call, kind, match in [
            (lambda: world.step("1"), TypeError, "seconds"),
            (lambda: world.step(float("nan")), ValueError, "seconds"),
            (lambda: world.step_n(-1), ValueError, "n must"),
            (lambda: world.load_urdf(42), TypeError, "path"),
            (lambda: world.load_urdf(tmp_path), FileNotFoundError, "path"),
            (lambda: world.load_urdf(tmp_path / "x.urdf", scale=0), FileNotFoundError, "path"),
            (lambda: world.add_object("cube"), TypeError, "spec"),
            (lambda: world.add_object(ObjectSpec(), np.eye(3)), ValueError, "pose"),
            (lambda: world.free_camera(np.eye(4), intrinsics="kinect"), TypeError, "intrinsics"),
            (lambda: world.point_camera(np.eye(4)), ValueError, "no arms"),
            (lambda: ObjectSpec(com_slot=True), ValueError, "com_slot"),
        ]:
            with pytest.raises(kind, match=match):
                call()
        assert world.objects == []  # nothing half-added


def test_an_object_added_after_a_removal_is_itself_and_the_removed_one_is_gone():
    # pybullet hands the removed body's id to the next body loaded and caches mesh files by
    # path (the new object used to reuse the removed one's filenames, so it loaded its
    # shapes): the frames must be those of a World that never held the removed object.
    pair = PairSpec(ObjectSpec("cuboid", color="red"), ObjectSpec("cube", color="green"))
    cuboid = ObjectSpec("cuboid", size=(0.12, 0.05, 0.03), color="blue")
    T = np.eye(4)
    T[:3, 3] = (0.1, -0.05, 0.015)
    kw = {"seed": 0, "arms": False, "depth_noise": None, "intrinsics": SMALL}
    with World(**kw) as world:
        removed = world.add_object(pair)
        old_id = removed.body_id
        world.remove_object(removed)
        empty = world.camera.capture_with_truth()
        new = world.add_object(cuboid, T)
        assert new.body_id == old_id  # the case that went wrong
        after = world.camera.capture_with_truth()
        aabb = p.getAABB(new.body_id, physicsClientId=world.client)
    with World(**kw) as fresh:
        truth_empty = fresh.camera.capture_with_truth()
        alone = fresh.add_object(cuboid, T)
        truth = fresh.camera.capture_with_truth()
        truth_aabb = p.getAABB(alone.body_id, physicsClientId=fresh.client)
    assert (empty[1].object_ids == -1).all() and (empty[1].link_ids == -1).all()
    for when, got, want in (("removed", empty, truth_empty), ("re-added", after, truth)):
        for k, field in ((0, "rgb"), (0, "depth"), (1, "object_ids"), (1, "link_ids")):
            a, b = getattr(got[k], field), getattr(want[k], field)
            np.testing.assert_array_equal(a, b, err_msg=f"{when}: {field}")
    ids, links = after[1].object_ids, after[1].link_ids
    assert set(np.unique(links[ids == new.body_id])) == {-1}
    assert (ids == new.body_id).sum() > 100
    np.testing.assert_array_equal(aabb, truth_aabb)  # the collision shape is the new one too
