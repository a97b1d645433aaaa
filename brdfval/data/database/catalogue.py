"""The 150 material specifications of the built-in database, following Table 1 of the paper.

Filip & Vavra 2014, Section 4, Table 1 categorises the 150 measured materials by class, strength of
anisotropy, number of anisotropic highlights (HL) and presence of two distinct colours:

===========  =====  ======  ====  ======  ======  ==========
class        total  strong  weak  one HL  two HL  two colours
===========  =====  ======  ====  ======  ======  ==========
fabric          96      21    51      41      31           6
wood            16      16     -      16       -           -
leather         16       -     2       2       -           -
carpet           6       -     2       2       -           -
plastic          6       -     1       1       -           -
paper            2       -     -       -       -           -
wallpaper        2       -     -       -       -           -
plaster          2       -     -       -       -           -
others           4       -     1       1       -           -
total          150      37    57      63      31           6
===========  =====  ======  ====  ======  ======  ==========

The table is consistent: in every class the anisotropic materials (strong + weak) are exactly those
with one or two highlights (fabric 72 = 41 + 31, wood 16, leather 2, carpet 2, plastic 1, others 1;
totals 94 = 63 + 31), so every material without anisotropy has ``highlights = 0``. Choices the table
leaves open, fixed here (and independent of the seed, so names and classes never change):

* fabric: the 21 strong split 12 one-HL / 9 two-HL, the 51 weak 29 one-HL / 22 two-HL; the 6
  two-colour fabrics are two-HL weaves (warp and weft dyed differently), 2 strong and 4 weak;
* the order of the kinds within a class is a fixed shuffle; the seed draws only the model
  parameters and the specimen rotation;
* names are ``mNNN_<class><NN>`` with classes in the order paper, carpet, fabric, leather, wood,
  plastic, wallpaper, plaster, others (so ``m003_carpet01`` exists); fabrics are numbered with gaps
  like the real collection, so the paper's ``fabric107`` and ``fabric111`` exist (``m072_fabric107``,
  ``m076_fabric111``). ``m076_fabric111``, a shiny strong one-highlight fabric with a distinct
  specular highlight, is the default alignment template (Section 5).

Rotations: each specimen is turned about its normal by a seeded angle in [0, 360) degrees
(``rotation_deg``). Materials made of in-plane threads and GGX lobes look the same after a turn of
180 degrees (``rotation_symmetry_deg = 180``), so their rotation can only be recovered modulo 180
(the paper's alignment searches shifts in [0, pi)); tilted fibres (wood, carpet pile) give 360;
isotropic materials do not depend on it at all (0).
"""

from __future__ import annotations

import colorsys
import copy
import functools
import json
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from brdfval.data.database.anisotropy import diagonal_subspace_angles, scale_for_index, subspace_anisotropy
from brdfval.data.database.models import evaluate
from brdfval.data.table import LUMINANCE_WEIGHTS
from brdfval.errors import BRDFValueError

__all__ = [
    "GENERATOR_VERSION",
    "CATEGORY_COUNTS",
    "TABLE1",
    "CLASS_ORDER",
    "DEFAULT_ALIGNMENT_TEMPLATE",
    "ANISOTROPY_TARGETS",
    "MaterialSpec",
    "material_specs",
    "material_spec",
    "material_names",
]

#: Version of the generator; a database folder built by another version is never reused.
GENERATOR_VERSION: int = 2

#: Classes in the order of the global index.
CLASS_ORDER: tuple[str, ...] = (
    "paper", "carpet", "fabric", "leather", "wood", "plastic", "wallpaper", "plaster", "others",
)

#: Table 1 of the paper: ``class -> (total, strong, weak, one HL, two HL, two colours)``.
TABLE1: dict[str, tuple[int, int, int, int, int, int]] = {
    "fabric": (96, 21, 51, 41, 31, 6),
    "wood": (16, 16, 0, 16, 0, 0),
    "leather": (16, 0, 2, 2, 0, 0),
    "carpet": (6, 0, 2, 2, 0, 0),
    "plastic": (6, 0, 1, 1, 0, 0),
    "paper": (2, 0, 0, 0, 0, 0),
    "wallpaper": (2, 0, 0, 0, 0, 0),
    "plaster": (2, 0, 0, 0, 0, 0),
    "others": (4, 0, 1, 1, 0, 0),
}

