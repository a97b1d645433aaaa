"""RGL-EPFL ``.bsdf`` tensor files, tabulated onto the UTIA grid through Mitsuba's ``measured`` BSDF.

The RGL-EPFL material database stores each measurement in the tensor format of Dupuy & Jakob
(2018), which Mitsuba 3's built-in ``measured`` plugin reads and evaluates. This module checks the
file (magic bytes ``tensor_file\\0``, a readable field table whose fields lie inside the file),
loads it into ``measured`` and evaluates it at every node of the UTIA 6x48x6x48 grid
(Filip & Vavra 2014, Section 3), giving a `BRDFTable` comparable with the UTIA measurements.

Conventions (SPEC, "The UTIA anisotropic BRDF table"):

* a direction ``(theta, phi)`` is ``(sin theta cos phi, sin theta sin phi, cos theta)`` in the
  local shading frame, so ``phi = atan2(y, x)`` counter-clockwise from the tangent;
* Mitsuba's ``si.wi`` is the illumination direction ``i`` and ``wo`` the view ``v`` (as in the
  project's ``utia`` BSDF), so a table read here renders through ``utia`` as the file does
  through ``measured``;
* ``eval`` returns ``f * cos(theta_v)``; the cosine is divided out (at most 75 degrees on the
  grid, so never by less than 0.26). ``theta = 0`` is the normal ``(0, 0, 1)`` for every azimuth,
  with positive zeros, so its 48 copies are equal. (Mitsuba's ``measured`` takes the incident
  azimuth as ``atan2(y, x)`` even at the pole, where ``dr.sphdir(0, phi)`` yields signed zeros
  and hence azimuth 0 or 180 degrees; for isotropic tensors, whose lobe is looked up relative to
  that azimuth, the two differ by up to a few percent. Azimuth 0 is the one chosen here, matching
  SPEC's index 0 at ``theta = 0``.)

In vectorised variants (``llvm_*``, ``cuda_*``) one ``eval`` call covers all 82,944 node pairs;
in ``scalar_rgb`` the 241 x 241 pairs of unique directions are evaluated one by one (a few
seconds) and copied to the duplicate ``theta = 0`` nodes.
"""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

import numpy as np

from brdfval.data.formats._sniff import sniff_format
from brdfval.data.table import BRDFTable
from brdfval.data.tabulate import grid_directions, tabulate_bsdf
from brdfval.errors import BRDFFormatError, BRDFValueError
from brdfval.mitsuba_env import rgb_variant

__all__ = [
    "TENSOR_MAGIC",
    "grid_directions",
    "read_rgl",
    "read_tensor_fields",
    "tabulate_bsdf",
]

TENSOR_MAGIC = b"tensor_file\x00"
#: Byte sizes of the tensor file's data types, by type code (0 is invalid).
_DTYPE_SIZES = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 8, 8: 8, 9: 2, 10: 4, 11: 8}
#: Fields the ``measured`` plugin needs in an RGB variant.
_REQUIRED_FIELDS = ("theta_i", "phi_i", "ndf", "sigma", "vndf", "luminance")


def _shown(name: str) -> str:
    """A field name for a message: quoted, at most 40 characters (a damaged table's are garbage)."""
    return repr(name if len(name) <= 40 else name[:40] + "...")


def read_tensor_fields(path: str | os.PathLike[str]) -> dict[str, tuple[int, tuple[int, ...], int]]:
    """Check a tensor file's structure; return ``{name: (type code, shape, offset)}``.

    Raises `BRDFFormatError` naming the file when the magic bytes are wrong (saying what the file
    is, where recognisable), when the field table is cut short, or when a field's data runs past
    the end of the file (a truncated download).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
    if not data.startswith(TENSOR_MAGIC):
        other = sniff_format(data[:16])
        what = f"a {other} file" if other else "not a tensor file (no 'tensor_file' magic bytes)"
        raise BRDFFormatError(path, f"is {what}; an RGL-EPFL .bsdf file is a Mitsuba tensor file")
    size = len(data)
    pos = len(TENSOR_MAGIC) + 2  # magic, then version major and minor (uint8 each)

    def take(fmt: str) -> tuple:
        nonlocal pos
        n = struct.calcsize(fmt)
        if pos + n > size:
            raise BRDFFormatError(path, f"is truncated: its field table ends early ({size} bytes)")
        values = struct.unpack_from(fmt, data, pos)
        pos += n
        return values

    (count,) = take("<I")
    fields: dict[str, tuple[int, tuple[int, ...], int]] = {}
    for _ in range(count):
        (name_len,) = take("<H")
        name = bytes(take(f"<{name_len}s")[0]).decode("utf-8", errors="replace")
        ndim, dtype, offset = take("<HBQ")
        shape = take(f"<{ndim}Q") if ndim else ()
        if dtype not in _DTYPE_SIZES:
            raise BRDFFormatError(path, f"field {_shown(name)} has unknown data type code {dtype}")
        fields[name] = (dtype, tuple(int(s) for s in shape), int(offset))
    for name, (dtype, shape, offset) in fields.items():
        end = offset + math.prod(shape) * _DTYPE_SIZES[dtype]  # Python ints: no overflow
        if end > size:
            raise BRDFFormatError(
                path,
                f"is truncated: field {_shown(name)} needs bytes up to {end}, the file has {size}",
            )
    missing = [f for f in _REQUIRED_FIELDS if f not in fields]
    if not ("rgb" in fields or "spectra" in fields):
        missing.append("rgb")
    if missing:
        raise BRDFFormatError(
            path, f"is a tensor file but not a measured BSDF: fields {missing} are missing"
        )
    return fields


def read_rgl(path: str | os.PathLike[str], name: str | None = None, progress: bool = True) -> BRDFTable:
    """Read an RGL-EPFL ``.bsdf`` tensor file as a table on the UTIA grid, through Mitsuba.

    Parameters
    ----------
    path
        The ``.bsdf`` file.
    name
        Table name; defaults to the file stem.
    progress
        Progress bar in the (slow) scalar variant.

    Raises
    ------
    BRDFFormatError
        Naming the file: not a tensor file, truncated, missing fields, or refused by Mitsuba.
    """
    path = Path(path)
    fields = read_tensor_fields(path)
    with rgb_variant() as mi:  # the caller's variant is restored after (a spectral one, say)
        try:
            bsdf = mi.load_dict({"type": "measured", "filename": str(path.resolve())})
        except Exception as exc:  # Mitsuba raises RuntimeError with its parser's message
            # its first line says what is wrong; the rest dumps the whole field table
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise BRDFFormatError(path, f"Mitsuba's measured BSDF cannot load it ({first})") from exc
        description = ""
        if "description" in fields:
            dtype, shape, offset = fields["description"]
            with path.open("rb") as fh:
                fh.seek(offset)
                description = fh.read(int(np.prod(shape))).split(b"\0")[0].decode("utf-8", "replace")
        try:
            return tabulate_bsdf(
                bsdf, name=name or path.stem, progress=progress,
                source=str(path), format="RGL-EPFL tensor", description=description,
            )
        except BRDFValueError as exc:  # non-finite values from damaged tables
            raise BRDFFormatError(path, f"evaluates to unusable values ({exc})") from exc
