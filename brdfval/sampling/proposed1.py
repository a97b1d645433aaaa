"""Template-based sampling *proposed1* (Filip & Vavra 2014, Section 7, Algorithm 2).

1. Measure the 48 samples of the alignment slice
   (`brdfval.preprocessing.alignment.alignment_slice_positions`) and estimate the query's
   anisotropy-axis rotation from them (`estimate_shift_from_slice`).
2. "Record additional 42 samples adaptively along four slices perpendicular to specular
   highlights in a single reciprocal subspace at illumination/view elevations 60 deg"
   (Algorithm 2, step 1): the four slices are swept, and represented adaptively by 42 knots
   (below).
3. "Find the most similar (L1 norm) material M from database based on 90 samples already taken"
   (step 2): the database material whose aligned luminance at these 90 positions is nearest in L1
   after the least-squares fit ``L_U ~ a + k L_D`` (`brdfval.sampling.matching`), the query itself
   excluded (leave-one-out).
4. "Measure BRDF using the pattern of the material M" (step 3): that material's precomputed
   *adaptive* pattern (Algorithm 1) of the requested count, rotated onto the query's axis.

The four matching slices. In the 60/60 subspace the specular highlight is the line
``phi_v = phi_i + 180``; a slice perpendicular to it is a diagonal slice ``phi_i + phi_v = c``
(`brdfval.sampling.slices`). The four cross the specular line at ``phi_i = 0, 45, 90, 135``
degrees in the aligned frame (`MATCHING_CROSSINGS`: ``c = 24, 36, 0, 12`` steps; with their
reciprocal twins they meet it every 45 degrees), so that they cut the anisotropic highlights at
known angles; the text gives no positions. "These measurements rely on the concept of BRDF slices
[FVH*13] (see Fig. 2-c), that can be recorded by continuous azimuthal movements of light and
camera" (Section 7): each slice is one sweep, in the query's frame (rotated by its shift), and
"adaptively" is the slices method's adaptive representation (`brdfval.sampling.slices.
represent_slices`): the slices' brightest nodes, then the node the piecewise-linear
representation misses most, until 42 knots; the alignment slice's samples where it crosses the
four slices are knots already and not among the 42. "An advantage of the method proposed1 ...
is that it does not require any on the fly data analysis during the measurement" (Section 8):
the sweeps are fixed movements, and the knots are chosen after them.

Budget (`BUDGETS`). The paper: the 48 alignment samples are "subtracted from the available count
of samples in all tested sampling methods" (Section 7) and nothing else, so the 42 matching
samples come on top of the count: ``budget="paper"`` (the default) measures ``count + 42``
distinct samples (the pattern's ``uncounted``: 42). ``budget="strict"`` counts every sample
measured: exactly ``count``. In both, the initial samples displace the template pattern's
samples nearest to them (`brdfval.sampling.templates.compose_budget`), and every measured sample
is used by the reconstruction. The swept nodes of the four slices that are not knots are read
but not counted, as in the slices method (``info["swept_ids"]``).

Reconstruction: thin-plate splines from the measured pattern (`brdfval.reconstruction`).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from brdfval.data.grid import N_PHI, N_RECIPROCAL_SAMPLES, reciprocal_positions, reciprocal_sample_id
from brdfval.data.table import BRDFTable, luminance
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import (
    SLICE_OFFSET_STEPS,
    SLICE_THETA_INDEX,
    alignment_slice_positions,
    estimate_shift_from_slice,
)
from brdfval.sampling.adaptive import ADAPTIVE_PATTERN, AdaptiveParameters
from brdfval.sampling.matching import match_distances
from brdfval.sampling.measurement import Steps, make_result, rotate_positions
from brdfval.sampling.method import Artefact, MethodContext, SamplingMethod
from brdfval.sampling.slices import SliceSpec, represent_slices
from brdfval.sampling.templates import TemplateLibrary, compose_budget

_RP = reciprocal_positions()

__all__ = [
    "MATCHING_THETA_INDEX",
    "MATCHING_CROSSINGS",
    "N_MATCHING",
    "BUDGETS",
    "ALIGNMENT_SLICE",
    "matching_slices",
    "initial_steps",
    "initial_positions",
    "proposed1_steps",
    "choose_template",
    "measured_count",
    "Proposed1Parameters",
    "template_artefacts",
    "METHOD",
]

#: Elevation index of the matching subspace (60/60 degrees).
MATCHING_THETA_INDEX = 4
#: ``phi_i`` index where each of the four slices crosses the specular line (0, 45, 90, 135 deg).
MATCHING_CROSSINGS = (0, 6, 12, 18)
#: Number of matching samples (Algorithm 2, step 1).
N_MATCHING = 42
#: The alignment slice as a slice (`alignment_slice_positions` in sweep order).
ALIGNMENT_SLICE = SliceSpec(SLICE_THETA_INDEX, SLICE_THETA_INDEX, "axial", N_PHI // 2 + SLICE_OFFSET_STEPS)
#: Budget conventions: ``paper`` (only the 48 alignment samples are within the count) and
#: ``strict`` (every measured sample is).
BUDGETS = ("paper", "strict")


def matching_slices() -> tuple[SliceSpec, ...]:
    """The four slices of step 1 in the aligned frame (diagonal slices of the 60/60 subspace)."""
    t = MATCHING_THETA_INDEX
    return tuple(SliceSpec(t, t, "diagonal", (2 * m + N_PHI // 2) % N_PHI) for m in MATCHING_CROSSINGS)


def _rotated_sweep(spec: SliceSpec, shift: int) -> NDArray:
    """A slice's sweep in the query frame: both azimuths turned by ``shift`` (sweep order kept)."""
    p = spec.positions().copy()
    p[:, [1, 3]] = (p[:, [1, 3]] + int(shift)) % N_PHI
    return p