#: Number of materials per class (Table 1 totals; 150 in all).
CATEGORY_COUNTS: dict[str, int] = {name: TABLE1[name][0] for name in CLASS_ORDER}

#: Layout seed: fixes the order of kinds within classes (never the seed of the parameters).
_LAYOUT_SEED = 20140101

# (anisotropy, highlights, two_colors, count) per class.
_KINDS: dict[str, list[tuple[str, int, bool, int]]] = {
    "fabric": [
        ("strong", 1, False, 12), ("strong", 2, False, 7), ("strong", 2, True, 2),
        ("weak", 1, False, 29), ("weak", 2, False, 18), ("weak", 2, True, 4),
        ("none", 0, False, 24),
    ],
    "wood": [("strong", 1, False, 16)],
    "leather": [("weak", 1, False, 2), ("none", 0, False, 14)],
    "carpet": [("weak", 1, False, 2), ("none", 0, False, 4)],
    "plastic": [("weak", 1, False, 1), ("none", 0, False, 5)],
    "paper": [("none", 0, False, 2)],
    "wallpaper": [("none", 0, False, 2)],
    "plaster": [("none", 0, False, 2)],
    "others": [("weak", 1, False, 1), ("none", 0, False, 3)],
}

_TEMPLATE_FABRIC_NUMBER = 111


def _fabric_numbers() -> list[int]:
    """Fabric numbers with gaps, as in the real collection: 63 spread over 1..106, then 107..139."""
    first = [int(x) for x in np.rint(np.linspace(1, 106, 63))]
    return first + list(range(107, 107 + 96 - 63))


def _class_numbers(category: str) -> list[int]:
    if category == "fabric":
        return _fabric_numbers()
    return list(range(1, CATEGORY_COUNTS[category] + 1))


def _layout() -> list[tuple[str, int, str, int, bool]]:
    """``(category, class number, anisotropy, highlights, two_colors)`` of the 150 materials."""
    rng = np.random.default_rng(_LAYOUT_SEED)
    rows = []
    for category in CLASS_ORDER:
        kinds = [(a, h, c) for a, h, c, n in _KINDS[category] for _ in range(n)]
        order = rng.permutation(len(kinds))
        kinds = [kinds[k] for k in order]
        numbers = _class_numbers(category)
        if category == "fabric":
            slot = numbers.index(_TEMPLATE_FABRIC_NUMBER)
            if kinds[slot] != ("strong", 1, False):
                other = next(k for k, kind in enumerate(kinds) if kind == ("strong", 1, False))
                kinds[slot], kinds[other] = kinds[other], kinds[slot]
        rows += [(category, num, a, h, c) for num, (a, h, c) in zip(numbers, kinds, strict=True)]
    return rows


_LAYOUT = _layout()


def _name(index: int, category: str, number: int) -> str:
    return f"m{index:03d}_{category}{number:02d}"


def material_names() -> list[str]:
    """The 150 material names in global order (the same for every seed)."""
    return [_name(k + 1, cat, num) for k, (cat, num, *_rest) in enumerate(_LAYOUT)]


#: Name of the default alignment template: a shiny strongly anisotropic fabric with distinct
#: specular and anisotropic highlights (the role of fabric111 in Section 5 of the paper).
DEFAULT_ALIGNMENT_TEMPLATE: str = next(
    _name(k + 1, cat, num) for k, (cat, num, *_r) in enumerate(_LAYOUT)
    if cat == "fabric" and num == _TEMPLATE_FABRIC_NUMBER
)


