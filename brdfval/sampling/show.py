"""Pictures of sampling patterns over the 288x288 mosaic (the paper's supplementary figures)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import N_DIRECTIONS, N_PHI
from brdfval.data.table import BRDFTable
from brdfval.imaging import encode_srgb, log_tonemap

__all__ = ["pattern_image", "SAMPLE_COLOUR", "TWIN_COLOUR"]

SAMPLE_COLOUR = (255, 40, 40)
TWIN_COLOUR = (255, 190, 40)


def pattern_image(pattern: SamplingPattern, table: BRDFTable | None = None, scale: int = 2) -> NDArray:
    """RGB ``uint8`` image of a pattern over the mosaic (row ``48 ti + pi``, column ``48 tv + pv``).

    The background is the log-tonemapped (3 decades) luminance mosaic of ``table``, or black; the
    6 x 6 blocks of elevation pairs (the subspaces) are separated by grey lines. Each sample is
    drawn in red at its canonical position and in amber at its reciprocal twin (the transposed
    position), which the mosaic also holds. ``scale`` pixels per table entry.
    """
    if table is not None:
        grey = encode_srgb(log_tonemap(table.luminance.reshape(N_DIRECTIONS, N_DIRECTIONS)))
        img = np.repeat(grey[..., None], 3, axis=2)
        img = (img * 0.8).astype(np.uint8)
    else:
        img = np.zeros((N_DIRECTIONS, N_DIRECTIONS, 3), dtype=np.uint8)
    p = pattern.positions
    rows, cols = N_PHI * p[:, 0] + p[:, 1], N_PHI * p[:, 2] + p[:, 3]
    img[cols, rows] = TWIN_COLOUR
    img[rows, cols] = SAMPLE_COLOUR
    s = max(1, int(scale))
    img = np.repeat(np.repeat(img, s, axis=0), s, axis=1)
    for k in range(1, N_DIRECTIONS // N_PHI):
        line = k * N_PHI * s
        img[line - 1 if s > 1 else line, :] = (110, 110, 110)
        img[:, line - 1 if s > 1 else line] = (110, 110, 110)
    return img
