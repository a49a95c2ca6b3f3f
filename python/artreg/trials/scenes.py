"""Simulated scenes of the trials: random pairs of the paper's shapes, and where they start.

Exploration trials (and the demo) draw a random pair of parts -- the paper's shapes, random
sizes, two colours -- with the requested joint, a random placement and yaw near the table's
centre, and view it from `TRIAL_EYE`. Control trials draw a single part or a pair with its
goal and a start 10-15 cm away (a slide: the same place, closed further).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "COLOURS",
    "JOINTS",
    "SHAPES",
    "TRIAL_EYE",
    "TRUE_TYPES",
    "control_layout",
    "random_pair",
    "trial_world",
]

Array = NDArray[np.float64]
SHAPES = ("cube", "cuboid", "oval", "butter", "sine", "triangle")
COLOURS = ("red", "green", "blue", "yellow", "orange", "purple")
#: The sim's joint names and the joint type each one is.
TRUE_TYPES = {
    "rigid": "rigid",
    "revolute": "revolute",
    "revolute-top": "revolute",
    "prismatic": "prismatic",
}
JOINTS = tuple(TRUE_TYPES)
#: The wrist camera's eye for the trials (looking at the origin; the image's up is -y):
#: lower and further out than the world's default view (eye (0, 0.25, 0.62)), so a base under
#: a lid shows more of its side face. From the default view at 320x240 a 5 cm cube base
#: under a 10-16 cm lid showed 25-51 pixels, under perception's ``min_part_points``, and the
#: first frame segmented into one part (revolute-top seeds 12 and 19); from this eye seed 19
#: segments, seed 12 does not. From lower still (eye (0, 0.38, 0.52)) both segment, but the
#: camera arm, which holds in hold-pulls, then blocked prismatic seed 6's one good pull.
TRIAL_EYE = (0.0, 0.32, 0.56)


def _random_part(rng: np.random.Generator, colour: str) -> Any:
    from artreg.sim import ObjectSpec

    shape = str(rng.choice(SHAPES))
    if shape == "cube":
        s = float(rng.uniform(0.05, 0.07))
        return ObjectSpec("cube", (s, s, s), colour)
    size = (
        float(rng.uniform(0.10, 0.16)),
        float(rng.uniform(0.05, 0.08)),
        float(rng.uniform(0.04, 0.055)),
    )
    return ObjectSpec(shape, size, colour)  # type: ignore[arg-type]


def random_pair(rng: np.random.Generator, joint: str) -> tuple[Any, Array]:
    """A random pair spec with `joint` and a random base pose on the table."""
    from artreg.sim import PairSpec

    c1, c2 = rng.choice(len(COLOURS), size=2, replace=False)
    first = _random_part(rng, COLOURS[c1])
    second = _random_part(rng, COLOURS[c2])
    gap = 0.0 if joint == "revolute-top" else float(rng.uniform(0.0, 0.006))
    top = _stable_top_offset(first, second) if joint == "revolute-top" else None
    spec = PairSpec(first, second, joint=joint, gap=gap, top_offset=top)  # type: ignore[arg-type]
    yaw = float(rng.uniform(-np.pi, np.pi))
    centre, _ = spec.placement()
    # Put the pair's middle near the table centre, whatever its yaw.
    mid = np.array([centre[0] / 2, 0.0])
    c, s = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s], [s, c]])
    xy = rng.uniform(-0.05, 0.05, 2) - Rz @ mid
    T = np.eye(4)
    T[:2, :2] = Rz
    T[:2, 3] = xy
    T[2, 3] = first.dims[2] / 2
    return spec, T


def _footprint_centroid(spec: Any) -> tuple[Array, float]:
    """Centroid (x, y) of a part's footprint in its frame, and its mass (kg)."""
    from artreg.sim.objects import DENSITY_KG_M3

    x, lo, hi = spec.profile()
    area = np.trapezoid(hi - lo, x)
    cx = np.trapezoid(x * (hi - lo), x) / area
    cy = np.trapezoid((hi**2 - lo**2) / 2, x) / area
    return np.array([cx, cy]), DENSITY_KG_M3 * spec.volume()


#: A stacked pair's centre of mass stays this far inside the base part's footprint (m).
STACK_MARGIN = 0.015


def _stable_top_offset(first: Any, second: Any, step: float = 0.005) -> float:
    """Where the top part's centre goes along the base's length: over the base's +x end (the
    default layout) unless the pair's centre of mass would then be within `STACK_MARGIN` of
    the base footprint's edge (a heavy lid over a triangle's tip tips the pair over while it
    settles); then inwards in `step`s until it is not."""
    x, lo, hi = first.profile()
    c1, m1 = _footprint_centroid(first)
    c2, m2 = _footprint_centroid(second)
    half = first.dims[0] / 2
    offset = half
    while offset > -half:
        com = (m1 * c1 + m2 * (c2 + np.array([offset, 0.0]))) / (m1 + m2)
        ok = abs(com[0]) <= half - STACK_MARGIN
        ok &= (
            np.interp(com[0], x, lo) + STACK_MARGIN
            <= com[1]
            <= np.interp(com[0], x, hi) - STACK_MARGIN
        )
        if ok:
            break
        offset -= step
    return float(offset)


