"""The benchmark report's summary against brute force on small made-up records."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from artreg.bench.report import cluster_bootstrap, summarise
from artreg.cli import main


def _records() -> list[dict]:
    """3 objects x 2 poses x 2 methods; link "base" static, the others moving."""
    rng = np.random.default_rng(0)
    out = []
    links = {"A": ["base", "door"], "B": ["base", "lid", "arm"], "C": ["base", "drawer"]}
    cats = {"A": "microwave", "B": "box", "C": "drawer"}
    for obj, names in links.items():
        for pose in range(2):
            for m in ("artreg", "icp-p2l"):
                adi = [float(x) for x in rng.random(len(names)) * 0.05]
                out.append(
                    {
                        "object": obj,
                        "category": cats[obj],
                        "pose_index": pose,
                        "method": m,
                        "links": names,
                        "moving": [n != "base" for n in names],
                        "adi_m": adi,
                        # B's arm is out of view: 4 points in its segment
                        "scene_points": [4 if n == "arm" else 500 for n in names],
                        "converged": bool(max(adi) < 0.03),
                        "time_per_frame_s": 1.0 if m == "artreg" else 0.5 + pose,
                    }
                )
    return out


def test_moving_and_static_links_are_reported_apart() -> None:
    recs = _records()
    s = summarise(recs)
    for m in ("artreg", "icp-p2l"):
        mine = [r for r in recs if r["method"] == m]
        moving = [
            a for r in mine for a, n in zip(r["adi_m"], r["links"], strict=True) if n != "base"
        ]
        static = [
            a for r in mine for a, n in zip(r["adi_m"], r["links"], strict=True) if n == "base"
        ]
        h = s["headline"][m]
        assert h["moving"]["n"] == 8 and h["static"]["n"] == 6
        assert h["moving"]["mean_cm"] == pytest.approx(100 * np.mean(moving))
        assert h["moving"]["median_cm"] == pytest.approx(100 * np.median(moving))
        assert h["static"]["mean_cm"] == pytest.approx(100 * np.mean(static))
        assert h["converged"] == pytest.approx(np.mean([r["converged"] for r in mine]))
        assert h["moving"]["objects"] == 3
        seen = [
            a
            for r in mine
            for a, n in zip(r["adi_m"], r["links"], strict=True)
            if n not in ("base", "arm")
        ]
        assert h["moving_seen"]["n"] == 6
        assert h["moving_seen"]["mean_cm"] == pytest.approx(100 * np.mean(seen))
        box = [a for r in mine if r["object"] == "B" for a in r["adi_m"][1:]]
        assert s["table"]["box"][m]["moving"]["mean_cm"] == pytest.approx(100 * np.mean(box))
        assert s["objects"]["B"][m]["mean_cm"] == pytest.approx(100 * np.mean(box))
        every = [a for r in mine for a in r["adi_m"]]
        assert s["all_links"]["all"][m]["mean_cm"] == pytest.approx(100 * np.mean(every))
    assert s["headline"]["icp-p2l"]["time_per_frame_s"] == pytest.approx(1.0)  # median
    # artreg minus the baseline, paired by link, moving links only
    pairs = {}
    for r in recs:
        for a, n in zip(r["adi_m"], r["links"], strict=True):
            if n != "base":
                pairs.setdefault((r["object"], r["pose_index"], n), {})[r["method"]] = a
    diff = [p["artreg"] - p["icp-p2l"] for p in pairs.values()]
    d = s["differences"]["icp-p2l"]
    assert d["mean_diff_cm"] == pytest.approx(100 * np.mean(diff))
    per_obj = {
        o: np.mean([p["artreg"] - p["icp-p2l"] for k, p in pairs.items() if k[0] == o])
        for o in "ABC"
    }
    assert d["artreg_lower_objects"] == sum(v < 0 for v in per_obj.values())
    lo, hi = d["ci_cm"]
    assert lo <= d["mean_diff_cm"] <= hi


def test_cluster_bootstrap_matches_the_enumerated_bootstrap_distribution() -> None:
    groups = [np.array([1.0, 2.0]), np.array([5.0]), np.array([0.5, 0.5, 4.0]), np.array([9.0])]
    # Brute force: all 4^4 equally likely ordered resamples of the 4 groups, pooled mean each.
    stats = np.sort(
        [
            np.concatenate([groups[i] for i in pick]).mean()
            for pick in itertools.product(range(4), repeat=4)
        ]
    )
    lo, hi = cluster_bootstrap(groups, n_boot=20000, level=0.9, seed=3)

    def cdf(x: float, strict: bool) -> float:
        return float(np.mean(stats < x if strict else stats <= x))

    # The percentile endpoints sit at the exact 5 % / 95 % points of the enumerated
    # distribution, up to the Monte-Carlo error of 20000 resamples (SE 0.15 %; 1 % margin).
    assert cdf(lo, strict=True) <= 0.05 + 0.01 and cdf(lo, strict=False) >= 0.05 - 0.01
    assert cdf(hi, strict=True) <= 0.95 + 0.01 and cdf(hi, strict=False) >= 0.95 - 0.01
    assert cluster_bootstrap(groups, seed=3) == cluster_bootstrap(groups, seed=3)


def test_cluster_bootstrap_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="groups"):
        cluster_bootstrap([])
    with pytest.raises(ValueError, match="groups"):
        cluster_bootstrap([np.array([1.0]), np.array([])])
    with pytest.raises(ValueError, match="finite"):
        cluster_bootstrap([np.array([np.nan])])
    with pytest.raises(ValueError, match="n_boot"):
        cluster_bootstrap([np.array([1.0])], n_boot=0)
    with pytest.raises(ValueError, match="level"):
        cluster_bootstrap([np.array([1.0])], level=1.0)


def test_a_split_without_its_objects_and_a_bad_profile_are_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "partnet", "--objects", "report", "--data", str(tmp_path)]) == 2
    assert "--data" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["bench", "partnet", "--noise", "realsense", "--out", str(tmp_path)])
    assert "--noise" in capsys.readouterr().err
