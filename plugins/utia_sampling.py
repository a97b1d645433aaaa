"""Importance-sampling tables built from a UTIA table (numpy, done once per table).

For every incident grid node ``(theta_i, phi_i)`` of the 6x48 grid (Filip & Vavra 2014,
Section 3) the sampling density over outgoing directions is built from the node's slice of the
table: ``g = max(mean_rgb(f), 0)`` at the view nodes (the 90-degree row extrapolated from 60 and
75 degrees as the lookup does) plus a small floor, interpolated bilinearly in
``(u, phi) = (sin^2 theta_v, phi_v)`` inside each of the 6x48 cells between view nodes
(elevation cells [0, 15], ..., [75, 90] degrees). Because ``du dphi = 2 cos(theta) dw``, the
density in solid angle is ``g(u, phi) cos(theta_v) / T`` with ``T = integral g du dphi / 2``
(``T`` estimates the node's albedo ``integral f cos dw``). It is continuous, shaped like
``f cos``, and sampled by choosing a cell from its discrete CDF (cell weight ``mean of the
corners x dphi du / 2``) and then a point with ``mitsuba.warp.square_to_bilinear``.

The plugin mixes the four incident nodes bracketing ``wi`` with probabilities proportional to
their bilinear interpolation weight ``w_k`` times ``T_k``, so the mixture density is
``cos(theta_v) sum_k w_k g_k / sum_k w_k T_k``: the interpolated BRDF shape.

Mitsuba's ``MarginalContinuous2D2`` (bilinear, parameter-interpolated) fits this too, but its
sampling was measured at about 5x the cost of a table lookup, which broke the render-time target;
the per-node discrete CDFs here are searched with ``drjit.binary_search`` instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from brdfval.data.grid import N_PHI, N_THETA

__all__ = ["SamplingTables", "sampling_tables", "N_CELLS", "N_GRID_ROWS", "THETA_EDGES"]

#: Cells per incident node: 6 elevation cells (the last [75, 90]) x 48 azimuth cells.
N_CELLS = N_THETA * N_PHI
#: View elevation rows of the density grid: 0, 15, ..., 90 degrees.
N_GRID_ROWS = N_THETA + 1
#: Elevation cell edges in radians: 0, 15, ..., 90 degrees.
THETA_EDGES = np.radians(np.arange(N_THETA + 1) * 15.0)


@dataclass(frozen=True)
class SamplingTables:
    """Per-incident-node sampling data, flattened for ``dr.gather``.

    Attributes
    ----------
    density
        ``(288 * 7 * 48,)`` float32 node values ``g`` at ``n * 336 + 48 * tv + pv`` for
        incident node ``n = 48 * ti + pi`` and view row ``tv`` (0..6, 6 = 90 degrees).
    cdf
        ``(288 * 288,)`` float32 inclusive cumulative cell probabilities at
        ``n * 288 + 48 * tcell + pcell`` (the last entry of each node is 1).
    total
        ``(288,)`` float32 ``T_n = integral g du dphi / 2``.
    """

    density: NDArray
    cdf: NDArray
    total: NDArray


def sampling_tables(values: NDArray) -> SamplingTables:
    """Sampling tables of a table ``(3, 6, 48, 6, 48)`` (see the module docstring).

    The floor (1e-4 of the mean node value) keeps every node's distribution proper, so a table
    with an all-zero slice is still sampled; the cosine lobe of the plugin's mixture covers
    every direction anyway.
    """
    values = np.asarray(values, dtype=np.float64).reshape(3, N_THETA, N_PHI, N_THETA, N_PHI)
    f = values.mean(axis=0)  # (ti, pi, tv, pv)
    extra = np.clip(2.0 * f[:, :, -1] - f[:, :, -2], 0.0, None)  # the 90-degree view row
    g = np.concatenate([np.clip(f, 0.0, None), extra[:, :, None, :]], axis=2)  # (6, 48, 7, 48)
    mean = float(g.mean())
    g = g + (1e-4 * mean if mean > 0 else 1.0)
    g_next = np.roll(g, -1, axis=3)
    corners = 0.25 * (g[:, :, :-1] + g[:, :, 1:] + g_next[:, :, :-1] + g_next[:, :, 1:])
    u = np.sin(THETA_EDGES) ** 2
    half_area = 0.5 * (2.0 * np.pi / N_PHI) * (u[1:] - u[:-1])  # dphi du / 2 per elevation cell
    weight = (corners * half_area[None, None, :, None]).reshape(N_THETA * N_PHI, N_CELLS)
    total = weight.sum(axis=1)
    cdf = np.cumsum(weight / total[:, None], axis=1)
    cdf[:, -1] = 1.0
    return SamplingTables(
        density=np.ascontiguousarray(g, dtype=np.float32).ravel(),
        cdf=np.ascontiguousarray(cdf, dtype=np.float32).ravel(),
        total=np.ascontiguousarray(total, dtype=np.float32),
    )
