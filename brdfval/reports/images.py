"""Pictures of tables and sampling patterns for reports (the paper's supplementary figures)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from brdfval.data.formats import SamplingPattern
from brdfval.data.grid import N_PHI
from brdfval.data.table import BRDFTable
from brdfval.imaging import encode_srgb, log_tonemap

__all__ = ["mosaic_image", "pattern_image"]


def mosaic_image(table: BRDFTable, decades: float = 3.0) -> NDArray[np.uint8]:
    """The 288x288 mosaic as 8-bit sRGB on a log scale of ``decades`` below the peak."""
    return encode_srgb(log_tonemap(table.mosaic, decades=decades))


def pattern_image(mosaic: NDArray[np.uint8], pattern: SamplingPattern, scale: int = 2) -> NDArray[np.uint8]:
    """``mosaic`` (dimmed, enlarged ``scale`` times) with the pattern's samples marked.

    Each reciprocal sample is drawn at both of its positions, ``(i, v)`` and ``(v, i)``, in
    red; subspace borders are drawn in grey.
    """
    base = (mosaic.astype(np.float64) * 0.45).astype(np.uint8)
    big = np.repeat(np.repeat(base, scale, axis=0), scale, axis=1)
    border = np.arange(0, big.shape[0], N_PHI * scale)
    big[border, :, :] = 110
    big[:, border, :] = 110
    p = pattern.positions
    rows = np.concatenate([N_PHI * p[:, 0] + p[:, 1], N_PHI * p[:, 2] + p[:, 3]])
    cols = np.concatenate([N_PHI * p[:, 2] + p[:, 3], N_PHI * p[:, 0] + p[:, 1]])
    for dy in range(scale):
        for dx in range(scale):
            big[rows * scale + dy, cols * scale + dx] = (255, 40, 40)
    return big
