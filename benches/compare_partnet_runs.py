"""Compare one method's per-link ADI between two sets of PartNet-Mobility runs, link by link.

Each side is one or more files: an ``artreg bench partnet`` ``results.json`` (``FILE`` or
``FILE:METHOD``, default method ``artreg``) or a ``benches/tune_artreg_partnet.py --json``
file (``FILE:VARIANT``). Records are keyed by (object, pose, link); the links both sides
have are compared: mean / median ADI, how many are lower / higher, the one-sided paired
Wilcoxon signed-rank test (H1: side B lower), per category (results files) and the links
that moved by more than ``--show`` cm. Example (BENCHMARKS.md, issue 6)::

    .venv/bin/python benches/compare_partnet_runs.py \\
        --a artreg-out/real-artreg6-s0/results.json --b artreg-out/real-artreg7-s0/results.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

Key = tuple[str, int, int]


def load(spec: str) -> tuple[dict[Key, float], dict[str, str]]:
    """ADI (m) per (object, pose, link) of one file, and each object's category (results
    files only)."""
    path, _, name = spec.partition(":")
    data = json.loads(Path(path).read_text())
    adi: dict[Key, float] = {}
    category: dict[str, str] = {}
    if "records" in data:  # an `artreg bench partnet` results.json
        for r in data["records"]:
            if r["method"] != (name or "artreg"):
                continue
            category[r["object"]] = r["category"]
            for i, a in enumerate(r["adi_m"]):
                adi[(r["object"], r["pose_index"], i)] = a
    else:  # a tune_artreg_partnet.py --json file: {variant: {"trials": [...]}}
        if not name:
            raise ValueError(f"{path}: a tuning file needs FILE:VARIANT (one of {list(data)})")
        for t in data[name]["trials"]:
            for i, a in enumerate(t["adi_m"]):
                adi[(t["object"], t["pose"], i)] = a
    if not adi:
        raise ValueError(f"{spec}: no records")
    return adi, category


def main() -> None:
    """Print the comparison."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--a", nargs="+", required=True, help="side A: FILE[:METHOD|VARIANT] ...")
    p.add_argument("--b", nargs="+", required=True, help="side B: FILE[:METHOD|VARIANT] ...")
    p.add_argument("--show", type=float, default=0.05, help="list links moved by more (cm)")
    args = p.parse_args()
    sides = []
    category: dict[str, str] = {}
    for specs in (args.a, args.b):
        merged: dict[Key, float] = {}
        for spec in specs:
            adi, cat = load(spec)
            merged.update(adi)
            category.update(cat)
        sides.append(merged)
    keys = sorted(set(sides[0]) & set(sides[1]))
    a = np.array([sides[0][k] for k in keys])
    b = np.array([sides[1][k] for k in keys])

    def line(x: np.ndarray, y: np.ndarray) -> str:
        return (
            f"A {100 * x.mean():.3f} / {100 * np.median(x):.4f}  "
            f"B {100 * y.mean():.3f} / {100 * np.median(y):.4f} cm  "
            f"B lower {(y < x).sum()}, higher {(y > x).sum()}"
        )

    p_value = wilcoxon(b, a, alternative="less").pvalue if (a != b).any() else 1.0
    print(f"{len(keys)} links: {line(a, b)}; Wilcoxon p (B lower) = {p_value:.2g}")
    for cat in sorted({category[k[0]] for k in keys if k[0] in category}):
        m = np.array([category.get(k[0]) == cat for k in keys])
        print(f"  {cat:<17} {line(a[m], b[m])}")
    for k, x, y in zip(keys, a, b, strict=True):
        if abs(y - x) > args.show / 100:
            print(f"  {k[0]} pose {k[1]} link {k[2]}: {100 * x:.3f} -> {100 * y:.3f} cm")


if __name__ == "__main__":
    main()
