"""Table-1-like tracking tables: single, multiple (3-7) and articulated objects in the sim.

Paper Table 1 reports the Euclidean error of part origins while objects move, sampled at
5 Hz. Here each trial builds a seeded tabletop scene of :mod:`artreg.sim.scenes`, moves every
object along its own random smooth trajectory (and an articulated pair's joint from 0 to a
random value), renders the wrist camera at 5 Hz and gives every method each part's segment
(from the simulator's mask). A part's model is its segment in the first frame expressed in
its true link frame at t = 0 (a one-view model, as the tracker builds it from its first
segment), so the error of a part is the distance of the estimated link origin from the true
one (docs/architecture.md, tracking error), in the table plane (the paper's) and in 3D.

Objects are teleported along their trajectories (no physics): the table is about the
tracking, and teleporting keeps every method's input identical and the run fast.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PAPER_TABLE1", "SCENARIOS", "TableTrial", "run_table_trial", "run_tables"]

SCENARIOS: tuple[str, ...] = ("single", "multiple", "articulated")
# The paper's real-robot mean errors of ArtReg (Table 1), cm.
PAPER_TABLE1: dict[str, float] = {"single": 1.31, "multiple": 1.51, "articulated": 1.41}
RATE_HZ = 5.0
FRAMES = 20  # 4 s at 5 Hz
SPEED_M_S = (0.01, 0.03)  # base speed range
YAW_RATE = np.radians(15.0)  # max |yaw rate|, rad/s
MAX_SEGMENT = 1000  # scene points per part and frame


@dataclass(frozen=True)
class TableTrial:
    """One trial: a scenario, a seed, the methods and the rounds each gets per frame."""

    scenario: str
    seed: int
    methods: tuple[str, ...]
    rounds: int = 5


def _build(scenario: str, seed: int) -> Any:
    from artreg.sim.scenes import build_scene, random_scene

    rng = np.random.default_rng([seed, 11])
    if scenario == "single":
        return random_scene(seed, 1, pairs=False)
    if scenario == "multiple":
        return random_scene(seed, int(rng.integers(3, 8)), pairs=False)
    if scenario == "articulated":
        return build_scene(str(rng.choice(["pair-revolute", "pair-prismatic"])), seed)
    raise ValueError(f"scenario must be one of {SCENARIOS}, got {scenario!r}")


def _trajectories(
    scene: Any, rng: np.random.Generator
) -> list[tuple[Any, list[np.ndarray], list[np.ndarray]]]:
    """Per object: (object, base pose per frame, joint positions per frame)."""
    dt = 1.0 / RATE_HZ
    out = []
    for obj in scene.objects:
        T0 = obj.base_pose()
        heading = rng.uniform(-np.pi, np.pi)
        speed = rng.uniform(*SPEED_M_S)
        yaw_rate = rng.uniform(-YAW_RATE, YAW_RATE)
        turn = rng.uniform(-0.3, 0.3)  # heading change rate, rad/s: curved paths
        # (SimObject.joint_positions fails on an object without movable joints)
        q0 = obj.joint_positions() if obj.movable else np.zeros(0)
        info = {j.index: j for j in obj.joint_info()}
        q1 = np.array(
            [
                rng.uniform(0.3, 0.8) * (info[j].upper - info[j].lower) + info[j].lower
                if info[j].upper > info[j].lower
                else q0[k]
                for k, j in enumerate(obj.movable)
            ]
        )
        poses, joints = [], []
        for k in range(FRAMES):
            t = k * dt
            h = heading + turn * t
            T = T0.copy()
            # integrate a curved path in closed form (constant speed and turn rate)
            if abs(turn) > 1e-9:
                T[0, 3] += speed / turn * (np.sin(h) - np.sin(heading))
                T[1, 3] += -speed / turn * (np.cos(h) - np.cos(heading))
            else:
                T[:2, 3] += speed * t * np.array([np.cos(heading), np.sin(heading)])
            c, s = np.cos(yaw_rate * t), np.sin(yaw_rate * t)
            Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            T[:3, :3] = Rz @ T0[:3, :3]
            poses.append(T)
            joints.append(q0 + (q1 - q0) * (k / (FRAMES - 1)))
        out.append((obj, poses, joints))
    return out


def _models(
    segments0: Sequence[np.ndarray], link_T0: Sequence[np.ndarray], eye: np.ndarray
) -> list[Any]:
    """Part models: first-frame segments in their true link frames, normals towards the camera."""
    import open3d as o3d

    from artreg.bench.methods import ModelInput

    models = []
    for seg, T in zip(segments0, link_T0, strict=True):
        local = (seg - T[:3, 3]) @ T[:3, :3]
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(local))
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(12))
        pc.orient_normals_towards_camera_location((eye - T[:3, 3]) @ T[:3, :3])
        models.append(ModelInput(local, np.asarray(pc.normals)))
    return models


def run_table_trial(trial: TableTrial) -> list[dict[str, Any]]:
    """Run one tracking trial; one record per method."""
    from artreg.bench.methods import make_method
    from artreg.bench.metrics import tracking_error

    rng = np.random.default_rng([trial.seed, 12])
    scene = _build(trial.scenario, trial.seed)
    try:
        parts = scene.parts
        trajectories = _trajectories(scene, rng)
        frames, truth = [], []
        for k in range(FRAMES):
            for obj, poses, joints in trajectories:
                obj.set_pose(poses[k])
                if len(obj.movable):
                    obj.set_joint_positions(joints[k])
            frame, gt = scene.world.camera.capture_with_truth()
            cloud = frame.to_point_cloud()
            r, c = cloud.pixels[:, 0], cloud.pixels[:, 1]
            body, link = gt.object_ids[r, c], gt.link_ids[r, c]
            segs = []
            for b, lk in parts:
                pts = cloud.points[(body == b) & (link == lk)]
                if len(pts) > MAX_SEGMENT:
                    pts = pts[np.sort(rng.choice(len(pts), MAX_SEGMENT, replace=False))]
                segs.append(pts)
            frames.append(segs)
            poses_by_body = {o.body_id: o.link_poses() for o, _, _ in trajectories}
            truth.append([poses_by_body[b][lk] for b, lk in parts])
        eye = scene.world.camera.world_T_camera[:3, 3]
    finally:
        scene.close()
    keep = [i for i, s in enumerate(frames[0]) if len(s) >= 30]  # parts seen at t = 0
    models = _models([frames[0][i] for i in keep], [truth[0][i] for i in keep], eye)
    frames = [[f[i] for i in keep] for f in frames]
    truth = [[t[i] for i in keep] for t in truth]
    records = []
    for name in trial.methods:
        method = make_method(name, budget=trial.rounds, seed=trial.seed)
        t0 = time.perf_counter()
        est = method.track(models, truth[0], frames)
        elapsed = time.perf_counter() - t0
        xy, xyz = [], []
        for i in range(len(keep)):
            pos = np.array([e[i][:3, 3] for e in est])
            gt = np.array([t[i] for t in truth])
            exy, e3 = tracking_error(pos, gt)
            xy.append(exy.tolist())
            xyz.append(e3.tolist())
        records.append(
            {
                "scenario": trial.scenario,
                "seed": trial.seed,
                "method": name,
                "n_parts": len(keep),
                "error_xy_m": xy,
                "error_3d_m": xyz,
                "mean_error_xy_m": float(np.mean(xy)),
                "mean_error_3d_m": float(np.mean(xyz)),
                "time_per_frame_s": elapsed / FRAMES,
            }
        )
    return records


def _report(records: list[dict[str, Any]], rounds: int, trials: int) -> str:
    methods = list(dict.fromkeys(r["method"] for r in records))
    lines = [
        "# Tracking tables (simulated, Table-1-like)",
        "",
        f"{trials} seeded trials per scenario, {FRAMES} frames at {RATE_HZ:g} Hz, objects moving "
        f"at {SPEED_M_S[0] * 100:g}-{SPEED_M_S[1] * 100:g} cm/s; every method gets each part's "
        f"mask segment (at most {MAX_SEGMENT} points) and {rounds} rounds per frame. Error: the "
        "part origin's distance from the truth over all frames and parts.",
        "",
        "| scenario | method | mean XY (cm) | median XY (cm) | mean 3D (cm) "
        "| paper (real robot, cm) |",
        "|---|---|---|---|---|---|",
    ]
    for sc in SCENARIOS:
        for m in methods:
            rs = [r for r in records if r["scenario"] == sc and r["method"] == m]
            if not rs:
                continue
            xy = np.concatenate([np.ravel(e) for r in rs for e in r["error_xy_m"]]) * 100
            e3 = np.concatenate([np.ravel(e) for r in rs for e in r["error_3d_m"]]) * 100
            paper = f"{PAPER_TABLE1[sc]:g}" if m == "artreg" else ""
            lines.append(
                f"| {sc} | {m} | {xy.mean():.3f} | {np.median(xy):.3f} | "
                f"{e3.mean():.3f} | {paper} |"
            )
    return "\n".join(lines) + "\n"


def run_tables(
    out: Path,
    seed: int = 0,
    trials: int = 5,
    methods: Sequence[str] = ("artreg", "filterreg", "icp-p2p", "icp-p2l", "pf"),
    rounds: int = 5,
    executor: str = "local",
    workers: int = 1,
    resume: bool = False,
) -> int:
    """Run every scenario ``trials`` times as a sweep (:func:`artreg.sweep.run_sweep`'s
    `executor`, `workers`, `resume`); write ``tracking.json`` and ``tracking.md``."""
    from artreg.sweep import Task, run_sweep
    from artreg.sweep.cli import JOURNAL

    out = Path(out)
    specs = [
        TableTrial(sc, seed * 1000 + k, tuple(methods), rounds)
        for sc in SCENARIOS
        for k in range(trials)
    ]
    run = run_sweep(
        run_table_trial,
        [Task(f"{t.scenario} seed {t.seed}", (t,)) for t in specs],
        name="bench tracking",
        settings={"methods": list(methods), "rounds": rounds},
        executor=executor,
        workers=workers,
        journal=out / JOURNAL,
        resume=resume,
    )
    records = [r for recs in run.records for r in recs]
    doc = {"schema": "artreg.bench.tracking/results", "schema_version": 1, "records": records}
    (out / "tracking.json").write_text(json.dumps(doc, indent=1, allow_nan=False))
    text = _report(records, rounds, trials)
    (out / "tracking.md").write_text(text)
    print(text)
    return 0
