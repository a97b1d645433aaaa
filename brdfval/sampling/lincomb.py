"""*lin.comb.*: a fixed sample set and reconstruction as a linear combination of database BRDFs.

After Matusik et al. 2003 ("Efficient isotropic BRDF measurement"), as Filip & Vavra 2014 use it
for comparison (Section 8): an unknown BRDF is assumed to be a linear combination of the
database materials; it is measured at a fixed set of samples chosen on the database so that the
linear system is well conditioned, and reconstructed everywhere from the combination weights.

Sample set (`lincomb_sample_ids`). Let ``c_j`` be the column of the database matrix at
reciprocal sample ``j`` (aligned luminance of every basis material, each material normalised to
unit RMS). Samples are added greedily, each time the one that most increases
``log det(eps I + sum_selected c c^T)`` (a D-optimal design: the one with the largest leverage
``c_j^T M^-1 c_j``), which keeps the smallest singular values of the restricted matrix away
from zero. ``M^-1`` is updated by Sherman-Morrison after every pick. Each iteration refreshes all
leverages with one product over the whole matrix and then takes ``batch`` (64) samples by exact
greedy steps within the ``8 * batch`` best candidates (about 33 iterations at 2007 samples, as
many as the paper's search). The 48 alignment samples are taken first (Section
8: lin.comb. allocates them for alignment as the template methods do). The paper's search took
a day for 33 iterations of its optimisation; see ``benchmarks/bench_methods.py``.

Reconstruction (`lincomb_reconstruct`). For each RGB channel, ridge (Tikhonov) least squares
``w = argmin |A w - y|^2 + lambda |w|^2`` over the basis materials' aligned values ``A`` at the
measured samples, with ``lambda`` chosen per channel by generalised cross-validation (GCV) on the
query's own samples over a logarithmic grid (one SVD of ``A``); the table is then ``sum_i w_i
B_i``, negative values clamped to 0, rotated back to the query's frame.

Leave-one-out: both the sample set and the basis exclude the query (``exclude``).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions, reciprocal_sample_id
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import alignment_slice_positions, estimate_shift_from_slice
from brdfval.reconstruction import assemble_table
from brdfval.sampling.measurement import SamplingResult, Steps, make_result, rotate_positions
from brdfval.sampling.method import MethodContext, SamplingMethod
from brdfval.sampling.templates import TemplateLibrary

__all__ = ["lincomb_sample_ids", "lincomb_search", "SearchState", "resumable_sample_ids", "SEARCH_CACHE_SIZE",
           "lincomb_positions", "lincomb_steps", "lincomb_reconstruct",
           "ridge_gcv", "RIDGE_GRID", "LincombParameters", "METHOD"]

_RP = reciprocal_positions()

#: Ridge strengths tried by GCV, relative to the mean squared singular value of the system.
RIDGE_GRID = np.logspace(-9, 0, 19)


@dataclass
class SearchState:
    """Where the greedy search of `lincomb_sample_ids` stood after a whole iteration.

    The search for ``count`` samples passes through the same iterations as the search for any
    smaller count up to the last whole iteration of the smaller one (an iteration's pool size
    depends on the samples still to take), so a search resumed from this state makes exactly
    the choices of a search from the start. ``key`` identifies the matrix, initial ids, ``eps``
    and ``batch`` it belongs to.
    """

    key: tuple
    minv: NDArray
    order: list[int]


def lincomb_sample_ids(matrix: ArrayLike, count: int, initial: ArrayLike = (), eps: float = 1e-6,
                       batch: int = 64) -> NDArray:
    """Greedy D-optimal choice of ``count`` columns of ``matrix`` (see the module docstring).

    Parameters
    ----------
    matrix
        ``(N, n_s)`` database matrix (materials by reciprocal samples).
    count
        Total number of ids returned, ``initial`` included.
    initial
        Ids taken first, unconditionally.
    eps
        Ridge of the information matrix, relative to its mean diagonal.
    batch
        Samples picked per iteration (2007 samples take 32 iterations with the default).

    Returns
    -------
    ndarray
        ``(count,)`` distinct ids, ``initial`` first, then in order of choice.
    """
    return lincomb_search(matrix, count, initial, eps, batch)[0]


def lincomb_search(matrix: ArrayLike, count: int, initial: ArrayLike = (), eps: float = 1e-6,
                   batch: int = 64, resume: SearchState | None = None,
                   key: Hashable = None) -> tuple[NDArray, SearchState]:
    """`lincomb_sample_ids`, resumable: the ids and the `SearchState` a larger count can resume.

    ``resume``, a state of a search with the same ``key`` (a name of ``matrix`` chosen by the
    caller), ``initial``, ``eps`` and ``batch`` holding at most ``count`` ids, continues that
    search instead of starting again; the ids are those of a search from the start (the state is
    taken where every iteration before it was a whole one, see `SearchState`).
    """
    X = np.asarray(matrix, dtype=np.float64)
    X = X / np.maximum(np.sqrt(np.mean(X**2, axis=1, keepdims=True)), 1e-300)
    n_mat, n = X.shape
    initial = [int(i) for i in np.asarray(initial, dtype=np.int64).ravel()]
    count = int(count)
    if count > n or count < len(initial):
        raise BRDFValueError(f"cannot choose {count} of {n} samples with {len(initial)} fixed ones")
    full_key = (key, tuple(initial), float(eps), int(batch))
    scale = float(np.mean(np.sum(X**2, axis=0))) or 1.0
    chosen = np.zeros(n, dtype=bool)
    order: list[int] = []
    if resume is not None and resume.key == full_key and len(resume.order) <= count:
        minv = resume.minv.copy()
        order = list(resume.order)
        chosen[order] = True
        initial = []
    else:
        minv = np.eye(n_mat) / (eps * scale)

    def take(j: int) -> None:
        nonlocal minv
        c = X[:, j]
        u = minv @ c
        minv -= np.outer(u, u) / (1.0 + float(c @ u))
        chosen[j] = True
        order.append(j)

    for j in initial:
        if not chosen[j]:
            take(j)
    # iterations: refresh every leverage (one product with the whole matrix), then pick the next
    # ``batch`` samples by exact sequential greedy steps within the best ``8 * batch`` candidates
    state = SearchState(full_key, minv.copy(), list(order))
    while len(order) < count:
        b = min(int(batch), count - len(order))
        if b < int(batch):  # a partial iteration: a larger count would not make it
            state = SearchState(full_key, minv.copy(), list(order))
        lev = np.einsum("ij,ij->j", X, minv @ X)
        lev[chosen] = -np.inf
        pool_size = min(8 * b, int((~chosen).sum()))
        pool = np.argpartition(-lev, pool_size - 1)[:pool_size]
        Xp, levp = X[:, pool], lev[pool]
        for _ in range(b):
            k = int(np.argmax(levp))
            c = Xp[:, k]
            u = minv @ c
            d = 1.0 + float(c @ u)
            levp = levp - (u @ Xp) ** 2 / d
            levp[k] = -np.inf
            take(int(pool[k]))
        if b == int(batch):
            state = SearchState(full_key, minv.copy(), list(order))
    return np.asarray(order, dtype=np.int64), state


#: Resumable searches kept per process (`resumable_sample_ids`), about 180 kB each.
SEARCH_CACHE_SIZE = 200
_SEARCHES: OrderedDict[tuple, tuple[object, SearchState]] = OrderedDict()


def resumable_sample_ids(owner: object, key: Hashable, matrix: Callable[[], ArrayLike], count: int,
                         initial: ArrayLike) -> NDArray:
    """`lincomb_sample_ids` on ``matrix()``, resumed from this process's last search of ``key``.

    The experiment asks the same database without the same query for 297, 466, ... 2007
    samples; each search passes through the smaller ones' iterations (`SearchState`), so the
    furthest state reached for ``(owner, key)`` is kept (``owner``, the object the matrix is
    made from, is held so that a new object with a recycled ``id`` is not mistaken for it) and a
    larger count continues from it. The ids are those of a search from the start.
    """
    cache_key = (id(owner), key)
    hit = _SEARCHES.get(cache_key)
    resume = None
    if hit is not None and hit[0] is owner:
        _SEARCHES.move_to_end(cache_key)
        resume = hit[1]
    ids, state = lincomb_search(matrix(), count, initial, resume=resume, key=key)
    if resume is None or state.key != resume.key or len(state.order) >= len(resume.order):
        _SEARCHES[cache_key] = (owner, state)
        _SEARCHES.move_to_end(cache_key)
    while len(_SEARCHES) > SEARCH_CACHE_SIZE:
        _SEARCHES.popitem(last=False)
    return ids


def lincomb_positions(library: TemplateLibrary, count: int, exclude: str | list[str] | None = None,
                      initial_positions: ArrayLike | None = None) -> NDArray:
    """The lin.comb. sample set of ``count`` samples in the aligned frame, ``(count, 4)``.

    ``initial_positions`` (aligned frame) are included first; by default the 48 alignment samples.
    Searches resume across counts (`resumable_sample_ids`).
    """
    if initial_positions is None:
        initial_positions = alignment_slice_positions()
    keep = ~library.exclude_mask(exclude)
    init = np.unique(reciprocal_sample_id(initial_positions), return_index=True)
    init_ids = reciprocal_sample_id(initial_positions)[np.sort(init[1])]
    ids = resumable_sample_ids(library, ("lincomb", tuple(np.flatnonzero(keep))),
                               lambda: library.luminance[keep], count, init_ids)
    return _RP[ids]


def ridge_gcv(A: NDArray, y: NDArray, grid: NDArray = RIDGE_GRID) -> tuple[NDArray, NDArray]:
    """Ridge solutions per column of ``y`` with the strength chosen by GCV.

    Parameters
    ----------
    A
        ``(m, k)`` system matrix.
    y
        ``(m, C)`` right-hand sides.
    grid
        Candidate strengths relative to the mean squared singular value of ``A``.

    Returns
    -------
    (weights ``(k, C)``, lambdas ``(C,)``)
    """
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    m = A.shape[0]
    lam = np.asarray(grid) * float(np.mean(s**2))
    uty = U.T @ y  # (r, C)
    resid_out = np.sum(y**2, axis=0) - np.sum(uty**2, axis=0)  # part of y outside range(A)
    f = s[None, :] ** 2 / (s[None, :] ** 2 + lam[:, None])  # (G, r) filter factors
    resid = np.maximum(resid_out[None, :], 0.0) + np.einsum("gr,rc->gc", (1.0 - f) ** 2, uty**2)
    dof = m - f.sum(axis=1)
    gcv = m * resid / np.maximum(dof, 1e-12)[:, None] ** 2
    best = np.argmin(gcv, axis=0)  # (C,)
    weights = np.empty((A.shape[1], y.shape[1]))
    for c in range(y.shape[1]):
        d = s / (s**2 + lam[best[c]])
        weights[:, c] = Vt.T @ (d * uty[:, c])
    return weights, lam[best]


def lincomb_steps(library: TemplateLibrary, count: int, exclude: str | list[str] | None = None) -> Steps:
    """lin.comb. sampling as a step generator: the alignment slice, then the fixed sample set.

    The set is chosen in the aligned frame on the database without ``exclude`` and measured on the
    query rotated by the shift estimated from its alignment slice.
    """
    align_q = np.asarray(alignment_slice_positions(), dtype=np.int64)
    v_align = yield align_q
    shift = estimate_shift_from_slice(v_align, library.template_slice)
    align_al = rotate_positions(align_q, -shift)
    pos_al = lincomb_positions(library, count, exclude, initial_positions=align_al)
    rest_q = rotate_positions(pos_al[len(align_al):], shift)
    v_rest = yield rest_q
    return make_result(
        np.concatenate([align_q, rest_q]), np.concatenate([v_align, v_rest]), method="lincomb",
        source_material="database",
        parameters={
            "alignment_shift": int(shift),
            "excluded": sorted([exclude] if isinstance(exclude, str) else list(exclude or [])),
            "basis": int((~library.exclude_mask(exclude)).sum()),
        },
    )


def lincomb_reconstruct(library: TemplateLibrary, positions: ArrayLike, values: ArrayLike, shift: int,
                        exclude: str | list[str] | None = None, name: str = "lincomb") -> BRDFTable:
    """The query reconstructed as a ridge linear combination of the basis (module docstring).

    Parameters
    ----------
    library
        The aligned database; materials in ``exclude`` are left out of the basis.
    positions, values
        Query-frame positions ``(m, 4)`` and their measured RGB ``(m, 3)``.
    shift
        The query's alignment shift (the pattern's ``alignment_shift``).
    """
    keep = ~library.exclude_mask(exclude)
    if not keep.any():
        raise BRDFValueError("lin.comb. has no basis material left after the exclusion")
    ids = reciprocal_sample_id(rotate_positions(positions, -int(shift)))
    y = np.asarray(values, dtype=np.float64).reshape(-1, 3)
    basis = library.samples[keep]  # (k, n_s, 3)
    out = np.empty((N_RECIPROCAL_SAMPLES, 3))
    lambdas = []
    for c in range(3):
        A = basis[:, ids, c].T
        w, lam = ridge_gcv(A, y[:, c : c + 1])
        out[:, c] = basis[:, :, c].T @ w[:, 0]
        lambdas.append(float(lam[0]))
    out = np.maximum(out, 0.0)
    aligned = BRDFTable(assemble_table(out), name=name)
    table = aligned.rotated(int(shift))
    table.metadata.update({"lincomb_lambdas": lambdas, "basis": int(keep.sum())})
    return table


# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class LincombParameters:
    """lin.comb. has no parameters of its own (the ridge strength is chosen by GCV)."""


def _steps(context: MethodContext) -> Steps:
    return lincomb_steps(context.resources.library(), context.count, context.excluded)


def _reconstruct(result: SamplingResult, context: MethodContext) -> BRDFTable:
    """The combination of the database's tables, leaving out what the selection left out."""
    p = result.pattern.parameters
    return lincomb_reconstruct(context.resources.library(), result.pattern.positions, result.values,
                               int(p.get("alignment_shift", 0)), exclude=p.get("excluded") or None,
                               name=context.name or "lincomb_reconstruction")


METHOD = SamplingMethod(
    name="lincomb",
    kind="measurement",
    summary="fixed D-optimal sample set; linear combination of database BRDFs (Matusik et al. 2003)",
    parameters=LincombParameters,
    steps=_steps,
    reconstruct=_reconstruct,
    learns_from_database=True,
    leave_one_out=True,
    modules=(__name__,),
    style={"color": "magenta"},
)
