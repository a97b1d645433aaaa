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

Generator version 3. Every parameter is drawn continuously per specimen (no constant shared by a
class): body colour and phase asymmetry, the microfacet mixture (two or three GGX / Beckmann
components with their own roughness, anisotropy and axis), the interface's refractive index and
coverage, the sheen, every thread family's direction offset, tangent spread, width, shift, index,
dye and visibility, and the mesoscale facets (`brdfval.data.database.models`). Two quantities are
then fixed from the spec's Table-1 class and from physics, never from any result:

* the anisotropy index (`brdfval.data.database.anisotropy`) of strong and weak materials is brought
  to a target drawn in `ANISOTROPY_TARGETS` by scaling the thread families (or stretching the
  microfacet roughness of materials without threads), as Table 1's "strong" / "weak" need a number;
* energy: where the largest directional albedo of the local model
  (`brdfval.data.database.albedo.max_local_albedo`) exceeds `MAX_ALBEDO`, the whole specimen is
  scaled down to it (``params["scale"]``), so its albedo is at most 1 everywhere.

The parameters (with this calibration) are computed when first asked for (`MaterialSpec.params`):
listing the 150 specs is cheap, a spec's model costs a fraction of a second.

Rotations: each specimen is turned about its normal by a seeded angle in [0, 360) degrees
(``rotation_deg``). Materials made of in-plane threads and centrally symmetric facets look the same
after a turn of 180 degrees (``rotation_symmetry_deg = 180``), so their rotation can only be
recovered modulo 180 (the paper's alignment searches shifts in [0, pi)); tilted fibres (wood, carpet
pile) give 360; nominally isotropic materials give 0 (their facets leave a residual anisotropy
index below 0.02, far under the weak range).
"""

from __future__ import annotations

import colorsys
import copy
import functools
import json
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from brdfval.data.database.albedo import max_local_albedo
from brdfval.data.database.anisotropy import diagonal_subspace_angles, scale_for_index, subspace_anisotropy
from brdfval.data.database.models import evaluate, hapke_gamma_for_reflectance
from brdfval.data.table import LUMINANCE_WEIGHTS
from brdfval.errors import BRDFValueError

__all__ = [
    "GENERATOR_VERSION",
    "CATEGORY_COUNTS",
    "TABLE1",
    "CLASS_ORDER",
    "DEFAULT_ALIGNMENT_TEMPLATE",
    "ANISOTROPY_TARGETS",
    "MAX_ALBEDO",
    "MaterialSpec",
    "material_specs",
    "material_spec",
    "material_names",
]

#: Version of the generator; a database folder built by another version is never reused.
GENERATOR_VERSION: int = 3

#: Classes in the order of the global index.
CLASS_ORDER: tuple[str, ...] = (
    "paper",
    "carpet",
    "fabric",
    "leather",
    "wood",
    "plastic",
    "wallpaper",
    "plaster",
    "others",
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
        ("strong", 1, False, 12),
        ("strong", 2, False, 7),
        ("strong", 2, True, 2),
        ("weak", 1, False, 29),
        ("weak", 2, False, 18),
        ("weak", 2, True, 4),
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
    _name(k + 1, cat, num)
    for k, (cat, num, *_r) in enumerate(_LAYOUT)
    if cat == "fabric" and num == _TEMPLATE_FABRIC_NUMBER
)


#: Anisotropy index drawn for Table 1's weak materials, and for strong ones the fraction of the
#: index their thread lobes have on their own (strong: the threads dominate the anisotropy).
ANISOTROPY_TARGETS: dict[str, tuple[float, float]] = {"weak": (0.04, 0.14), "strong": (0.65, 0.95)}
_TEMPLATE_TARGET = 0.9
#: Least index of the thread lobes of a strong material on their own (lobes are narrowed to it).
_STRONG_LOBE_INDEX = 0.3

#: Largest directional albedo a specimen may have (a little under 1: the margin covers the error of
#: the albedo quadrature, checked against a brute-force one in the tests).
MAX_ALBEDO = 0.97

#: Mesoscale facets per specimen (antithetic pairs: the mean slope is zero).
N_FACETS = 8


@dataclass(frozen=True)
class MaterialSpec:
    """Specification of one synthetic material: its Table-1 properties, rotation and model.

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
        Turn after which the material looks the same: 180 (in-plane threads, centrally symmetric
        facets), 360 (tilted fibres) or 0 (nominally isotropic).
    style
        Short description of the kind of material modelled (``"satin"``, ``"felt"``, ...).
    template_candidate
        True for the shiny anisotropic alignment template.
    seed
        The database seed that drew the parameters and rotation.

    Notes
    -----
    `params`, `anisotropy_index`, `max_albedo` and `energy_scale` are computed when first asked
    for (a fraction of a second, then cached per process).
    """

    index: int
    name: str
    category: str
    anisotropy: str
    highlights: int
    two_colors: bool
    rotation_deg: float
    rotation_symmetry_deg: int
    style: str = ""
    template_candidate: bool = False
    seed: int = 0

    @property
    def params(self) -> dict[str, Any]:
        """Model parameters for `brdfval.data.database.models.evaluate` (a fresh copy)."""
        return copy.deepcopy(_calibrated(self.index, self.seed)[0])

    @property
    def anisotropy_index(self) -> float:
        """`brdfval.data.database.anisotropy.anisotropy_index` of the noise-free model (0.0 for
        materials drawn without anisotropy, whose residual index is not calibrated)."""
        return _calibrated(self.index, self.seed)[1]

    @property
    def max_albedo(self) -> float:
        """Largest directional albedo of the specimen's local model (the bound of its albedo)."""
        return _calibrated(self.index, self.seed)[2]

    @property
    def energy_scale(self) -> float:
        """Factor applied to keep the albedo at most `MAX_ALBEDO` (1.0 when none was needed)."""
        return float(_calibrated(self.index, self.seed)[0].get("scale", 1.0))

    def to_json(self, params: bool = True) -> dict[str, Any]:
        """JSON-compatible dict of every field and ``generator_version`` (with the model unless
        ``params=False``: ``params``, ``anisotropy_index``, ``max_albedo``)."""
        out = asdict(self)
        out["generator_version"] = GENERATOR_VERSION
        if params:
            out.update(params=self.params, anisotropy_index=self.anisotropy_index, max_albedo=self.max_albedo)
        return json.loads(json.dumps(out))


