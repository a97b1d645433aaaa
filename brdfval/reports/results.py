"""Reading an experiment's results folder for a report, refusing inconsistent or mixed runs.

The folder is what ``brdfval evaluate`` writes: ``results.csv`` (one row per material, method and
count), ``summary.json`` (means, instability, provenance, completeness), ``patterns/`` and
``figures/``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brdfval.errors import BRDFFormatError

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


def load_results(path: str | os.PathLike[str]) -> ExperimentResults:
    """Load and check an experiment folder.

    Raises
    ------
    BRDFFormatError
        When ``summary.json`` or ``results.csv`` is missing or malformed, or when the two describe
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
    except json.JSONDecodeError as exc:
        raise BRDFFormatError(summary_path, f"is not valid JSON ({exc})") from exc
    rows: list[ResultRow] = []
    with csv_path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing_cols = [c for c in _REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
        if missing_cols:
            raise BRDFFormatError(csv_path, f"lacks the columns {', '.join(missing_cols)}")
        for line, rec in enumerate(reader, start=2):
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
        listed_set = {int(x) for x in listed} if key == "counts" else set(listed)
        extra = values - listed_set
        if extra:
            raise BRDFFormatError(
                csv_path,
                f"holds {key} {sorted(extra)} that summary.json (run {results.run_id}) does not list: "
                "the two files are from different runs",
            )
    return results
