"""The *oracle* bound of the template methods (Filip & Vavra 2014, Section 8, "Discussion").

"We also tested hard limits of the template-based methods by evaluation of all sampling patterns
for reconstruction of the query material's BRDF and selecting the one with the lowest error."
The oracle knows the query's full table: for every candidate database material it builds the
pattern *proposed1* would measure had it chosen that material (the same 90 initial samples, placed
adaptively on the query's own sweeps, and the same budget convention, ``budget``, and rule,
`brdfval.sampling.templates.compose_budget`), reconstructs the query from it and keeps
the best PSNR. The gap oracle - proposed1 measures how much a better choice of template could gain
(the paper: about 1 dB).

Each candidate is scored from its reconstruction at the 29,161 reciprocal samples
(`brdfval.reconstruction.reconstruct_samples`, `brdfval.data.metrics.psnr_at_samples`): the PSNR
of the assembled table, bit for bit, without assembling it (a third of a candidate's time).

``candidates`` limits the search to the nearest materials by proposed1's matching distance (each
candidate costs one full reconstruction); ``None`` searches every material, as the paper did.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from brdfval.data.metrics import psnr_at_samples
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.reconstruction import merge_duplicates, reconstruct_samples
from brdfval.reconstruction.subspaces import sample_values
from brdfval.sampling.adaptive import ADAPTIVE_PATTERN, AdaptiveParameters
from brdfval.sampling.measurement import Measurer, SamplingResult, make_result, rotate_positions
from brdfval.sampling.method import MethodContext, SamplingMethod
from brdfval.sampling.proposed1 import (
    BUDGETS,
    choose_template,
    initial_positions,
    measured_count,
    template_artefacts,
)
from brdfval.sampling.templates import TemplateLibrary, compose_budget

__all__ = ["oracle_pattern", "OracleParameters", "METHOD"]


def oracle_pattern(
    query: BRDFTable, library: TemplateLibrary, count: int, exclude: str | list[str] | None = None,
    candidates: int | None = None, budget: str = "paper",
) -> SamplingResult:
    """The best database pattern for ``query`` (the oracle; see the module docstring).

    ``budget`` as proposed1's (`brdfval.sampling.proposed1.BUDGETS`).

    Returns
    -------
    SamplingResult
        Pattern ``method="oracle"``; ``source_material`` the best template; ``info["psnr"]`` the
        PSNR of every candidate tried.
    """
    total = measured_count(count, budget)
    initial = initial_positions(query, library.template_slice)
    shift, initial_q = initial["shift"], initial["positions"]
    initial_al = rotate_positions(initial_q, -shift)
    _, dist = choose_template(library, initial_al, initial["values"], exclude)
    order = [int(i) for i in np.argsort(dist, kind="stable") if np.isfinite(dist[i])]
    if candidates is not None:
        order = order[: max(1, int(candidates))]
    truth = sample_values(query.values).T
    best = (-np.inf, None, None)
    scores: dict[str, float] = {}
    for i in order:
        full_al = compose_budget(initial_al, library.template_positions(i, count), total)
        full_q = rotate_positions(full_al, shift)
        ids, values = merge_duplicates(full_q, query.at(full_q))
        score = psnr_at_samples(truth, reconstruct_samples(ids, values).T)
        scores[library.names[i]] = round(float(score), 4)
        if score > best[0]:
            best = (score, i, full_q)
    _, i, full_q = best
    return make_result(
        full_q, query.at(full_q), method="oracle", source_material=library.names[i],
        parameters={"template": library.names[i], "alignment_shift": int(shift),
                    "candidates": len(order), "initial": int(len(initial_q)), "budget": budget,
                    "uncounted": total - int(count),
                    "excluded": sorted([exclude] if isinstance(exclude, str) else list(exclude or []))},
        info={"psnr": scores, "proposed1_choice": library.names[order[0]]},
    )


# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class OracleParameters:
    """Parameters of the oracle bound."""

    passes: int = field(default=AdaptiveParameters().passes, metadata={
        "help": "refinement passes of the candidates' adaptive patterns", "shared": "passes"})
    candidates: int | None = field(default=None, metadata={
        "help": "templates tried, nearest first (None: all, as the paper)", "minimum": 1})
    budget: str = field(default="paper", metadata={
        "help": "proposed1's budget convention: 'paper' (the 42 matching samples on top of the count) "
                "or 'strict'", "choices": BUDGETS})


def _select(measurer: Measurer, context: MethodContext) -> SamplingResult:
    """The best database pattern for the query; it reads the query's whole table, not the measurer."""
    if context.truth is None:
        raise BRDFValueError("the oracle needs the query's full table (it is a bound, not a measurement)")
    templates = AdaptiveParameters(passes=context.parameters.passes)
    library = context.resources.library(ADAPTIVE_PATTERN, templates)
    return oracle_pattern(context.truth, library, context.count, context.excluded,
                          candidates=context.parameters.candidates, budget=context.parameters.budget)


METHOD = SamplingMethod(
    name="oracle",
    kind="bound",
    summary="bound: the best database pattern for the query (needs its table)",
    parameters=OracleParameters,
    select=_select,
    artefacts=template_artefacts,
    learns_from_database=True,
    leave_one_out=True,
    modules=(__name__,),
    style={"color": "grey", "ls": "--"},
)
