"""Preprocessing of measured BRDFs (Filip & Vavra 2014, Sections 3 and 5).

* `raw`: the 81 x 81 raw gonioreflectometer measurement, its file formats and its synthesis from
  tables and analytic materials.
* `resample`: periodic radial-basis-function resampling of raw data to the 6 x 48 x 6 x 48 grid.
* `highlights`: the highlight-aware step (specular and anisotropic highlights interpolated
  linearly and added to the measured samples before the RBF, Figure 4).
* `alignment`: anisotropy-axis alignment to a template (the shift ``s-hat`` of Section 5) and the
  canonical alignment slice of the sparse methods (Section 7).
"""

from __future__ import annotations

from brdfval.preprocessing.alignment import (
    align,
    alignment_slice_positions,
    default_template,
    estimate_shift,
    estimate_shift_from_slice,
    slice_values,
)
from brdfval.preprocessing.raw import (
    RawMeasurement,
    add_noise,
    raw_directions,
    raw_from_function,
    raw_from_material,
    raw_from_table,
    read_raw,
    write_raw,
)
from brdfval.preprocessing.resample import DEFAULT_RBF, RBFSettings, resample

__all__ = [
    "align",
    "alignment_slice_positions",
    "default_template",
    "estimate_shift",
    "estimate_shift_from_slice",
    "slice_values",
    "RawMeasurement",
    "add_noise",
    "raw_directions",
    "raw_from_function",
    "raw_from_material",
    "raw_from_table",
    "read_raw",
    "write_raw",
    "DEFAULT_RBF",
    "RBFSettings",
    "resample",
]
