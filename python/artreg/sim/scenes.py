"""Seeded random tabletop scenes (paper Sec. 4.1-4.3 set-ups), built into a ``World``.

A scene holds 1-7 parts: single shapes and articulated pairs (whose two parts touch), with
random shapes, sizes, colours and yaw, placed apart on the table in the wrist camera's view.
A pair whose parts share a colour is told apart as perception needs: one part on top of
the other, or side by side with a visible step (heights differing by at least ``MIN_STEP``,
1 cm; the generator makes 1.5 cm) or a gap of at least ``MIN_GAP``, 3 mm (it makes 4-8 mm).
Optionally the tactile arm's pad touches one single object's side, so the arm is in view.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from artreg.sim._geometry import look_at
from artreg.sim.bodies import SimObject
from artreg.sim.objects import COLORS, JOINTS, SHAPES, Joint, ObjectSpec, PairSpec, Shape
from artreg.sim.world import CAMERA_ARM_BASE, World

__all__ = ["MIN_GAP", "MIN_STEP", "SCENES", "Scene", "build_scene", "random_layout", "random_scene"]

#: Where scene objects go (x, y half-extents around the table centre), inside the view.
REGION = (0.30, 0.19)
_CLEARANCE = 0.015  # between separate objects' footprint circles
#: A same-colour pair side by side differs in height by at least this much (metres) ...
MIN_STEP = 0.01
#: ... or has at least this gap between its parts' facing ends (metres).
MIN_GAP = 0.003
_STEP = 0.015  # the height step _pair makes (over MIN_STEP)
_PAD_HALF = 0.025  # the tactile pad reaches 2.5 cm below its centre


@dataclass
class Scene:
    """A built scene: the world and the ground truth that segmentation tests need.

    Attributes
    ----------
    world : World
    specs : list of ObjectSpec or PairSpec
    objects : list of SimObject
        Aligned with `specs`.
    parts : list of (int, int)
        (body id, link index) of every part, as they appear in the frames' masks.
    touched : SimObject or None
        The object the tactile arm's pad touches, when the arm is in view.
    """

    world: World
    specs: list[ObjectSpec | PairSpec]
    objects: list[SimObject]
    parts: list[tuple[int, int]] = field(default_factory=list)
    touched: SimObject | None = None

    def close(self) -> None:
        """Close the world."""
        self.world.close()

    def __enter__(self) -> Scene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _part(
    rng: np.random.Generator, scale: float, color: str | tuple[float, float, float] | None = None
) -> ObjectSpec:
    shape = str(rng.choice(SHAPES))
    if shape == "cube":
        s = rng.uniform(0.05, 0.07) * scale
        size = (s, s, s)
    else:
        size = (
            rng.uniform(0.10, 0.18) * scale,
            rng.uniform(0.05, 0.08) * scale,
            rng.uniform(0.035, 0.055),
        )
    x, y, z = (float(np.clip(v, 0.02, 0.30)) for v in size)
    return ObjectSpec(cast(Shape, shape), (x, y, z), color or str(rng.choice(list(COLORS))))


def _pair(rng: np.random.Generator, scale: float) -> PairSpec:
    joint = str(rng.choice(JOINTS))
    same = rng.random() < 0.4
    first = _part(rng, scale)
    second = _part(rng, scale, first.color if same else None)
    while not same and second.color == first.color:
        second = _part(rng, scale)
    gap = 0.0
    if same and joint != "revolute-top":
        # Same colour side by side: a gap or a step, each with margin over MIN_GAP / MIN_STEP.
        if rng.random() < 0.5:
            gap = float(rng.uniform(0.004, 0.008))
        else:
            # The step is between the two parts, so it is measured from the first part's
            # height (the second's own height says nothing about how the pair looks).
            h0 = first.dims[2]
            h = h0 + _STEP if h0 + _STEP <= 0.07 else h0 - _STEP
            second = ObjectSpec(second.shape, (*second.dims[:2], h), second.color)
            if second.shape == "cube":  # keep cubes cubic: make it a cuboid of that height
                second = ObjectSpec("cuboid", (second.dims[0], second.dims[1], h), second.color)
    return PairSpec(first, second, joint=cast(Joint, joint), gap=gap)


def _footprint(spec: ObjectSpec | PairSpec) -> tuple[NDArray[np.float64], float]:
    """Centre (in the base part's frame, xy) and radius of a circle covering the spec."""
    if isinstance(spec, ObjectSpec):
        return np.zeros(2), float(np.hypot(*spec.dims[:2]) / 2)
    centre, _ = spec.placement()
    La, Wa, _ = spec.first.dims
    Lb, Wb, _ = spec.second.dims
    lo = np.array([min(-La / 2, centre[0] - Lb / 2), min(-Wa / 2, -Wb / 2)])
    hi = np.array([max(La / 2, centre[0] + Lb / 2), max(Wa / 2, Wb / 2)])
    # A revolute pair's second part may swing out: cover it at any angle about the pivot.
    return (lo + hi) / 2, float(np.linalg.norm(hi - lo) / 2)


def _yaw_pose(x: float, y: float, z: float, yaw: float) -> NDArray[np.float64]:
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def random_layout(
    seed: int, n_parts: int | None = None, *, pairs: bool = True, arm_touching: bool = False
) -> tuple[list[ObjectSpec | PairSpec], list[NDArray[np.float64]]]:
    """The specs and base poses `random_scene` builds, without building a world.

    Parameters are those of `random_scene`; returns (specs, world_T_base poses).
    """
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
        raise TypeError(f"seed must be an int, got {seed!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 4]))
    if n_parts is None:
        n_parts = int(rng.integers(1, 8))
    if not (isinstance(n_parts, (int, np.integer)) and 1 <= n_parts <= 7):
        raise ValueError(f"n_parts must be an int in [1, 7], got {n_parts!r}")
    scale = 1.0 if n_parts <= 3 else 0.75
    for _ in range(8):  # shrink the objects until they fit (deterministic for a seed)
        specs = _specs(rng, n_parts, scale, pairs, arm_touching)
        try:
            return specs, _place(rng, specs, arm_touching)
        except _NoRoom:
            scale *= 0.85
    raise RuntimeError(f"seed {seed}: could not place {n_parts} parts")


def random_scene(
    seed: int,
    n_parts: int | None = None,
    *,
    pairs: bool = True,
    arm_touching: bool = False,
    **world_kw: Any,
) -> Scene:
    """Build a seeded random scene.

    Parameters
    ----------
    seed : int
        Seeds the layout and the world (its noise).
    n_parts : int or None
        Total parts, 1-7 (a pair counts two); None draws it uniformly.
    pairs : bool
        Allow articulated pairs.
    arm_touching : bool
        Put the tactile arm's left pad against the side of one single object (the first)
        and aim the wrist camera at it from beside the hand (other parts may leave the view).
    **world_kw
        Passed to ``World`` (background, lighting, depth_noise, intrinsics).

    Returns
    -------
    Scene
    """
    specs, placed = random_layout(seed, n_parts, pairs=pairs, arm_touching=arm_touching)
    world = World(seed=int(seed), arms=True, **world_kw)
    objects = [world.add_object(s, T) for s, T in zip(specs, placed, strict=True)]
    world.settle(0.3)
    parts = [(o.body_id, k) for o in objects for k in o.link_indices]
    scene = Scene(world, specs, objects, parts)
    if arm_touching:
        scene.touched = objects[0]
        _touch(world, objects[0], specs[0])  # type: ignore[arg-type]
    return scene


def _specs(
    rng: np.random.Generator, n_parts: int, scale: float, pairs: bool, arm_touching: bool
) -> list[ObjectSpec | PairSpec]:
    specs: list[ObjectSpec | PairSpec] = []
    left = n_parts
    if arm_touching:
        specs.append(_part(rng, scale))
        left -= 1
    while left > 0:
        if pairs and left >= 2 and rng.random() < 0.5:
            specs.append(_pair(rng, scale))
            left -= 2
        else:
            specs.append(_part(rng, scale))
            left -= 1
    return specs


class _NoRoom(Exception):
    pass


def _place(
    rng: np.random.Generator, specs: list[ObjectSpec | PairSpec], keep_out: bool
) -> list[NDArray[np.float64]]:
    """Rejection-sample non-overlapping yawed poses (largest first) inside REGION."""
    circles: list[tuple[NDArray[np.float64], float]] = []
    poses: list[NDArray[np.float64] | None] = [None] * len(specs)
    order = sorted(range(len(specs)), key=lambda i: -_footprint(specs[i])[1])
    if keep_out:
        order.remove(0)
        order.insert(0, 0)
    for i in order:
        spec = specs[i]
        offset, radius = _footprint(spec)
        first = spec if isinstance(spec, ObjectSpec) else spec.first
        for _ in range(500):
            yaw = rng.uniform(-np.pi, np.pi)
            if keep_out and i == 0:
                centre = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.03, 0.03)])
            else:
                room = np.maximum(np.array(REGION) - radius, 0.0)
                centre = rng.uniform(-room, room)
            ok = all(np.linalg.norm(centre - c) >= radius + r + _CLEARANCE for c, r in circles)
            if ok or (keep_out and i == 0):
                break
        else:
            raise _NoRoom
        c, s = np.cos(yaw), np.sin(yaw)
        base_xy = centre - np.array([[c, -s], [s, c]]) @ offset
        pose = _yaw_pose(base_xy[0], base_xy[1], first.dims[2] / 2, yaw)
        poses[i] = pose
        circles.append((centre, radius))
        if keep_out and i == 0:
            # The touching gripper straddles the object along its push direction (_touch):
            # keep the hand's and the far finger's footprint free.
            d = _push_direction(pose)[:2]
            circles.append((centre + 0.06 * d, 0.12))
    return [T for T in poses if T is not None]


