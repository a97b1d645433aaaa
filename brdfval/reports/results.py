"""Reading an experiment's results folder for a report, refusing inconsistent or mixed runs.

The folder is what ``brdfval evaluate`` writes: ``results.csv`` (one row per material, method and
count), ``summary.json`` (means, instability, provenance, completeness), ``patterns/`` and
``figures/``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brdfval.data.formats._owned import read_marker
from brdfval.errors import BRDFFormatError
from brdfval.experiments.evaluate import RESULTS_FORMAT, RESULTS_MARKER

__all__ = ["ExperimentResults", "ResultRow", "load_results"]

_REQUIRED_COLUMNS = ("material", "category", "method", "count", "psnr", "seconds")


@dataclass(frozen=True)
class ResultRow:
    """One (material, method, count) outcome."""

    material: str
    category: str
    method: str
    count: int
    psnr: float
    seconds: float
    status: str = "ok"
    error: str = ""


@dataclass
class ExperimentResults:
    """An experiment's results, checked for consistency between ``results.csv`` and ``summary.json``."""

    path: Path
    summary: dict[str, Any]
    rows: list[ResultRow]
    problems: list[str] = field(default_factory=list)

    @property
    def run_id(self) -> str:
        return str(self.summary.get("run_id", "unknown"))

    @property
    def methods(self) -> list[str]:
        return list(self.summary.get("methods") or sorted({r.method for r in self.rows}))

    @property
    def counts(self) -> list[int]:
        return [int(c) for c in (self.summary.get("counts") or sorted({r.count for r in self.rows}))]

    @property
    def materials(self) -> list[str]:
        return list(self.summary.get("materials") or sorted({r.material for r in self.rows}))

    @property
    def complete(self) -> bool:
        """True only when the run says it is complete and nothing failed or is missing."""
        return bool(self.summary.get("complete")) and not self.failed and not self.missing

    @property
    def failed(self) -> list[ResultRow]:
        return [r for r in self.rows if r.status != "ok" or not math.isfinite(r.psnr)]

    @property
    def missing(self) -> list[tuple[str, str, int]]:
        have = {(r.material, r.method, r.count) for r in self.rows}
        return [
            (m, meth, c)
            for m in self.materials
            for meth in self.methods
            for c in self.counts
            if (m, meth, c) not in have
        ]

    def psnr(self, material: str, method: str, count: int) -> float | None:
        for r in self.rows:
            if (r.material, r.method, r.count) == (material, method, count) and r.status == "ok":
                return r.psnr
        return None

    def categories(self) -> dict[str, str]:
        return {r.material: r.category for r in self.rows}


