"""``run_sweep``: one function over many tasks, results kept as they come, in the tasks' order."""

from __future__ import annotations

import json
import logging
import sys
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from artreg.sweep.backends import Serial, Task, open_backend, parse_executor
from artreg.sweep.journal import Journal, JournalEntry

__all__ = ["SweepRun", "echo", "run_sweep"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepRun:
    """A finished sweep.

    Attributes
    ----------
    records : list
        One record per task, in the order the tasks were given, each as read back from JSON
        (so a run in one go, a resumed run and a run on any executor give equal records).
    entries : dict
        Per task key, its journal entry: ``record``, ``worker`` (the process that ran it),
        ``seconds`` (its wall time there).
    resumed : int
        Tasks taken from the journal instead of run.
    lost : list of str
        The workers that died under a task (their tasks ran again elsewhere).
    wall_seconds : float
        The sweep's wall time, set-up of the workers included.
    """

    records: list[Any]
    entries: dict[str, JournalEntry]
    resumed: int
    lost: list[str]
    wall_seconds: float


def echo(line: str) -> None:
    """Print a line above the progress bar (a plain print without tqdm)."""
    try:
        from tqdm import tqdm
    except ImportError:
        print(line, flush=True)
        return
    tqdm.write(line)
    sys.stdout.flush()  # a log file sees each trial as it arrives


class _Progress:
    """Finished / total with an ETA: a tqdm bar, or log lines without tqdm."""

    def __init__(self, name: str, total: int, done: int, enabled: bool) -> None:
        self.name, self.total, self.n, self.enabled = name, total, done, enabled
        self.t0, self.start_n = time.perf_counter(), done
        self.bar: Any = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                return
            self.bar = tqdm(total=total, initial=done, desc=name, unit="task", smoothing=0.1)

    def update(self) -> None:
        self.n += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled:
            rate = (self.n - self.start_n) / max(time.perf_counter() - self.t0, 1e-9)
            eta = (self.total - self.n) / rate
            log.info("%s: %d/%d tasks, ETA %.0f s", self.name, self.n, self.total, eta)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _normalised(value: Any) -> Any:
    return json.loads(json.dumps(value))


def run_sweep(
    fn: Callable[..., Any],
    tasks: Sequence[Task],
    *,
    name: str,
    settings: Mapping[str, Any] | None = None,
    executor: str = "local",
    workers: int = 1,
    journal: str | Path | None = None,
    resume: bool = False,
    keep: Callable[[str, Any], Any] | None = None,
    paths: Sequence[str | Path] = (),
    progress: bool = True,
) -> SweepRun:
    """Run ``fn(*task.args)`` for every task on `executor`; keep each result as it arrives.

    Parameters
    ----------
    fn : callable
        A module-level function (workers import it by name); a task's result must depend on
        its arguments only, never on the worker (tasks may run twice: a worker that dies is
        replaced and its tasks rerun).
    tasks : sequence of Task
        Unique keys. The records come back in this order, whatever order they finish in.
    name : str
        What the sweep runs; in the journal's header and the progress bar.
    settings : mapping, optional
        What every task's result depends on besides its arguments, JSON-serialisable (the
        journal's header: ``resume`` refuses a journal of other settings).
    executor : {"local", "dask", "dask:ADDRESS", "serial"}
        A local process pool of `workers` processes; a Dask ``LocalCluster`` of `workers`
        processes; the Dask scheduler at ADDRESS (the sweep waits for `workers` workers);
        this process, one task after another.
    workers : int
    journal : str or Path, optional
        The journal file (JSON lines, :mod:`artreg.sweep.journal`): each finished task is
        appended as it arrives.
    resume : bool
        Run only the tasks the journal does not hold yet.
    keep : callable(key, value) -> record, optional
        Runs here as each task's value arrives and returns the JSON-serialisable record to
        keep (e.g. writes the value's PNG and returns its row). Default: the value itself.
    paths : sequence of path
        Files or folders every worker must see (checked on each worker before any task).
    progress : bool
        A progress bar with an ETA (tqdm; log lines without it).

    Raises
    ------
    SweepError
        A task raised (its key, its worker and the error), or workers kept dying.
    WorkerMismatch
        A worker runs another artreg version or several tasks at once.
    FileNotFoundError
        A worker cannot see one of `paths`.
    """
    from artreg import __version__

    start = time.perf_counter()
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        dup = sorted(k for k, n in Counter(keys).items() if n > 1)
        raise ValueError(f"tasks: keys must be unique, repeated {dup[:5]}")
    if resume and journal is None:
        raise ValueError("resume needs a journal to resume from")
    parse_executor(executor)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive int, got {workers!r}")
    book = Journal(journal, name, __version__, settings or {}, resume) if journal else None
    entries: dict[str, JournalEntry] = {}
    if book is not None:
        wanted = set(keys)
        entries = {k: e for k, e in book.entries.items() if k in wanted}
        if len(entries) < len(book.entries):
            log.info(
                "%s: %d finished tasks are not in this sweep (kept in the journal only)",
                book.path,
                len(book.entries) - len(entries),
            )
    resumed = len(entries)
    todo = [t for t in tasks if t.key not in entries]
    try:
        # Nothing left to run (a finished sweep resumed): no workers to start.
        backend = open_backend(executor, workers) if todo else Serial()
    except BaseException:
        if book is not None:
            book.close()
        raise
    bar = _Progress(name, len(tasks), resumed, progress)
    try:
        backend.check_paths([str(p) for p in paths])
        for key, value, seconds, where in backend.run(fn, todo, __version__):
            record = keep(key, value) if keep is not None else value
            if book is not None:
                entries[key] = book.add(key, record, where, seconds)
            else:
                entries[key] = _normalised(
                    {"key": key, "record": record, "worker": where, "seconds": seconds}
                )
            bar.update()
    finally:
        bar.close()
        backend.close()
        if book is not None:
            book.close()
    if backend.lost:
        log.warning("%s: %d worker losses, their tasks ran again: %s", name,
                    len(backend.lost), "; ".join(backend.lost))  # fmt: skip
    return SweepRun(
        records=[entries[k]["record"] for k in keys],
        entries=entries,
        resumed=resumed,
        lost=list(backend.lost),
        wall_seconds=time.perf_counter() - start,
    )
