"""The README's tracking example runs as written and does what it says."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_tracking_example_tracks_the_box() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    example = next(b for b in blocks if "Tracker.from_segment" in b)
    namespace: dict[str, object] = {}
    exec(compile(example, "README.md", "exec"), namespace)
    # Independent truth: the pose the example moved the box to, applied to the first frame.
    truth, start, est = namespace["truth"], namespace["start"], namespace["est"]
    err = np.linalg.norm(est.world_T_part[:3, 3] - (truth @ start)[:3, 3])  # type: ignore[operator, attr-defined]
    assert err < 0.002
    assert not est.lost  # type: ignore[attr-defined]
