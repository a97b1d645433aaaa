"""Reconstruction metrics of Filip & Vavra 2014: PSNR over the reciprocal samples, instability IS.

In the bottom layer (`brdfval.data`) so that every method, the experiment and the reports score
reconstructions with the same definitions.

Channel handling, used everywhere in brdfval: the squared error of a sample is the mean of its
squared R, G and B errors, so

    PSNR = 10 log10( n_s / sum_k mean_c (B_kc - B^_kc)^2 )

over the ``n_s = 29,161`` reciprocal samples (Section 5), on the table's own scale with no peak
term, as the paper writes it. A perfect reconstruction has infinite PSNR.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions
from brdfval.data.table import BRDFTable

__all__ = ["psnr", "psnr_at_samples", "psnr_many", "instability", "squared_error_per_sample",
           "CHANNEL_HANDLING"]

CHANNEL_HANDLING = "mean over RGB of the squared error"

_POSITIONS = reciprocal_positions()


def _reciprocal_values(table: BRDFTable | NDArray) -> NDArray:
    values = table.values if isinstance(table, BRDFTable) else np.asarray(table)
    p = _POSITIONS
    return values[..., :, p[:, 0], p[:, 1], p[:, 2], p[:, 3]]


def squared_error_per_sample(reference: BRDFTable | NDArray, estimate: BRDFTable | NDArray) -> NDArray:
    """Mean-over-RGB squared error at each of the 29,161 reciprocal samples (``(..., 29161)``)."""
    diff = _reciprocal_values(reference) - _reciprocal_values(estimate)
    return np.mean(diff**2, axis=-2)


def psnr(reference: BRDFTable | NDArray, estimate: BRDFTable | NDArray) -> float:
    """PSNR of ``estimate`` against ``reference`` (Section 5, equation for PSNR).

    Parameters
    ----------
    reference, estimate
        Tables, or their ``(3, 6, 48, 6, 48)`` values.

    Returns
    -------
    float
        ``10 log10(n_s / SSE)``; ``inf`` when the two agree exactly.
    """
    return psnr_at_samples(_reciprocal_values(reference), _reciprocal_values(estimate))


def psnr_at_samples(reference: NDArray, estimate: NDArray) -> float:
    """`psnr` from values at the 29,161 reciprocal samples, ``(C, 29161)`` each (channels first).

    The same arithmetic as `psnr` on the tables these values come from (which calls it), for
    callers that hold reconstructions per reciprocal sample
    (`brdfval.reconstruction.reconstruct_samples`) and need not assemble a table to score one.
    """
    reference = np.ascontiguousarray(reference, dtype=np.float64)
    estimate = np.ascontiguousarray(estimate, dtype=np.float64)
    if reference.shape != estimate.shape or reference.shape[-1] != N_RECIPROCAL_SAMPLES:
        raise ValueError(f"psnr_at_samples needs two (C, {N_RECIPROCAL_SAMPLES}) arrays, got "
                         f"{reference.shape} and {estimate.shape}")
    with np.errstate(over="ignore", invalid="ignore"):
        sse = float(np.sum(np.mean((reference - estimate) ** 2, axis=-2)))
    if sse == 0.0:
        return float("inf")
    if not np.isfinite(sse):  # squares beyond float64 (values near 1e154 and up): in logarithms
        return _psnr_scaled(reference, estimate)
    return 10.0 * np.log10(N_RECIPROCAL_SAMPLES / sse)


def _psnr_scaled(reference: NDArray, estimate: NDArray) -> float:
    """The same PSNR computed as ``10 log10(n_s) - 10 log10(SSE / s^2) - 20 log10(s)``, with ``s``
    the largest magnitude: no intermediate overflows for any finite values."""
    scale = float(max(np.max(np.abs(reference)), np.max(np.abs(estimate))))
    diff = reference / scale - estimate / scale
    sse = float(np.sum(np.mean(diff**2, axis=-2)))
    if sse == 0.0:
        return float("inf")
    return float(10.0 * np.log10(N_RECIPROCAL_SAMPLES / sse) - 20.0 * np.log10(scale))


def psnr_many(reference: NDArray, estimates: NDArray) -> NDArray:
    """PSNR of a stack of estimates ``(m, 3, 6, 48, 6, 48)`` against one reference (vectorised);
    an estimate whose squared error overflows float64 is scored as `psnr` scores it."""
    with np.errstate(over="ignore", invalid="ignore"):
        sse = np.sum(squared_error_per_sample(reference, estimates), axis=-1)
    with np.errstate(divide="ignore"):
        out = np.array(10.0 * np.log10(N_RECIPROCAL_SAMPLES / sse), dtype=np.float64)
    overflowed = np.flatnonzero(~np.isfinite(sse))
    if overflowed.size:
        ref = _reciprocal_values(reference)
        stacked = _reciprocal_values(estimates).reshape(-1, *ref.shape[-2:])
        flat = out.reshape(-1)
        for i in overflowed:  # only the rare overflowing estimates, each in logarithms
            flat[i] = _psnr_scaled(ref, stacked[i])
    return out


def instability(psnr_adaptive: ArrayLike, psnr_method: ArrayLike) -> float:
    """Instability IS: standard deviation over materials of ``PSNR_adaptive - PSNR_method``.

    Section 8 ("performance instability ... approximated by a standard deviation of the
    difference between the PSNR of adaptive sampling and of the methods tested"). The population
    standard deviation (``ddof=0``) is used.
    """
    a = np.asarray(psnr_adaptive, dtype=np.float64)
    m = np.asarray(psnr_method, dtype=np.float64)
    if a.shape != m.shape or a.ndim != 1 or a.size == 0:
        raise ValueError(f"instability needs two equal-length 1-D PSNR lists, got {a.shape} and {m.shape}")
    return float(np.std(a - m))
