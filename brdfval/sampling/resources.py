"""The shared things the methods draw on: database, template library, stored patterns.

One `Resources` serves every method run in a process (the ``brdfval sample`` command, one worker
of the experiment, a live capture): the aligned `TemplateLibrary` is built once per pattern
source, and a shared pattern (`brdfval.sampling.method.Artefact`) is read from the
`brdfval.sampling.artefacts.ArtefactStore` or computed and stored there when missing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.sampling.artefacts import ArtefactStore, code_identity
from brdfval.sampling.method import Artefact, PatternProducer
from brdfval.sampling.templates import TemplateLibrary

__all__ = ["Resources"]


class Resources:
    """Database, aligned template library and artefact store of the methods run in one process.

    Parameters
    ----------
    database
        The training database (`brdfval.data.database.Database`), a function opening it when a
        method first needs it, or ``None``.
    store
        Where shared patterns are kept: an `ArtefactStore`, a function of the database making one
        (called when the database is opened), or ``None`` (computed when asked, not kept). A
        store given no ``tables`` keys its per-material patterns by the tables of `table`, the
        very tables they are computed from.
    tables
        Further tables by name (an unknown query whose own artefacts a method needs, such as the
        adaptive pattern of ``brdfval sample --method adaptive --brdf FILE``).
    threads
        BLAS threads of database-wide computations (the global pattern).
    """

    def __init__(self, database: Any = None,
                 store: ArtefactStore | Callable[[Any], ArtefactStore] | None = None,
                 tables: Mapping[str, BRDFTable] | None = None, threads: int = 2) -> None:
        self._database = database
        self._store = store
        self._bind(store)
        self.tables = dict(tables or {})
        self.threads = int(threads)
        self._libraries: dict[tuple, TemplateLibrary] = {}

    @property
    def database(self) -> Any:
        """The database (opened on first use); a clear error for a method that needs one when
        there is none."""
        if self._database is None:
            raise BRDFValueError("this method needs a database (--db, or the built-in one)")
        if callable(self._database):
            self._database = self._database()
        return self._database

    @property
    def has_database(self) -> bool:
        return self._database is not None

    @property
    def store(self) -> ArtefactStore | None:
        """The artefact store (``None`` without one, or when made from a database there is none)."""
        if callable(self._store):
            if not self.has_database:
                return None
            self._store = self._bind(self._store(self.database))
        return self._store

    def _bind(self, store: Any) -> Any:
        """Give a store without tables this one's (`table`): what a pattern is keyed by is what it
        is computed from (`compute` reads `table` too)."""
        if isinstance(store, ArtefactStore) and store.tables is None:
            store.tables = self.table
        return store

    def table(self, name: str) -> BRDFTable:
        """A table by name: one of `tables`, else the database's."""
        if name in self.tables:
            return self.tables[name]
        return self.database[name]

    def library(self, producer: PatternProducer | None = None,
                parameters: Mapping[str, Any] | Any = ()) -> TemplateLibrary:
        """The database aligned to the template (Section 5), built once.

        With ``producer`` (Algorithm 1's), each material's pattern of a count is the artefact
        ``producer`` makes for it with ``parameters`` (proposed1's templates, the oracle's
        candidates), read from the store or computed there.
        """
        if (None,) not in self._libraries:
            self._libraries[(None,)] = TemplateLibrary.from_database(self.database)
        if producer is None:
            return self._libraries[(None,)]
        # patterns of other code are other patterns: the key holds the producer's code identity
        key = (producer, Artefact.of(producer, 0, parameters).parameters, code_identity(producer.modules))
        if key not in self._libraries:
            def source(name: str, count: int) -> np.ndarray:
                return np.asarray(self.pattern(Artefact.of(producer, count, parameters, name)).positions)

            base = self._libraries[(None,)]  # the aligned samples do not depend on the patterns
            library = TemplateLibrary(names=base.names, samples=base.samples, shifts=base.shifts,
                                      categories=base.categories, template=base.template,
                                      pattern_source=source)
            for cached in ("luminance", "template_slice"):
                if cached in base.__dict__:
                    library.__dict__[cached] = base.__dict__[cached]
            self._libraries[key] = library
        return self._libraries[key]

    def pattern(self, artefact: Artefact, progress: bool = False) -> SamplingPattern:
        """One shared pattern: from the store, or computed (and stored) when missing."""
        return self.patterns([artefact], progress)[0]

    def patterns(self, artefacts: Iterable[Artefact], progress: bool = False) -> list[SamplingPattern]:
        """Shared patterns in the order asked; missing ones computed together where the producer
        batches counts (one uniform tuning for all counts)."""
        artefacts = list(artefacts)
        found: dict[Artefact, SamplingPattern] = {}
        missing: list[Artefact] = []
        for a in artefacts:
            if a in found or a in missing:
                continue
            if self.store is not None and self.store.has(a):
                found[a] = self.store.load(a)
            else:
                missing.append(a)
        groups: dict[tuple, list[Artefact]] = {}
        for a in missing:
            count = None if a.producer.batch_counts else a.count
            groups.setdefault((a.producer, a.parameters, a.material, count), []).append(a)
        for group in groups.values():
            for a, pattern in zip(group, self.compute(group, progress), strict=True):
                found[a] = pattern
        return [found[a] for a in artefacts]

    def compute(self, artefacts: list[Artefact], progress: bool = False) -> list[SamplingPattern]:
        """Compute artefacts of one producer, parameters and material (any counts) and store them.

        Each pattern records the seconds its computation took (``parameters["seconds"]``, the
        time shared over a batch of counts).
        """
        first = artefacts[0]
        producer = first.producer
        if any((a.producer, a.parameters, a.material) != (producer, first.parameters, first.material)
               for a in artefacts):
            raise BRDFValueError("one computation serves artefacts of one producer, parameters and material")
        if producer.per_material:
            source = self.table(first.material)
        else:
            source = self.database if self.has_database else None
        t0 = time.perf_counter()
        patterns = producer.compute(source, [a.count for a in artefacts], dict(first.parameters),
                                    progress=progress, threads=self.threads)
        seconds = round((time.perf_counter() - t0) / len(artefacts), 4)
        for a, pattern in zip(artefacts, patterns, strict=True):
            pattern.parameters.setdefault("seconds", seconds)
            if self.store is not None:
                self.store.save(a, pattern)
        return patterns
