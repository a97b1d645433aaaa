"""Importance-sampling data built from a UTIA table (numpy, done once per table).

For every incident grid node ``(theta_i, phi_i)`` the outgoing hemisphere is parameterised by
``x = phi_v / (2 pi)`` and ``y = theta_v / (pi / 2)`` and the density is tabulated on the view
nodes as ``max(mean_rgb(f), 0) * cos(theta_v) * sin(theta_v)``: the BRDF of the table
(Filip & Vavra 2014, Section 3, the 6x48x6x48 grid) times the cosine foreshortening and the
solid-angle Jacobian of the ``(theta, phi)`` parameterisation. Mitsuba's
``MarginalContinuous2D2`` interpolates these node densities bilinearly inside a slice and
linearly across the two incident parameters, i.e. it samples the mixture of the bracketing
incident nodes' distributions weighted by the interpolation weights, and reports the matching
density.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from brdfval.data.grid import N_PHI, N_THETA

__all__ = [
    "sampling_density",
    "theta_param_values",
    "phi_param_values",
    "N_THETA_V_NODES",
    "N_PHI_NODES",
]

#: View elevation nodes of the density: 0, 15, ..., 75 and 90 degrees.
N_THETA_V_NODES = N_THETA + 1
#: Azimuth nodes including the periodic copy at 360 degrees.
N_PHI_NODES = N_PHI + 1


def theta_param_values() -> list[float]:
    """Incident elevation parameter nodes in radians (0, 15, ..., 75 degrees)."""
    return [float(x) for x in np.radians(np.arange(N_THETA) * 15.0)]


def phi_param_values() -> list[float]:
    """Incident azimuth parameter nodes in radians, 0 to 360 degrees inclusive (49 nodes)."""
    return [float(x) for x in np.radians(np.arange(N_PHI_NODES) * 7.5)]


def sampling_density(values: NDArray) -> NDArray:
    """Unnormalised sampling density per incident node, shape ``(6, 49, 7, 49)`` float32.

    Parameters
    ----------
    values
        Table values ``(3, 6, 48, 6, 48)`` (``[c][theta_i][phi_i][theta_v][phi_v]``).

    Returns
    -------
    ndarray
        ``density[ti, pi, tv, pv]`` for incident node ``(ti, pi)`` (``pi = 48`` repeats 0) and
        view node ``(tv, pv)`` with ``tv = 6`` the 90-degree node (density 0 there because of
        the cosine) and ``pv = 48`` repeating 0. A small floor (1e-3 of the mean) keeps every
        slice positive so that it can be normalised.
    """
    values = np.asarray(values, dtype=np.float64).reshape(3, N_THETA, N_PHI, N_THETA, N_PHI)
    f = np.clip(values.mean(axis=0), 0.0, None)  # (6, 48, 6, 48)
    theta_v = np.radians(np.arange(N_THETA_V_NODES) * 15.0)
    jac = np.cos(theta_v) * np.sin(theta_v)
    jac[-1] = 0.0
    dens = np.zeros((N_THETA, N_PHI_NODES, N_THETA_V_NODES, N_PHI_NODES))
    dens[:, :N_PHI, :N_THETA, :N_PHI] = f * jac[None, None, :N_THETA, None]
    dens[:, :, :, N_PHI] = dens[:, :, :, 0]
    dens[:, N_PHI] = dens[:, 0]
    mean = float(dens.mean())
    floor = 1e-3 * mean if mean > 0 else 1.0
    # The floor keeps the cos*sin shape so that the density still vanishes at 90 degrees.
    dens += floor * (jac[None, None, :, None] + 1e-3)
    return np.ascontiguousarray(dens, dtype=np.float32)
