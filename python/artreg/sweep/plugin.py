"""The Dask worker plugin of a sweep: every worker set up as a local pool's worker is.

Registered by the client on every worker of the cluster, present and future: it sets the
one-thread environment before any task loads Open3D or the Rust core's thread pool, and
refuses a worker that runs another artreg, several tasks at once, or already loaded Open3D
with more threads (an environment set now would come too late for it; numpy, which Dask
itself loads, is limited to one BLAS thread at run time instead).
"""

from __future__ import annotations

import os
import sys
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from artreg.sweep import worker as sweep_worker

__all__ = ["SweepWorkerPlugin"]


def _one_blas_thread(where: str) -> None:
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        raise sweep_worker.WorkerMismatch(
            f"worker {where} loaded numpy without OPENBLAS_NUM_THREADS=1: start it with "
            "a nanny (the default) or with the variables of docs/sweeps.md set"
        ) from None
    threadpool_limits(1, user_api="blas")


class SweepWorkerPlugin(WorkerPlugin):
    """Set up and check a Dask worker for a sweep run by artreg `version`."""

    def __init__(self, version: str) -> None:
        self.version = version

    def setup(self, worker: Any) -> None:
        where = str(worker.address)
        omp = os.environ.get("OMP_NUM_THREADS")
        if "open3d" in sys.modules and omp != "1":
            raise sweep_worker.WorkerMismatch(
                f"worker {where} loaded Open3D with OMP_NUM_THREADS={omp}: restart it "
                "(sweeps set one thread before a task loads Open3D)"
            )
        if os.environ.get("OPENBLAS_NUM_THREADS") != "1" and "numpy" in sys.modules:
            # Dask loads numpy as the worker starts; a nanny gives it one BLAS thread
            # (`distributed.nanny.pre-spawn-environ`), a worker started without one may not.
            _one_blas_thread(where)
        sweep_worker.set_single_thread_env()
        sweep_worker.check_worker(self.version, int(worker.state.nthreads), where)
