"""Tabulating any Mitsuba BSDF on the UTIA grid.

Each node pair is evaluated with ``si.wi`` the illumination direction ``i`` and ``wo`` the view
``v`` in the local shading frame, and Mitsuba's cosine factor is divided out, giving plain BRDF
values as the UTIA format stores them (Filip & Vavra 2014, Section 3; SPEC, "The UTIA anisotropic
BRDF table"). A direction ``(theta, phi)`` is ``(sin theta cos phi, sin theta sin phi, cos
theta)``; ``theta = 0`` is exactly ``(+0, +0, 1)`` for every azimuth, because Mitsuba plugins
that take ``atan2(y, x)`` at the pole would otherwise see azimuth 0 or 180 degrees depending on
the signs of zeros.

In vectorised variants (``llvm_*``, ``cuda_*``) one ``eval`` call covers all 82,944 node pairs;
in ``scalar_rgb`` the 241 x 241 pairs of unique directions are evaluated one by one and copied to
the duplicate ``theta = 0`` nodes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from brdfval.data.grid import (
    N_DIRECTIONS,
    N_PHI,
    N_THETA,
    PHIS_DEG,
    TABLE_SHAPE,
    THETAS_DEG,
    unique_direction_id,
    unique_directions,
)
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.mitsuba_env import import_mitsuba, is_rgb_variant

__all__ = ["grid_directions", "tabulate_bsdf"]


def grid_directions() -> NDArray:
    """Local unit vectors of the 288 grid directions, ``(288, 3)``, row ``48 * ti + pi``.

    ``(sin theta cos phi, sin theta sin phi, cos theta)``; ``theta = 0`` rows are exactly
    ``(0, 0, 1)``.
    """
    theta = np.radians(np.repeat(THETAS_DEG, N_PHI))
    phi = np.radians(np.tile(PHIS_DEG, N_THETA))
    d = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1)
    d[theta == 0] = (0.0, 0.0, 1.0)
    return d


def _is_vectorised(variant: str) -> bool:
    return variant.startswith(("llvm", "cuda"))


def _interaction(mi: Any, dr: Any, n: int) -> Any:
    """A surface interaction of width ``n`` at the centre of a flat patch (textures look up uv 0.5)."""
    si = dr.zeros(mi.SurfaceInteraction3f, n) if n > 1 else dr.zeros(mi.SurfaceInteraction3f)
    si.n = mi.Normal3f(0.0, 0.0, 1.0)
    si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
    si.uv = mi.Point2f(0.5, 0.5)
    return si


def tabulate_bsdf(
    bsdf: Any,
    name: str = "unnamed",
    progress: bool = True,
    **metadata: Any,
) -> BRDFTable:
    """Evaluate a Mitsuba BSDF at every UTIA grid node: ``B(i, v) = eval(wi=i, wo=v) / cos(theta_v)``.

    Parameters
    ----------
    bsdf
        A loaded Mitsuba BSDF (for example ``mi.load_dict({"type": "measured", ...})``), in an
        RGB variant.
    name, metadata
        Of the returned table.
    progress
        Show a progress bar in scalar variants (vectorised variants make one call).

    Notes
    -----
    Angles and the ``wi``/``wo`` roles are those of the module notes. Values below the float32
    resolution of ``eval`` are left as they are (no clamping).
    """
    mi = import_mitsuba()
    import drjit as dr

    variant = mi.variant()
    if not is_rgb_variant(variant):
        raise BRDFValueError(f"tabulating a BSDF needs an unpolarized RGB Mitsuba variant, the active one is "
                             f"{variant!r}")
    dirs = grid_directions()
    ctx = mi.BSDFContext()
    if _is_vectorised(variant):
        wi = np.repeat(dirs, N_DIRECTIONS, axis=0)  # illumination: outer index (ti, pi)
        wv = np.tile(dirs, (N_DIRECTIONS, 1))  # view: inner index (tv, pv)
        si = _interaction(mi, dr, wi.shape[0])
        si.wi = mi.Vector3f(wi.T.astype(np.float32))
        value = bsdf.eval(ctx, si, mi.Vector3f(wv.T.astype(np.float32)))
        rgb = np.asarray(value, dtype=np.float64).reshape(3, -1) / wv[:, 2]
    else:
        from tqdm.auto import tqdm

        ti, pi = unique_directions()
        ud = dirs[N_PHI * ti + pi]
        n = len(ud)
        unique_rgb = np.empty((3, n, n))
        si = _interaction(mi, dr, 1)
        with tqdm(total=n * n, desc=f"tabulating {name}", unit="pair", disable=not progress) as bar:
            for a in range(n):
                si.wi = mi.Vector3f(*ud[a])
                for b in range(n):
                    unique_rgb[:, a, b] = np.asarray(bsdf.eval(ctx, si, mi.Vector3f(*ud[b])), float).ravel()
                bar.update(n)
        uid = unique_direction_id(np.repeat(np.arange(N_THETA), N_PHI), np.tile(np.arange(N_PHI), N_THETA))
        rgb = unique_rgb[:, uid[:, None], uid[None, :]].reshape(3, -1) / np.tile(dirs[:, 2], N_DIRECTIONS)
    values = rgb.reshape(TABLE_SHAPE)
    metadata.setdefault("mitsuba_variant", variant)
    return BRDFTable(values, name=name, metadata=metadata)
