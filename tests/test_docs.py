"""The docs site's code runs as written: every Python block of every page (a page's blocks in
order, in one namespace, in a fresh folder) and every shell block of the tutorials, each
tutorial then checked against what it claims (independent truth where there is one). The
sections the code cites in docs/architecture.md exist."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from artreg import se3
from artreg.control.loop import STOP_REASONS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(
    p for p in DOCS.rglob("*.md") if "```python" in p.read_text() or "```sh" in p.read_text()
)
BLOCK = re.compile(r"^```(python|sh)\n(.*?)^```", re.S | re.M)


def _run(page: Path, tmp: Path) -> dict[str, Any]:
    """Run the page's blocks in order in `tmp`; return the Python namespace."""
    namespace: dict[str, Any] = {"__name__": "__docs__"}
    env = {**os.environ, "HOME": str(tmp)}  # evo keeps its settings in ~/.evo
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    for lang, code in BLOCK.findall(page.read_text()):
        if lang == "python":
            exec(compile(code, str(page), "exec"), namespace)
        elif page.parent.name == "tutorials":  # shell blocks elsewhere are for the reader
            out = subprocess.run(
                ["bash", "-euo", "pipefail", "-c", code],
                cwd=tmp,
                env=env,
                capture_output=True,
                text=True,
                timeout=600,
            )
            assert out.returncode == 0, (code, out.stdout[-2000:], out.stderr[-2000:])
            namespace.setdefault("_shell", []).append(out)
    return namespace


def _angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def _track_a_cloud(ns: dict[str, Any]) -> None:
    assert np.linalg.norm(ns["error"]) < 0.002 and not ns["estimate"].lost
    assert ns["estimate"].tactile_inliers == 2
    ys = [e.world_T_part[1, 3] for e in ns["estimates"]]  # the boxes moved +2 and -2 mm in y
    assert abs(ys[0] - ys[1] - 0.004) < 0.001 and len(ns["unclaimed"]) == 0
    # the box on the table: its first-frame part frame carried by the box's true motion
    assert all(len(r.parts) == 1 and not r.parts[0].lost for r in ns["results"])
    assert np.linalg.norm(ns["last"][:3, 3] - ns["carried"][:3, 3]) < 0.003
    assert _angle_deg(ns["last"][:3, :3].T @ ns["carried"][:3, :3]) < 1.0


def _register_a_model(ns: dict[str, Any]) -> None:
    D = se3.inverse(ns["truth"]) @ ns["result"].world_T_part
    assert np.linalg.norm(D[:3, 3]) < 0.5e-3 and _angle_deg(D[:3, :3]) < 0.3
    assert ns["result"].converged and ns["result"].fitness > 0.95
    assert ns["quick"].iterations == 20
    other = se3.exp([0.3, 0.0, 0.0, 0.0, 0.0, 0.0]) @ ns["truth"]
    for fit, want in zip(ns["fits"], (ns["truth"], other), strict=True):
        assert np.linalg.norm(fit.world_T_part[:3, 3] - want[:3, 3]) < 1e-3
    for fit, want in zip(ns["apart"], (ns["truth"], other), strict=True):
        assert np.linalg.norm(fit.world_T_part[:3, 3] - want[:3, 3]) < 1e-3


def _segment_a_frame(ns: dict[str, Any]) -> None:
    assert ns["frame"].depth.dtype == np.float64
    np.testing.assert_allclose(ns["frame"].depth, ns["sim_frame"].depth, atol=5e-4)
    # one part per link of the clutter scene's objects (the simulator's truth)
    assert len(ns["parts"]) == sum(len(links) for links in ns["truth"].values())
    assert ns["seg"].plane.normal[2] > 0.99  # the table faces up


def _your_own_robot(ns: dict[str, Any]) -> None:
    assert isinstance(ns["camera"], ns["Camera"]) and isinstance(ns["pad"], ns["TactileSensor"])
    np.testing.assert_allclose(ns["frame"].to_point_cloud().points[:, 2], 0.0, atol=1e-12)
    # The pipeline's three calls ran on the simulated robot: the goal frame shows the pair's
    # two parts (a static scene), and the stages ended with one of their documented outcomes
    # (which one is a chaotic trajectory's: the rates are tests/test_control_sim.py's).
    assert len(ns["goal"].parts) == 2 and ns["found"].parts == 2
    assert ns["found"].joint_type in ("rigid", "revolute", "prismatic")
    assert ns["result"].stop_reason in STOP_REASONS and len(ns["result"].distances) == 2


