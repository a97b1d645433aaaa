"""Anisotropy-axis alignment of BRDF tables to a template (Filip & Vavra 2014, Section 5).

A rotation of the specimen about its normal by ``s`` azimuth steps is the circular shift of every
azimuthal subspace along its diagonal, ``B'(phi_i, phi_v) = B(phi_i - s, phi_v - s)``
(`BRDFTable.rotated`). The shift of a query table ``B`` relative to a template ``T`` is the one
that minimises the L1 difference of their subspaces (Section 5, equation for ``s-hat``)::

    s_hat = argmin_{s = 0..pi} sum_{phi_i, phi_v} | T(phi_i, phi_v) - B(phi_i + s, phi_v + s) |

searched over the 24 grid steps of half a turn: a rotation by pi maps the anisotropic highlights
onto themselves, so the shift is defined modulo 24 steps.

Conventions
-----------
``estimate_shift(table, template)`` returns the ``s`` (``0..23``) for which ``table`` looks like
``template.rotated(s)``: the query specimen's rotation relative to the template, in steps of 7.5
degrees. `align` undoes it, ``table.rotated(-s)``.

Deviations from the paper, both measured (``benchmarks/RESULTS.md``, "Preprocessing:
alignment"):

* Tables are on relative, uncalibrated scales, and a plain L1 difference between a dark query and
  a bright template is nearly the same for every shift (``|T - B| = T - B`` wherever ``T > B``).
  Each subspace's luminance is therefore normalised first (median removed, divided by its mean
  absolute deviation), which leaves the argmin invariant to the query's scale and offset.
* The paper shows the 75/75 subspace; by default the sum over the equal-elevation subspaces
  `FULL_TABLE_SUBSPACES` is used.

The sparse methods measure only one slice before choosing a pattern (Section 7: "48 samples along
the slice perpendicular to the anisotropic highlight"). `alignment_slice_positions` is the one
definition of that slice in brdfval; `estimate_shift_from_slice` estimates the same shift from
those 48 values alone.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_PHI, N_THETA
from brdfval.data.table import BRDFTable, luminance
from brdfval.errors import BRDFValueError

__all__ = [
    "N_SHIFTS",
    "SLICE_THETA_INDEX",
    "SLICE_OFFSET_STEPS",
    "FULL_TABLE_SUBSPACES",
    "alignment_slice_positions",
    "slice_values",
    "estimate_shift",
    "estimate_shift_from_slice",
    "shift_costs",
    "slice_shift_costs",
    "align",
    "default_template",
    "shift_distance",
]

#: Number of candidate shifts: 0 .. pi in steps of 7.5 degrees (24 excluded: it equals 0).
N_SHIFTS = N_PHI // 2

#: Elevation index of both directions of the alignment slice (60 degrees, as proposed1's slices).
SLICE_THETA_INDEX = 4

#: Offset of the alignment slice from the specular line, in azimuth steps (60 degrees): the slice
#: runs parallel to the specular diagonal ``phi_v = phi_i + 180``, 8 steps beside it.
SLICE_OFFSET_STEPS = 8

#: Subspaces ``(theta_i_index, theta_v_index)`` compared by `estimate_shift` by default.
FULL_TABLE_SUBSPACES: tuple[tuple[int, int], ...] = ((3, 3), (4, 4), (5, 5))


def alignment_slice_positions() -> NDArray:
    """The 48 grid positions of the alignment slice, shape ``(48, 4)`` of ``(ti, pi, tv, pv)``.

    The slice perpendicular to the anisotropic highlights (Section 7, the axial slice of Fig. 2-c):
    both elevations 60 degrees (`SLICE_THETA_INDEX`), ``phi_i = 7.5 k`` for ``k = 0..47`` and
    ``phi_v = phi_i + 180 + 60`` degrees (`SLICE_OFFSET_STEPS`). It is what a gonioreflectometer
    records by one full turn of the specimen with light and camera fixed, and a rotation of the
    specimen by ``s`` steps shifts it circularly by ``s``: row ``k`` of the rotated table's slice
    is row ``k - s`` of the original's.

    Why beside the specular line and not on it: on the specular line at equal elevations the half
    vector is the normal, so microfacet and fibre lobes are the same for every azimuth and the
    line carries no rotation information. A parallel slice crosses every anisotropic
    (anti-diagonal) highlight band and the flanks of the anisotropic specular lobe; on the
    built-in database (the 37 strongly anisotropic materials, three seeds, 5 % noise) offsets of
    8 to 16 steps recovered every rotation to within one step and smaller offsets did worse; 8
    steps (60 degrees) is the one nearest the specular lobe (measured in ``benchmarks/RESULTS.md``,
    "Preprocessing: alignment").
    Off the specular line the 48 positions are also 48 distinct reciprocal samples (on it, ``k``
    and ``k + 24`` would be the same sample).

    Returns
    -------
    ndarray of int64, shape (48, 4)
        Row ``k`` is ``(4, k, 4, (k + 32) % 48)``. Every sampling method imports this function
        rather than restating the slice.
    """
    k = np.arange(N_PHI, dtype=np.int64)
    t = np.full(N_PHI, SLICE_THETA_INDEX, dtype=np.int64)
    return np.stack([t, k, t, (k + N_PHI // 2 + SLICE_OFFSET_STEPS) % N_PHI], axis=1)


def slice_values(table: BRDFTable) -> NDArray:
    """Luminance of ``table`` at the 48 `alignment_slice_positions`, shape ``(48,)``."""
    return luminance(table.at(alignment_slice_positions()), axis=1)


def _normalised(x: NDArray) -> NDArray:
    """Median removed, divided by the mean absolute deviation, along the last two axes."""
    flat = x.reshape(x.shape[0], -1)
    centred = flat - np.median(flat, axis=1, keepdims=True)
    scale = np.mean(np.abs(centred), axis=1, keepdims=True)
    scale = np.where(scale > 0, scale, 1.0)
    return (centred / scale).reshape(x.shape)


def _check_subspaces(subspaces: Sequence[tuple[int, int]]) -> list[tuple[int, int]]:
    given = [tuple(pair) for pair in subspaces]
    for pair in given:
        if len(pair) != 2 or any(isinstance(x, bool) or not isinstance(x, (int, np.integer)) for x in pair):
            raise BRDFValueError(f"alignment subspace {pair!r} must be two integer elevation indices "
                                 "(theta_i_index, theta_v_index)")
    pairs = [(int(a), int(b)) for a, b in given]
    if not pairs:
        raise BRDFValueError("alignment needs at least one subspace (theta_i_index, theta_v_index)")
    for a, b in pairs:
        if not (0 < a < N_THETA and 0 < b < N_THETA):
            raise BRDFValueError(
                f"alignment subspace {(a, b)} must have elevation indices in 1..5 "
                "(elevation 0 has no azimuth)"
            )
    return pairs


def _luminance_subspaces(table: BRDFTable | NDArray, pairs: list[tuple[int, int]]) -> NDArray:
    # an array is checked as a table is (shape, NaN): a NaN made every cost NaN and the shift 0
    values = table.values if isinstance(table, BRDFTable) else BRDFTable(table).values
    lum = luminance(values, axis=0)
    return np.stack([lum[a, :, b, :] for a, b in pairs])


def shift_costs(
    table: BRDFTable | NDArray,
    template: BRDFTable | NDArray,
    subspaces: Sequence[tuple[int, int]] = FULL_TABLE_SUBSPACES,
) -> NDArray:
    """L1 cost of each candidate shift ``s = 0..23`` (Section 5, the sum inside ``s-hat``).

    ``cost[s] = sum | T(phi_i, phi_v) - B(phi_i + s, phi_v + s) |`` over the 48x48 azimuths of
    each subspace in ``subspaces``, summed over the subspaces, on normalised luminance (see the
    module notes).
    """
    pairs = _check_subspaces(subspaces)
    b = _normalised(_luminance_subspaces(table, pairs))
    t = _normalised(_luminance_subspaces(template, pairs))
    # B(phi_i + s, phi_v + s): take along the diagonal with precomputed index arrays.
    k = np.arange(N_PHI)
    idx = (k[None, :] + np.arange(N_SHIFTS)[:, None]) % N_PHI  # (24, 48)
    shifted = b[:, idx[:, :, None], idx[:, None, :]]  # (n_sub, 24, 48, 48)
    return np.abs(shifted - t[:, None]).sum(axis=(0, 2, 3))


def estimate_shift(
    table: BRDFTable | NDArray,
    template: BRDFTable | NDArray | None = None,
    subspaces: Sequence[tuple[int, int]] = FULL_TABLE_SUBSPACES,
) -> int:
    """Rotation of ``table`` relative to ``template`` in azimuth steps, ``0..23`` (Section 5).

    Parameters
    ----------
    table
        The query BRDF.
    template
        The reference; `default_template` when None.
    subspaces
        Elevation-index pairs whose subspaces are compared.

    Returns
    -------
    int
        ``s_hat`` such that ``table`` best matches ``template.rotated(s_hat)``; ``align`` applies
        ``table.rotated(-s_hat)``. Modulo 24 (half a turn).
    """
    template = default_template() if template is None else template
    return int(np.argmin(shift_costs(table, template, subspaces)))


def slice_shift_costs(values48: ArrayLike, template: BRDFTable | ArrayLike) -> NDArray:
    """L1 cost of each shift ``0..23`` from the 48 alignment-slice values alone.

    ``values48`` are luminances (or RGB rows ``(48, 3)``, converted to luminance) at
    `alignment_slice_positions`; ``template`` is a table or its own 48 slice values.
    """
    v = np.asarray(values48, dtype=np.float64)
    if v.shape == (N_PHI, 3):
        v = luminance(v, axis=1)
    if v.shape != (N_PHI,):
        raise BRDFValueError(
            f"the alignment slice holds 48 values (or 48 RGB rows), got an array of shape {v.shape}"
        )
    if not np.all(np.isfinite(v)):
        raise BRDFValueError("the alignment slice values contain NaN or infinite entries")
    if isinstance(template, BRDFTable):
        t = slice_values(template)
    else:
        t = np.asarray(template, dtype=np.float64)
        if t.shape == (N_PHI, 3):
            t = luminance(t, axis=1)
        if t.shape != (N_PHI,):
            raise BRDFValueError(f"a template slice holds 48 values, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise BRDFValueError("the template's alignment slice values contain NaN or infinite entries")
    b = _normalised(v[None, :, None])[0, :, 0]
    tt = _normalised(t[None, :, None])[0, :, 0]
    idx = (np.arange(N_PHI)[None, :] + np.arange(N_SHIFTS)[:, None]) % N_PHI
    return np.abs(b[idx] - tt[None, :]).sum(axis=1)


def estimate_shift_from_slice(values48: ArrayLike, template: BRDFTable | ArrayLike | None = None) -> int:
    """The shift of `estimate_shift` estimated from the 48 alignment-slice samples (Section 7).

    Parameters
    ----------
    values48
        Measured values at `alignment_slice_positions` (48 luminances or ``(48, 3)`` RGB), in
        that order.
    template
        Template table (its slice is taken) or its 48 slice values; `default_template` when None.

    Returns
    -------
    int
        ``s_hat`` in ``0..23``, same convention as `estimate_shift`.
    """
    template = default_template() if template is None else template
    return int(np.argmin(slice_shift_costs(values48, template)))


def align(table: BRDFTable, template: BRDFTable | None = None,
          subspaces: Sequence[tuple[int, int]] = FULL_TABLE_SUBSPACES) -> tuple[BRDFTable, int]:
    """``table`` rotated onto ``template``'s anisotropy axis; returns the table and the shift.

    The aligned table is ``table.rotated(-s)`` with ``s = estimate_shift(table, template)``; its
    metadata records ``alignment_shift_steps`` and the template's name.
    """
    template = default_template() if template is None else template
    if not isinstance(table, BRDFTable):
        raise BRDFValueError(f"align needs a BRDFTable (brdfval.BRDFTable(values) of an array), got "
                             f"{type(table).__name__}")
    s = estimate_shift(table, template, subspaces)
    aligned = table.rotated(-s)
    aligned.metadata["alignment_shift_steps"] = s
    aligned.metadata["alignment_template"] = getattr(template, "name", "template")
    return aligned, s


@functools.lru_cache(maxsize=4)
def default_template(seed: int = 0) -> BRDFTable:
    """The built-in database's alignment template, in its own frame (rotation 0).

    ``DEFAULT_ALIGNMENT_TEMPLATE`` (``m076_fabric111``): a shiny, strongly anisotropic fabric with
    distinct specular and anisotropic highlights, the role of fabric111 in Section 5. It is
    synthesised unrotated, so a table aligned to it has its main thread direction along
    ``phi = 0`` and `estimate_shift` returns the query's own rotation (modulo 180 degrees).
    The returned table is cached: do not modify it in place.
    """
    from brdfval.data.database import DEFAULT_ALIGNMENT_TEMPLATE, synthesize_material

    return synthesize_material(DEFAULT_ALIGNMENT_TEMPLATE, seed=seed, rotation_deg=0.0)


def shift_distance(a: ArrayLike, b: ArrayLike, period: int = N_SHIFTS) -> NDArray:
    """Circular distance between shifts (in steps) modulo ``period`` (half a turn by default)."""
    d = np.mod(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64), period)
    return np.minimum(d, period - d)
