"""Write a recording folder: one ``.npz`` per frame, then the manifest."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from artreg.recording.format import FORMAT_NAME, MANIFEST, SCHEMA_VERSION, encode_frame
from artreg.recording.frame import RecordedFrame

__all__ = ["RecordingWriter"]


class RecordingWriter:
    """Writes frames into a new recording folder (schema version 1).

    The manifest is written by :meth:`close` (and :meth:`flush`); each frame file is written
    to a temporary name and renamed, so a crash leaves no half-written frame behind.

    Parameters
    ----------
    folder : str or Path
        Created if missing; must not hold a recording already unless `overwrite`.
    metadata : dict, optional
        Free-form JSON-serialisable information kept in the manifest (e.g. the scene).
    compress : bool
        ``np.savez_compressed`` (smaller, slower) or ``np.savez``.
    overwrite : bool
        Replace an existing recording's manifest (its old frame files are left in place).

    Examples
    --------
    >>> with RecordingWriter("run1", metadata={"scene": "pair"}) as rec:  # doctest: +SKIP
    ...     rec.write(frame)
    """

    def __init__(
        self,
        folder: str | Path,
        metadata: dict[str, Any] | None = None,
        *,
        compress: bool = True,
        overwrite: bool = False,
    ) -> None:
        if not isinstance(folder, (str, Path)):
            raise TypeError(f"folder must be a str or Path, got {type(folder).__name__}")
        self.folder = Path(folder)
        if (self.folder / MANIFEST).exists() and not overwrite:
            raise FileExistsError(f"folder: {self.folder} already holds a recording")
        if metadata is not None and not isinstance(metadata, dict):
            raise TypeError(f"metadata must be a dict, got {type(metadata).__name__}")
        try:
            self._metadata = json.loads(json.dumps(metadata or {}))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"metadata must be JSON-serialisable: {exc}") from None
        self._compress = bool(compress)
        (self.folder / "frames").mkdir(parents=True, exist_ok=True)
        self._entries: list[dict[str, Any]] = []
        self._closed = False

    def __len__(self) -> int:
        return len(self._entries)

    def write(self, frame: RecordedFrame) -> Path:
        """Store one frame; returns its file."""
        if self._closed:
            raise ValueError("the writer is closed")
        if not isinstance(frame, RecordedFrame):
            raise TypeError(f"frame must be a RecordedFrame, got {type(frame).__name__}")
        rel = f"frames/{len(self._entries):06d}.npz"
        path = self.folder / rel
        tmp = path.with_name(path.stem + ".tmp.npz")
        arrays: dict[str, Any] = encode_frame(frame)
        (np.savez_compressed if self._compress else np.savez)(tmp, **arrays)
        os.replace(tmp, path)
        self._entries.append({"file": rel, "timestamp": frame.timestamp})
        return path

    def flush(self) -> None:
        """Write the manifest for the frames so far."""
        from artreg import __version__

        manifest = {
            "format": FORMAT_NAME,
            "schema_version": SCHEMA_VERSION,
            "artreg_version": __version__,
            "metadata": self._metadata,
            "frames": self._entries,
        }
        tmp = self.folder / (MANIFEST + ".tmp")
        tmp.write_text(json.dumps(manifest, indent=1))
        os.replace(tmp, self.folder / MANIFEST)

    def close(self) -> None:
        """Write the manifest; no frames can be added afterwards."""
        if not self._closed:
            self.flush()
            self._closed = True

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
