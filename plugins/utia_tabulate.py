"""Tabulating any Mitsuba BSDF on the UTIA grid.

The BRDF is evaluated at the 6x48x6x48 node directions of Filip & Vavra 2014, Section 3
(``si.wi`` the illumination node, ``wo`` the view node, both in the local frame) and Mitsuba's
cosine factor is divided out, giving plain BRDF values as the UTIA format stores them (SPEC,
"The UTIA anisotropic BRDF table"). One vectorised call evaluates all 82,944 direction pairs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from brdfval.data.grid import N_PHI, N_THETA, TABLE_SHAPE
from brdfval.data.table import BRDFTable

__all__ = ["tabulate_bsdf", "grid_directions"]


def grid_directions() -> np.ndarray:
    """Unit vectors of the 288 grid directions, shape ``(6, 48, 3)`` (``[theta][phi]``)."""
    theta = np.radians(np.arange(N_THETA) * 15.0)[:, None]
    phi = np.radians(np.arange(N_PHI) * 7.5)[None, :]
    return np.stack(
        np.broadcast_arrays(np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)),
        axis=-1,
    )


def tabulate_bsdf(bsdf: Any, name: str = "tabulated", **metadata: Any) -> BRDFTable:
    """The BRDF table of a Mitsuba BSDF (its ``eval`` divided by ``cos(theta_v)``).

    Parameters
    ----------
    bsdf
        A loaded Mitsuba BSDF (``mi.load_dict({"type": "roughconductor", ...})``) of a JIT
        variant.
    name, metadata
        Stored in the returned table.

    Returns
    -------
    BRDFTable
        ``values[c, ti, pi, tv, pv] = eval(wi=node(ti, pi), wo=node(tv, pv)) / cos(theta_v)``.
        At ``theta_v = 0`` the cosine is 1, so no division by zero arises.
    """
    import drjit as dr
    import mitsuba as mi

    dirs = grid_directions().reshape(-1, 3)
    n = dirs.shape[0]
    wi = np.repeat(dirs, n, axis=0)  # illumination index varies slowest
    wo = np.tile(dirs, (n, 1))
    si = dr.zeros(mi.SurfaceInteraction3f, n * n)
    si.wi = mi.Vector3f(wi.T.astype(np.float32))
    si.n = mi.Normal3f(0.0, 0.0, 1.0)
    si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
    si.uv = mi.Point2f(0.5, 0.5)
    value = bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(wo.T.astype(np.float32)))
    rgb = np.array(value, dtype=np.float64).reshape(3, -1) / wo[:, 2][None, :]
    values = rgb.reshape(TABLE_SHAPE)
    metadata.setdefault("source", f"Mitsuba BSDF {bsdf.class_name()} tabulated on the UTIA grid")
    return BRDFTable(values, name=name, metadata=metadata)
