"""Estimated joints as URDF robots, loaded in pybullet; ``artreg joints`` from track files.

The truth: pybullet's own forward kinematics of the written URDF against the fitted joint in
closed form, and a track recorded from a URDF in pybullet against that URDF's joint.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from artreg import se3
from artreg.cli import main
from artreg.interaction.joints import (
    axis_angle_error,
    estimate_joint,
    estimate_tree,
    line_distance,
    to_urdf,
)

p = pytest.importorskip("pybullet")


def _pose(pos, quat):
    T = np.eye(4)
    T[:3, :3] = se3.from_quaternion(np.asarray(quat))
    T[:3, 3] = pos
    return T


def _links(client, body):
    """Link name -> index of a pybullet body."""
    return {
        p.getJointInfo(body, j, physicsClientId=client)[12].decode(): j
        for j in range(p.getNumJoints(body, physicsClientId=client))
    }


def _link_pose(client, body, link):
    s = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
    return _pose(s[4], s[5])  # the URDF link frame


def _load(tmp_path, urdf, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(urdf)
    client = p.connect(p.DIRECT)
    body = p.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
    return client, body


def _hinge_track(seed, k=60):
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    pivot = rng.uniform(-0.3, 0.3, 3)
    ref = se3.exp(np.r_[rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3)])
    q = np.linspace(0.0, np.radians(60), k)
    D = se3.exp(np.c_[np.zeros((k, 3)), q[:, None] * axis])
    D[:, :3, 3] = pivot - D[:, :3, :3] @ pivot
    noisy = se3.plus(D @ ref, rng.normal(size=(k, 6)) * np.r_[np.full(3, 1e-3), np.full(3, 0.01)])
    return noisy, axis, pivot


@pytest.mark.parametrize("kind", ["revolute", "prismatic", "rigid"])
def test_the_urdf_loads_in_pybullet_and_moves_as_the_fitted_joint(tmp_path, kind):
    if kind == "revolute":
        track, _, _ = _hinge_track(1)
    else:
        rng = np.random.default_rng(2)
        track = np.tile(se3.exp(np.r_[0.1, 0.2, 0.0, 0.3, -0.2, 0.5]), (40, 1, 1))
        if kind == "prismatic":
            track[:, :3, 3] += np.linspace(0, 0.2, 40)[:, None] * np.array([0.6, 0.8, 0.0])
        track = se3.plus(track, rng.normal(size=(40, 6)) * 1e-3)
    est = estimate_joint(track)
    assert est.type == kind
    client, body = _load(tmp_path, to_urdf(est, parent="base", child="lid"))
    try:
        links = _links(client, body)
        lid = links["lid"]
        movable = [
            j
            for j in range(p.getNumJoints(body, physicsClientId=client))
            if p.getJointInfo(body, j, physicsClientId=client)[2] != p.JOINT_FIXED
        ]
        assert len(movable) == (0 if kind == "rigid" else 1)
        for q in (est.range[0], 0.5 * sum(est.range), est.range[1]):
            if movable:
                p.resetJointState(body, movable[0], q, physicsClientId=client)
            got = _link_pose(client, body, lid)
            # The fitted joint in closed form, from the estimate's reference pose.
            want = est.reference.copy()
            if kind == "revolute":
                D = se3.exp(np.r_[0, 0, 0, q * est.axis])
                D[:3, 3] = est.pivot - D[:3, :3] @ est.pivot
                want = D @ est.reference
            elif kind == "prismatic":
                want[:3, 3] += q * est.axis
            np.testing.assert_allclose(got, want, atol=1e-6)
    finally:
        p.disconnect(client)
    yourdfpy = pytest.importorskip("yourdfpy")
    robot = yourdfpy.URDF.load(str(tmp_path / "robot.urdf"))
    assert set(robot.link_map) >= {"base", "lid"}


def test_a_tree_of_three_parts_is_one_robot(tmp_path):
    """A frame with two hinged temples: the tree joins each temple to the frame, not to the
    other temple, and its URDF loads with both hinges."""
    k = 80
    frame = np.tile(se3.exp(np.r_[0.0, 0.0, 0.5, 0.1, 0.2, 0.0]), (k, 1, 1))
    rng = np.random.default_rng(4)
    temples = []
    for side, axis in ((1.0, [0, 0, 1.0]), (-1.0, [0, 0.2, 0.98])):
        pivot = np.array([0.07 * side, 0.0, 0.0])
        q = side * np.radians(70) * np.clip(np.linspace(-0.2, 1.2, k) + 0.3 * side, 0, 1)
        D = se3.exp(np.c_[np.zeros((k, 3)), q[:, None] * np.array(axis) / np.linalg.norm(axis)])
        D[:, :3, 3] = pivot - D[:, :3, :3] @ pivot
        local = D @ se3.exp(np.r_[0.07 * side, 0.07, 0.0, 0, 0, 0])
        temples.append(se3.plus(frame @ local, rng.normal(size=(k, 6)) * 5e-4))
    frame = se3.plus(frame, rng.normal(size=(k, 6)) * 5e-4)
    tree = estimate_tree([frame, *temples])
    assert tree.parents == (-1, 0, 0)
    assert all(e.type == "revolute" for e in tree.joints.values())
    client, body = _load(tmp_path, tree.urdf(["frame", "left", "right"]))
    try:
        assert {"left", "right"} <= set(_links(client, body))
    finally:
        p.disconnect(client)


#: Where the door's tracked frame sits on its link (a part's frame is at its middle, off
#: the hinge line, where the URDF link frame is).
DOOR_T_TRACKED = se3.exp(np.r_[0.25, 0.1, 0.02, 0.0, 0.0, 0.3])


def _recorded(tmp_path, urdf, joint_values):
    """Track files of a URDF's base and child part at each joint value, from pybullet."""
    client, body = _load(tmp_path, urdf, "truth.urdf")
    rows = {"base": [], "child": []}
    try:
        base = _pose(*p.getBasePositionAndOrientation(body, physicsClientId=client))
        for i, q in enumerate(joint_values):
            p.resetJointState(body, 0, q, physicsClientId=client)
            child = _link_pose(client, body, 0) @ DOOR_T_TRACKED
            for name, T in (("base", base), ("child", child)):
                xyzw = se3.to_quaternion(T[:3, :3])
                rows[name].append(
                    f"{0.033 * i:.3f} " + " ".join(f"{v:.7f}" for v in (*T[:3, 3], *xyzw))
                )
    finally:
        p.disconnect(client)
    paths = []
    for name, lines in rows.items():
        path = tmp_path / f"{name}.tum"
        path.write_text("# t x y z qx qy qz qw\n" + "\n".join(lines) + "\n")
        paths.append(path)
    return paths


