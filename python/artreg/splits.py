"""Development and report splits, in one place: what code was tuned on, and what it is reported on.

A figure is only something a user can expect if it comes from data the code was not tuned
on. Every seed range or object looked at while changing code is *development*; published
figures come from the *report* splits, and are labelled in-sample otherwise. Results files
name the split they come from (:func:`seed_split`, :func:`object_split`), and tuning scripts
refuse report data (:func:`refuse_report`).

Simulated trials draw their scene from their seed. Everything below 10 000 has been used
while developing (exploration seeds 0-119, control rows 0-19 and 500-619, the tests' 300-307,
perception scenes, ...): report ranges start at 10 000 and are new for each kind of trial.
The PartNet-Mobility objects in ``../shared/data/partnet-mobility`` split by object: the ten
the benchmark's static fit was tuned on are development, the nine added later are report.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "PARTNET_DEVELOPMENT",
    "PARTNET_REPORT",
    "REPORT_SEEDS",
    "TEST_SEEDS",
    "object_split",
    "refuse_report",
    "seed_split",
]

#: Report seed ranges, per kind of simulated trial (never looked at while changing code).
REPORT_SEEDS: dict[str, range] = {
    "explore": range(10_000, 10_040),  # 40 trials per joint class
    "control": range(20_000, 20_020),  # 20 trials per row
    "demo": range(30_000, 30_020),  # 20 runs per joint
}
#: The test suite's own seeds (development: the tests are looked at).
TEST_SEEDS = range(300, 310)
#: Seeds below this were all used while developing.
DEVELOPMENT_BELOW = 10_000

#: PartNet-Mobility objects the benchmark's settings were chosen on.
PARTNET_DEVELOPMENT = (
    "Box_100189",
    "Dishwasher_11622",
    "Dishwasher_12553",
    "Eyeglasses_101284",
    "Eyeglasses_101293",
    "Knife_101057",
    "Knife_101085",
    "Microwave_7310",
    "StorageFurniture_40147",
    "Table_22339",
)
#: PartNet-Mobility objects only reported on.
PARTNET_REPORT = (
    "Box_100154",
    "Dishwasher_11826",
    "Eyeglasses_101287",
    "Faucet_1280",
    "Knife_101052",
    "Microwave_7128",
    "Refrigerator_10144",
    "StorageFurniture_45594",
    "StorageFurniture_45621",
)


def seed_split(kind: str, seeds: Iterable[int]) -> str:
    """ "report" when every seed is in `kind`'s report range, "development" when every seed
    is below 10 000, "mixed" otherwise (a figure from it is partly in-sample)."""
    seeds = list(seeds)
    report = REPORT_SEEDS.get(kind, range(0))
    if seeds and all(s in report for s in seeds):
        return "report"
    if all(s < DEVELOPMENT_BELOW for s in seeds):
        return "development"
    return "mixed"


def object_split(names: Iterable[str]) -> str:
    """ "report", "development", "mixed" or "other" (objects in neither list) for PartNet
    object folder names."""
    names = set(names)
    if names and names <= set(PARTNET_REPORT):
        return "report"
    if names and names <= set(PARTNET_DEVELOPMENT):
        return "development"
    if names & (set(PARTNET_REPORT) | set(PARTNET_DEVELOPMENT)):
        return "mixed"
    return "other"


def refuse_report(names: Iterable[str] = (), seeds: Iterable[int] = (), kind: str = "") -> None:
    """Raise ValueError if a tuning run would look at report objects or report seeds."""
    bad = sorted(set(names) & set(PARTNET_REPORT))
    if bad:
        raise ValueError(f"report-split objects may not be tuned on: {', '.join(bad)}")
    report = REPORT_SEEDS.get(kind, range(0))
    hits = sorted(s for s in seeds if s in report or (not kind and s >= DEVELOPMENT_BELOW))
    if hits:
        raise ValueError(
            f"report seeds may not be tuned on: {hits[:5]}{' ...' if len(hits) > 5 else ''}"
        )