def _replay_a_bag(ns: dict[str, Any]) -> None:
    import json

    doc = json.loads(Path("push_out/trajectories.json").read_text())
    assert doc["frames_tracked"] == 6 and len(doc["parts"]) == 2
    assert all(p["summary"]["mean_gt_error_m"] < 0.01 for p in doc["parts"])
    assert Path("push_depth/part_1.tum").exists()
    assert len(ns["result"].parts) == 2


def _evaluate_with_evo(ns: dict[str, Any]) -> None:
    import json

    doc = json.loads(Path("push_out/trajectories.json").read_text())
    errors = [r["gt_error_m"] for r in doc["parts"][0]["trajectory"]]
    assert ns["ape"].stats["rmse"] == pytest.approx(np.sqrt(np.mean(np.square(errors))), 1e-9)


def _getting_started(ns: dict[str, Any]) -> None:
    D = se3.inverse(ns["truth"]) @ ns["result"].world_T_part
    assert np.linalg.norm(D[:3, 3]) < 1e-3 and _angle_deg(D[:3, :3]) < 0.5


def _sweeps(ns: dict[str, Any]) -> None:
    import json
    import math

    assert ns["run"].records == [math.factorial(n) for n in range(12)]
    lines = Path("out/sweep.jsonl").read_text().splitlines()
    assert len(lines) == 1 + 12  # the header, then one line per task, written once
    assert {json.loads(x)["key"] for x in lines[1:]} == {f"n={n}" for n in range(12)}
    assert ns["again"].resumed == 12 and ns["again"].records == ns["run"].records


CHECKS: dict[str, Callable[[dict[str, Any]], None]] = {
    "track-a-cloud": _track_a_cloud,
    "register-a-model": _register_a_model,
    "segment-a-frame": _segment_a_frame,
    "your-own-robot": _your_own_robot,
    "replay-a-bag": _replay_a_bag,
    "evaluate-with-evo": _evaluate_with_evo,
    "getting-started": _getting_started,
    "sweeps": _sweeps,
}
NEEDS = {
    "your-own-robot": ["pybullet"],
    "segment-a-frame": ["pybullet"],
    "replay-a-bag": ["pybullet", "rosbags"],
    "evaluate-with-evo": ["pybullet", "evo"],
}


# A simulated push recorded and tracked (~15 s); an exploration and a control run (~30 s).
SLOW = ("replay-a-bag", "evaluate-with-evo", "your-own-robot")


@pytest.mark.parametrize(
    "page",
    [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW else p for p in PAGES],
    ids=lambda p: p.stem,
)
def test_the_pages_code_runs_and_does_what_it_says(page: Path, tmp_path, monkeypatch) -> None:
    for module in ["open3d", *NEEDS.get(page.stem, [])]:
        pytest.importorskip(module)
    monkeypatch.chdir(tmp_path)
    namespace = _run(page, tmp_path)
    CHECKS[page.stem](namespace)


def test_every_tutorial_is_run_and_in_the_site() -> None:
    tutorials = {p.stem for p in (DOCS / "tutorials").glob("*.md")}
    assert tutorials <= {p.stem for p in PAGES} and tutorials <= set(CHECKS)
    nav = (ROOT / "mkdocs.yml").read_text()
    assert all(f"tutorials/{t}.md" in nav for t in tutorials)


def test_the_architecture_sections_the_code_cites_exist() -> None:
    headings = [
        " ".join(h.split()).lower()
        for h in re.findall(r"^#+ (.+)$", (DOCS / "architecture.md").read_text(), re.M)
    ]
    cited = []
    for path in [*ROOT.glob("python/artreg/**/*.py"), *ROOT.glob("crates/*/src/**/*.rs"),
                 *ROOT.glob("tests/**/*.py")]:  # fmt: skip
        text = re.sub(r"^\s*(//[/!]?|#)", " ", path.read_text(), flags=re.M)
        assert "ARCHITECTURE.md" not in text or path.name == "test_docs.py", path
        for name in re.findall(
            r'docs/architecture\.md[,)]?\s*\(?"([^"]+)"', " ".join(text.split())
        ):
            cited.append(name)
            assert any(h.startswith(name.lower()) for h in headings), (path, name)
    assert len(cited) >= 8
