"""Images for people: sRGB encoding of linear values and atomic PNG writing.

Linear values are encoded with colour-science's sRGB transfer function (IEC 61966-2-1) after
an exposure scale; `log_tonemap` compresses the large dynamic range of BRDF mosaics.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.formats._atomic import check_target, write_bytes_atomic
from brdfval.data.formats._sniff import JPEG_FILE, PNG_FILE
from brdfval.errors import BRDFValueError

__all__ = ["encode_srgb", "log_tonemap", "write_png", "write_image", "check_image_target", "read_png",
           "IMAGE_WRITERS"]

#: Extensions `write_image` writes, and Pillow's name of each format.
IMAGE_WRITERS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG"}


def encode_srgb(linear: ArrayLike, exposure: float = 1.0) -> NDArray[np.uint8]:
    """8-bit sRGB of linear RGB values ``(..., 3)`` scaled by ``exposure`` and clipped to [0, 1]."""
    import colour

    x = np.clip(np.asarray(linear, dtype=np.float64) * exposure, 0.0, 1.0)
    encoded = colour.cctf_encoding(x, function="sRGB")
    return np.round(np.asarray(encoded) * 255.0).astype(np.uint8)


def log_tonemap(values: ArrayLike, decades: float = 3.0) -> NDArray:
    """Map positive values to [0, 1] on a log scale spanning ``decades`` below the maximum."""
    v = np.maximum(np.asarray(values, dtype=np.float64), 0.0)
    peak = float(v.max()) or 1.0
    floor = peak * 10.0 ** (-decades)
    return np.clip(np.log10(np.maximum(v, floor) / floor) / decades, 0.0, 1.0)


def check_image_target(path: str | os.PathLike[str]) -> Path:
    """Check that `write_image` may write ``path``, before the work that makes the picture.

    Refused, naming the path: an extension not in `IMAGE_WRITERS` (`BRDFValueError`), and what
    `brdfval.data.formats._atomic.check_target` refuses (a folder, an existing file of another kind).
    """
    path = Path(path)
    fmt = IMAGE_WRITERS.get(path.suffix.lower())
    if fmt is None:
        raise BRDFValueError(f"{path}: cannot write an image with extension {path.suffix!r}; "
                             f"writable: {', '.join(IMAGE_WRITERS)}")
    return check_target(path, PNG_FILE if fmt == "PNG" else JPEG_FILE)


def write_image(image: ArrayLike, path: str | os.PathLike[str]) -> Path:
    """Write an ``(h, w)`` or ``(h, w, 3|4)`` image as PNG or JPEG (by extension), atomically.

    ``uint8`` arrays are written as they are; float arrays are taken as display values in [0, 1].
    The file's bytes are of the format its name says: another extension is refused, and so is an
    existing file of another kind (`brdfval.data.formats._atomic.check_target`).
    """
    from PIL import Image

    path = Path(path)
    fmt = IMAGE_WRITERS.get(path.suffix.lower())
    if fmt is None:
        raise BRDFValueError(f"{path}: cannot write an image with extension {path.suffix!r}; "
                             f"writable: {', '.join(IMAGE_WRITERS)}")
    a = np.asarray(image)
    if a.dtype != np.uint8:
        a = np.round(np.clip(a, 0.0, 1.0) * 255.0).astype(np.uint8)
    picture = Image.fromarray(a)
    if fmt == "JPEG" and picture.mode not in ("RGB", "L"):
        picture = picture.convert("RGB")
    buffer = io.BytesIO()
    picture.save(buffer, format=fmt, **({"quality": 95} if fmt == "JPEG" else {}))
    return write_bytes_atomic(path, buffer.getvalue(), kind=PNG_FILE if fmt == "PNG" else JPEG_FILE)


def write_png(image: ArrayLike, path: str | os.PathLike[str]) -> Path:
    """Write an ``(h, w)`` or ``(h, w, 3|4)`` image as PNG, atomically (the name must end in ``.png``).

    ``uint8`` arrays are written as they are; float arrays are taken as display values in [0, 1].
    """
    if Path(path).suffix.lower() != ".png":
        raise BRDFValueError(f"{path}: a PNG file is named *.png (write_image writes other formats)")
    return write_image(image, path)


def read_png(path: str | os.PathLike[str]) -> NDArray[np.uint8]:
    """Read a PNG as a uint8 array."""
    from PIL import Image

    with Image.open(path) as img:
        return np.asarray(img.convert("RGB"))
