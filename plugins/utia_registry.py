"""In-memory tables for the ``utia`` BSDF, and scene-dictionary helpers.

A reconstruction (Filip & Vavra 2014, Section 4) is rendered without writing a file: either its
values travel in the scene dictionary as a 288 x 288 RGB ``mi.Bitmap`` (`utia_dict`, the
default), or the table is registered under a string key that the dictionary or an XML scene
names (``<string name="table_key" value="..."/>``). Tables and values may be numpy arrays.
"""

from __future__ import annotations

import itertools
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from brdfval.data.grid import TABLE_SHAPE
from brdfval.errors import BRDFValueError

if TYPE_CHECKING:  # brdfval.data.table imports colour-science (seconds): kept out of the plugin import
    from brdfval.data.table import BRDFTable

__all__ = ["register_table", "unregister_table", "get_table", "utia_dict", "table_bitmap"]

_tables: dict[str, BRDFTable] = {}
_lock = threading.Lock()
_counter = itertools.count()


def _real(values: Any, what: str) -> np.ndarray:
    """``values`` as a numpy array of real numbers; complex, text or object data are refused
    (numpy would otherwise drop an imaginary part with only a warning)."""
    array = np.asarray(values)
    if array.dtype.kind not in "biuf":
        raise BRDFValueError(f"utia BSDF: {what} must hold real numbers, got {array.dtype.name} data "
                             f"of shape {array.shape}")
    return array


def _as_table(table: BRDFTable | np.ndarray) -> BRDFTable:
    from brdfval.data.table import BRDFTable

    return table if isinstance(table, BRDFTable) else BRDFTable(_real(table, "the table values"))


def register_table(table: BRDFTable | np.ndarray, key: str | None = None) -> str:
    """Keep ``table`` in memory under ``key`` (a fresh key when None) and return the key."""
    table = _as_table(table)
    with _lock:
        if key is None:
            key = f"{table.name}#{next(_counter)}"
        _tables[key] = table
    return key


def unregister_table(key: str) -> None:
    """Forget a registered table (scenes already loaded keep their copy)."""
    with _lock:
        _tables.pop(key, None)


def get_table(key: str) -> BRDFTable:
    """The table registered under ``key``; raises `BRDFValueError` naming the known keys."""
    with _lock:
        if key not in _tables:
            raise BRDFValueError(
                f"utia BSDF: no table registered under {key!r}; registered: {sorted(_tables) or 'none'}"
            )
        return _tables[key]


def utia_dict(table: BRDFTable | np.ndarray, *, by_key: bool = False, **options: Any) -> dict[str, Any]:
    """A ``mi.load_dict`` entry for a ``utia`` BSDF showing an in-memory table.

    Parameters
    ----------
    table
        A `BRDFTable` or its ``(3, 6, 48, 6, 48)`` values.
    by_key
        Register the table (`register_table`) and pass its key instead of a tensor. The
        registry keeps the table until ``unregister_table(entry["table_key"])`` (a loaded scene
        has its own copy): call it when the entry will not be loaded again, or a loop making one
        entry per table keeps every table in memory.
    **options
        Further plugin parameters: ``rotation``, ``scale``, ``grazing``, ``max_albedo``,
        ``two_sided``, ``transpose``, ``sampling``, ``defensive``.

    The ``utia`` plugin is registered for the active variant (`brdfval_mitsuba.register`), so the
    entry loads after a variant switch, too.

    Examples
    --------
    >>> scene = mi.load_dict({"type": "scene", "shape": {"type": "sphere",
    ...                       "bsdf": utia_dict(table, rotation=30.0)}})  # doctest: +SKIP
    """
    import mitsuba as mi

    if mi.variant() is None:
        raise BRDFValueError(
            "utia_dict: choose a Mitsuba variant first (brdfval.mitsuba_env.import_mitsuba())"
        )
    # registered for the variant active now: after a variant switch a plain {"type": "utia"} fails
    # with Mitsuba's 'Plugin "utia" not found!' until register() is called; this entry does not
    from . import register

    register()
    table = _as_table(table)
    entry: dict[str, Any] = {"type": "utia", "name": table.name}
    if by_key:
        entry["table_key"] = register_table(table)
    else:
        entry["values"] = table_bitmap(table.values)
    entry.update(options)
    return entry


def table_bitmap(values: np.ndarray) -> Any:
    """``(3, 6, 48, 6, 48)`` values as the 288 x 288 RGB ``mi.Bitmap`` the plugin's ``values`` takes.

    Row ``48 theta_i + phi_i``, column ``48 theta_v + phi_v`` (the UTIA image layout). Mitsuba's
    dictionary loader stores a bitmap (an object) as it is, where a tensor first goes through
    failed colour conversions that nanobind reports on stderr.
    """
    import mitsuba as mi

    array = _real(values, "the table values")
    if array.shape != TABLE_SHAPE and array.shape != (int(np.prod(TABLE_SHAPE)),):
        # a reshape alone would accept any array of 248,832 values in another order, e.g. (6, 3, ...)
        raise BRDFValueError(f"utia BSDF: table values must be {TABLE_SHAPE} or flat "
                             f"({int(np.prod(TABLE_SHAPE))},), got shape {array.shape}")
    image = array.astype(np.float32).reshape(3, 288, 288).transpose(1, 2, 0)
    return mi.Bitmap(np.ascontiguousarray(image))
