"""The segmented part and the belief of how many parts there are (paper Sec. 3.4.1).

After each interaction the segmentation's part count updates a belief; an object counts as
explored when the belief stays the same over three consecutive iterations (the paper's rule).
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from artreg.perception._checks import positive_int


@dataclass(frozen=True, eq=False)
class Part:
    """One segmented part.

    Attributes
    ----------
    points : ndarray, shape (N, 3)
        World-frame points (every full-resolution pixel assigned to the part).
    colors : ndarray, shape (N, 3)
        RGB in [0, 1].
    pixels : ndarray of int64, shape (N, 2)
        (row, col) of each point in the frame.
    centroid : ndarray, shape (3,)
    axes : ndarray, shape (3, 3)
        Columns Vx (major), Vy (middle), Vz (minor, away from the table), right-handed.
    world_T_part : ndarray, shape (4, 4)
        Part frame: rotation ``axes``, origin ``centroid``.
    obb_center : ndarray, shape (3,)
    obb_extents : ndarray, shape (3,)
        Oriented bounding box edge lengths along Vx, Vy, Vz.
    mean_color : ndarray, shape (3,)
    """

    points: NDArray[np.float64]
    colors: NDArray[np.float64]
    pixels: NDArray[np.int64]
    centroid: NDArray[np.float64]
    axes: NDArray[np.float64]
    world_T_part: NDArray[np.float64]
    obb_center: NDArray[np.float64]
    obb_extents: NDArray[np.float64]
    mean_color: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.points)

    def mask(self, height: int, width: int) -> NDArray[np.bool_]:
        """The part's pixels as an (height, width) boolean image."""
        m = np.zeros((height, width), dtype=bool)
        m[self.pixels[:, 0], self.pixels[:, 1]] = True
        return m


class PartCountBelief:
    """The belief of how many parts are in view, kept across frames.

    The belief is the most frequent count among the last ``window`` observations (ties go to
    the most recent); it is stable once the last ``consistent`` observations agree.

    Parameters
    ----------
    window : int
        Number of recent counts the belief is formed from.
    consistent : int
        Consecutive equal counts needed for :attr:`stable` (the paper uses three).
    """

    def __init__(self, window: int = 5, consistent: int = 3) -> None:
        self.window = positive_int("window", window)
        self.consistent = positive_int("consistent", consistent)
        self._history: deque[int] = deque(maxlen=max(self.window, self.consistent))

    def update(self, count: int) -> int:
        """Add an observed part count and return the updated belief."""
        if isinstance(count, bool) or not isinstance(count, int | np.integer):
            raise TypeError(f"count must be an int, got {type(count).__name__}")
        if count < 0:
            raise ValueError(f"count must be >= 0, got {count}")
        self._history.append(int(count))
        return self.count  # type: ignore[return-value]

    @property
    def history(self) -> tuple[int, ...]:
        """The remembered counts, oldest first."""
        return tuple(self._history)

    @property
    def count(self) -> int | None:
        """The believed number of parts (None before any observation)."""
        recent = list(self._history)[-self.window :]
        if not recent:
            return None
        tally = Counter(recent)
        best = max(tally.values())
        # Ties: the candidate seen most recently wins.
        for c in reversed(recent):
            if tally[c] == best:
                return c
        return None  # pragma: no cover

    @property
    def stable(self) -> bool:
        """True when the last ``consistent`` observed counts are all equal."""
        h = list(self._history)
        return len(h) >= self.consistent and len(set(h[-self.consistent :])) == 1