@dataclass(frozen=True)
class MaterialSpec:
    """Specification of one synthetic material: its Table-1 properties and model parameters.

    Attributes
    ----------
    index
        Global 1-based index (the ``NNN`` of the name).
    name
        ``mNNN_<class><NN>``.
    category
        Material class of Table 1.
    anisotropy
        ``"strong"``, ``"weak"`` or ``"none"``.
    highlights
        Number of anisotropic highlights: 0, 1 or 2.
    two_colors
        Whether the material shows two distinct colours (warp and weft threads dyed differently).
    rotation_deg
        True rotation of the specimen about its normal, degrees in [0, 360) (counter-clockwise;
        ``B_rot(phi_i, phi_v) = B(phi_i - rot, phi_v - rot)``).
    rotation_symmetry_deg
        Turn after which the material looks the same: 180 (in-plane threads, GGX), 360 (tilted
        fibres) or 0 (isotropic: rotation has no effect).
    params
        Model parameters for `brdfval.data.database.models.evaluate`.
    style
        Short description of the kind of material modelled (``"satin"``, ``"felt"``, ...).
    template_candidate
        True for the shiny anisotropic alignment template.
    seed
        The database seed that drew the parameters and rotation.
    anisotropy_index
        `brdfval.data.database.anisotropy.anisotropy_index` of the noise-free table: 0 for isotropic
        materials, about 0.03..0.15 for weak and 0.25..0.8 for strong anisotropy (the thread
        lobes are scaled to a drawn target).
    """

    index: int
    name: str
    category: str
    anisotropy: str
    highlights: int
    two_colors: bool
    rotation_deg: float
    rotation_symmetry_deg: int
    params: dict[str, Any] = field(hash=False)
    style: str = ""
    template_candidate: bool = False
    seed: int = 0
    anisotropy_index: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """JSON-compatible dict of every field (``generator_version`` added)."""
        out = asdict(self)
        out["generator_version"] = GENERATOR_VERSION
        return json.loads(json.dumps(out))


# --- parameter drawing ---------------------------------------------------------------------


def _r(x: float) -> float:
    return float(f"{float(x):.6g}")


def _rgb_list(rgb) -> list[float]:
    return [_r(v) for v in np.clip(np.asarray(rgb, dtype=float), 0.0, None)]


def _colour(rng: np.random.Generator, hue=(0.0, 1.0), sat=(0.1, 0.9), val=(0.15, 0.9)) -> np.ndarray:
    h = rng.uniform(*hue) % 1.0
    return np.array(colorsys.hsv_to_rgb(h, rng.uniform(*sat), rng.uniform(*val)))


def _tint(colour: np.ndarray, amount: float) -> np.ndarray:
    """White mixed with the normalised colour: the tint of a highlight from dyed threads."""
    c = colour / max(float(colour.max()), 1e-6)
    return (1.0 - amount) + amount * c


def _ggx(alpha_x: float, alpha_y: float, axis: float, f0, scale: float) -> dict[str, Any]:
    return {"alpha": [_r(alpha_x), _r(alpha_y)], "axis_deg": _r(axis),
            "f0": _rgb_list(np.broadcast_to(f0, 3)), "scale": _r(scale)}


def _fibre(axis: float, width: float, colour, tilt: float = 0.0, vis: float = 1.0) -> dict[str, Any]:
    return {"axis_deg": _r(axis), "tilt_deg": _r(tilt), "width_deg": _r(width), "color": _rgb_list(colour),
            "visibility_exp": _r(vis)}


def _diffuse(albedo, sigma: float) -> dict[str, Any]:
    return {"albedo": _rgb_list(albedo), "sigma": _r(sigma)}


def _sheen(colour, roughness: float) -> dict[str, Any]:
    return {"color": _rgb_list(colour), "roughness": _r(roughness)}


