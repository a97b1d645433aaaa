"""Physically motivated reflectance models used to synthesise the built-in database.

The built-in database stands in for the 150 measured UTIA BRDFs of Filip & Vavra 2014 (Section 4,
Table 1), which cannot be downloaded here. Each material is a sum of lobes, all evaluated
vectorised on whole angle arrays and all reciprocal (symmetric in illumination and view):

``diffuse``
    Oren-Nayar rough diffuse (qualitative model; ``sigma = 0`` is Lambert), albedo RGB.
``sheen``
    The "Charlie" sheen distribution (Estevez & Kulla 2017) with the Neubelt-Pettineo visibility:
    the soft grazing glow of fabrics with fuzz fibres.
``specular``
    Anisotropic GGX microfacet lobes (Walter et al. 2007; Heitz 2014): roughness along and across
    an axis, height-correlated Smith masking-shadowing and Schlick's Fresnel.
``fibres``
    Thread / fibre scattering: a cylinder reflects light onto a cone about its axis
    (Kajiya & Kay 1989; Marschner et al. 2003, lobe R). The half vector ``h`` of a cone reflection is
    perpendicular to the fibre tangent ``t``; the lobe is a Gaussian in the longitudinal angle
    ``asin(h . t)`` with width ``width_deg``, weighted by how much the reflecting side of the thread
    faces up out of the cloth (``max(n_f . z, 0) ** visibility_exp``, ``n_f`` the fibre normal along
    ``h``). In a ``theta_i = theta_v`` subspace this is the anisotropic highlight: an anti-diagonal
    band whose position moves with the thread direction (Section 5, Fig. 5).

Directions follow SPEC.md: ``(sin t cos p, sin t sin p, cos t)`` with the azimuth counter-clockwise
from the tangent; the mirror direction of ``(theta, phi)`` is ``(theta, phi + 180)``. Values are plain
BRDF values (no cosine factor).

Parameters are a JSON-compatible dict (see `evaluate`), stored verbatim in the database index.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "direction",
    "evaluate",
    "diffuse_lobe",
    "sheen_lobe",
    "ggx_lobe",
    "fibre_lobe",
]

_EPS = 1e-12


def direction(theta: ArrayLike, phi: ArrayLike) -> NDArray:
    """Unit vectors ``(..., 3)`` of directions given in radians (local frame, z the normal)."""
    theta, phi = np.broadcast_arrays(np.asarray(theta, dtype=np.float64), np.asarray(phi, dtype=np.float64))
    s = np.sin(theta)
    return np.stack([s * np.cos(phi), s * np.sin(phi), np.cos(theta)], axis=-1)


def _rgb(x: Any) -> NDArray:
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    return np.broadcast_to(a, (3,)) if a.size == 1 else a


def _schlick(f0: NDArray, cos_d: NDArray) -> NDArray:
    m = (1.0 - np.clip(cos_d, 0.0, 1.0)) ** 5
    return f0 + (1.0 - f0) * m[..., None]


def diffuse_lobe(wi: NDArray, wv: NDArray, albedo: ArrayLike, sigma: float = 0.0) -> NDArray:
    """Oren-Nayar diffuse reflection ``(..., 3)`` (qualitative model, reciprocal).

    The azimuthal term ``B max(0, cos(phi_i - phi_v)) sin(alpha) tan(beta)`` is written with
    vectors as ``B max(0, wi.wv - cos_i cos_v) / max(cos_i, cos_v)``, exact at ``theta = 0``.
    """
    rho = _rgb(albedo)
    s2 = float(sigma) ** 2
    a = 1.0 - 0.5 * s2 / (s2 + 0.33)
    b = 0.45 * s2 / (s2 + 0.09)
    ci, cv = wi[..., 2], wv[..., 2]
    cross = np.maximum(np.einsum("...k,...k->...", wi, wv) - ci * cv, 0.0)
    shape = a + b * cross / np.maximum(np.maximum(ci, cv), _EPS)
    return (rho / np.pi) * shape[..., None]


def sheen_lobe(wi: NDArray, wv: NDArray, color: ArrayLike, roughness: float) -> NDArray:
    """Charlie sheen ``D(h) / (4 (cos_i + cos_v - cos_i cos_v))`` times ``color`` ``(..., 3)``.

    ``D(h) = (2 + 1/r) sin(theta_h)^(1/r) / (2 pi)`` (Estevez & Kulla 2017).
    """
    r = float(roughness)
    h = wi + wv
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), _EPS)
    sin_h = np.sqrt(np.maximum(1.0 - h[..., 2] ** 2, 0.0))
    d = (2.0 + 1.0 / r) * sin_h ** (1.0 / r) / (2.0 * np.pi)
    ci, cv = wi[..., 2], wv[..., 2]
    vis = 1.0 / (4.0 * np.maximum(ci + cv - ci * cv, _EPS))
    return _rgb(color) * (d * vis)[..., None]


def _axis_frame(axis_deg: float) -> tuple[NDArray, NDArray]:
    a = np.radians(float(axis_deg))
    return np.array([np.cos(a), np.sin(a), 0.0]), np.array([-np.sin(a), np.cos(a), 0.0])


def ggx_lobe(
    wi: NDArray, wv: NDArray, alpha: ArrayLike, axis_deg: float, f0: ArrayLike, scale: float = 1.0
) -> NDArray:
    """Anisotropic GGX microfacet reflection ``F D G / (4 cos_i cos_v)`` ``(..., 3)``.

    ``alpha = (alpha_x, alpha_y)`` are the roughnesses along the axis at ``axis_deg`` (in the
    specimen frame) and across it; ``f0`` is the RGB reflectance at normal incidence (Schlick);
    ``G`` is the height-correlated Smith term ``1 / (1 + Lambda_i + Lambda_v)`` (Heitz 2014).
    """
    ax, ay = (float(x) for x in np.broadcast_to(np.asarray(alpha, dtype=float), (2,)))
    ex, ey = _axis_frame(axis_deg)
    h = wi + wv
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), _EPS)
    hx, hy, hz = h @ ex, h @ ey, h[..., 2]
    denom = (hx / ax) ** 2 + (hy / ay) ** 2 + hz**2
    d = 1.0 / (np.pi * ax * ay * denom**2)

    def lam(w: NDArray) -> NDArray:
        wz2 = np.maximum(w[..., 2] ** 2, _EPS)
        t2 = ((ax * (w @ ex)) ** 2 + (ay * (w @ ey)) ** 2) / wz2
        return 0.5 * (np.sqrt(1.0 + t2) - 1.0)

    g = 1.0 / (1.0 + lam(wi) + lam(wv))
    ci, cv = wi[..., 2], wv[..., 2]
    cos_d = np.einsum("...k,...k->...", wi, h)
    f = _schlick(_rgb(f0), cos_d)
    return float(scale) * f * (d * g / (4.0 * np.maximum(ci * cv, _EPS)))[..., None]


def fibre_lobe(
    wi: NDArray,
    wv: NDArray,
    axis_deg: float,
    width_deg: float,
    color: ArrayLike,
    tilt_deg: float = 0.0,
    visibility_exp: float = 1.0,
) -> NDArray:
    """Cone reflection of threads along ``axis_deg`` (tilted ``tilt_deg`` out of the plane) ``(..., 3)``.

    ``color * N(asin(h.t); width) * max(n_f . z, 0)^q / (cos_i + cos_v)``, with ``N`` the unit-area
    Gaussian of the longitudinal angle of the half vector ``h`` from the fibre's normal plane
    (Marschner et al. 2003, lobe R), ``n_f`` the fibre normal nearest ``h`` and ``q`` the
    visibility exponent. Symmetric in ``wi`` and ``wv``; the ``1/(cos_i + cos_v)`` factor is the
    projected-area normalisation of a rough layer of threads.
    """
    a = np.radians(float(axis_deg))
    tau = np.radians(float(tilt_deg))
    t = np.array([np.cos(tau) * np.cos(a), np.cos(tau) * np.sin(a), np.sin(tau)])
    h = wi + wv
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), _EPS)
    s = np.clip(h @ t, -1.0, 1.0)
    gamma = np.arcsin(s)
    beta = np.radians(float(width_deg))
    m = np.exp(-0.5 * (gamma / beta) ** 2) / (np.sqrt(2.0 * np.pi) * beta)
    nz = (h[..., 2] - s * t[2]) / np.maximum(np.sqrt(np.maximum(1.0 - s * s, 0.0)), 1e-9)
    vis = np.maximum(nz, 0.0) ** float(visibility_exp)
    ci, cv = wi[..., 2], wv[..., 2]
    return _rgb(color) * (m * vis / np.maximum(ci + cv, _EPS))[..., None]


def evaluate(
    params: Mapping[str, Any],
    theta_i: ArrayLike,
    phi_i: ArrayLike,
    theta_v: ArrayLike,
    phi_v: ArrayLike,
    rotation_deg: float = 0.0,
) -> NDArray:
    """RGB BRDF values ``(..., 3)`` of a material at directions given in radians.

    Parameters
    ----------
    params
        ``{"diffuse": {"albedo": [r, g, b], "sigma": s}, "sheen": {"color": [...], "roughness": r}
        | None, "specular": [{"alpha": [ax, ay], "axis_deg": a, "f0": [...], "scale": k}, ...],
        "fibres": [{"axis_deg": a, "tilt_deg": t, "width_deg": w, "color": [...],
        "visibility_exp": q}, ...]}``; absent keys mean no such lobe.
    theta_i, phi_i, theta_v, phi_v
        Broadcastable angle arrays in radians (as `BRDFTable.from_function` passes them).
    rotation_deg
        Rotation of the specimen about its normal (counter-clockwise): the material frame is
        turned by this angle, so ``B_rot(phi_i, phi_v) = B(phi_i - rot, phi_v - rot)``
        (the convention of `BRDFTable.rotated`, Section 5).
    """
    rot = np.radians(float(rotation_deg))
    wi = direction(theta_i, np.asarray(phi_i, dtype=float) - rot)
    wv = direction(theta_v, np.asarray(phi_v, dtype=float) - rot)
    wi, wv = np.broadcast_arrays(wi, wv)
    out = np.zeros(wi.shape, dtype=np.float64)
    diffuse = params.get("diffuse")
    if diffuse:
        out += diffuse_lobe(wi, wv, diffuse["albedo"], diffuse.get("sigma", 0.0))
    sheen = params.get("sheen")
    if sheen:
        out += sheen_lobe(wi, wv, sheen["color"], sheen["roughness"])
    for lobe in params.get("specular") or ():
        out += ggx_lobe(wi, wv, lobe["alpha"], lobe.get("axis_deg", 0.0), lobe["f0"], lobe.get("scale", 1.0))
    for lobe in params.get("fibres") or ():
        out += fibre_lobe(
            wi, wv, lobe["axis_deg"], lobe["width_deg"], lobe["color"],
            lobe.get("tilt_deg", 0.0), lobe.get("visibility_exp", 1.0),
        )
    return out
