"""Pose-track files: TUM (``t x y z qx qy qz qw``), ``x y z qx qy qz qw`` rows, ``x y z`` rows.

Blank lines and lines starting with ``#`` are skipped; fields are separated by spaces, tabs or
commas. Quaternions are scalar last (TUM, ROS), normalised on reading. A bad file raises a
ValueError naming the file and line.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from artreg import se3

__all__ = ["FORMATS", "read_track"]

FORMATS = ("auto", "tum", "xyzq", "xyz")
_COLUMNS = {"tum": 8, "xyzq": 7, "xyz": 3}


def read_track(
    path: str | Path, fmt: str = "auto"
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Read one track.

    Parameters
    ----------
    path : str or Path
    fmt : {"auto", "tum", "xyzq", "xyz"}
        ``auto`` tells the format by the number of columns (8, 7 or 3).

    Returns
    -------
    poses : (K, 4, 4) or (K, 3) float64
        ``world_T_part`` per row, or positions for ``xyz``.
    stamps : (K,) float64 or None
        TUM timestamps.

    Raises
    ------
    ValueError
        If the format is unknown, or a line has the wrong number of fields, a field that is
        not a finite number, or a zero quaternion (the message names the file and line); or
        the file holds fewer than 2 rows.
    """
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
    p = Path(path)
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read: {exc}") from exc
    rows, lines = [], []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = [f for f in re.split(r"[\s,]+", s) if f]
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise ValueError(f"{p}:{n}: not a number in {s!r}") from None
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{p}:{n}: not finite: {s!r}")
        rows.append(values)
        lines.append(n)
    if len(rows) < 2:
        raise ValueError(f"{p}: needs at least 2 rows, has {len(rows)}")
    kind = fmt
    if kind == "auto":
        width = len(rows[0])
        kind = {8: "tum", 7: "xyzq", 3: "xyz"}.get(width, "")
        if not kind:
            raise ValueError(
                f"{p}:{lines[0]}: {width} fields: expected 8 (tum), 7 (xyzq) or 3 (xyz)"
            )
    want = _COLUMNS[kind]
    for values, n in zip(rows, lines, strict=True):
        if len(values) != want:
            raise ValueError(f"{p}:{n}: {len(values)} fields, {kind} rows have {want}")
    a = np.array(rows, dtype=np.float64)
    stamps = None
    if kind == "tum":
        stamps, a = a[:, 0], a[:, 1:]
    if kind == "xyz":
        return a, None
    q = a[:, 3:7]
    norms = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(norms < 1e-9)
    if len(bad):
        raise ValueError(f"{p}:{lines[bad[0]]}: zero quaternion")
    T = np.tile(np.eye(4), (len(a), 1, 1))
    T[:, :3, :3] = se3.from_quaternion(q / norms[:, None])
    T[:, :3, 3] = a[:, :3]
    return T, stamps