def _fabric_params(rng, anisotropy: str, highlights: int, two: bool, template: bool) -> tuple[str, dict]:
    base = _colour(rng)
    sigma = rng.uniform(0.2, 0.7)
    p: dict[str, Any] = {"specular": [], "fibres": []}
    if template:
        base = _colour(rng, sat=(0.4, 0.8), val=(0.25, 0.5))
        p["diffuse"] = _diffuse(base * 0.6, 0.3)
        p["sheen"] = _sheen(base * 0.15, 0.35)
        p["specular"].append(_ggx(0.13, 0.13, 0.0, 0.05, rng.uniform(1.6, 2.0)))
        p["fibres"].append(_fibre(0.0, rng.uniform(7.0, 8.0), 1.1 * _tint(base, 0.4), 0.0, 1.0))
        return "shiny satin (template)", p
    if anisotropy == "none":
        style = str(rng.choice(["felt", "fleece", "knit", "velvet", "wool"]))
        p["diffuse"] = _diffuse(base, rng.uniform(0.3, 0.9))
        p["sheen"] = _sheen(base * rng.uniform(0.2, 0.8), rng.uniform(0.25, 0.6))
        if rng.random() < 0.4:
            p["specular"].append(_ggx(*[rng.uniform(0.25, 0.5)] * 2, 0.0, 0.04, rng.uniform(0.2, 0.8)))
        return style, p
    strong = anisotropy == "strong"
    if strong:
        style = "satin" if highlights == 1 else "silk weave"
        p["diffuse"] = _diffuse(base * rng.uniform(0.4, 0.9), sigma)
        p["sheen"] = _sheen(base * rng.uniform(0.05, 0.3), rng.uniform(0.3, 0.5))
        widths = rng.uniform(6.0, 11.0, 2)
        strengths = rng.uniform(0.3, 1.2, 2)
        if rng.random() < 0.35:
            a = rng.uniform(0.1, 0.3)
            p["specular"].append(_ggx(a, a, 0.0, 0.045, rng.uniform(0.4, 1.2)))
    else:
        style = str(rng.choice(["twill", "corduroy", "denim"])) if highlights == 1 else "plain weave"
        p["diffuse"] = _diffuse(base, sigma)
        p["sheen"] = _sheen(base * rng.uniform(0.1, 0.5), rng.uniform(0.3, 0.6))
        widths = rng.uniform(11.0, 18.0, 2)
        strengths = rng.uniform(0.04, 0.12, 2)
    second = base
    tint = rng.uniform(0.3, 0.8)
    if two:  # warp and weft of clearly different hues, saturated enough to show in the highlights
        hue, _sat, val = colorsys.rgb_to_hsv(*base)
        base = np.array(colorsys.hsv_to_rgb(hue, rng.uniform(0.6, 0.9), max(val, 0.3)))
        second = _colour(rng, hue=(hue + 0.25, hue + 0.75), sat=(0.6, 0.9), val=(0.3, 0.9))
        tint = rng.uniform(0.7, 0.9)
    vis = rng.uniform(0.5, 2.0, 2)
    p["fibres"].append(_fibre(0.0, widths[0], strengths[0] * _tint(base, tint), 0.0, vis[0]))
    if highlights == 2:
        angle = 90.0 + (rng.uniform(-12.0, 12.0) if rng.random() < 0.3 else 0.0)
        weaker = rng.uniform(0.6, 0.95)
        width = widths[0] * rng.uniform(0.8, 1.25)
        c1, c2 = _tint(base, tint), _tint(second, tint)
        c2 = c2 * float(c1 @ LUMINANCE_WEIGHTS) / float(c2 @ LUMINANCE_WEIGHTS)  # same brightness
        p["fibres"].append(_fibre(angle, width, weaker * strengths[0] * c2, 0.0, vis[0]))
    if two:
        level = float(np.max(p["diffuse"]["albedo"]))  # the cloth seen diffusely: both yarns mixed
        mix = 0.5 * (base / max(float(base.max()), 1e-6) + second / max(float(second.max()), 1e-6))
        p["diffuse"]["albedo"] = _rgb_list(level * mix)
        style += " (two colours)"
    return style, p