# --- drawing helpers -----------------------------------------------------------------------


def _r(x: float) -> float:
    return float(f"{float(x):.6g}")


def _rgb_list(rgb) -> list[float]:
    return [_r(v) for v in np.clip(np.asarray(rgb, dtype=float), 0.0, None)]


def _colour(rng: np.random.Generator, hue=(0.0, 1.0), sat=(0.1, 0.9), val=(0.15, 0.9)) -> np.ndarray:
    h = rng.uniform(*hue) % 1.0
    return np.array(colorsys.hsv_to_rgb(h, rng.uniform(*sat), rng.uniform(*val)))


def _body(rng: np.random.Generator, reflectance, asymmetry=(-0.2, 0.4)) -> dict[str, Any]:
    """Hapke body of a given diffuse reflectance colour (single-scattering albedo per channel)."""
    return {
        "albedo": _rgb_list(hapke_gamma_for_reflectance(np.clip(reflectance, 0.005, 0.95))),
        "asymmetry": _r(rng.uniform(*asymmetry)),
    }


def _ndf(
    rng: np.random.Generator,
    alpha: float,
    ratio: float = 1.0,
    axis: float = 0.0,
    haze: tuple[float, float] = (0.1, 0.45),
    sharp: float = 0.35,
) -> list[dict[str, Any]]:
    """A microfacet mixture: a main component, a wider "haze" one and, sometimes, a sharper one.

    Each is GGX or Beckmann at random, with its own roughness; anisotropic mixtures (``ratio``:
    along / across the axis) jitter the ratio and the axis (a few degrees) per component.
    """

    def component(a: float, weight: float) -> dict[str, Any]:
        r = ratio * float(np.exp(rng.normal(0.0, 0.08))) if ratio != 1.0 else 1.0
        ax, ay = a * np.sqrt(r), a / np.sqrt(r)
        return {
            "family": str(rng.choice(["ggx", "beckmann"])),
            "alpha": [_r(min(ax, 1.2)), _r(min(ay, 1.2))],
            "axis_deg": _r(axis + rng.normal(0.0, 3.0)),
            "weight": _r(weight),
        }

    out = [component(alpha, 1.0), component(alpha * rng.uniform(1.8, 4.0), rng.uniform(*haze))]
    if rng.random() < sharp:
        out.append(component(alpha * rng.uniform(0.4, 0.7), rng.uniform(0.05, 0.3)))
    return out


