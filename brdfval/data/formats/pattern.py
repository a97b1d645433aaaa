"""Sampling-pattern files (JSON): which grid positions a method measures.

A pattern holds the method that made it, its sample count, the source material (the BRDF or
database it was computed on), free parameters, and the sample positions as index quadruples
``(ti, pi, tv, pv)`` in canonical reciprocal order (see `brdfval.data.grid.canonical_positions`):
each reciprocal sample once, sorted by its reciprocal-sample id.
"""

from __future__ import annotations

import itertools
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.formats._atomic import check_target, write_text_atomic
from brdfval.data.formats._sniff import FileKind
from brdfval.data.grid import N_PHI, N_THETA, canonical_positions, reciprocal_sample_id
from brdfval.errors import BRDFFormatError, BRDFValueError

__all__ = ["SamplingPattern", "read_pattern", "write_pattern", "check_pattern_target", "PATTERN_FORMAT",
           "PATTERN_FILE", "PATTERN_EXTENSION"]

PATTERN_FORMAT = "brdfval-sampling-pattern"
PATTERN_VERSION = 1
#: What an existing file must be for `write_pattern` to replace it: a pattern file.
PATTERN_FILE = FileKind("a brdfval sampling pattern (JSON)",
                        lambda head, size: f'"{PATTERN_FORMAT}"'.encode() in head)
#: The extension of a pattern file (the README's table of formats): what `write_pattern` writes.
PATTERN_EXTENSION = ".json"
#: Exclusive upper bounds of ``(ti, pi, tv, pv)``.
_POSITION_LIMITS = (N_THETA, N_PHI, N_THETA, N_PHI)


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
        given = np.asarray(self.positions)
        if given.dtype == bool or not (np.issubdtype(given.dtype, np.integer)
                                       or np.issubdtype(given.dtype, np.floating) or given.size == 0):
            raise BRDFValueError(f"sample positions must be integers, got an array of {given.dtype}")
        if np.issubdtype(given.dtype, np.floating) and given.size and not (
                np.isfinite(given).all() and np.array_equal(given, np.round(given))):
            raise BRDFValueError("sample positions must be integers, got non-integral values")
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


def check_pattern_target(path: str | os.PathLike[str]) -> Path:
    """Check that a pattern may be written to ``path``, before any work that computes it.

    Refused, naming the path (`brdfval.errors.BRDFFormatError` or `brdfval.errors.BRDFPathError`):
    a name not ending in ``.json`` (a pattern named ``p.bin`` or ``p.txt`` would pass for a file of
    another format), and whatever `brdfval.data.formats._atomic.check_target` refuses (a folder, a
    path under a file, an existing file that is not a pattern).
    """
    path = Path(path)
    if path.suffix.lower() != PATTERN_EXTENSION:
        raise BRDFFormatError(path, f"cannot be written as a sampling pattern: extension {path.suffix!r}; "
                                    f"a pattern file is named *{PATTERN_EXTENSION}")
    return check_target(path, PATTERN_FILE)


def write_pattern(pattern: SamplingPattern, path: str | os.PathLike[str]) -> Path:
    """Write a pattern as JSON, atomically (one sample per line, for readable diffs).

    ``path`` must end in ``.json`` and may replace only a pattern file (`check_pattern_target`).
    """
    check_pattern_target(path)
    doc = pattern.to_json()
    samples = doc.pop("samples")
    head = json.dumps(doc, indent=2, default=str)[:-2]
    body = ",\n".join("    " + json.dumps(s) for s in samples)
    text = head + ',\n  "samples": [\n' + body + ("\n  ]\n}\n" if samples else "]\n}\n")
    return write_text_atomic(path, text, kind=PATTERN_FILE)


