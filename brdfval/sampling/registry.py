"""The registry of sampling methods: one entry per method, read by every driver.

In the style of colour-science's ``DELTA_E_METHODS``: `METHODS` maps a name to the method's
`brdfval.sampling.method.SamplingMethod`, in the order of the paper's legends. The command line
(``brdfval sample``, ``reconstruct``, ``evaluate``), the experiment, its figures and reports, the
main job and the live capture all iterate it; none of them names a method. Adding a method is one
module that defines its ``METHOD`` and one line here (or `register_method` at run time).

`sample_table` and `sample_source` run a method from Python: offline against a stored table, or
sample by sample for a capture. A query is left out of the database it is sampled with
(`left_out_materials`) when it is one of its materials: by name, or by values, so that a renamed or
converted copy cannot serve as its own template.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

from brdfval.data.database import Database, load_database
from brdfval.data.database.copies import copies_in
from brdfval.data.table import BRDFTable
from brdfval.databases import default_database
from brdfval.errors import BRDFValueError
from brdfval.sampling.adaptive import METHOD as ADAPTIVE
from brdfval.sampling.artefacts import ArtefactStore, database_digest, default_store_root
from brdfval.sampling.global_pattern import METHOD as GLOBAL
from brdfval.sampling.linbasis import METHOD as LINBASIS
from brdfval.sampling.lincomb import METHOD as LINCOMB
from brdfval.sampling.measurement import SamplingResult, StepSource, TableMeasurer
from brdfval.sampling.method import MethodContext, SamplingMethod, check_count, make_parameters
from brdfval.sampling.oracle import METHOD as ORACLE
from brdfval.sampling.proposed1 import METHOD as PROPOSED1
from brdfval.sampling.proposed2 import METHOD as PROPOSED2
from brdfval.sampling.resources import Resources
from brdfval.sampling.slices import METHOD as SLICES
from brdfval.sampling.uniform import METHOD as UNIFORM

__all__ = [
    "METHODS",
    "register_method",
    "get_method",
    "default_methods",
    "live_methods",
    "reference_method",
    "open_resources",
    "left_out_materials",
    "sample_table",
    "sample_source",
]

#: name -> method, in the order of the paper's legends (adaptive, uniform, global, lin.comb.,
#: slices, proposed1, proposed2; linbasis, compared in the paper's text, beside lin.comb.) and the
#: oracle bound.
METHODS: dict[str, SamplingMethod] = {
    m.name: m
    for m in (ADAPTIVE, UNIFORM, GLOBAL, LINCOMB, LINBASIS, SLICES, PROPOSED1, PROPOSED2, ORACLE)
}


def register_method(method: SamplingMethod) -> SamplingMethod:
    """Add (or replace) a method; every driver sees it from then on. Returns it."""
    METHODS[method.name] = method
    return method


def get_method(name: str) -> SamplingMethod:
    """The registered method ``name``; a clear error naming the known ones otherwise."""
    try:
        return METHODS[name]
    except KeyError:
        raise BRDFValueError(f"unknown method {name!r}; known: {', '.join(METHODS)}") from None


def default_methods() -> tuple[str, ...]:
    """The methods of the default comparison: all but the bounds (requested explicitly)."""
    return tuple(name for name, m in METHODS.items() if m.kind != "bound")


def reference_method() -> str | None:
    """The method the instability IS is measured against (Section 8: *adaptive*, kind ``reference``)."""
    return next((name for name, m in METHODS.items() if m.kind == "reference"), None)


def live_methods() -> tuple[str, ...]:
    """Methods that can choose each next sample of a live capture."""
    return tuple(name for name, m in METHODS.items() if m.live)


def open_resources(method: SamplingMethod, parameters: Any, db: Any = None,
                   tables: Mapping[str, BRDFTable] | None = None, threads: int = 2) -> Resources:
    """Resources for ``method``: when it learns from a database, ``db`` (a `Database`, a folder, or
    ``None`` for the built-in one, `brdfval.databases.default_database`, built when missing),
    opened on first use, with its artefact store next to it
    (`brdfval.sampling.artefacts.default_store_root`)."""
    database = None
    if method.learns(parameters):
        if isinstance(db, Database):
            database = db
        elif db is None:
            database = default_database  # built into its cache folder when missing
        else:
            database = functools.partial(load_database, db)
    return Resources(database=database, store=_store_beside, tables=tables, threads=threads)


def _store_beside(database: Database) -> ArtefactStore:
    return ArtefactStore(default_store_root(database.path), database_digest(database.path))


def left_out_materials(method: SamplingMethod, resources: Resources, query: BRDFTable) -> tuple[str, ...]:
    """The database materials a leave-one-out method must not use for ``query``.

    "Results of method *proposed1* and *proposed2* were computed with the query material excluded
    from the database" (Filip & Vavra 2014, Section 7). A material is the query when it has its
    name or its values (`brdfval.data.database.copies.same_values`): a copy under another name or
    in another format (``query.bin`` of ``m076_fabric111``, its EXR) would otherwise be found as
    the best template of itself. Empty for methods that learn nothing from a database, or without
    one.
    """
    if not (method.leave_one_out and resources.has_database):
        return ()
    database = resources.database
    by_name = (query.name,) if query.name in database else ()
    return by_name + tuple(n for n in copies_in(database, query.values) if n != query.name)


def sample_table(method: str, query: BRDFTable, db: Any = None, count: int = 1438,
                 parameters: Mapping[str, Any] | None = None, progress: bool = False) -> SamplingResult:
    """Run a method on a stored table, reading it only where the method asks.

    Parameters
    ----------
    method
        A name in `METHODS`.
    query
        The material to measure (seen only through a `TableMeasurer`; the ``bound`` methods get
        its whole table).
    db
        A `Database`, a database folder, or ``None`` for the built-in database (opened only for
        methods that learn from it). The query is left out of it when it is one of its materials
        (by name or by values: `left_out_materials`) and the method leaves one out.
    count
        Number of samples.
    parameters
        The method's parameters by name (the rest keep their defaults).
    """
    entry = get_method(method)
    count = check_count(count)
    if not isinstance(query, BRDFTable):
        raise BRDFValueError(f"the query must be a BRDFTable, got {type(query).__name__}")
    params = make_parameters(entry, parameters)
    resources = open_resources(entry, params, db, tables={query.name: query})
    exclude = left_out_materials(entry, resources, query)
    context = MethodContext(count=count, parameters=params, resources=resources, query=query.name,
                            exclude=exclude, truth=query if entry.kind == "bound" else None,
                            progress=progress)
    return entry.select(TableMeasurer(query), context)


def sample_source(method: str, count: int, db: Any = None, exclude: str | None = None,
                  parameters: Mapping[str, Any] | None = None) -> StepSource:
    """A ``next_positions(measured) -> positions | None`` source for a live capture run.

    ``db`` as in `sample_table`; ``exclude`` names a database material never used.
    """
    entry = get_method(method)
    if not entry.live:
        raise BRDFValueError(f"{method} cannot drive a live capture; these can: {', '.join(live_methods())}")
    count = check_count(count)
    params = make_parameters(entry, parameters)
    resources = open_resources(entry, params, db)
    context = MethodContext(count=count, parameters=params, resources=resources,
                            exclude=(exclude,) if exclude else ())
    return StepSource(entry.steps(context))
