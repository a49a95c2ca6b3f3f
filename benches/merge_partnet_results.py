"""Merge ``artreg bench partnet`` runs of the same trials with different methods.

A trial's inputs depend on its seed, object and pose only, and each method runs on them on
its own, so the baselines of a seeded protocol can be run once and artreg re-run alone;
this joins the two ``results.json`` into one (and writes its ``report.md`` and plots). It
refuses runs whose settings differ in anything but the methods (and executor / workers),
or whose trials differ (joint values or true link poses), and a method present twice.

Example::

    .venv/bin/python benches/merge_partnet_results.py --out artreg-out/merged \\
        artreg-out/real-base-s0/results.json artreg-out/real-artreg-s0/results.json

``--drop FILE:METHOD`` leaves one method out of one input, so a re-run of that method can
replace it in a run of all methods.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from artreg.bench import report
from artreg.bench.methods import NOT_RUN

# Settings that may differ between the merged runs.
FREE = {"methods", "executor", "workers"}


def merge(docs: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The merged records (trial by trial, methods in run order) and settings."""
    first = docs[0]["settings"]
    for d in docs[1:]:
        keys = (set(first) | set(d["settings"])) - FREE
        diff = {k for k in keys if first.get(k) != d["settings"].get(k)}
        if diff:
            raise ValueError(f"runs differ in settings {sorted(diff)}: cannot merge")
    trials: dict[tuple[str, int], list[dict[str, Any]]] = {}
    truth: dict[tuple[str, int], Any] = {}
    methods: list[str] = []
    for d in docs:
        for m in d["settings"]["methods"]:
            if m in methods:
                raise ValueError(f"method {m!r} is in more than one run")
            methods.append(m)
        for r in d["records"]:
            key = (r["object"], r["pose_index"])
            same = (r["joint_values"], r["gt_world_T_links"])
            if truth.setdefault(key, same) != same:
                raise ValueError(f"trial {key}: the runs rendered different scenes")
            trials.setdefault(key, []).append(r)
    counts = {k: len(v) for k, v in trials.items()}
    if len(set(counts.values())) != 1 or next(iter(counts.values())) != len(methods):
        raise ValueError("the runs do not cover the same trials")
    order = {m: i for i, m in enumerate(methods)}
    records = [
        r
        for key in sorted(trials, key=lambda k: (k[1], k[0]))
        for r in sorted(trials[key], key=lambda r: order[r["method"]])
    ]
    return records, {**first, "methods": methods, "merged_from": len(docs)}


def drop(doc: dict[str, Any], method: str) -> dict[str, Any]:
    """The run ``doc`` without ``method``'s records (e.g. to replace them by a re-run)."""
    if method not in doc["settings"]["methods"]:
        raise ValueError(
            f"method {method!r} is not in the run (it has {doc['settings']['methods']})"
        )
    return {
        **doc,
        "settings": {
            **doc["settings"],
            "methods": [m for m in doc["settings"]["methods"] if m != method],
        },
        "records": [r for r in doc["records"] if r["method"] != method],
    }


def main() -> None:
    """Merge the runs given on the command line into ``--out``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results", nargs="+", type=Path, help="results.json files")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument(
        "--drop",
        action="append",
        default=[],
        metavar="FILE:METHOD",
        help="leave METHOD's records of results file FILE out (to merge a re-run of it instead)",
    )
    args = p.parse_args()
    docs = [report.load_results(r) for r in args.results]
    for item in args.drop:
        file, sep, method = item.rpartition(":")
        paths = [str(r) for r in args.results]
        if not sep or file not in paths:
            p.error(f"--drop {item}: give FILE:METHOD with FILE one of the results files")
        k = paths.index(file)
        docs[k] = drop(docs[k], method)
    records, settings = merge(docs)
    args.out.mkdir(parents=True, exist_ok=True)
    path = report.write_results(args.out / "results.json", records, settings)
    doc = report.load_results(path)
    report.write_report(args.out / "report.md", doc, NOT_RUN)
    report.write_plots(args.out, doc)
    print(f"wrote {path}, {args.out / 'report.md'} and plots ({len(records)} records)")


if __name__ == "__main__":
    main()
