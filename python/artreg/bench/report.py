"""Outputs of a benchmark run: ``results.json``, ``report.md`` and PNG plots.

``results.json`` (schema :data:`SCHEMA`, version :data:`SCHEMA_VERSION`) holds the run's
settings and one record per trial and method; field names carry their SI unit (``adi_m``,
``time_s``). ``report.md`` is generated from it alone: mean / median ADI per category and
method, the paper's figures beside ours, a paired Wilcoxon signed-rank test of artreg
against each baseline (trials are paired: same scene, every method) and Welch's t-test
beside the paper's figures (the paper's own test).
"""

from __future__ import annotations

import json
import math
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np

__all__ = [
    "PAPER",
    "SCHEMA",
    "SCHEMA_VERSION",
    "load_results",
    "summarise",
    "validate_results",
    "write_plots",
    "write_report",
    "write_results",
]

SCHEMA_VERSION = 1
SCHEMA = "artreg.bench.partnet/results"

# The paper's Sec. 4.5 figures for ArtReg (cm): over all objects and per category where given.
PAPER: dict[str, dict[str, float]] = {
    "all": {"mean_cm": 7.23, "median_cm": 2.1},
    "eyeglasses": {"mean_cm": 0.312},
    "drawer": {"mean_cm": 18.4},
}

# Keys every record must have, with their types (the schema test checks these).
RECORD_FIELDS: dict[str, type | tuple[type, ...]] = {
    "object": str,
    "category": str,
    "pose_index": int,
    "joint_fractions": list,
    "joint_values": list,
    "method": str,
    "protocol": str,
    "segments": str,
    "adi_m": list,
    "adi_mean_m": float,
    "time_s": float,
    "converged": bool,
}


def write_results(
    path: str | Path, records: Sequence[dict[str, Any]], settings: dict[str, Any]
) -> Path:
    """Write ``results.json`` (validated first) and return its path."""
    doc = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "settings": settings,
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
        },
        "records": list(records),
    }
    validate_results(doc)
    path = Path(path)
    path.write_text(json.dumps(doc, indent=1, allow_nan=False))
    return path


def validate_results(doc: dict[str, Any]) -> None:
    """Check a results document against the schema; raise ValueError naming what is wrong."""
    if doc.get("schema") != SCHEMA:
        raise ValueError(f"doc: schema must be {SCHEMA!r}, got {doc.get('schema')!r}")
    if doc.get("schema_version") != SCHEMA_VERSION:
        raise ValueError(
            f"doc: schema_version must be {SCHEMA_VERSION}, got {doc.get('schema_version')!r}"
        )
    if not isinstance(doc.get("records"), list):
        raise ValueError("doc: records must be a list")
    for i, rec in enumerate(doc["records"]):
        for key, kind in RECORD_FIELDS.items():
            if key not in rec:
                raise ValueError(f"doc: records[{i}] lacks {key!r}")
            if not isinstance(rec[key], kind) or (kind is int and isinstance(rec[key], bool)):
                raise ValueError(
                    f"doc: records[{i}][{key!r}] must be {kind}, got {type(rec[key]).__name__}"
                )
        adi = rec["adi_m"]
        if not adi or not all(isinstance(a, float) and math.isfinite(a) and a >= 0 for a in adi):
            raise ValueError(f"doc: records[{i}]['adi_m'] must be non-negative finite floats")


def load_results(path: str | Path) -> dict[str, Any]:
    """Read and validate a ``results.json``."""
    doc = json.loads(Path(path).read_text())
    validate_results(doc)
    return doc


def _samples(records: Sequence[dict[str, Any]]) -> dict[tuple[str, str, int, str], float]:
    """(object, method, pose, link) -> ADI metres: one sample per link, as the paper counts."""
    out = {}
    for r in records:
        for link, a in zip(r.get("links") or range(len(r["adi_m"])), r["adi_m"], strict=True):
            out[(r["object"], r["method"], r["pose_index"], str(link))] = a
    return out


