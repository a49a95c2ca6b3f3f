"""Sweep wall time: one sweep at 1 and 2 workers, on the local pool and on a Dask cluster.

Run: ``nice -n 10 .venv/bin/python benches/bench_sweep.py [--trials 8] [--repeat 3]``.
Prints a Markdown table for BENCHMARKS.md (median wall time over ``--repeat`` runs, with
the fastest and slowest) and checks that every run wrote the same ``results.json``.

The sweep is ``artreg explore --joint revolute --trials N --seed 0 --max-actions 1``: N
short exploration trials (segmentation, the tracker, one push each) in the simulator. Every
run is a fresh ``artreg`` process, timed from its start to its exit:

- local, W workers: ``--executor local --workers W``; the pool's processes start (and load
  pybullet, Open3D, artreg) inside the timed run;
- dask, W workers: ``dask scheduler`` and W ``dask worker --nthreads 1`` processes on
  localhost (tests/support/cluster.py), started and joined before the timed run, as a
  cluster would be up; ``--executor dask:ADDRESS --workers W``. A new cluster for every
  run, so the workers load artreg's modules on their first task, inside the timed run, as
  the pool's do.

CPU time is that of every process of the run: the command and its pool, or the command and
the cluster from its start to its stop (the scheduler's and the nannies' start-up
included). On a shared machine the wall time includes the wait for a core.
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from support.cluster import local_cluster

ARTREG = str(Path(sys.executable).with_name("artreg"))


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


@contextmanager
def _cluster(kind: str, workers: int, folder: Path) -> Iterator[list[str]]:
    """The ``--executor`` options of a configuration (its cluster up for the block)."""
    if kind == "local":
        yield ["--executor", "local", "--workers", str(workers)]
        return
    with local_cluster(folder, workers=workers) as address:
        yield ["--executor", f"dask:{address}", "--workers", str(workers)]


def _run(kind: str, workers: int, trials: int, root: Path, tag: str) -> tuple[float, float, Path]:
    """Wall and CPU seconds of one run of the sweep, and its output folder."""
    out = root / f"{kind}-{workers}-{tag}"
    cmd = [ARTREG, "explore", "--joint", "revolute", "--trials", str(trials), "--seed", "0"]
    cmd += ["--max-actions", "1", "--out", str(out)]
    cpu0 = _children_cpu()
    with _cluster(kind, workers, root / f"cluster-{kind}-{workers}-{tag}") as options:
        t0 = time.perf_counter()
        subprocess.run([*cmd, *options], check=True, capture_output=True)
        wall = time.perf_counter() - t0
    return wall, _children_cpu() - cpu0, out


def _load() -> str:
    return " / ".join(f"{x:.1f}" for x in os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=8, help="trials in the sweep (default 8)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (default 3)")
    args = ap.parse_args()
    configs = [("local", 1), ("local", 2), ("dask", 1), ("dask", 2)]
    times: dict[tuple[str, int], list[tuple[float, float]]] = {c: [] for c in configs}
    results: set[bytes] = set()
    load_before = _load()
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    with tempfile.TemporaryDirectory(prefix="artreg-bench-sweep-") as d:
        root = Path(d)
        for r in range(args.repeat):  # configurations interleaved: load drifts hit all alike
            for kind, workers in configs:
                wall, cpu, out = _run(kind, workers, args.trials, root, str(r))
                times[kind, workers].append((wall, cpu))
                results.add((out / "results.json").read_bytes())
                print(f"{kind} {workers}: {wall:.1f} s wall, {cpu:.1f} s CPU", file=sys.stderr)
    if len(results) != 1:
        raise SystemExit(f"the runs wrote {len(results)} different results.json files")
    base = statistics.median(w for w, _ in times["local", 1])
    print(f"explore revolute, {args.trials} trials (seeds 0-{args.trials - 1}), --max-actions 1;")
    print(f"{args.repeat} runs a configuration, started {started}; load average (1/5/15 min)")
    print(f"{load_before} before, {_load()} after; {os.cpu_count()} cores, {platform.machine()},")
    print(
        f"Python {platform.python_version()}, artreg {md.version('artreg')}, "
        f"dask {md.version('dask')}, distributed {md.version('distributed')}, "
        f"pybullet {md.version('pybullet')}, open3d {md.version('open3d')}; every run wrote "
        "the same results.json.\n"
    )
    print("| executor | workers | wall, median (min-max) | CPU, median | vs local, 1 worker |")
    print("|---|---:|---:|---:|---:|")
    for kind, workers in configs:
        walls = [w for w, _ in times[kind, workers]]
        cpu = statistics.median(c for _, c in times[kind, workers])
        med = statistics.median(walls)
        print(
            f"| {kind} | {workers} | {med:.1f} s ({min(walls):.1f}-{max(walls):.1f}) "
            f"| {cpu:.1f} s | {base / med:.2f}x |"
        )


if __name__ == "__main__":
    main()
