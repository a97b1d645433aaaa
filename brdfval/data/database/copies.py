"""Copies of one measurement in a collection, and of a query in a database.

A leave-one-out experiment computes each query's result "with the query material excluded from the
database" (Filip & Vavra 2014, Section 7). A file and its renamed or converted copy (a ``.bin``
and its OpenEXR export) are one measurement: both must be left out, or the copy serves as the
query's own template. Two tables are one measurement when they agree to `SAME_MATERIAL_RTOL`
everywhere; two measurements of one specimen differ by their noise (about 1 %, SPEC), far more.
"""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from brdfval.data.database.store import Database

__all__ = ["SAME_MATERIAL_RTOL", "same_values", "copies_in", "database_copies"]

#: Largest relative difference at which two tables are one measurement: half precision's
#: rounding (2^-11, an OpenEXR half copy) with margin.
SAME_MATERIAL_RTOL = 1e-3

_PROBES = 256
#: Results per open database, dropped with it (a database holds its values: never kept alive here).
_found: weakref.WeakKeyDictionary[Database, dict[str, tuple[str, ...]]] = weakref.WeakKeyDictionary()


def _tolerance(reference: NDArray, floor: float) -> NDArray:
    return SAME_MATERIAL_RTOL * (np.abs(reference) + floor)


def same_values(table: ArrayLike, reference: ArrayLike) -> bool:
    """Whether ``table`` equals ``reference`` to `SAME_MATERIAL_RTOL` at every entry (entries
    below 1e-6 of the reference's largest magnitude compared absolutely at that level)."""
    a = np.asarray(table, dtype=np.float64)
    b = np.asarray(reference, dtype=np.float64)
    if a.shape != b.shape:
        return False
    floor = 1e-6 * float(np.max(np.abs(b))) if b.size else 0.0
    return bool(np.all(np.abs(a - b) <= _tolerance(b, floor)))


def _probed(database: Database) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The database's tables flattened ``(n, m)``, the probed entries' indices, the tables' values
    there ``(n, probes)`` and each table's absolute floor (`same_values`)."""
    values = database.values
    flat = values.reshape(len(values), -1)
    probe = np.random.default_rng(0).choice(flat.shape[1], size=min(_PROBES, flat.shape[1]), replace=False)
    return flat, probe, flat[:, probe], 1e-6 * np.max(np.abs(flat), axis=1)


def copies_in(database: Database, table: ArrayLike) -> tuple[str, ...]:
    """Names of the materials of ``database`` whose values equal ``table``'s (`same_values`)."""
    flat, probe, sig, floors = _probed(database)
    query = np.asarray(table, dtype=np.float64).reshape(-1)
    if query.size != flat.shape[1]:
        return ()
    near = np.all(np.abs(query[probe] - sig) <= _tolerance(sig, floors[:, None]), axis=1)
    return tuple(database.names[k] for k in np.flatnonzero(near) if same_values(query, flat[k]))


def database_copies(database: Database) -> dict[str, tuple[str, ...]]:
    """For each material of ``database`` equal to others (`same_values`), those others.

    Candidates are found on 256 fixed entries of every table (equality there is necessary), then
    compared whole: one pass over the values, not one per pair of materials. Computed once per
    open database.
    """
    if database in _found:
        return _found[database]
    found = _database_copies(database)
    _found[database] = found
    return found


def _database_copies(database: Database) -> dict[str, tuple[str, ...]]:
    flat, _, sig, floors = _probed(database)
    copies: dict[str, list[str]] = {}
    for j in range(len(flat)):
        near = np.all(np.abs(sig - sig[j]) <= _tolerance(sig[j], floors[j]), axis=1)
        for i in np.flatnonzero(near):
            if i != j and same_values(flat[i], flat[j]):
                copies.setdefault(database.names[j], []).append(database.names[i])
    return {name: tuple(others) for name, others in copies.items()}
