"""Where a sweep's tasks run: this process, a local process pool, or a Dask cluster.

Each backend runs ``worker.call(fn, args, version)`` for every task and yields
``(key, value, seconds, worker)`` as tasks finish, in whatever order they finish. A task
that raises stops the sweep (:class:`SweepError`, naming the task and the worker). A worker
process that dies is not the task's fault: its tasks run again on a fresh worker, up to
:data:`RESTARTS` times for the local pool (a new pool each time); on Dask, until more
workers died under it than the scheduler's ``distributed.scheduler.allowed-failures`` (3 by
default). Every loss is logged and listed in :attr:`Backend.lost`.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from artreg.sweep import worker

__all__ = [
    "CONNECT_TIMEOUT_S",
    "RESTARTS",
    "WORKERS_TIMEOUT_S",
    "Backend",
    "DaskCluster",
    "LocalPool",
    "Serial",
    "SweepError",
    "Task",
    "open_backend",
    "parse_executor",
]

log = logging.getLogger(__name__)
#: New local pools started after worker processes died, before the sweep gives up.
RESTARTS = 3
#: Seconds to reach a Dask scheduler, and to wait for ``--workers`` workers to join it.
CONNECT_TIMEOUT_S = 30.0
WORKERS_TIMEOUT_S = 120.0

Done = tuple[str, Any, float, str]  # key, value, seconds, worker
Called = tuple[Any, float, str]  # what worker.call returns: value, seconds, worker


@dataclass(frozen=True)
class Task:
    """One task of a sweep: ``fn(*args)``, known by `key` (unique within the sweep)."""

    key: str
    args: tuple[Any, ...] = ()


class SweepError(RuntimeError):
    """A sweep could not finish: a task failed, or workers kept dying."""


def parse_executor(spec: str) -> tuple[str, str | None]:
    """``("serial" | "local" | "dask", address or None)`` from an ``--executor`` value."""
    if spec in ("serial", "local", "dask"):
        return spec, None
    if spec.startswith("dask:") and len(spec) > len("dask:"):
        return "dask", spec[len("dask:") :]
    raise ValueError(f"executor must be 'local', 'dask', 'dask:ADDRESS' or 'serial', got {spec!r}")


@dataclass
class Backend:
    """Runs tasks; :attr:`lost` says which workers died while running them."""

    lost: list[str] = field(default_factory=list)

    def check_paths(self, paths: Sequence[str]) -> None:
        """Raise FileNotFoundError naming the worker and the `paths` it cannot see."""
        missing = worker.missing_paths(paths)
        if missing:
            raise FileNotFoundError(f"{worker.worker_name()} cannot see {missing}")

    def run(self, fn: Callable[..., Any], tasks: Sequence[Task], version: str) -> Iterator[Done]:
        raise NotImplementedError

    def close(self) -> None:
        """Stop the workers this backend started."""


class Serial(Backend):
    """In this process, one task after another, with its own thread settings (for debugging,
    and for ``--viz rerun``, whose recording lives in this process)."""

    def run(self, fn: Callable[..., Any], tasks: Sequence[Task], version: str) -> Iterator[Done]:
        for task in tasks:
            t0 = time.perf_counter()
            try:
                value = fn(*task.args)
            except Exception as exc:
                raise SweepError(f"task {task.key} failed: {type(exc).__name__}: {exc}") from exc
            yield task.key, value, time.perf_counter() - t0, worker.worker_name()


@contextlib.contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    """`values` in os.environ for the block, so that processes spawned in it inherit them;
    the previous values come back after."""
    before = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _terminate(pool: ProcessPoolExecutor) -> None:
    # A failed sweep should not wait for the trials still running on the other workers.
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


@dataclass
class LocalPool(Backend):
    """A pool of `workers` spawned processes on this machine, one thread each.

    The worker processes inherit :data:`~artreg.sweep.worker.SINGLE_THREAD_ENV` from their
    start (every library reads it as it loads, numpy included), as a worker started with
    ``OMP_NUM_THREADS=1 ...`` would.
    """

    workers: int = 1

    def run(self, fn: Callable[..., Any], tasks: Sequence[Task], version: str) -> Iterator[Done]:
        pending = list(tasks)
        restarts = 0
        with _environment(worker.SINGLE_THREAD_ENV):
            while pending:
                pool = ProcessPoolExecutor(
                    max_workers=min(self.workers, len(pending)),
                    mp_context=multiprocessing.get_context("spawn"),
                )
                finished: set[str] = set()
                ok = False
                try:
                    futures: dict[Future[Called], Task] = {
                        pool.submit(worker.call, fn, t.args, version): t for t in pending
                    }
                    running = set(futures)
                    while running:
                        done, running = wait(running, return_when=FIRST_COMPLETED)
                        for fut in done:
                            task = futures[fut]
                            value, seconds, name = _result(fut, task)
                            finished.add(task.key)
                            yield task.key, value, seconds, name
                    ok = True
                except BrokenProcessPool:
                    pending = [t for t in pending if t.key not in finished]
                    restarts += 1
                    lost = (
                        f"a worker process of the local pool died with {len(pending)} tasks "
                        f"unfinished ({', '.join(t.key for t in pending[:4])}"
                        f"{', ...' if len(pending) > 4 else ''})"
                    )
                    self.lost.append(lost)
                    if restarts > RESTARTS:
                        raise SweepError(
                            f"{lost}; the pool was restarted {RESTARTS} times already: giving up "
                            "(a task that kills its worker every time? --resume runs the rest)"
                        ) from None
                    log.warning(
                        "%s: a new pool runs them (restart %d of %d)", lost, restarts, RESTARTS
                    )
                    continue
                finally:
                    if ok:
                        pool.shutdown(wait=True)
                    else:
                        _terminate(pool)
                pending = []


def _result(fut: Future[Called], task: Task) -> Called:
    try:
        return fut.result()
    except worker.TaskFailed as exc:
        raise SweepError(f"task {task.key} failed {exc}") from exc


class DaskCluster(Backend):
    """A Dask cluster: the scheduler at `address`, or a :class:`distributed.LocalCluster` of
    `workers` processes (one thread each) when `address` is None.

    Every worker gets :class:`~artreg.sweep.plugin.SweepWorkerPlugin` (one-thread
    environment, the client's artreg version, one task at a time). With an address, the
    sweep waits until `workers` workers have joined.
    """

    def __init__(self, address: str | None, workers: int = 1) -> None:
        super().__init__()
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise ValueError(
                "executor 'dask' needs the dask extra: pip install 'artreg[dask]'"
            ) from exc
        from artreg import __version__
        from artreg.sweep.plugin import SweepWorkerPlugin

        self.cluster: Any = None
        if address is None:
            self.cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                env=dict(worker.SINGLE_THREAD_ENV),
            )
            self.client = Client(self.cluster)
            self.where = "a local Dask cluster"
        else:
            try:
                self.client = Client(address, timeout=CONNECT_TIMEOUT_S)
            except OSError as exc:
                raise ConnectionError(
                    f"no Dask scheduler answers at {address} ({exc}): start one with "
                    "`dask scheduler` and pass its address (docs/sweeps.md)"
                ) from exc
            self.where = f"the Dask scheduler at {address}"
            try:
                self.client.wait_for_workers(workers, timeout=WORKERS_TIMEOUT_S)
            except TimeoutError as exc:
                have = len(self.client.scheduler_info()["workers"])
                self.client.close()
                raise TimeoutError(
                    f"{self.where} has {have} workers after {WORKERS_TIMEOUT_S:g} s; "
                    f"--workers {workers} waits for {workers}"
                ) from exc
        self._keys: dict[str, str] = {}  # Dask key -> task key
        try:
            self.client.register_plugin(SweepWorkerPlugin(__version__), name=PLUGIN)
        except Exception as exc:
            self.close()
            if isinstance(exc, worker.WorkerMismatch):
                raise
            raise worker.WorkerMismatch(
                f"setting up the workers of {self.where} failed ({type(exc).__name__}: {exc}); "
                f"every worker needs artreg {__version__} installed, as the client"
            ) from exc
        self.client.subscribe_topic("all", self._event)

    def _event(self, event: tuple[float, dict[str, Any]]) -> None:
        # The scheduler's "remove-worker" event names the tasks the worker was running; it
        # reruns them elsewhere unless they already took `allowed-failures` workers down.
        msg = event[1]
        if not isinstance(msg, dict) or msg.get("action") != "remove-worker":
            return
        ours = sorted(self._keys[k] for k in msg.get("processing-tasks", ()) if k in self._keys)
        if ours and not msg.get("expected"):
            lost = f"Dask worker {msg.get('worker')} died while running {', '.join(ours)}"
            self.lost.append(lost)
            log.warning("%s: the scheduler runs them again on another worker", lost)

    def check_paths(self, paths: Sequence[str]) -> None:
        if not paths:
            return
        missing = {w: m for w, m in self.client.run(worker.missing_paths, list(paths)).items() if m}
        if missing:
            where = "; ".join(f"worker {w} cannot see {m}" for w, m in sorted(missing.items()))
            raise FileNotFoundError(
                f"{where}: every worker needs the data at the same path (a shared file "
                "system, or a copy at that path), see docs/sweeps.md"
            )

    def run(self, fn: Callable[..., Any], tasks: Sequence[Task], version: str) -> Iterator[Done]:
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        token = uuid.uuid4().hex[:12]
        futures = []
        for i, t in enumerate(tasks):
            key = f"artreg-sweep-{token}-{i}"
            self._keys[key] = t.key
            # retries=0: a task that raises is deterministic, running it again would raise
            # again; a task on a worker that died is rerun by the scheduler regardless.
            futures.append(self.client.submit(worker.call, fn, t.args, version, key=key))
        try:
            for fut in as_completed(futures):
                task_key = self._keys[fut.key]
                if fut.status == "error":
                    exc = fut.exception()
                    if isinstance(exc, KilledWorker):
                        raise SweepError(
                            f"task {task_key} was running on every one of the workers that "
                            f"died under it ({exc}); the scheduler gave it up"
                        ) from exc
                    if isinstance(exc, worker.TaskFailed):
                        raise SweepError(f"task {task_key} failed {exc}") from exc
                    raise exc  # e.g. WorkerMismatch from a worker that joined late
                value, seconds, name = fut.result()
                fut.release()
                yield task_key, value, seconds, name
        finally:
            self.client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


#: The name the sweep's worker plugin is registered under (a new sweep replaces it).
PLUGIN = "artreg-sweep"


def open_backend(spec: str, workers: int = 1) -> Backend:
    """The backend of an ``--executor`` value with `workers` workers."""
    kind, address = parse_executor(spec)
    if kind == "serial":
        if workers != 1:
            raise ValueError(f"executor 'serial' runs one task at a time, got workers={workers}")
        return Serial()
    if kind == "local":
        return LocalPool(workers=workers)
    return DaskCluster(address, workers)