def _wood_params(rng) -> tuple[str, dict]:
    base = _colour(rng, hue=(0.03, 0.11), sat=(0.35, 0.8), val=(0.2, 0.75))
    p: dict[str, Any] = {"diffuse": _diffuse(base, rng.uniform(0.1, 0.4)), "specular": [], "fibres": []}
    varnished = rng.random() < 0.7
    if varnished:
        a = rng.uniform(0.06, 0.3)
        p["specular"].append(_ggx(a, a, 0.0, 0.04, rng.uniform(0.6, 1.5)))
    p["fibres"].append(
        _fibre(0.0, rng.uniform(6.0, 14.0), rng.uniform(0.3, 1.0) * _tint(base, rng.uniform(0.4, 0.9)),
               rng.uniform(-4.0, 4.0), rng.uniform(0.5, 1.5))
    )
    return ("varnished wood" if varnished else "raw wood"), p


def _leather_params(rng, anisotropy: str) -> tuple[str, dict]:
    hue = (0.0, 0.15) if rng.random() < 0.6 else (0.0, 1.0)
    base = _colour(rng, hue=hue, sat=(0.2, 0.8), val=(0.08, 0.6))
    a = rng.uniform(0.22, 0.5)
    ratio = rng.uniform(1.8, 2.4) if anisotropy == "weak" else 1.0
    p = {"diffuse": _diffuse(base, rng.uniform(0.2, 0.5)),
         "sheen": _sheen(base * rng.uniform(0.05, 0.2), 0.4),
         "specular": [_ggx(a * ratio, a, 0.0, 0.04, rng.uniform(0.5, 1.5))], "fibres": []}
    return ("brushed leather" if anisotropy == "weak" else "leather"), p


def _carpet_params(rng, anisotropy: str) -> tuple[str, dict]:
    base = _colour(rng)
    tilt = rng.uniform(45.0, 65.0) if anisotropy == "weak" else 90.0
    p = {"diffuse": _diffuse(base, rng.uniform(0.4, 0.9)),
         "sheen": _sheen(base * rng.uniform(0.3, 0.8), rng.uniform(0.3, 0.6)),
         "specular": [],
         "fibres": [_fibre(0.0, rng.uniform(15.0, 25.0), rng.uniform(0.05, 0.15) * _tint(base, 0.7), tilt,
                           1.0)]}
    return ("leaning pile carpet" if anisotropy == "weak" else "cut pile carpet"), p


def _plastic_params(rng, anisotropy: str) -> tuple[str, dict]:
    base = _colour(rng, sat=(0.3, 0.95), val=(0.2, 0.85))
    a = rng.uniform(0.05, 0.2) if anisotropy == "none" else rng.uniform(0.12, 0.2)
    ratio = rng.uniform(1.8, 2.3) if anisotropy == "weak" else 1.0
    p = {"diffuse": _diffuse(base * 0.8, 0.0),
         "specular": [_ggx(a * ratio, a, 0.0, rng.uniform(0.04, 0.05), 1.0)], "fibres": []}
    return ("textured plastic" if anisotropy == "weak" else "glossy plastic"), p


def _paper_params(rng) -> tuple[str, dict]:
    base = _colour(rng, sat=(0.0, 0.15), val=(0.6, 0.92))
    return "paper", {"diffuse": _diffuse(base, rng.uniform(0.2, 0.4)),
                     "specular": [_ggx(0.5, 0.5, 0.0, 0.04, rng.uniform(0.1, 0.3))]}


def _wallpaper_params(rng) -> tuple[str, dict]:
    base = _colour(rng, sat=(0.2, 0.7), val=(0.3, 0.85))
    a = rng.uniform(0.15, 0.35)
    return "vinyl wallpaper", {"diffuse": _diffuse(base, 0.3), "sheen": _sheen(base * 0.2, 0.45),
                               "specular": [_ggx(a, a, 0.0, 0.04, rng.uniform(0.3, 0.8))]}


def _plaster_params(rng) -> tuple[str, dict]:
    base = _colour(rng, sat=(0.0, 0.2), val=(0.5, 0.9))
    return "plaster", {"diffuse": _diffuse(base, rng.uniform(0.5, 1.0))}


