"""Sweeps on a real Dask cluster (issue 28): a scheduler and two workers in their own processes.

The cluster is started as on a cluster (tests/support/cluster.py: ``dask scheduler`` and
``dask worker --nthreads 1`` on localhost, free ports), and ``artreg explore`` runs through
``--executor dask:tcp://...``. Its ``results.json`` must equal, byte for byte, the one a
local pool of one worker writes (trials finish in another order, on other processes), as
must a local pool of two; a worker killed under a task must be replaced and reported; a
worker of another artreg, or one that cannot see the data, must be refused by name.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("distributed")  # the `dask` extra; the README's test command installs it
pytest.importorskip("pybullet")
pytest.importorskip("open3d")

from artreg.cli import main
from artreg.sweep import SweepError, Task, WorkerMismatch, backends, run_sweep
from support import sweep_tasks
from support.cluster import local_cluster
from support.sweep_tasks import calls_of

SUPPORT = str(Path(__file__).parent)  # the workers import support.sweep_tasks from here
# Four short trials (one push each): enough for two workers to finish out of order.
EXPLORE = ["explore", "--joint", "revolute", "--trials", "4", "--seed", "300"]
EXPLORE += ["--max-actions", "1"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    with local_cluster(tmp_path_factory.mktemp("cluster"), workers=2, pythonpath=SUPPORT) as a:
        yield a


def _journal_workers(out: Path) -> set[str]:
    import json

    lines = (out / "sweep.jsonl").read_text().splitlines()[1:]
    return {json.loads(line)["worker"] for line in lines}


@pytest.mark.slow
def test_explore_writes_the_same_results_on_one_or_two_workers_and_on_the_cluster(
    cluster, tmp_path
):
    # One test, so that pytest-xdist runs these four sweeps on one of its workers.
    one, two, dask = tmp_path / "one", tmp_path / "two", tmp_path / "dask"
    # The exit code is the command's verdict (0: every trial's type right, else 1); the
    # same trials give the same verdict on any executor.
    status = main([*EXPLORE, "--workers", "1", "--out", str(one)])
    expected = (one / "results.json").read_bytes()
    right = json.loads(expected)["summary"]["accuracy"] == 1.0
    assert status == (0 if right else 1)
    assert main([*EXPLORE, "--workers", "2", "--out", str(two)]) == status
    assert len(_journal_workers(two)) == 2
    assert (two / "results.json").read_bytes() == expected
    assert sorted(p.name for p in two.glob("trial_*.png")) == [
        f"trial_{i:03d}.png" for i in range(4)
    ]
    executor = f"dask:{cluster}"
    assert main([*EXPLORE, "--executor", executor, "--workers", "2", "--out", str(dask)]) == status
    workers = _journal_workers(dask)
    assert len(workers) == 2 and all(w.startswith("tcp://127.0.0.1:") for w in workers)
    assert (dask / "results.json").read_bytes() == expected
    # As if the cluster's run had stopped before its last trial: --resume (on the local
    # pool, this time) runs that one and writes the same file again.
    journal = dask / "sweep.jsonl"
    journal.write_text("".join(journal.read_text().splitlines(keepends=True)[:-1]))
    (dask / "results.json").unlink()
    assert main([*EXPLORE, "--resume", "--out", str(dask)]) == status
    assert (dask / "results.json").read_bytes() == expected
    assert len(journal.read_text().splitlines()) == 1 + 4


@pytest.mark.slow
def test_a_cluster_worker_that_dies_is_replaced_and_reported(cluster, tmp_path):
    calls, marker = tmp_path / "calls", tmp_path / "died"
    calls.mkdir()
    tasks = [Task(f"t{i}", (str(calls), f"t{i}", str(marker))) for i in range(4)]
    run = run_sweep(sweep_tasks.die_once, tasks, name="deaths", executor=f"dask:{cluster}",
                    workers=2, progress=False)  # fmt: skip
    assert run.records == ["t0", "t1", "t2", "t3"]
    assert marker.exists()
    assert len(run.lost) == 1 and run.lost[0].startswith("Dask worker tcp://127.0.0.1:")
    killer = [t.key for t in tasks if calls_of(calls, t.key) == 2]
    assert len(killer) == 1 and killer[0] in run.lost[0]  # the rerun task, named


@pytest.mark.slow
def test_cluster_workers_are_checked_before_any_task(cluster, tmp_path):
    from distributed import Client

    from artreg.sweep.plugin import SweepWorkerPlugin

    with Client(cluster) as client:
        client.wait_for_workers(2, timeout=60)  # a worker an earlier test killed is back
        with pytest.raises(
            WorkerMismatch, match=r"worker tcp://\S+ runs artreg \S+, the client 0\.0\.0"
        ):
            client.register_plugin(SweepWorkerPlugin("0.0.0"), name="artreg-sweep-test")
        client.unregister_worker_plugin("artreg-sweep-test")
        threads = client.run(sweep_tasks.threads)
    assert len(threads) == 2
    missing = tmp_path / "not-shared"
    with pytest.raises(FileNotFoundError, match=rf"worker tcp://\S+ cannot see \['{missing}'\]"):
        run_sweep(sweep_tasks.threads, [Task("a")], name="paths", executor=f"dask:{cluster}",
                  workers=2, paths=[missing], progress=False)  # fmt: skip
    # The sweep's own plugin gave every worker one thread per library, numpy's BLAS too.
    run = run_sweep(sweep_tasks.threads, [Task("a"), Task("b")], name="threads",
                    executor=f"dask:{cluster}", workers=2, progress=False)  # fmt: skip
    for rec in run.records:
        assert set(rec["blas_threads"]) == {1}
        assert rec["env"]["RAYON_NUM_THREADS"] == "1"


def test_an_unreachable_scheduler_is_named(monkeypatch):
    monkeypatch.setattr(backends, "CONNECT_TIMEOUT_S", 2.0)
    with pytest.raises(ConnectionError, match=r"no Dask scheduler answers at tcp://127\.0\.0\.1:9"):
        run_sweep(sweep_tasks.threads, [Task("a")], name="x", executor="dask:tcp://127.0.0.1:9")


@pytest.mark.slow
def test_a_failing_task_on_the_cluster_names_the_worker(cluster, tmp_path):
    task = Task("bad", (str(tmp_path), "bad", str(tmp_path / "never")))
    with pytest.raises(SweepError, match=r"task bad failed on worker tcp://\S+: ValueError"):
        run_sweep(sweep_tasks.fail_unless, [task], name="bad", executor=f"dask:{cluster}",
                  progress=False)  # fmt: skip
