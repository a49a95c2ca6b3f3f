"""Benchmarks of the paper's Sec. 4.5: ``artreg bench partnet`` and ``artreg bench tracking``.

``partnet`` runs the PartNet-Mobility protocol (ADI per link against the baselines) on the
built-in generated objects or on a folder of PartNet-Mobility objects and writes
``results.json``, ``report.md`` and PNG plots into ``--out``; ``--objects development|report``
takes a split of :mod:`artreg.splits` from ``--data``, and ``--noise`` names the camera's
sensor profile (``kinect`` by default: what a real depth camera gives; ``none`` is the
paper's exact depth). ``tracking`` writes the
Table-1-like tracking tables (single, multiple and articulated objects in the simulated world).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from artreg.sweep.cli import JOURNAL, SWEEP_ERRORS, add_sweep_arguments

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``bench`` subcommands to ``parser``."""
    sub = parser.add_subparsers(dest="bench_command", metavar="BENCHMARK", required=True)
    p = sub.add_parser("partnet", help="PartNet-Mobility ADI benchmark (paper Sec. 4.5)")
    p.add_argument(
        "--objects",
        default="generated",
        help="'generated' (objects built by the benchmark), 'development' or 'report' (that "
        "split of artreg.splits, read from --data), a folder of object folders, or one "
        "object folder",
    )
    p.add_argument(
        "--data",
        type=Path,
        default=None,
        help="the PartNet-Mobility folder the development and report splits are read from "
        "(when not given: $ARTREG_PARTNET_DATA, else ../shared/data/partnet-mobility)",
    )
    p.add_argument(
        "--noise",
        choices=("none", "kinect"),
        default="kinect",
        help="the camera's sensor profile: kinect (axial noise growing with depth, lateral "
        "noise at depth edges, grazing-angle holes, flying pixels, 1 mm steps; "
        "artreg.sim.KinectNoise) or none (exact depth, the paper's protocol)",
    )
    p.add_argument(
        "--methods", default="artreg,filterreg,icp-p2p,icp-p2l,pf", help="comma-separated methods"
    )
    p.add_argument("--poses", type=int, default=10, help="joint configurations per object")
    p.add_argument(
        "--protocol",
        choices=("static", "sequence"),
        default="static",
        help="static: one frame per joint configuration, fitted from the links' poses at "
        "the joints' zero; sequence: the joints move there over several frames, tracked "
        "frame to frame on the same budget",
    )
    p.add_argument(
        "--sequence-measurement",
        choices=("quadric", "point", "plane"),
        default=None,
        help="artreg's measurement rows in the sequence protocol (TrackerConfig.measurement; "
        "default: the tracker's default)",
    )
    p.add_argument(
        "--segments",
        choices=("mask", "none"),
        default="mask",
        help="per-link segments from the sim mask, or the whole cloud",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seeds the joint configurations, noise and objects"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("artreg-out/bench/partnet"),
        help="output folder",
    )
    p.add_argument(
        "--scale", type=float, default=1.0, help="object scale (1.0: the paper's protocol)"
    )
    p.add_argument("--points", type=int, default=10000, help="model points per link")
    p.add_argument(
        "--scene-points", type=int, default=2000, help="at most this many scene points per segment"
    )
    p.add_argument("--budget", type=int, default=50, help="rounds per link per frame, every method")
    add_sweep_arguments(p, workers_default="the CPU count")
    p.set_defaults(bench_run=_run_partnet)
    t = sub.add_parser("tracking", help="Table-1-like tracking tables in the simulated world")
    t.add_argument(
        "--out", type=Path, default=Path("artreg-out/bench/tracking"), help="output folder"
    )
    t.add_argument("--seed", type=int, default=0, help="first trial's seed")
    t.add_argument("--trials", type=int, default=5, help="trials per scenario")
    add_sweep_arguments(t)
    t.set_defaults(bench_run=_run_tracking)


def run(args: argparse.Namespace) -> int:
    """Run the chosen benchmark; return the exit code."""
    return int(args.bench_run(args))


