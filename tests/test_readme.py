"""The README's examples run as written and do what they say."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_first_example_registers_an_open3d_cloud() -> None:
    pytest.importorskip("open3d")
    first = _blocks()[0]
    assert "artreg.register(" in first and "open3d" in first
    namespace: dict[str, object] = {}
    exec(compile(first, "README.md", "exec"), namespace)
    # Independent truth: the pose the example moved the scan by.
    truth, result = namespace["truth"], namespace["result"]
    D = np.linalg.inv(truth) @ result.world_T_part  # type: ignore[attr-defined]
    angle = np.degrees(np.arccos(np.clip((np.trace(D[:3, :3]) - 1) / 2, -1, 1)))
    assert np.linalg.norm(D[:3, 3]) < 0.2e-3 and angle < 0.2  # measured 0.12 mm, 0.11 deg
    assert result.converged and result.fitness > 0.95  # type: ignore[attr-defined]


def test_readme_tracking_example_tracks_the_box() -> None:
    example = next(b for b in _blocks() if "Tracker.from_segment" in b)
    namespace: dict[str, object] = {}
    exec(compile(example, "README.md", "exec"), namespace)
    # Independent truth: the pose the example moved the box to, applied to the first frame.
    truth, start, est = namespace["truth"], namespace["start"], namespace["est"]
    err = np.linalg.norm(est.world_T_part[:3, 3] - (truth @ start)[:3, 3])  # type: ignore[operator, attr-defined]
    assert err < 0.002
    assert not est.lost  # type: ignore[attr-defined]