def _float(value: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def _check_summary(path: Path, summary: Any) -> None:
    """Refuse a ``summary.json`` that is not the object evaluate writes, naming the entry."""
    if not isinstance(summary, dict):
        raise BRDFFormatError(path, f"is not a results summary (a JSON {type(summary).__name__}, not an "
                                    "object)")
    for key in ("methods", "counts", "materials"):
        value = summary.get(key)
        names = isinstance(value, list) and all(isinstance(x, str | int) for x in value)
        if value is not None and not names:
            raise BRDFFormatError(path, f"entry {key!r} is not a list of names or counts")
    for c in summary.get("counts") or []:
        if isinstance(c, bool) or not str(c).lstrip("-").isdigit():
            raise BRDFFormatError(path, f"entry 'counts' holds {c!r}, which is not a sample count")
    for key in ("mean_psnr", "instability", "mean_seconds"):
        table = summary.get(key)
        if table is None:
            continue
        if not (isinstance(table, dict) and all(isinstance(v, dict) for v in table.values())):
            raise BRDFFormatError(path, f"entry {key!r} is not a table of methods by count")
        for method, per in table.items():
            for count, v in per.items():
                if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
                    raise BRDFFormatError(path, f"entry {key!r} of {method} at {count} is {v!r}, not a "
                                                "number")


def _refuse_unfinished_run(folder: Path, summary: dict[str, Any]) -> None:
    """Refuse a folder an evaluate run has begun to rewrite and not finished.

    ``brdfval evaluate`` writes its marker without a run id when it starts and with its run id
    when its outputs are complete (partial or not); a marker whose run id is not the summary's
    means a run is still going on there or was killed, and its patterns may already be the new
    run's while the summary still describes the old one: a report would mix the two.
    """
    marker = read_marker(folder / RESULTS_MARKER, RESULTS_FORMAT)
    if marker is None:  # a folder of a brdfval before the marker
        return
    if marker.get("run_id") != summary.get("run_id"):
        raise BRDFFormatError(
            folder, f"a `brdfval evaluate` run into this folder has not finished (it is still running, or "
                    f"was killed): summary.json is of run {summary.get('run_id', '?')}, and the new run may "
                    "have replaced some of its patterns; run `brdfval evaluate` into it again to the end (an "
                    "interrupted command resumes where it stopped) before making a report")


def load_results(path: str | os.PathLike[str]) -> ExperimentResults:
    """Load and check an experiment folder.

    Raises
    ------
    BRDFFormatError
        When ``summary.json`` or ``results.csv`` is missing, malformed or truncated, when an
        evaluate run into the folder has not finished, or when the two files describe
        different runs (methods, counts or materials in one that the other does not list), so that
        results of different runs are never silently mixed in one report.
    """
    folder = Path(path)
    if not folder.is_dir():
        raise BRDFFormatError(folder, "is not a results folder (run `brdfval evaluate` first)")
    summary_path = folder / "summary.json"
    csv_path = folder / "results.csv"
    for needed in (summary_path, csv_path):
        if not needed.is_file():
            raise BRDFFormatError(needed, "is missing: not a complete results folder")
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise BRDFFormatError(summary_path, f"is not valid JSON ({exc})") from exc
    _check_summary(summary_path, summary)
    _refuse_unfinished_run(folder, summary)
    try:
        text = csv_path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BRDFFormatError(csv_path, f"is not a UTF-8 text file ({exc.reason} at byte "
                                        f"{exc.start})") from exc
    if text and not text.endswith("\n"):
        # evaluate ends every row with a newline: a file without one was cut short, and its last
        # row may hold a number cut in the middle
        raise BRDFFormatError(csv_path, "ends in the middle of a row: the file is truncated (run "
                                        "`brdfval evaluate` again to rewrite it)")
    rows: list[ResultRow] = []
    with io.StringIO(text, newline="") as fh:
        reader = csv.DictReader(fh)
        missing_cols = [c for c in _REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
        if missing_cols:
            raise BRDFFormatError(csv_path, f"lacks the columns {', '.join(missing_cols)}")
        for line, rec in enumerate(reader, start=2):
            if None in rec or None in rec.values():
                n = len([v for k, v in rec.items() if k is not None and v is not None])
                n += len(rec.get(None) or [])
                raise BRDFFormatError(csv_path, f"line {line} has {n} fields where the header has "
                                                f"{len(reader.fieldnames)}: a damaged or truncated row")
            try:
                count = int(rec["count"])
            except ValueError as exc:
                raise BRDFFormatError(
                    csv_path, f"line {line}: count {rec['count']!r} is not an integer"
                ) from exc
            rows.append(
                ResultRow(
                    material=rec["material"],
                    category=rec["category"],
                    method=rec["method"],
                    count=count,
                    psnr=_float(rec["psnr"]),
                    seconds=_float(rec["seconds"]),
                    status=rec.get("status") or "ok",
                    error=rec.get("error") or "",
                )
            )
    results = ExperimentResults(folder, summary, rows)
    for key, values in (
        ("methods", {r.method for r in rows}),
        ("counts", {r.count for r in rows}),
        ("materials", {r.material for r in rows}),
    ):
        listed = summary.get(key)
        if listed is None:
            continue
        listed_set = {int(x) for x in listed} if key == "counts" else {str(x) for x in listed}
        extra = values - listed_set
        if extra:
            raise BRDFFormatError(
                csv_path,
                f"holds {key} {sorted(extra)} that summary.json (run {results.run_id}) does not list: "
                "the two files are from different runs",
            )
    return results
