"""How artreg takes arrays and clouds from its users: the one place inputs are converted.

Every public function that hands numbers to ``artreg._core`` (``artreg.se3``, the trackers,
:func:`artreg.register`) and every perception entry point reads its array arguments through
:func:`as_core_array`, and its clouds through :func:`as_cloud`. The rules:

- A float64 numpy array is passed on as it is, any strides, read-only or not: the Rust core
  reads it through its strides and never writes to it.
- A numpy array of another real dtype (float16, float32, longdouble, any signed or unsigned
  int: float32 is what Open3D tensors and ROS clouds hold) is converted to a new float64
  array. The caller's array is never modified, and the converted one is never shared with it.
- A bool, complex, string or object array raises ``TypeError`` naming the argument.
- A list or tuple is read as float64; ``None``, a str, bytes or a dict raise ``TypeError``.
- An Open3D cloud, legacy (``open3d.geometry.PointCloud``) or tensor
  (``open3d.t.geometry.PointCloud``, on any device), stands for its points; :func:`as_cloud`
  also returns its normals and colours when it has them. An ``open3d.core.Tensor`` or an
  ``open3d.utility.Vector3dVector`` stands for its values. All come out as new float64 arrays.

open3d is never imported here: an object is recognised as Open3D's by its type's module, so
``import artreg`` (the core wheel needs numpy only) never pulls it in.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["Cloud", "as_cloud", "as_core_array", "is_open3d"]

Array = NDArray[np.float64]


class Cloud(NamedTuple):
    """A cloud's arrays: ``points`` (N, 3) float64, and ``normals`` / ``colors`` (N, 3)
    float64 or None."""

    points: Any
    normals: Array | None
    colors: Array | None


def is_open3d(x: Any) -> bool:
    """Whether ``x`` is an Open3D object (by its type's module; open3d is not imported)."""
    return type(x).__module__.split(".", 1)[0] == "open3d"


def _open3d_tensor(t: Any) -> Array:
    """An ``open3d.core.Tensor``'s values as a new float64 array (copied to the CPU first)."""
    if not t.is_cpu:
        t = t.cpu()
    return np.array(t.numpy(), dtype=np.float64, copy=True)


def _open3d_cloud(x: Any, name: str) -> Cloud:
    kind = type(x).__name__
    if kind == "PointCloud" and hasattr(x, "point"):  # open3d.t.geometry.PointCloud
        attrs = x.point

        def get(key: str) -> Array | None:
            return _open3d_tensor(attrs[key]).reshape(-1, 3) if key in attrs else None

        points = get("positions")
        if points is None:  # a tensor cloud without points yet
            return Cloud(np.zeros((0, 3)), None, None)
        return Cloud(points, get("normals"), get("colors"))
    if kind == "PointCloud":  # open3d.geometry.PointCloud
        points = np.array(x.points, dtype=np.float64, copy=True).reshape(-1, 3)
        normals = np.array(x.normals, dtype=np.float64) if x.has_normals() else None
        colors = np.array(x.colors, dtype=np.float64) if x.has_colors() else None
        return Cloud(points, normals, colors)
    if kind == "Tensor":
        return Cloud(_open3d_tensor(x), None, None)
    if kind.endswith("Vector"):  # open3d.utility.Vector3dVector and the like
        return Cloud(np.array(x, dtype=np.float64, copy=True), None, None)
    raise TypeError(
        f"{name} must be an array or an Open3D PointCloud / Tensor, got open3d's {kind}"
    )


def _numpy(x: np.ndarray, name: str) -> Any:
    if x.dtype == np.float64:
        return x
    if x.dtype.kind in "fiu":
        return x.astype(np.float64)  # a new array: the caller's is not touched
    raise TypeError(f"{name} must be an array of real numbers, got an array of dtype {x.dtype}")


def as_core_array(x: Any, name: str) -> Any:
    """``x`` as a float64 numpy array for the Rust core, by the module's rules.

    Shapes and values are left to the core, whose errors name ``name`` too.

    Raises
    ------
    TypeError
        ``x`` is not numbers (naming ``name`` and what it is).
    """
    if isinstance(x, np.ndarray):
        return _numpy(x, name)
    if is_open3d(x):
        return _open3d_cloud(x, name).points
    if x is None or isinstance(x, str | bytes | dict):
        # numpy reads None as NaN and a str as a 0-d array: neither is an array of numbers.
        raise TypeError(f"{name} must be an array or a sequence of numbers, got {type(x).__name__}")
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{name} must be an array or a sequence of numbers ({e})") from None


def as_cloud(x: Any, name: str) -> Cloud:
    """A cloud argument: an Open3D cloud's points, normals and colours, or an array's values
    as the points (by the module's rules). Shapes are the caller's to check."""
    if is_open3d(x):
        return _open3d_cloud(x, name)
    return Cloud(as_core_array(x, name), None, None)
