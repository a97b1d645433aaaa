"""Evaluation of a BRDF table between grid nodes (the UTIA database reader's lookup).

Quadrilinear interpolation over the 16 neighbouring nodes in ``(theta_i, phi_i, theta_v,
phi_v)``, the azimuths wrapping; for elevations in (75, 90] degrees the [60, 75] bracket is
linearly extrapolated, and elevations above 90 degrees give 0 (SPEC, "Lookup between grid
nodes").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_PHI, N_THETA
from brdfval.data.table import BRDFTable

__all__ = ["evaluate", "evaluate_directions", "bracket_theta", "bracket_phi"]

_THETA_STEP = np.radians(15.0)
_PHI_STEP = 2.0 * np.pi / N_PHI


def bracket_theta(theta: ArrayLike) -> tuple[NDArray, NDArray]:
    """Lower node index and weight of the upper node for elevations in radians.

    Inside the grid the weight is in [0, 1]; beyond 75 degrees the last bracket is extrapolated
    (weight in (1, 2] up to 90 degrees).
    """
    t = np.asarray(theta, dtype=np.float64) / _THETA_STEP
    lower = np.clip(np.floor(t), 0, N_THETA - 2).astype(np.int64)
    return lower, t - lower


def bracket_phi(phi: ArrayLike) -> tuple[NDArray, NDArray]:
    """Lower node index and weight of the upper node for azimuths in radians (periodic)."""
    p = np.mod(np.asarray(phi, dtype=np.float64), 2.0 * np.pi) / _PHI_STEP
    lower = np.floor(p).astype(np.int64)
    weight = p - lower
    return lower % N_PHI, weight


def evaluate(
    table: BRDFTable | NDArray,
    theta_i: ArrayLike,
    phi_i: ArrayLike,
    theta_v: ArrayLike,
    phi_v: ArrayLike,
) -> NDArray:
    """RGB BRDF values ``(..., 3)`` at arbitrary directions given as angles in radians.

    Parameters
    ----------
    table
        A `BRDFTable` or its ``(3, 6, 48, 6, 48)`` values.
    theta_i, phi_i, theta_v, phi_v
        Broadcastable arrays of illumination and view elevation and azimuth (radians, azimuth
        counter-clockwise from the tangent).

    Returns
    -------
    ndarray
        Interpolated values; 0 where either elevation exceeds 90 degrees.
    """
    values = table.values if isinstance(table, BRDFTable) else np.asarray(table)
    theta_i, phi_i, theta_v, phi_v = np.broadcast_arrays(
        *(np.asarray(x, dtype=np.float64) for x in (theta_i, phi_i, theta_v, phi_v))
    )
    shape = theta_i.shape
    ti0, wti = bracket_theta(theta_i.ravel())
    pi0, wpi = bracket_phi(phi_i.ravel())
    tv0, wtv = bracket_theta(theta_v.ravel())
    pv0, wpv = bracket_phi(phi_v.ravel())
    result = np.zeros((ti0.size, 3))
    for a in (0, 1):
        w_a = wti if a else 1.0 - wti
        for b in (0, 1):
            w_b = wpi if b else 1.0 - wpi
            for c in (0, 1):
                w_c = wtv if c else 1.0 - wtv
                for d in (0, 1):
                    w_d = wpv if d else 1.0 - wpv
                    node = values[
                        :, ti0 + a, (pi0 + b) % N_PHI, tv0 + c, (pv0 + d) % N_PHI
                    ]
                    result += (w_a * w_b * w_c * w_d)[:, None] * node.T
    outside = (theta_i.ravel() > np.pi / 2) | (theta_v.ravel() > np.pi / 2)
    result[outside] = 0.0
    return result.reshape(*shape, 3)


def evaluate_directions(table: BRDFTable | NDArray, wi: ArrayLike, wo: ArrayLike) -> NDArray:
    """RGB values ``(n, 3)`` for unit vectors ``(n, 3)`` in the local shading frame.

    ``z`` is the normal and ``x`` the tangent from which azimuths are counted.
    """
    wi = np.asarray(wi, dtype=np.float64).reshape(-1, 3)
    wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)

    def angles(w: NDArray) -> tuple[NDArray, NDArray]:
        theta = np.arccos(np.clip(w[:, 2], -1.0, 1.0))
        phi = np.mod(np.arctan2(w[:, 1], w[:, 0]), 2.0 * np.pi)
        return theta, phi

    return evaluate(table, *angles(wi), *angles(wo))
