"""The *global* pattern: Algorithm 1 driven by a whole database (Filip & Vavra 2014, Sections 6, 8).

"We also used Algorithm 1 for derivation of a fixed sampling pattern approximating entire BRDF
database ... we use all 150 BRDFs instead of using a single BRDF" (Section 6), and "Methods
global, ... allocate the first 48 samples for anisotropic axis alignment" (Section 8).

The truth of `brdfval.sampling.adaptive.Algorithm1` becomes the database stacked along columns
(``3 * M`` columns for ``M`` materials): the error of a node is summed over the materials, the
subspace PSNR is over the whole database, and every spline update solves all materials at once.
The 48 samples of the alignment slice (`brdfval.preprocessing.alignment.alignment_slice_positions`,
the one definition of that slice) are placed first and never removed; they count towards ``count``.
Step 1 then adds one sample to each subspace the slice does not touch.

By default every material is first rotated onto the anisotropy axis of the alignment template
(Section 5), so the pattern lives in the aligned frame, as the template methods' patterns do: to
measure a query, read its 48 slice samples first and place the rest with `pattern_for_query`; the
materials' errors are summed on their own (relative) scales, as the paper's PSNR is.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import reciprocal_positions, reciprocal_sample_id
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import align as align_table
from brdfval.preprocessing.alignment import alignment_slice_positions, estimate_shift_from_slice
from brdfval.reconstruction.subspaces import subspaces
from brdfval.sampling._database import database_names, database_truth
from brdfval.sampling.adaptive import DEFAULT_PASSES, Algorithm1
from brdfval.sampling.measurement import Measurer, SamplingResult, rotate_positions
from brdfval.sampling.method import (
    Artefact,
    MethodContext,
    PatternProducer,
    SamplingMethod,
    check_counts,
    check_passes,
)

__all__ = ["global_pattern", "global_patterns", "alignment_sample_ids", "rotate_pattern", "pattern_for_query",
           "GlobalParameters", "GLOBAL_PATTERN", "METHOD"]


def alignment_sample_ids() -> np.ndarray:
    """Reciprocal-sample ids of the 48-sample alignment slice reserved by *global*."""
    return np.unique(reciprocal_sample_id(alignment_slice_positions()))


def global_pattern(
    db: Any,
    count: int,
    passes: int = DEFAULT_PASSES,
    workers: int = 2,
    progress: bool = False,
    reserve_alignment: bool = True,
    align: bool = True,
    compress: float | None = 1e-9,
) -> SamplingPattern:
    """One fixed pattern of ``count`` samples for every material of ``db`` (Algorithm 1 on a database).

    Parameters
    ----------
    db
        `brdfval.data.database.Database` or a sequence of `BRDFTable`.
    count
        Number of reciprocal samples, including the 48 alignment samples.
    passes
        Refinement passes (steps 6-7).
    workers
        Threads of the linear algebra (BLAS) used by the spline updates.
    reserve_alignment
        Place the alignment slice first and keep it (the paper's setting).
    align
        Rotate every material onto the alignment template's anisotropy axis first
        (`brdfval.preprocessing.alignment.align`, Section 5), so the pattern is in the aligned frame.
    compress
        Energy fraction dropped when compressing the stacked truth (`Algorithm1`); the
        benchmark records its effect on the PSNR. None: no compression.
    """
    (pattern,) = global_patterns(db, [count], passes=passes, workers=workers, progress=progress,
                                 reserve_alignment=reserve_alignment, align=align, compress=compress)
    return pattern


def global_patterns(
    db: Any,
    counts: Iterable[int],
    passes: int = DEFAULT_PASSES,
    workers: int = 2,
    progress: bool = False,
    reserve_alignment: bool = True,
    align: bool = True,
    compress: float | None = 1e-9,
) -> list[SamplingPattern]:
    """`global_pattern` for several counts in one run of Algorithm 1 (`Algorithm1.run_counts`).

    The database is aligned, stacked and compressed once and the samples are added once, up to
    the largest count; each pattern is exactly ``global_pattern(db, count, ...)`` (parameters as
    there, plus ``seconds``, the count's share of the run). Memory: one copy of the algorithm's
    state besides the original while a smaller count is refined.
    """
    reserved = alignment_sample_ids() if reserve_alignment else np.empty(0, dtype=np.int64)
    # Algorithm 1's own bounds, checked before the database is aligned and stacked (minutes)
    minimum = len(reserved) + sum(1 for s in subspaces() if not np.isin(s.sample_ids, reserved).any())
    why = (f"the {len(reserved)} alignment samples and one in each other subspace" if len(reserved)
           else "one per subspace")
    counts, passes = check_counts(counts, minimum, why), check_passes(passes)
    transform = None
    if align:

        def transform(table):
            return align_table(table)[0]

    truth = database_truth(db, transform)
    with threadpool_limits(limits=max(1, int(workers))):
        algo = Algorithm1(truth, reserved=reserved, compress=compress)
        del truth
        results = algo.run_counts(counts, passes=passes, progress=progress)
    names = database_names(db)
    return [
        SamplingPattern(
            reciprocal_positions()[r.sample_ids],
            method="global",
            source_material=f"database of {len(names)} materials",
            parameters={
                "passes": passes,
                "reserved_alignment_samples": int(len(reserved)),
                "compress": compress,
                "aligned": bool(align),
                "materials": len(names),
                "psnr_history": [[k, round(v, 4)] for k, v in r.history],
                "seconds": round(r.seconds, 4),
            },
        )
        for r in results
    ]


def rotate_pattern(pattern: SamplingPattern, steps: int) -> SamplingPattern:
    """The pattern for a specimen rotated by ``steps`` azimuth steps (``table.rotated(steps)``).

    Its positions are `brdfval.sampling.measurement.rotate_positions` of the pattern's; the total
    rotation is recorded as the parameter ``rotation_steps``.
    """
    params = dict(pattern.parameters)
    params["rotation_steps"] = int(params.get("rotation_steps", 0)) + int(steps)
    return SamplingPattern(rotate_positions(pattern.positions, steps), method=pattern.method,
                           source_material=pattern.source_material, parameters=params)


def pattern_for_query(pattern: SamplingPattern, slice_values: np.ndarray) -> SamplingPattern:
    """A *global* pattern (aligned frame) placed on a query from its 48 alignment-slice values.

    The query's rotation ``s`` relative to the alignment template is estimated from the slice
    (`brdfval.preprocessing.alignment.estimate_shift_from_slice`, Section 5); the pattern is
    rotated by ``s``. The slice itself is rotation-invariant as a set, so it stays in the pattern.
    """
    return rotate_pattern(pattern, estimate_shift_from_slice(slice_values))



# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class GlobalParameters:
    """Parameters of the global pattern (Algorithm 1 on the database)."""

    passes: int = field(default=DEFAULT_PASSES,
                        metadata={"help": "refinement passes of Algorithm 1 on the database"})
    align: bool = field(default=True, metadata={"help": "align the database onto the template's axis first"})
    compress: float | None = field(default=1e-9,
                                   metadata={"help": "energy fraction dropped from the stacked truth",
                                             "minimum": 0.0})


def _compute_patterns(db: Any, counts: list[int], parameters: dict[str, Any], progress: bool = False,
                      threads: int = 2) -> list[SamplingPattern]:
    if db is None:
        raise BRDFValueError("the global pattern needs a database")
    return global_patterns(db, counts, passes=int(parameters["passes"]), workers=threads, progress=progress,
                           align=bool(parameters["align"]), compress=parameters["compress"])


#: The global pattern of a database and count (in the aligned frame). ``batch_counts``: the
#: experiment asks for every count at once, and one run serves them (`global_patterns`: the
#: database is aligned, stacked and compressed once, the samples added once).
GLOBAL_PATTERN = PatternProducer("global", modules=(__name__,), compute=_compute_patterns, batch_counts=True)


def _artefacts(context: MethodContext) -> list[Artefact]:
    return [Artefact.of(GLOBAL_PATTERN, context.count, context.parameters)]


def _select(measurer: Measurer, context: MethodContext) -> SamplingResult:
    """The alignment slice first, then the database's pattern turned onto the query (Section 8)."""
    (artefact,) = _artefacts(context)
    pattern = context.resources.pattern(artefact, progress=context.progress)
    if context.parameters.align:
        pattern = pattern_for_query(pattern, measurer.measure(alignment_slice_positions()))
    return SamplingResult(pattern, measurer.measure(pattern.positions))


METHOD = SamplingMethod(
    name="global",
    kind="fixed",
    summary="Algorithm 1 on the whole (aligned) database: one pattern for every query (Sections 6, 8)",
    parameters=GlobalParameters,
    select=_select,
    artefacts=_artefacts,
    learns_from_database=True,
    modules=(__name__,),
    style={"color": "tab:brown"},
)
