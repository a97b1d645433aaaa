"""Precomputed adaptive patterns of database materials, cached on disk (Section 7).

*proposed1* measures with "precomputed sampling patterns obtained for each BRDF from the database
using the method proposed in Section 6" (Algorithm 1). `AdaptivePatternStore` is the view of an
`brdfval.sampling.artefacts.ArtefactStore` that holds them: one pattern per material and count,
keyed by Algorithm 1's parameters, the material's name and table
(`brdfval.sampling.artefacts.table_digest`) and the code of `brdfval.sampling.adaptive`
(``ROOT/adaptive/<key16>/<count>/<material>.<sha16>.json``).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.sampling.adaptive import ADAPTIVE_PATTERN, AdaptiveParameters
from brdfval.sampling.artefacts import ArtefactStore, database_digest, default_store_root
from brdfval.sampling.method import Artefact
from brdfval.sampling.resources import Resources

__all__ = ["AdaptivePatternStore", "database_digest", "default_store_root"]


class AdaptivePatternStore:
    """Adaptive patterns (Algorithm 1) per material and count, computed on demand and cached.

    Parameters
    ----------
    root
        Folder of the artefact store.
    passes
        Refinement passes of Algorithm 1 (``None``: its default).
    database
        Identity of the database (`database_digest`); ``None`` when the tables are not a
        database's. The patterns, each of one material, are keyed by its table, not by it.

    Notes
    -----
    `path`, `has` and `load` take a material's name: its table must have been given before
    (`get`, `compute`, or a `source` of its database), since the table is what keys its pattern.
    """

    def __init__(self, root: str | os.PathLike[str], passes: int | None = None,
                 database: str | None = None) -> None:
        self.parameters = AdaptiveParameters() if passes is None else AdaptiveParameters(passes=int(passes))
        self.passes = self.parameters.passes
        self._tables: dict[str, BRDFTable] = {}
        self.store = ArtefactStore(root, database, tables=self._table)

    def _table(self, name: str) -> BRDFTable:
        if name not in self._tables:
            raise BRDFValueError(f"the adaptive pattern of {name!r} is keyed by its table, which was not "
                                 f"given: call get(table, count) or compute(table, count) first")
        return self._tables[name]

    def _given(self, table: BRDFTable) -> None:
        if self._tables.get(table.name) is not table:  # another table of that name: key it anew
            self._tables[table.name] = table
            self.store.forget_material(table.name)

    def _artefact(self, name: str, count: int) -> Artefact:
        return Artefact.of(ADAPTIVE_PATTERN, count, self.parameters, name)

    def path(self, name: str, count: int) -> Path:
        return self.store.path(self._artefact(name, count))

    def has(self, name: str, count: int) -> bool:
        return self.store.has(self._artefact(name, count))

    def load(self, name: str, count: int) -> SamplingPattern:
        return self.store.load(self._artefact(name, count))

    def compute(self, table: BRDFTable, count: int) -> SamplingPattern:
        """Run Algorithm 1 on ``table`` and store the pattern (atomically); returns it."""
        self._given(table)
        resources = Resources(store=self.store, tables={table.name: table})
        return resources.compute([self._artefact(table.name, count)])[0]

    def get(self, table: BRDFTable, count: int) -> SamplingPattern:
        """The stored pattern, computed first when missing."""
        self._given(table)
        if self.has(table.name, count):
            return self.load(table.name, count)
        return self.compute(table, count)

    def source(self, db) -> Callable[[str, int], NDArray]:
        """``pattern_source(name, count) -> positions`` for a `TemplateLibrary` over ``db``."""

        def positions(name: str, count: int) -> NDArray:
            return np.asarray(self.get(db[name], count).positions)

        return positions
