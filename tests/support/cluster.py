"""A real Dask cluster on localhost: a scheduler and workers as separate processes.

Started with the ``dask`` command line, as on a cluster (each worker under its nanny, one
thread), on free ports the scheduler picks itself (``--port 0``; the address comes back in
its scheduler file). `pythonpath` reaches the scheduler and the workers: they import the
tests' task functions from there (the scheduler unpickles the task graph).
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

STARTUP_S = 60.0


def _dask() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dask"]


def _stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@contextlib.contextmanager
def local_cluster(folder: Path, workers: int = 2, pythonpath: str = "") -> Iterator[str]:
    """Start a scheduler and `workers` workers; once all have joined, yield the scheduler's
    address; stop them."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [pythonpath, os.environ.get("PYTHONPATH", "")])),
    }
    folder.mkdir(parents=True, exist_ok=True)
    file = folder / "scheduler.json"
    common = ["--host", "127.0.0.1", "--no-dashboard"]
    procs: list[subprocess.Popen[bytes]] = []
    logs = []
    try:
        log = (folder / "scheduler.log").open("wb")
        logs.append(log)
        procs.append(
            subprocess.Popen(
                [*_dask(), "scheduler", *common, "--port", "0", "--scheduler-file", str(file)],
                env=env, stdout=log, stderr=subprocess.STDOUT,
            )
        )  # fmt: skip
        deadline = time.monotonic() + STARTUP_S
        while not (file.exists() and file.stat().st_size):
            if procs[0].poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the scheduler did not start: {folder / 'scheduler.log'}")
            time.sleep(0.1)
        time.sleep(0.2)  # the file is written in one go, but give it a moment to be closed
        address = json.loads(file.read_text())["address"]
        for i in range(workers):
            log = (folder / f"worker{i}.log").open("wb")
            logs.append(log)
            procs.append(
                subprocess.Popen(
                    [*_dask(), "worker", address, *common, "--nthreads", "1", "--name", f"w{i}",
                     "--local-directory", str(folder / f"w{i}")],
                    env=env, stdout=log, stderr=subprocess.STDOUT,
                )
            )  # fmt: skip
        from distributed import Client

        with Client(address, timeout=STARTUP_S) as client:  # up when every worker has joined
            client.wait_for_workers(workers, timeout=STARTUP_S)
        yield address
    finally:
        _stop(procs[1:])  # the workers first, so none reconnects to a scheduler going away
        _stop(procs[:1])
        for log in logs:
            log.close()