def summarise(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean / median ADI (cm) per category and method, and the paired tests.

    A sample is one link in one trial (the paper's ADI is per link). Categories are the
    paper's where the object has one (else its own), plus "all".
    """
    from scipy import stats

    methods = list(dict.fromkeys(r["method"] for r in records))
    cat_of = {r["object"]: (r.get("paper_category") or r["category"]) for r in records}
    samples = _samples(records)
    cats = ["all", *sorted(set(cat_of.values()))]

    def keys(cat: str, method: str) -> list[tuple[str, int, str]]:
        return sorted(
            (o, p, lk)
            for (o, m, p, lk) in samples
            if m == method and (cat == "all" or cat_of[o] == cat)
        )

    table: dict[str, dict[str, dict[str, float]]] = {}
    tests: dict[str, dict[str, dict[str, float]]] = {}
    for cat in cats:
        table[cat] = {}
        for m in methods:
            v = np.array([samples[(o, m, p, lk)] for o, p, lk in keys(cat, m)]) * 100
            table[cat][m] = {
                "n": len(v),
                "mean_cm": float(v.mean()),
                "median_cm": float(np.median(v)),
            }
        if "artreg" not in methods:
            continue
        tests[cat] = {}
        ours_keys = keys(cat, "artreg")
        for m in methods:
            if m == "artreg":
                continue
            paired = [k for k in ours_keys if (k[0], m, k[1], k[2]) in samples]
            a = np.array([samples[(o, "artreg", p, lk)] for o, p, lk in paired])
            b = np.array([samples[(o, m, p, lk)] for o, p, lk in paired])
            res: dict[str, float] = {"n": len(paired)}
            if len(paired) >= 2 and np.any(a != b):
                res["wilcoxon_p"] = float(stats.wilcoxon(a, b, alternative="less").pvalue)
                res["welch_p"] = float(
                    stats.ttest_ind(a, b, equal_var=False, alternative="less").pvalue
                )
            tests[cat][m] = res
    return {"methods": methods, "categories": cats, "table": table, "tests": tests}


def _fmt_p(p: float | None) -> str:
    if p is None:
        return "n/a"
    return f"{p:.1e}" if p < 1e-3 else f"{p:.3f}"


def write_report(
    path: str | Path, doc: dict[str, Any], not_run: dict[str, str] | None = None
) -> Path:
    """Write ``report.md`` from a results document; return its path."""
    records = doc["records"]
    s = summarise(records)
    st = doc.get("settings", {})
    lines = [
        "# PartNet-Mobility benchmark",
        "",
        f"Protocol `{st.get('protocol')}`, segments `{st.get('segments')}`, "
        f"objects `{st.get('objects')}`, "
        f"{st.get('poses')} poses per object, seed {st.get('seed')}, scale {st.get('scale')}, "
        f"{st.get('n_model_points')} model points per link, at most "
        f"{st.get('max_scene_points')} scene points per segment, "
        f"budget {st.get('budget')} rounds per link per frame.",
        f"Machine: {doc['machine']['processor']}, {doc['machine']['platform']}, "
        f"{st.get('workers')} worker processes x 1 thread.",
        "",
        "ADI per link (cm); a sample is one link in one trial. "
        "Paper: ArtReg's figures from Sec. 4.5.",
        "",
        "| category | method | n | mean ADI (cm) | median ADI (cm) | paper mean / median (cm) |",
        "|---|---|---|---|---|---|",
    ]
    for cat in s["categories"]:
        for m in s["methods"]:
            row = s["table"][cat][m]
            paper = ""
            if m == "artreg" and cat in PAPER:
                pp = PAPER[cat]
                paper = " / ".join(f"{pp[k]:g}" for k in ("mean_cm", "median_cm") if k in pp)
            lines.append(
                f"| {cat} | {m} | {row['n']} | {row['mean_cm']:.3f} | "
                f"{row['median_cm']:.3f} | {paper} |"
            )
    for name, why in (not_run or {}).items():
        lines.append(f"| all | {name} | 0 | not run | not run | {why} |")
    if s["tests"]:
        lines += [
            "",
            "artreg against each baseline, one-sided (artreg lower): paired Wilcoxon signed-rank "
            "(the main test); Welch's t-test beside it, as the paper reports.",
            "",
            "| category | baseline | n pairs | Wilcoxon p | Welch p |",
            "|---|---|---|---|---|",
        ]
        for cat, per in s["tests"].items():
            for m, res in per.items():
                lines.append(
                    f"| {cat} | {m} | {res['n']} | {_fmt_p(res.get('wilcoxon_p'))} | "
                    f"{_fmt_p(res.get('welch_p'))} |"
                )
    conv = {m: np.mean([r["converged"] for r in records if r["method"] == m]) for m in s["methods"]}
    tpf = {
        m: np.median([r["time_per_frame_s"] for r in records if r["method"] == m])
        for m in s["methods"]
    }
    lines += [
        "",
        "| method | converged (every link within 2 % of the object's size) "
        "| median time per frame (s) |",
        "|---|---|---|",
        *[f"| {m} | {100 * conv[m]:.0f} % | {tpf[m]:.3f} |" for m in s["methods"]],
        "",
    ]
    path = Path(path)
    path.write_text("\n".join(lines))
    return path


def _save(fig: Any, ax: Any, ylabel: str, path: Path) -> Path:
    """Log y axis, legend, save as PNG, close."""
    import matplotlib.pyplot as plt

    ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_plots(out_dir: str | Path, doc: dict[str, Any]) -> list[Path]:
    """Violin plot of ADI per object and method, and ADI against joint fraction; PNG paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = doc["records"]
    out_dir = Path(out_dir)
    methods = list(dict.fromkeys(r["method"] for r in records))
    objects = list(dict.fromkeys(r["object"] for r in records))
    paths = []

    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(objects) * len(methods) / 2), 4.5))
    width = 0.8 / len(methods)
    for j, m in enumerate(methods):
        data, pos = [], []
        for i, o in enumerate(objects):
            v = [
                100 * a
                for r in records
                if r["object"] == o and r["method"] == m
                for a in r["adi_m"]
            ]
            if v:
                data.append(v)
                pos.append(i + (j - (len(methods) - 1) / 2) * width)
        if data:
            parts = ax.violinplot(data, positions=pos, widths=width * 0.9, showmedians=True)
            # matplotlib types "bodies" as one Collection; it is a list of them.
            for body in cast(list[Any], parts["bodies"]):
                body.set_facecolor(f"C{j}")
            ax.plot([], [], color=f"C{j}", label=m, linewidth=6)
    ax.set_xticks(range(len(objects)), objects, rotation=30, ha="right")
    paths.append(_save(fig, ax, "ADI per link (cm, log)", out_dir / "adi_violin.png"))

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for j, m in enumerate(methods):
        x = [
            max(r["joint_fractions"]) if r["joint_fractions"] else 0.0
            for r in records
            if r["method"] == m
        ]
        y = [100 * r["adi_mean_m"] for r in records if r["method"] == m]
        ax.scatter(x, y, s=12, color=f"C{j}", label=m, alpha=0.7)
    ax.set_xlabel("joint value (largest fraction of range in the trial)")
    paths.append(_save(fig, ax, "mean ADI over links (cm, log)", out_dir / "adi_vs_joint.png"))
    return paths
