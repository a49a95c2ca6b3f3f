"""Run the main job: the whole pipeline on one simulated object, results into --out.

Until the tracker, simulation and control land, the demo runs what exists: the SE(3) core,
checked against its own identities on a seeded batch, with the results written as JSON.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

DEFAULT_OUT = Path("artreg-out/demo")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the demo's options to its subcommand parser."""
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    parser.add_argument("--seed", type=int, default=0, help="random seed")


def run(args: argparse.Namespace) -> int:
    """Run the demo and write ``results.json`` into ``args.out``."""
    import numpy as np

    from artreg import __version__, se3

    rng = np.random.default_rng(args.seed)
    xi = np.hstack([rng.uniform(-1, 1, (100_000, 3)), rng.uniform(-1.7, 1.7, (100_000, 3))])
    start = time.perf_counter()
    T = se3.exp(xi)
    back = se3.log(T)
    elapsed = time.perf_counter() - start
    results = {
        "artreg_version": __version__,
        "stage": "se3 core (tracker, simulation and control not yet in this build)",
        "n": len(xi),
        "max_log_exp_error": float(np.abs(back - xi).max()),
        "exp_log_seconds": elapsed,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=2))
    print(json.dumps(results, indent=2))
    print(f"wrote {args.out / 'results.json'}")
    return 0