def _dielectric(rng: np.random.Generator, low: float = 1.42, high: float = 1.7) -> dict[str, Any]:
    return {"ior": _r(rng.uniform(low, high))}


#: Complex refractive indices (n, k) at about 650 / 550 / 450 nm of two reference metals
#: (aluminium, gold; tabulated values as in refractiveindex.info), mixed and jittered per specimen.
_METALS = {
    "aluminium": ((1.45, 0.96, 0.62), (7.5, 6.4, 5.3)),
    "gold": ((0.17, 0.42, 1.40), (3.5, 2.4, 1.8)),
}


def _conductor(rng: np.random.Generator, towards_gold: tuple[float, float]) -> dict[str, Any]:
    t = rng.uniform(*towards_gold)
    n = (1 - t) * np.array(_METALS["aluminium"][0]) + t * np.array(_METALS["gold"][0])
    k = (1 - t) * np.array(_METALS["aluminium"][1]) + t * np.array(_METALS["gold"][1])
    return {"ior": _rgb_list(n * rng.uniform(0.9, 1.1, 3)), "k": _rgb_list(k * rng.uniform(0.92, 1.08, 3))}


def _sheen(rng: np.random.Generator, colour, amount=(0.02, 0.25), roughness=(0.2, 0.7)) -> dict[str, Any]:
    return {
        "color": _rgb_list(np.asarray(colour) * rng.uniform(*amount) * rng.uniform(0.9, 1.1, 3)),
        "roughness": _r(rng.uniform(*roughness)),
    }


def _dye(colour, depth: float) -> list[float]:
    """Absorption per fibre diameter giving a single pass the transmittance ``colour ** depth``."""
    c = np.clip(np.asarray(colour, dtype=float) / max(float(np.max(colour)), 1e-6), 0.02, 0.995)
    return _rgb_list(-np.log(c) * depth / 4.0)


def _fibre(
    rng: np.random.Generator,
    axis: float,
    width: float,
    spread: float,
    colour,
    tilt: float = 0.0,
    density: float = 1.0,
) -> dict[str, Any]:
    return {
        "axis_deg": _r(axis),
        "tilt_deg": _r(tilt),
        "spread_deg": _r(spread),
        "width_deg": _r(width),
        "shift_deg": _r(rng.uniform(-5.0, 5.0)),
        "ior": _r(rng.uniform(1.45, 1.65)),
        "absorption": _dye(colour, rng.uniform(0.5, 2.0)),
        "density": _r(density),
        "visibility_exp": _r(rng.uniform(0.5, 2.0)),
    }


