"""Simulation costs: time per rendered RGB-D frame and per simulated second of a push.

Run: ``.venv/bin/python benches/bench_sim.py [--repeat 15]``. Prints a Markdown table
(median and interquartile range over repeats of wall time and of this process's CPU time:
on a shared machine CPU time is the cost, wall time adds the wait for a core) for BENCHMARKS.md.

Rows, measured side by side in one run:
- render: pybullet's tiny renderer alone (``getCameraImage``, segmentation on) against
  ``SimCamera.capture`` (the same render plus depth linearisation, noise, masks, the frame
  checks) at 320x240 and 640x480, on a scene of 3 parts with both arms loaded;
- arm meshes: two Pandas in view, drawn with their collision meshes (as ``artreg.sim``
  does) against pybullet_data's stock visual meshes;
- physics: one simulated second of bare ``stepSimulation`` (240 steps) against one simulated
  second of a 5 cm/s Cartesian push (IK and motor commands every 4 steps, contacts on).
pybullet runs single-threaded (DIRECT, one client).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import pybullet as p

from artreg.sim import AZURE_KINECT, ObjectSpec, PairSpec, World
from artreg.sim._geometry import look_at


class _Clock:
    """Wall and CPU time of a block; CPU time is what the block itself costs on a shared box."""

    def __enter__(self) -> _Clock:
        self.wall, self.cpu = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall = time.perf_counter() - self.wall
        self.cpu = time.process_time() - self.cpu


def _stats(samples: list[tuple[float, float]]) -> tuple[str, str]:
    """(wall, CPU) medians with interquartile ranges, in ms."""
    out = []
    for k in range(2):
        q1, med, q3 = np.percentile([s[k] for s in samples], [25, 50, 75]) * 1e3
        out.append(f"{med:.1f} ms ({q1:.1f}-{q3:.1f})")
    return out[0], out[1]


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _scene(world: World) -> None:
    world.add_object(ObjectSpec("cube", color="green"), _at((0.0, -0.05, 0.03)))
    pair = PairSpec(ObjectSpec("cuboid", color="red"), ObjectSpec("sine", color="blue"))
    world.add_object(pair, _at((-0.2, 0.08, 0.025)))
    world.settle(0.3)


def _at(xyz: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def bench_render(repeat: int) -> list[tuple[str, ...]]:
    rows = []
    with World(seed=0) as world:
        _scene(world)
        for k in (AZURE_KINECT.scaled(0.5), AZURE_KINECT):
            cam = world.free_camera(world.camera.world_T_camera, k)
            cam.noise = world.camera.noise
            raw, full = [], []
            for _ in range(repeat):
                with _Clock() as c:
                    cam.render()
                raw.append((c.wall, c.cpu))
                with _Clock() as c:
                    cam.capture()
                full.append((c.wall, c.cpu))
            size = f"{k.width}x{k.height}"
            rows.append((f"render {size}", "tiny renderer + conversion", *_stats(raw)))
            rows.append((f"render {size}", "SimCamera.capture (noise, masks)", *_stats(full)))
    return rows


def bench_arm_meshes(repeat: int) -> list[tuple[str, ...]]:
    """Render cost of two Pandas drawn with their collision meshes vs pybullet_data's visuals."""
    import tempfile
    from pathlib import Path

    import pybullet_data

    from artreg.sim.arms import HOME, panda_urdf
    from artreg.sim.world import CAMERA_ARM_BASE, TACTILE_ARM_BASE, _facing_centre

    rows = []
    stock = str(Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf")
    with tempfile.TemporaryDirectory() as tmp:
        ours = str(panda_urdf(Path(tmp), tactile=False))
        for label, urdf in (
            ("collision meshes (artreg.sim)", ours),
            ("stock visual meshes", stock),
        ):
            with World(seed=0, arms=False) as world:
                for base in (CAMERA_ARM_BASE, TACTILE_ARM_BASE):
                    T = _facing_centre(base)
                    quat = p.getQuaternionFromEuler([0, 0, np.arctan2(T[1, 0], T[0, 0])])
                    body = p.loadURDF(
                        urdf, base, quat, useFixedBase=True, physicsClientId=world.client
                    )
                    for j, q in enumerate(HOME):
                        p.resetJointState(body, j, q, physicsClientId=world.client)
                cam = world.free_camera(
                    look_at((0.0, 0.0, 1.2), (0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)),
                    AZURE_KINECT.scaled(0.5),
                )
                times = []
                for _ in range(repeat):
                    with _Clock() as c:
                        cam.render()
                    times.append((c.wall, c.cpu))
            rows.append(("render 320x240, both arms in view", label, *_stats(times)))
    return rows


def bench_physics(repeat: int) -> list[tuple[str, ...]]:
    bare, push = [], []
    for r in range(repeat):
        with World(seed=r) as world:
            _scene(world)
            with _Clock() as c:
                for _ in range(240):
                    p.stepSimulation(physicsClientId=world.client)
            bare.append((c.wall, c.cpu))
            arm = world.arms["tactile"]
            arm.open_gripper()
            d = np.array([0.0, 1.0, 0.0])
            start = arm.pad_pose((0.0, -0.095, 0.03), d)
            arm.teleport(start)
            end = start.copy()
            end[:3, 3] += 0.05 * d  # 1 s at 5 cm/s, pushing the cube
            with _Clock() as c:
                result = arm.move_linear(end, speed=0.05)
            push.append((c.wall / result.duration, c.cpu / result.duration))  # per sim. second
    return [
        ("1 s simulated", "bare stepSimulation (240 steps, at rest)", *_stats(bare)),
        ("1 s simulated", "push at 5 cm/s (IK at 60 Hz, sensors every step)", *_stats(push)),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    print(
        f"Machine: {_cpu()}, {os.cpu_count()} cores (shared, noisy); pybullet "
        f"{p.getAPIVersion()} DIRECT, single-threaded; Python {platform.python_version()}; "
        f"{args.repeat} repeats; load average {os.getloadavg()[0]:.1f} at start"
    )
    print("| what | how | wall time, median (IQR) | CPU time, median (IQR) |")
    print("|---|---|---:|---:|")
    rows = bench_render(args.repeat) + bench_arm_meshes(args.repeat) + bench_physics(args.repeat)
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
