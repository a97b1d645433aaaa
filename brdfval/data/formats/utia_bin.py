"""UTIA ``.bin`` BRDF files.

No header: 248,832 little-endian float64 values (1,990,656 bytes) in C order
``B[channel][theta_i][phi_i][theta_v][phi_v]`` (SPEC, "The UTIA anisotropic BRDF table").
"""

from __future__ import annotations

import codecs
import os
from pathlib import Path

import numpy as np

from brdfval.data.formats._atomic import write_bytes_atomic
from brdfval.data.formats._sniff import FileKind, sniff_format
from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError, BRDFValueError

__all__ = ["BIN_SIZE", "BIN_FILE", "read_bin", "write_bin"]

BIN_VALUES = int(np.prod(TABLE_SHAPE))
BIN_SIZE = BIN_VALUES * 8


def _text(head: bytes) -> bool:
    """Whether ``head`` reads as text: UTF-8 (a sequence cut at the end allowed) of printable
    characters, tabs and line ends. float64 values are not: zeros and the bytes of most numbers
    are control or invalid characters."""
    try:
        text = codecs.getincrementaldecoder("utf-8")().decode(head, final=False)
    except UnicodeDecodeError:
        return False
    return all(ch.isprintable() or ch in "\t\n\r" for ch in text)


def _replaceable(head: bytes, size: int) -> bool:
    if size > BIN_SIZE or sniff_format(head, json=False) is not None:
        return False
    # a whole-size file is a table whatever its bytes; a shorter one may be a damaged table or
    # someone's notes: the notes are kept
    return size == BIN_SIZE or not _text(head)


#: What an existing file must be for `write_bin` to replace it: a headerless table, whole or cut
#: short (a damaged one is rebuilt), never a file of a recognised other format, a larger one or a
#: shorter text file.
BIN_FILE = FileKind("a UTIA .bin table (at most 1,990,656 bytes, no other format's header, not text)",
                    _replaceable)


def read_bin(path: str | os.PathLike[str], name: str | None = None) -> BRDFTable:
    """Read a UTIA ``.bin`` table; the name defaults to the file stem."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
    if len(data) != BIN_SIZE:
        other = sniff_format(data[:16], json=data[:64].isascii())  # binary data may start with "{"
        if other not in (None, "bin"):
            raise BRDFFormatError(path, f"is a {other} file, not a UTIA .bin table")
        kind = "truncated" if len(data) < BIN_SIZE else "too long"
        raise BRDFFormatError(
            path,
            f"{kind}: a UTIA .bin table is {BIN_SIZE} bytes (248,832 float64 values), "
            f"this file has {len(data)}",
        )
    values = np.frombuffer(data, dtype="<f8").reshape(TABLE_SHAPE)
    bad = ~np.isfinite(values)
    if bad.any():
        flat = int(np.flatnonzero(bad)[0])
        raise BRDFFormatError(
            path, f"holds {int(bad.sum())} NaN or infinite values (first at flat index {flat})"
        )
    return BRDFTable(values.astype(np.float64), name=name or path.stem, metadata={"source": str(path)})


def write_bin(table: BRDFTable, path: str | os.PathLike[str]) -> Path:
    """Write ``table`` as a UTIA ``.bin`` file, atomically.

    Refuses, before writing anything, values `read_bin` would refuse (NaN, infinite) and an
    existing file that is not a ``.bin`` table (`BIN_FILE`).
    """
    values = np.ascontiguousarray(table.values, dtype="<f8")
    bad = ~np.isfinite(values)
    if bad.any():
        c, ti, pi, tv, pv = (int(x[0]) for x in np.nonzero(bad))
        raise BRDFValueError(
            f"{path}: not written: table {table.name!r} holds {int(bad.sum())} NaN or infinite values "
            f"(first {values[c, ti, pi, tv, pv]} at [c={c}][ti={ti}][pi={pi}][tv={tv}][pv={pv}])")
    return write_bytes_atomic(path, values.tobytes(), kind=BIN_FILE)
