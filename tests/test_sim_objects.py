"""Generated objects: geometry against closed forms, joints against rigid-body kinematics."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from artreg.sim import SHAPES, ObjectSpec, PairSpec, World
from artreg.sim.objects import DENSITY_KG_M3, SLOT_MASS_KG, write_urdf


def _signed_volume(mesh) -> float:
    v = mesh.vertices[mesh.faces]
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)


@pytest.mark.parametrize("shape", SHAPES)
def test_meshes_are_closed_outward_and_match_the_profile_area(shape):
    spec = ObjectSpec(shape)
    mesh = spec.mesh()
    # Divergence theorem on the triangles vs the trapezoid rule on the profile: an open or
    # inward-wound mesh gets this wrong.
    assert _signed_volume(mesh) == pytest.approx(spec.volume(), rel=1e-9)
    L, W, H = spec.dims
    np.testing.assert_allclose(mesh.vertices.min(0), [-L / 2, -W / 2, -H / 2], atol=1e-12)
    np.testing.assert_allclose(mesh.vertices.max(0), [L / 2, W / 2, H / 2], atol=1e-12)


def test_volumes_match_closed_forms():
    assert ObjectSpec("cuboid", size=(0.2, 0.1, 0.05)).volume() == pytest.approx(0.2 * 0.1 * 0.05)
    assert ObjectSpec("triangle", size=(0.2, 0.1, 0.05)).volume() == pytest.approx(
        0.5 * 0.2 * 0.1 * 0.05
    )
    oval = ObjectSpec("oval", size=(0.2, 0.1, 0.05)).volume()
    assert oval == pytest.approx(np.pi * 0.1 * 0.05 * 0.05, rel=0.01)


@pytest.mark.parametrize(("slot", "sign"), [(0, -1.0), (1, 0.0), (2, 1.0)])
def test_weight_slot_shifts_the_centre_of_mass(slot, sign):
    spec = ObjectSpec("cuboid", size=(0.18, 0.07, 0.05), com_slot=slot)
    with World(seed=0, arms=False) as world:
        obj = world.add_object(spec)
        dyn = p.getDynamicsInfo(obj.body_id, -1, physicsClientId=world.client)
    m = DENSITY_KG_M3 * 0.18 * 0.07 * 0.05
    assert dyn[0] == pytest.approx(m + SLOT_MASS_KG)
    expected = sign * 0.06 * SLOT_MASS_KG / (m + SLOT_MASS_KG)
    np.testing.assert_allclose(dyn[3], [expected, 0.0, 0.0], atol=1e-9)


def _rotation_about(axis, angle):
    a = np.asarray(axis) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


@pytest.mark.parametrize("joint", ["revolute", "revolute-top", "prismatic"])
def test_child_moves_as_the_joint_info_says(joint):
    pair = PairSpec(
        ObjectSpec("cuboid", color="red"), ObjectSpec("butter", color="blue"), joint=joint
    )
    with World(seed=0, arms=False) as world:
        T = np.eye(4)
        T[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]
        T[:3, 3] = [0.1, 0.05, 0.025]
        obj = world.add_object(pair, T)
        (info,) = obj.joint_info()
        before = obj.link_meshes()[0].vertices
        q = 0.07 if joint == "prismatic" else 0.6
        obj.set_joint_positions([q])
        after = obj.link_meshes()[0].vertices
        np.testing.assert_allclose(obj.joint_positions(), [q])
    assert info.type == ("prismatic" if joint == "prismatic" else "revolute")
    if joint == "prismatic":
        # The slide is the long axis of the base part, which T turned onto world y.
        np.testing.assert_allclose(info.axis, [0, 1, 0], atol=1e-7)
        np.testing.assert_allclose(after, before + q * info.axis, atol=1e-7)
    else:
        np.testing.assert_allclose(info.axis, [0, 0, 1], atol=1e-7)
        R = _rotation_about(info.axis, q)
        # pybullet reports link orientations to ~1e-8 (single-precision quaternions).
        np.testing.assert_allclose(after, (before - info.origin) @ R.T + info.origin, atol=1e-7)


def test_rigid_pairs_and_single_parts_have_no_joint_positions():
    with World(seed=0, arms=False) as world:
        rigid = world.add_object(PairSpec(ObjectSpec(), ObjectSpec(), joint="rigid"))
        single = world.add_object(
            ObjectSpec("oval"),
            np.array([[1, 0, 0, 0.3], [0, 1, 0, 0], [0, 0, 1, 0.02], [0, 0, 0, 1.0]]),
        )
        assert rigid.joint_positions().shape == (0,) and single.joint_positions().shape == (0,)
        assert [j.type for j in rigid.joint_info()] == ["fixed"] and single.joint_info() == []
        rigid.set_joint_positions([])
        with pytest.raises(ValueError, match="positions"):
            rigid.set_joint_positions([0.1])


def test_a_pair_looks_the_same_whatever_its_joint():
    first, second = ObjectSpec("cuboid", color="green"), ObjectSpec("cube", color="green")
    images = []
    for joint in ("rigid", "revolute", "prismatic"):
        with World(seed=0, arms=False, depth_noise=None) as world:
            world.add_object(PairSpec(first, second, joint=joint, gap=0.004))
            frame, truth = world.camera.capture_with_truth()
            images.append((frame.rgb, frame.depth, truth.link_ids))
    for rgb, depth, links in images[1:]:
        np.testing.assert_array_equal(rgb, images[0][0])
        np.testing.assert_allclose(depth, images[0][1], atol=1e-9)
        np.testing.assert_array_equal(links, images[0][2])
    assert {-1, 0} <= set(np.unique(images[0][2]))


def test_top_layout_puts_the_second_part_on_the_first():
    pair = PairSpec(
        ObjectSpec("cuboid", size=(0.16, 0.07, 0.04)), ObjectSpec("sine"), joint="revolute-top"
    )
    with World(seed=0, arms=False) as world:
        obj = world.add_object(pair)
        meshes = obj.link_meshes()
    assert meshes[0].vertices[:, 2].min() == pytest.approx(meshes[-1].vertices[:, 2].max())


def test_load_urdf_file_and_folder(tmp_path):
    path = write_urdf(
        PairSpec(ObjectSpec("cube"), ObjectSpec("cube"), joint="prismatic"),
        tmp_path / "pair",
        "pair",
    )
    (tmp_path / "mob").mkdir()
    (tmp_path / "mob" / "mobility.urdf").write_text(path.read_text())
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.1, 0.3]
    with World(seed=0, arms=False) as world:
        a = world.load_urdf(path, pose=T)
        b = world.load_urdf(tmp_path / "mob", scale=2.0)
        np.testing.assert_allclose(a.link_poses()[-1], T, atol=1e-9)
        assert a.link_indices == [-1, 0] and b.link_indices == [-1, 0]
        # Scaling doubles the distance between the link frames.
        gap = lambda o: np.linalg.norm(o.link_poses()[0][:3, 3] - o.link_poses()[-1][:3, 3])  # noqa: E731
        assert gap(b) == pytest.approx(2 * gap(a))
        with pytest.raises(FileNotFoundError, match="path"):
            world.load_urdf(tmp_path / "missing.urdf")
        bad = tmp_path / "bad.urdf"
        bad.write_text("<robot name='x'><link name=")
        with pytest.raises(ValueError, match="path"):
            world.load_urdf(bad)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: ObjectSpec("sphere"), "shape"),
        (lambda: ObjectSpec("cube", size=(0.5, 0.1, 0.1)), "size"),
        (lambda: ObjectSpec("cube", color="teal"), "color"),
        (lambda: ObjectSpec("cube", com_slot=3), "com_slot"),
        (lambda: PairSpec(ObjectSpec(), ObjectSpec(), joint="ball"), "joint"),
        (
            lambda: PairSpec(ObjectSpec(), ObjectSpec(), joint="revolute-top", layout="side"),
            "layout",
        ),
        (lambda: PairSpec(ObjectSpec(), ObjectSpec(), gap=-0.01), "gap"),
        (lambda: PairSpec(ObjectSpec(), "cube"), "second"),
    ],
)
def test_bad_specs_are_named(make, match):
    with pytest.raises((ValueError, TypeError), match=match):
        make()