def _mesoscale(
    rng: np.random.Generator,
    sigma_deg: tuple[float, float],
    ratio: tuple[float, float] = (1.0, 1.0),
    axis: float = 0.0,
    isotropic: bool = False,
) -> dict[str, Any]:
    """``N_FACETS`` facet slopes in antithetic pairs (mean slope zero).

    Anisotropic specimens: slopes from a normal distribution with deviations ``sigma * sqrt(ratio)``
    along ``axis`` and ``sigma / sqrt(ratio)`` across (weave bumps, grain). Isotropic ones: the pairs
    at evenly spaced azimuths (random phase) and one tilt ``sigma``, so no direction is preferred
    (an 8-fold symmetric facet set).
    """
    sigma = np.tan(np.radians(rng.uniform(*sigma_deg)))
    pairs = N_FACETS // 2
    if isotropic:
        psi = rng.uniform(0, np.pi) + np.arange(pairs) * (np.pi / pairs)
        s = sigma * np.stack([np.cos(psi), np.sin(psi)], axis=1)
    else:
        r = rng.uniform(*ratio)
        local = rng.standard_normal((pairs, 2)) * sigma * np.array([np.sqrt(r), 1.0 / np.sqrt(r)])
        a = np.radians(axis)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        s = local @ rot.T
    slopes = np.concatenate([s, -s])
    return {"sigma_deg": _r(np.degrees(np.arctan(sigma))), "slopes": [[_r(x), _r(y)] for x, y in slopes]}


# --- per class -----------------------------------------------------------------------------


def _fabric_params(rng, anisotropy: str, highlights: int, two: bool, template: bool) -> tuple[str, dict]:
    base = _colour(rng)
    p: dict[str, Any] = {"specular": [], "fibres": [], "texture_contrast": _r(rng.uniform(0.15, 0.4))}
    if template:
        base = _colour(rng, sat=(0.4, 0.8), val=(0.25, 0.5))
        p["body"] = _body(rng, base * rng.uniform(0.5, 0.7))
        p["sheen"] = _sheen(rng, base, (0.05, 0.15), (0.3, 0.45))
        p["specular"] = _ndf(rng, rng.uniform(0.09, 0.14), sharp=0.0)
        p["fresnel"] = _dielectric(rng, 1.5, 1.6)
        p["specular_coverage"] = _r(rng.uniform(0.5, 0.7))
        p["fibres"].append(
            _fibre(rng, rng.normal(0.0, 1.0), rng.uniform(5.0, 6.5), rng.uniform(1.5, 3.0), base)
        )
        p["mesoscale"] = _mesoscale(rng, (3.0, 5.0), (1.5, 2.5))
        return "shiny satin (template)", p
    if anisotropy == "none":
        style = str(rng.choice(["felt", "fleece", "knit", "velvet", "wool"]))
        p["body"] = _body(rng, base, (-0.3, 0.5))
        p["sheen"] = _sheen(rng, base, (0.1, 0.6), (0.2, 0.7))
        if rng.random() < 0.4:
            p["specular"] = _ndf(rng, rng.uniform(0.25, 0.55))
            p["fresnel"] = _dielectric(rng, 1.45, 1.6)
            p["specular_coverage"] = _r(rng.uniform(0.1, 0.5))
        p["mesoscale"] = _mesoscale(rng, (4.0, 14.0), isotropic=True)
        return style, p
    strong = anisotropy == "strong"
    if strong:
        style = "satin" if highlights == 1 else "silk weave"
        width = rng.uniform(5.0, 10.0)
        spread = rng.uniform(1.5, 7.0)
        p["body"] = _body(rng, base * rng.uniform(0.4, 0.9))
        p["sheen"] = _sheen(rng, base, (0.02, 0.2), (0.25, 0.5))
        if rng.random() < 0.35:
            p["specular"] = _ndf(rng, rng.uniform(0.1, 0.3))
            p["fresnel"] = _dielectric(rng, 1.5, 1.65)
            p["specular_coverage"] = _r(rng.uniform(0.2, 0.6))
        p["mesoscale"] = _mesoscale(rng, (2.0, 8.0), (0.5, 2.0))
    else:
        style = str(rng.choice(["twill", "corduroy", "denim"])) if highlights == 1 else "plain weave"
        width = rng.uniform(9.0, 18.0)
        spread = rng.uniform(5.0, 20.0)
        p["body"] = _body(rng, base)
        p["sheen"] = _sheen(rng, base, (0.05, 0.4), (0.25, 0.65))
        p["mesoscale"] = _mesoscale(rng, (4.0, 12.0), (0.5, 2.0))
    second = base
    if two:  # warp and weft of clearly different hues, saturated enough to show in the highlights
        hue, _sat, val = colorsys.rgb_to_hsv(*base)
        base = np.array(colorsys.hsv_to_rgb(hue, rng.uniform(0.6, 0.9), max(val, 0.3)))
        second = _colour(rng, hue=(hue + 0.25, hue + 0.75), sat=(0.6, 0.9), val=(0.3, 0.9))
    warp = _fibre(rng, rng.normal(0.0, 1.5), width, spread, base)
    p["fibres"].append(warp)
    if highlights == 2:  # the weft: the same kind of yarn across the warp, dyed on its own, less exposed
        weft = dict(
            warp,
            axis_deg=_r(90.0 + rng.normal(0.0, 4.0)),
            width_deg=_r(width * rng.uniform(0.85, 1.15)),
            spread_deg=_r(spread * rng.uniform(0.85, 1.15)),
            density=_r(rng.uniform(0.6, 0.95)),
            absorption=_dye(second, rng.uniform(0.5, 2.0)),
        )
        p["fibres"].append(weft)
    if two:
        level = float(np.max(base))
        mix = 0.5 * (base / max(float(base.max()), 1e-6) + second / max(float(second.max()), 1e-6))
        p["body"] = _body(rng, level * mix * rng.uniform(0.5, 0.9))
        style += " (two colours)"
    return style, p


