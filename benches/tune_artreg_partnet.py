"""Tune ArtReg's settings for ``artreg bench partnet`` on trials rendered once.

The trials (inputs and ground truth of :func:`artreg.bench.runner.render_trial`) are
rendered once and cached in ``--cache``; each named variant of :class:`ArtRegMethod`'s
settings then runs on the same inputs and prints mean / median ADI per category, the
number of links above 2 % of the object's size, and the CPU time per frame. It refuses the
report split's objects (:data:`artreg.splits.PARTNET_REPORT`), so the settings are never
fitted to the objects the published figures are measured on.

Example (the defaults of ``python/artreg/registration.py`` were chosen this way)::

    nice -n 10 .venv/bin/python benches/tune_artreg_partnet.py \\
        --objects ../shared/data/partnet-mobility --seed 7 --poses 2 --points 40000 \\
        --cache artreg-out/tune-s7.pkl --variants chosen,plane-only,point-r15

``--trace LINK`` also prints, per variant and trial, that link's error along its model's
principal axes round by round and, at the true pose, the plane rows' information and one
Gauss-Newton step along those axes (how the microwave body's drift was diagnosed).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pickle
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from artreg import RegistrationConfig
from artreg.bench.methods import make_method
from artreg.bench.metrics import adi
from artreg.bench.partnet import find_objects
from artreg.bench.runner import plan_trials, render_trial
from artreg.splits import refuse_report

# name -> changes to the method's RegistrationConfig (and ArtRegMethod's own fields):
# "relative"/"absolute" entries are merged into the benchmark's dicts (None removes a key),
# other fields replace the config's.
R15 = {"process_sigma_rotation": 0.15}  # the point-to-point settings' rotation noise
# The translation P0 / process noise (x extent) before issue 6.
P0_5: dict[str, Any] = {
    "relative": {"initial_sigma_translation": 0.05, "process_sigma_translation": 0.005}
}
# Figures (mean / median ADI cm, seed 7, 2 poses of the 10 real objects, 48 links; "hard": 8
# trials of Knife_101085, Dishwasher_12553, Microwave_7310, Eyeglasses_101293) as quoted in
# python/artreg/bench/methods.py.
# The polish level's match (one surface match a point, at sigma_0) in every plane level.
SURF: dict[str, Any] = {
    "measurement": "surface",
    "surface_neighbours": 8,
    "surface_patch": math.inf,
}
VARIANTS: dict[str, dict[str, Any]] = {
    # Issue 6 (mesh normals in the plane rows; seed 7, 2 poses, 48 links): the chosen P0
    # 0.02 / process 0.01 x extent 0.356 / 0.037; the previous P0 0.05 / process 0.005
    # ("p0-5") 0.414 / 0.051 (0.420 / 0.057 with PCA normals, "pca"); "p0-2" 0.424 / 0.051;
    # "p0-2-c3" 0.398 / 0.046.
    "chosen": {},
    # Issue 26 (register under 0.3 s a frame with 10k-point models): fewer searches.
    "cp500": {"coarse_points": 500},
    "cp1000": {"coarse_points": 1000},
    "quad": {"absolute": {"measurement": "quadric"}},
    "cp500-quad": {"coarse_points": 500, "absolute": {"measurement": "quadric"}},
    "cp250-quad": {"coarse_points": 250, "absolute": {"measurement": "quadric"}},
    "cp500-surf": {"coarse_points": 500, "absolute": SURF},
    "cp250-surf": {"coarse_points": 250, "absolute": SURF},
    "cp250-pp500": {"coarse_points": 250, "plane_points": 500},
    "cp250-pp1000": {"coarse_points": 250, "plane_points": 1000},
    "lt1e4": {"level_tolerance": 1e-4},
    "lt3e4": {"level_tolerance": 3e-4},
    "lt1e3": {"level_tolerance": 1e-3},
    "pp250": {"plane_points": 250},
    "pp250-lt3e4": {"plane_points": 250, "level_tolerance": 3e-4},
    "pp250-lt1e3": {"plane_points": 250, "level_tolerance": 1e-3},
    "cp150-pp250-lt1e3": {"coarse_points": 150, "plane_points": 250, "level_tolerance": 1e-3},
    "lt2e3": {"level_tolerance": 2e-3},
    "cp150-quad": {"coarse_points": 150, "absolute": {"measurement": "quadric"}},
    "cp250-quad-s2": {
        "coarse_points": 250,
        "screen_rounds": 2,
        "absolute": {"measurement": "quadric"},
    },
    # Multi-start (issue 6; shifts along the link's first principal axis, fractions of its
    # length; "chosen" is "ms5" now): figures in python/artreg/bench/methods.py.
    "single": {"starts": ()},  # the single start (the setting before)
    "ms5": {"starts": (0.25, -0.25, 0.5, -0.5)},
    "ms5-s5": {"starts": (0.25, -0.25, 0.5, -0.5), "screen_rounds": 5},
    "ms5-t2": {"starts": (0.25, -0.25, 0.5, -0.5), "score_inlier": 0.002, "score_reach": 0.01},
    "ms3": {"starts": (0.4, -0.4)},
    "ms7": {"starts": (0.2, -0.2, 0.4, -0.4, 0.6, -0.6)},
    # Issue 6, the converged floor (the median gap to point-to-plane ICP on links that
    # barely move). A 2 % (or 1 %) x extent gate in the last 1-2 levels, as ICP's last
    # stage has, changed nothing (seed 7: 0.170 / 0.042 with and without; the gate does
    # not bind there). What binds is the anneal: with the last level's process noise at
    # 0.02 x the first's, each update is a heavily damped Gauss-Newton step (the prior
    # outweighs the data in the weakly seen directions), and a door was still moving at
    # the schedule's end (0.42 -> 0.11 cm over the last 20 rounds, ICP 0.03). With the
    # anneal at 0.1 ("an1", now the default) the plane levels converge in 2-3 rounds and
    # then wander by ~0.1-0.8 mm in the directions the partial view leaves weak; the mean
    # of the last 10 rounds' poses did not help (0.115 / 0.027 against 0.106 / 0.024).
    # Whole cloud (`--segments none`, seed 7): 0.1 1.661 / 0.057, 0.02 1.549 / 0.087.
    # The last level alone back at 0.02 (or 0.01) of the first's noise, the levels before
    # it falling to 0.1: 0.128 / 0.037 (0.127 / 0.034); on the 40 hard seed-7 trials 0.219 /
    # 0.038 against 0.214 / 0.031: the low-noise rounds let a converged link drift again.
    "an02": {"anneal": 0.02},  # the setting before
    # the plane levels' rotation noise 0.03 / 0.07 rad (0.05): 0.104 / 0.022, 0.122 / 0.030
    # (0.03 within the seed's noise of 0.05, and no help for the eyeglasses temples that
    # 0.1 leaves at ~2 mm, e.g. Eyeglasses_101284 pose 0 link 1 0.004 -> 0.212 -> 0.181 cm)
    "r03": {"absolute": {"process_sigma_rotation": 0.03}},
    "r07": {"absolute": {"process_sigma_rotation": 0.07}},
    # the coarse levels' rotation noise 0.1 / 0.07 rad (0.15): 0.128 / 0.024, 0.129 / 0.023
    "cr10": {"coarse": {"measurement": "point", "process_sigma_rotation": 0.1}},
    "cr07": {"coarse": {"measurement": "point", "process_sigma_rotation": 0.07}},
    # A thin link's noise clipped so its points' spread stays within this fraction of its
    # thickness (RegistrationConfig.thin_cap, 0.3 now; "tc0" the setting before), in the plane
    # levels and with "-cN" also in the coarse levels (from level "fN"): figures in
    # artreg/registration.py (_THIN_CAP). Eyeglasses only (`--only Eyeglasses_101284,
    # Eyeglasses_101293`, seed 7, 2 poses, 12 links), mean / median cm: tc0 0.077 / 0.032,
    # tc2 0.073 / 0.027, tc3 0.054 / 0.023, tc5 0.068 / 0.032, tc3-c1 0.138 / 0.015, tc3-c2
    # 0.084 / 0.021, tc3-c5 0.183 / 0.016, tc3-c1f2 0.093 / 0.015, tc3-c1f3 0.084 / 0.015,
    # tc3-c2f2 0.095 / 0.020 (the coarse caps fix Eyeglasses_101284 pose 0's temples and lose
    # one of Eyeglasses_101293 pose 0's). An earlier form that scaled the whole plane
    # schedule of a thin link by one factor (not clipped per level) at 0.15 / 0.25 / 0.5:
    # 0.091 / 0.066, 0.076 / 0.057, 0.055 / 0.024.
    # Microwave_7310's body (link_1, the door's parent; it starts at its true pose) with the
    # door nearly closed (issue 6; seed 7, 10 poses, `--only Microwave_7310 --cache
    # artreg-out/tune-s7-mw10.pkl`, chosen 0.157 / 0.071 cm, "an02" 0.180 / 0.076): pose 4
    # (door at 0.15) ends 0.37 cm off (0.53 at 0.02), ~all of it along the body's first
    # principal axis, horizontal and tangent to its top face, which is ~80 % of its
    # segment. The plane rows' translation information at the truth there is 40 / 351 /
    # 1609 along the principal axes (59-105 along the first with the door opened further).
    # Per-round traces (`--trace 1`, the body's index): the multi-start keeps the joint-0
    # start (the shifted ones score lower); the coarse levels push the body 0.7-0.9 cm off;
    # the plane levels bring the other axes back within ~5 rounds, but along the first they
    # settle at 0.37 cm from every start tried: the coarse fit, the true pose, and with no
    # coarse levels. The nearest-neighbour plane cost is not at its minimum at the truth
    # along that axis: one Gauss-Newton step of it from the true pose moves 0.12 cm along it
    # (the points within 0.5 % of the size of the model's planes; 0.14 with all, 16 of 2000
    # farther). The mean nearest-model-point distance is 0.8 cm on this 1.5 m body's
    # 40000-point model. Not kept: restarting the plane levels from the joint-0 pose when it
    # beats the coarse fit's score (with the score's inlier distance at 0.05 / 0.1 / 0.2 %
    # of the size): 0.157 / 0.071 each, pose 4 unchanged. Point-to-plane ICP gets 0.26 /
    # 0.09 here (its body 0.15 cm at pose 4, 0.41 at pose 7).
    # The same axis on seed 0 (the reported trials; traced, not tuned on): poses 4 / 5 / 8
    # (door at 0.05 / 0.21 / 0.01; information 39 / 53 / 43 along it) end 0.72 / 0.28 /
    # -0.41 cm along it. In pose 8 the plane levels carried it across the truth (0.20 ->
    # 0.03 -> -0.21 -> -0.41 cm). The cost is flat and bumpy along a weakly seen axis, and
    # the end point depends on the path (so the anneal 0.02 helped seed 0, pose 4 0.64 ->
    # 0.14 cm, and hurt seed 7).
    # The plane levels' match on the surface (measurement "surface", issue 6): of the k
    # nearest model points, the one whose tangent plane passes nearest to the scene point
    # (with "-pN" the one whose disc of N model spacings lies nearest); "sfK" in every plane
    # level, "poN-sfK" in the last N levels only ("po1-sf8" is "chosen" now, "po0" the
    # setting before). Figures in python/artreg/bench/methods.py (ARTREG_POLISH_LEVELS);
    # seed 7, 2 poses, 48 links, mean / median cm: sf2 -, sf4 0.171 / 0.009, sf8 0.160 /
    # 0.005, sf1 (the nearest point's plane, fixed for the sigma points) 0.192 / 0.041,
    # sf8-p05 0.182 / 0.028, sf8-p1 0.182 / 0.020, sf8-p2 0.169 / 0.009, sf16-p1 0.175 /
    # 0.020. On Microwave_7310 at 10 seed-7 poses (`--cache artreg-out/tune-s7-mw10.pkl`):
    # po0 0.157 / 0.071, sf2 0.157 / 0.040, sf4 0.097 / 0.010, sf8 0.084 / 0.005, sf16 0.079
    # / 0.004, po1-sf8 0.085 / 0.005, po2-sf8 0.085 / 0.005, po1-sf4 0.095 / 0.010.
    "po0": {"polish_levels": 0},
    "sf2": {
        "absolute": {"measurement": "surface", "surface_neighbours": 2, "surface_patch": np.inf}
    },
    "sf4": {
        "absolute": {"measurement": "surface", "surface_neighbours": 4, "surface_patch": np.inf}
    },
    "sf8": {
        "absolute": {"measurement": "surface", "surface_neighbours": 8, "surface_patch": np.inf}
    },
    "sf16": {
        "absolute": {"measurement": "surface", "surface_neighbours": 16, "surface_patch": np.inf}
    },
    "sf1": {"absolute": {"measurement": "surface", "surface_neighbours": 1}},
    **{
        f"po{n}-sf{k}{p_name}": {
            "polish_levels": n,
            "polish": {
                "measurement": "surface",
                "surface_neighbours": k,
                "surface_patch": patch,
            },
        }
        for n in (1, 2, 3)
        for k in (1, 2, 4, 8)
        for p_name, patch in (("", np.inf), ("-p2", 2.0), ("-p1", 1.0), ("-p05", 0.5))
    },
    # every sigma point picks its own surface match ("smK"; in every plane level, or
    # "po1-smK" in the last only). Seed 7, 48 links: po1-sm8 0.082 / 0.003, sm8 0.088 /
    # 0.003; microwave 10 poses po1-sm8 0.086 / 0.004; the hard 10-pose set 0.198 / 0.007
    # (po1-sf8 0.191 / 0.006); Table_22339 + Eyeglasses_101284 at 10 poses (`--only
    # Table_22339,Eyeglasses_101284 --poses 10`) po0 0.130 / 0.019, po1-sf8 0.166 / 0.002,
    # po1-sf1 0.169 / 0.034, po1-sf2 0.156 / 0.013, po1-sf4 0.155 / 0.006, po1-sm8 0.121 /
    # 0.003, sm8 0.139 / 0.004. Not kept (a tie with po1-sf8 on seed 7, see methods.py).
    **{
        f"{pre}sm{k}": {
            **({"polish_levels": 1} if pre else {}),
            ("polish" if pre else "absolute"): {
                "measurement": "surface",
                "surface_neighbours": k,
                "surface_patch": np.inf,
                "surface_sigma_matches": True,
            },
        }
        for pre in ("", "po1-")
        for k in (4, 8)
    },
    # the surface level's rotation noise (RegistrationConfig.polish's process_sigma_rotation,
    # before the level's factor; "po1-sf8" keeps the plane levels' 0.05 rad, the setting
    # before; "chosen" is "po1-sf8-r01" now; figures in methods.py), and with "-t2" its
    # translation noise too (2 mm before the factor, on every object; 0.01 x extent otherwise)
    **{
        f"po1-sf8-r{name}{t_name}": {
            "polish": {
                "measurement": "surface",
                "surface_neighbours": 8,
                "surface_patch": np.inf,
                "process_sigma_rotation": rot,
                **t_rel,
            }
        }
        for name, rot in (("02", 0.02), ("01", 0.01), ("005", 0.005))
        for t_name, t_rel in (("", {}), ("-t2", {"process_sigma_translation": 0.002}))
    },
    "sf8-p05": {"absolute": {"measurement": "surface", "surface_patch": 0.5}},
    "sf8-p1": {"absolute": {"measurement": "surface", "surface_patch": 1.0}},
    "sf8-p2": {"absolute": {"measurement": "surface", "surface_patch": 2.0}},
    "sf16-p1": {
        "absolute": {"measurement": "surface", "surface_neighbours": 16, "surface_patch": 1.0}
    },
    "tc0": {"thin_cap": 0.0},
    "tc2": {"thin_cap": 0.2},
    "tc3": {"thin_cap": 0.3},
    "tc5": {"thin_cap": 0.5},
    "tc3-c5": {"thin_cap": 0.3, "thin_cap_coarse": 0.5},
    "tc3-c1": {"thin_cap": 0.3, "thin_cap_coarse": 1.0},
    "tc3-c2": {"thin_cap": 0.3, "thin_cap_coarse": 2.0},
    "tc3-c1f2": {"thin_cap": 0.3, "thin_cap_coarse": 1.0, "thin_coarse_from": 2},
    "tc3-c1f3": {"thin_cap": 0.3, "thin_cap_coarse": 1.0, "thin_coarse_from": 3},
    "tc3-c2f2": {"thin_cap": 0.3, "thin_cap_coarse": 2.0, "thin_coarse_from": 2},
    "an05": {"anneal": 0.05},
    "an1": {"anneal": 0.1},
    "an2": {"anneal": 0.2},
    "c3": {"coarse_levels": 3},
    "an1-c3": {"anneal": 0.1, "coarse_levels": 3},
    "an07": {"anneal": 0.07},
    "an14": {"anneal": 0.14},
    "an1-s5": {"anneal": 0.1, "absolute": {"sensor_sigma": 0.0005}},
    "an1-sr2": {"anneal": 0.1, "screen_rounds": 2},
    "p0-5": P0_5,
    "p0-2": {"relative": {"process_sigma_translation": 0.005}},
    "p0-2-c3": {"relative": {"process_sigma_translation": 0.005}, "coarse_levels": 3},
    "p0-5-pca": {"model_normals": False, **P0_5},  # 0.420 / 0.057 (the settings before)
    # The figures below were measured before issue 6, i.e. on top of "p0-5-pca" (PCA
    # normals, P0 0.05 / process 0.005 x extent); the variants now apply to the new default.
    "plane-only": {"coarse_levels": 0},  # 0.283 / 0.049; hard 0.599 / 0.065
    "point-r15": {"coarse_levels": 0, "absolute": {"measurement": "point", **R15}},  # 0.537 / 0.147
    "plane-r15": {"coarse_levels": 0, "absolute": R15},  # 0.384 / 0.052
    "a005": {"coarse_levels": 0, "anneal": 0.005},  # 0.297 / 0.050
    # hard subset, plane only:
    "t01": {"coarse_levels": 0, "relative": {"process_sigma_translation": 0.01}},  # 0.579 / 0.052
    "r15-t01": {
        "coarse_levels": 0,
        "absolute": R15,
        "relative": {"process_sigma_translation": 0.01},
    },  # 7.37 / 0.062
    "r15-i2": {"coarse_levels": 0, "absolute": R15, "relative": {"initial_sigma_translation": 0.2}},
    "r15-g3": {"coarse_levels": 0, "absolute": R15, "relative": {"gate": 0.3}},  # 8.47 / 0.071
    "r03-i1": {  # 5.40 / 0.075 (an eyeglasses temple lost)
        "coarse_levels": 0,
        "absolute": {"process_sigma_rotation": 0.03, "initial_sigma_rotation": 0.1},
    },
}


def _variant(name: str, budget: int) -> Any:
    """The benchmark's method with the variant's changes: fields of its
    :class:`~artreg.RegistrationConfig` go there, the rest (sequence settings, normals) to
    the method."""
    method = make_method("artreg", budget=budget)
    reg_fields = {f.name for f in dataclasses.fields(RegistrationConfig)}
    changes, reg_changes = {}, {}
    for key, value in VARIANTS[name].items():
        target, holder = (
            (reg_changes, method.registration) if key in reg_fields else (changes, method)
        )
        if key in ("relative", "absolute", "sequence_relative", "sequence_absolute"):
            merged = {**getattr(holder, key), **value}
            value = {k: v for k, v in merged.items() if v is not None}
        target[key] = value
    registration = dataclasses.replace(method.registration, **reg_changes)
    return dataclasses.replace(method, registration=registration, **changes)


def _rendered(args: argparse.Namespace) -> list[tuple[Any, Any]]:
    if args.cache and args.cache.exists():
        with args.cache.open("rb") as f:
            cached: list[tuple[Any, Any]] = pickle.load(f)
        return cached
    only = {s for s in args.only.split(",") if s}
    # with --only, render just those objects (the cache then holds only them)
    sources = [str(p) for p in find_objects(args.objects) if not only or Path(p).name in only]
    refuse_report(names=[Path(p).name for p in sources])
    specs = plan_trials(
        sources,
        ["artreg"],
        poses=args.poses,
        protocol=args.protocol,
        segments=args.segments,
        seed=args.seed,
        n_model_points=args.points,
        noise=args.noise,
    )
    out = []
    for k, spec in enumerate(specs):
        r = render_trial(spec)
        # the object holds paths; keep what we print, and which links its joints move
        r.obj = (r.obj.name, r.obj.category, [r.obj.moves(lk.name) for lk in r.obj.mesh_links])
        out.append((spec, r))
        print(f"rendered {k + 1}/{len(specs)} {r.obj[0]}", flush=True)
    if args.cache:
        args.cache.parent.mkdir(parents=True, exist_ok=True)
        with args.cache.open("wb") as f:
            pickle.dump(out, f)
    return out


def _principal_axes(points: np.ndarray) -> np.ndarray:
    """Rows: the model's principal axes in its frame, longest first."""
    return np.linalg.svd(points - points.mean(axis=0), full_matrices=False)[2]


