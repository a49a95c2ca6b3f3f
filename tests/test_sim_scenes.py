"""Random scenes: what perception's tests rely on holds, checked against the simulator."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from artreg.sim import AZURE_KINECT, ObjectSpec, PairSpec
from artreg.sim.arms import HOME
from artreg.sim.scenes import SCENES, build_scene, random_layout, random_scene

SMALL = AZURE_KINECT.scaled(0.5)


def _closest(world, a, b, link_a=None, link_b=None, reach=0.05):
    kw = {}
    if link_a is not None:
        kw["linkIndexA"] = link_a
    if link_b is not None:
        kw["linkIndexB"] = link_b
    pts = p.getClosestPoints(a, b, reach, physicsClientId=world.client, **kw)
    return min((c[8] for c in pts), default=np.inf)


@pytest.mark.parametrize("seed", [0, 5, 9, 13])
def test_random_scenes_keep_their_promises(seed):
    with random_scene(seed, intrinsics=SMALL) as scene:
        world = scene.world
        frame = world.camera.capture()
        parts = sum(2 if isinstance(s, PairSpec) else 1 for s in scene.specs)
        assert 1 <= parts <= 7 and len(scene.parts) == parts
        seen = set(
            zip(frame.object_ids.ravel().tolist(), frame.link_ids.ravel().tolist(), strict=True)
        )
        assert all(part in seen for part in scene.parts)  # every part is in view
        assert not np.isin(frame.object_ids, list(world.arm_body_ids.values())).any()  # no arm
        for i, a in enumerate(scene.objects):
            for b in scene.objects[i + 1 :]:
                assert _closest(world, a.body_id, b.body_id) > 0.005  # separate objects apart
        for spec, obj in zip(scene.specs, scene.objects, strict=True):
            if isinstance(spec, PairSpec) and spec.first.color == spec.second.color:
                step = abs(spec.first.dims[2] - spec.second.dims[2]) >= 0.01 or spec.layout == "top"
                apart = _closest(world, obj.body_id, obj.body_id, -1, 0) >= 0.003
                assert step or apart
            # Everything rests on the table after settling.
            lowest = min(m.vertices[:, 2].min() for m in obj.link_meshes().values())
            assert abs(lowest) < 2e-3


def test_scenes_cover_pairs_same_colours_and_counts():
    counts, joints, same = set(), set(), 0
    for seed in range(60):
        specs, poses = random_layout(seed)
        assert len(poses) == len(specs)
        counts.add(sum(2 if isinstance(s, PairSpec) else 1 for s in specs))
        for s in specs:
            if isinstance(s, PairSpec):
                joints.add(s.joint)
                same += s.first.color == s.second.color
    assert counts == set(range(1, 8))
    assert joints == {"rigid", "revolute", "revolute-top", "prismatic"}
    assert same >= 3


@pytest.mark.parametrize("seed", [3, 4])
def test_arm_touching_scene_puts_the_pad_on_the_object_in_view(seed):
    with random_scene(seed, 3, arm_touching=True, intrinsics=SMALL) as scene:
        world, obj = scene.world, scene.touched
        assert isinstance(scene.specs[0], ObjectSpec) and obj is scene.objects[0]
        arm = world.arms["tactile"]
        frame = world.camera.capture()
        gap = _closest(world, arm.body_id, obj.body_id, arm.finger_joints[0])
        assert gap < 2e-3
        for other in scene.objects[1:]:  # ... and it touches nothing else
            assert _closest(world, arm.body_id, other.body_id) > 0.005
        arm.reset_joints(HOME)  # the same view without the arm
        clear = world.camera.capture()
    assert (frame.object_ids == arm.body_id).sum() > 500
    seen, unoccluded = (
        (frame.object_ids == obj.body_id).sum(),
        (clear.object_ids == obj.body_id).sum(),
    )
    assert unoccluded > 200 and seen > 0.3 * unoccluded


def test_scenes_are_seeded():
    def grab(seed):
        with random_scene(seed, intrinsics=SMALL) as scene:
            return scene.world.camera.capture().rgb

    np.testing.assert_array_equal(grab(11), grab(11))
    assert not np.array_equal(grab(11), grab(12))


def test_named_scenes_build():
    for name in SCENES:
        with build_scene(name, seed=1, intrinsics=SMALL) as scene:
            assert scene.objects
    with pytest.raises(ValueError, match="scene"):
        build_scene("kitchen")
    with pytest.raises(ValueError, match="n_parts"):
        random_scene(0, 9)
