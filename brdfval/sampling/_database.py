"""Shared helper of the database-driven methods: a database as one stacked truth matrix."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError

__all__ = ["database_truth", "database_names", "compress_columns"]


def database_names(db: Any) -> list[str]:
    """Material names of a `Database` or of a sequence of tables."""
    if hasattr(db, "names"):
        return list(db.names)
    return [t.name for t in db]


def database_truth(db: Any, transform: Callable[[BRDFTable], BRDFTable] | None = None) -> NDArray:
    """Values of every material at the 29,161 reciprocal samples, stacked as ``(29161, 3 * M)``.

    Column ``3 * j + c`` is channel ``c`` of material ``j``. ``db`` is a
    `brdfval.data.database.Database` or a sequence of `BRDFTable` (one material is read at a time,
    so the stacked matrix, 0.7 MB per material, is all that is held). ``transform`` (for example
    anisotropy alignment) is applied to each table first.
    """
    p = reciprocal_positions()
    idx = (slice(None), p[:, 0], p[:, 1], p[:, 2], p[:, 3])
    tables = [db] if isinstance(db, BRDFTable) else db
    m = len(tables)
    if m == 0:
        raise BRDFValueError("the database holds no materials")
    out = np.empty((N_RECIPROCAL_SAMPLES, 3 * m))
    for j, table in enumerate(tables):
        if transform is not None:
            table = transform(table)
        out[:, 3 * j : 3 * j + 3] = table.values[idx].T
    return out


def compress_columns(y: NDArray, tolerance: float | None) -> NDArray:
    """``Y V_r``: ``V_r`` the leading eigenvectors of ``Y^T Y`` keeping all but ``tolerance`` of the
    energy of ``Y``. Any error ``||(R - I) Y||^2`` of a linear reconstruction ``R`` is the sum over
    the orthogonal components, so only the smallest-energy terms are dropped (see `Algorithm1`).
    None: ``Y`` unchanged.
    """
    if tolerance is None or y.shape[1] <= 3:
        return np.ascontiguousarray(y, dtype=np.float64)
    evals, evecs = np.linalg.eigh(y.T @ y)
    evals, evecs = evals[::-1], evecs[:, ::-1]
    total = float(evals.sum())
    if total <= 0:
        return np.zeros((y.shape[0], 1))
    tail = total - np.cumsum(evals)
    r = int(np.argmax(tail <= tolerance * total)) + 1
    return np.ascontiguousarray(y @ evecs[:, :r])