def measured_count(count: int, budget: str) -> int:
    """Distinct samples proposed1 measures for a requested ``count`` under ``budget``."""
    if budget not in BUDGETS:
        raise BRDFValueError(f"proposed1 budget {budget!r}: expected one of {', '.join(BUDGETS)}")
    return int(count) + (N_MATCHING if budget == "paper" else 0)


def initial_steps(template_slice: NDArray) -> Generator[NDArray, NDArray, dict]:
    """Steps 1-2 as a step generator: the alignment slice, then the four swept slices.

    Returns a dict: ``shift``; ``positions`` and ``values``: the 90 initial samples (query frame,
    alignment first); ``swept_ids``: every id read; ``sweeps``: the slices swept, the alignment
    slice and the four (``[ti, tv, kind, offset]`` in the query frame).
    """
    align_q = np.asarray(alignment_slice_positions(), dtype=np.int64)
    v_align = np.asarray((yield align_q), dtype=np.float64).reshape(-1, 3)
    shift = estimate_shift_from_slice(v_align, template_slice)
    specs = matching_slices()
    swept = np.zeros((N_RECIPROCAL_SAMPLES, 3))
    swept[reciprocal_sample_id(align_q)] = v_align
    sweeps = [ALIGNMENT_SLICE]  # one turn of the specimen, the same slice in every frame
    for spec in specs:
        sweep = _rotated_sweep(spec, shift)
        swept[reciprocal_sample_id(sweep)] = np.asarray((yield sweep), dtype=np.float64).reshape(-1, 3)
        sweeps.append(SliceSpec(spec.ti, spec.tv, spec.kind, (spec.offset + 2 * shift) % N_PHI))
    ids = np.stack([reciprocal_sample_id(s.positions()) for s in sweeps[1:]])
    knots = represent_slices(ids, swept, N_MATCHING, known=reciprocal_sample_id(align_q))
    positions = np.concatenate([align_q, _RP[knots]])
    return {"shift": int(shift), "positions": positions,
            "values": np.concatenate([v_align, swept[knots]]),
            "swept_ids": np.unique(np.concatenate([ids.ravel(), reciprocal_sample_id(align_q)])),
            "sweeps": [s.to_list() for s in sweeps]}


def initial_positions(table: BRDFTable, template_slice: NDArray) -> dict:
    """`initial_steps` run on a stored table (the oracle's view of proposed1's first 90 samples)."""
    steps = initial_steps(template_slice)
    try:
        positions = next(steps)
        while True:
            positions = steps.send(table.at(positions))
    except StopIteration as stop:
        return stop.value


