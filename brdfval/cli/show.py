"""``brdfval show``: a BRDF's 288x288 mosaic and chosen 48x48 subspaces as a tone-mapped PNG.

The mosaic layout is that of the UTIA OpenEXR files (SPEC.md): row ``48*theta_i + phi_i``, column
``48*theta_v + phi_v``; block ``(theta_i, theta_v)`` is one azimuthal subspace (Filip & Vavra 2014,
Section 3, Fig. 2b).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from brdfval.cli import add_command
from brdfval.cli._arguments import nonnegative_int, positive_float, positive_int
from brdfval.data.database import load_database, material_names
from brdfval.data.formats import read_brdf
from brdfval.data.formats._atomic import write_bytes_atomic
from brdfval.data.formats._sniff import image_kind
from brdfval.data.table import BRDFTable
from brdfval.databases import measured_material
from brdfval.errors import BRDFFormatError, BRDFValueError
from brdfval.imaging import check_image_target, encode_srgb, log_tonemap, write_image

__all__ = ["register", "load_table", "tonemap", "render_overview", "parse_subspace", "write_mosaic_sheet"]


def load_table(source: str, seed: int = 0, db: str | None = None) -> BRDFTable:
    """A table from a BRDF file, or from a database material name (``m076_fabric111``).

    A name is read from the database folder ``db`` when given (built-in or imported), otherwise
    the built-in material is measured and resampled now (`brdfval.databases.measured_material`,
    the table its database holds).
    """
    path = Path(source)
    if path.exists():
        return read_brdf(path)
    if db:
        return load_database(db, names=[source])[source]
    if source in material_names():
        return measured_material(source, seed=seed)
    raise BRDFFormatError(path, "does not exist and is not a database material name (see `brdfval db list`)")


def tonemap(rgb: NDArray, exposure: float | None = None, decades: float = 3.0) -> NDArray:
    """Display values in [0, 1] of linear RGB ``(..., 3)``: sRGB with ``exposure``, or log (``None``).

    The log mapping (`brdfval.imaging.log_tonemap`) spans ``decades`` below the peak, all channels
    together so that hues are kept.
    """
    if exposure is not None:
        return encode_srgb(rgb, exposure=exposure).astype(np.float64) / 255.0
    return log_tonemap(rgb, decades=decades)


def _upscale(image: NDArray, factor: int) -> NDArray:
    return np.repeat(np.repeat(image, factor, axis=0), factor, axis=1)


def parse_subspace(text: str) -> tuple[int, int]:
    """``"TI,TV"`` elevation indices (0..5) or degrees (0, 15, ..., 75) -> index pair."""
    try:
        parts = [float(x) for x in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"subspace {text!r} is not TI,TV (for example 4,4 or 60,60)")
    if not all(math.isfinite(x) for x in parts):  # int(nan) ended in argparse's 'invalid value'
        raise argparse.ArgumentTypeError(f"subspace {text!r}: elevations must be finite numbers")
    out = []
    for x in parts:
        if x > 5:
            if x % 15 or x > 75:
                raise argparse.ArgumentTypeError(
                    f"elevation {x:g} is neither an index 0..5 nor one of 0, 15, ..., 75 degrees")
            x = x / 15
        if x != int(x) or not 0 <= x <= 5:
            raise argparse.ArgumentTypeError(f"elevation index {x:g} is not in 0..5")
        out.append(int(x))
    return out[0], out[1]


def render_overview(
    table: BRDFTable, subspaces: list[tuple[int, int]] = (), exposure: float | None = None,
    mosaic_scale: int = 2, subspace_scale: int = 4,
) -> NDArray:
    """An RGB float image: the mosaic (scaled) with the chosen subspaces in a column to its right.

    Tone mapping uses one scale for the whole picture (the table's peak in log mode).
    """
    mapped = tonemap(table.mosaic, exposure)
    big = _upscale(mapped, mosaic_scale)
    if not subspaces:
        return big
    gap = 8
    tiles = []
    for ti, tv in subspaces:
        tile = _upscale(mapped[48 * ti:48 * ti + 48, 48 * tv:48 * tv + 48], subspace_scale)
        tiles.append(tile)
        tiles.append(np.ones((gap, tile.shape[1], 3)))
    column = np.concatenate(tiles[:-1], axis=0)
    height = max(big.shape[0], column.shape[0])
    pad = lambda a: np.concatenate([a, np.ones((height - a.shape[0], a.shape[1], 3))], axis=0)  # noqa: E731
    return np.concatenate([pad(big), np.ones((height, gap, 3)), pad(column)], axis=1)


def _show(args: argparse.Namespace) -> int:
    check_image_target(args.out)  # before a material name is measured and resampled
    table = load_table(args.file, seed=args.seed, db=args.db)
    if args.exposure is not None and args.exposure <= 0:
        raise BRDFValueError(f"--exposure must be > 0, got {args.exposure}")
    image = render_overview(table, list(args.subspace or []), exposure=args.exposure,
                            mosaic_scale=args.scale)
    out = write_image(image, args.out)
    mode = f"exposure {args.exposure:g}" if args.exposure is not None else "log, 3 decades"
    shown = ", ".join(f"{15 * a}/{15 * b} deg" for a, b in args.subspace or []) or "none"
    print(f"wrote {out} ({image.shape[1]}x{image.shape[0]}): {table.name}, {mode}; subspaces: {shown}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers, "show", "picture of a BRDF's 288x288 mosaic and chosen 48x48 subspaces",
        "brdfval show m076_fabric111 --out fabric111.png --subspace 60,60 75,75",
    )
    p.add_argument("file", help="BRDF file (.bin, .exr, .binary, .bsdf) or database material name")
    p.add_argument("--out", required=True, help="image to write (.png, .jpg or .jpeg)")
    p.add_argument("--subspace", action="extend", nargs="+", type=parse_subspace, metavar="TI,TV",
                   help="also show these subspaces enlarged (elevation indices 0..5 or degrees)")
    tone = p.add_mutually_exclusive_group()
    tone.add_argument("--exposure", type=positive_float, default=None, help="linear sRGB with this exposure")
    tone.add_argument("--log", action="store_true", help="log tone mapping over 3 decades (the default)")
    p.add_argument("--scale", type=positive_int, default=2, help="enlargement of the mosaic")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="database seed, for a material name")
    p.add_argument("--db", default=None, help="database folder to read a material name from")
    p.set_defaults(func=_show)


def write_mosaic_sheet(tables: list[BRDFTable], out: str | Path, columns: int = 4,
                       exposure: float | None = None) -> Path:
    """A labelled PNG (or JPEG, by extension) of the 288x288 mosaics of several tables (matplotlib).

    Each mosaic is tone-mapped on its own (log, 3 decades below its peak, unless ``exposure``);
    the label gives the name, class, anisotropy, highlights and peak value.
    """
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fmt = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg"}.get(Path(out).suffix.lower())
    if fmt is None:
        raise BRDFValueError(f"{out}: a mosaic sheet is a .png, .jpg or .jpeg image")
    if not tables:
        raise BRDFValueError("no materials to draw")
    columns = max(1, min(columns, len(tables)))
    rows = -(-len(tables) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 3.7 * rows + 0.3), squeeze=False,
                             layout="constrained")
    for ax in axes.ravel():
        ax.axis("off")
    for ax, table in zip(axes.ravel(), tables, strict=False):
        ax.imshow(tonemap(table.mosaic, exposure), interpolation="nearest")
        m = table.metadata
        label = table.name
        if m.get("category"):
            aniso = m.get("anisotropy", "?")
            hl = m.get("highlights", 0)
            extra = f"{aniso} aniso., {hl} HL" if aniso != "none" else "isotropic"
            if m.get("two_colors"):
                extra += ", 2 colours"
            label += f"\n{extra}; peak {table.values.max():.3g}"
        ax.set_title(label, fontsize=8)
    fig.suptitle("288x288 mosaics (rows: theta_i, phi_i; columns: theta_v, phi_v), log tone mapped",
                 fontsize=9)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, dpi=110)
    plt.close(fig)
    return write_bytes_atomic(out, buffer.getvalue(), kind=image_kind(Path(out).suffix))
