"""UTIA OpenEXR BRDF files: one 288x288 RGB image.

Row ``48*theta_i_index + phi_i_index`` (illumination), column ``48*theta_v_index +
phi_v_index`` (view), row 0 the first scanline (SPEC). The table name and metadata travel in
string header attributes (``brdfval_name``, ``brdfval_metadata`` as JSON) that other readers
ignore.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Literal

import numpy as np

from brdfval.data.formats._atomic import atomic_path
from brdfval.data.formats._sniff import sniff_format
from brdfval.data.grid import N_DIRECTIONS
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError

__all__ = ["read_exr", "write_exr", "read_exr_image", "write_exr_image"]


def read_exr_image(path: str | os.PathLike[str]) -> tuple[np.ndarray, dict]:
    """Read an RGB OpenEXR image as float32 ``(h, w, 3)`` and its header.

    Raises `BRDFFormatError` naming the file when it is not an OpenEXR file or lacks R, G, B.
    """
    import OpenEXR

    path = Path(path)
    try:
        head = path.open("rb").read(16)
    except OSError as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
    if not head.startswith(b"v/1\x01"):
        other = sniff_format(head)
        what = f"a {other} file" if other else "not an OpenEXR file (no EXR magic number)"
        raise BRDFFormatError(path, f"is {what}, expected OpenEXR")
    try:
        with OpenEXR.File(str(path), separate_channels=True) as exr:
            header = dict(exr.header())
            channels = {name: np.asarray(ch.pixels) for name, ch in exr.channels().items()}
    except Exception as exc:  # the binding raises bare RuntimeError on damaged files
        raise BRDFFormatError(path, f"is a damaged or truncated OpenEXR file ({exc})") from exc
    missing = [c for c in "RGB" if c not in channels]
    if missing:
        raise BRDFFormatError(
            path,
            f"has channels {sorted(channels)}; an RGB image needs R, G and B "
            f"(missing {', '.join(missing)})",
        )
    rgb = np.stack([channels[c] for c in "RGB"], axis=-1).astype(np.float32)
    return rgb, header


def write_exr_image(
    image: np.ndarray,
    path: str | os.PathLike[str],
    pixel_type: Literal["float", "half"] = "float",
    attributes: dict[str, str] | None = None,
) -> Path:
    """Write an ``(h, w, 3)`` image as an RGB OpenEXR file (ZIP compression), atomically."""
    import OpenEXR

    dtype = np.float16 if pixel_type == "half" else np.float32
    pixels = np.ascontiguousarray(np.asarray(image), dtype=dtype)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    header.update(attributes or {})
    with atomic_path(path) as tmp, OpenEXR.File(header, {"RGB": pixels}) as exr:
        exr.write(str(tmp))
    return Path(path)


def read_exr(path: str | os.PathLike[str], name: str | None = None) -> BRDFTable:
    """Read a UTIA OpenEXR table (288x288 RGB, float or half)."""
    path = Path(path)
    rgb, header = read_exr_image(path)
    if rgb.shape[:2] != (N_DIRECTIONS, N_DIRECTIONS):
        raise BRDFFormatError(
            path, f"is {rgb.shape[1]}x{rgb.shape[0]} pixels; a UTIA BRDF image is 288x288"
        )
    bad = ~np.isfinite(rgb)
    if bad.any():
        row, col, _ = (int(x[0]) for x in np.nonzero(bad))
        raise BRDFFormatError(
            path, f"holds {int(bad.sum())} NaN or infinite values (first at row {row}, column {col})"
        )
    metadata: dict = {}
    raw = header.get("brdfval_metadata")
    if isinstance(raw, str):
        try:
            metadata = json.loads(raw)
        except json.JSONDecodeError:
            metadata = {}
    metadata["source"] = str(path)
    stored_name = header.get("brdfval_name")
    table_name = name or (stored_name if isinstance(stored_name, str) else path.stem)
    return BRDFTable.from_mosaic(rgb.astype(np.float64), name=table_name, **metadata)


def write_exr(
    table: BRDFTable,
    path: str | os.PathLike[str],
    pixel_type: Literal["float", "half"] = "float",
) -> Path:
    """Write ``table`` as a UTIA OpenEXR mosaic (float32 by default, ``"half"`` on request)."""
    meta = {k: v for k, v in table.metadata.items() if k != "source"}
    attributes = {
        "brdfval_name": table.name,
        "brdfval_metadata": json.dumps(meta, default=str),
    }
    return write_exr_image(table.mosaic, path, pixel_type=pixel_type, attributes=attributes)