def choose_template(library: TemplateLibrary, aligned_positions: NDArray, values: NDArray,
                    exclude: str | list[str] | None) -> tuple[int, NDArray]:
    """Index of the nearest library material (Section 7, i-hat) and all distances."""
    result = match_distances(luminance(values, axis=1), library.luminance_at(aligned_positions),
                             library.exclude_mask(exclude))
    if not np.isfinite(result.distances).any():
        raise BRDFValueError("no database material is left to choose from (all excluded)")
    return result.best, result.distances


def proposed1_steps(library: TemplateLibrary, count: int, exclude: str | list[str] | None = None,
                    budget: str = "paper") -> Steps:
    """Algorithm 2 as a step generator (see `brdfval.sampling.measurement`).

    Parameters
    ----------
    library
        The aligned database with its adaptive patterns (`TemplateLibrary.pattern_source`).
    count
        The sample budget (`measured_count` samples are measured: see the module docstring).
    exclude
        Material name(s) never chosen as template (the query in leave-one-out experiments).
    budget
        ``"paper"`` or ``"strict"`` (`BUDGETS`).

    Yields
    ------
    ndarray
        Query-frame positions to measure: the alignment slice, the four matching slices (one sweep
        each), the rest of the pattern.

    Returns
    -------
    SamplingResult
        Pattern ``method="proposed1"``, ``source_material`` the chosen template, parameters
        ``alignment_shift``, ``template``, ``initial`` (90), ``budget``, ``uncounted`` (samples
        measured beyond ``count``: 42 or 0) and ``sweeps``; ``info["swept_ids"]``: every id read.
    """
    total = measured_count(count, budget)
    initial = yield from initial_steps(library.template_slice)
    shift = initial["shift"]
    initial_q = initial["positions"]
    initial_al = rotate_positions(initial_q, -shift)
    best, dist = choose_template(library, initial_al, initial["values"], exclude)
    full_al = compose_budget(initial_al, library.template_positions(best, count), total)
    rest_q = rotate_positions(full_al[len(initial_al):], shift)
    v_rest = yield rest_q
    finite = np.isfinite(dist)
    order = np.argsort(np.where(finite, dist, np.inf))
    return make_result(
        np.concatenate([initial_q, rest_q]),
        np.concatenate([initial["values"], v_rest]),
        method="proposed1",
        source_material=library.names[best],
        parameters={
            "template": library.names[best],
            "alignment_shift": int(shift),
            "initial": int(len(initial_q)),
            "budget": budget,
            "uncounted": total - int(count),
            "sweeps": initial["sweeps"],
            "excluded": sorted([exclude] if isinstance(exclude, str) else list(exclude or [])),
        },
        info={"ranking": [library.names[i] for i in order[: min(10, int(finite.sum()))]],
              "distance": float(dist[best]), "swept_ids": initial["swept_ids"]},
    )


# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Proposed1Parameters:
    """Parameters of proposed1: those of its database materials' adaptive patterns."""

    passes: int = field(default=AdaptiveParameters().passes, metadata={
        "help": "refinement passes of the database materials' adaptive patterns", "shared": "passes"})
    budget: str = field(default="paper", metadata={
        "help": "'paper': only the 48 alignment samples are within the count (the 42 matching samples "
                "come on top, Section 7); 'strict': every measured sample is", "choices": BUDGETS})


def template_artefacts(context: MethodContext) -> list[Artefact]:
    """The adaptive pattern of every database material at the count (proposed1's and the
    oracle's templates), with Algorithm 1's ``passes`` of ``context.parameters``."""
    adaptive = AdaptiveParameters(passes=context.parameters.passes)
    template = Artefact.of(ADAPTIVE_PATTERN, context.count, adaptive)
    return [replace(template, material=name) for name in context.resources.database.names]


def _steps(context: MethodContext) -> Steps:
    templates = AdaptiveParameters(passes=context.parameters.passes)
    library = context.resources.library(ADAPTIVE_PATTERN, templates)
    return proposed1_steps(library, context.count, context.excluded, budget=context.parameters.budget)


METHOD = SamplingMethod(
    name="proposed1",
    kind="measurement",
    summary="template-based, Algorithm 2: 90 initial samples choose a database pattern",
    parameters=Proposed1Parameters,
    steps=_steps,
    artefacts=template_artefacts,
    learns_from_database=True,
    leave_one_out=True,
    modules=(__name__,),
    style={"color": "red"},
)