def _others_params(rng, anisotropy: str, k: int) -> tuple[str, dict]:
    if anisotropy == "weak":
        metal = _colour(rng, sat=(0.0, 0.3), val=(0.6, 0.9))
        a = rng.uniform(0.18, 0.25)
        return "brushed metal", {"diffuse": _diffuse(metal * 0.05, 0.0),
                                 "specular": [_ggx(a * rng.uniform(1.8, 2.2), a, 0.0, metal, 0.5)]}
    kind = k % 3
    if kind == 0:
        base = _colour(rng, sat=(0.2, 0.8), val=(0.3, 0.9))
        a = rng.uniform(0.05, 0.08)
        return "glazed ceramic", {"diffuse": _diffuse(base, 0.0), "specular": [_ggx(a, a, 0.0, 0.05, 1.0)]}
    if kind == 1:
        base = _colour(rng, sat=(0.0, 0.3), val=(0.05, 0.2))
        a = rng.uniform(0.4, 0.6)
        return "rubber", {"diffuse": _diffuse(base, 0.2), "specular": [_ggx(a, a, 0.0, 0.04, 1.0)]}
    metal = _colour(rng, hue=(0.08, 0.15), sat=(0.3, 0.7), val=(0.6, 0.95))
    a = rng.uniform(0.12, 0.2)
    return "metal foil", {"diffuse": _diffuse(metal * 0.03, 0.0), "specular": [_ggx(a, a, 0.0, metal, 0.4)]}


def _symmetry(anisotropy: str, params: dict) -> int:
    if anisotropy == "none":
        return 0
    tilted = any(abs(f.get("tilt_deg", 0.0)) > 1e-9 for f in params.get("fibres") or ())
    return 360 if tilted else 180


#: Ranges of the anisotropy index drawn for Table 1's strengths.
ANISOTROPY_TARGETS: dict[str, tuple[float, float]] = {"weak": (0.04, 0.14), "strong": (0.3, 0.75)}
_TEMPLATE_TARGET = 0.55


def _subspace_luminance(params: dict, rotation: float) -> np.ndarray:
    rgb = evaluate(params, *diagonal_subspace_angles(), rotation_deg=rotation)
    return rgb @ LUMINANCE_WEIGHTS


def _calibrate(params: dict, rotation: float, target: float, low: float) -> dict:
    """Scale the thread lobes (or stretch the anisotropic GGX lobe) to reach the target index.

    Thread lobes alone may be too little anisotropic for the target (two broad highlights at right
    angles): the target is then lowered to 3/4 of the lobes' own index, and where that is below
    ``low`` (the bottom of the strength's range) the lobes are made narrower until it is not.
    """
    if params.get("fibres"):
        base = _subspace_luminance({k: v for k, v in params.items() if k != "fibres"}, rotation)
        for _ in range(20):
            lobe = _subspace_luminance({"fibres": params["fibres"]}, rotation)
            reach = 0.75 * subspace_anisotropy(lobe)
            if reach >= low:
                break
            for f in params["fibres"]:
                f["width_deg"] = _r(max(0.85 * f["width_deg"], 4.0))
        w = scale_for_index(base, lobe, min(target, reach))
        for f in params["fibres"]:
            f["color"] = _rgb_list(np.asarray(f["color"]) * w)
        return params
    lobes = [lobe for lobe in params.get("specular") or () if lobe["alpha"][0] != lobe["alpha"][1]]
    if not lobes:
        return params
    lobe = lobes[0]
    alpha_y = lobe["alpha"][1]
    lo, hi = 1.0, 8.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lobe["alpha"] = [alpha_y * mid, alpha_y]
        if subspace_anisotropy(_subspace_luminance(params, rotation)) < target:
            lo = mid
        else:
            hi = mid
    lobe["alpha"] = [_r(alpha_y * 0.5 * (lo + hi)), alpha_y]
    return params


#: Largest median luminance of a material (`_coarse_median`): brighter materials (strong
#: thread lobes on a bright base) are scaled down as a whole, keeping the UTIA-like relative scale
#: (values are uncalibrated; a common factor changes neither shape nor anisotropy).
_MAX_MEDIAN = 0.35


