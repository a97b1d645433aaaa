"""BRDF file formats: reading and writing dispatched on the file extension.

==========  =======================================  ============
extension   format                                   operations
==========  =======================================  ============
``.bin``    UTIA binary table (float64)               read, write
``.exr``    UTIA OpenEXR mosaic (288x288 RGB)         read, write
``.binary`` MERL isotropic BRDF                       read
``.bsdf``   RGL-EPFL tensor file (via Mitsuba)        read
==========  =======================================  ============
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from brdfval.data.formats._atomic import check_target
from brdfval.data.formats._sniff import EXR_FILE
from brdfval.data.formats.merl import read_merl
from brdfval.data.formats.pattern import SamplingPattern, read_pattern, write_pattern
from brdfval.data.formats.rgl import read_rgl
from brdfval.data.formats.utia_bin import BIN_FILE, read_bin, write_bin
from brdfval.data.formats.utia_exr import read_exr, write_exr
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError

__all__ = [
    "read_brdf",
    "write_brdf",
    "check_brdf_target",
    "READ_EXTENSIONS",
    "WRITE_EXTENSIONS",
    "SamplingPattern",
    "read_pattern",
    "write_pattern",
]

WRITE_EXTENSIONS = (".bin", ".exr")
READ_EXTENSIONS = (".bin", ".exr", ".binary", ".bsdf")


def read_brdf(path: str | os.PathLike[str], clamp_negatives: bool = False, **kwargs: Any) -> BRDFTable:
    """Read a BRDF table from any supported file, chosen by extension.

    Parameters
    ----------
    path
        File to read.
    clamp_negatives
        Set negative values to 0; the number clamped is recorded in
        ``table.metadata["clamped_negatives"]`` (never silent).
    **kwargs
        Passed to the format's reader (for example ``name``).
    """
    path = Path(path)
    if not path.exists():
        raise BRDFFormatError(path, "does not exist")
    if path.is_dir():
        raise BRDFFormatError(path, "is a folder, not a BRDF file")
    suffix = path.suffix.lower()
    if suffix == ".bin":
        table = read_bin(path, **kwargs)
    elif suffix == ".exr":
        table = read_exr(path, **kwargs)
    elif suffix == ".binary":
        table = read_merl(path, **kwargs)
    elif suffix == ".bsdf":
        table = read_rgl(path, **kwargs)
    else:
        raise BRDFFormatError(
            path, f"has unknown extension {suffix!r}; readable: {', '.join(READ_EXTENSIONS)}"
        )
    if clamp_negatives:
        table, _ = table.clamped()
    return table


def check_brdf_target(path: str | os.PathLike[str]) -> Path:
    """Check that `write_brdf` may write ``path``, before the work that computes the table.

    Refused, naming the path: an extension other than ``.bin`` or ``.exr``
    (`brdfval.errors.BRDFFormatError`), and what `brdfval.data.formats._atomic.check_target`
    refuses (`brdfval.errors.BRDFPathError`: a folder, a path under a file, an existing file that is
    not a table of that extension).
    """
    path = Path(path)
    kind = {".bin": BIN_FILE, ".exr": EXR_FILE}.get(path.suffix.lower())
    if kind is None:
        raise BRDFFormatError(path, f"cannot be written: extension {path.suffix.lower()!r}; "
                                    f"writable: {', '.join(WRITE_EXTENSIONS)}")
    return check_target(path, kind)


def write_brdf(table: BRDFTable, path: str | os.PathLike[str], **kwargs: Any) -> Path:
    """Write a table to ``.bin`` or ``.exr`` (by extension), atomically.

    ``pixel_type="half"`` writes a half-float EXR. The target is checked first (`check_brdf_target`).
    """
    path = check_brdf_target(path)
    if path.suffix.lower() == ".bin":
        if kwargs:
            raise BRDFFormatError(path, f"options {sorted(kwargs)} do not apply to .bin files")
        return write_bin(table, path)
    return write_exr(table, path, **kwargs)