def _positions(path: Path, samples: Any) -> NDArray:
    """``(n, 4)`` int64 positions of a JSON ``samples`` value, each an integer (not a bool) in range.

    Checked here, once, for every pattern read: a float, a string, a bool or an out-of-range
    number is an error naming the file, the sample and the value, never silently truncated.
    """
    shape_error = BRDFFormatError(path, '"samples" must be a list of [ti, pi, tv, pv] integer quadruples')
    if not isinstance(samples, list):
        raise shape_error
    if any(type(s) is not list or len(s) != 4 for s in samples):
        k = next(k for k, s in enumerate(samples) if type(s) is not list or len(s) != 4)
        raise BRDFFormatError(path, f'sample {k} is {samples[k]!r}; "samples" must be a list of '
                                    "[ti, pi, tv, pv] integer quadruples")
    flat = list(itertools.chain.from_iterable(samples))
    if any(type(x) is not int for x in flat):  # bool is a subclass of int: `type` tells them apart
        k = next(k for k, x in enumerate(flat) if type(x) is not int)
        raise BRDFFormatError(path, f"sample {k // 4} {samples[k // 4]!r}: {flat[k]!r} is not an "
                                    "integer grid index")
    if flat and (min(flat) < 0 or max(flat) >= max(_POSITION_LIMITS)):
        k = next(k for k, x in enumerate(flat) if not 0 <= x < _POSITION_LIMITS[k % 4])
        raise _range_error(path, samples, k)
    positions = np.asarray(flat, dtype=np.int64).reshape(-1, 4)
    outside = (positions >= _POSITION_LIMITS).any(axis=1)
    if outside.any():
        k = int(np.flatnonzero(outside)[0])
        raise _range_error(path, samples, 4 * k + int(np.argmax(positions[k] >= _POSITION_LIMITS)))
    return positions


def _range_error(path: Path, samples: list, k: int) -> BRDFFormatError:
    names = ("ti", "pi", "tv", "pv")
    value = samples[k // 4][k % 4]
    return BRDFFormatError(path, f"sample {k // 4} {samples[k // 4]!r}: {names[k % 4]} = {value} is "
                                 f"outside 0..{_POSITION_LIMITS[k % 4] - 1}")


def read_pattern(path: str | os.PathLike[str]) -> SamplingPattern:
    """Read a pattern file, with errors naming the file and the fault.

    Positions must be integers (not bools, not floats, not strings) within the 6x48x6x48 grid,
    each reciprocal sample at most once; ``count``, when present, must equal their number.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BRDFFormatError(path, f"is not valid JSON ({exc})") from exc
    except RecursionError:
        raise BRDFFormatError(path, "is not a sampling pattern (JSON nested too deeply)") from None
    if not isinstance(doc, dict) or doc.get("format") != PATTERN_FORMAT:
        raise BRDFFormatError(path, f"is not a sampling pattern (no \"format\": \"{PATTERN_FORMAT}\")")
    if doc.get("version") != PATTERN_VERSION or type(doc.get("version")) is not int:
        raise BRDFFormatError(path, f"has pattern version {doc.get('version')!r}; this reader knows 1")
    positions = _positions(path, doc.get("samples"))
    method = doc.get("method", "unknown")
    source = doc.get("source_material")
    parameters = doc.get("parameters") or {}
    if not isinstance(method, str):
        raise BRDFFormatError(path, f'"method" must be a string, got {method!r}')
    if source is not None and not isinstance(source, str):
        raise BRDFFormatError(path, f'"source_material" must be a string or null, got {source!r}')
    if not isinstance(parameters, dict):
        raise BRDFFormatError(path, f'"parameters" must be an object, got {parameters!r}')
    try:
        pattern = SamplingPattern(positions, method=method, source_material=source,
                                  parameters=dict(parameters))
    except BRDFValueError as exc:
        raise BRDFFormatError(path, str(exc)) from exc
    if "count" in doc and (type(doc["count"]) is not int or doc["count"] != pattern.count):
        raise BRDFFormatError(
            path, f"says count {doc['count']!r} but lists {pattern.count} distinct samples"
        )
    return pattern