def _sources(objects: str, seed: int, data: Path) -> list[str]:
    from artreg.bench.generated import CATEGORIES
    from artreg.bench.partnet import find_objects
    from artreg.splits import PARTNET_DEVELOPMENT, PARTNET_REPORT

    if objects == "generated":
        return [f"generated:{c}:{seed}" for c in CATEGORIES]
    split = {"development": PARTNET_DEVELOPMENT, "report": PARTNET_REPORT}.get(objects)
    if split is not None:
        missing = [n for n in split if not (data / n).is_dir()]
        if missing:
            raise ValueError(f"--data {data}: lacks the {objects} split's objects {missing}")
        return [str(data / n) for n in split]
    return [str(p) for p in find_objects(objects)]


def _default_measurement() -> str:
    from artreg import TrackerConfig

    return str(TrackerConfig().measurement)


def _split(objects: str, sources: list[str]) -> str:
    from artreg.splits import object_split

    if objects == "generated":
        return "generated"
    return object_split(Path(s).name for s in sources)


def _run_partnet(args: argparse.Namespace) -> int:
    from artreg.bench import report
    from artreg.bench.methods import NOT_RUN
    from artreg.bench.runner import plan_trials, run_trial, trial_tasks
    from artreg.sweep import run_sweep

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    try:
        data = args.data or Path(
            os.environ.get("ARTREG_PARTNET_DATA", "../shared/data/partnet-mobility")
        )
        sources = _sources(args.objects, args.seed, data)
        specs = plan_trials(
            sources,
            methods,
            poses=args.poses,
            protocol=args.protocol,
            segments=args.segments,
            seed=args.seed,
            scale=args.scale,
            n_model_points=args.points,
            max_scene_points=args.scene_points,
            budget=args.budget,
            noise=args.noise,
            sequence_measurement=args.sequence_measurement,
        )
    except ValueError as exc:
        print(f"artreg bench partnet: {exc}", file=sys.stderr)
        return 2
    workers = args.workers or min(len(specs), os.cpu_count() or 1)
    settings = {
        "objects": args.objects,
        "split": _split(args.objects, sources),
        "noise": args.noise,
        "methods": methods,
        "poses": args.poses,
        "protocol": args.protocol,
        "segments": args.segments,
        "seed": args.seed,
        "scale": args.scale,
        "n_model_points": args.points,
        "max_scene_points": args.scene_points,
        "budget": args.budget,
        # what artreg tracked the sequence protocol with, the default resolved
        "sequence_measurement": args.sequence_measurement or _default_measurement(),
    }
    # Each finished trial goes into the journal as it arrives: a long run that stops keeps
    # its trials, and --resume runs the others. Object folders must be at the same path on
    # every worker (checked there); generated objects are made by the worker itself.
    try:
        run = run_sweep(
            run_trial,
            trial_tasks(specs),
            name="bench partnet",
            settings=settings,
            executor=args.executor,
            workers=workers,
            journal=args.out / JOURNAL,
            resume=args.resume,
            paths=[s for s in sources if not s.startswith("generated:")],
        )
    except SWEEP_ERRORS as exc:
        print(f"artreg bench partnet: {exc}")
        return 2
    records = [r for recs in run.records for r in recs]
    settings.update(executor=args.executor, workers=workers)
    path = report.write_results(args.out / "results.json", records, settings)
    doc = report.load_results(path)
    report.write_report(args.out / "report.md", doc, NOT_RUN)
    report.write_plots(args.out, doc)
    _print_summary(report.summarise(records))
    print(f"wrote {path}, {args.out / 'report.md'} and plots")
    return 0


def _print_summary(summary: dict) -> None:
    from artreg.bench.report import headline_lines

    print("\n".join(headline_lines(summary)))
    methods = summary["methods"]
    print("\nmoving links per category, mean / median ADI (cm):")
    print(f"{'category':<16}" + "".join(f" {m:>17}" for m in methods))
    for cat in summary["categories"]:
        row = summary["table"][cat]
        cells = []
        for m in methods:
            mv = row[m]["moving"]
            cells.append(
                f" {mv['mean_cm']:>8.3f} /{mv['median_cm']:>7.3f}" if mv["n"] else f" {'n/a':>17}"
            )
        print(f"{cat:<16}" + "".join(cells))


def _run_tracking(args: argparse.Namespace) -> int:
    from artreg.bench.tracking_tables import run_tables

    try:
        return run_tables(
            out=args.out,
            seed=args.seed,
            trials=args.trials,
            executor=args.executor,
            workers=args.workers or 1,
            resume=args.resume,
        )
    except SWEEP_ERRORS as exc:
        print(f"artreg bench tracking: {exc}")
        return 2
