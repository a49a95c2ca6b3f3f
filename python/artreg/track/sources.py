"""Open what ``artreg track --input`` names: a recording folder or a ROS bag."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from artreg.recording.format import MANIFEST
from artreg.recording.reader import Recording, SkippedFrame

__all__ = ["open_source"]


def open_source(
    path: str | Path,
    topics: Sequence[str] | None = None,
    on_skip: Callable[[SkippedFrame], None] | None = None,
    world_frame: str | None = None,
) -> Any:
    """A :class:`~artreg.recording.Recording` or an :class:`artreg.ros.BagSource` for `path`.

    Both iterate :class:`~artreg.recording.RecordedFrame` s, have ``len`` and a ``skipped``
    list. A folder with ``manifest.json`` is a recording; a ``.bag`` file or a folder with
    ``metadata.yaml`` is a bag.

    Raises
    ------
    FileNotFoundError
        Nothing at `path`, or a folder that is neither.
    ValueError
        `topics` given for a recording; a bad manifest; a bad bag or topic (TopicError).
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"--input: nothing at {p}")
    if p.is_dir() and (p / MANIFEST).exists():
        if topics:
            raise ValueError("--topics applies to ROS bags; a recording folder has no topics")
        return Recording(p, on_skip=on_skip)
    if (p.is_file() and p.suffix == ".bag") or (p.is_dir() and (p / "metadata.yaml").exists()):
        from artreg.ros.bag import BagSource

        return BagSource(p, topics, world_frame=world_frame, on_skip=on_skip)
    raise FileNotFoundError(
        f"--input: {p} is neither a recording folder (with {MANIFEST}) nor a ROS bag "
        "(a .bag file or a folder with metadata.yaml)"
    )
