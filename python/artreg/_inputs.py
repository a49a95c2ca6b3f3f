"""How the Python layer hands arguments to ``artreg._core``: one rule for every function."""

from __future__ import annotations

from typing import Any

import numpy as np


def as_core_array(x: Any, name: str) -> Any:
    """Pass numpy arrays through untouched (Rust checks dtype, shape and values); read
    sequences such as lists as float64, or raise ``TypeError`` naming the argument."""
    if isinstance(x, np.ndarray):
        return x
    if x is None or isinstance(x, str | bytes | dict):
        # numpy reads None as NaN and a str as a 0-d array: neither is an array of numbers.
        raise TypeError(
            f"{name} must be a float64 array or a sequence of numbers, got {type(x).__name__}"
        )
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"{name} must be a float64 array or a sequence of numbers ({e})") from None
