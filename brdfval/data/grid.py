"""The UTIA anisotropic BRDF angular grid.

Six elevations (0, 15, ..., 75 degrees) by 48 azimuths (0, 7.5, ..., 352.5 degrees), the same for
illumination and view (Filip & Vavra 2014, Section 3). Azimuths are absolute, counter-clockwise from
the tangent, and periodic. The elevation 0 is a single direction (the normal), so the grid holds
``1 + 5 * 48 = 241`` unique directions and, with reciprocity, ``241 * 242 / 2 = 29,161`` distinct
samples (Section 5, the ``n_s`` of the PSNR).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "N_THETA",
    "N_PHI",
    "N_DIRECTIONS",
    "N_UNIQUE_DIRECTIONS",
    "N_RECIPROCAL_SAMPLES",
    "THETA_STEP_DEG",
    "PHI_STEP_DEG",
    "THETAS_DEG",
    "PHIS_DEG",
    "TABLE_SHAPE",
    "direction_to_index",
    "index_to_direction",
    "unique_direction_id",
    "unique_directions",
    "canonical_positions",
    "reciprocal_positions",
    "reciprocal_sample_id",
    "flat_index",
]

N_THETA = 6
N_PHI = 48
N_DIRECTIONS = N_THETA * N_PHI
N_UNIQUE_DIRECTIONS = 1 + (N_THETA - 1) * N_PHI
N_RECIPROCAL_SAMPLES = N_UNIQUE_DIRECTIONS * (N_UNIQUE_DIRECTIONS + 1) // 2
THETA_STEP_DEG = 15.0
PHI_STEP_DEG = 360.0 / N_PHI
THETAS_DEG = np.arange(N_THETA) * THETA_STEP_DEG
PHIS_DEG = np.arange(N_PHI) * PHI_STEP_DEG
TABLE_SHAPE = (3, N_THETA, N_PHI, N_THETA, N_PHI)


def direction_to_index(theta_deg: ArrayLike, phi_deg: ArrayLike) -> tuple[NDArray, NDArray]:
    """Nearest grid node ``(theta_index, phi_index)`` of directions given in degrees.

    The azimuth wraps (352.5 + 7.5 is index 0); at elevation 0 the azimuth index is 0.
    Elevations beyond the grid (above 75 degrees) raise, as no node represents them.
    """
    theta = np.asarray(theta_deg, dtype=float)
    phi = np.asarray(phi_deg, dtype=float)
    # written so that NaN fails too; 82.5 itself would round (half to even) to a 7th row
    outside = ~((theta >= -1e-9) & (theta < THETAS_DEG[-1] + THETA_STEP_DEG / 2))
    if np.any(outside):
        raise ValueError(f"elevation {float(np.ravel(theta[outside])[0])} deg is outside the grid [0, 82.5)")
    if not np.all(np.isfinite(phi)):
        raise ValueError(f"azimuth {float(np.ravel(phi[~np.isfinite(phi)])[0])} deg is not a finite angle")
    ti = np.rint(theta / THETA_STEP_DEG).astype(np.int64)
    pi = np.rint(np.mod(phi, 360.0) / PHI_STEP_DEG).astype(np.int64) % N_PHI
    pi = np.where(ti == 0, 0, pi)
    return ti, pi


def index_to_direction(ti: ArrayLike, pi: ArrayLike) -> tuple[NDArray, NDArray]:
    """Elevation and azimuth in degrees of grid nodes."""
    return np.asarray(ti) * THETA_STEP_DEG, (np.asarray(pi) % N_PHI) * PHI_STEP_DEG


def unique_direction_id(ti: ArrayLike, pi: ArrayLike) -> NDArray:
    """Index in ``[0, 241)`` of the unique direction of each node (every azimuth at theta 0 is 0)."""
    ti = np.asarray(ti, dtype=np.int64)
    pi = np.asarray(pi, dtype=np.int64) % N_PHI
    return np.where(ti == 0, 0, 1 + (ti - 1) * N_PHI + pi)


def unique_directions() -> tuple[NDArray, NDArray]:
    """The 241 unique directions as ``(theta_index, phi_index)`` arrays, in id order."""
    ti = np.concatenate([[0], np.repeat(np.arange(1, N_THETA), N_PHI)])
    pi = np.concatenate([[0], np.tile(np.arange(N_PHI), N_THETA - 1)])
    return ti, pi


def canonical_positions(positions: ArrayLike) -> NDArray:
    """Canonical form of sample positions ``(ti, pi, tv, pv)``, shape ``(n, 4)``.

    The azimuth of an elevation-0 direction becomes 0 and, by reciprocity, the pair is ordered so
    that the illumination direction has the smaller unique-direction id. Two positions that are the
    same reciprocal sample have the same canonical form.
    """
    p = np.array(positions, dtype=np.int64).reshape(-1, 4)
    if p.size and (
        np.any(p[:, [0, 2]] < 0) or np.any(p[:, [0, 2]] >= N_THETA)
        or np.any(p[:, [1, 3]] < 0) or np.any(p[:, [1, 3]] >= N_PHI)
    ):
        bad = p[np.any((p < 0) | (p >= [N_THETA, N_PHI, N_THETA, N_PHI]), axis=1)][0]
        raise ValueError(f"sample position {tuple(int(x) for x in bad)} is outside the 6x48x6x48 grid")
    p[:, 1] = np.where(p[:, 0] == 0, 0, p[:, 1])
    p[:, 3] = np.where(p[:, 2] == 0, 0, p[:, 3])
    ui = unique_direction_id(p[:, 0], p[:, 1])
    uv = unique_direction_id(p[:, 2], p[:, 3])
    swap = ui > uv
    p[swap] = p[swap][:, [2, 3, 0, 1]]
    return p


def reciprocal_sample_id(positions: ArrayLike) -> NDArray:
    """Index in ``[0, 29161)`` of the reciprocal sample each position belongs to."""
    p = canonical_positions(positions)
    u = unique_direction_id(p[:, 0], p[:, 1])
    w = unique_direction_id(p[:, 2], p[:, 3])
    n = N_UNIQUE_DIRECTIONS
    return u * n - u * (u - 1) // 2 + (w - u)


def reciprocal_positions() -> NDArray:
    """The ``n_s = 29,161`` reciprocal samples as canonical positions, shape ``(29161, 4)``.

    Ordered by ``reciprocal_sample_id``: pairs ``(u, w)`` of unique directions with ``u <= w``.
    """
    ti, pi = unique_directions()
    u, w = np.triu_indices(N_UNIQUE_DIRECTIONS)
    return np.stack([ti[u], pi[u], ti[w], pi[w]], axis=1).astype(np.int64)


def flat_index(c: ArrayLike, ti: ArrayLike, pi: ArrayLike, tv: ArrayLike, pv: ArrayLike) -> NDArray:
    """Flat index into a UTIA ``.bin`` file: ``c*82944 + 288*(48*ti + pi) + 48*tv + pv``."""
    c, ti, pi, tv, pv = (np.asarray(x, dtype=np.int64) for x in (c, ti, pi, tv, pv))
    return c * N_DIRECTIONS**2 + N_DIRECTIONS * (N_PHI * ti + pi) + N_PHI * tv + pv