def _wood_params(rng) -> tuple[str, dict]:
    base = _colour(rng, hue=(0.03, 0.11), sat=(0.35, 0.8), val=(0.2, 0.75))
    p: dict[str, Any] = {
        "body": _body(rng, base, (0.0, 0.5)),
        "specular": [],
        "fibres": [],
        "texture_contrast": _r(rng.uniform(0.1, 0.3)),
    }
    varnished = rng.random() < 0.7
    if varnished:
        p["specular"] = _ndf(rng, rng.uniform(0.05, 0.3))
        p["fresnel"] = _dielectric(rng, 1.48, 1.6)
        p["specular_coverage"] = _r(rng.uniform(0.85, 1.0))
    p["fibres"].append(
        _fibre(
            rng,
            rng.normal(0.0, 1.0),
            rng.uniform(5.0, 14.0),
            rng.uniform(1.0, 6.0),
            base,
            tilt=rng.uniform(-5.0, 5.0),
        )
    )
    p["mesoscale"] = _mesoscale(rng, (1.0, 5.0), (1.0, 3.0))
    return ("varnished wood" if varnished else "raw wood"), p


def _leather_params(rng, anisotropy: str) -> tuple[str, dict]:
    hue = (0.0, 0.15) if rng.random() < 0.6 else (0.0, 1.0)
    base = _colour(rng, hue=hue, sat=(0.2, 0.8), val=(0.08, 0.6))
    ratio = rng.uniform(1.8, 2.4) if anisotropy == "weak" else 1.0
    p = {
        "body": _body(rng, base),
        "sheen": _sheen(rng, base, (0.02, 0.2), (0.3, 0.55)),
        "specular": _ndf(rng, rng.uniform(0.22, 0.5), ratio),
        "fresnel": _dielectric(rng, 1.45, 1.6),
        "specular_coverage": _r(rng.uniform(0.6, 1.0)),
        "fibres": [],
        "mesoscale": _mesoscale(rng, (4.0, 12.0), isotropic=anisotropy == "none"),
        "texture_contrast": _r(rng.uniform(0.1, 0.3)),
    }
    return ("brushed leather" if anisotropy == "weak" else "leather"), p


