"""The perception pipeline on 640 x 480 simulated frames: per-stage time, and accuracy.

Usage::

    .venv/bin/python benches/bench_perception.py [--repeat 15]      # timing (markdown)
    .venv/bin/python benches/bench_perception.py --accuracy [--scenes 100]
    .venv/bin/python benches/bench_perception.py --arm --scenes 10   # arm in view, end to end
    .venv/bin/python benches/bench_perception.py --table --scenes 20  # table band
    .venv/bin/python benches/bench_perception.py --total [--repeat 15] # whole pipeline, CPU

Timing: ``segment_frame`` on one frame of a fixed 7-part scene (``tests/test_perception_scenes``
generator, seed 50003, plain light), median wall and process-CPU time per stage over
``--repeat`` runs after one warm-up; and the robot-body removal on a frame with the tactile
arm in view (``artreg.sim.scenes.random_scene(1, arm_touching=True)``), ray cast on every
point, ray cast on a coarse pixel grid refined at the outline (what ``segment_frame`` does),
and the point-to-mesh distance query, all Open3D ``RaycastingScene``.

    .venv/bin/python benches/bench_perception.py --stacked --scenes 20 --first-seed 300

Accuracy: count rate and mean per-part IoU (Hungarian matching, full-resolution masks) over
``--scenes`` scenes per condition, with the tests' generator and with ``artreg.sim.scenes``
(condition i on seeds ``--sim-seeds`` + 1000 i + k; the default 90000 is the range the
previous round reported on; the edge-on step was tuned on 80000-82099, the leftover step
(stacked strips) and the foot band on 80000-82099 and 85000-87099, reported on 93000-95099);
``--dump DIR`` writes every miscounted sim scene (RGB, depth, truth, labels) for a look.

    .venv/bin/python benches/bench_perception.py --frames [--baseline DIR] [--repeat 15]

Frames: the whole ``segment_frame`` on simulated 640 x 480 frames (the tests' generator,
seeds 50003 to 50002 + ``--sim-frames`` in each condition) and the three real Kinect frames of
``/work/shared/data/real-kinect`` (``tests/support/real_kinect.py``; skipped without them):
median wall and process-CPU ms per frame over ``--repeat`` runs after a warm-up, and the
part count. With ``--baseline DIR`` (a directory holding another build's ``artreg`` package,
e.g. ``pip install --no-deps --target DIR main.whl``) each side runs in its own subprocess
on the same saved frames, alternated ``--rounds`` times, and the table puts them side by side.

Stacked: the revolute-top pairs of the interaction trials at 320 x 240
(``tests/test_perception_stacked.py``; tuned on seeds 0-19 and 100-129, the test uses
200-219).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from artreg.perception import robot_points_mask, segment_frame
from test_perception_scenes import CONDITIONS, render_scene, run_condition
from test_perception_sim import sim_scene_result


def _machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared; "
        f"1-min load {load:.1f} at start), Python {platform.python_version()}, numpy "
        f"{np.__version__}; one thread"
    )


class _CpuClock:
    """Stands in for ``time`` in the segment module: its stage timings become CPU seconds.

    On a shared machine wall time measures the neighbours' load as much as the code; the
    process CPU time of each stage is what the stage costs.
    """

    perf_counter = staticmethod(time.process_time)


def _stage_times(frame, repeat: int, cpu: bool, robot_state=None) -> dict[str, list[float]]:
    module = sys.modules["artreg.perception.segment"]
    saved = module.time
    module.time = _CpuClock if cpu else saved
    try:
        out: dict[str, list[float]] = {}
        for _ in range(repeat):
            for k, v in segment_frame(frame, robot_state).timings.items():
                out.setdefault(k, []).append(v)
        return out
    finally:
        module.time = saved


def timing(repeat: int) -> None:
    frame, _ = render_scene("plain", "normal", 50003)
    seg = segment_frame(frame)  # warm-up (imports, Open3D initialisation)
    walls = _stage_times(frame, repeat, cpu=False)
    cpus = _stage_times(frame, repeat, cpu=True)
    kept = int((seg.labels >= 0).sum())
    print(f"Machine: {_machine()}\n")
    print(
        f"Scene: 640 x 480, {len(seg.parts)} parts, {int((frame.depth > 0).sum())} valid "
        f"pixels, {kept} pixels labelled; {repeat} runs, median\n"
    )
    print("| stage | CPU ms | wall ms |\n|---|---:|---:|")
    for k, v in walls.items():
        cpu = 1000 * statistics.median(cpus[k])
        print(f"| {k} | {cpu:.1f} | {1000 * statistics.median(v):.1f} |")
    print()

    from artreg.sim.scenes import random_scene

    scene = random_scene(1, arm_touching=True)
    frame = scene.world.camera.capture()
    states = [a.state() for a in scene.world.arms.values()]
    scene.close()
    cloud = frame.to_point_cloud()
    above = cloud.points[:, 2] > 0.006
    pts, pix = cloud.points[above], cloud.pixels[above]
    view = frame.world_T_camera[:3, 3]
    tris = sum(len(m.faces) for s in states for m in s.link_meshes)
    print(f"Robot removal: {len(pts)} points above the table, 2 arms, {tris} triangles\n")
    print("| method | CPU ms | wall ms |\n|---|---:|---:|")
    for name, kw in (
        ("ray cast from the camera, every point", {"viewpoint": view}),
        ("ray cast, coarse grid refined at the outline", {"viewpoint": view, "pixels": pix}),
        ("distance", {}),
    ):
        robot_points_mask(pts, states, **kw)
        t, c = [], []
        for _ in range(max(3, repeat // 3)):
            t0, c0 = time.perf_counter(), time.process_time()
            robot_points_mask(pts, states, **kw)
            t.append(time.perf_counter() - t0)
            c.append(time.process_time() - c0)
        cpu, wall = 1000 * statistics.median(c), 1000 * statistics.median(t)
        print(f"| {name} | {cpu:.1f} | {wall:.1f} |")
    segment_frame(frame, states)
    n = max(3, repeat // 3)
    walls = _stage_times(frame, n, cpu=False, robot_state=states)
    cpus = _stage_times(frame, n, cpu=True, robot_state=states)
    med = {k: 1000 * statistics.median(v) for k, v in walls.items()}
    cmed = {k: 1000 * statistics.median(v) for k, v in cpus.items()}
    print(
        f"\nWhole pipeline with the arm in view: {cmed['total']:.1f} ms CPU, "
        f"{med['total']:.1f} ms wall (robot stage {cmed['robot']:.1f} ms CPU, "
        f"{med['robot']:.1f} ms wall)"
    )


def accuracy(n_scenes: int, sim_seeds: int, tests_generator: bool, dump: Path | None) -> None:
    print(f"Machine: {_machine()}\n")
    print("| generator | condition | scenes | parts | count right | mean part IoU |")
    print("|---|---|---:|---:|---:|---:|")
    for i, (background, lighting) in enumerate(CONDITIONS if tests_generator else []):
        r = run_condition(background, lighting, n_scenes, seed=70 + i)
        print(
            f"| tests | {background}, {lighting} light | {n_scenes} | {r['parts']} | "
            f"{100 * r['count_rate']:.1f} % | {r['mean_iou']:.3f} |",
            flush=True,
        )
    misses = []
    for i, (background, lighting) in enumerate(CONDITIONS):
        ok, ious, failed = [], [], 0
        for k in range(n_scenes):
            # Condition i uses seeds sim_seeds + 1000 i + k (see the module docstring for
            # which ranges tuned what).
            seed = sim_seeds + 1000 * i + k
            r = sim_scene_result(seed, background, lighting, dump=dump)
            if r is None:  # see the report: some sine-shape URDFs fail to load
                failed += 1
                continue
            n_true, n_found, per_part = r
            ok.append(n_true == n_found)
            ious.extend(per_part)
            if n_true != n_found:
                misses.append(f"{seed} ({lighting} light): {n_true} parts, {n_found} found")
        print(
            f"| artreg.sim.scenes | {background}, {lighting} light | {len(ok)} "
            f"(+{failed} failed to load) | {len(ious)} | {100 * np.mean(ok):.1f} % | "
            f"{np.mean(ious):.3f} |",
            flush=True,
        )
    print("\nMissed counts (artreg.sim.scenes):", "; ".join(misses) or "none")


def stacked(n_scenes: int, first_seed: int) -> None:
    """The interaction trials' revolute-top pairs at 320 x 240 (tests/test_perception_stacked
    scenes): is the lower part its own segment, and with what IoU."""
    from test_perception_stacked import MIN_VISIBLE_PIXELS, _stacked

    print(f"Machine: {_machine()}\n")
    own, ious, extra, small = 0, [], 0, 0
    counted = 0
    for seed in range(first_seed, first_seed + n_scenes):
        r = _stacked(seed)
        lower = r["seen"].get(-1, 0)
        extra += len(set(r["majority"])) != len(r["majority"]) or min(r["majority"]) < -1
        if lower < MIN_VISIBLE_PIXELS:
            small += -1 in r["majority"]
            continue
        counted += 1
        own += -1 in r["majority"]
        ious.append(r["iou"][-1])
    print(
        f"Seeds {first_seed}-{first_seed + n_scenes - 1}: lower part >= {MIN_VISIBLE_PIXELS} "
        f"pixels in {counted} scenes, its own segment in {own} (mean IoU {np.mean(ious):.3f}); "
        f"scenes with a segment of table, arm or a second piece of a part: {extra}; lower "
        f"parts under {MIN_VISIBLE_PIXELS} pixels found anyway: {small}"
    )


def total(repeat: int) -> None:
    """Median process CPU time of the whole ``segment_frame`` on the timing frame (one line:
    run it alternately against another checkout's package, via PYTHONPATH, to compare)."""
    import artreg

    frame, _ = render_scene("plain", "normal", 50003)
    segment_frame(frame)
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        segment_frame(frame)
        times.append(time.process_time() - t0)
    print(f"{artreg.__file__}: {1000 * statistics.median(times):.1f} ms CPU (median of {repeat})")


def arm_in_view(n_scenes: int, first_seed: int = 0) -> None:
    """End-to-end figures with the tactile arm touching an object (renderer's mask as truth)."""
    from test_perception_sim import _arm_scene

    print(f"Machine: {_machine()}\n")
    print(
        "| seed | arm pixels | object kept | arm share of parts | table share of parts | "
        "coarse cast vs every ray: differ / missed / added off the arm |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    for seed in range(first_seed, first_seed + n_scenes):
        r = _arm_scene(seed)
        print(
            f"| {seed} | {r['arm_points']} | {100 * r['object_kept']:.2f} % | "
            f"{100 * r['arm_share_in_parts']:.3f} % | {100 * r['table_share_in_parts']:.3f} % | "
            f"{100 * r['coarse_differs']:.3f} % / {r['coarse_misses']} / "
            f"{r['coarse_adds_off_arm']} |",
            flush=True,
        )


def table_noise(n_scenes: int) -> None:
    """The table's residuals to the fitted plane, and its share of the parts' pixels."""
    from artreg.sim.scenes import random_scene

    res, share = [], []
    for k in range(n_scenes):
        scene = random_scene(90000 + k)
        frame, truth = scene.world.camera.capture_with_truth()
        states = [a.state() for a in scene.world.arms.values()]
        scene.close()
        seg = segment_frame(frame, states)
        cloud = frame.to_point_cloud()
        on_table = truth.object_ids[cloud.pixels[:, 0], cloud.pixels[:, 1]] < 0
        h = seg.plane.signed_distance(cloud.points)
        res.append(h[on_table & (np.abs(h) < 0.02)])
        labelled = seg.labels >= 0
        share.append((labelled & (truth.object_ids < 0)).sum() / max(labelled.sum(), 1))
    r = np.concatenate(res)
    print(
        f"{n_scenes} scenes, {r.size} table points: residual std {1000 * r.std():.2f} mm, "
        f"above 3 mm {(r > 0.003).mean():.1e}, above 4 mm {(r > 0.004).mean():.1e}; table "
        f"share of the labelled pixels {100 * np.mean(share):.4f} % (worst scene "
        f"{100 * np.max(share):.4f} %)"
    )


def _frames_file(path: Path, sim_frames: int) -> list[str]:
    """Save the --frames frames (simulated: seeds 50003, 50004, ... per condition; then
    real) to ``path`` (.npz); return their names."""
    from support import real_kinect

    frames = {
        f"sim {bg}, {light} light, seed {seed}": render_scene(bg, light, seed)[0]
        for bg, light in CONDITIONS
        for seed in range(50003, 50003 + sim_frames)
    }
    for p in real_kinect.frame_paths():
        frames[f"Kinect {p.stem.removeprefix('frame_')}"] = real_kinect.load_frame(p)
    arrays = {}
    for i, f in enumerate(frames.values()):
        k = f.intrinsics
        arrays[f"rgb{i}"], arrays[f"depth{i}"] = f.rgb, f.depth
        arrays[f"pose{i}"] = f.world_T_camera
        arrays[f"intr{i}"] = np.array([k.width, k.height, k.fx, k.fy, k.cx, k.cy])
    np.savez(path, **arrays)
    return list(frames)


def _frames_worker(path: Path, repeat: int) -> None:
    """Segment every frame of ``path``; print ``[{cpu_ms, wall_ms, parts}, ...]`` as JSON and
    save the label images beside it (``<path>.labels-<pid>.npz``, named in the JSON)."""
    from artreg.robots import CameraIntrinsics, RGBDFrame

    data = np.load(path)
    out, labels = [], {}
    for i in range(len([k for k in data.files if k.startswith("rgb")])):
        w, h, fx, fy, cx, cy = data[f"intr{i}"]
        intr = CameraIntrinsics(width=int(w), height=int(h), fx=fx, fy=fy, cx=cx, cy=cy)
        frame = RGBDFrame(
            rgb=data[f"rgb{i}"],
            depth=data[f"depth{i}"],
            intrinsics=intr,
            world_T_camera=data[f"pose{i}"],
        )
        seg = segment_frame(frame)  # warm-up
        parts, labels[f"labels{i}"] = len(seg.parts), seg.labels
        cpu, wall = [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            segment_frame(frame)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        out.append(
            {
                "cpu_ms": 1000 * statistics.median(cpu),
                "wall_ms": 1000 * statistics.median(wall),
                "parts": parts,
            }
        )
    saved = path.with_name(f"{path.stem}.labels-{os.getpid()}.npz")
    np.savez(saved, **labels)
    print(json.dumps({"frames": out, "labels": str(saved)}))


def _run_worker(path: Path, repeat: int, pythonpath: str | None) -> dict:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    cmd = [sys.executable, __file__, "--frames-worker", str(path), "--repeat", str(repeat)]
    done = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _index(key: str) -> int:
    return int(key.removeprefix("labels"))


def frames_table(repeat: int, baseline: Path | None, rounds: int, sim_frames: int) -> None:
    """Whole-pipeline time and part count per frame, optionally beside a baseline build."""
    print(f"Machine: {_machine()}\n")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "frames.npz"
        names = _frames_file(path, sim_frames)
        sides = {"now": None} if baseline is None else {"before": str(baseline), "now": None}
        runs: dict[str, list[dict]] = {k: [] for k in sides}
        for _ in range(rounds if baseline is not None else 1):
            for side, pp in sides.items():
                runs[side].append(_run_worker(path, repeat, pp))
        # Pixels whose label differs between the sides (labels are numbered largest first,
        # so the same segmentation gives the same image).
        differ = []
        if baseline is not None:
            a, b = (np.load(runs[s][0]["labels"]) for s in ("before", "now"))
            differ = [float((a[k] != b[k]).mean()) for k in sorted(a.files, key=_index)]
    cols = " | ".join(f"{s}: CPU ms | {s}: wall ms | {s}: parts" for s in sides)
    extra = " | CPU ratio now/before | pixels labelled differently" if baseline else ""
    before = f"; before: the package in {baseline}" if baseline else ""
    print(f"{len(names)} frames, {repeat} runs each, median; rounds: {rounds}{before}\n")
    print(f"| frame | {cols}{extra} |")
    print("|---|" + "---:|" * (3 * len(sides) + 2 * (baseline is not None)))
    for i, name in enumerate(names):
        row, cpu = [], {}
        for side in sides:
            # The median over the rounds of each round's median.
            cpu[side] = statistics.median(r["frames"][i]["cpu_ms"] for r in runs[side])
            wall = statistics.median(r["frames"][i]["wall_ms"] for r in runs[side])
            parts = "/".join(sorted({str(r["frames"][i]["parts"]) for r in runs[side]}))
            row += [f"{cpu[side]:.1f}", f"{wall:.1f}", parts]
        if baseline is not None:
            row += [f"{cpu['now'] / cpu['before']:.2f}", f"{100 * differ[i]:.2f} %"]
        print(f"| {name} | " + " | ".join(row) + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--accuracy", action="store_true")
    ap.add_argument("--scenes", type=int, default=100)
    ap.add_argument("--arm", action="store_true", help="arm-in-view figures (--scenes seeds)")
    ap.add_argument("--table", action="store_true", help="table noise and contamination")
    ap.add_argument("--total", action="store_true", help="whole-pipeline CPU time, one line")
    ap.add_argument("--sim-seeds", type=int, default=90000, help="first artreg.sim.scenes seed")
    ap.add_argument("--no-tests-generator", action="store_true", help="sim scenes only")
    ap.add_argument("--dump", type=Path, help="write each miscounted sim scene here (.npz)")
    ap.add_argument("--stacked", action="store_true", help="stacked pairs (--scenes seeds)")
    ap.add_argument("--first-seed", type=int, help="first seed of --stacked (300), --arm (0)")
    ap.add_argument("--frames", action="store_true", help="whole pipeline per frame, real too")
    ap.add_argument("--baseline", type=Path, help="--frames: another build's package dir")
    ap.add_argument("--rounds", type=int, default=2, help="--frames: alternations")
    ap.add_argument("--sim-frames", type=int, default=1, help="--frames: scenes a condition")
    ap.add_argument("--frames-worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.frames_worker is not None:
        _frames_worker(args.frames_worker, args.repeat)
    elif args.frames:
        frames_table(args.repeat, args.baseline, args.rounds, args.sim_frames)
    elif args.stacked:
        stacked(args.scenes, 300 if args.first_seed is None else args.first_seed)
    elif args.total:
        total(args.repeat)
    elif args.table:
        table_noise(args.scenes)
    elif args.arm:
        arm_in_view(args.scenes, args.first_seed or 0)
    elif args.accuracy:
        accuracy(args.scenes, args.sim_seeds, not args.no_tests_generator, args.dump)
    else:
        timing(args.repeat)


if __name__ == "__main__":
    main()
