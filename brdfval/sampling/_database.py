"""Shared helper of the database-driven methods: a database as one stacked truth matrix."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError

__all__ = ["database_truth", "database_names"]


def database_names(db: Any) -> list[str]:
    """Material names of a `Database` or of a sequence of tables."""
    if hasattr(db, "names"):
        return list(db.names)
    return [t.name for t in db]


def database_truth(db: Any) -> NDArray:
    """Values of every material at the 29,161 reciprocal samples, stacked as ``(29161, 3 * M)``.

    Column ``3 * j + c`` is channel ``c`` of material ``j``. ``db`` is a
    `brdfval.data.database.Database` (its ``values`` of shape ``(M, 3, 6, 48, 6, 48)``, possibly
    memory-mapped; read one material at a time) or a sequence of `BRDFTable`.
    """
    p = reciprocal_positions()
    idx = (slice(None), p[:, 0], p[:, 1], p[:, 2], p[:, 3])
    if isinstance(db, BRDFTable):
        db = [db]
    if hasattr(db, "values") and not isinstance(db, Sequence):
        values = db.values
        m = len(values)
        get = lambda j: np.asarray(values[j])  # noqa: E731
    else:
        tables = list(db)
        m = len(tables)
        get = lambda j: tables[j].values  # noqa: E731
    if m == 0:
        raise BRDFValueError("the database holds no materials")
    out = np.empty((N_RECIPROCAL_SAMPLES, 3 * m))
    for j in range(m):
        out[:, 3 * j : 3 * j + 3] = get(j)[idx].T
    return out