def _push_direction(world_T_object: NDArray[np.float64]) -> NDArray[np.float64]:
    """The object's width axis, signed to point away from the tactile arm (towards +y)."""
    vy = world_T_object[:3, 1]
    return vy if vy[1] > 0 else -vy


def _touch(world: World, obj: SimObject, spec: ObjectSpec) -> None:
    """Rest the tactile arm's left pad on the object's side; aim the camera under the hand.

    The open gripper straddles the object, so the hand hides it from above: the wrist
    camera looks at it from the side of the hand, 50 degrees above the table.
    """
    arm = world.arms["tactile"]
    arm.reset_joints(arm.joint_positions()[:7].tolist(), gripper=arm.finger_max)
    T = obj.base_pose()
    _, W, H = spec.dims
    for d in (_push_direction(T), -_push_direction(T)):  # the other side if IK fails
        point = T[:3, 3] - d * (W / 2)
        point[2] = max(H / 2, _PAD_HALF + 0.002)
        goal = arm.pad_pose(point, d)
        above = goal.copy()
        above[2, 3] += 0.1
        arm.teleport(above)  # come from above: IK continues from a nearby solution
        if arm.teleport(goal, tol=5e-4) and not _touches_others(world, arm.body_id, obj):
            break
    side = np.array([-d[1], d[0], 0.0])
    if side @ (np.asarray(CAMERA_ARM_BASE) - T[:3, 3]) < 0:
        side = -side
    target = T[:3, 3] + 0.04 * d
    eye = target + 0.5 * (
        np.cos(np.radians(50)) * side + np.array([0.0, 0.0, np.sin(np.radians(50))])
    )
    world.point_camera(look_at(eye, target))


