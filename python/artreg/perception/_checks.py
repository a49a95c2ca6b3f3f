"""Argument checks shared by the perception modules.

Every public function validates its inputs here so that a bad array fails early with a
``ValueError`` / ``TypeError`` that names the argument, and never reaches a kd-tree or
Open3D call that would fail (or silently broadcast) far from the caller's mistake.
The helpers return new float64 / bool arrays and never modify the caller's data; an Open3D
cloud stands for its points (:mod:`artreg._inputs`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg._inputs import as_cloud, is_open3d


def _as_array(name: str, value: ArrayLike) -> np.ndarray:
    if value is None:
        raise TypeError(f"{name} must be an array, got None")
    if is_open3d(value):  # an Open3D cloud stands for its points (artreg._inputs)
        return as_cloud(value, name).points
    try:
        arr = np.asarray(value)
    except Exception as exc:  # pragma: no cover - numpy raises many types here
        raise TypeError(f"{name} must be array-like: {exc}") from exc
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.bool_)
    ):
        raise TypeError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    return arr


#: Largest coordinate magnitude (m) of a point: the same rule as the tracker's
#: (``artreg._core``); beyond it, squared distances lose all precision or overflow.
MAX_COORDINATE = 1e6


def as_points(name: str, value: ArrayLike, *, allow_empty: bool = False) -> NDArray[np.float64]:
    """Return ``value`` as a new finite float64 (N, 3) array, within ``MAX_COORDINATE``.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    value : array_like
        Candidate (N, 3) array.
    allow_empty : bool
        Accept N = 0.

    Raises
    ------
    TypeError
        If ``value`` is not numeric.
    ValueError
        If the shape is not (N, 3), N = 0 (unless allowed), a value is not finite or is
        larger than ``MAX_COORDINATE``.
    """
    arr = _as_array(name, value)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {arr.shape}")
    if arr.shape[0] == 0 and not allow_empty:
        raise ValueError(f"{name} is empty: at least one point is needed")
    out = np.array(arr, dtype=np.float64, order="C", copy=True)
    if not np.isfinite(out).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    if out.size and np.abs(out).max() > MAX_COORDINATE:
        raise ValueError(f"{name} must lie within +-{MAX_COORDINATE:.0e} m")
    return out


def as_matching(name: str, value: ArrayLike, n: int, width: int) -> NDArray[np.float64]:
    """Return ``value`` as a new finite float64 (n, width) array matching n points."""
    arr = _as_array(name, value)
    if arr.shape != (n, width):
        raise ValueError(f"{name} must have shape ({n}, {width}), got {arr.shape}")
    out = np.array(arr, dtype=np.float64, order="C", copy=True)
    if not np.isfinite(out).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return out


def as_vector3(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Return ``value`` as a new finite float64 (3,) vector."""
    arr = _as_array(name, value)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    out = np.array(arr, dtype=np.float64, copy=True)
    if not np.isfinite(out).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return out


def as_transform(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Return ``value`` as a new finite float64 (4, 4) homogeneous transform."""
    arr = _as_array(name, value)
    if arr.shape != (4, 4):
        raise ValueError(f"{name} must have shape (4, 4), got {arr.shape}")
    out = np.array(arr, dtype=np.float64, copy=True)
    if not np.isfinite(out).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return out


def positive(name: str, value: float) -> float:
    """Return ``value`` as a float, raising ``ValueError`` unless it is finite and > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a number, got {type(value).__name__}") from exc
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def positive_int(name: str, value: int) -> int:
    """Return ``value`` as an int, raising unless it is an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return int(value)
