"""A seeded interaction trial is repeatable (issue 7).

The same seed must give the same trial bit for bit, whatever the process's string-hash seed
(iteration order of sets of strings), its thread counts (rayon in the Rust core, OpenMP in
Open3D) or the machine's load (the arm moves and grasps count simulated, not wall, seconds).
Two fresh interpreters run the same one-action trial through the real pipeline (simulator,
segmentation, tracker) at the same time, each under different settings of all of these, and
must agree on every frame's tracked poses and the trial's row.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

# One push of revolute seed 2: ~5 s of CPU per run (segmentation, ~10 tracked frames).
_CHILD = """
import hashlib, json
from artreg.trials.explore import run_trial
out = run_trial("revolute", 2, max_actions=1)
row = {k: v for k, v in out.row.items()}
row["poses_sha1"] = hashlib.sha1(out.result.poses.tobytes()).hexdigest()
row["frames"] = len(out.result.poses)
print(json.dumps(row))
"""

_SETTINGS = (
    {"PYTHONHASHSEED": "0", "RAYON_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
    {"PYTHONHASHSEED": "1", "RAYON_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"},
)


def test_a_seeded_trial_is_the_same_under_other_hash_seeds_and_thread_counts():
    # Started together, so each also runs while the other loads the CPU.
    runs = [
        subprocess.Popen(
            [sys.executable, "-c", _CHILD],
            env={**os.environ, **s},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for s in _SETTINGS
    ]
    rows = []
    for proc in runs:
        out, err = proc.communicate()
        assert proc.returncode == 0, err
        rows.append(json.loads(out.strip().splitlines()[-1]))
    a, b = rows
    assert a["frames"] > 2  # the trial ran: frames before, during and after the push
    assert a["actions"] == 1
    assert a == b, {k: (a[k], b.get(k)) for k in a if a[k] != b.get(k)}