def _coarse_median(params: dict, rotation: float) -> float:
    """Median luminance over the whole grid with every 4th azimuth (5,184 nodes)."""
    theta = np.radians(np.arange(6) * 15.0)
    phi = np.radians(np.arange(0, 48, 4) * 7.5)
    grids = np.meshgrid(theta, phi, theta, phi, indexing="ij")
    return float(np.median(evaluate(params, *grids, rotation_deg=rotation) @ LUMINANCE_WEIGHTS))


def _scaled(params: dict, factor: float) -> dict:
    if factor >= 1.0:
        return params
    if params.get("diffuse"):
        params["diffuse"]["albedo"] = _rgb_list(np.asarray(params["diffuse"]["albedo"]) * factor)
    if params.get("sheen"):
        params["sheen"]["color"] = _rgb_list(np.asarray(params["sheen"]["color"]) * factor)
    for lobe in params.get("specular") or ():
        lobe["scale"] = _r(lobe["scale"] * factor)
    for lobe in params.get("fibres") or ():
        lobe["color"] = _rgb_list(np.asarray(lobe["color"]) * factor)
    return params


def _spec(index: int, seed: int) -> MaterialSpec:
    category, number, anisotropy, highlights, two = _LAYOUT[index - 1]
    name = _name(index, category, number)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), index]))
    template = name == DEFAULT_ALIGNMENT_TEMPLATE
    rotation = _r(round(rng.uniform(0.0, 360.0), 2) % 360.0)
    if category == "fabric":
        style, params = _fabric_params(rng, anisotropy, highlights, two, template)
    elif category == "wood":
        style, params = _wood_params(rng)
    elif category == "leather":
        style, params = _leather_params(rng, anisotropy)
    elif category == "carpet":
        style, params = _carpet_params(rng, anisotropy)
    elif category == "plastic":
        style, params = _plastic_params(rng, anisotropy)
    elif category == "paper":
        style, params = _paper_params(rng)
    elif category == "wallpaper":
        style, params = _wallpaper_params(rng)
    elif category == "plaster":
        style, params = _plaster_params(rng)
    else:
        style, params = _others_params(rng, anisotropy, number)
    measured = 0.0
    if anisotropy != "none":
        low, high = ANISOTROPY_TARGETS[anisotropy]
        target = _TEMPLATE_TARGET if template else rng.uniform(low, high)
        params = _calibrate(params, rotation, target, low)
        params = _scaled(params, _MAX_MEDIAN / max(_coarse_median(params, rotation), 1e-12))
        measured = _r(subspace_anisotropy(_subspace_luminance(params, rotation)))
    return MaterialSpec(
        anisotropy_index=measured, index=index, name=name, category=category, anisotropy=anisotropy,
        highlights=highlights,
        two_colors=two, rotation_deg=rotation, rotation_symmetry_deg=_symmetry(anisotropy, params),
        params=params, style=style, template_candidate=template, seed=int(seed),
    )


_cached_spec = functools.lru_cache(maxsize=2048)(_spec)


def material_spec(which: int | str, seed: int = 0) -> MaterialSpec:
    """The spec of one material, by global 1-based index or by name (``m076_fabric111``)."""
    if isinstance(which, str):
        names = material_names()
        if which not in names:
            close = [n for n in names if n.split("_", 1)[-1] == which or which in n][:3]
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise BRDFValueError(f"no material named {which!r} in the built-in database{hint}")
        index = names.index(which) + 1
    else:
        index = int(which)
        if not 1 <= index <= len(_LAYOUT):
            raise BRDFValueError(f"material index {which} is outside 1..{len(_LAYOUT)}")
    return copy.deepcopy(_cached_spec(index, int(seed)))


def material_specs(seed: int = 0) -> list[MaterialSpec]:
    """The 150 material specs (Table 1), deterministic from ``seed``.

    Names, classes and Table-1 properties are fixed; the seed draws model parameters and the
    specimen rotations.
    """
    return [copy.deepcopy(_cached_spec(k, int(seed))) for k in range(1, len(_LAYOUT) + 1)]
