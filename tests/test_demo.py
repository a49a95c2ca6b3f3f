"""`artreg demo`, the README's main job, end to end in simulation (slow: ~2 min of CPU).

A demo run is one chaotic trajectory (a dependency release or another CPU reshuffles which
runs miss), so the bar is a rate over a block of the tests' own seeds (300-301 of each joint
the demo drives back to its goal; never a report range): the whole pipeline runs and writes
every output it promises, the joint it infers is the simulator's, and the parts end nearer
their goal than the exploration left them.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("pybullet")
pytest.importorskip("open3d")
pytest.importorskip("matplotlib")

from artreg.cli import main

RUNS = [(joint, seed) for joint in ("revolute", "revolute-top", "rigid") for seed in (300, 301)]


@pytest.mark.slow
def test_the_demo_runs_the_whole_pipeline_finds_the_joint_and_brings_the_parts_back(tmp_path):
    results = []
    for joint, seed in RUNS:
        out = tmp_path / f"{joint}-{seed}"
        main(["demo", "--joint", joint, "--seed", str(seed), "--out", str(out)])
        for name in ("results.json", "explore.png", "control.png", "scene_start.png"):
            assert (out / name).stat().st_size > 0, (joint, seed, name)
        res = json.loads((out / "results.json").read_text())
        if res["explore"]["inferred_joint"] in ("revolute", "prismatic"):
            robot = ET.parse(out / "joint.urdf").getroot()  # a URDF <robot>: two parts, a joint
            assert robot.tag == "robot", (joint, seed)
            assert {link.get("name") for link in robot.findall("link")} >= {"part0", "part1"}
            assert robot.find("joint").get("type") == res["explore"]["inferred_joint"]
        results.append(res)
    summary = [
        (r["scene"]["joint"], r["seed"], r["explore"]["inferred_joint"], r["control"]["xy_error_m"])
        for r in results
    ]
    # Scored by the simulator's truth: the joint in all runs but one (the exploration
    # benchmark finds 96-100 % of them).
    right = [r["explore"]["inferred_joint"] == r["explore"]["true_joint"] for r in results]
    assert sum(right) >= len(RUNS) - 1, summary
    # Nearer the goal at the end than after the exploration (mean over the parts). This bar is
    # what the demo gives today (4 of these 6 runs): a run whose control stage stops at once
    # or flings the pair is a miss.
    nearer = [
        np.mean(r["control"]["xy_error_m"]) < np.mean(r["control"]["start_error_m"])
        for r in results
    ]
    assert sum(nearer) >= 3, summary