def _diagnose(name: str, budget: int, r: Any, k: int) -> None:
    """Print link ``k``'s per-round error along its model's principal axes (the error of
    its centroid, cm, and its rotation, mrad) for every run of the static fit (the
    multi-start's screenings, then the rest), and at the true pose the plane rows'
    translation information along those axes (sum of n n^T over the segment's
    nearest-model-point normals) and the step one Gauss-Newton iteration of that cost takes
    from there (cm). A diagnosis aid: it wraps ``artreg.registration._run`` for one run."""
    from scipy.spatial import cKDTree
    from scipy.spatial.transform import Rotation

    import artreg.registration as registration
    from artreg.bench.methods import _segments

    model, truth = r.models[k], r.truth[-1][k]
    axes, centroid = _principal_axes(model.points), model.points.mean(axis=0)
    inv_truth = np.linalg.inv(truth)

    def err(T: np.ndarray) -> str:
        D = inv_truth @ T  # the error in the link's frame
        dc = D[:3, :3] @ centroid + D[:3, 3] - centroid
        w = Rotation.from_matrix(D[:3, :3]).as_rotvec()
        a = 100 * adi(model.points, truth, T)
        return (
            f"adi {a:6.3f}  dcen {np.round(100 * axes @ dc, 3)}  rot {np.round(1e3 * axes @ w, 2)}"
        )

    seg = _segments(r.frames[0], len(r.models))[k]
    local = seg @ inv_truth[:3, :3].T + inv_truth[:3, 3]
    dist, idx = cKDTree(model.points).query(local)
    n = model.normals[idx]
    res = np.einsum("ij,ij->i", local - model.points[idx], n)
    near = np.abs(res) < 0.005 * r.extent  # within the fit score's inlier distance
    print(f"  link {k}: {len(seg)} points, {int((~near).sum())} > 0.5 % of the size off")
    print(f"  mean nearest-model distance {100 * dist.mean():.2f} cm")
    print(f"  information along the axes {np.round(np.diag(axes @ n.T @ n @ axes.T))}")
    for label, m in (("all points", np.ones(len(seg), bool)), ("near points", near)):
        step = axes @ -np.linalg.solve(n[m].T @ n[m], n[m].T @ res[m])
        print(f"  one Gauss-Newton step from the truth, {label}: {np.round(100 * step, 3)} cm")
    runs: list[list[np.ndarray]] = []
    original = registration._run

    def traced(schedule: Any, kk: int, sg: Any, part: Any) -> None:
        mine = sg.shape == seg.shape and np.array_equal(sg, seg)  # link k's registration
        if mine:
            runs.append([])
        for round_ in schedule:
            original([round_], kk, sg, part)
            if mine:
                runs[-1].append(part.pose)

    registration._run = traced  # type: ignore[assignment]
    try:
        _variant(name, budget).track(r.models, r.init, r.frames)
    finally:
        registration._run = original  # type: ignore[assignment]
    for i, poses in enumerate(runs):
        print(f"  run {i} ({len(poses)} rounds)")
        for j, T in enumerate(poses):
            print(f"   {j:2d} {err(T)}")