def _carpet_params(rng, anisotropy: str) -> tuple[str, dict]:
    base = _colour(rng)
    tilt = rng.uniform(45.0, 65.0) if anisotropy == "weak" else rng.uniform(80.0, 90.0)
    p = {
        "body": _body(rng, base, (-0.1, 0.5)),
        "sheen": _sheen(rng, base, (0.2, 0.8), (0.3, 0.6)),
        "specular": [],
        "fibres": [
            _fibre(
                rng,
                rng.normal(0.0, 2.0),
                rng.uniform(15.0, 25.0),
                rng.uniform(10.0, 30.0),
                base,
                tilt=tilt,
                density=rng.uniform(0.3, 1.0),
            )
        ],
        "mesoscale": _mesoscale(rng, (8.0, 18.0), isotropic=anisotropy == "none"),
        "texture_contrast": _r(rng.uniform(0.2, 0.45)),
    }
    if anisotropy == "none":  # upright pile: a thread lobe with no preferred azimuth
        p["fibres"][0]["spread_deg"] = 0.0
        p["fibres"][0]["tilt_deg"] = 90.0
    return ("leaning pile carpet" if anisotropy == "weak" else "cut pile carpet"), p


def _plastic_params(rng, anisotropy: str) -> tuple[str, dict]:
    base = _colour(rng, sat=(0.3, 0.95), val=(0.2, 0.85))
    a = rng.uniform(0.05, 0.2) if anisotropy == "none" else rng.uniform(0.12, 0.2)
    ratio = rng.uniform(1.8, 2.3) if anisotropy == "weak" else 1.0
    p = {
        "body": _body(rng, base * rng.uniform(0.6, 0.9), (-0.1, 0.3)),
        "specular": _ndf(rng, a, ratio),
        "fresnel": _dielectric(rng, 1.46, 1.6),
        "specular_coverage": _r(rng.uniform(0.95, 1.0)),
        "fibres": [],
        "mesoscale": _mesoscale(rng, (0.5, 3.0), isotropic=anisotropy == "none"),
        "texture_contrast": _r(rng.uniform(0.02, 0.1)),
    }
    return ("textured plastic" if anisotropy == "weak" else "glossy plastic"), p


def _paper_params(rng) -> tuple[str, dict]:
    base = _colour(rng, sat=(0.0, 0.15), val=(0.6, 0.92))
    return "paper", {
        "body": _body(rng, base, (-0.1, 0.4)),
        "specular": _ndf(rng, rng.uniform(0.4, 0.6)),
        "fresnel": _dielectric(rng, 1.45, 1.56),
        "specular_coverage": _r(rng.uniform(0.3, 0.7)),
        "mesoscale": _mesoscale(rng, (3.0, 8.0), isotropic=True),
        "texture_contrast": _r(rng.uniform(0.05, 0.2)),
    }


def _wallpaper_params(rng) -> tuple[str, dict]:
    base = _colour(rng, sat=(0.2, 0.7), val=(0.3, 0.85))
    return "vinyl wallpaper", {
        "body": _body(rng, base),
        "sheen": _sheen(rng, base, (0.05, 0.3), (0.35, 0.55)),
        "specular": _ndf(rng, rng.uniform(0.15, 0.35)),
        "fresnel": _dielectric(rng, 1.48, 1.58),
        "specular_coverage": _r(rng.uniform(0.6, 1.0)),
        "mesoscale": _mesoscale(rng, (3.0, 10.0), isotropic=True),
        "texture_contrast": _r(rng.uniform(0.1, 0.3)),
    }


def _plaster_params(rng) -> tuple[str, dict]:
    base = _colour(rng, sat=(0.0, 0.2), val=(0.5, 0.9))
    p = {
        "body": _body(rng, base, (-0.3, 0.2)),
        "mesoscale": _mesoscale(rng, (6.0, 16.0), isotropic=True),
        "texture_contrast": _r(rng.uniform(0.1, 0.3)),
    }
    if rng.random() < 0.5:
        p.update(
            specular=_ndf(rng, rng.uniform(0.5, 0.8)),
            fresnel=_dielectric(rng, 1.45, 1.6),
            specular_coverage=_r(rng.uniform(0.05, 0.3)),
        )
    return "plaster", p