def _touches_others(world: World, body: int, obj: SimObject) -> bool:
    """Whether `body` is within 5 mm of any object but `obj`."""
    others = [o for o in world.objects if o is not obj]
    return any(
        p.getClosestPoints(body, o.body_id, 0.005, physicsClientId=world.client) for o in others
    )


def _clutter(seed: int, **kw: Any) -> Scene:
    return random_scene(seed, 6, **kw)


def _pair_scene(joint: str) -> Callable[..., Scene]:
    def build(seed: int, **kw: Any) -> Scene:
        world = World(seed=seed, arms=True, **kw)
        red, blue = ObjectSpec("cuboid", color="red"), ObjectSpec("cuboid", color="blue")
        spec = PairSpec(red, blue, joint=cast(Joint, joint))
        obj = world.add_object(spec, _yaw_pose(-0.08, 0.0, 0.025, 0.0))
        world.settle(0.3)
        return Scene(world, [spec], [obj], [(obj.body_id, k) for k in obj.link_indices])

    return build


#: Named scenes for ``artreg sim snapshot --scene NAME``: name -> builder(seed, **world_kw).
SCENES: dict[str, Callable[..., Scene]] = {
    "random": lambda seed, **kw: random_scene(seed, **kw),
    "single": lambda seed, **kw: random_scene(seed, 1, pairs=False, **kw),
    "clutter": _clutter,
    "arm-touch": lambda seed, **kw: random_scene(seed, 3, arm_touching=True, **kw),
    **{f"pair-{j}": _pair_scene(j) for j in JOINTS},
}


def build_scene(name: str, seed: int = 0, **world_kw: Any) -> Scene:
    """Build the named scene (see ``SCENES``) with `seed`."""
    if name not in SCENES:
        raise ValueError(f"scene must be one of {sorted(SCENES)}, got {name!r}")
    return SCENES[name](seed, **world_kw)
