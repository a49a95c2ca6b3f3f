"""`artreg demo`, the README's main job, end to end in simulation (slow: ~1 min).

Its default scene (a revolute pair, seed 5): the whole pipeline runs, writes every output it
promises, and the joint it infers is the simulator's.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest

pytest.importorskip("pybullet")
pytest.importorskip("open3d")
pytest.importorskip("matplotlib")

from artreg.cli import main


@pytest.mark.slow
def test_the_demo_runs_the_whole_pipeline_and_finds_the_true_joint(tmp_path) -> None:
    assert main(["demo", "--out", str(tmp_path)]) == 0
    outputs = ("results.json", "explore.png", "control.png", "joint.urdf")
    for name in (*outputs, "scene_start.png", "scene_end.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["explore"]["true_joint"] == res["scene"]["joint"] == "revolute"
    assert res["explore"]["inferred_joint"] == "revolute"
    robot = ET.parse(tmp_path / "joint.urdf").getroot()  # a URDF <robot>: two parts, a hinge
    assert robot.tag == "robot" and {link.get("name") for link in robot.findall("link")} >= {
        "part0",
        "part1",
    }
    assert robot.find("joint").get("type") == "revolute"
    # Scored by the simulator's truth, whatever the outcome: one error per part.
    assert len(res["control"]["xy_error_m"]) == 2
