"""From calibrated samples to a UTIA table: reciprocity, resampling and reconstruction.

Section 3 of the paper: reciprocity enforced after measurement. Samples measured at both
``(i, v)`` and ``(v, i)`` are averaged. Then:

- all 29,161 reciprocal grid samples measured: the table is filled directly;
- some grid samples: reconstructed with `brdfval.reconstruction.reconstruct` (periodic
  thin-plate splines, Section 6), the same reconstruction the offline experiments use;
- the 81 x 81 raw directions: each elevation pair's regular azimuth lattice is interpolated
  bilinearly (periodic) onto the 48 x 48 grid (the paper's own resampling also interpolated
  highlights; this one does not).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_PHI, N_RECIPROCAL_SAMPLES, N_THETA, canonical_positions, reciprocal_sample_id
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError

__all__ = ["enforce_reciprocity", "table_from_grid_samples", "table_from_bonn", "BONN_AZIMUTHS"]

BONN_AZIMUTHS = (1, 6, 12, 18, 20, 24)


def enforce_reciprocity(directions_deg: ArrayLike, values: ArrayLike) -> tuple[NDArray, NDArray]:
    """Average the values of each direction pair measured both ways; returns unique pairs and means.

    Pairs are keyed on directions rounded to 0.001 deg, the one with the smaller
    ``(theta, phi)`` first; elevation-0 azimuths are ignored (one direction).
    """
    d = np.asarray(directions_deg, dtype=np.float64).reshape(-1, 4).copy()
    v = np.asarray(values, dtype=np.float64).reshape(-1, 3)
    d[:, 1] = np.where(d[:, 0] < 1e-9, 0.0, np.mod(d[:, 1], 360.0))
    d[:, 3] = np.where(d[:, 2] < 1e-9, 0.0, np.mod(d[:, 3], 360.0))
    q = np.rint(d * 1000).astype(np.int64)
    swap = (q[:, 0] > q[:, 2]) | ((q[:, 0] == q[:, 2]) & (q[:, 1] > q[:, 3]))
    q[swap] = q[swap][:, [2, 3, 0, 1]]
    keys, inverse = np.unique(q, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    sums = np.zeros((len(keys), 3))
    np.add.at(sums, inverse, v)
    counts = np.bincount(inverse, minlength=len(keys))
    return keys / 1000.0, sums / counts[:, None]


def table_from_grid_samples(positions: ArrayLike, values: ArrayLike, name: str = "captured") -> BRDFTable:
    """Table from values at grid positions: filled directly when complete, else reconstructed."""
    p = canonical_positions(positions)
    v = np.asarray(values, dtype=np.float64).reshape(-1, 3)
    ids = reciprocal_sample_id(p)
    if len(np.unique(ids)) == N_RECIPROCAL_SAMPLES:
        sums = np.zeros((N_RECIPROCAL_SAMPLES, 3))
        np.add.at(sums, ids, v)
        per_id = sums / np.bincount(ids, minlength=N_RECIPROCAL_SAMPLES)[:, None]
        grids = np.meshgrid(
            np.arange(N_THETA), np.arange(N_PHI), np.arange(N_THETA), np.arange(N_PHI), indexing="ij"
        )
        every = np.stack([g.ravel() for g in grids], axis=1)
        full = per_id[reciprocal_sample_id(every)].T.reshape(3, N_THETA, N_PHI, N_THETA, N_PHI)
        return BRDFTable(full, name=name, metadata={"assembled": "complete grid"})
    try:
        from brdfval.reconstruction import reconstruct
    except ImportError as exc:  # pragma: no cover - the reconstruction module ships with brdfval
        raise BRDFValueError("sparse captures need brdfval.reconstruction, which is not installed") from exc
    table = reconstruct(p, v, name=name)
    table.metadata["assembled"] = f"reconstructed from {len(np.unique(ids))} samples"
    return table


def table_from_bonn(directions_deg: ArrayLike, values: ArrayLike, name: str = "captured") -> BRDFTable:
    """Table from the 81 x 81 raw directions, resampled onto the UTIA grid (periodic bilinear)."""
    keys, means = enforce_reciprocity(directions_deg, values)
    lookup = {tuple(np.rint(k * 1000).astype(np.int64)): m for k, m in zip(keys, means, strict=True)}
    rings = [np.array([360.0 * j / n for j in range(n)]) for n in BONN_AZIMUTHS]
    out = np.zeros((3, N_THETA, N_PHI, N_THETA, N_PHI))
    target = np.arange(N_PHI) * 360.0 / N_PHI
    for ti in range(N_THETA):
        for tv in range(N_THETA):
            ni, nv = len(rings[ti]), len(rings[tv])
            lattice = np.empty((ni, nv, 3))
            for a, pi in enumerate(rings[ti]):
                for b, pv in enumerate(rings[tv]):
                    d = np.array([15.0 * ti, pi, 15.0 * tv, pv])
                    q = np.rint(d * 1000).astype(np.int64)
                    if (q[0], q[1]) > (q[2], q[3]):
                        q = q[[2, 3, 0, 1]]
                    try:
                        lattice[a, b] = lookup[tuple(int(x) for x in q)]
                    except KeyError as exc:
                        raise BRDFValueError(f"81 x 81 capture lacks direction pair {tuple(d)}") from exc
            fi = target / (360.0 / ni)
            fv = target / (360.0 / nv)
            i0, wi = np.floor(fi).astype(int) % ni, fi - np.floor(fi)
            v0, wv = np.floor(fv).astype(int) % nv, fv - np.floor(fv)
            i1, v1 = (i0 + 1) % ni, (v0 + 1) % nv
            block = (1 - wi)[:, None, None] * (
                (1 - wv)[None, :, None] * lattice[i0][:, v0] + wv[None, :, None] * lattice[i0][:, v1]
            ) + wi[:, None, None] * (
                (1 - wv)[None, :, None] * lattice[i1][:, v0] + wv[None, :, None] * lattice[i1][:, v1]
            )
            out[:, ti, :, tv, :] = np.moveaxis(block, -1, 0)
    table = BRDFTable(out, name=name, metadata={"assembled": "81x81 resampled (periodic bilinear)"})
    return table.reciprocal()
