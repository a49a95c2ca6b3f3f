"""The sweep runner on a local process pool (issue 28): order, journal, resume, lost workers.

The tasks (tests/support/sweep_tasks.py) leave a file per call, so what ran, and how often,
is counted from the file system, not from the runner's bookkeeping.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from artreg.sweep import (
    SINGLE_THREAD_ENV,
    SweepError,
    Task,
    WorkerMismatch,
    run_sweep,
)
from artreg.sweep.journal import JournalError
from artreg.sweep.worker import check_worker
from support import sweep_tasks
from support.sweep_tasks import calls_of


def _squares(calls: Path, n: int, delay: float = 0.0) -> list[Task]:
    # The first task sleeps longest, so the tasks finish in about the reverse order.
    return [Task(f"sq{i}", (str(calls), f"sq{i}", i, delay * (n - i))) for i in range(n)]


def test_records_come_in_task_order_and_equal_a_serial_run(tmp_path: Path) -> None:
    calls = tmp_path / "calls"
    calls.mkdir()
    tasks = _squares(calls, 4, delay=0.4)
    journal = tmp_path / "sweep.jsonl"
    arrived: list[str] = []

    def keep(key: str, value: dict) -> dict:
        # Every task before this one is in the journal already: appended as it arrived.
        lines = journal.read_text().splitlines()[1:]
        assert [json.loads(line)["key"] for line in lines] == arrived
        arrived.append(key)
        return value

    pool = run_sweep(
        sweep_tasks.square, tasks, name="squares", workers=2, journal=journal, keep=keep,
        progress=False,
    )  # fmt: skip
    serial = run_sweep(sweep_tasks.square, tasks, name="squares", executor="serial")
    assert arrived != [t.key for t in tasks]  # they did finish out of order ...
    assert pool.records == serial.records  # ... and come back in the tasks' order
    assert [r["squared"] for r in pool.records] == [0, 1, 4, 9]
    assert pool.records[3]["tuple"] == [3, -3]  # as read back from JSON, on every path
    assert {pool.entries[k]["worker"] for k in pool.entries} != {serial.entries["sq0"]["worker"]}
    assert all(calls_of(calls, t.key) == 2 for t in tasks)  # once each run


def test_a_failed_sweep_resumes_where_it_stopped(tmp_path: Path) -> None:
    calls = tmp_path / "calls"
    calls.mkdir()
    flags = [tmp_path / f"flag{i}" for i in range(4)]
    tasks = [Task(f"t{i}", (str(calls), f"t{i}", str(f))) for i, f in enumerate(flags)]
    journal = tmp_path / "sweep.jsonl"
    for f in (flags[0], flags[1], flags[3]):
        f.touch()
    # One task after another: t0 and t1 finish, t2 fails and stops the sweep, t3 never runs.
    with pytest.raises(SweepError, match=r"task t2 failed: ValueError: no .*flag2 yet"):
        run_sweep(sweep_tasks.fail_unless, tasks, name="flags", settings={"n": 4},
                  journal=journal, executor="serial")  # fmt: skip
    flags[2].touch()
    # Resumed (on a pool this time): only t2 and t3 run; t0 and t1 come from the journal.
    run = run_sweep(sweep_tasks.fail_unless, tasks, name="flags", settings={"n": 4},
                    journal=journal, resume=True, workers=2, progress=False)  # fmt: skip
    assert run.resumed == 2
    assert [calls_of(calls, t.key) for t in tasks] == [1, 1, 2, 1]
    fresh = run_sweep(sweep_tasks.fail_unless, tasks, name="flags", executor="serial")
    assert run.records == fresh.records == [2, 2, 2, 2]
    # Without --resume, the journal starts afresh.
    again = run_sweep(sweep_tasks.fail_unless, tasks[:1], name="flags", settings={"n": 4},
                      journal=journal, executor="serial")  # fmt: skip
    assert again.resumed == 0 and len(journal.read_text().splitlines()) == 2


def test_a_task_that_raises_on_a_pool_names_its_worker(tmp_path: Path) -> None:
    task = Task("bad", (str(tmp_path), "bad", str(tmp_path / "never")))
    with pytest.raises(SweepError, match=r"task bad failed on worker .* pid \d+: ValueError"):
        run_sweep(sweep_tasks.fail_unless, [task], name="bad", progress=False)


def test_resume_drops_a_torn_last_line_and_refuses_another_sweeps_journal(tmp_path: Path) -> None:
    calls = tmp_path / "calls"
    calls.mkdir()
    tasks = _squares(calls, 3)
    journal = tmp_path / "sweep.jsonl"
    run_sweep(sweep_tasks.square, tasks, name="sq", settings={"a": 1}, journal=journal,
              executor="serial")  # fmt: skip
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])
    run = run_sweep(sweep_tasks.square, tasks, name="sq", settings={"a": 1}, journal=journal,
                    resume=True, executor="serial")  # fmt: skip
    assert run.resumed == 2 and calls_of(calls, "sq2") == 2
    assert len(journal.read_text().splitlines()) == 4  # header + 3 whole entries
    with pytest.raises(JournalError, match=r"another sweep \(a: 1 -> 2\)"):
        run_sweep(sweep_tasks.square, tasks, name="sq", settings={"a": 2}, journal=journal,
                  resume=True, executor="serial")  # fmt: skip
    journal.write_text("not json\n")
    with pytest.raises(JournalError, match=r"sweep.jsonl:1: not a sweep journal"):
        run_sweep(sweep_tasks.square, tasks, name="sq", journal=journal, resume=True)


def test_a_worker_that_dies_is_replaced_and_reported(tmp_path: Path) -> None:
    calls = tmp_path / "calls"
    calls.mkdir()
    marker = tmp_path / "died"
    tasks = [Task(f"t{i}", (str(calls), f"t{i}", str(marker))) for i in range(4)]
    run = run_sweep(sweep_tasks.die_once, tasks, name="deaths", workers=2, progress=False)
    assert run.records == ["t0", "t1", "t2", "t3"]
    assert marker.exists()  # one task did kill its worker
    assert len(run.lost) == 1 and "died" in run.lost[0]
    # The task that died ran again; none ran more than twice.
    assert sorted(calls_of(calls, t.key) for t in tasks)[-1] == 2


def test_pool_workers_start_with_one_thread_for_every_library() -> None:
    before = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    run = run_sweep(sweep_tasks.threads, [Task("a"), Task("b")], name="threads", workers=2,
                    progress=False)  # fmt: skip
    for rec in run.records:
        assert rec["env"] == SINGLE_THREAD_ENV
        assert rec["blas_threads"] and set(rec["blas_threads"]) == {1}  # numpy's OpenBLAS
    assert {k: os.environ.get(k) for k in SINGLE_THREAD_ENV} == before  # ours, unchanged


def test_bad_sweeps_are_refused(tmp_path: Path) -> None:
    tasks = [Task("a"), Task("a")]
    with pytest.raises(ValueError, match="keys must be unique"):
        run_sweep(sweep_tasks.threads, tasks, name="x")
    for kwargs, match in (
        ({"executor": "spark"}, "executor must be"),
        ({"workers": 0}, "workers must be a positive int"),
        ({"resume": True}, "resume needs a journal"),
        ({"executor": "serial", "workers": 2}, "one task at a time"),
    ):
        with pytest.raises(ValueError, match=match):
            run_sweep(sweep_tasks.threads, [Task("a")], name="x", **kwargs)  # type: ignore[arg-type]
    with pytest.raises(FileNotFoundError, match="cannot see"):
        run_sweep(sweep_tasks.threads, [Task("a")], name="x", paths=[tmp_path / "nothing"])


def test_a_worker_of_another_version_or_with_threads_is_refused() -> None:
    from artreg import __version__

    with pytest.raises(WorkerMismatch, match=rf"runs artreg {__version__}, the client 0\.0\.0"):
        check_worker("0.0.0", where="w")
    with pytest.raises(WorkerMismatch, match="runs 4 tasks at once"):
        check_worker(__version__, nthreads=4, where="w")


def test_control_resumes_only_a_journal_of_the_same_joint_source(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The oracle's joint is an ablation: its trials must never complete an exploration run's.
    from artreg.cli import main
    from artreg.trials.control import run_trials

    out = tmp_path / "control"
    run_trials("revolute", "standard", 0, 0, out, joint_from="exploration", executor="serial")
    header = json.loads((out / "sweep.jsonl").read_text().splitlines()[0])
    assert header["settings"]["joint_from"] == "exploration"
    args = ["control", "--object", "revolute", "--trials", "1", "--out", str(out), "--resume"]
    assert main([*args, "--joint-from", "oracle"]) == 2
    assert "joint_from: 'exploration' -> 'oracle'" in capsys.readouterr().err
    assert not list(out.glob("*.png"))  # refused before any trial ran
