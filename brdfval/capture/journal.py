"""The run journal: one JSON object per line in ``RUN_DIR/journal.jsonl``, durable before the next move.

Every record is written, flushed and fsynced before the instrument is told to do anything else,
so a run killed at any moment (even SIGKILL or a power cut) loses at most the capture in
progress. A torn last line (the process died while writing it) is dropped, and cut off the
file, when the journal is opened again. Record types: ``segment`` (each start or resume, the
first record), ``dark`` and ``white`` (references, ``stage`` "start" or "end" of a segment),
``sample``, ``recovery``, ``check``, ``error``, ``end``, and ``sweeps`` (how a plan's slices are
measured in a segment, `brdfval.capture.run`). A sample
captured during a sweep has ``sweep`` (slice, node, smear) and one outside the plan ``extra``.

A run folder has one writer (its lock, `brdfval.data.formats._lock`); a journal written by two
(before the lock, or copied together by hand) may hold a sample twice. `unique_samples` keeps the
first record of each sample key and counts the others, so a sample is never counted twice.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from brdfval.errors import BRDFFormatError, BRDFPathError

__all__ = ["Journal", "JournalWriteError", "read_journal", "unique_samples", "JOURNAL_NAME"]

JOURNAL_NAME = "journal.jsonl"

_NUMBER = (int, float)
#: Fields the results are computed from, by record type: (name, JSON type, array dimensions or None).
_FIELDS: dict[str, tuple[tuple[str, Any, int | None], ...]] = {
    "sample": (("key", str, None), ("seq", int, None), ("t_model", _NUMBER, None),
               ("nudged", bool, None), ("direction", list, 1), ("grid", list, 1), ("actual", list, 1),
               ("frames", list, 2), ("saturated", list, 2)),
    "dark": (("t_model", _NUMBER, None), ("frames", list, 2), ("saturated", list, 2)),
    "white": (("t_model", _NUMBER, None), ("direction", list, 1), ("frames", list, 2),
              ("saturated", list, 2)),
}


def _field_problem(rec: dict[str, Any]) -> str | None:
    """What is wrong with the fields of a sample or reference record, or None."""
    for name, kind, ndim in _FIELDS.get(rec["type"], ()):
        value = rec.get(name)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            return f"its {name!r} is {value!r}"
        if isinstance(value, float) and not math.isfinite(value):
            return f"its {name!r} is {value!r}"
        if ndim is not None:
            try:
                arr = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError, OverflowError):
                return f"its {name!r} is not an array of numbers"
            if arr.ndim != ndim or not arr.size or not np.isfinite(arr).all():
                return f"its {name!r} is not a {ndim}-D array of finite numbers"
            if name in ("direction", "grid", "actual") and arr.shape != (4,):
                return f"its {name!r} has {arr.size} values, not 4"
    return None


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
        except (ValueError, RecursionError) as exc:  # JSONDecodeError, or bytes that are not UTF-8
            raise BRDFFormatError(path, f"line {n} is not a JSON record ({exc})") from exc
        if not isinstance(rec, dict) or not isinstance(rec.get("type"), str):
            raise BRDFFormatError(path, f"line {n} is not a journal record")
        problem = _field_problem(rec)
        if problem:
            raise BRDFFormatError(path, f"line {n} is a damaged {rec['type']} record: {problem}")
        records.append(rec)
    if tail and repair:
        with open(path, "rb+") as fh:
            fh.truncate(len(data) - len(tail))
            os.fsync(fh.fileno())
    return records


def unique_samples(records: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], int]:
    """The ``sample`` records, the first of each ``key`` in journal order, and how many repeat a key.

    Records are those of `read_journal`, whose sample records have a string ``key``.
    """
    seen: set[str] = set()
    unique = []
    duplicates = 0
    for rec in records:
        if rec.get("type") != "sample":
            continue
        key = rec.get("key")
        if isinstance(key, str):
            if key in seen:
                duplicates += 1
                continue
            seen.add(key)
        unique.append(rec)
    return unique, duplicates


class JournalWriteError(BRDFPathError):
    """The disk refused a journal record (full, read-only); the journal up to it is intact."""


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
        self._refused = ""

    def append(self, record: dict[str, Any]) -> None:
        """Write one record durably (write, flush, fsync) and keep it in `records`.

        Raises `JournalWriteError` naming the journal when the disk refuses it (full, gone
        read-only): the records before it are on disk, a part of this one at most is a torn
        last line, which the next open cuts off. Nothing more is written after that: a record
        appended to the torn part would share its line and make it unreadable.
        """
        if self._refused:
            raise JournalWriteError(self.path, f"not written (the disk refused an earlier record: "
                                               f"{self._refused}); every record before that one is on disk")
        try:
            self._fh.write(json.dumps(record, separators=(",", ":")) + "\n")
            self._fh.flush()
            if self.durable:
                os.fdatasync(self._fh.fileno())
        except OSError as exc:
            self._refused = str(exc.strerror or exc)
            raise JournalWriteError(
                self.path, f"cannot be written ({exc.strerror or exc}); every record before this "
                f"{record.get('type', '?')} record is on disk") from exc
        self.records.append(record)

    def close(self) -> None:
        try:
            self._fh.close()
        except OSError:  # the buffered rest of a record the disk refused (JournalWriteError)
            pass

    def of_type(self, kind: str) -> list[dict[str, Any]]:
        return [r for r in self.records if r["type"] == kind]

    def samples(self) -> list[dict[str, Any]]:
        """The sample records, each key once (`unique_samples`)."""
        return unique_samples(self.records)[0]

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
