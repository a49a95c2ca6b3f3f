"""Long run of the tracker (issue 10): 10^6 updates, covariance and memory watched throughout.

Not run in CI (minutes of CPU). One tracker follows a small box-surface model along a slow,
bounded, periodic motion; the frames mix what a control loop sees: ordinary noisy partial
frames, dropped frames (``predict`` only) and runs of clutter-only frames (the track is lost,
then found again when the part comes back). After every update the covariance must be
finite, symmetric and positive definite (a Cholesky factorisation succeeds) and its variances
bounded; the resident set size is sampled from ``/proc/self/statm`` and must stay flat after
a warm-up. The figures go to a JSON file.

Usage::

    nice -n 10 .venv/bin/python benches/long_run.py --updates 1000000 \
        --out artreg-out/long_run.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from artreg import Tracker, TrackerConfig, se3


def rss_bytes() -> int:
    """Resident set size of this process, from ``/proc/self/statm`` (pages * page size)."""
    with open("/proc/self/statm") as f:
        resident = int(f.read().split()[1])
    return resident * os.sysconf("SC_PAGE_SIZE")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def box_model(rng: np.random.Generator, n: int) -> np.ndarray:
    """`n` points on the top and front faces of a 6 x 4 x 3 cm box (part frame)."""
    top = rng.uniform([-0.03, -0.02, 0.015], [0.03, 0.02, 0.015], size=(n - n // 3, 3))
    front = rng.uniform([-0.03, -0.02, -0.015], [0.03, -0.02, 0.015], size=(n // 3, 3))
    return np.vstack([top, front])


def truth_at(k: int) -> np.ndarray:
    """A slow periodic motion: a 1 cm circle and a +-0.1 rad yaw swing every 2000 frames."""
    phase = 2 * np.pi * k / 2000.0
    xi = np.array([0.01 * np.cos(phase), 0.01 * np.sin(phase), 0.0, 0.0, 0.0, 0.1 * np.sin(phase)])
    return se3.exp(xi)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=1_000_000, help="tracker updates to run")
    ap.add_argument("--points", type=int, default=30, help="model and scene points per frame")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--samples", type=int, default=100, help="memory samples over the run")
    ap.add_argument("--out", type=Path, default=Path("artreg-out/long_run.json"))
    args = ap.parse_args(argv)
    if args.updates < 1 or args.points < 3:
        ap.error("--updates must be >= 1 and --points >= 3")

    rng = np.random.default_rng(args.seed)
    model = box_model(rng, args.points)
    config = TrackerConfig(search="kdtree")
    trk = Tracker(model, truth_at(0), config)
    # Bounds: a found track's variances stay below P0 + Q per frame it coasts; a lost track's
    # are capped (TrackerConfig.lost_*_variance) plus one frame's Q.
    q = np.diag(config.process_covariance())
    cap = np.repeat([config.lost_translation_variance, config.lost_rotation_variance], 3)
    bound = float(np.max(np.maximum(cap, np.diag(config.initial_covariance())) + q)) * 1.000001

    every = max(args.updates // args.samples, 1)
    warm = max(args.updates // 10, 1)
    rss: list[tuple[int, int]] = []
    counts = {"update": 0, "predict": 0, "clutter": 0}
    worst = {"asymmetry": 0.0, "max_variance": 0.0, "min_eigenvalue": np.inf, "max_eigenvalue": 0.0}
    failures: list[str] = []
    lost_frames = 0
    lost_episodes = 0
    reacquired = 0
    was_lost = False
    # Tracking errors of the last frames, in a fixed buffer (a growing list would itself make
    # the memory figure climb).
    errors = np.full(50_000, np.nan)
    clutter_left = 0
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    for k in range(1, args.updates + 1):
        T = truth_at(k)
        u = rng.random()
        if clutter_left == 0 and u < 0.0005:
            clutter_left = 6  # the part leaves the view for 6 frames (a knock)
        if clutter_left > 0:
            clutter_left -= 1
            scene = rng.uniform(0.3, 0.4, size=(args.points, 3))
            est = trk.update(scene)
            counts["clutter"] += 1
            P = est.covariance
        elif u < 0.01:
            trk.predict()
            counts["predict"] += 1
            P = trk.covariance
        else:
            seen = model[rng.random(len(model)) < 0.8]
            scene = se3.transform_points(T, seen) + rng.normal(0.0, 0.001, seen.shape)
            est = trk.update(scene)
            counts["update"] += 1
            P = est.covariance
            err = np.linalg.norm(est.world_T_part[:3, 3] - T[:3, 3])
            if not est.lost:
                errors[k % len(errors)] = err
        lost = trk.lost
        lost_frames += lost
        if lost and not was_lost:
            lost_episodes += 1
        if was_lost and not lost:
            reacquired += 1
        was_lost = lost
        if not np.all(np.isfinite(P)):
            failures.append(f"update {k}: covariance not finite")
            break
        asym = float(np.abs(P - P.T).max())
        worst["asymmetry"] = max(worst["asymmetry"], asym)
        worst["max_variance"] = max(worst["max_variance"], float(np.diag(P).max()))
        if k % 50 == 0 or lost:  # eigenvalues are the slow check: every 50th frame
            w = np.linalg.eigvalsh(P)
            worst["min_eigenvalue"] = min(worst["min_eigenvalue"], float(w[0]))
            worst["max_eigenvalue"] = max(worst["max_eigenvalue"], float(w[-1]))
        try:
            np.linalg.cholesky(P)
        except np.linalg.LinAlgError:
            failures.append(f"update {k}: covariance not positive definite")
            break
        if np.diag(P).max() > bound:
            failures.append(f"update {k}: variance {np.diag(P).max():.3e} above bound {bound:.3e}")
            break
        if k % every == 0 or k == args.updates:
            rss.append((k, rss_bytes()))
    wall, cpu = time.perf_counter() - t_wall, time.process_time() - t_cpu

    after = [b for k, b in rss if k >= warm]
    growth = (max(after) - after[0]) if after else 0
    result = {
        "command": " ".join(["benches/long_run.py", *(sys.argv[1:] if argv is None else argv)]),
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "updates": args.updates,
        "points": args.points,
        "seed": args.seed,
        "frames": counts,
        "wall_s": wall,
        "cpu_s": cpu,
        "cpu_us_per_frame": 1e6 * cpu / args.updates,
        "covariance": {
            "max_asymmetry": worst["asymmetry"],
            "max_variance": worst["max_variance"],
            "variance_bound": bound,
            "min_eigenvalue": worst["min_eigenvalue"],
            "max_eigenvalue": worst["max_eigenvalue"],
        },
        "lost": {"frames": lost_frames, "episodes": lost_episodes, "reacquired": reacquired},
        "tracked_error_m_last_50k_frames": {
            "mean": float(np.nanmean(errors)),
            "p99": float(np.nanquantile(errors, 0.99)),
        },
        "rss_bytes": {
            "first_after_warmup": after[0] if after else None,
            "max_after_warmup": max(after) if after else None,
            "last": rss[-1][1] if rss else None,
            "growth_after_warmup": growth,
            "samples": rss,
        },
        "failures": failures,
        "ok": not failures,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    summary = {k: v for k, v in result.items() if k not in ("rss_bytes",)}
    summary["rss_growth_after_warmup"] = growth
    print(json.dumps(summary, indent=1))
    return 0 if not failures else 1


if __name__ == "__main__":
    raise SystemExit(main())
