"""The comparison scenes: XML files in ``scenes/`` loaded with a BSDF from a file or from memory.

The XML files are the one source of truth for the geometry, camera and lights of the renderings
that compare a BRDF with its reconstruction (Filip & Vavra 2014, Section 8, Figures 8 and 9: a
sphere under an environment plus a light; Section 4, Figure 3: a cylinder lit from above the
camera; ``sphere_sky`` is the sphere under Mitsuba's analytic sun and sky instead of a uniform
environment and a directional light). Each scene names its material
``<bsdf type="utia" id="material">`` with the file given by the ``$brdf`` parameter, so
``mitsuba.load_file("scenes/sphere.xml", brdf="m.bin")`` works after ``import brdfval_mitsuba``.

`load_scene` reads the same XML with Mitsuba's own parser (``mitsuba.parser``) and, before the
objects are built, replaces the material by a BSDF object made in memory (a reconstruction that
was never written to a file) and sets the film size and sample count, so the scene need not be
parameterised for them. The ``utia`` node left unreferenced is never instantiated, so its file
need not exist.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from brdfval.errors import BRDFValueError
from brdfval.mitsuba_env import import_mitsuba

__all__ = [
    "SCENES_DIR",
    "SCENE_NAMES",
    "MATERIAL_ID",
    "scene_path",
    "load_scene",
    "active_mitsuba",
]

#: Folder of the bundled scenes (``scenes/`` at the repository root); ``BRDFVAL_SCENES`` overrides.
SCENES_DIR: Path = Path(os.environ.get("BRDFVAL_SCENES", Path(__file__).resolve().parents[2] / "scenes"))

#: Names of the bundled scenes, each ``SCENES_DIR / f"{name}.xml"``.
SCENE_NAMES: tuple[str, ...] = ("sphere", "sphere_sky", "cylinder")

#: The ``id`` of the BSDF that `load_scene` replaces.
MATERIAL_ID = "material"


def active_mitsuba() -> Any:
    """Mitsuba in the variant the caller set; the project's choice only when none is set
    (`brdfval.mitsuba_env.import_mitsuba`, which never replaces an active variant)."""
    return import_mitsuba()


def scene_path(scene: str | os.PathLike[str]) -> Path:
    """The XML file of a bundled scene name (`SCENE_NAMES`) or of a path.

    Raises
    ------
    BRDFValueError
        When the name is not bundled and no such file exists.
    """
    text = os.fspath(scene)
    if text in SCENE_NAMES:
        path = SCENES_DIR / f"{text}.xml"
        if not path.is_file():
            raise BRDFValueError(f"bundled scene {text!r} is missing: {path} does not exist")
        return path
    path = Path(text)
    if not path.is_file():
        raise BRDFValueError(
            f"scene {text!r} is neither a bundled scene ({', '.join(SCENE_NAMES)}) nor an existing XML file"
        )
    return path


def _set_film_and_sampler(mi: Any, state: Any, width: int | None, height: int | None,
                          spp: int | None, path: Path) -> None:
    """Set film size and sample count on the parsed nodes (any scene, parameterised or not)."""
    films = [n for n in state.nodes if n.type == mi.ObjectType.Film]
    samplers = [n for n in state.nodes if n.type == mi.ObjectType.Sampler]
    if (width or height) and not films:
        raise BRDFValueError(f"scene {path} has no <film>; cannot set the image size")
    for node in films:
        if width:
            node.props["width"] = int(width)
        if height:
            node.props["height"] = int(height)
    if spp and not samplers:
        raise BRDFValueError(f"scene {path} has no <sampler>; cannot set the sample count")
    for node in samplers:
        if spp:
            node.props["sample_count"] = int(spp)


def _replace_material(mi: Any, state: Any, bsdf: Any, path: Path) -> None:
    """Point every reference to the material node (or to every ``utia`` BSDF) at ``bsdf``."""
    targets: set[int] = set()
    if MATERIAL_ID in state.id_to_index:
        targets.add(int(state.id_to_index[MATERIAL_ID]))
    else:
        targets = {
            i for i, n in enumerate(state.nodes)
            if n.type == mi.ObjectType.BSDF and n.props.plugin_name() == "utia"
        }
    if not targets:
        raise BRDFValueError(
            f"scene {path} has no BSDF with id={MATERIAL_ID!r} and no BSDF of type 'utia' to replace"
        )
    replaced = 0
    for node in state.nodes:
        for key in node.props.keys():
            value = node.props[key]
            if isinstance(value, mi.Properties.ResolvedReference) and int(value.index()) in targets:
                node.props[key] = bsdf
                replaced += 1
    if replaced == 0:
        raise BRDFValueError(f"scene {path}: the material BSDF is defined but no shape uses it")


def load_scene(
    scene: str | os.PathLike[str] = "sphere",
    bsdf: Any = None,
    *,
    width: int | None = None,
    height: int | None = None,
    spp: int | None = None,
    **params: Any,
) -> Any:
    """Load a scene XML, optionally with the material replaced by a BSDF given in memory.

    Parameters
    ----------
    scene
        A bundled scene name (`SCENE_NAMES`) or the path of an XML scene.
    bsdf
        ``None`` keeps the scene's own material (then ``brdf=FILE`` in ``params`` names the table
        file and the ``utia`` plugin is imported); a ``mitsuba.BSDF`` or a plugin dictionary for
        ``mitsuba.load_dict`` replaces the BSDF with id ``"material"`` (or, where the scene has
        none, every ``utia`` BSDF).
    width, height, spp
        Film size and samples per pixel; ``None`` keeps the scene's values.
    **params
        Further ``$name`` parameters of the XML (for example ``env``, ``light``, ``brdf``).

    Returns
    -------
    mitsuba.Scene
    """
    mi = active_mitsuba()
    import mitsuba.parser as parser

    path = scene_path(scene)
    if bsdf is None:
        import brdfval_mitsuba  # noqa: F401  (registers the utia BSDF the XML names)
    elif isinstance(bsdf, Mapping):
        bsdf = mi.load_dict(dict(bsdf))
    elif not isinstance(bsdf, mi.BSDF):
        raise BRDFValueError(f"bsdf must be a mitsuba.BSDF or a plugin dict, got {type(bsdf).__name__}")
    config = parser.ParserConfig(mi.variant())
    strings = {key: str(value) for key, value in params.items()}
    try:
        state = parser.parse_file(config, str(path), **strings)
    except Exception as exc:  # Mitsuba raises RuntimeError with the XML position
        raise BRDFValueError(f"scene {path} could not be parsed: {exc}") from exc
    _set_film_and_sampler(mi, state, width, height, spp, path)
    if bsdf is not None:
        _replace_material(mi, state, bsdf, path)
    try:
        parser.transform_all(config, state)
        return parser.instantiate(config, state)
    except Exception as exc:
        raise BRDFValueError(f"scene {path} could not be loaded: {exc}") from exc