def _others_params(rng, anisotropy: str, k: int) -> tuple[str, dict]:
    if anisotropy == "weak":
        metal = _conductor(rng, (0.0, 0.15))
        return "brushed metal", {
            "specular": _ndf(rng, rng.uniform(0.15, 0.25), rng.uniform(1.8, 2.2)),
            "fresnel": metal,
            "mesoscale": _mesoscale(rng, (0.5, 2.5), (1.0, 3.0)),
            "texture_contrast": _r(rng.uniform(0.02, 0.1)),
        }
    kind = k % 3
    if kind == 0:
        base = _colour(rng, sat=(0.2, 0.8), val=(0.3, 0.9))
        return "glazed ceramic", {
            "body": _body(rng, base, (-0.1, 0.3)),
            "specular": _ndf(rng, rng.uniform(0.05, 0.09)),
            "fresnel": _dielectric(rng, 1.5, 1.65),
            "specular_coverage": 1.0,
            "mesoscale": _mesoscale(rng, (0.3, 1.5), isotropic=True),
            "texture_contrast": _r(rng.uniform(0.02, 0.06)),
        }
    if kind == 1:
        base = _colour(rng, sat=(0.0, 0.3), val=(0.05, 0.2))
        return "rubber", {
            "body": _body(rng, base),
            "specular": _ndf(rng, rng.uniform(0.4, 0.6)),
            "fresnel": _dielectric(rng, 1.5, 1.55),
            "specular_coverage": _r(rng.uniform(0.8, 1.0)),
            "mesoscale": _mesoscale(rng, (2.0, 6.0), isotropic=True),
            "texture_contrast": _r(rng.uniform(0.05, 0.15)),
        }
    return "metal foil", {
        "specular": _ndf(rng, rng.uniform(0.12, 0.2)),
        "fresnel": _conductor(rng, (0.6, 0.95)),
        "mesoscale": _mesoscale(rng, (1.0, 4.0), isotropic=True),
        "texture_contrast": _r(rng.uniform(0.05, 0.15)),
    }


def _symmetry(anisotropy: str, params: dict) -> int:
    if anisotropy == "none":
        return 0
    tilted = any(abs(f.get("tilt_deg", 0.0)) > 1e-9 for f in params.get("fibres") or ())
    return 360 if tilted else 180


# --- calibration ----------------------------------------------------------------------------


def _subspace_luminance(params: dict, rotation: float) -> np.ndarray:
    rgb = evaluate(params, *diagonal_subspace_angles(), rotation_deg=rotation)
    return rgb @ LUMINANCE_WEIGHTS


def _calibrate_anisotropy(params: dict, rotation: float, strength: str, target: float) -> dict:
    """Scale the thread families (or stretch the anisotropic microfacet mixture) to the target index.

    Weak materials get the drawn index ``target``. Strong ones get ``target`` times the index of
    their thread lobes on their own; lobes whose own index is under `_STRONG_LOBE_INDEX` (two broad
    highlights at right angles) are narrowed until it is not (down to 3 degrees).
    """
    if params.get("fibres"):
        base = _subspace_luminance({k: v for k, v in params.items() if k != "fibres"}, rotation)
        for _ in range(12):
            lobe = _subspace_luminance(
                {"fibres": params["fibres"], "mesoscale": params.get("mesoscale")}, rotation
            )
            own = subspace_anisotropy(lobe)
            if strength != "strong" or own >= _STRONG_LOBE_INDEX or params["fibres"][0]["width_deg"] <= 3.0:
                break
            for f in params["fibres"]:
                f["width_deg"] = _r(max(0.85 * f["width_deg"], 3.0))
                f["spread_deg"] = _r(0.85 * f["spread_deg"])
        goal = target * own if strength == "strong" else min(target, 0.9 * own)
        w = scale_for_index(base, lobe, goal)
        for f in params["fibres"]:
            f["density"] = _r(f["density"] * w)
        return params
    components = params.get("specular") or []
    stretched = [c for c in components if c["alpha"][0] != c["alpha"][1]]
    if not stretched:
        return params
    original = [list(c["alpha"]) for c in components]
    ratios = [np.sqrt(a[0] / a[1]) for a in original]
    lo, hi = 0.0, 3.0  # exponent applied to each component's own anisotropy

    def with_exponent(e: float) -> dict:
        p = dict(params)
        p["specular"] = [
            dict(c, alpha=[a[0] / r * r**e, a[1] * r / r**e])
            for c, a, r in zip(components, original, ratios, strict=True)
        ]
        return p

    for _ in range(16):
        mid = 0.5 * (lo + hi)
        if subspace_anisotropy(_subspace_luminance(with_exponent(mid), rotation)) < target:
            lo = mid
        else:
            hi = mid
    params["specular"] = [
        dict(c, alpha=[_r(min(x, 1.5)) for x in c["alpha"]])
        for c in with_exponent(0.5 * (lo + hi))["specular"]
    ]
    return params


