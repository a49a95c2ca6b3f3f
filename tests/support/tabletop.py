"""The two-object table the loop-fault tests share: a red 10 x 6 x 5 cm cuboid and a blue
6 cm cube side by side, seen by the wrist camera at half resolution (seed 3, settled)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np


def translation(x: float, y: float, z: float) -> np.ndarray:
    """A 4 x 4 pose that only translates."""
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


@contextmanager
def cuboid_and_cube() -> Iterator[tuple[Any, Any, Any]]:
    """``(world, cuboid, cube)``, the world closed on exit."""
    from artreg.sim import AZURE_KINECT, ObjectSpec, World

    with World(seed=3, intrinsics=AZURE_KINECT.scaled(0.5)) as world:
        a = world.add_object(
            ObjectSpec("cuboid", (0.10, 0.06, 0.05), "red"), translation(-0.05, 0.0, 0.025)
        )
        b = world.add_object(
            ObjectSpec("cube", (0.06, 0.06, 0.06), "blue"), translation(0.10, 0.05, 0.03)
        )
        world.settle()
        yield world, a, b
