"""*linbasis*: a linear basis of the aligned database, a sample set chosen for it, ridge coefficients.

After Ali et al. 2012 ("Toward Efficient Acquisition of BRDFs with Fewer Samples", ACCV, the
paper's [ASOS12]), which Filip & Vavra 2014 compared and found "nearly similar" to lin.comb.
(Section 8: "The linear combination-based [MPBM03b] and linear basis-based [ASOS12] sampling
estimation techniques gave nearly similar results"). Of Ali et al. only the abstract could be
read (the `search` tool's stored copy): "a compact representation in the form of basis is
computed for a large database of densely measured materials. Using these basis and an iterative
optimization process, an appropriate set of sampling directions necessary for acquiring
reflectance of new materials are selected. Finally, the measured data using selected sampling
directions is projected onto the compact basis to obtain weighting factors for linearly
representing new material". Their 2-D bivariate (isotropic) parameterisation does not apply to
anisotropic tables; the basis here is of the aligned 4-D tables, as lin.comb.'s combination is.

Basis (`linbasis_basis`). Every database material but the left-out query, aligned to the
template's anisotropy axis (Section 5, `brdfval.sampling.templates.TemplateLibrary`), gives three
rows, its R, G and B values at the 29,161 reciprocal samples, each scaled to unit RMS (the tables
are on relative, uncalibrated scales). The basis is the first ``components`` right singular
vectors of that matrix (principal components, uncentred: with unit-RMS rows a mean component
would only repeat the first; a query of any brightness is a combination of them). The text gives
no count; ``components`` is a parameter (default `DEFAULT_COMPONENTS`, chosen by measurement:
``benchmarks/RESULTS.md``, "Sampling-method comparison", linbasis).

Sample set (`linbasis_sample_ids`): the 48 alignment samples first (as every database method,
Section 8), then the greedy D-optimal choice of lin.comb. (`brdfval.sampling.lincomb.
lincomb_sample_ids`: the largest leverage, which keeps the restricted basis matrix well
conditioned) on the ``components`` basis rows, "the same conditioning criterion as lin.comb.".

Coefficients (`linbasis_reconstruct`): per RGB channel, ridge least squares of the measured
values on the basis at the measured samples, the strength chosen by generalised
cross-validation (`brdfval.sampling.lincomb.ridge_gcv`); the table is the basis combination,
negative values clamped to 0, rotated back to the query's frame.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions, reciprocal_sample_id
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import alignment_slice_positions, estimate_shift_from_slice
from brdfval.reconstruction import assemble_table
from brdfval.sampling.lincomb import lincomb_sample_ids, resumable_sample_ids, ridge_gcv
from brdfval.sampling.measurement import SamplingResult, Steps, make_result, rotate_positions
from brdfval.sampling.method import MethodContext, SamplingMethod
from brdfval.sampling.templates import TemplateLibrary

__all__ = [
    "DEFAULT_COMPONENTS",
    "linbasis_basis",
    "linbasis_sample_ids",
    "linbasis_steps",
    "linbasis_reconstruct",
    "LinbasisParameters",
    "METHOD",
]

#: Basis size by default (see the module docstring).
DEFAULT_COMPONENTS = 128

_RP = reciprocal_positions()
_CACHE: OrderedDict[tuple, tuple[TemplateLibrary, NDArray]] = OrderedDict()
_ROWS: dict[str, tuple[TemplateLibrary, NDArray]] = {}


def _excluded(exclude: str | list[str] | tuple[str, ...] | None) -> tuple[str, ...]:
    return tuple(sorted([exclude] if isinstance(exclude, str) else list(exclude or [])))


def _unit_rms_rows(library: TemplateLibrary) -> NDArray:
    """Every material's R, G and B rows ``(3N, 29161)``, each scaled to unit RMS (kept for one library).

    Row by row the same values as scaling the rows of the materials kept, so a basis made from
    these rows is the one made from the kept materials' own (each row's scale is its own).
    """
    hit = _ROWS.get("rows")
    if hit is not None and hit[0] is library:
        return hit[1]
    rows = np.moveaxis(library.samples, 2, 1).reshape(-1, N_RECIPROCAL_SAMPLES)
    rows /= np.maximum(np.sqrt(np.mean(rows**2, axis=1, keepdims=True)), 1e-300)
    _ROWS["rows"] = (library, rows)
    return rows


def linbasis_basis(library: TemplateLibrary, components: int = DEFAULT_COMPONENTS,
                   exclude: str | list[str] | None = None) -> NDArray:
    """The ``(k, 29161)`` orthonormal basis of the aligned database without ``exclude``.

    ``k = min(components, 3 * materials)``; rows ordered by decreasing singular value. The last
    two bases are kept (a method's selection and reconstruction use the same one).
    """
    key = (id(library), _excluded(exclude), int(components))
    if key in _CACHE and _CACHE[key][0] is library:
        _CACHE.move_to_end(key)
        return _CACHE[key][1]
    keep = ~library.exclude_mask(exclude)
    if not keep.any():
        raise BRDFValueError("linbasis has no database material left after the exclusion")
    if int(components) < 1:
        raise BRDFValueError(f"linbasis needs at least one basis component, got {components}")
    rows = _unit_rms_rows(library)[np.repeat(keep, 3)]  # (3M, n_s)
    gram = rows @ rows.T
    evals, evecs = np.linalg.eigh(gram)
    order = np.argsort(evals)[::-1]
    k = min(int(components), int(np.sum(evals > evals.max() * 1e-12)))
    top = order[:k]
    basis = (evecs[:, top].T @ rows) / np.sqrt(evals[top])[:, None]
    _CACHE[key] = (library, basis)
    while len(_CACHE) > 2:
        _CACHE.popitem(last=False)
    return basis


def linbasis_sample_ids(basis: ArrayLike, count: int, initial: ArrayLike = ()) -> NDArray:
    """``count`` sample ids for ``basis`` (``initial`` first), lin.comb.'s D-optimal criterion."""
    return lincomb_sample_ids(basis, count, initial)


def linbasis_steps(library: TemplateLibrary, count: int, exclude: str | list[str] | None = None,
                   components: int = DEFAULT_COMPONENTS) -> Steps:
    """linbasis as a step generator: the alignment slice, then the sample set for the basis.

    The set is chosen in the aligned frame for the basis of the database without ``exclude`` and
    measured on the query rotated by the shift estimated from its alignment slice.
    """
    align_q = np.asarray(alignment_slice_positions(), dtype=np.int64)
    v_align = yield align_q
    shift = estimate_shift_from_slice(v_align, library.template_slice)
    align_al = rotate_positions(align_q, -shift)
    init = reciprocal_sample_id(align_al)
    init = init[np.sort(np.unique(init, return_index=True)[1])]
    basis = linbasis_basis(library, components, exclude)
    # the basis is one per (library, exclusion, components): searches resume across counts
    ids = resumable_sample_ids(library, ("linbasis", _excluded(exclude), int(components)), lambda: basis,
                               count, init)
    rest_q = rotate_positions(_RP[ids[len(init):]], shift)
    v_rest = yield rest_q
    return make_result(
        np.concatenate([align_q, rest_q]), np.concatenate([v_align, v_rest]), method="linbasis",
        source_material="database",
        parameters={"alignment_shift": int(shift), "excluded": list(_excluded(exclude)),
                    "components": int(len(basis))},
    )


def linbasis_reconstruct(library: TemplateLibrary, positions: ArrayLike, values: ArrayLike, shift: int,
                         exclude: str | list[str] | None = None, components: int = DEFAULT_COMPONENTS,
                         name: str = "linbasis") -> BRDFTable:
    """The query as a ridge (GCV) combination of the basis (module docstring).

    Parameters
    ----------
    library
        The aligned database; materials in ``exclude`` are left out of the basis.
    positions, values
        Query-frame positions ``(m, 4)`` and their measured RGB ``(m, 3)``.
    shift
        The query's alignment shift (the pattern's ``alignment_shift``).
    components
        Basis size (the pattern's ``components``).
    """
    basis = linbasis_basis(library, components, exclude)
    ids = reciprocal_sample_id(rotate_positions(positions, -int(shift)))
    y = np.asarray(values, dtype=np.float64).reshape(-1, 3)
    weights, lambdas = ridge_gcv(basis[:, ids].T, y)
    out = np.maximum(basis.T @ weights, 0.0)
    table = BRDFTable(assemble_table(out), name=name).rotated(int(shift))
    table.metadata.update({"linbasis_lambdas": [float(x) for x in lambdas], "components": int(len(basis))})
    return table


# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinbasisParameters:
    """Parameters of linbasis."""

    components: int = field(default=DEFAULT_COMPONENTS, metadata={
        "help": "basis size: leading principal components of the aligned database", "minimum": 1})


def _steps(context: MethodContext) -> Steps:
    return linbasis_steps(context.resources.library(), context.count, context.excluded,
                          components=context.parameters.components)


def _reconstruct(result: SamplingResult, context: MethodContext) -> BRDFTable:
    """The basis combination, the basis made without what the selection left out."""
    p = result.pattern.parameters
    return linbasis_reconstruct(context.resources.library(), result.pattern.positions, result.values,
                                int(p.get("alignment_shift", 0)), exclude=p.get("excluded") or None,
                                components=int(p.get("components", context.parameters.components)),
                                name=context.name or "linbasis_reconstruction")


METHOD = SamplingMethod(
    name="linbasis",
    kind="measurement",
    summary="principal-component basis of the aligned database, a D-optimal sample set for it, "
            "ridge (GCV) coefficients (Ali et al. 2012)",
    parameters=LinbasisParameters,
    steps=_steps,
    reconstruct=_reconstruct,
    learns_from_database=True,
    leave_one_out=True,
    modules=(__name__,),
    style={"color": "darkorange"},
)
