"""Choosing the database material nearest to sparse measurements (Section 7, equation for i-hat).

Both template methods compare the luminance ``L_U`` of the unknown material at the samples taken
so far with the luminance ``L_D,i`` of each database material at the same positions. To allow for
a different overall brightness, a line ``L_U ~ a_i + k_i L_D,i`` is fitted by least squares for
every material, and the material with the smallest L1 residual is chosen:

    i-hat = argmin_i  sum_samples | L_U - (a_i + k_i L_D,i) |

The fit is the closed-form simple linear regression, vectorised over all materials at once. A
material that is constant over the samples gets ``k = 0`` (only the offset is fitted).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["MatchResult", "match_distances", "nearest_material"]


@dataclass(frozen=True)
class MatchResult:
    """Per-material L1 distances and fitted lines; ``best`` indexes the nearest material."""

    distances: NDArray
    offsets: NDArray
    gains: NDArray

    @property
    def best(self) -> int:
        return int(np.argmin(self.distances))

    def ranking(self) -> NDArray:
        """Material indices from nearest to farthest."""
        return np.argsort(self.distances, kind="stable")


def match_distances(query: ArrayLike, candidates: ArrayLike, exclude: ArrayLike | None = None) -> MatchResult:
    """L1 distance after the least-squares fit ``query ~ a + k * candidate`` for every candidate.

    Parameters
    ----------
    query
        Luminance of the unknown material at ``n`` samples, shape ``(n,)``.
    candidates
        Luminance of ``N`` database materials at the same samples, shape ``(N, n)``.
    exclude
        Boolean mask ``(N,)`` of materials that must never be chosen (leave-one-out); their
        distance is ``inf``.

    Returns
    -------
    MatchResult
        ``distances`` ``(N,)`` (sum of absolute residuals), ``offsets`` ``a`` and ``gains`` ``k``.
    """
    u = np.asarray(query, dtype=np.float64).ravel()
    d = np.asarray(candidates, dtype=np.float64)
    if d.ndim != 2 or d.shape[1] != u.size:
        raise ValueError(f"candidates must be (N, {u.size}) to match {u.size} samples, got {d.shape}")
    du = u - u.mean()
    dd = d - d.mean(axis=1, keepdims=True)
    var = np.einsum("ij,ij->i", dd, dd)
    cov = dd @ du
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(var > 1e-300, cov / np.where(var > 1e-300, var, 1.0), 0.0)
    a = u.mean() - k * d.mean(axis=1)
    dist = np.abs(u[None, :] - (a[:, None] + k[:, None] * d)).sum(axis=1)
    if exclude is not None:
        dist = np.where(np.asarray(exclude, dtype=bool), np.inf, dist)
    return MatchResult(distances=dist, offsets=a, gains=k)


def nearest_material(query: ArrayLike, candidates: ArrayLike, exclude: ArrayLike | None = None) -> int:
    """Index of the candidate nearest to ``query`` (see `match_distances`)."""
    return match_distances(query, candidates, exclude).best
