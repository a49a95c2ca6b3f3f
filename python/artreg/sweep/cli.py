"""The sweep options every batch command takes: ``--executor``, ``--workers``, ``--resume``."""

from __future__ import annotations

import argparse
from typing import Any

from artreg.sweep.backends import SweepError, parse_executor
from artreg.sweep.journal import JournalError
from artreg.sweep.worker import WorkerMismatch

__all__ = ["JOURNAL", "SWEEP_ERRORS", "add_sweep_arguments", "sweep_options"]

#: The journal's file name in a command's ``--out`` folder.
JOURNAL = "sweep.jsonl"
#: What a sweep raises for a reason its user can act on (a failed trial, a worker of another
#: artreg, a journal of another sweep, no scheduler, data a worker cannot see): a command
#: prints the message, which names the task, worker or file, instead of a traceback.
SWEEP_ERRORS = (
    SweepError,
    WorkerMismatch,
    JournalError,
    ConnectionError,
    TimeoutError,
    FileNotFoundError,
)


def _executor(value: str) -> str:
    try:
        parse_executor(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def _workers(value: str) -> int:
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value!r}")
    return n


def add_sweep_arguments(parser: argparse.ArgumentParser, workers_default: str = "1") -> None:
    """Add ``--executor``, ``--workers`` and ``--resume`` to a batch command's parser.

    `workers_default` only words the help; the option itself defaults to None.
    """
    g = parser.add_argument_group("sweep (docs/sweeps.md)")
    g.add_argument(
        "--executor",
        type=_executor,
        default="local",
        help="local (a process pool), dask (a local Dask cluster), "
        "dask:ADDRESS (a running Dask scheduler, e.g. dask:tcp://host:8786) or serial "
        "(this process, one trial after another)",
    )
    g.add_argument(
        "--workers",
        type=_workers,
        default=None,
        help=f"worker processes (default {workers_default}); with dask:ADDRESS, the sweep "
        "waits until this many workers have joined",
    )
    g.add_argument(
        "--resume",
        action="store_true",
        help=f"run only the trials not yet in --out/{JOURNAL} (the journal of a run that "
        "stopped, with the same settings)",
    )


def sweep_options(args: argparse.Namespace) -> dict[str, Any]:
    """``executor``, ``workers`` and ``resume`` for a batch runner from parsed options.

    ``--viz rerun`` records what runs in this process, so it runs the trials here (the
    ``serial`` executor); combined with other workers it raises ValueError.
    """
    n = args.workers or 1
    executor = args.executor
    from artreg.viz import parse_viz

    if parse_viz(getattr(args, "viz", "none")) is not None:
        if executor not in ("local", "serial") or n != 1:
            raise ValueError("--viz rerun records this process: use --workers 1 --executor local")
        executor = "serial"
    return {"executor": executor, "workers": n, "resume": args.resume}
