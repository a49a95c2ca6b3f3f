"""Scaling sweeps of the tracker: update time against the scene size Q and the model size |O|,
and the exact grid's memory and build time against |O|, as PNGs and one JSON.

Usage: .venv/bin/python benches/bench_scaling.py [--out docs/figures] [--repeat 30]

Data: the tracker benchmark's box (12 x 8 x 5 cm, ``tests/support/scenes.py``, seed 0) moving
as in its default scenario (2 mm and 0.015 rad a frame); each frame one view of Q points with
1 mm noise and 10 % outliers; the model |O| points on the whole surface. The update runs at
``TrackerConfig()`` (at most 3 iterations, quadric rows, grid of 5 mm cells) and at one
iteration, stepping through 40 frames back and forth (the random walk has no velocity, so the
turn-around is one more frame; 8 frames for Q above 10 000, whose views take seconds to
make); a figure is the median of the calls' CPU time in this thread
(the update runs in the calling thread). Build: ``Tracker(...)`` construction (grid, kd-tree
and the model's quadric patches) and the grid alone (``_core.ModelIndex(points, "grid", 0.005,
margin=gate)``), with its heap bytes (``nbytes``: points, kd-tree and grid).

Writes ``scaling_q.png``, ``scaling_model.png`` and ``scaling.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from artreg import Tracker, TrackerConfig, _core  # noqa: E402
from support import scenes  # noqa: E402

FRAMES = 40
Q_SIZES = [500, 1000, 2000, 5000, 10_000, 20_000, 50_000, 100_000]
MODEL_SIZES = [500, 1000, 2000, 5000, 10_000, 20_000, 50_000, 100_000, 200_000]
CONFIGS = {
    "default (at most 3 iterations)": TrackerConfig(),
    "1 iteration": TrackerConfig(iterations=1),
}


def frames(model_points: int, q: int) -> tuple[scenes.Scene, list]:
    """The scene and its clouds, each frame's view made once for every config (the views of
    the largest Q take seconds each: fewer frames there, the motion the same)."""
    key = (model_points, q)
    if key not in _FRAMES:
        n = FRAMES if q <= 10_000 else 8
        sc = scenes.make_scene(0, "box", frames=n, model_points=model_points)
        _FRAMES.clear()  # one size at a time (100k-point frames are large)
        _FRAMES[key] = (sc, [sc.view(k, n=q) for k in range(n)])
    return _FRAMES[key]


_FRAMES: dict[tuple[int, int], tuple[scenes.Scene, list]] = {}


def update_time(model_points: int, q: int, config: TrackerConfig, repeat: int) -> float:
    """Median CPU time (s) of an update on the moving box at these sizes."""
    sc, clouds = frames(model_points, q)
    order = [*range(len(clouds)), *range(len(clouds) - 2, 0, -1)]
    trk = Tracker(sc.model, sc.poses[0], config)
    for k in order:  # onto the track first
        trk.update(clouds[k])
    times = []
    for i in range(repeat):
        cloud = clouds[order[i % len(order)]]
        t = time.thread_time()
        trk.update(cloud)
        times.append(time.thread_time() - t)
    return statistics.median(times)


def build(model_points: int) -> dict[str, float]:
    sc = scenes.make_scene(0, "box", frames=2, model_points=model_points)
    t = time.perf_counter()
    Tracker(sc.model, sc.poses[0], TrackerConfig())
    tracker_s = time.perf_counter() - t
    t = time.perf_counter()
    index = _core.ModelIndex(sc.model, "grid", 0.005, TrackerConfig().gate)
    grid_s = time.perf_counter() - t
    return {"tracker_build_s": tracker_s, "grid_build_s": grid_s, "index_bytes": index.nbytes}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        from tqdm import tqdm
    except ImportError:  # a plain loop without the extra
        tqdm = None
    jobs = [("q", q, name) for q in Q_SIZES for name in CONFIGS]
    jobs += [("model", m, name) for m in MODEL_SIZES for name in CONFIGS]
    jobs += [("build", m, "") for m in MODEL_SIZES]
    results: dict[str, dict[str, list[float]]] = {"q": {}, "model": {}}
    builds: list[dict[str, float]] = []
    load = os.getloadavg()[0]
    for kind, size, name in tqdm(jobs, desc="sweep") if tqdm else jobs:
        if kind == "q":
            t = update_time(2000, size, CONFIGS[name], args.repeat)
            results["q"].setdefault(name, []).append(t)
        elif kind == "model":
            t = update_time(size, 2000, CONFIGS[name], args.repeat)
            results["model"].setdefault(name, []).append(t)
        else:
            builds.append({"model_points": size, **build(size)})
    args.out.mkdir(parents=True, exist_ok=True)
    conditions = (
        f"{platform.machine()}, {os.cpu_count()} cores, 1-min load {load:.1f} at start, "
        f"Python {platform.python_version()}, one thread"
    )
    (args.out / "scaling.json").write_text(
        json.dumps(
            {
                "conditions": conditions,
                "q_sizes": Q_SIZES,
                "model_sizes": MODEL_SIZES,
                "update_s_vs_q": results["q"],
                "update_s_vs_model": results["model"],
                "builds": builds,
            },
            indent=2,
        )
    )
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, ts in results["q"].items():
        ax.loglog(Q_SIZES, [1e3 * t for t in ts], "o-", label=name)
    ax.set_xlabel("scene points Q")
    ax.set_ylabel("update time (ms, median CPU)")
    ax.set_title("Tracker update against Q (|O| = 2000, moving box)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.text(0.01, 0.01, conditions, fontsize=6)
    fig.tight_layout()
    fig.savefig(args.out / "scaling_q.png", dpi=120)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for name, ts in results["model"].items():
        a1.loglog(MODEL_SIZES, [1e3 * t for t in ts], "o-", label=f"update, {name}")
    a1.loglog(
        MODEL_SIZES, [1e3 * b["tracker_build_s"] for b in builds], "s--", label="Tracker build"
    )
    a1.loglog(MODEL_SIZES, [1e3 * b["grid_build_s"] for b in builds], "^--", label="grid build")
    a1.set_xlabel("model points |O|")
    a1.set_ylabel("time (ms)")
    a1.set_title("Update (Q = 2000) and build against |O|")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=7)
    a2.loglog(MODEL_SIZES, [b["index_bytes"] / 2**20 for b in builds], "o-")
    a2.set_xlabel("model points |O|")
    a2.set_ylabel("index memory (MiB)")
    a2.set_title("Grid index memory (5 mm cells, 2 cm margin)")
    a2.grid(True, which="both", alpha=0.3)
    fig.text(0.01, 0.01, conditions, fontsize=6)
    fig.tight_layout()
    fig.savefig(args.out / "scaling_model.png", dpi=120)
    print(f"wrote {args.out}/scaling_q.png, scaling_model.png, scaling.json ({conditions})")
    for name, ts in results["q"].items():
        print(
            name,
            "vs Q:",
            ", ".join(f"{q}: {1e3 * t:.2f} ms" for q, t in zip(Q_SIZES, ts, strict=True)),
        )
    for name, ts in results["model"].items():
        print(
            name,
            "vs |O|:",
            ", ".join(f"{m}: {1e3 * t:.2f}" for m, t in zip(MODEL_SIZES, ts, strict=True)),
        )
    for b in builds:
        print(
            f"|O| {b['model_points']}: Tracker build {b['tracker_build_s']:.3f} s, grid "
            f"{b['grid_build_s']:.3f} s, index {b['index_bytes'] / 2**20:.1f} MiB"
        )


if __name__ == "__main__":
    main()
