"""Preprocessing of measured BRDFs (Filip & Vavra 2014, Sections 3 and 5).

* `raw`: the 81 x 81 raw gonioreflectometer measurement and its file format.
* `resample`: periodic radial-basis-function resampling of raw data to the 6 x 48 x 6 x 48 grid.
* `highlights`: the highlight-aware step (specular and anisotropic highlights interpolated
  linearly and added to the measured samples before the RBF).
* `alignment`: anisotropy-axis alignment to a template (the shift ``s-hat`` of Section 5) and the
  canonical alignment slice of the sparse methods (Section 7).
"""

from __future__ import annotations

from brdfval.preprocessing.alignment import (
    align,
    alignment_slice_positions,
    estimate_shift,
    estimate_shift_from_slice,
)

__all__ = [
    "align",
    "alignment_slice_positions",
    "estimate_shift",
    "estimate_shift_from_slice",
]
