"""proposed2's fast selection chooses exactly what the first implementation chose.

``reference_proposed2_steps`` below is a verbatim copy of `brdfval.sampling.proposed2` at commit
bfa675b (its ``_ErrorCache``, ``_Matcher`` and ``proposed2_steps``, renamed), the implementation
before the shared growing systems, the FFT kernel sums and the bounded template search. Both run
on the same library and queries; every measured position, in order, and every template choice
must be the same. The real database's 150 materials at 2007 samples were compared the same way
(``benchmarks/bench_methods.py --check``).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray
from threadpoolctl import ThreadpoolController

from brdfval.data.database import material_names
from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions, reciprocal_sample_id
from brdfval.data.table import luminance
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import alignment_slice_positions, estimate_shift_from_slice
from brdfval.reconstruction import locate, subspaces
from brdfval.reconstruction.tps import FactoredSpline, node_kernel
from brdfval.sampling import proposed2
from brdfval.sampling.matching import match_distances
from brdfval.sampling.measurement import Steps, TableMeasurer, make_result, rotate_positions, run_steps
from brdfval.sampling.proposed2 import grid_positions, proposed2_steps
from brdfval.sampling.templates import TemplateLibrary

_RP = reciprocal_positions()


# --- the first implementation, verbatim (bfa675b) -------------------------------------------------


class _ReferenceErrorCache:
    """Per-material reconstruction error at every reciprocal sample, re-solved per stale subspace.

    The spline system of a subspace depends only on which of its nodes are taken, not on the
    material, so its kernel rows and factorisation (`brdfval.reconstruction.tps.FactoredSpline`)
    are cached per subspace version and shared by every material; a material's error in a
    subspace is then one solve and one product.
    """

    def __init__(self, library: TemplateLibrary) -> None:
        self.library = library
        self.sub_of, self.node_of = locate(_RP)
        self.subs = subspaces()
        self.version = np.zeros(len(self.subs), dtype=np.int64)
        self.cache: dict[int, tuple[NDArray, NDArray]] = {}
        self.systems: dict[int, tuple[int, NDArray, NDArray, FactoredSpline]] = {}
        self.taken = np.zeros(N_RECIPROCAL_SAMPLES, dtype=bool)

    def add(self, ids: NDArray) -> None:
        self.taken[ids] = True
        np.add.at(self.version, self.sub_of[ids], 1)

    def _system(self, s: int) -> tuple[NDArray, NDArray, FactoredSpline]:
        hit = self.systems.get(s)
        if hit is not None and hit[0] == self.version[s]:
            return hit[1], hit[2], hit[3]
        sub = self.subs[s]
        nodes = np.flatnonzero(self.taken[sub.sample_ids])
        K, P = node_kernel(sub.kind)
        rows = K[nodes]  # (n, m): contiguous row gather (K is symmetric)
        spline = FactoredSpline(rows[:, nodes], P[nodes])
        self.systems[s] = (int(self.version[s]), nodes, rows, spline)
        return nodes, rows, spline

    def errors(self, m: int) -> NDArray:
        err, stamp = self.cache.get(m, (None, None))
        if err is None:
            err, stamp = np.zeros(N_RECIPROCAL_SAMPLES), np.full(len(self.subs), -1)
        for s in np.flatnonzero(stamp != self.version):
            sub = self.subs[s]
            truth = self.library.samples[m, sub.sample_ids]
            if sub.kind == "point" or not self.taken[sub.sample_ids].any():
                nodes = np.flatnonzero(self.taken[sub.sample_ids])
                e = np.mean((truth - (truth[nodes].mean(axis=0) if len(nodes) else 0.0)) ** 2, axis=1)
                e[nodes] = -np.inf
            else:
                nodes, rows, spline = self._system(s)
                w, c = spline.solve(truth[nodes])
                _, P = node_kernel(sub.kind)
                recon = rows.T @ w + P @ c
                e = np.mean((recon - truth) ** 2, axis=1)
                e[nodes] = -np.inf
            err[sub.sample_ids] = e
            stamp[s] = self.version[s]
        self.cache[m] = (err, stamp)
        return err


class _ReferenceMatcher:
    """`brdfval.sampling.matching.match_distances` on a growing sample set, without re-gathering.

    The candidates' luminance at the samples taken so far is appended, as samples arrive, to a
    preallocated column-major array, so that no step gathers it again from the library; every
    `best` then runs the whole fit (means, regression sums and L1 residuals) over the samples
    taken so far.
    """

    def __init__(self, library: TemplateLibrary, capacity: int, mask: NDArray) -> None:
        self.lum_t = np.ascontiguousarray(library.luminance.T)  # (29161, N): contiguous rows per sample
        self.D = np.empty((library.luminance.shape[0], int(capacity)), order="F")
        self.u = np.empty(int(capacity))
        self.n = 0
        self.mask = mask

    def add(self, ids: NDArray, lum: NDArray) -> None:
        k = len(ids)
        self.D[:, self.n:self.n + k] = self.lum_t[ids].T
        self.u[self.n:self.n + k] = lum
        self.n += k

    def best(self) -> int:
        return match_distances(self.u[: self.n], self.D[:, : self.n], self.mask).best


def reference_proposed2_steps(
    library: TemplateLibrary, count: int, exclude: str | list[str] | None = None, batch: int = 1
) -> Steps:
    """Algorithm 3 as a step generator (see `brdfval.sampling.measurement`).

    Parameters
    ----------
    library
        The aligned database (no precomputed patterns are needed).
    count
        Total number of samples, the 48 alignment samples and the 4 x 4 grids included.
    exclude
        Material name(s) never chosen (leave-one-out).
    batch
        Samples added per step (1: the paper's algorithm).

    Returns
    -------
    SamplingResult
        Pattern ``method="proposed2"``; ``source_material`` the material chosen last;
        ``info["history"]`` the material chosen at each step.
    """
    batch = max(1, int(batch))
    align_q = np.asarray(alignment_slice_positions(), dtype=np.int64)
    v_align = yield align_q
    shift = estimate_shift_from_slice(v_align, library.template_slice)
    align_al = rotate_positions(align_q, -shift)
    grid_al = grid_positions()
    grid_al = grid_al[~np.isin(reciprocal_sample_id(grid_al), reciprocal_sample_id(align_al))]
    n0 = len(align_al) + len(grid_al)
    if count < n0:
        raise BRDFValueError(
            f"proposed2 needs at least {n0} samples (alignment slice and 4x4 grids), got {count}"
        )
    v_grid = yield rotate_positions(grid_al, shift)
    ids = list(reciprocal_sample_id(np.concatenate([align_al, grid_al])))
    vals = [v_align, v_grid]
    lum = list(luminance(np.concatenate(vals), axis=1))
    mask = library.exclude_mask(exclude)
    if mask.all():
        raise BRDFValueError("no database material is left to choose from (all excluded)")
    cache = _ReferenceErrorCache(library)
    cache.add(np.asarray(ids))
    history: list[str] = []
    controller = ThreadpoolController()
    matcher = _ReferenceMatcher(library, count, mask)
    matcher.add(np.asarray(ids), np.asarray(lum))
    while len(ids) < count:
        with controller.limit(limits=1):  # tiny solves: BLAS threads would only contend
            m = matcher.best()
            history.append(library.names[m])
            err = cache.errors(m)  # taken samples hold -inf
            k = min(batch, count - len(ids))
            new = np.argpartition(-err, k - 1)[:k] if k > 1 else np.array([int(np.argmax(err))])
        v = yield rotate_positions(_RP[new], shift)
        v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
        ids.extend(int(i) for i in new)
        vals.append(v)
        lv = luminance(v, axis=1)
        lum.extend(lv)
        cache.add(new)
        matcher.add(new, lv)
    positions_al = _RP[np.asarray(ids)]
    final = history[-1] if history else None
    switches = int(sum(a != b for a, b in zip(history, history[1:], strict=False)))
    return make_result(
        rotate_positions(positions_al, shift),
        np.concatenate(vals),
        method="proposed2",
        source_material=final,
        parameters={
            "alignment_shift": int(shift),
            "initial": int(n0),
            "batch": batch,
            "excluded": sorted([exclude] if isinstance(exclude, str) else list(exclude or [])),
        },
        info={"history": history, "switches": switches, "materials_used": sorted(set(history))},
    )




# --- the comparison ------------------------------------------------------------------------------

NAMES = [material_names()[i] for i in (2, 20, 45, 62, 75, 101, 130)]


@pytest.fixture(scope="module")
def tables(model_table):
    return {n: model_table(n) for n in NAMES}


@pytest.fixture(scope="module")
def library(tables):
    return TemplateLibrary.from_tables(list(tables.values()))


def _run(steps, query, batch):
    measurer = TableMeasurer(query)
    result = run_steps(steps, measurer)
    if batch == 1:
        return np.concatenate(measurer.asked), result
    # the order within a batch is np.argpartition's, arbitrary among the batch: compare sets
    return [np.sort(reciprocal_sample_id(a)) for a in measurer.asked], result


def _assert_same(library, query, count, exclude, batch=1):
    asked_ref, ref = _run(reference_proposed2_steps(library, count, exclude, batch=batch), query, batch)
    asked, new = _run(proposed2_steps(library, count, exclude, batch=batch), query, batch)
    if batch == 1:
        np.testing.assert_array_equal(asked, asked_ref)  # every position, in the order measured
    else:
        assert len(asked) == len(asked_ref)
        for step, step_ref in zip(asked, asked_ref, strict=True):  # the same samples at every step
            np.testing.assert_array_equal(step, step_ref)
    assert new.info["history"] == ref.info["history"]
    np.testing.assert_array_equal(new.pattern.positions, ref.pattern.positions)
    np.testing.assert_array_equal(new.values, ref.values)
    assert new.pattern.source_material == ref.pattern.source_material
    assert new.pattern.parameters == ref.pattern.parameters
    return new


@pytest.mark.parametrize(("query", "count"), [(NAMES[0], 420), (NAMES[3], 300), (NAMES[5], 700)])
def test_leave_one_out_patterns_are_the_first_implementations(library, tables, query, count):
    result = _assert_same(library, tables[query], count, exclude=query)
    assert result.pattern.count == count


def test_rotated_query_and_the_fft_kernel_sums(library, tables):
    # 900 samples put more than FFT_THRESHOLD nodes in some 2-D subspaces (the FFT branch)
    query = tables[NAMES[4]].rotated(7)
    result = _assert_same(library, query, 900, exclude=NAMES[4])
    counts = np.bincount(locate(result.pattern.positions)[0], minlength=21)
    from brdfval.reconstruction.tps import FFT_THRESHOLD

    assert counts.max() > FFT_THRESHOLD


def test_query_in_the_library_and_batches(library, tables):
    # not left out: the query itself is the nearest candidate (a distance of rounding size)
    _assert_same(library, tables[NAMES[2]], 330, exclude=None)
    result = _assert_same(library, tables[NAMES[6]], 360, exclude=NAMES[6], batch=4)
    assert result.pattern.count == 360


def _counting(monkeypatch, name):
    calls = []
    original = getattr(proposed2, name)

    def counted(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(proposed2, name, counted)
    return calls


def test_exact_ties_follow_the_first_implementations_rule(tables, monkeypatch):
    # two identical candidates: every distance ties, and the lowest index must win as before;
    # a mirror-symmetric query (azimuths reflected onto themselves) ties errors in every subspace
    full_matches = _counting(monkeypatch, "match_distances")
    a, b = tables[NAMES[1]], tables[NAMES[3]]
    twin = a.replace(a.values.copy(), name="m995_twin01")
    lib = TemplateLibrary.from_tables([b, a, twin], template=a)
    flip = -np.arange(48) % 48  # phi -> -phi
    mirrored = a.replace(0.5 * (a.values + a.values[:, :, flip][:, :, :, :, flip]), name="m994_mirror01")
    for query in (tables[NAMES[5]], mirrored):
        _assert_same(lib, query, 320, exclude=None)
    assert len(full_matches) > 40  # the tied steps went to the full search (the reference's own)


def test_near_ties_are_decided_on_the_reference_values(library, tables, monkeypatch):
    # with an absurd tolerance every step is a near tie: the fallbacks alone must reproduce it
    monkeypatch.setattr(proposed2, "TIE_TOLERANCE", 10.0)
    reference = _counting(monkeypatch, "_reference_error")
    full_matches = _counting(monkeypatch, "match_distances")
    _assert_same(library, tables[NAMES[3]], 300, exclude=NAMES[3])
    assert len(full_matches) >= 21 and len(reference) > 21 * 15


def test_kernel_rows_are_node_kernels():
    kernels = proposed2._Kernels()
    for kind in ("full", "diagonal"):
        K, _ = node_kernel(kind)
        for j in (0, 7, 600, len(K) - 1):
            np.testing.assert_array_equal(kernels.row(kind, j), K[j])