def main() -> None:
    """Run the variants; print one table each, and write them to ``--json``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--objects", required=True)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--poses", type=int, default=2)
    p.add_argument("--points", type=int, default=40000)
    p.add_argument("--protocol", choices=("static", "sequence"), default="static")
    p.add_argument("--segments", choices=("mask", "none"), default="mask")
    p.add_argument("--budget", type=int, default=50)
    p.add_argument("--noise", default="none", help="sensor profile of the frames (none, kinect)")
    p.add_argument("--cache", type=Path, default=None)
    p.add_argument("--variants", default="default")
    p.add_argument("--only", default="", help="comma-separated object names to run")
    p.add_argument("--json", type=Path, default=None)
    p.add_argument(
        "--trace",
        type=int,
        default=None,
        metavar="LINK",
        help="print per-round traces of this link (index) for each variant and trial",
    )
    args = p.parse_args()
    trials = _rendered(args)
    only = {s for s in args.only.split(",") if s}
    results: dict[str, Any] = {}
    for name in args.variants.split(","):
        rounds = args.budget if args.protocol == "static" else max(1, args.budget // 10)
        per_cat: dict[str, list[float]] = defaultdict(list)
        moving: list[float] = []
        bad, cpu, n_frames, rows = 0, 0.0, 0, []
        for spec, r in trials:
            if only and r.obj[0] not in only:
                continue
            method = _variant(name, rounds)
            t0 = time.process_time()
            est = method.track(r.models, r.init, r.frames)
            cpu += time.process_time() - t0
            n_frames += len(r.frames)
            errs = [
                adi(m.points, g, e) for m, g, e in zip(r.models, r.truth[-1], est[-1], strict=True)
            ]
            per_cat[r.obj[1]] += errs
            moving += [e for e, m in zip(errs, r.obj[2], strict=True) if m]
            bad += sum(e > 0.02 * r.extent for e in errs)
            rows.append({"object": r.obj[0], "pose": spec.pose_index, "adi_m": errs})
            if args.trace is not None:
                print(f"trace {name} {r.obj[0]} pose {spec.pose_index}")
                _diagnose(name, rounds, r, args.trace)
        every = [e for v in per_cat.values() for e in v]
        print(f"== {name}: {VARIANTS[name]}")
        print(
            f"all          mean {100 * np.mean(every):6.3f}  median {100 * np.median(every):6.3f}"
            f"  off {bad}/{len(every)}  cpu/frame {cpu / max(n_frames, 1):.2f} s"
        )
        print(
            f"moving links mean {100 * np.mean(moving):6.3f}  median {100 * np.median(moving):6.3f}"
            f"  ({len(moving)})"
        )
        for cat in sorted(per_cat):
            v = per_cat[cat]
            print(f"{cat:<12} mean {100 * np.mean(v):6.3f}  median {100 * np.median(v):6.3f}")
        results[name] = {"settings": repr(VARIANTS[name]), "trials": rows}
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
