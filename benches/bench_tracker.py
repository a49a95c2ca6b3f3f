"""The ArtReg tracker against a NumPy/SciPy reference, Open3D ICP and probreg FilterReg.

Usage: .venv/bin/python benches/bench_tracker.py [--seeds 8] [--frames 40]
       [--part all|accuracy|speed|multi] [--scenario default|hard|fast|clutter] [--repeat 200]
       [--methods artreg,ICP] [--model-points 500] [--part calls --calls icp:20]
       [--stat median|min]

Prints markdown tables (pasted into BENCHMARKS.md, section "Tracker"):

* accuracy: every method on identical seeded frames (tests/support/scenes.py: box, cylinder and
  L-shaped prism; one view with hidden-point removal, 1000 points, 1 mm noise along the ray,
  10% outliers within 10 cm, 2 mm and ~0.015 rad of motion per frame); mean and final ADI and
  translation error against ground truth, and the median CPU time per frame (this thread;
  every library is held to one thread); artreg with its default (quadric) measurement, point
  (paper eq. 12, the default before issue 24) and plane; ``--methods`` keeps the methods
  whose names contain one of the words, and ``--model-points`` sets the model size (the
  scenes' default is 2000);
* speed: the default update on a moving box at Q = |O| = 2000 beside 3 iterations always, 1
  iteration, the old point default and Open3D point-to-plane ICP on the same frames; then
  artreg's update time against Q (one iteration, model of 2000 points, grid and kd-tree, the
  default, point and plane measurement, static box), the Python call overhead, and the NumPy
  reference, Open3D ICP and FilterReg on the same Q = 2000 cloud (the 13 x Q searches alone
  are timed in Rust: ``cargo bench -p artreg-core --bench tracker_cpu``);
* multi: 7 parts x 2000 points with MultiTracker at the default config on 1 and 2 threads
  (separate processes, since rayon's pool size is fixed at start-up), every part moving or
  every part at rest;
* calls: N calls of one method and nothing printed, for instruction counts under valgrind
  (``VS_ICP=1 benches/callgrind_tracker.sh``).

Baseline settings (tuned on these frames, same gate as artreg):
* Open3D point-to-plane ICP: source = scene points, target = model points (model frame,
  normals from 20 nearest neighbours computed once), initial guess the previous estimate,
  max correspondence distance 2 cm, at most 30 iterations, relative fitness/RMSE 1e-6.
* probreg FilterReg (rigid, point-to-point): source = scene mapped into the model frame by
  the previous estimate, target = model, sigma2 = (1 cm)^2 updated each EM step (min
  (1 mm)^2), outlier weight w = 0.1, at most 50 iterations, tol 1e-4 (chosen over 22 settings
  and both directions on one seeded box run: 0.5 mm ADI against 1-14 mm for the others).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

# One thread for every library, so that per-thread CPU time is each method's whole cost.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from artreg import MultiTracker, Tracker, TrackerConfig  # noqa: E402
from support import reference_ukf as ref  # noqa: E402
from support import scenes  # noqa: E402

SHAPES = ["box", "cylinder", "l_shape"]


def init_pose(sc: scenes.Scene, seed: int) -> np.ndarray:
    rng = np.random.default_rng(10_000 + seed)
    return sc.poses[0] @ ref.exp(rng.normal(0, [0.003] * 3 + [0.02] * 3))


Step = Callable[[np.ndarray], np.ndarray]


def artreg_method(
    iterations: int,
    measurement: str = TrackerConfig.measurement,
    step_tolerance: float = TrackerConfig.step_tolerance,
) -> Callable[[scenes.Scene, np.ndarray], Step]:
    cfg = TrackerConfig(
        iterations=iterations, measurement=measurement, step_tolerance=step_tolerance
    )

    def make(sc: scenes.Scene, T0: np.ndarray) -> Step:
        trk = Tracker(sc.model, T0, cfg)
        return lambda cloud: trk.update(cloud).world_T_part

    return make


def reference_method(iterations: int) -> Callable[[scenes.Scene, np.ndarray], Step]:
    def make(sc: scenes.Scene, T0: np.ndarray) -> Step:
        cfg = TrackerConfig()
        rt = ref.ReferenceTracker(
            sc.model,
            T0,
            cfg.initial_covariance(),
            cfg.process_covariance(),
            iterations=iterations,
            measurement=cfg.measurement,
        )
        return lambda cloud: rt.update(cloud)[0]

    return make


def icp_method(sc: scenes.Scene, T0: np.ndarray) -> Step:
    import open3d as o3d

    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sc.model))
    target.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(20))
    target.orient_normals_towards_camera_location(np.zeros(3) + 10.0)
    est = o3d.pipelines.registration.TransformationEstimationPointToPlane()
    crit = o3d.pipelines.registration.ICPConvergenceCriteria(1e-6, 1e-6, 30)
    state = {"T": T0}

    def step(cloud: np.ndarray) -> np.ndarray:
        source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud))
        res = o3d.pipelines.registration.registration_icp(
            source, target, 0.02, ref.inv(state["T"]), est, crit
        )
        state["T"] = ref.inv(np.asarray(res.transformation))
        return state["T"]

    return step


def filterreg_method(sc: scenes.Scene, T0: np.ndarray) -> Step:
    from probreg import filterreg

    state = {"T": T0}

    def step(cloud: np.ndarray) -> np.ndarray:
        # Scene into the model frame at the previous estimate, registered onto the model (the
        # other direction, model onto a partial scene, was 10x less accurate here).
        src = scenes.transform(ref.inv(state["T"]), cloud)
        res = filterreg.registration_filterreg(
            src,
            sc.model,
            sigma2=1e-4,
            update_sigma2=True,
            w=0.1,
            maxiter=50,
            tol=1e-4,
            min_sigma2=1e-6,
        )
        D = np.eye(4)
        D[:3, :3] = res.transformation.rot
        D[:3, 3] = res.transformation.t
        state["T"] = state["T"] @ ref.inv(D)
        return state["T"]

    return step


METHODS: dict[str, Callable[[scenes.Scene, np.ndarray], Step]] = {
    "artreg (default: at most 3 iterations, step tolerance 0.1 mm)": artreg_method(3),
    "artreg (3 iterations always)": artreg_method(3, step_tolerance=0.0),
    "artreg (1 iteration)": artreg_method(1),
    "artreg point (3 iterations, the default before issue 24)": artreg_method(
        3, "point", step_tolerance=0.0
    ),
    "artreg plane (3 iterations)": artreg_method(3, "plane", step_tolerance=0.0),
    "artreg plane (1 iteration)": artreg_method(1, "plane"),
    "NumPy reference (3 iterations)": reference_method(3),
    "Open3D ICP point-to-plane": icp_method,
    "probreg FilterReg": filterreg_method,
}


SCENARIOS = {
    # name: (step m/frame, turn rad/frame, outlier fraction)
    "default": (0.002, 0.015, 0.1),
    "hard": (0.005, 0.04, 0.3),
    "fast": (0.008, 0.06, 0.1),
    "clutter": (0.002, 0.015, 0.5),
}


def accuracy(
    seeds: int,
    frames: int,
    scenario: str = "default",
    methods: str = "",
    model_points: int = 0,
    first_seed: int = 0,
) -> None:
    speed_m, turn, outliers = SCENARIOS[scenario]
    chosen = {
        m: f
        for m, f in METHODS.items()
        if not methods or any(w.strip() in m for w in methods.split(","))
    }
    rows: dict[str, dict[str, list[float]]] = {
        m: {"adi": [], "final": [], "terr": [], "time": []} for m in chosen
    }
    extra = {"model_points": model_points} if model_points else {}
    for shape in SHAPES:
        for seed in range(first_seed, first_seed + seeds):
            sc = scenes.make_scene(seed, shape, frames=frames, step=speed_m, turn=turn, **extra)
            clouds = [sc.view(k, outliers=outliers) for k in range(frames)]
            T0 = init_pose(sc, seed)
            for name, make in chosen.items():
                step = make(sc, T0)
                adis = []
                for k in range(1, frames):
                    t = time.thread_time()
                    T = step(clouds[k])
                    rows[name]["time"].append(time.thread_time() - t)
                    adis.append(scenes.adi(sc.model, sc.poses[k], T))
                    rows[name]["terr"].append(scenes.translation_error(sc.poses[k], T))
                rows[name]["adi"].append(float(np.mean(adis)))
                rows[name]["final"].append(adis[-1])
    print(
        f"\n### Accuracy ({scenario}: {speed_m * 1e3:g} mm and {turn:g} rad per frame, "
        f"{outliers:.0%} outliers): {len(SHAPES)} shapes x {seeds} seeds "
        f"({first_seed}-{first_seed + seeds - 1}) x {frames - 1} frames"
        f"{f', models of {model_points} points' if model_points else ''}\n"
    )
    print(
        "| method | mean ADI (mm) | final ADI, median / worst (mm) | mean transl. error (mm) "
        "| time per frame, median (ms) |"
    )
    print("|---|---:|---:|---:|---:|")
    for name, r in rows.items():
        print(
            f"| {name} | {1e3 * np.mean(r['adi']):.2f} | "
            f"{1e3 * np.median(r['final']):.2f} / {1e3 * np.max(r['final']):.2f} | "
            f"{1e3 * np.mean(r['terr']):.2f} | {1e3 * statistics.median(r['time']):.2f} |"
        )


# The statistic of `timed` (``--stat``): the median, or the minimum, which on a loaded machine
# (calls preempted, caches shared with other jobs) is the closer estimate of a quiet one.
STAT: dict[str, Callable[[list[float]], float]] = {"median": statistics.median, "min": min}
stat = "median"


def timed(
    fn: Callable[[], object], repeat: int, clock: Callable[[], float] = time.thread_time
) -> float:
    """Median (or, with ``--stat min``, least) time of a call, by default this thread's CPU time.

    The machine is shared (load ~5 per core), so wall time would measure the other jobs;
    artreg's single-part update runs in the calling thread (the GIL is released, no thread is
    spawned), so its CPU time is its cost."""
    fn()
    ts = []
    for _ in range(repeat):
        t = clock()
        fn()
        ts.append(clock() - t)
    return STAT[stat](ts)


def speed(repeat: int) -> None:
    sc = scenes.make_scene(0, "box", frames=2, model_points=2000)
    big = np.vstack([sc.view(0, n=1000, outliers=0.0) for _ in range(12)])
    print("\n### One update (one iteration), model of 2000 points, static box\n")
    print(
        "| Q | grid (ms) | kd-tree (ms) | grid, point (ms) | grid, plane (ms) "
        "| grid, per point (us) |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    default = TrackerConfig.measurement
    for q in [500, 1000, 2000, 5000, 10000]:
        cloud = big[:q]
        out = []
        for search, measurement in [
            ("grid", default),
            ("kdtree", default),
            ("grid", "point"),
            ("grid", "plane"),
        ]:
            cfg = TrackerConfig(iterations=1, search=search, measurement=measurement)
            trk = Tracker(sc.model, sc.poses[0], cfg)
            out.append(timed(lambda trk=trk, cloud=cloud: trk.update(cloud), repeat))
        times = " | ".join(f"{1e3 * t:.3f}" for t in out)
        print(f"| {q} | {times} | {1e6 * out[0] / q:.3f} |")
    cloud = big[:2000]
    trk = Tracker(sc.model, sc.poses[0], TrackerConfig(iterations=1))
    t_update = timed(lambda: trk.update(cloud), repeat)
    # The overhead of the Python layer, bounded from above by a call whose core work is nearly
    # nil: a lost track whose points are all far from its model (the core only runs a bounding
    # box test per point), with the same Q = 2000 arrays in and the same estimate out.
    lost = Tracker(sc.model, sc.poses[0], TrackerConfig(iterations=1, lost_after=1))
    far = cloud + 10.0
    lost.update(far)
    assert lost.lost
    t_lost = timed(lambda: lost.update(far), repeat)
    rt = ref.ReferenceTracker(
        sc.model,
        sc.poses[0],
        TrackerConfig().initial_covariance(),
        TrackerConfig().process_covariance(),
        iterations=1,
        measurement=default,
    )
    t_ref = timed(lambda: rt.update(cloud), max(3, repeat // 10))
    # The peers on the same cloud, as in the accuracy table (each iterates to convergence from
    # the previous estimate; here from the truth, their cheapest case).
    peers = {}
    for name, make in (("Open3D ICP", icp_method), ("probreg FilterReg", filterreg_method)):
        step = make(sc, sc.poses[0])
        peers[name] = timed(lambda step=step: step(cloud), max(3, repeat // 10))
    # The 13 x Q searches alone are timed in Rust, with the tracker's own index:
    # `cargo bench -p artreg-core --bench tracker_cpu`.
    print(
        f"\nQ = |O| = 2000, static box: artreg update {1e3 * t_update:.3f} ms (1 iteration); "
        f"NumPy reference {1e3 * t_ref:.2f} ms "
        f"(1 iteration, {t_ref / t_update:.1f}x the update)"
        + "".join(f"; {name} {1e3 * t:.2f} ms ({t / t_update:.1f}x)" for name, t in peers.items())
        + "."
    )
    print(
        f"Python layer (upper bound, a lost-track call with the same arrays): "
        f"{1e6 * t_lost:.1f} us = {100 * t_lost / t_update:.1f}% of the update."
    )


def moving_speed(repeat: int) -> None:
    """The update at the settings people run, on a moving part: Q = |O| = 2000 (box, one view
    of 2000 points a frame, 1 mm noise, 10 % outliers, the accuracy benchmark's default
    motion), each method stepping through the frames back and forth (the random walk has no
    velocity, so the turn-around is one more frame), the median time of a call."""
    frames = 40
    sc = scenes.make_scene(0, "box", frames=frames, model_points=2000)
    clouds = [sc.view(k, n=2000) for k in range(frames)]
    order = [*range(frames), *range(frames - 2, 0, -1)]
    methods = {
        "artreg, default (at most 3 iterations)": artreg_method(3),
        "artreg, 3 iterations always": artreg_method(3, step_tolerance=0.0),
        "artreg, 1 iteration": artreg_method(1),
        "artreg, point rows, 3 iterations (the default before issue 24)": artreg_method(
            3, "point", step_tolerance=0.0
        ),
        "Open3D point-to-plane ICP (from the previous estimate)": icp_method,
    }
    times = {}
    for name, make in methods.items():
        step = make(sc, sc.poses[0])
        state = {"k": 0}

        def call(step: Step = step, state: dict[str, int] = state) -> None:
            step(clouds[order[state["k"] % len(order)]])
            state["k"] += 1

        for _ in range(len(order)):  # onto the track first
            call()
        times[name] = timed(call, repeat)
    base = times["artreg, default (at most 3 iterations)"]
    print(f"\n### The default update on a moving box, Q = |O| = 2000 ({stat} of {repeat} calls)\n")
    print("| method | time per frame (ms) | / artreg default |")
    print("|---|---:|---:|")
    for name, t in times.items():
        print(f"| {name} | {1e3 * t:.3f} | {t / base:.2f}x |")


def calls(method: str, n: int) -> None:
    """``n`` calls of one method on the speed part's Q = 2000 cloud (for instruction counts
    under valgrind, ``benches/callgrind_tracker.sh`` with ``VS_ICP=1``): ``icp`` (Open3D
    point-to-plane, from the truth, as in the speed table) or an artreg update with one
    iteration with the ``default`` measurement or the one named (``point``, ``plane``, ...)."""
    sc = scenes.make_scene(0, "box", frames=2, model_points=2000)
    cloud = np.vstack([sc.view(0, n=1000, outliers=0.0) for _ in range(12)])[:2000]
    if method == "icp":
        step = icp_method(sc, sc.poses[0])
    else:
        m = TrackerConfig.measurement if method == "default" else method
        trk = Tracker(sc.model, sc.poses[0], TrackerConfig(iterations=1, measurement=m))
        step = trk.update
    for _ in range(n):
        step(cloud)


def multi_worker(threads: int, repeat: int, motion: str) -> tuple[float, float]:
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).resolve().parent)!r}); "
        f"import bench_tracker as b; print(*b.multi_time({repeat}, {motion!r}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    wall, cpu = out.stdout.strip().splitlines()[-1].split()
    return float(wall), float(cpu)


MULTI_FRAMES = 40


def multi_time(repeat: int, motion: str = "moving") -> tuple[float, float]:
    """Wall time per frame (median) and CPU time per frame of the whole process (all threads)
    of a MultiTracker at the default config: 7 boxes of 2000 model points, 2000 scene points
    each, every part moving as in the accuracy benchmark (2 mm and 0.015 rad a frame, back and
    forth over MULTI_FRAMES frames: the random walk has no velocity, so the turn-around is one
    more frame) or every part at rest."""
    parts = []
    frames = []
    for i in range(7):
        start = scenes.pose([0.0, 0.0, 0.3 * i], [0.25 * i, 0.0, 0.5])
        sc = scenes.make_scene(i, "box", frames=MULTI_FRAMES, model_points=2000, start=start)
        parts.append(Tracker(sc.model, sc.poses[0], TrackerConfig()))
        ks = range(MULTI_FRAMES) if motion == "moving" else [0] * MULTI_FRAMES
        frames.append([np.vstack([sc.view(k, n=1000, outliers=0.1) for _ in range(2)]) for k in ks])
    order = [*range(MULTI_FRAMES), *range(MULTI_FRAMES - 2, 0, -1)]
    mt = MultiTracker(parts)
    state = {"k": 0}

    def step() -> None:
        k = order[state["k"] % len(order)]
        state["k"] += 1
        mt.update([f[k] for f in frames])

    for _ in range(len(order)):  # settle on the track first
        step()
    # Wall time: the point is the parallel speed-up; run it on a quiet machine to read it.
    wall = timed(step, repeat, clock=time.perf_counter)
    t = time.process_time()
    for _ in range(repeat):
        step()
    return wall, (time.process_time() - t) / repeat


def multi(repeat: int) -> None:
    print(
        "\n### MultiTracker: 7 parts x 2000 model points, ~2000 scene points each (10 % "
        "outliers), default config\n"
    )
    print("| parts | threads | wall per frame (ms) | rate (Hz) | CPU per frame, all threads (ms) |")
    print("|---|---:|---:|---:|---:|")
    for motion in ("moving", "at rest"):
        for n in (1, 2):
            wall, cpu = multi_worker(n, repeat, motion)
            print(f"| {motion} | {n} | {1e3 * wall:.2f} | {1 / wall:.0f} | {1e3 * cpu:.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument(
        "--stat", choices=sorted(STAT), default="median", help="statistic of the timed calls"
    )
    ap.add_argument("--part", choices=["all", "accuracy", "speed", "multi", "calls"], default="all")
    ap.add_argument(
        "--calls",
        default="icp:1",
        help="--part calls: METHOD:N, METHOD icp, default or a measurement",
    )
    ap.add_argument("--scenario", choices=sorted(SCENARIOS), default="default")
    ap.add_argument(
        "--methods", default="", help="comma-separated substrings of method names (default all)"
    )
    ap.add_argument(
        "--model-points", type=int, default=0, help="model size (default: the scene generator's)"
    )
    ap.add_argument(
        "--first-seed",
        type=int,
        default=0,
        help="accuracy: the first seed (below 10000 development, artreg.splits)",
    )
    ap.add_argument(
        "--step-tolerances",
        default="",
        help="accuracy: also artreg at these step tolerances (m, comma-separated; the sweep "
        "that chose the default)",
    )
    args = ap.parse_args()
    for tol in filter(None, args.step_tolerances.split(",")):
        METHODS[f"artreg (at most 3 iterations, step tolerance {float(tol) * 1e3:g} mm)"] = (
            artreg_method(3, step_tolerance=float(tol))
        )
    global stat
    stat = args.stat
    if args.part == "calls":
        method, n = args.calls.split(":")
        calls(method, int(n))
        return
    print(
        f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"NumPy {np.__version__}; times: {stat} of the calls"
    )
    if args.part in ("all", "speed"):
        moving_speed(args.repeat)
        speed(args.repeat)
    if args.part in ("all", "multi"):
        multi(args.repeat)
    if args.part in ("all", "accuracy"):
        accuracy(
            args.seeds, args.frames, args.scenario, args.methods, args.model_points, args.first_seed
        )


if __name__ == "__main__":
    main()
