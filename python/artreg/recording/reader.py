"""Read a recording folder: check the manifest, yield frames, skip and report corrupt ones."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from artreg.recording.format import MANIFEST, CorruptFrameError, check_manifest, decode_frame
from artreg.recording.frame import RecordedFrame

__all__ = ["Recording", "SkippedFrame"]


@dataclass(frozen=True)
class SkippedFrame:
    """A frame a reader could not use: its position, time (if known) and why."""

    index: int
    timestamp: float | None
    reason: str


class Recording:
    """A recording folder opened for reading.

    Iterating yields every readable :class:`RecordedFrame` in order; a frame whose file is
    missing, truncated or breaks the schema is skipped, appended to :attr:`skipped` and passed
    to `on_skip` (never raised).

    Parameters
    ----------
    folder : str or Path
    on_skip : callable(SkippedFrame), optional
        Told about every skipped frame as it happens.

    Raises
    ------
    FileNotFoundError
        The folder or its manifest does not exist.
    ValueError
        The manifest is not JSON or breaks the schema (the message names the field).
    """

    def __init__(
        self, folder: str | Path, on_skip: Callable[[SkippedFrame], None] | None = None
    ) -> None:
        if not isinstance(folder, (str, Path)):
            raise TypeError(f"folder must be a str or Path, got {type(folder).__name__}")
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise FileNotFoundError(f"folder: no recording folder at {self.folder}")
        path = self.folder / MANIFEST
        if not path.is_file():
            raise FileNotFoundError(f"folder: {self.folder} has no {MANIFEST}")
        try:
            manifest = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: not valid JSON ({exc})") from None
        self._entries = check_manifest(manifest, str(path))
        self.schema_version: int = manifest["schema_version"]
        self.metadata: dict[str, Any] = manifest.get("metadata", {})
        self.skipped: list[SkippedFrame] = []
        self._on_skip = on_skip

    def __len__(self) -> int:
        """Frames listed in the manifest (readable or not)."""
        return len(self._entries)

    @property
    def timestamps(self) -> list[float]:
        """Each listed frame's timestamp, from the manifest."""
        return [float(e["timestamp"]) for e in self._entries]

    def read_frame(self, index: int) -> RecordedFrame:
        """Read one frame.

        Raises
        ------
        IndexError
            `index` is outside the manifest.
        CorruptFrameError
            The file is missing, unreadable or breaks the schema.
        """
        if not 0 <= index < len(self._entries):
            raise IndexError(f"index {index} out of range for {len(self._entries)} frames")
        rel = self._entries[index]["file"]
        path = self.folder / rel
        try:
            with np.load(path, allow_pickle=False) as arrays:
                return decode_frame(arrays, rel, index)
        except CorruptFrameError:
            raise
        except FileNotFoundError:
            raise CorruptFrameError(f"{rel}: file missing") from None
        except Exception as exc:
            # Whatever a damaged file makes numpy's reader raise (zipfile, zlib, the .npy
            # header's parser, ...): the try holds nothing but reading this one file.
            raise CorruptFrameError(f"{rel}: unreadable ({type(exc).__name__}: {exc})") from None

    def __iter__(self) -> Iterator[RecordedFrame]:
        for i, entry in enumerate(self._entries):
            try:
                yield self.read_frame(i)
            except CorruptFrameError as exc:
                skip = SkippedFrame(i, float(entry["timestamp"]), str(exc))
                self.skipped.append(skip)
                if self._on_skip is not None:
                    self._on_skip(skip)
