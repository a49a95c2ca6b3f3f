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
    "BOOTSTRAP_RESAMPLES",
    "PAPER",
    "SCHEMA",
    "SCHEMA_VERSION",
    "SEEN_POINTS",
    "cluster_bootstrap",
    "headline_lines",
    "load_results",
    "summarise",
    "validate_results",
    "write_plots",
    "write_report",
    "write_results",
]

SCHEMA_VERSION = 2  # 2: records say which links move (``moving``) and the sensor (``noise``)
SCHEMA = "artreg.bench.partnet/results"
#: Resamples of the cluster bootstrap over objects.
BOOTSTRAP_RESAMPLES = 2000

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
    "moving": list,
    "noise": str,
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
        moving = rec["moving"]
        if len(moving) != len(adi) or not all(isinstance(m, bool) for m in moving):
            raise ValueError(f"doc: records[{i}]['moving'] must be one bool per link")


def load_results(path: str | Path) -> dict[str, Any]:
    """Read and validate a ``results.json``."""
    doc = json.loads(Path(path).read_text())
    validate_results(doc)
    return doc


#: A link with fewer scene points than this in its segment is one no method registers (the
#: baselines keep the start pose below 10 points, artreg below 3).
SEEN_POINTS = 10


def _samples(
    records: Sequence[dict[str, Any]],
) -> dict[tuple[str, str, int, str], tuple[float, bool, bool]]:
    """(object, method, pose, link) -> (ADI metres, whether the link moves, whether its
    segment has at least :data:`SEEN_POINTS` points): one sample per link, as the paper
    counts. Without per-link segments every link counts as seen."""
    out = {}
    for r in records:
        links = r.get("links") or [str(k) for k in range(len(r["adi_m"]))]
        pts = r.get("scene_points") or []
        seen = [p >= SEEN_POINTS for p in pts] if len(pts) == len(links) else [True] * len(links)
        for link, a, moving, sn in zip(links, r["adi_m"], r["moving"], seen, strict=True):
            out[(r["object"], r["method"], r["pose_index"], str(link))] = (a, moving, sn)
    return out


