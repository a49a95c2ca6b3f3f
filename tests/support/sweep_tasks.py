"""Sweep tasks for the sweep tests: module-level, so spawned and Dask workers import them.

Each task leaves a file per call in a folder the test gives, so a test counts what ran
where without trusting the runner's own bookkeeping.
"""

from __future__ import annotations

import os
import time
import uuid
from pathlib import Path
from typing import Any

from artreg.sweep import SINGLE_THREAD_ENV


def _mark(calls: str, key: str) -> None:
    Path(calls, f"{key}.{uuid.uuid4().hex}").touch()


def calls_of(calls: Path, key: str) -> int:
    """How many times task `key` ran."""
    return len(list(calls.glob(f"{key}.*")))


def square(calls: str, key: str, x: float, delay: float = 0.0) -> dict[str, Any]:
    """x and x^2 after `delay` seconds (to make tasks finish out of order)."""
    _mark(calls, key)
    time.sleep(delay)
    return {"x": x, "squared": x * x, "tuple": (x, -x)}


def fail_unless(calls: str, key: str, flag: str) -> int:
    """Raises until the file `flag` exists."""
    _mark(calls, key)
    if not Path(flag).exists():
        raise ValueError(f"no {flag} yet")
    return len(key)


def die_once(calls: str, key: str, marker: str) -> str:
    """Kills its worker process the first time it runs (`marker` not yet there)."""
    _mark(calls, key)
    if not os.path.exists(marker):
        Path(marker).touch()
        os._exit(17)  # as a segfault or the OOM killer would: no exception, no cleanup
    return key


def threads() -> dict[str, Any]:
    """The thread settings this worker runs with: its environment and numpy's BLAS."""
    from threadpoolctl import threadpool_info

    blas = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
    return {"env": {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}, "blas_threads": blas}
