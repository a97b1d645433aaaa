"""Resampling of raw 81 x 81 measurements to the uniform 6 x 48 x 6 x 48 grid (Section 5).

"We performed interpolation of each subspace to the resolution of 48 x 48 directions (angular
resolution 7.5 degrees) ... based on two dimensional radial basis functions" (Filip & Vavra 2014,
Sections 3 and 5). The raw samples of one elevation pair form an ``n_i x n_v`` tensor grid of
azimuths (``n`` = 1, 6, 12, 18, 20 or 24 per elevation), which is interpolated onto the 48 x 48
grid with scipy's `~scipy.interpolate.RBFInterpolator`.

Periodicity
-----------
A subspace is a torus. Each azimuth pair is embedded as ``(cos phi_i, sin phi_i, cos phi_v,
sin phi_v)`` and the radial basis functions act on distances in that embedding (chord
distances, equal to angle differences to first order). The interpolant is then periodic in both
azimuths by construction -- no wrap-around replication, no seam at ``phi = 0`` -- and, being an
interpolant, exact at the measured samples. Elevation-0 rings have a single direction: their
subspaces are one-dimensional (embedding ``(cos phi, sin phi)``) or a single value.

Highlights
----------
With ``highlights=True`` the nodes of each subspace are first augmented by values interpolated
linearly along the detected specular and anisotropic highlights
(`brdfval.preprocessing.highlights`, Figure 4).

Kernel
------
By default a cubic kernel ``r^3`` interpolates the logarithm of the values (`RBFSettings`): it
follows sharp highlight lobes without rounding them off and cannot go negative.

Reciprocity and sign
--------------------
By default reciprocity is enforced on the raw samples first (the paper does so on its raw
measurements, Section 3): the pair ``(a, b)`` and ``(b, a)`` get their mean. In the linear domain
(``log=False``) interpolation can undershoot below zero next to narrow highlights; such values
are set to 0 and counted in the table's metadata (``resample_clamped``), never silently. Negative
raw values (measurement noise) cannot be taken the logarithm of: in the log domain they are raised
to its floor, and counted too (``resample_raw_negatives``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import RBFInterpolator

from brdfval.data.grid import N_PHI, N_THETA, TABLE_SHAPE
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.highlights import DEFAULT_THRESHOLD, highlight_nodes
from brdfval.preprocessing.raw import RawMeasurement, _finite

__all__ = [
    "RBF_KERNELS",
    "RBFSettings",
    "DEFAULT_RBF",
    "torus_embedding",
    "periodic_rbf",
    "resample_subspace",
    "resample",
]

_GRID_PHI = np.arange(N_PHI) * (2.0 * np.pi / N_PHI)
#: The kernels of `scipy.interpolate.RBFInterpolator` (its documented list).
RBF_KERNELS: tuple[str, ...] = ("cubic", "thin_plate_spline", "quintic", "linear", "multiquadric",
                                "inverse_multiquadric", "inverse_quadratic", "gaussian")


@dataclass(frozen=True)
class RBFSettings:
    """Radial-basis-function settings (passed to `scipy.interpolate.RBFInterpolator`).

    Attributes
    ----------
    kernel
        scipy kernel name.
    epsilon
        Shape parameter, for the kernels that need one (chord-distance units: 1 is about 57 deg).
    degree
        Degree of the added polynomial (in the embedding coordinates); None: scipy's minimum.
    smoothing
        0 interpolates exactly (the default); larger values smooth noisy measurements.
    log
        Interpolate the logarithm of the values (then exponentiate). Highlight lobes (Gaussian
        fibre lobes, microfacet peaks) are close to quadratic in the log domain, so the
        interpolant neither rounds off nor overshoots them, and the result is positive. Values
        at or below a floor of ``1e-4`` times the mean absolute value are raised to it first.

    Notes
    -----
    The defaults (cubic kernel ``r^3`` with a linear polynomial, log domain) were chosen by
    measurement on the built-in database (``benchmarks/RESULTS.md``, "Preprocessing:
    resampling"): they beat the thin-plate spline and the linear-domain variants on every
    category.
    """

    kernel: str = "cubic"
    epsilon: float = 1.0
    degree: int | None = None
    smoothing: float = 0.0
    log: bool = True

    def __post_init__(self) -> None:
        # scipy's own ValueError would come from deep inside the resampling, as a bug would
        if self.kernel not in RBF_KERNELS:
            raise BRDFValueError(f"RBF kernel {self.kernel!r} is not one of {', '.join(RBF_KERNELS)}")
        # NaN smoothing gave a table of NaN, a zero epsilon a singular matrix, deep inside scipy
        if not _finite(self.smoothing) or self.smoothing < 0:
            raise BRDFValueError(f"RBF smoothing must be a finite number >= 0, got {self.smoothing!r}")
        if not _finite(self.epsilon) or self.epsilon <= 0:
            raise BRDFValueError(f"RBF epsilon must be a finite number > 0, got {self.epsilon!r}")
        if self.degree is not None and (isinstance(self.degree, bool) or not isinstance(self.degree, int)
                                        or self.degree < -1):
            raise BRDFValueError(f"RBF polynomial degree must be None or an integer >= -1, got "
                                 f"{self.degree!r}")


DEFAULT_RBF = RBFSettings()


def torus_embedding(*angles: NDArray) -> NDArray:
    """Points ``(n, 2 k)`` of ``k`` azimuth arrays embedded as ``(cos a1, sin a1, cos a2, ...)``."""
    cols = []
    for a in angles:
        a = np.asarray(a, dtype=np.float64).ravel()
        cols += [np.cos(a), np.sin(a)]
    return np.stack(cols, axis=1)


def periodic_rbf(nodes: NDArray, values: NDArray, targets: NDArray,
                 settings: RBFSettings = DEFAULT_RBF) -> NDArray:
    """Periodic RBF interpolation in one or two azimuths.

    Parameters
    ----------
    nodes
        Node azimuths in radians, ``(n,)`` or ``(n, 1)`` (one azimuth) or ``(n, 2)``.
    values
        Node values ``(n, channels)``.
    targets
        Target azimuths, same number of columns as ``nodes``.
    settings
        Kernel settings.

    Returns
    -------
    ndarray, shape (m, channels)
        The interpolant at the targets; exact at the nodes when ``smoothing == 0``.
    """
    nodes = np.asarray(nodes, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.float64)
    if nodes.ndim == 1:
        nodes = nodes[:, None]
    if targets.ndim == 1:
        targets = targets[:, None]
    values = np.asarray(values, dtype=np.float64)
    x = torus_embedding(*nodes.T)
    y = torus_embedding(*targets.T)
    if settings.log:
        floor = max(float(np.mean(np.abs(values))) * 1e-4, 1e-12)
        values = np.log(np.maximum(values, floor))
    kwargs: dict[str, Any] = {"kernel": settings.kernel, "smoothing": settings.smoothing}
    if settings.kernel not in ("linear", "thin_plate_spline", "cubic", "quintic"):
        kwargs["epsilon"] = settings.epsilon
    if settings.degree is not None:
        kwargs["degree"] = settings.degree
    # The embedding of a circle spans a plane: with few nodes a degree-1 polynomial is singular
    # for some kernels; fall back to degree 0 then.
    try:
        out = RBFInterpolator(x, values, **kwargs)(y)
    except (np.linalg.LinAlgError, ValueError):
        kwargs["degree"] = 0
        out = RBFInterpolator(x, values, **kwargs)(y)
    return np.exp(out) if settings.log else out


def resample_subspace(phi_i: NDArray, phi_v: NDArray, rgb: NDArray, highlights: bool = True,
                      settings: RBFSettings = DEFAULT_RBF, threshold: float = DEFAULT_THRESHOLD,
                      anisotropic: bool = True) -> tuple[NDArray, int]:
    """One subspace from its raw ``n_i x n_v`` samples to the 48 x 48 grid.

    Parameters
    ----------
    phi_i, phi_v
        Raw azimuths in degrees, ``(n_i,)`` and ``(n_v,)``.
    rgb
        Raw values ``(n_i, n_v, 3)``.
    highlights
        Add the highlight nodes (Section 5) before the RBF.
    settings, threshold, anisotropic
        RBF settings; highlight detection threshold; whether anisotropic lines are sought.

    Returns
    -------
    values : ndarray, shape (3, 48, 48)
        ``[channel][phi_i][phi_v]``.
    added : int
        Number of highlight nodes added.
    """
    pi_r = np.radians(np.asarray(phi_i, dtype=np.float64))
    pv_r = np.radians(np.asarray(phi_v, dtype=np.float64))
    rgb = np.asarray(rgb, dtype=np.float64)
    n_i, n_v = len(pi_r), len(pv_r)
    if n_i == 1 and n_v == 1:
        return np.broadcast_to(rgb[0, 0][:, None, None], (3, N_PHI, N_PHI)).copy(), 0
    if n_i == 1 or n_v == 1:
        axis_phi = pv_r if n_i == 1 else pi_r
        line = periodic_rbf(axis_phi, rgb.reshape(-1, 3), _GRID_PHI, settings)  # (48, 3)
        if n_i == 1:
            return np.broadcast_to(line.T[:, None, :], (3, N_PHI, N_PHI)).copy(), 0
        return np.broadcast_to(line.T[:, :, None], (3, N_PHI, N_PHI)).copy(), 0
    gi, gv = np.meshgrid(pi_r, pv_r, indexing="ij")
    nodes = np.stack([gi.ravel(), gv.ravel()], axis=1)
    values = rgb.reshape(-1, 3)
    added = 0
    if highlights:
        extra, extra_values, _ = highlight_nodes(pi_r, pv_r, rgb, threshold, anisotropic)
        if len(extra):
            nodes = np.concatenate([nodes, extra])
            values = np.concatenate([values, extra_values])
            added = len(extra)
    ti, tv = np.meshgrid(_GRID_PHI, _GRID_PHI, indexing="ij")
    out = periodic_rbf(nodes, values, np.stack([ti.ravel(), tv.ravel()], axis=1), settings)
    return out.T.reshape(3, N_PHI, N_PHI), added


def resample(raw: RawMeasurement, highlights: bool = True, settings: RBFSettings = DEFAULT_RBF,
             reciprocal: bool = True, clamp: bool = True, threshold: float = DEFAULT_THRESHOLD,
             anisotropic: bool = True, progress: bool = False) -> BRDFTable:
    """A raw 81 x 81 measurement resampled to the uniform grid (Sections 3 and 5).

    Parameters
    ----------
    raw
        The measurement.
    highlights
        Apply the highlight-aware step (Figure 4) in every subspace with both elevations above 0.
    settings
        RBF kernel settings (`DEFAULT_RBF`: cubic kernel in the log domain, exact interpolation).
    reciprocal
        Enforce reciprocity on the raw samples first (mean of ``(a, b)`` and ``(b, a)``).
    clamp
        Set negative interpolated values to 0 (counted in ``metadata["resample_clamped"]``).
    threshold, anisotropic
        Highlight detection settings (`brdfval.preprocessing.highlights.detect_highlights`).
    progress
        Show a progress bar over the 36 subspaces.

    Returns
    -------
    BRDFTable
        The resampled table; metadata records the settings, the highlight nodes added and the
        number of clamped values.
    """
    if not isinstance(raw, RawMeasurement):
        raise BRDFValueError(f"resample needs a RawMeasurement, got {type(raw).__name__}")
    start = time.perf_counter()
    rgb = 0.5 * (raw.rgb + raw.rgb.transpose(1, 0, 2)) if reciprocal else raw.rgb
    source = RawMeasurement(rgb, name=raw.name)
    out = np.empty(TABLE_SHAPE)
    added_total = 0
    pairs = [(a, b) for a in range(N_THETA) for b in range(N_THETA)]
    if reciprocal:
        pairs = [(a, b) for a, b in pairs if a <= b]
    iterator = pairs
    if progress:
        from tqdm import tqdm

        iterator = tqdm(pairs, desc=f"resample {raw.name}", unit="subspace")
    for a, b in iterator:
        phi_i, phi_v, block = source.block(a, b)
        sub, added = resample_subspace(phi_i, phi_v, block, highlights and a > 0 and b > 0,
                                       settings, threshold, anisotropic and a == b)
        out[:, a, :, b, :] = sub
        added_total += added
        if reciprocal and a != b:
            out[:, b, :, a, :] = sub.transpose(0, 2, 1)
            added_total += added
    clamped = 0
    if clamp:
        negative = out < 0
        clamped = int(negative.sum())
        out[negative] = 0.0
    metadata = {k: v for k, v in raw.metadata.items()}
    metadata.update({
        "resampled_from": "raw 81x81",
        "resample_kernel": settings.kernel,
        "resample_highlights": bool(highlights),
        "resample_highlight_nodes": added_total,
        "resample_clamped": clamped,
        "resample_raw_negatives": raw.negative_count,
        "resample_reciprocal": bool(reciprocal),
        "resample_seconds": round(time.perf_counter() - start, 3),
    })
    return BRDFTable(out, name=raw.name, metadata=metadata)
