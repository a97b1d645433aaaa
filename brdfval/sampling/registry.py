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
from typing import TYPE_CHECKING, Any

import numpy as np

from brdfval.data.database import Database, load_database
from brdfval.data.table import BRDFTable
from brdfval.databases import default_database
from brdfval.errors import BRDFValueError
from brdfval.sampling.adaptive import METHOD as ADAPTIVE
from brdfval.sampling.artefacts import ArtefactStore, database_digest, default_store_root
from brdfval.sampling.global_pattern import METHOD as GLOBAL
from brdfval.sampling.linbasis import METHOD as LINBASIS
from brdfval.sampling.lincomb import METHOD as LINCOMB
from brdfval.sampling.measurement import SamplingResult, StepSource, TableMeasurer
from brdfval.sampling.method import MethodContext, SamplingMethod, make_parameters
from brdfval.sampling.oracle import METHOD as ORACLE
from brdfval.sampling.proposed1 import METHOD as PROPOSED1
from brdfval.sampling.proposed2 import METHOD as PROPOSED2
from brdfval.sampling.resources import Resources
from brdfval.sampling.slices import METHOD as SLICES
from brdfval.sampling.uniform import METHOD as UNIFORM

if TYPE_CHECKING:
    from numpy.typing import NDArray

__all__ = [
    "METHODS",
    "register_method",
    "get_method",
    "default_methods",
    "live_methods",
    "reference_method",
    "open_resources",
    "left_out_materials",
    "database_copies",
    "SAME_MATERIAL_RTOL",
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


#: Largest relative difference at which a database table counts as the query itself: half
#: precision's rounding (2^-11, an OpenEXR half copy) with margin. Two measurements of a material
#: differ by their noise, about 1 % (SPEC), so no distinct measurement comes this close.
SAME_MATERIAL_RTOL = 1e-3


def _same_values(query: NDArray, table: NDArray) -> bool:
    """Whether ``table`` equals ``query`` to `SAME_MATERIAL_RTOL` at every entry (entries below
    1e-6 of the table's largest magnitude compared absolutely at that level)."""
    floor = 1e-6 * float(np.max(np.abs(table)))
    tolerance = SAME_MATERIAL_RTOL * (np.abs(table) + floor)
    return bool(np.all(np.abs(query - table) <= tolerance))


@functools.lru_cache(maxsize=4)
def database_copies(database: Database) -> dict[str, tuple[str, ...]]:
    """For each material of ``database`` equal to others (`_same_values`), those others.

    A collection holding one measurement twice (a file and its EXR copy) would let each serve as
    the other's template in a leave-one-out experiment. Candidates are found on 256 fixed entries
    of every table (a necessary condition of equality there), then compared whole: the cost is
    one pass over the values, not one per pair.
    """
    values = database.values
    n = len(values)
    flat = values.reshape(n, -1)
    floors = 1e-6 * np.max(np.abs(flat), axis=1)
    probe = np.random.default_rng(0).choice(flat.shape[1], size=min(256, flat.shape[1]), replace=False)
    sig = flat[:, probe]
    copies: dict[str, list[str]] = {}
    for j in range(n):  # one row of the pair matrix per material: (n, 256) each
        tolerance = SAME_MATERIAL_RTOL * (np.abs(sig[j]) + floors[j])
        candidates = np.flatnonzero(np.all(np.abs(sig - sig[j]) <= tolerance, axis=1))
        for i in candidates:
            if i != j and _same_values(flat[i], flat[j]):
                copies.setdefault(database.names[j], []).append(database.names[i])
    return {name: tuple(others) for name, others in copies.items()}


def left_out_materials(method: SamplingMethod, resources: Resources, query: BRDFTable) -> tuple[str, ...]:
    """The database materials a leave-one-out method must not use for ``query``.

    "Results of method *proposed1* and *proposed2* were computed with the query material excluded
    from the database" (Filip & Vavra 2014, Section 7). A material is the query when it has its
    name or its values (`_same_values`): a copy under another name or in another format
    (``query.bin`` of ``m076_fabric111``, its EXR) would otherwise be found as the best template
    of itself. Empty for methods that learn nothing
    from a database, or without one.
    """
    if not (method.leave_one_out and resources.has_database):
        return ()
    database = resources.database
    values = np.asarray(query.values, dtype=np.float64)
    return tuple(name for k, name in enumerate(database.names)
                 if name == query.name or _same_values(values, database.values[k]))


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
    params = make_parameters(entry, parameters)
    resources = open_resources(entry, params, db, tables={query.name: query})
    exclude = left_out_materials(entry, resources, query)
    context = MethodContext(count=int(count), parameters=params, resources=resources, query=query.name,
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
    params = make_parameters(entry, parameters)
    resources = open_resources(entry, params, db)
    context = MethodContext(count=int(count), parameters=params, resources=resources,
                            exclude=(exclude,) if exclude else ())
    return StepSource(entry.steps(context))
