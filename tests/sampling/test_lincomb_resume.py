"""lin.comb.'s and linbasis's resumable D-optimal search choose exactly what the first one chose.

``reference_sample_ids`` is a verbatim copy of ``brdfval.sampling.lincomb.lincomb_sample_ids`` at
commit bfa675b (renamed), the search before it could resume. Searches resumed across counts
(`lincomb_search`, `resumable_sample_ids`, as the experiment's counts ask them) must return the
same ids, in the same order, as the reference started afresh.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray

from brdfval.data.database import material_names, synthesize_material
from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_sample_id
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import alignment_slice_positions
from brdfval.sampling import lincomb
from brdfval.sampling.linbasis import linbasis_basis, linbasis_steps
from brdfval.sampling.lincomb import lincomb_positions, lincomb_sample_ids, lincomb_search
from brdfval.sampling.measurement import TableMeasurer, rotate_positions, run_steps
from brdfval.sampling.templates import TemplateLibrary

# --- the first implementation, verbatim (bfa675b) -------------------------------------------------


def reference_sample_ids(matrix: ArrayLike, count: int, initial: ArrayLike = (), eps: float = 1e-6,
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
    X = np.asarray(matrix, dtype=np.float64)
    X = X / np.maximum(np.sqrt(np.mean(X**2, axis=1, keepdims=True)), 1e-300)
    n_mat, n = X.shape
    initial = [int(i) for i in np.asarray(initial, dtype=np.int64).ravel()]
    count = int(count)
    if count > n or count < len(initial):
        raise BRDFValueError(f"cannot choose {count} of {n} samples with {len(initial)} fixed ones")
    scale = float(np.mean(np.sum(X**2, axis=0))) or 1.0
    minv = np.eye(n_mat) / (eps * scale)
    chosen = np.zeros(n, dtype=bool)
    order: list[int] = []
    version = 0

    def take(j: int) -> None:
        nonlocal minv, version
        c = X[:, j]
        u = minv @ c
        minv -= np.outer(u, u) / (1.0 + float(c @ u))
        chosen[j] = True
        order.append(j)
        version += 1

    for j in initial:
        if not chosen[j]:
            take(j)
    # iterations: refresh every leverage (one product with the whole matrix), then pick the next
    # ``batch`` samples by exact sequential greedy steps within the best ``8 * batch`` candidates
    while len(order) < count:
        lev = np.einsum("ij,ij->j", X, minv @ X)
        lev[chosen] = -np.inf
        b = min(int(batch), count - len(order))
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
    return np.asarray(order, dtype=np.int64)



# --- the comparison ------------------------------------------------------------------------------

NAMES = [material_names()[i] for i in (2, 20, 45, 62, 75, 101, 130)]
COUNTS = (297, 466, 911, 1438)


@pytest.fixture(scope="module")
def library(model_table):
    return TemplateLibrary.from_tables([model_table(n) for n in NAMES])


def _matrix(seed: int) -> NDArray:
    rng = np.random.default_rng(seed)
    n = N_RECIPROCAL_SAMPLES
    return rng.random((20, 6)) @ rng.random((6, n)) + 0.01 * rng.random((20, n))


def test_fresh_search_is_the_reference():
    X = _matrix(0)
    for count, batch in ((40, 64), (300, 64), (300, 16), (1000, 64)):
        np.testing.assert_array_equal(lincomb_sample_ids(X, count, [3, 9], batch=batch),
                                      reference_sample_ids(X, count, [3, 9], batch=batch))


def test_resumed_searches_are_the_reference_at_every_count():
    X = _matrix(1)
    init = np.arange(48) * 13
    state = None
    lengths = []
    for count in (48, 100, 112, 176, 300, 301, 700, 700, 1000):  # whole and partial iterations
        ids, state = lincomb_search(X, count, init, resume=state, key="X")
        np.testing.assert_array_equal(ids, reference_sample_ids(X, count, init))
        lengths.append(len(state.order))
        assert len(state.order) <= count and (len(state.order) - len(init)) % 64 == 0
    assert lengths == sorted(lengths) and lengths[-1] == 944  # it moved forward with the counts
    # a state of another key, initial set or batch is not resumed
    other, _ = lincomb_search(X, 500, init[:10], resume=state, key="X")
    np.testing.assert_array_equal(other, reference_sample_ids(X, 500, init[:10]))
    other, _ = lincomb_search(X, 500, init, resume=state, key="Y", batch=32)
    np.testing.assert_array_equal(other, reference_sample_ids(X, 500, init, batch=32))
    with pytest.raises(BRDFValueError, match="cannot choose"):
        lincomb_search(X, 10, init)


def test_lincomb_positions_resume_across_counts_and_queries(library):
    lincomb._SEARCHES.clear()
    init = reciprocal_sample_id(alignment_slice_positions())
    init = init[np.sort(np.unique(init, return_index=True)[1])]
    for query in (NAMES[1], NAMES[4]):
        keep = ~library.exclude_mask(query)
        for count in (*COUNTS, 466):  # a smaller count after larger ones starts afresh
            got = reciprocal_sample_id(lincomb_positions(library, count, exclude=query))
            np.testing.assert_array_equal(got, reference_sample_ids(library.luminance[keep], count, init))
    assert len(lincomb._SEARCHES) == 2


def test_linbasis_resumes_across_counts(library):
    query = synthesize_material(NAMES[3]).rotated(3)
    basis = linbasis_basis(library, 12, exclude=NAMES[3])
    for count in COUNTS[:3]:
        measurer = TableMeasurer(query)
        result = run_steps(linbasis_steps(library, count, exclude=NAMES[3], components=12), measurer)
        shift = result.pattern.parameters["alignment_shift"]
        asked = [reciprocal_sample_id(rotate_positions(a, -shift)) for a in measurer.asked]  # aligned
        init = asked[0][np.sort(np.unique(asked[0], return_index=True)[1])]
        want = reference_sample_ids(basis, count, init)
        np.testing.assert_array_equal(np.concatenate([init, asked[1]]), want)
