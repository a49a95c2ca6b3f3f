"""PartNet trials give the same records on a local process pool and on a Dask LocalCluster.

Same seeds and one thread per worker make every trial repeat its computation exactly; what
is left is the last bit of some float sums, which numpy's vector loops round according to
the memory alignment of their arrays (seen as 1e-15 relative on ICP poses between two runs
on the same executor). So the comparison allows 1e-9 relative: a wrong seed or a trial that
depends on its worker changes these numbers in the first digits.
"""

from __future__ import annotations

import numpy as np
import pytest

from artreg.bench.runner import plan_trials, run_trial, trial_tasks
from artreg.sweep import run_sweep


def _run(executor: str) -> list[dict]:
    specs = plan_trials(
        ["generated:blade:1", "generated:eyeglasses:1"],
        ["icp-p2l", "pf"],
        poses=1,
        seed=2,
        n_model_points=1000,
        max_scene_points=200,
        budget=6,
    )
    run = run_sweep(run_trial, trial_tasks(specs), name="bench", executor=executor, workers=2)
    return [r for recs in run.records for r in recs]


def test_local_and_dask_give_identical_results() -> None:
    pytest.importorskip("distributed")  # the `dask` extra; the README's test command installs it
    local, dask = _run("local"), _run("dask")
    assert len(local) == len(dask) == 4
    for a, b in zip(local, dask, strict=True):
        assert (a["object"], a["method"]) == (b["object"], b["method"])
        assert a["joint_values"] == b["joint_values"]
        assert a["gt_world_T_links"] == b["gt_world_T_links"]
        np.testing.assert_allclose(a["adi_m"], b["adi_m"], rtol=1e-9, atol=0)
        np.testing.assert_allclose(
            a["est_world_T_links"], b["est_world_T_links"], rtol=1e-9, atol=1e-12
        )
