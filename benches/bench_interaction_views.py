"""The interaction trials' views at rest against the simulator: which part's track is off.

For each trial (class, seed) this runs the trial as ``bench_interaction.py`` does and records,
at every view at rest, each part's tracked pose and the simulator's (the part's link pose,
carried into the part frame by the two at the start). Then it fits the trial's joint again
(``session._fit``, as the session does) to the views the joint was fitted to, with the
tracked poses and with the simulator's in place of the lower part's (the base), of the upper
part's (the lid), and of both. It prints each trial's worst view error per part and the four
pivot errors, and at the end how many pivots each puts within the 1 cm target. With
``--views`` it prints every view's errors too, and each part's tilt from the first view, the
simulator's and as tracked (a pair knocked over shows as a large true tilt).

    .venv/bin/python benches/bench_interaction_views.py --joint revolute-top --seeds 0 80
    .venv/bin/python benches/bench_interaction_views.py --joint revolute-top --seeds 3 4 --views
"""

from __future__ import annotations

import argparse
import json
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from artreg import se3
from artreg.interaction import session
from artreg.interaction.joints import line_distance
from artreg.interaction.observer import PairObserver
from artreg.trials import explore
from artreg.trials.truth import tilt_deg

TARGET = 0.01  # issue 7's pivot target (m)


def _error(T: np.ndarray, G: np.ndarray) -> tuple[float, float]:
    """Distance (mm) and turn (deg) between two poses."""
    d = se3.minus(T, G)
    return float(1e3 * np.linalg.norm(T[:3, 3] - G[:3, 3])), float(
        np.degrees(np.linalg.norm(d[3:]))
    )


def _pivot(fit, views: np.ndarray, fitted: tuple, look_alikes, line: tuple) -> float:
    """Pivot error (m) of the joint `fit` (``session._fit``) makes of `views`."""
    _, kind, _, noise = fitted
    est, rest, _ = fit(views, kind, look_alikes, noise)
    p, a = est.in_world(rest[-1, 0])
    return float(line_distance(p, a, *line))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--joint", default="revolute-top", choices=["revolute", "revolute-top"])
    ap.add_argument("--seeds", nargs=2, type=int, default=[0, 20], metavar=("FIRST", "END"))
    ap.add_argument("--views", action="store_true", help="print every view's errors and tilts")
    ap.add_argument("--out", type=Path, help="write the per-trial records here (JSON)")
    args = ap.parse_args()

    record: dict = {}
    track, fit, score = PairObserver.track, session._fit, explore._score
    trial_world = explore.trial_world

    @contextmanager
    def recorded_world(joint, seed):
        with trial_world(joint, seed) as (world, obj, spec, rng):
            record["obj"] = obj
            yield world, obj, spec, rng

    def recorded_track(self, motions=()):
        out = track(self, motions)
        if not motions:  # the simulator's link poses at every view at rest
            record["starts"] = self.models.starts
            record["views"].append((np.array(out), record["obj"].link_poses()))
        return out

    def recorded_fit(static, kind, alts, noise, robust=True):
        record["fit"] = (static.copy(), kind, alts, noise)
        return fit(static, kind, alts, noise, robust)

    def recorded_score(joint, obj, res, at_start=None):
        info = obj.joint_info()[0] if at_start is None else at_start
        record["line"] = (np.asarray(info.origin), np.asarray(info.axis))
        return score(joint, obj, res, at_start)

    # The trial's own calls are recorded, so each trial runs as bench_interaction.py runs it.
    PairObserver.track = recorded_track  # type: ignore[method-assign]
    session._fit = recorded_fit
    explore._score = recorded_score
    explore.trial_world = recorded_world
    rows = []
    for seed in range(*args.seeds):
        record.clear()
        record["views"] = []
        outcome = explore.run_trial(args.joint, seed)
        row: dict[str, Any] = {"seed": seed, "inferred_joint": outcome.row.get("inferred_joint")}
        if outcome.row.get("pivot_error_m") is None or "fit" not in record:
            rows.append(row)
            print(f"seed {seed}: {row['inferred_joint']}, no pivot")
            continue
        fitted, line = record["fit"], record["line"]
        static, alts = fitted[0], fitted[2]
        # Each part frame carried by its link (which link: the trial's truth masks).
        links, first_links = outcome.row["links"], record["views"][0][1]
        link_T_part = [
            se3.inverse(first_links[k]) @ S for k, S in zip(links, record["starts"], strict=True)
        ]
        record["views"] = [
            (T, np.array([poses[k] @ L for k, L in zip(links, link_T_part, strict=True)]))
            for T, poses in record["views"]
        ]
        # The views the joint was fitted to, found among the views at rest, with their truth.
        truth = np.array(
            [next(G for T, G in reversed(record["views"]) if np.allclose(T, S)) for S in static]
        )
        lower = int(np.argmin(truth[0, :, 2, 3]))

        base, lid = static.copy(), static.copy()
        base[:, lower], lid[:, 1 - lower] = truth[:, lower], truth[:, 1 - lower]
        errors = [
            [_error(static[v, i], truth[v, i]) for i in (lower, 1 - lower)]
            for v in range(len(static))
        ]
        row.update(
            pivot_mm=1e3 * outcome.row["pivot_error_m"],
            refit_mm=1e3 * _pivot(fit, static, fitted, alts, line),  # the trial's fit again
            base_truth_mm=1e3 * _pivot(fit, base, fitted, alts, line),
            lid_truth_mm=1e3 * _pivot(fit, lid, fitted, alts, line),
            both_truth_mm=1e3 * _pivot(fit, truth, fitted, None, line),
            worst_base=[max(e[0][k] for e in errors) for k in (0, 1)],  # mm, deg
            worst_lid=[max(e[1][k] for e in errors) for k in (0, 1)],
            views=errors,
        )
        rows.append(row)
        print(
            f"seed {seed}: pivot {row['pivot_mm']:.1f} mm (refit {row['refit_mm']:.1f}); "
            f"base true {row['base_truth_mm']:.1f}, lid true {row['lid_truth_mm']:.1f}, "
            f"both {row['both_truth_mm']:.1f}; worst view base {row['worst_base'][0]:.1f} mm / "
            f"{row['worst_base'][1]:.1f} deg, lid {row['worst_lid'][0]:.1f} mm / "
            f"{row['worst_lid'][1]:.1f} deg",
            flush=True,
        )
        if args.views:
            for v, (b, lt) in enumerate(errors):  # (mm, deg) per part
                tilts = [
                    f"{tilt_deg(truth[v, i], truth[0, i]):.1f} / "
                    f"{tilt_deg(static[v, i], static[0, i]):.1f}"
                    for i in (lower, 1 - lower)
                ]
                print(
                    f"  view {v}: base {b[0]:.1f} mm {b[1]:.1f} deg, lid {lt[0]:.1f} mm {lt[1]:.1f}"
                    f" deg; tilt (true / tracked) base {tilts[0]}, lid {tilts[1]} deg"
                )
    fitted = [r for r in rows if "pivot_mm" in r]
    print(f"\n{len(fitted)} pivots of {len(rows)} trials; within {1e3 * TARGET:.0f} mm:")
    for key, name in (
        ("pivot_mm", "as tracked"),
        ("base_truth_mm", "the base's poses from the simulator"),
        ("lid_truth_mm", "the lid's poses from the simulator"),
        ("both_truth_mm", "both from the simulator"),
    ):
        print(f"  {name}: {sum(r[key] <= 1e3 * TARGET for r in fitted)}/{len(fitted)}")
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