@contextmanager
def trial_world(joint: str, seed: int) -> Iterator[tuple[Any, Any, Any, np.random.Generator]]:
    """The simulated world of trial `seed` of `joint`, its pair settled on the table.

    Yields ``(world, obj, spec, rng)``: the world (its camera arm at `TRIAL_EYE`), the pair's
    simulated object and spec, and the trial's generator, drawn from already for the pair.
    """
    from artreg.sim import AZURE_KINECT, World, look_at

    if joint not in TRUE_TYPES:
        raise ValueError(f"joint must be one of {tuple(TRUE_TYPES)}, got {joint!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    spec, pose = random_pair(rng, joint)
    # Half the wrist camera's resolution: a 6 cm part still spans ~30 pixels, at a quarter
    # of the rendering and segmentation time.
    with World(seed=int(seed), intrinsics=AZURE_KINECT.scaled(0.5)) as world:
        if not world.point_camera(look_at(TRIAL_EYE, (0.0, 0.0, 0.0), up=(0.0, -1.0, 0.0))):
            raise RuntimeError(f"the camera arm does not reach the trial view {TRIAL_EYE}")
        obj = world.add_object(spec, pose)
        world.settle()
        yield world, obj, spec, rng


def _part_spec(rng: np.random.Generator, colour: str, com: bool) -> Any:
    from artreg.sim import ObjectSpec

    shape = str(rng.choice(SHAPES))
    slot = int(rng.choice([0, 2])) if com else None
    if shape == "cube":
        s = float(rng.uniform(0.05, 0.07))
        return ObjectSpec("cube", (s, s, s), colour, com_slot=slot)
    size = (
        float(rng.uniform(0.10, 0.14)),
        float(rng.uniform(0.05, 0.07)),
        float(rng.uniform(0.04, 0.05)),
    )
    return ObjectSpec(shape, size, colour, com_slot=slot)  # type: ignore[arg-type]


def _rot(yaw: float) -> Array:
    return np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])


def _pose(xy: Array, yaw: float, z: float) -> Array:
    T = np.eye(4)
    T[:2, :2] = _rot(yaw)
    T[:2, 3] = xy
    T[2, 3] = z
    return T


def control_layout(rng: np.random.Generator, kind: str, com: bool) -> dict[str, Any]:
    """Spec, goal and start poses (and joint positions) of one trial."""
    from artreg.sim import PairSpec

    c1, c2 = rng.choice(len(COLOURS), size=2, replace=False)
    first = _part_spec(rng, COLOURS[c1], com)
    if kind == "single":
        spec, mid = first, np.zeros(2)
    else:
        second = _part_spec(rng, COLOURS[c2], False)
        spec = PairSpec(first, second, joint=kind, gap=float(rng.uniform(0.0, 0.004)))  # type: ignore[arg-type]
        centre, _ = spec.placement()
        mid = np.array([centre[0] / 2, 0.0])  # the pair's middle, in its base frame
    yaw = float(rng.uniform(-np.pi, np.pi))
    z = first.dims[2] / 2
    # Goal in the middle of the tactile arm's reach; the start 10-15 cm away from it in a
    # random direction (prismatic: the same place, the slide closed further).
    goal_mid = rng.uniform([-0.05, -0.1], [0.1, 0.0])
    if kind == "prismatic":
        # Where (and at any heading) the exploration trials put their pairs, near the
        # table's centre: the slide is explored there before it is set to its goal opening.
        goal_mid = rng.uniform(-0.05, 0.05, 2)
        start_mid, start_yaw = goal_mid, yaw
        q_goal, q_start = float(rng.uniform(0.05, 0.09)), float(rng.uniform(0.0, 0.02))
    else:
        heading = float(rng.uniform(-np.pi, np.pi))
        start_mid = goal_mid + rng.uniform(0.10, 0.15) * np.array(
            [np.cos(heading), np.sin(heading)]
        )
        start_yaw = yaw + float(rng.uniform(-0.25, 0.25))
        q_goal = q_start = 0.0
    return {
        "spec": spec,
        "goal": _pose(goal_mid - _rot(yaw) @ mid, yaw, z),
        "start": _pose(start_mid - _rot(start_yaw) @ mid, start_yaw, z),
        "q_goal": q_goal,
        "q_start": q_start,
    }