def cluster_bootstrap(
    groups: Sequence[Any], n_boot: int = BOOTSTRAP_RESAMPLES, level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile confidence interval of a pooled mean whose samples come in clusters.

    The statistic is the mean over every sample of every group; a resample draws as many
    groups as there are, with replacement, and pools all their samples. With one group per
    object this is the object-level interval: links of one object are not independent.

    Parameters
    ----------
    groups : sequence of 1-D array_like
        The samples of each cluster (each non-empty, finite).
    n_boot : int
        Resamples.
    level : float
        Coverage in (0, 1).
    seed : int
        Seeds the resampling.

    Returns
    -------
    (lo, hi) : float
    """
    arrays = [np.asarray(g, dtype=np.float64) for g in groups]
    if not arrays or any(a.ndim != 1 or a.size == 0 for a in arrays):
        raise ValueError("groups must be a non-empty sequence of non-empty 1-D arrays")
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise ValueError("groups must hold finite numbers")
    if isinstance(n_boot, bool) or not isinstance(n_boot, int) or n_boot < 1:
        raise ValueError(f"n_boot must be a positive int, got {n_boot!r}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    sums = np.array([a.sum() for a in arrays])
    counts = np.array([a.size for a in arrays], dtype=np.float64)
    g = len(arrays)
    pick = np.random.default_rng(seed).integers(0, g, (n_boot, g))
    times = np.zeros((n_boot, g))
    np.add.at(times, (np.repeat(np.arange(n_boot), g), pick.ravel()), 1.0)
    stat = (times @ sums) / (times @ counts)
    lo, hi = np.quantile(stat, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def _stats(v: np.ndarray) -> dict[str, Any]:
    """n, mean and median (cm) of ADI samples in metres."""
    if len(v) == 0:
        return {"n": 0, "mean_cm": None, "median_cm": None}
    return {"n": len(v), "mean_cm": float(100 * v.mean()), "median_cm": float(100 * np.median(v))}


def summarise(records: Sequence[dict[str, Any]], seed: int = 0) -> dict[str, Any]:
    """What a run says, moving links first (see the module doc).

    A sample is one link in one trial. *Moving* links are every link a movable joint moves
    (every method starts the base, which nothing moves, at its true pose); *static* links are
    the rest. Returns ``headline`` (per method: moving and static links' n / mean / median
    ADI in cm, the moving mean's 95 % interval over objects, the moving links the camera
    sees (``moving_seen``: at least :data:`SEEN_POINTS` segment points), the converged rate,
    the median time per frame), ``differences`` (artreg minus each baseline, moving-link
    mean, with its paired interval over objects), ``table`` (per category and method,
    moving and static), ``objects`` (per object and method, the moving links' mean) and
    ``all_links`` (the paper's count, every link). Intervals are cluster bootstraps over objects
    (:func:`cluster_bootstrap`, seeded by `seed`).
    """
    methods = list(dict.fromkeys(r["method"] for r in records))
    cat_of = {r["object"]: (r.get("paper_category") or r["category"]) for r in records}
    samples = _samples(records)
    objects = sorted(cat_of)
    cats = ["all", *sorted(set(cat_of.values()))]

    def values(
        method: str, moving: bool | None, cat: str = "all", obj: str | None = None, seen=False
    ):
        return np.array(
            [
                a
                for (o, m, _, _), (a, mv, sn) in sorted(samples.items())
                if m == method
                and (moving is None or mv == moving)
                and (sn or not seen)
                and (cat == "all" or cat_of[o] == cat)
                and (obj is None or o == obj)
            ]
        )

    def by_object(method: str) -> list[np.ndarray]:
        return [v for o in objects if len(v := values(method, True, obj=o))]

    headline = {}
    for m in methods:
        recs = [r for r in records if r["method"] == m]
        moving = _stats(values(m, True))
        groups = by_object(m)
        moving["objects"] = len(groups)
        moving["mean_ci_cm"] = (
            [100 * x for x in cluster_bootstrap(groups, seed=seed)] if groups else None
        )
        headline[m] = {
            "moving": moving,
            "moving_seen": _stats(values(m, True, seen=True)),
            "static": _stats(values(m, False)),
            "converged": float(np.mean([r["converged"] for r in recs])),
            "time_per_frame_s": float(np.median([r["time_per_frame_s"] for r in recs])),
        }
    differences = {}
    if "artreg" in methods:
        for m in methods:
            if m == "artreg":
                continue
            groups, lower = [], 0
            for o in objects:
                keys = [k for k, (_, mv, _) in samples.items() if k[0] == o and k[1] == m and mv]
                pairs = [(o, "artreg", p, lk) for (_, _, p, lk) in keys]
                if not keys or not all(k in samples for k in pairs):
                    continue
                d = np.array(
                    [samples[a][0] - samples[b][0] for a, b in zip(pairs, keys, strict=True)]
                )
                groups.append(d)
                lower += int(d.mean() < 0)
            if groups:
                diff = np.concatenate(groups)
                differences[m] = {
                    "objects": len(groups),
                    "artreg_lower_objects": lower,
                    "mean_diff_cm": float(100 * diff.mean()),
                    "ci_cm": [100 * x for x in cluster_bootstrap(groups, seed=seed)],
                }
    table = {
        cat: {
            m: {"moving": _stats(values(m, True, cat)), "static": _stats(values(m, False, cat))}
            for m in methods
        }
        for cat in cats
    }
    per_object = {
        o: {"category": cat_of[o], **{m: _stats(values(m, True, obj=o)) for m in methods}}
        for o in objects
    }
    all_links = {cat: {m: _stats(values(m, None, cat)) for m in methods} for cat in cats}
    return {
        "methods": methods,
        "categories": cats,
        "headline": headline,
        "differences": differences,
        "table": table,
        "objects": per_object,
        "all_links": all_links,
        "bootstrap": {"resamples": BOOTSTRAP_RESAMPLES, "level": 0.95, "seed": seed},
    }


def _cm(x: float | None, digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def _mean_median(st: dict[str, Any]) -> str:
    return f"{_cm(st['mean_cm'])} / {_cm(st['median_cm'])}"


def headline_lines(s: dict[str, Any]) -> list[str]:
    """The headline as a Markdown table: moving links per method, side by side."""
    lines = [
        "| method | moving links: mean ADI (cm) [95 % CI over objects] | median (cm) "
        f"| seen moving links (>= {SEEN_POINTS} points): mean / median (cm) "
        "| static links: mean / median (cm) | converged | time per frame (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in s["methods"]:
        h = s["headline"][m]
        mv = h["moving"]
        ci = mv["mean_ci_cm"]
        ci_txt = f" [{ci[0]:.3f}, {ci[1]:.3f}]" if ci else ""
        lines.append(
            f"| {m} | {_cm(mv['mean_cm'])}{ci_txt} | {_cm(mv['median_cm'])} | "
            f"{_mean_median(h['moving_seen'])} ({h['moving_seen']['n']}) | "
            f"{_mean_median(h['static'])} | {100 * h['converged']:.0f} % | "
            f"{h['time_per_frame_s']:.3f} |"
        )
    return lines


def _section(title: str, text: str, columns: Sequence[str]) -> list[str]:
    """A report section's heading, text and table header."""
    return [
        "",
        f"## {title}",
        "",
        text,
        "",
        "| " + " | ".join(columns) + " |",
        "|---" * len(columns) + "|",
    ]


def _measurement_note(settings: dict[str, Any]) -> str:
    """The sequence protocol's artreg measurement rows, for the report's settings line."""
    if settings.get("protocol") != "sequence" or "sequence_measurement" not in settings:
        return ""
    return f" (artreg measurement `{settings['sequence_measurement']}`)"


def write_report(
    path: str | Path, doc: dict[str, Any], not_run: dict[str, str] | None = None
) -> Path:
    """Write ``report.md`` from a results document; return its path."""
    records = doc["records"]
    st = doc.get("settings", {})
    s = summarise(records)
    methods = s["methods"]
    n_obj = len(s["objects"])
    lines = [
        "# PartNet-Mobility benchmark",
        "",
        f"Split `{st.get('split')}`, sensor `{st.get('noise', 'none')}`, "
        f"protocol `{st.get('protocol')}`{_measurement_note(st)}, "
        f"segments `{st.get('segments')}`, "
        f"objects `{st.get('objects')}`, "
        f"{st.get('poses')} poses per object, seed {st.get('seed')}, scale {st.get('scale')}, "
        f"{st.get('n_model_points')} model points per link, at most "
        f"{st.get('max_scene_points')} scene points per segment, "
        f"budget {st.get('budget')} rounds per link per frame.",
        f"Machine: {doc['machine']['processor']}, {doc['machine']['platform']}, "
        + (
            # the serial executor runs in the calling process, with its threads
            "this process, each library on its own threads (artreg's "
            "RegistrationConfig.threads, Open3D's), unless the environment limits them."
            if st.get("executor") == "serial"
            else f"{st.get('workers')} worker processes x 1 thread."
        ),
        "",
        "## Moving links (the headline)",
        "",
        "ADI per link (cm); a sample is one link in one trial. Moving links: every link a "
        "joint moves (the base starts at its true pose and is a static link). The interval "
        f"is a cluster bootstrap over the {n_obj} objects ({s['bootstrap']['resamples']} "
        "resamples, seeded): an object's links are not independent samples. Seen moving "
        "links: those whose segment has enough points for any method to register (a link "
        "the camera does not see keeps its start pose in every method). Converged: every "
        "link of the trial within 2 % of the object's size. Time: median wall time per frame "
        "in this run.",
        "",
        *headline_lines(s),
    ]
    if s["differences"]:
        lines += [
            "",
            "artreg minus each baseline, mean ADI over moving links (negative: artreg lower), "
            "paired by link, with its cluster-bootstrap interval over objects:",
            "",
            "| baseline | difference (cm) [95 % CI] | objects where artreg's mean is lower |",
            "|---|---|---|",
        ]
        for m, d in s["differences"].items():
            lines.append(
                f"| {m} | {d['mean_diff_cm']:.3f} [{d['ci_cm'][0]:.3f}, {d['ci_cm'][1]:.3f}] | "
                f"{d['artreg_lower_objects']} / {d['objects']} |"
            )
    lines += _section(
        "Per category, moving links",
        "Mean / median ADI (cm), moving links (their count in brackets).",
        ["category", *methods],
    )
    for cat in s["categories"]:
        row = s["table"][cat]
        n = row[methods[0]]["moving"]["n"]
        lines.append(
            f"| {cat} ({n}) | " + " | ".join(_mean_median(row[m]["moving"]) for m in methods) + " |"
        )
    lines += _section(
        "Per object, moving links",
        "Mean ADI (cm) over the object's moving links in every trial.",
        ["object", "category", *methods],
    )
    for o, row in s["objects"].items():
        lines.append(
            f"| {o} | {row['category']} | "
            + " | ".join(_cm(row[m]["mean_cm"]) for m in methods)
            + " |"
        )
    lines += _section(
        "Every link (the paper's count)",
        "Mean / median ADI (cm) over every link, static ones included (the paper's figures "
        "for ArtReg beside ours).",
        ["category", *methods, "paper ArtReg mean / median (cm)"],
    )
    for cat in s["categories"]:
        pp = PAPER.get(cat, {})
        paper = " / ".join(f"{pp[k]:g}" for k in ("mean_cm", "median_cm") if k in pp)
        lines.append(
            f"| {cat} | "
            + " | ".join(_mean_median(s["all_links"][cat][m]) for m in methods)
            + f" | {paper} |"
        )
    for name, why in (not_run or {}).items():
        lines.append(f"| {name}: not run | {why} |")
    lines.append("")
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
