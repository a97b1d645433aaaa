"""Sparse sampling patterns (Filip & Vavra 2014, Sections 6-8).

`METHODS` maps a method name to a function making a `SamplingPattern`; every function takes the
sample ``count`` as keyword and the data it needs (``table`` for per-material methods, ``db`` for
database-driven ones). Other methods (proposed1, proposed2, lin.comb., slices) register here too.
"""

from __future__ import annotations

from collections.abc import Callable

from brdfval.sampling.adaptive import DEFAULT_PASSES, Algorithm1, adaptive_pattern
from brdfval.sampling.global_pattern import alignment_sample_ids, global_pattern
from brdfval.sampling.uniform import uniform_pattern, uniform_patterns

__all__ = [
    "METHODS",
    "PAPER_COUNTS",
    "DEFAULT_PASSES",
    "Algorithm1",
    "adaptive_pattern",
    "global_pattern",
    "uniform_pattern",
    "uniform_patterns",
    "alignment_sample_ids",
    "register_method",
]

#: The sample counts studied in the paper (Section 8, Fig. 7): the default of every command.
PAPER_COUNTS: tuple[int, ...] = (297, 466, 911, 1438, 2007)

#: name -> function; ``adaptive(table, count)``, ``global(db, count)``, ``uniform(count, db)``.
METHODS: dict[str, Callable] = {
    "adaptive": adaptive_pattern,
    "global": global_pattern,
    "uniform": uniform_pattern,
}


def register_method(name: str, function: Callable) -> None:
    """Add a sampling method to `METHODS` (for the modules of other methods)."""
    METHODS[name] = function


from brdfval.sampling.template_methods import register_template_methods  # noqa: E402

register_template_methods(register_method)
