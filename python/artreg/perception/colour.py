"""A colour distance that survives dim, noisy light and shading.

Two terms, both invariant to a global scaling of the image brightness (low light darkens
every pixel by the same factor): the chord between the unit RGB directions (chromaticity)
and the difference of log brightness, weighted down because shading changes brightness
between an object's faces far more than its hue.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

# A floor under brightness: without it dark pixels, whose hue is mostly sensor noise, would
# get arbitrarily large distances (and log(0) would be -inf).
_DARK = 0.02
#: Mean RGB under which a colour's hue is not trusted (see :func:`feature_distance`).
DARK_LEVEL = 0.05


def colour_features(colors: ArrayLike, floor: float = _DARK) -> NDArray[np.float64]:
    """Per-colour features (unit RGB direction, log brightness, brightness), shape (N, 5).

    Parameters
    ----------
    colors : array_like, shape (N, 3)
        RGB in [0, 1].
    floor : float
        Added to every channel before normalising (see ``_DARK``).
    """
    c = np.asarray(colors, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"colors must have shape (n, 3), got {c.shape}")
    if not np.isfinite(c).all():
        raise ValueError("colors contains NaN or infinite values")
    raw = np.clip(c, 0.0, 1.0)
    c = raw + floor
    norm = np.linalg.norm(c, axis=1, keepdims=True)
    mean = c.mean(axis=1, keepdims=True)
    return np.hstack([c / norm, np.log(mean), raw.mean(axis=1, keepdims=True)])


def feature_distance(
    fa: NDArray[np.float64],
    fb: NDArray[np.float64],
    brightness_weight: float,
    dark_level: float = DARK_LEVEL,
) -> NDArray[np.float64]:
    """Row-wise distance between two (N, 5) feature arrays from :func:`colour_features`.

    When both colours are darker than ``dark_level`` (mean RGB in [0, 1]) their hue is mostly
    sensor noise (a black part in low light reads 5 +- 6 of 255), so only brightness counts.
    """
    chroma = np.linalg.norm(fa[:, :3] - fb[:, :3], axis=1)
    chroma[(fa[:, 4] < dark_level) & (fb[:, 4] < dark_level)] = 0.0
    return chroma + brightness_weight * np.abs(fa[:, 3] - fb[:, 3])


def colour_distance(a: ArrayLike, b: ArrayLike, brightness_weight: float = 0.2) -> NDArray:
    """Row-wise colour distance between two (N, 3) RGB arrays in [0, 1]."""
    return feature_distance(colour_features(a), colour_features(b), brightness_weight)
