"""Drive simulated objects to goal poses by pushing and hold-pulling (paper Sec. 4.3).

Each trial captures the object in a goal configuration, moves it to a start pose and runs the
closed loop (segmentation, the ArtReg tracker, the push controller or hold-pull) until every
part is within 2 cm of its goal or the step budget is spent. Writes results.json (per trial:
final per-part XY and yaw error from the simulator's ground truth, steps, success) and a PNG
of each trial's trajectory into --out.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from artreg.cli import positive_int, require
from artreg.sweep.cli import SWEEP_ERRORS, add_sweep_arguments, sweep_options
from artreg.viz import add_viz_argument, session

OBJECTS = ("single", "revolute", "prismatic")
CONDITIONS = ("standard", "com", "background", "lowlight")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``artreg control`` options."""
    parser.add_argument("--object", choices=OBJECTS, default="single", help="object type")
    parser.add_argument(
        "--condition",
        choices=CONDITIONS,
        default="standard",
        help="com: the part's centre of mass shifted (pushes turn it); background: a strongly "
        "patterned table; lowlight: darker, noisier colour",
    )
    parser.add_argument("--trials", type=positive_int, default=1, help="number of seeded trials")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first trial")
    parser.add_argument(
        "--out", type=Path, default=Path("artreg-out/control"), help="output folder"
    )
    parser.add_argument(
        "--joint-from",
        choices=("exploration", "oracle"),
        default="exploration",
        help="where the loop's joint type comes from: an exploration of the pair first (the "
        "pipeline), or the simulator's joint (an ablation, reported apart)",
    )
    add_viz_argument(parser)
    add_sweep_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run the trials; print a summary line; 0 when every trial reached its goal."""
    from artreg.trials.control import run_trials

    require("pybullet", "open3d", "matplotlib")  # the trials plot every trial
    try:
        sweep = sweep_options(args)
    except ValueError as exc:
        print(f"artreg control: {exc}", file=sys.stderr)
        return 2
    try:
        with session(args.viz, Path(args.out) / "control.rrd"):
            s = run_trials(
                args.object,
                args.condition,
                args.trials,
                args.seed,
                args.out,
                joint_from=args.joint_from,
                **sweep,
            )
    except SWEEP_ERRORS as exc:
        print(f"artreg control: {exc}", file=sys.stderr)
        return 2
    mean, median = s["mean_xy_error_m"], s["median_xy_error_m"]
    print(
        f"{args.object} / {args.condition}: {s['success_rate']:.0%} of {s['trials']} trials "
        f"reached the goal; final XY error mean "
        f"{'n/a' if mean is None else f'{100 * mean:.2f} cm'}, median "
        f"{'n/a' if median is None else f'{100 * median:.2f} cm'}; mean steps "
        f"{s['mean_steps']}; results in {args.out}"
    )
    return 0 if s["success_rate"] == 1.0 else 1
