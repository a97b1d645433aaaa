"""Reconstruction of a full BRDF table from sparse samples (Filip & Vavra 2014, Sections 5-6).

Each of the 21 reciprocal-distinct azimuthal subspaces (`brdfval.reconstruction.subspaces`) is
interpolated independently by the periodic thin-plate spline of `brdfval.reconstruction.tps`, all
three channels from one factorisation; the full ``(3, 6, 48, 6, 48)`` table is then assembled by
reciprocity (subspace ``(tv, ti)`` is the transpose of ``(ti, tv)``; a diagonal subspace is its own
mirror image) and by the elevation-0 rule (the 48 azimuth copies of the normal are one value).

Subspaces with few samples
--------------------------
The periodic spline has only the constants as null space, so it is well defined from a single
sample: **1 sample** gives a constant subspace, **2 or more** the smoothest periodic surface
through them (for ``n = 2`` a symmetric bump between the two). A subspace with **no sample** has
nothing to interpolate; it is filled with a constant: the per-channel mean of the reconstructed
values of the nearest subspaces that do hold samples (distance ``|ti - ti'| + |tv - tv'|`` between
elevation pairs, with ``ti <= tv``; equidistant subspaces averaged). A set of positions with no
sample at all is an error.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_sample_id
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.reconstruction.subspaces import _id_to_location, assemble_table, subspaces
from brdfval.reconstruction.tps import reconstruct_subspace

__all__ = ["reconstruct", "reconstruct_samples", "reconstruct_pattern", "merge_duplicates"]


def _integers(array: ArrayLike, what: str) -> NDArray:
    """``array`` as int64, refusing bools, strings and non-integral or non-finite numbers: a
    position 1.7 is no grid node, and truncating it would reconstruct from another sample."""
    a = np.asarray(array)
    if a.size == 0:
        return a.astype(np.int64)
    if a.dtype == bool or not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise BRDFValueError(f"{what} must be integers, got an array of {a.dtype}")
    if np.issubdtype(a.dtype, np.floating):
        bad = ~(np.isfinite(a) & (a == np.round(a)))
        if bad.any():
            first = np.ravel(a[bad])[0]
            raise BRDFValueError(f"{what} must be integers, got {int(bad.sum())} non-integral value(s), "
                                 f"first {first!r}")
    return a.astype(np.int64)


def _check_smoothing(smoothing: float) -> float:
    if isinstance(smoothing, bool) or not isinstance(smoothing, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(smoothing) and smoothing >= 0):
        raise BRDFValueError(f"smoothing must be a finite number >= 0 (0: exact), got {smoothing!r}")
    return float(smoothing)


def merge_duplicates(positions: ArrayLike, values: ArrayLike) -> tuple[NDArray, NDArray]:
    """Reciprocal-sample ids and values of samples, a sample given twice (directly or as its
    reciprocal twin) replaced by the mean of its values.

    ``positions`` is ``(n, 4)`` integers ``(ti, pi, tv, pv)``, ``values`` ``(n,)`` or ``(n, C)``
    finite numbers; anything else is refused (`BRDFValueError`) rather than reshaped or truncated.
    Returns ``(ids (k,), values (k, C))`` with ids ascending.
    """
    p = _integers(positions, "sample positions")
    if p.size == 0:
        p = p.reshape(0, 4)
    if p.ndim != 2 or p.shape[1] != 4:
        raise BRDFValueError(f"sample positions must be an (n, 4) array of (ti, pi, tv, pv), got shape "
                             f"{p.shape}")
    v = np.asarray(values)
    if v.dtype == bool or not (np.issubdtype(v.dtype, np.integer) or np.issubdtype(v.dtype, np.floating)):
        raise BRDFValueError(f"sample values must be numbers, got an array of {v.dtype}")
    v = v.astype(np.float64)
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2:
        raise BRDFValueError(f"sample values must be an (n, C) array (RGB: (n, 3)), got shape {v.shape}")
    if len(p) != len(v):
        raise BRDFValueError(f"{len(p)} sample positions but {len(v)} sample values")
    if not np.all(np.isfinite(v)):
        raise BRDFValueError(f"sample values hold {int((~np.isfinite(v)).sum())} non-finite entries")
    try:
        ids = reciprocal_sample_id(p)
    except ValueError as exc:
        raise BRDFValueError(str(exc)) from exc
    uniq, inverse, counts = np.unique(ids, return_inverse=True, return_counts=True)
    sums = np.zeros((len(uniq), v.shape[1]))
    np.add.at(sums, inverse, v)
    return uniq, sums / counts[:, None]


def reconstruct_samples(
    ids: ArrayLike,
    values: ArrayLike,
    *,
    smoothing: float = 0.0,
    _periodic: bool = True,
    _mirror: bool = True,
) -> NDArray:
    """Reconstructed values at all 29,161 reciprocal samples from values at distinct sample ids.

    Parameters
    ----------
    ids
        ``(n,)`` distinct reciprocal-sample ids (`brdfval.data.grid.reciprocal_sample_id`).
    values
        ``(n, C)`` values; every column is reconstructed (one factorisation per subspace).
    smoothing
        Spline ridge (`brdfval.reconstruction.tps.reconstruct_subspace`); 0 interpolates exactly.

    Returns
    -------
    NDArray
        ``(29161, C)``, indexed by reciprocal-sample id. Empty subspaces are filled as the module
        docstring describes.
    """
    ids = _integers(ids, "reciprocal-sample ids").ravel()
    smoothing = _check_smoothing(smoothing)
    if len(ids) == 0:
        raise BRDFValueError("cannot reconstruct a BRDF from zero samples")
    if ids.min() < 0 or ids.max() >= N_RECIPROCAL_SAMPLES:
        raise BRDFValueError(f"reciprocal-sample ids must be in 0..{N_RECIPROCAL_SAMPLES - 1}, got "
                             f"{int(ids.min() if ids.min() < 0 else ids.max())}")
    if len(np.unique(ids)) != len(ids):
        raise BRDFValueError("reciprocal-sample ids must be distinct (merge_duplicates averages repeated "
                             "samples)")
    y = np.asarray(values, dtype=np.float64)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or len(y) != len(ids):
        raise BRDFValueError(f"{len(ids)} reciprocal-sample ids need ({len(ids)}, C) values, got shape "
                             f"{y.shape}")
    if not np.all(np.isfinite(y)):
        raise BRDFValueError(f"sample values hold {int((~np.isfinite(y)).sum())} non-finite entries")
    sub_of, node_of = _id_to_location()
    sub, node = sub_of[ids], node_of[ids]
    out = np.zeros((N_RECIPROCAL_SAMPLES, y.shape[1]))
    empty = []
    for s in subspaces():
        sel = sub == s.index
        if not sel.any():
            empty.append(s)
            continue
        out[s.sample_ids] = reconstruct_subspace(
            s.kind, node[sel], y[sel], smoothing=smoothing, periodic=_periodic, mirror=_mirror
        )
    filled = [s for s in subspaces() if s not in empty]
    for s in empty:
        dist = np.array([abs(s.ti - f.ti) + abs(s.tv - f.tv) for f in filled])
        near = [f for f, d in zip(filled, dist, strict=True) if d == dist.min()]
        means = np.stack([out[f.sample_ids].mean(axis=0) for f in near])
        out[s.sample_ids] = means.mean(axis=0)
    return out


def reconstruct(
    positions: ArrayLike,
    values: ArrayLike,
    *,
    smoothing: float = 0.0,
    name: str = "reconstructed",
    _periodic: bool = True,
    _mirror: bool = True,
) -> BRDFTable:
    """Full BRDF table reconstructed from RGB values at sparse grid positions.

    Thin-plate splines on the periodic azimuthal subspaces (Section 6), honouring periodic
    azimuths, the single elevation-0 direction and reciprocity (see the module docstring for
    subspaces with few or no samples).

    Parameters
    ----------
    positions
        ``(n, 4)`` integer grid positions ``(ti, pi, tv, pv)``, in either reciprocal order; a
        position given twice (or with its twin) counts once with the mean of its values.
    values
        ``(n, 3)`` RGB values at those positions.
    smoothing
        Spline ridge, a finite number >= 0; 0 (default) reproduces the samples exactly.
    name
        Name of the returned table.

    Returns
    -------
    BRDFTable
        Reciprocal, elevation-0-consistent table, equal to ``values`` at ``positions``.

    Examples
    --------
    >>> import numpy as np
    >>> from brdfval.data.database import synthesize_material
    >>> from brdfval.sampling import uniform_pattern
    >>> truth = synthesize_material("m076_fabric111")
    >>> pattern = uniform_pattern(466)                  # equal density (no database given)
    >>> table = reconstruct(pattern.positions, truth.at(pattern.positions))
    >>> table.metadata["reconstructed_from"]
    466
    >>> bool(np.allclose(table.at(pattern.positions), truth.at(pattern.positions)))   # exact there
    True
    """
    smoothing = _check_smoothing(smoothing)
    ids, y = merge_duplicates(positions, values)
    if y.shape[1] != 3:
        raise BRDFValueError(f"reconstruct needs RGB values of shape (n, 3), got (n, {y.shape[1]})")
    per_sample = reconstruct_samples(ids, y, smoothing=smoothing, _periodic=_periodic, _mirror=_mirror)
    return BRDFTable(assemble_table(per_sample), name=name, metadata={"reconstructed_from": int(len(ids))})


def reconstruct_pattern(table: BRDFTable, pattern, *, smoothing: float = 0.0) -> BRDFTable:
    """Reconstruction of ``table`` from its own values at a `SamplingPattern`'s positions."""
    positions = np.asarray(pattern.positions if hasattr(pattern, "positions") else pattern)
    out = reconstruct(positions, table.at(positions), smoothing=smoothing, name=f"{table.name}_reconstructed")
    out.metadata.update({"source": table.name, "pattern_method": getattr(pattern, "method", None)})
    return out