def _draw(index: int, seed: int) -> tuple[str, dict, float]:
    """Style, raw (uncalibrated) parameters and rotation of material ``index`` (cheap)."""
    category, number, anisotropy, highlights, two = _LAYOUT[index - 1]
    name = _name(index, category, number)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), index, GENERATOR_VERSION]))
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
    if anisotropy != "none":
        low, high = ANISOTROPY_TARGETS[anisotropy]
        params["anisotropy_target"] = _r(_TEMPLATE_TARGET if template else rng.uniform(low, high))
    return style, params, rotation


_cached_draw = functools.lru_cache(maxsize=4096)(_draw)


@functools.lru_cache(maxsize=512)
def _calibrated(index: int, seed: int) -> tuple[dict, float, float]:
    """Calibrated parameters, model anisotropy index and largest local albedo of one material."""
    _style, params, rotation = _cached_draw(index, int(seed))
    params = copy.deepcopy(params)
    anisotropy = _LAYOUT[index - 1][2]
    measured = 0.0
    if anisotropy != "none":
        params = _calibrate_anisotropy(params, rotation, anisotropy, params["anisotropy_target"])
    isotropic_local = not params.get("fibres") and all(
        c["alpha"][0] == c["alpha"][1] for c in params.get("specular") or ()
    )
    albedo = max_local_albedo(params, isotropic=isotropic_local)
    if albedo > MAX_ALBEDO:  # the albedo is linear in the scale
        params["scale"] = float(np.floor(MAX_ALBEDO / albedo * 1e6) / 1e6)  # rounded down: stays under
        albedo *= params["scale"]
    if anisotropy != "none":
        measured = _r(subspace_anisotropy(_subspace_luminance(params, rotation)))
    return params, measured, _r(albedo)


def _spec(index: int, seed: int) -> MaterialSpec:
    category, number, anisotropy, highlights, two = _LAYOUT[index - 1]
    name = _name(index, category, number)
    style, params, rotation = _cached_draw(index, int(seed))
    return MaterialSpec(
        index=index,
        name=name,
        category=category,
        anisotropy=anisotropy,
        highlights=highlights,
        two_colors=two,
        rotation_deg=rotation,
        rotation_symmetry_deg=_symmetry(anisotropy, params),
        style=style,
        template_candidate=name == DEFAULT_ALIGNMENT_TEMPLATE,
        seed=int(seed),
    )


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
    return _spec(index, int(seed))


def material_specs(seed: int = 0) -> list[MaterialSpec]:
    """The 150 material specs (Table 1), deterministic from ``seed``.

    Names, classes and Table-1 properties are fixed; the seed draws model parameters and the
    specimen rotations. Cheap: the calibrated models are computed on first use of `params`.
    """
    return [_spec(k, int(seed)) for k in range(1, len(_LAYOUT) + 1)]
