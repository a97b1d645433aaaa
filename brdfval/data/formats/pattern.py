"""Sampling-pattern files (JSON): which grid positions a method measures.

A pattern holds the method that made it, its sample count, the source material (the BRDF or
database it was computed on), free parameters, and the sample positions as index quadruples
``(ti, pi, tv, pv)`` in canonical reciprocal order (see `brdfval.data.grid.canonical_positions`):
each reciprocal sample once, sorted by its reciprocal-sample id.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.formats._atomic import write_text_atomic
from brdfval.data.grid import canonical_positions, reciprocal_sample_id
from brdfval.errors import BRDFFormatError, BRDFValueError

__all__ = ["SamplingPattern", "read_pattern", "write_pattern", "PATTERN_FORMAT"]

PATTERN_FORMAT = "brdfval-sampling-pattern"
PATTERN_VERSION = 1


@dataclass
class SamplingPattern:
    """A set of reciprocal sample positions on the UTIA grid.

    Parameters
    ----------
    positions
        ``(n, 4)`` integer positions; canonicalised and sorted on construction. A position given
        twice (directly or as its reciprocal twin) is an error.
    method
        Name of the method that chose them (``adaptive``, ``uniform``, ``proposed1``, ...).
    source_material
        Material or database the pattern was computed on.
    parameters
        Method parameters worth recording (passes, seed, template, ...).
    """

    positions: NDArray
    method: str = "unknown"
    source_material: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        try:
            p = canonical_positions(self.positions)
        except ValueError as exc:
            raise BRDFValueError(str(exc)) from exc
        ids = reciprocal_sample_id(p)
        order = np.argsort(ids, kind="stable")
        ids, p = ids[order], p[order]
        dup = np.flatnonzero(np.diff(ids) == 0)
        if dup.size:
            raise BRDFValueError(
                f"sampling pattern lists position {tuple(int(x) for x in p[dup[0]])} twice "
                "(directly or as its reciprocal twin)"
            )
        self.positions = p

    @property
    def count(self) -> int:
        """Number of reciprocal samples."""
        return int(len(self.positions))

    @property
    def sample_ids(self) -> NDArray:
        """Reciprocal-sample ids of the positions, ascending."""
        return reciprocal_sample_id(self.positions)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": PATTERN_FORMAT,
            "version": PATTERN_VERSION,
            "method": self.method,
            "count": self.count,
            "source_material": self.source_material,
            "parameters": self.parameters,
            "samples": self.positions.tolist(),
        }

    @classmethod
    def from_positions(cls, positions: ArrayLike, **kwargs: Any) -> SamplingPattern:
        return cls(np.asarray(positions), **kwargs)


def write_pattern(pattern: SamplingPattern, path: str | os.PathLike[str]) -> Path:
    """Write a pattern as JSON, atomically (one sample per line, for readable diffs)."""
    doc = pattern.to_json()
    samples = doc.pop("samples")
    head = json.dumps(doc, indent=2, default=str)[:-2]
    body = ",\n".join("    " + json.dumps(s) for s in samples)
    text = head + ',\n  "samples": [\n' + body + ("\n  ]\n}\n" if samples else "]\n}\n")
    return write_text_atomic(path, text)


def read_pattern(path: str | os.PathLike[str]) -> SamplingPattern:
    """Read a pattern file, with errors naming the file and the fault."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BRDFFormatError(path, f"is not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != PATTERN_FORMAT:
        raise BRDFFormatError(path, f"is not a sampling pattern (no \"format\": \"{PATTERN_FORMAT}\")")
    if doc.get("version") != PATTERN_VERSION:
        raise BRDFFormatError(path, f"has pattern version {doc.get('version')!r}; this reader knows 1")
    samples = doc.get("samples")
    try:
        positions = np.asarray(samples, dtype=np.int64).reshape(-1, 4)
        if np.asarray(samples).ndim != 2 and len(samples):
            raise ValueError
    except (TypeError, ValueError) as exc:
        raise BRDFFormatError(
            path, "\"samples\" must be a list of [ti, pi, tv, pv] integer quadruples"
        ) from exc
    try:
        pattern = SamplingPattern(
            positions,
            method=str(doc.get("method", "unknown")),
            source_material=doc.get("source_material"),
            parameters=dict(doc.get("parameters") or {}),
        )
    except BRDFValueError as exc:
        raise BRDFFormatError(path, str(exc)) from exc
    if "count" in doc and doc["count"] != pattern.count:
        raise BRDFFormatError(
            path, f"says count {doc['count']} but lists {pattern.count} distinct samples"
        )
    return pattern
