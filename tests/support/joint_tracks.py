"""Simulated relative tracks of rigid pairs, drawers and doors, with real-looking noise.

A track is part 2's pose in part 1's frame over K frames (time order), as a detector or tracker
gives it (issue 25): positions good to 1-3 mm; orientations poor, 5-30 degrees, drifting (a
random walk) over white noise, with outliers (wrong orientations, up to a half turn); a few
position outliers (a wrong detection, centimetres off). The truth is the simulated joint.

Drawers are pulled 5-40 cm, doors turned 10-90 degrees with part 2's origin 0.2-1 m from the
hinge; the joint value follows a smooth open-and-settle profile, with the frames spread over
it as a recording at a steady rate spreads them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from artreg import se3

KINDS = ("rigid", "prismatic", "revolute")
#: Frames per track (a 30 Hz recording of 5-10 s).
FRAMES = (150, 300)


@dataclass(frozen=True)
class SimTrack:
    """One simulated track and its truth."""

    poses: np.ndarray  # (K, 4, 4) noisy part1_T_part2
    kind: str
    axis: np.ndarray  # unit (zeros for rigid)
    pivot: np.ndarray  # a point of the hinge axis (revolute), else part 2's first origin
    travel: float  # the joint's range of motion: rad or m (0 rigid)
    clean: np.ndarray  # (K, 4, 4) the true part1_T_part2


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _profile(rng: np.random.Generator, k: int) -> np.ndarray:
    """Joint value over time in [0, 1]: a smooth opening (minimum jerk), some frames at rest
    before and after, and a partial closing on some tracks."""
    s = np.linspace(0.0, 1.0, k)
    start, end = rng.uniform(0.0, 0.2), rng.uniform(0.6, 1.0)
    x = np.clip((s - start) / (end - start), 0.0, 1.0)
    q = 10 * x**3 - 15 * x**4 + 6 * x**5
    if rng.random() < 0.3:  # pushed back part of the way at the end
        back = np.clip((s - end) / max(1.0 - end, 1e-9), 0.0, 1.0)
        q = q - rng.uniform(0.1, 0.4) * (10 * back**3 - 15 * back**4 + 6 * back**5)
    return q


def simulate(kind: str, seed: int, frames: tuple[int, int] = FRAMES) -> SimTrack:
    """One track of `kind` ("rigid", "prismatic", "revolute") from `seed`."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, KINDS.index(kind), 25]))
    k = int(rng.integers(frames[0], frames[1] + 1))
    R0 = se3.exp(np.r_[0, 0, 0, rng.uniform(-np.pi, np.pi) * _unit(rng)])[:3, :3]
    t0 = rng.uniform(-0.5, 0.5, 3)
    axis, pivot, travel = np.zeros(3), t0.copy(), 0.0
    clean = np.tile(np.eye(4), (k, 1, 1))
    clean[:, :3, :3], clean[:, :3, 3] = R0, t0
    if kind == "prismatic":
        axis, travel = _unit(rng), rng.uniform(0.05, 0.40)
        clean[:, :3, 3] = t0 + (travel * _profile(rng, k))[:, None] * axis
    elif kind == "revolute":
        axis, travel = _unit(rng), np.radians(rng.uniform(10.0, 90.0))
        radius = rng.uniform(0.2, 1.0)
        e1 = np.cross(axis, _unit(rng))
        e1 /= np.linalg.norm(e1)
        pivot = t0 - radius * e1  # part 2's origin `radius` from the axis
        q = travel * _profile(rng, k) * rng.choice([-1.0, 1.0])
        D = se3.exp(np.c_[np.zeros((k, 3)), q[:, None] * axis])
        D[:, :3, 3] = pivot - D[:, :3, :3] @ pivot
        clean = D @ clean[0]
    elif kind != "rigid":
        raise ValueError(kind)
    sigma_p = rng.uniform(1e-3, 3e-3)
    sigma_o = np.radians(rng.uniform(5.0, 30.0))
    # Orientation error: a random walk of about sigma_o over the track, white noise of half
    # that, and outliers: 0-5 % of frames turned anywhere up to a half turn.
    walk = np.cumsum(rng.normal(size=(k, 3)), axis=0) * (sigma_o / np.sqrt(k))
    white = rng.normal(size=(k, 3)) * (0.5 * sigma_o)
    rot_err = walk + white
    bad = rng.random(k) < rng.uniform(0.0, 0.05)
    rot_err[bad] = np.array([rng.uniform(0, np.pi) * _unit(rng) for _ in range(bad.sum())]).reshape(
        -1, 3
    )
    pos_err = rng.normal(size=(k, 3)) * sigma_p
    jump = rng.random(k) < rng.uniform(0.0, 0.02)
    pos_err[jump] += np.array(
        [rng.uniform(0.02, 0.10) * _unit(rng) for _ in range(jump.sum())]
    ).reshape(-1, 3)
    noisy = clean.copy()
    noisy[:, :3, :3] = clean[:, :3, :3] @ se3.exp(np.c_[np.zeros((k, 3)), rot_err])[:, :3, :3]
    noisy[:, :3, 3] += pos_err
    return SimTrack(noisy, kind, axis, pivot, float(travel), clean)
