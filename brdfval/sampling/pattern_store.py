"""Precomputed adaptive patterns of database materials, cached on disk (Section 7).

*proposed1* measures with "precomputed sampling patterns obtained for each BRDF from the database
using the method proposed in Section 6" (Algorithm 1). `AdaptivePatternStore` computes such a
pattern once per (material, count, passes) and keeps it as a pattern JSON file::

    ROOT/adaptive-p<passes>/<count>/<material>.json

``ROOT`` is chosen by the caller: ``DB_DIR/templates`` for ``brdfval sample`` (next to the
database; the user cache folder when that is not writable) or the experiment's cache folder. The
folder name carries the database identity (``index.json`` digest) so that patterns of another
database are never reused.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from brdfval.data.formats.pattern import SamplingPattern, read_pattern, write_pattern
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError

__all__ = ["AdaptivePatternStore", "database_digest", "default_store_root"]


def database_digest(db_path: str | os.PathLike[str]) -> str:
    """SHA-256 of a database folder's ``index.json`` (its identity)."""
    index = Path(db_path) / "index.json"
    try:
        return hashlib.sha256(index.read_bytes()).hexdigest()
    except OSError as exc:
        raise BRDFFormatError(index, f"cannot be read ({exc.strerror or exc})") from exc


def default_store_root(db_path: str | os.PathLike[str]) -> Path:
    """``DB_DIR/templates`` when writable, else the user cache folder keyed by the database digest."""
    root = Path(db_path) / "templates"
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = root / ".write-test"
        probe.write_text("", encoding="utf-8")
        probe.unlink()
        return root
    except OSError:
        import platformdirs

        return Path(platformdirs.user_cache_dir("brdfval")) / "templates" / database_digest(db_path)[:16]


class AdaptivePatternStore:
    """Adaptive patterns (Algorithm 1) per material and count, computed on demand and cached.

    Parameters
    ----------
    root
        Cache folder (see the module docstring).
    passes
        Refinement passes of Algorithm 1 (part of the cache path).
    tag
        Extra path component, normally the first characters of the database digest.
    """

    def __init__(self, root: str | os.PathLike[str], passes: int | None = None, tag: str = "") -> None:
        from brdfval.sampling.adaptive import DEFAULT_PASSES

        self.passes = DEFAULT_PASSES if passes is None else int(passes)
        self.root = Path(root) / (f"adaptive-p{self.passes}" + (f"-{tag}" if tag else ""))

    def path(self, name: str, count: int) -> Path:
        return self.root / str(int(count)) / f"{name}.json"

    def has(self, name: str, count: int) -> bool:
        return self.path(name, count).is_file()

    def load(self, name: str, count: int) -> SamplingPattern:
        return read_pattern(self.path(name, count))

    def compute(self, table: BRDFTable, count: int) -> SamplingPattern:
        """Run Algorithm 1 on ``table`` and store the pattern (atomically); returns it."""
        import time

        from brdfval.sampling.adaptive import adaptive_pattern

        t0 = time.perf_counter()
        pattern = adaptive_pattern(table, int(count), passes=self.passes)
        pattern.parameters["seconds"] = round(time.perf_counter() - t0, 4)
        write_pattern(pattern, self.path(table.name, count))
        return pattern

    def get(self, table: BRDFTable, count: int) -> SamplingPattern:
        """The stored pattern, computed first when missing."""
        if self.has(table.name, count):
            return self.load(table.name, count)
        return self.compute(table, count)

    def source(self, db) -> callable:
        """``pattern_source(name, count) -> positions`` for a `TemplateLibrary` over ``db``."""

        def positions(name: str, count: int) -> NDArray:
            return np.asarray(self.get(db[name], count).positions)

        return positions
