"""Batches of simulated trials as sweeps (:mod:`artreg.sweep`): one seeded trial per task.

A trial task runs on any worker, perhaps another machine's, so it writes nothing there: it
returns its row, the lines it reported and the files it made (its PNG) as bytes, and the
client writes them into ``--out`` as each trial arrives, then keeps the row in the journal.
``results.json`` holds the summary and the rows in seed order.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from artreg.sweep import Task, run_sweep
from artreg.sweep import echo as print_line
from artreg.sweep.cli import JOURNAL

__all__ = ["made_files", "run_batch", "trial_result"]


@contextmanager
def made_files() -> Iterator[tuple[Path, dict[str, bytes]]]:
    """A scratch folder for a trial's files; on leaving the block, its files by name."""
    files: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory(prefix="artreg-trial-") as d:
        yield Path(d), files
        files.update({p.name: p.read_bytes() for p in sorted(Path(d).iterdir()) if p.is_file()})


def trial_result(row: dict[str, Any], lines: list[str], files: dict[str, bytes]) -> dict[str, Any]:
    """What a trial task returns (plain data: it travels back from the worker)."""
    return {"row": row, "lines": lines, "files": files}


def run_batch(
    fn: Callable[..., dict[str, Any]],
    tasks: Sequence[Task],
    *,
    name: str,
    settings: Mapping[str, Any],
    out: Path,
    summarise: Callable[[list[dict[str, Any]]], dict[str, Any]],
    verdict: Callable[[dict[str, Any]], str] | None = None,
    echo: Callable[[str], None] | None = None,
    executor: str = "local",
    workers: int = 1,
    resume: bool = False,
) -> dict[str, Any]:
    """Run trial `tasks` (each ``fn(*args)`` -> :func:`trial_result`) as a sweep; write their
    files and ``results.json`` into `out`; return the summary.

    As each trial arrives, `echo` (default: a line above the progress bar) gets its key, the
    lines it reported and ``verdict(row)`` if given.
    ``results.json`` is the same whatever ran the trials and in whatever order they finished
    (rows in the tasks' order); ``sweep.jsonl`` beside it is the journal (which worker ran
    each trial, its wall seconds), which ``resume`` continues.
    """
    out.mkdir(parents=True, exist_ok=True)
    say = echo or print_line

    def keep(key: str, result: dict[str, Any]) -> dict[str, Any]:
        for file, data in result["files"].items():
            (out / file).write_bytes(data)
        say(key)
        for line in result["lines"]:
            say("  " + line)
        if verdict is not None:
            say("  -> " + verdict(result["row"]))
        return result["row"]

    run = run_sweep(
        fn,
        tasks,
        name=name,
        settings=settings,
        executor=executor,
        workers=workers,
        journal=out / JOURNAL,
        resume=resume,
        keep=keep,
    )
    rows = run.records
    summary = summarise(rows)
    (out / "results.json").write_text(json.dumps({"summary": summary, "trials": rows}, indent=1))
    return summary
