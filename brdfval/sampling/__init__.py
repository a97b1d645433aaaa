"""Sparse sampling patterns (Filip & Vavra 2014, Sections 6-8).

`METHODS` (`brdfval.sampling.registry`) holds every sampling method as a
`brdfval.sampling.method.SamplingMethod`: its kind, parameters, selection, reconstruction,
shared artefacts and code identity. One module per method: `adaptive` (Algorithm 1), `uniform`,
`global_pattern`, `lincomb`, `slices`, `proposed1` (Algorithm 2), `proposed2` (Algorithm 3),
`oracle`.
"""

from __future__ import annotations

from brdfval.sampling.adaptive import DEFAULT_PASSES, Algorithm1, adaptive_pattern, adaptive_patterns
from brdfval.sampling.global_pattern import alignment_sample_ids, global_pattern, global_patterns
from brdfval.sampling.method import MethodContext, SamplingMethod, make_parameters
from brdfval.sampling.registry import (
    METHODS,
    default_methods,
    get_method,
    live_methods,
    reference_method,
    register_method,
    sample_source,
    sample_table,
)
from brdfval.sampling.uniform import uniform_pattern, uniform_patterns

__all__ = [
    "METHODS",
    "PAPER_COUNTS",
    "DEFAULT_PASSES",
    "SamplingMethod",
    "MethodContext",
    "make_parameters",
    "register_method",
    "get_method",
    "default_methods",
    "live_methods",
    "reference_method",
    "sample_table",
    "sample_source",
    "Algorithm1",
    "adaptive_pattern",
    "adaptive_patterns",
    "global_pattern",
    "global_patterns",
    "uniform_pattern",
    "uniform_patterns",
    "alignment_sample_ids",
]

#: The sample counts studied in the paper (Section 8, Fig. 7): the default of every command.
PAPER_COUNTS: tuple[int, ...] = (297, 466, 911, 1438, 2007)
