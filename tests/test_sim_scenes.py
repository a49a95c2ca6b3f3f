"""Random scenes: what perception's tests rely on holds, checked against the simulator."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from artreg.sim import AZURE_KINECT, ObjectSpec, PairSpec
from artreg.sim.arms import HOME
from artreg.sim.objects import write_urdf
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
        truth = world.camera.capture_with_truth()[1]
        parts = sum(2 if isinstance(s, PairSpec) else 1 for s in scene.specs)
        assert 1 <= parts <= 7 and len(scene.parts) == parts
        seen = set(
            zip(truth.object_ids.ravel().tolist(), truth.link_ids.ravel().tolist(), strict=True)
        )
        assert all(part in seen for part in scene.parts)  # every part is in view
        assert not np.isin(truth.object_ids, list(world.arm_body_ids.values())).any()  # no arm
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
        frame = world.camera.capture_with_truth()[1]
        gap = _closest(world, arm.body_id, obj.body_id, arm.finger_joints[0])
        assert gap < 2e-3
        for other in scene.objects[1:]:  # ... and it touches nothing else
            assert _closest(world, arm.body_id, other.body_id) > 0.005
        arm.reset_joints(HOME)  # the same view without the arm
        clear = world.camera.capture_with_truth()[1]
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


def test_scene_with_a_sine_sine_pair_builds():
    specs, _ = random_layout(1004)
    sines = [
        s for s in specs if isinstance(s, PairSpec) and s.first.shape == s.second.shape == "sine"
    ]
    assert sines  # the seed whose URDF pybullet could not load
    with random_scene(1004, intrinsics=SMALL) as scene:
        assert [len(o.link_indices) for o in scene.objects] == [
            2 if isinstance(s, PairSpec) else 1 for s in specs
        ]


def test_every_layouts_urdfs_name_existing_meshes_and_load_whole(tmp_path):
    # pybullet reads URDFs in pieces of 8191 characters, which used to cut a filename of a
    # long one-line URDF in two; pytest's tmp_path is longer than a World's folder, so this
    # sweep is the harder case.
    client = p.connect(p.DIRECT)
    try:
        for seed in [*range(60), 1004]:
            specs, _ = random_layout(seed)
            for i, spec in enumerate(specs):
                urdf = write_urdf(spec, tmp_path / f"s{seed}" / f"object{i}", f"object{i}")
                links = ET.parse(urdf).getroot().findall("link")
                meshes = [m.get("filename") for link in links for m in link.iter("mesh")]
                assert all(Path(m).is_file() for m in meshes), (seed, i)
                body = p.loadURDF(str(urdf), physicsClientId=client)
                # Every <collision> piece made it into the body (none was dropped).
                for k, link in enumerate(links):
                    shapes = p.getCollisionShapeData(body, k - 1, physicsClientId=client)
                    assert len(shapes) == len(link.findall("collision")), (seed, i, k)
                p.removeBody(body, physicsClientId=client)
    finally:
        p.disconnect(physicsClientId=client)


def test_same_colour_side_by_side_pairs_have_a_step_or_a_gap():
    checked = 0
    for seed in [*range(400), 82024]:
        specs, _ = random_layout(seed)
        for s in specs:
            if not (isinstance(s, PairSpec) and s.first.color == s.second.color):
                continue
            if s.layout == "top":  # one part on top of the other: a step by construction
                continue
            step = abs(s.first.dims[2] - s.second.dims[2])
            assert step >= 0.01 or s.gap >= 0.003, (seed, s)
            checked += 1
    assert checked >= 50
