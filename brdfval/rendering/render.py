"""Rendering one BRDF in a comparison scene, and writing the image as linear EXR or sRGB PNG.

A BRDF is given as a `BRDFTable` in memory, a file any brdfval reader reads, a built-in database
material name (its table as the database holds it: measured by the virtual gonioreflectometer and
resampled, the table the sampling methods are scored against; the noise-free model table only when
asked), or (for tests and for comparison with Mitsuba's own models) a Mitsuba BSDF or plugin
dictionary. Tables are shown through the ``utia`` plugin (``brdfval_mitsuba``), which evaluates
the database reader's quadrilinear lookup (SPEC; Filip & Vavra 2014, Section 3).

Every rendering takes an explicit ``seed``: rendered with the same seed, spp and scene, two BRDFs
start every path from the same camera samples, so the differences between columns of a comparison
show the BRDFs rather than the sampler.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.database import synthesize_material
from brdfval.data.formats import read_brdf
from brdfval.data.formats.utia_exr import write_exr_image
from brdfval.data.table import BRDFTable
from brdfval.databases import measured_material
from brdfval.errors import BRDFValueError
from brdfval.imaging import encode_srgb, write_png
from brdfval.rendering.scenes import active_mitsuba, load_scene

__all__ = [
    "BRDFSource",
    "IMAGE_EXTENSIONS",
    "resolve_brdf",
    "make_bsdf",
    "render_brdf",
    "auto_exposure",
    "write_image",
]

#: What `render_brdf` accepts as a BRDF.
BRDFSource = BRDFTable | str | os.PathLike | Mapping | Any

#: Image files `write_image` writes: linear OpenEXR, or sRGB-encoded 8-bit PNG.
IMAGE_EXTENSIONS = (".exr", ".png")


def resolve_brdf(source: BRDFSource, model: bool = False) -> Any:
    """A `BRDFTable` for a file path or a database material name; other sources unchanged.

    A built-in material name gives the table the built-in database holds
    (`brdfval.databases.measured_material`); ``model=True`` its noise-free model table
    (`brdfval.data.database.synthesize_material`).

    Raises
    ------
    BRDFValueError
        When a string is neither an existing file nor a material of the built-in database.
    """
    if not isinstance(source, (str, os.PathLike)):
        return source
    path = Path(source)
    if path.exists():
        return read_brdf(path)
    name = os.fspath(source)
    if "/" not in name and "." not in name:
        try:
            return synthesize_material(name) if model else measured_material(name)
        except (KeyError, ValueError, BRDFValueError) as exc:
            raise BRDFValueError(
                f"BRDF {name!r} is neither an existing file nor a built-in database material ({exc})"
            ) from exc
    raise BRDFValueError(f"BRDF {name!r} is neither an existing file nor a built-in database material")


def make_bsdf(source: BRDFSource, **utia_options: Any) -> Any:
    """The ``mitsuba.BSDF`` showing ``source`` (table, file, database name, dict or BSDF).

    ``utia_options`` (``rotation``, ``scale``, ``two_sided``, ...) go to the ``utia`` plugin for
    tables; they are refused for other sources.
    """
    mi = active_mitsuba()
    source = resolve_brdf(source)
    if isinstance(source, BRDFTable):
        import brdfval_mitsuba

        return mi.load_dict(brdfval_mitsuba.utia_dict(source, **utia_options))
    if utia_options:
        raise BRDFValueError(f"options {sorted(utia_options)} apply to BRDF tables only")
    if isinstance(source, Mapping):
        return mi.load_dict(dict(source))
    if isinstance(source, mi.BSDF):
        return source
    raise BRDFValueError(
        f"cannot render a {type(source).__name__}: give a BRDFTable, a BRDF file, a database material "
        "name, a Mitsuba BSDF or a plugin dict"
    )


def render_brdf(
    table_or_path: BRDFSource,
    scene: str | os.PathLike[str] = "sphere",
    spp: int = 64,
    width: int | None = None,
    height: int | None = None,
    seed: int = 0,
    **scene_params: Any,
) -> NDArray[np.float32]:
    """Render a BRDF on a scene and return the linear RGB image ``(height, width, 3)``.

    Parameters
    ----------
    table_or_path
        A `BRDFTable`, a BRDF file, a database material name, a ``mitsuba.BSDF`` or a plugin dict.
    scene
        ``"sphere"`` or ``"sphere_sky"`` (Figures 8 and 9), ``"cylinder"`` (Figure 3) or an XML
        scene path whose material has ``id="material"``.
    spp
        Samples per pixel.
    width, height
        Image size; ``None`` keeps the scene's.
    seed
        Seed of the sampler; the same seed gives the same camera samples for every BRDF.
    **scene_params
        Further ``$name`` parameters of the scene XML (``env``, ``light``, ...).
    """
    if int(spp) < 1:
        raise BRDFValueError(f"spp must be at least 1, got {spp}")
    for label, size in (("width", width), ("height", height)):
        if size is not None and int(size) < 1:
            raise BRDFValueError(f"{label} must be at least 1, got {size}")
    mi = active_mitsuba()
    bsdf = make_bsdf(table_or_path)
    loaded = load_scene(scene, bsdf, width=width, height=height, spp=spp, **scene_params)
    image = mi.render(loaded, spp=int(spp), seed=int(seed))
    return np.array(image, dtype=np.float32)[..., :3]


def auto_exposure(image: ArrayLike, percentile: float = 99.5, target: float = 0.9) -> float:
    """Exposure that maps the ``percentile`` of the lit pixels' largest channel to ``target``.

    Pixels whose largest channel is 0 (the hidden background) are ignored; an all-black image gets
    exposure 1.
    """
    peak = np.max(np.asarray(image, dtype=np.float64), axis=-1)
    lit = peak[peak > 0]
    if lit.size == 0:
        return 1.0
    level = float(np.percentile(lit, percentile))
    return target / level if level > 0 else 1.0


def write_image(
    image: ArrayLike,
    paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    exposure: float = 1.0,
    attributes: dict[str, str] | None = None,
) -> list[Path]:
    """Write a linear image to each path: ``.exr`` linear float, ``.png`` sRGB-encoded after ``exposure``.

    The PNG is clipped to [0, 1] after the exposure and encoded with colour-science's sRGB transfer
    function (`brdfval.imaging.encode_srgb`); the EXR keeps the linear values. Writes are atomic.
    """
    targets = [Path(paths)] if isinstance(paths, (str, os.PathLike)) else [Path(p) for p in paths]
    bad = [str(p) for p in targets if p.suffix.lower() not in IMAGE_EXTENSIONS]
    if bad:
        raise BRDFValueError(f"cannot write {', '.join(bad)}: image files must end in .exr or .png")
    written = []
    for path in targets:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix.lower() == ".exr":
            written.append(write_exr_image(np.asarray(image, dtype=np.float32), path, attributes=attributes))
        else:
            written.append(write_png(encode_srgb(image, exposure), path))
    return written
