"""What runs on a sweep's workers: the one-thread environment, the checks, the task call.

A task's result must not depend on which process ran it. Open3D's OpenMP reductions and
BLAS sum in an order that depends on their thread count, so every worker runs with one
thread per library (:data:`SINGLE_THREAD_ENV`), read by each library when it loads; and
every worker must run the client's artreg, or the "same" task runs other code.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "SINGLE_THREAD_ENV",
    "TaskFailed",
    "WorkerMismatch",
    "call",
    "check_worker",
    "missing_paths",
    "set_single_thread_env",
    "worker_name",
]

#: One thread for OpenMP (Open3D), the BLAS libraries and rayon (the Rust core). Workers
#: share the machine's cores, so more threads would only oversubscribe them.
SINGLE_THREAD_ENV: dict[str, str] = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "RAYON_NUM_THREADS": "1",
}


class WorkerMismatch(RuntimeError):
    """A worker that would not give the client's results: other artreg, other threads."""


class TaskFailed(RuntimeError):
    """A task raised on a worker: which worker, and the error (its traceback is chained)."""

    def __init__(self, worker: str, error: str) -> None:
        super().__init__(worker, error)
        self.worker, self.error = worker, error

    def __str__(self) -> str:
        return f"on worker {self.worker}: {self.error}"


def set_single_thread_env() -> None:
    """Set :data:`SINGLE_THREAD_ENV` in this process (for the libraries not loaded yet)."""
    os.environ.update(SINGLE_THREAD_ENV)


def _dask_worker() -> Any | None:
    """The Dask worker running this task, or None (a local pool's worker, or no task)."""
    if "distributed" not in sys.modules:  # never import Dask into a local pool's workers
        return None
    from distributed import get_worker

    try:
        return get_worker()
    except ValueError:
        return None


def worker_name() -> str:
    """This worker: its Dask address when it is a Dask worker, else host and process id."""
    worker = _dask_worker()
    if worker is not None:
        return str(worker.address)
    return f"{socket.gethostname()} pid {os.getpid()}"


def check_worker(version: str, nthreads: int = 1, where: str | None = None) -> None:
    """Raise :class:`WorkerMismatch` unless this worker (named `where`) runs artreg
    `version`, one task at a time (`nthreads`), with :data:`SINGLE_THREAD_ENV` set."""
    from artreg import __version__

    where = where or worker_name()
    if __version__ != version:
        raise WorkerMismatch(
            f"worker {where} runs artreg {__version__}, the client {version}: install the "
            "client's artreg on every worker (docs/sweeps.md)"
        )
    if nthreads != 1:
        raise WorkerMismatch(
            f"worker {where} runs {nthreads} tasks at once: start it with `--nthreads 1` "
            "(trials share process-wide state such as the thread pools)"
        )
    wrong = {k: os.environ.get(k) for k, v in SINGLE_THREAD_ENV.items() if os.environ.get(k) != v}
    if wrong:
        raise WorkerMismatch(f"worker {where} has {wrong}; sweeps need {SINGLE_THREAD_ENV}")


def missing_paths(paths: Sequence[str]) -> list[str]:
    """The `paths` this worker cannot see."""
    return [p for p in paths if not Path(p).exists()]


def call(fn: Callable[..., Any], args: tuple[Any, ...], version: str) -> tuple[Any, float, str]:
    """Run one task on a worker: ``fn(*args)``, its wall seconds and the worker's name.

    The check runs before every task, so a worker that joined a cluster after the sweep's
    start is checked too.
    """
    worker = _dask_worker()
    check_worker(version, 1 if worker is None else int(worker.state.nthreads))
    t0 = time.perf_counter()
    try:
        value = fn(*args)
    except Exception as exc:
        raise TaskFailed(worker_name(), f"{type(exc).__name__}: {exc}") from exc
    return value, time.perf_counter() - t0, worker_name()
