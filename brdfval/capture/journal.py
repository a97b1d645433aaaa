"""The run journal: one JSON object per line in ``RUN_DIR/journal.jsonl``, durable before the next move.

Every record is written, flushed and fsynced before the instrument is told to do anything else,
so a run killed at any moment (even SIGKILL or a power cut) loses at most the capture in
progress. A torn last line (the process died while writing it) is dropped, and cut off the
file, when the journal is opened again. Record types: ``start``, ``segment`` (each start or
resume), ``dark`` and ``white`` (references), ``sample``, ``recovery``, ``error``, ``end``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from brdfval.errors import BRDFFormatError

__all__ = ["Journal", "read_journal", "JOURNAL_NAME"]

JOURNAL_NAME = "journal.jsonl"


def read_journal(path: str | os.PathLike[str], repair: bool = False) -> list[dict[str, Any]]:
    """Records of a journal; a torn final line is ignored (and cut off with ``repair=True``).

    A malformed line anywhere else is an error naming the file and line.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
    lines = data.split(b"\n")
    tail = lines.pop()  # after the last newline: empty, or a torn record
    records = []
    for n, raw in enumerate(lines, start=1):
        try:
            rec = json.loads(raw)
        except json.JSONDecodeError as exc:
            raise BRDFFormatError(path, f"line {n} is not a JSON record ({exc})") from exc
        if not isinstance(rec, dict) or "type" not in rec:
            raise BRDFFormatError(path, f"line {n} is not a journal record")
        records.append(rec)
    if tail and repair:
        with open(path, "rb+") as fh:
            fh.truncate(len(data) - len(tail))
            os.fsync(fh.fileno())
    return records


class Journal:
    """Append-only JSON-lines journal, each record on disk (fdatasync) before `append` returns.

    ``durable=False`` skips the sync (flush only): for tests and benchmarks that do not kill.
    """

    def __init__(self, path: str | os.PathLike[str], durable: bool = True) -> None:
        self.durable = bool(durable)
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.records = read_journal(self.path, repair=True) if self.path.exists() else []
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open for the run

    def append(self, record: dict[str, Any]) -> None:
        """Write one record durably (write, flush, fsync) and keep it in `records`."""
        self._fh.write(json.dumps(record, separators=(",", ":")) + "\n")
        self._fh.flush()
        if self.durable:
            os.fdatasync(self._fh.fileno())
        self.records.append(record)

    def of_type(self, kind: str) -> list[dict[str, Any]]:
        return [r for r in self.records if r["type"] == kind]

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