TRUTH = """<?xml version="1.0"?>
<robot name="cabinet">
  <link name="body"><inertial><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="door"><inertial><mass value="0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="hinge" type="{kind}">
    <parent link="body"/><child link="door"/>
    <origin xyz="0.3 -0.2 0.4" rpy="0.2 -0.1 0.7"/>
    <axis xyz="{axis}"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
</robot>
"""


@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
def test_artreg_joints_round_trips_a_joint_recorded_from_a_urdf(tmp_path, kind, capsys):
    axis = np.array([0.0, 0.6, 0.8])
    urdf = TRUTH.format(kind=kind, axis=" ".join(map(str, axis)))
    travel = np.radians(50) if kind == "revolute" else 0.25
    values = travel * np.linspace(0, 1, 90) ** 2
    base, child = _recorded(tmp_path, urdf, values)
    out = tmp_path / "out"
    # The base's file first and the parent (a static frame would do as well here).
    assert (
        main(["joints", "--poses", str(base), str(child), "--first-parent", "--out", str(out)]) == 0
    )
    fitted = json.loads((out / "joints.json").read_text())["joints"]
    assert [j["type"] for j in fitted] == [kind]
    # The truth in the body's frame: the URDF joint frame's axis and origin.
    J = se3.exp(np.zeros(6))
    J[:3, 3] = [0.3, -0.2, 0.4]
    r, pi, y = 0.2, -0.1, 0.7
    Rx = se3.exp([0, 0, 0, r, 0, 0])[:3, :3]
    Ry = se3.exp([0, 0, 0, 0, pi, 0])[:3, :3]
    Rz = se3.exp([0, 0, 0, 0, 0, y])[:3, :3]
    J[:3, :3] = Rz @ Ry @ Rx
    true_axis = J[:3, :3] @ axis
    est_axis = np.array(fitted[0]["axis"])
    assert np.degrees(axis_angle_error(est_axis, true_axis)) < 3.0
    if kind == "revolute":
        assert line_distance(np.array(fitted[0]["pivot"]), est_axis, J[:3, 3], true_axis) < 0.01
    assert fitted[0]["range"][1] - fitted[0]["range"][0] == pytest.approx(travel, rel=0.05)
    # The URDF written back has the joint the truth has.
    robot = ET.parse(out / "robot.urdf").getroot()
    assert robot.find("joint").get("type") == kind
    assert (out / "joints.png").stat().st_size > 1000
    assert kind in capsys.readouterr().out


def test_artreg_joints_positions_only_and_bad_files(tmp_path, capsys):
    t = np.linspace(0, 0.2, 50)
    rng = np.random.default_rng(0)
    xyz = np.c_[t, 0.5 * t, np.zeros_like(t)] + rng.normal(size=(50, 3)) * 1e-3
    good = tmp_path / "handle.txt"
    good.write_text("\n".join(" ".join(f"{v:.6f}" for v in row) for row in xyz) + "\n")
    out = tmp_path / "out"
    assert main(["joints", "--poses", str(good), "--out", str(out)]) == 0
    fitted = json.loads((out / "joints.json").read_text())["joints"]
    assert fitted[0]["type"] == "prismatic" and fitted[0]["positions_only"]
    bad = tmp_path / "bad.txt"
    bad.write_text("0 0 0\n1 2 x\n")
    assert main(["joints", "--poses", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:2" in err and "not a number" in err
    short = tmp_path / "short.txt"
    short.write_text("0 0 0\n1 2 3 4\n")
    assert main(["joints", "--poses", str(short), "--format", "xyz", "--out", str(out)]) == 2
    assert f"{short}:2" in capsys.readouterr().err
    missing = tmp_path / "missing.txt"
    assert main(["joints", "--poses", str(missing), "--out", str(out)]) == 2
    assert str(missing) in capsys.readouterr().err
    zero = tmp_path / "zero.txt"
    zero.write_text("0 0 0 0 0 0 1\n0 0 0 0 0 0 0\n")
    assert main(["joints", "--poses", str(zero), "--out", str(out)]) == 2
    assert f"{zero}:2: zero quaternion" in capsys.readouterr().err
