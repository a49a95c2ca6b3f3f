"""Sweeps: one function over many independent tasks, on a process pool or a Dask cluster.

The benchmarks (``artreg bench partnet``, ``artreg bench tracking``) and the simulated trial
batches (``artreg explore``, ``artreg control``) are sweeps: tasks that share nothing, each
a seeded trial whose result depends on its arguments alone. :func:`run_sweep` runs them
on an executor (``local``: a pool of spawned processes; ``dask[:ADDRESS]``: a Dask cluster;
``serial``: this process), shows the progress with an ETA, appends each result to a
journal as it arrives (so ``--resume`` runs only what is missing) and returns the records
in the tasks' order, so the results equal a serial run's whatever order tasks finish in.

- :mod:`.run`: :func:`run_sweep`;
- :mod:`.backends`: the executors, and what happens when a worker dies;
- :mod:`.journal`: the journal file and its resume checks;
- :mod:`.worker`: what runs on a worker (one thread per library, the version check);
- :mod:`.plugin`: the Dask worker plugin (imports ``distributed``);
- :mod:`.cli`: the ``--executor``, ``--workers`` and ``--resume`` options.

Running a sweep on a cluster: ``docs/sweeps.md``.
"""

from artreg.sweep.backends import SweepError, Task, parse_executor
from artreg.sweep.run import SweepRun, echo, run_sweep
from artreg.sweep.worker import SINGLE_THREAD_ENV, WorkerMismatch

__all__ = [
    "SINGLE_THREAD_ENV",
    "SweepError",
    "SweepRun",
    "Task",
    "WorkerMismatch",
    "echo",
    "parse_executor",
    "run_sweep",
]
