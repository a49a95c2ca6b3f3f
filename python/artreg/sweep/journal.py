"""A sweep's journal: one JSON line per finished task, appended as each one arrives.

The first line is a header naming the sweep, the artreg version and the settings every
task's result depends on; each further line is ``{"key", "record", "worker", "seconds"}``,
in the order the tasks finished. A sweep that stops (killed, a worker lost for good, a
failing task) keeps every task it finished, and ``--resume`` runs only the others: it
accepts a journal only if its header equals the new sweep's (other settings or another
artreg would mix results of two different sweeps).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

__all__ = ["FORMAT", "Journal", "JournalEntry", "JournalError"]

log = logging.getLogger(__name__)
#: The header's format marker (and its version).
FORMAT = "artreg.sweep/journal"
FORMAT_VERSION = 1

JournalEntry = dict[str, Any]


class JournalError(ValueError):
    """A journal that cannot be resumed: not a journal, or another sweep's."""


def _header(name: str, version: str, settings: Mapping[str, Any]) -> dict[str, Any]:
    # Through JSON once, so it compares equal to a header read back from a file.
    return json.loads(
        json.dumps(
            {
                "format": FORMAT,
                "format_version": FORMAT_VERSION,
                "sweep": name,
                "artreg": version,
                "settings": dict(settings),
            }
        )
    )


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    keys = sorted(set(old) | set(new))
    return [f"{k}: {old.get(k)!r} -> {new.get(k)!r}" for k in keys if old.get(k) != new.get(k)]


class Journal:
    """The journal file of one sweep, open for appending.

    Parameters
    ----------
    path : str or Path
    name : str
        What the sweep runs (e.g. ``"explore"``).
    version : str
        The artreg version that runs the tasks.
    settings : mapping
        JSON-serialisable settings every task's result depends on (not the task list, so a
        longer sweep resumes a shorter one's tasks).
    resume : bool
        Keep the finished tasks of an existing journal (it must have the same header);
        otherwise an existing journal is started afresh.
    """

    def __init__(
        self,
        path: str | Path,
        name: str,
        version: str,
        settings: Mapping[str, Any],
        resume: bool = False,
    ) -> None:
        self.path = Path(path)
        self.header = _header(name, version, settings)
        self.entries: dict[str, JournalEntry] = {}
        if self.path.exists():
            if resume:
                self.entries = self._read()
            else:
                log.warning(
                    "%s exists: starting the sweep afresh (--resume keeps its finished tasks)",
                    self.path,
                )
        elif resume:
            log.info("%s does not exist: nothing to resume, every task runs", self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # Rewritten whole (a line a killed run left half-written goes), then replaced in one
        # step: a run killed now still leaves the old journal or the new one.
        fresh = self.path.with_name(self.path.name + ".new")
        fresh.write_text(
            "".join(json.dumps(e) + "\n" for e in [self.header, *self.entries.values()])
        )
        fresh.replace(self.path)
        self._file: IO[str] = self.path.open("a")

    def _read(self) -> dict[str, JournalEntry]:
        lines = self.path.read_text().splitlines()
        try:
            header = json.loads(lines[0]) if lines else None
        except json.JSONDecodeError:
            header = None
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise JournalError(f"{self.path}:1: not a sweep journal (no {FORMAT} header)")
        if header != self.header:
            top = {k: v for k, v in header.items() if k != "settings"}
            diff = _differences(top, {k: v for k, v in self.header.items() if k != "settings"})
            diff += _differences(header.get("settings") or {}, self.header["settings"])
            raise JournalError(
                f"{self.path} is the journal of another sweep ({'; '.join(diff)}): "
                "run without --resume to start afresh, or give another --out"
            )
        entries: dict[str, JournalEntry] = {}
        for n, line in enumerate(lines[1:], start=2):
            try:
                entry = json.loads(line)
                key = entry["key"]
                entry["record"]
            except (json.JSONDecodeError, KeyError, TypeError):
                if n == len(lines):  # the last line of a run killed while writing it
                    log.warning("%s:%d: a torn last line, dropped", self.path, n)
                    continue
                raise JournalError(f"{self.path}:{n}: not a journal entry") from None
            entries[str(key)] = entry
        log.info("%s: %d finished tasks to resume", self.path, len(entries))
        return entries

    def _write(self, obj: Mapping[str, Any]) -> None:
        self._file.write(json.dumps(obj) + "\n")
        self._file.flush()

    def add(self, key: str, record: Any, worker: str, seconds: float) -> JournalEntry:
        """Append a finished task; return its entry (its record as read back from JSON)."""
        entry = json.loads(
            json.dumps({"key": key, "record": record, "worker": worker, "seconds": seconds})
        )
        self.entries[key] = entry
        self._write(entry)
        return entry

    def close(self) -> None:
        """Close the file (every entry is on disk already)."""
        self._file.close()
