"""Highlight-aware densification of raw BRDF subspaces (Filip & Vavra 2014, Section 5, Figure 4).

"To improve the continuity of highlights we detected specular and anisotropic highlight positions
in each subspace and performed linear interpolation just over values along the highlights.
Obtained specular data were then added to measured samples and used for final interpolation."

In an azimuthal subspace ``(phi_i, phi_v)`` of fixed elevations:

* the specular highlight lies on the line ``phi_v = phi_i + pi`` (the plane of incidence,
  mirror direction at equal elevations);
* an anisotropic highlight of fibres (or grooves) at azimuth ``a`` lies, at equal elevations, on
  the anti-diagonal ``phi_i + phi_v = pi + 2a`` (where the light and view directions make
  opposite angles with the fibre); a fabric with warp and weft has two, ``pi`` apart in
  ``phi_i + phi_v``. Its position is unknown before the measurement and is detected from the data.

For each highlight found, the raw samples lying exactly on the line are interpolated linearly
along it, periodically, at every 7.5 degrees of ``phi_i``; those values are returned as
additional nodes for the final radial-basis-function interpolation
(`brdfval.preprocessing.resample`). Points closer than half a grid step to a measured sample or to
another added point are left out.

Detection
---------
Only lines through at least 12 raw samples are used (a raw spacing along the line of at most
30 degrees; linear interpolation over coarser spacings hurt in the measurement). A line is a
highlight when it is a ridge: the median luminance of its samples exceeds the medians of the two
nearest parallel lines on either side by the factor ``1 + threshold``. Medians make the test blind to the
few bright samples where the specular line crosses a candidate anti-diagonal.
`brdfval.preprocessing.resample` looks for anisotropic lines at equal elevations only: between
different elevations the fibre highlight is a curve, not an anti-diagonal, and straight lines
there made the result worse (``benchmarks/RESULTS.md``, "Preprocessing: resampling").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from brdfval.data.grid import N_PHI
from brdfval.data.table import luminance

__all__ = [
    "HighlightLines",
    "wrap_angle",
    "line_coordinates",
    "line_medians",
    "detect_highlights",
    "interpolate_along_line",
    "highlight_nodes",
    "DEFAULT_THRESHOLD",
]

_TWO_PI = 2.0 * np.pi
_STEP = _TWO_PI / N_PHI

#: Relative excess of a line's median luminance over the subspace median that marks a highlight.
DEFAULT_THRESHOLD = 0.25


def wrap_angle(x: NDArray) -> NDArray:
    """Angles wrapped to ``[-pi, pi)``."""
    return np.mod(np.asarray(x) + np.pi, _TWO_PI) - np.pi


@dataclass
class HighlightLines:
    """Highlights found in one subspace.

    Attributes
    ----------
    specular
        Whether the specular line ``phi_v = phi_i + pi`` is a highlight.
    anisotropic
        Positions ``c`` (radians) of anisotropic lines ``phi_i + phi_v = c``.
    contrast
        Median-luminance ratio (line / subspace) of each line found, specular first.
    """

    specular: bool = False
    anisotropic: list[float] = field(default_factory=list)
    contrast: list[float] = field(default_factory=list)

    @property
    def count(self) -> int:
        return int(self.specular) + len(self.anisotropic)


def line_coordinates(phi_i: NDArray, phi_v: NDArray, kind: str, c: float = np.pi) -> tuple[NDArray, NDArray]:
    """Signed distance ``d`` across and position ``t`` along a line, for points in radians.

    ``kind="diag"``: the line ``(t, t + c)`` (the specular line is ``c = pi``),
    ``d = phi_v - phi_i - c``; ``kind="anti"``: the line ``(t, c - t)``, ``d = phi_i + phi_v - c``.
    ``t`` is the position of the orthogonal projection (in ``[0, 2 pi)``), ``d`` is wrapped to
    ``[-pi, pi)``.
    """
    if kind == "diag":
        d = wrap_angle(phi_v - phi_i - c)
        t = phi_i + d / 2
    elif kind == "anti":
        d = wrap_angle(phi_i + phi_v - c)
        t = phi_i - d / 2
    else:
        raise ValueError(f"line kind must be 'diag' or 'anti', got {kind!r}")
    return d, np.mod(t, _TWO_PI)


_ON_LINE = 1e-5
_KEY = 1_000_000


def _grid(phi_i: NDArray, phi_v: NDArray) -> tuple[NDArray, NDArray]:
    pi_, pv_ = np.meshgrid(np.asarray(phi_i, dtype=np.float64), np.asarray(phi_v, dtype=np.float64),
                           indexing="ij")
    return pi_.ravel(), pv_.ravel()


def _family(pi_: NDArray, pv_: NDArray, kind: str) -> tuple[NDArray, NDArray]:
    """Position ``c`` (radians) and integer key of the line of each point in a family of parallel lines."""
    x = np.mod(pv_ - pi_ if kind == "diag" else pi_ + pv_, _TWO_PI)
    return x, np.rint(x / _TWO_PI * _KEY).astype(np.int64) % _KEY


def line_medians(phi_i: NDArray, phi_v: NDArray, lum: NDArray, kind: str) -> tuple[NDArray, NDArray, NDArray]:
    """The lines of one family through raw samples: position ``c`` (radians), sample count, median.

    ``kind="diag"`` lines ``phi_v - phi_i = c``, ``kind="anti"`` lines ``phi_i + phi_v = c``;
    sorted by ``c``.
    """
    pi_, pv_ = _grid(phi_i, phi_v)
    x, key = _family(pi_, pv_, kind)
    order = np.argsort(key, kind="stable")
    _, starts, counts = np.unique(key[order], return_index=True, return_counts=True)
    lum_sorted = np.asarray(lum, dtype=np.float64).ravel()[order]
    medians = np.array([np.median(lum_sorted[a:a + n]) for a, n in zip(starts, counts, strict=True)])
    return x[order][starts], counts, medians


def _ridge_ratios(c: NDArray, counts: NDArray, medians: NDArray, min_nodes: int) -> NDArray:
    """Median of each line over the largest median of the two parallel lines on either side.

    Two on each side, not one: at equal elevations consecutive anti-diagonals through raw samples
    hold azimuth differences of alternating parity, so a function of ``phi_i - phi_v`` alone (a
    rough diffuse back-scatter) makes every other line look like a ridge against its immediate
    neighbours, but not against the next-but-one.
    """
    neighbour = np.max([np.roll(medians, k) for k in (-2, -1, 1, 2)], axis=0)
    # a lit line between dark ones is a ridge of infinite contrast; a dark line between dark ones
    # (0/0: a black or clipped region) is none
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(neighbour > 0, medians / neighbour, np.where(medians > 0, np.inf, 0.0))
    return np.where(counts >= min_nodes, ratio, 0.0)


def detect_highlights(phi_i: NDArray, phi_v: NDArray, lum: NDArray, threshold: float = DEFAULT_THRESHOLD,
                      anisotropic: bool = True, max_anisotropic: int = 2, min_nodes: int = 12
                      ) -> HighlightLines:
    """Find the specular and anisotropic highlight lines of one raw subspace.

    A highlight is a ridge: a line through at least ``min_nodes`` raw samples whose median
    luminance exceeds the medians of the two nearest parallel lines (through raw samples) on
    either side by the factor ``1 + threshold``. The specular highlight is the ridge ``phi_v = phi_i + pi``;
    anisotropic highlights are ridges among the anti-diagonals ``phi_i + phi_v = c``, the
    strongest first, at most ``max_anisotropic`` of them (Table 1: one or two), at least 30
    degrees apart. Medians make the test blind to the few bright samples where the specular line
    crosses an anti-diagonal.

    Parameters
    ----------
    phi_i, phi_v
        Raw azimuths in radians of the two rings, ``(n_i,)`` and ``(n_v,)``.
    lum
        Luminance of the samples, ``(n_i, n_v)``.
    threshold, anisotropic, max_anisotropic, min_nodes
        As described above.

    Returns
    -------
    HighlightLines
        ``anisotropic`` holds the ``c`` of each line in radians.
    """
    found = HighlightLines()
    c, counts, medians = line_medians(phi_i, phi_v, lum, "diag")
    ratios = _ridge_ratios(c, counts, medians, min_nodes)
    spec = np.abs(wrap_angle(c - np.pi)) < _ON_LINE
    if spec.any() and len(c) >= 5:
        ratio = float(ratios[spec][0])
        if ratio > 1.0 + threshold:
            found.specular = True
            found.contrast.append(ratio)
    if not anisotropic:
        return found
    c, counts, medians = line_medians(phi_i, phi_v, lum, "anti")
    if len(c) < 5:
        return found
    ratios = _ridge_ratios(c, counts, medians, min_nodes)
    for k in np.argsort(-ratios, kind="stable"):
        if len(found.anisotropic) >= max_anisotropic or ratios[k] <= 1.0 + threshold:
            break
        if all(abs(float(wrap_angle(c[k] - other))) > 4 * _STEP - 1e-9 for other in found.anisotropic):
            found.anisotropic.append(float(c[k]))
            found.contrast.append(float(ratios[k]))
    return found


def interpolate_along_line(phi_i: NDArray, phi_v: NDArray, rgb: NDArray, kind: str,
                           c: float = np.pi) -> tuple[NDArray, NDArray]:
    """Points every 7.5 degrees along one line, linearly interpolated from the raw samples on it.

    Parameters
    ----------
    phi_i, phi_v
        Raw azimuths in radians, ``(n_i,)`` and ``(n_v,)``.
    rgb
        Raw values ``(n_i, n_v, channels)``.
    kind, c
        ``"diag"`` (``phi_v = phi_i + c``; ``c = pi`` is the specular line) or ``"anti"``
        (``phi_i + phi_v = c``), radians.

    Returns
    -------
    points : ndarray, shape (48, 2)
        ``(phi_i, phi_v)`` in radians at ``phi_i = 7.5 k`` degrees (grid nodes when ``c`` is a
        multiple of 7.5 degrees).
    values : ndarray, shape (48, channels)
        Periodic linear interpolation, in the position along the line, of the raw samples on it
        (NaN when fewer than two lie on it).
    """
    pi_, pv_ = _grid(phi_i, phi_v)
    vals = np.asarray(rgb, dtype=np.float64).reshape(pi_.size, -1)
    d, t = line_coordinates(pi_, pv_, kind, c)
    on = np.abs(d) < _ON_LINE
    ts = np.arange(N_PHI) * _STEP
    points = np.stack([ts, np.mod(ts + c if kind == "diag" else c - ts, _TWO_PI)], axis=1)
    if on.sum() < 2:
        return points, np.full((N_PHI, vals.shape[1]), np.nan)
    order = np.argsort(t[on])
    tk, vk = t[on][order], vals[on][order]
    out = np.stack([np.interp(ts, tk, vk[:, j], period=_TWO_PI) for j in range(vk.shape[1])], axis=1)
    return points, out


def _torus_distance(a: NDArray, b: NDArray) -> NDArray:
    """Pairwise distances ``(len(a), len(b))`` between azimuth pairs on the torus."""
    di = wrap_angle(a[:, None, 0] - b[None, :, 0])
    dv = wrap_angle(a[:, None, 1] - b[None, :, 1])
    return np.sqrt(di**2 + dv**2)


def highlight_nodes(phi_i: NDArray, phi_v: NDArray, rgb: NDArray, threshold: float = DEFAULT_THRESHOLD,
                    anisotropic: bool = True, min_separation: float = 0.5 * _STEP
                    ) -> tuple[NDArray, NDArray, HighlightLines]:
    """Additional RBF nodes along the highlights of one raw subspace (Section 5, Figure 4).

    Parameters
    ----------
    phi_i, phi_v
        Raw azimuths in radians, ``(n_i,)`` and ``(n_v,)``.
    rgb
        Raw values ``(n_i, n_v, 3)``.
    threshold, anisotropic
        Passed to `detect_highlights`.
    min_separation
        Minimum distance (radians, on the torus) of an added node from the raw samples and from
        the other added nodes (specular line first): closer points would make the radial-basis
        system ill-conditioned, and there the measurement speaks for itself.

    Returns
    -------
    nodes : ndarray, shape (m, 2)
        ``(phi_i, phi_v)`` in radians of the added nodes.
    values : ndarray, shape (m, 3)
        Their values.
    lines : HighlightLines
        What was detected.

    Notes
    -----
    Points of an anisotropic line closer to the specular line than one raw azimuth step are not
    added when the specular highlight was found: there the anti-diagonal interpolation would run
    across the specular ridge, from the bright sample on it to a dark one beside it.
    """
    rgb = np.asarray(rgb, dtype=np.float64)
    lines = detect_highlights(phi_i, phi_v, luminance(rgb, axis=2), threshold, anisotropic)
    pieces = []
    if lines.specular:
        pieces.append(interpolate_along_line(phi_i, phi_v, rgb, "diag", np.pi))
    raw_step = _TWO_PI / max(len(phi_i), len(phi_v))
    for c in lines.anisotropic:
        pts, val = interpolate_along_line(phi_i, phi_v, rgb, "anti", c)
        if lines.specular:
            d, _ = line_coordinates(pts[:, 0], pts[:, 1], "diag", np.pi)
            far = np.abs(d) >= raw_step
            pts, val = pts[far], val[far]
        pieces.append((pts, val))
    if not pieces:
        return np.zeros((0, 2)), np.zeros((0, rgb.shape[2])), lines
    pts = np.concatenate([p for p, _ in pieces])
    val = np.concatenate([v for _, v in pieces])
    keep = np.all(np.isfinite(val), axis=1)
    pts, val = pts[keep], val[keep]
    gi, gv = _grid(phi_i, phi_v)
    keep = _torus_distance(pts, np.stack([gi, gv], axis=1)).min(axis=1) >= min_separation
    pts, val = pts[keep], val[keep]
    # Greedy thinning among the added points, in order (specular line first).
    close = _torus_distance(pts, pts) < min_separation
    accepted = np.zeros(len(pts), dtype=bool)
    for k in range(len(pts)):
        accepted[k] = not np.any(close[k, :k] & accepted[:k])
    return pts[accepted], val[accepted], lines
