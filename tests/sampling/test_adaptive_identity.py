"""Algorithm 1 after the speed work is the algorithm before it, bit for bit (issue #16).

The reference is a verbatim copy of `IncrementalSpline` (brdfval/reconstruction/tps.py) and
`Algorithm1` (brdfval/sampling/adaptive.py) at commit bfa675b, the last commit before the speed
work, renamed ``FrozenIncrementalSpline`` / ``FrozenAlgorithm1`` and kept below unchanged
otherwise. The tests compare sample ids (exact equality), PSNR histories, and the spline state
(reconstruction, node errors, SSE: bitwise) on several materials and counts, for one material
(*adaptive*), for several counts in one run (`Algorithm1.run_counts`), and for a stacked,
compressed database with reserved samples (*global*).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pytest
import scipy.fft
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from brdfval.data.database import synthesize_material
from brdfval.data.grid import N_PHI, N_RECIPROCAL_SAMPLES, reciprocal_positions
from brdfval.errors import BRDFValueError
from brdfval.reconstruction import tps
from brdfval.reconstruction.subspaces import _id_to_location, sample_values, subspaces
from brdfval.reconstruction.tps import (
    FFT_THRESHOLD,
    IncrementalSpline,
    node_coordinates,
    node_kernel,
    torus_kernel_2d,
)
from brdfval.sampling import global_pattern
from brdfval.sampling._database import compress_columns, database_truth
from brdfval.sampling.adaptive import (
    ADAPTIVE_PATTERN,
    DEFAULT_PASSES,
    Algorithm1,
    adaptive_pattern,
    adaptive_patterns,
)
from brdfval.sampling.global_pattern import alignment_sample_ids, global_patterns

# --- frozen copy of the code at bfa675b (do not edit: it is the reference) ------------------------
# ruff: noqa: E501


class FrozenIncrementalSpline:
    """Periodic spline of one subspace under node additions and removals (Algorithm 1's inner loop).

    Holds the inverse of the bordered system ``M = [[0, 1^T], [1, K_SS]]`` (index 0 is the
    constant), the kernel rows ``K[S, :]`` of the current samples, and the reconstruction at all
    ``m`` nodes for all ``C`` columns of ``truth``. Adding a node borders ``M^{-1}`` (Schur
    complement), removing one downdates it (``B11 - b b^T / beta``); both ``O(n^2)``. The solution
    ``[c; w]`` is updated alongside in ``O(n C)`` (bordering: ``e = (f(x_new) - y_new) / s``;
    removal: the leave-one-out formula ``x' = x - B[:, j] x_j / B_jj``). The
    reconstruction is ``K[:, S] w`` (``O(n m C)``) for few samples and, above `FFT_THRESHOLD`, the
    circular convolution of the kernel with the weight image by FFT (``O(m log m C)``). The
    inverse is recomputed from scratch every ``refresh`` updates to keep rounding from drifting.

    Parameters
    ----------
    kind
        Subspace kind (`node_kernel`).
    truth
        ``(m, C)`` true values at every node: samples are read from it.
    capacity
        Largest number of samples the spline will hold (preallocation).
    refresh
        Updates between exact re-inversions.
    """

    def __init__(self, kind: str, truth: NDArray, capacity: int = 256, refresh: int = 256) -> None:
        self.kind = kind
        self.K, _ = node_kernel(kind)
        self.truth = np.asarray(truth)
        self.m, self.C = self.truth.shape
        if self.m != self.K.shape[0]:
            raise ValueError(f"truth has {self.m} nodes, a {kind} subspace has {self.K.shape[0]}")
        cap = max(1, min(int(capacity), self.m))
        self._rows = np.empty((cap, self.m))
        self._nodes = np.empty(cap, dtype=np.int64)
        self._inv = np.empty((cap + 1, cap + 1))
        self._coef = np.zeros((cap + 1, self.C))  # [c; w], kept equal to inv @ [0; y]
        self.n = 0
        self.sampled = np.zeros(self.m, dtype=bool)
        self.refresh = int(refresh)
        self._updates = 0
        self.recon = np.zeros_like(self.truth, dtype=np.float64)
        self._fft = None
        if kind in ("full", "diagonal"):
            coords = node_coordinates(kind)
            self._fft = (np.fft.rfft2(torus_kernel_2d()), coords[:, 0], coords[:, 1], kind == "diagonal")
        self.node_error = np.sum(self.truth**2, axis=1) / 3.0
        self.sse = float(self.node_error.sum())

    # --- state -------------------------------------------------------------------------------
    @property
    def nodes(self) -> NDArray:
        """Node indices of the current samples (slot order)."""
        return self._nodes[: self.n].copy()

    @property
    def mse(self) -> float:
        """Mean over nodes of the per-node error (mean over RGB of the squared error)."""
        return self.sse / self.m

    def _grow(self) -> None:
        cap = 2 * len(self._nodes)
        rows, nodes = np.empty((cap, self.m)), np.empty(cap, dtype=np.int64)
        inv, coef = np.empty((cap + 1, cap + 1)), np.zeros((cap + 1, self.C))
        rows[: self.n], nodes[: self.n] = self._rows[: self.n], self._nodes[: self.n]
        inv[: self.n + 1, : self.n + 1] = self._inv[: self.n + 1, : self.n + 1]
        coef[: self.n + 1] = self._coef[: self.n + 1]
        self._rows, self._nodes, self._inv, self._coef = rows, nodes, inv, coef

    def _reinvert(self) -> None:
        n = self.n
        M = np.zeros((n + 1, n + 1))
        M[0, 1:] = M[1:, 0] = 1.0
        M[1:, 1:] = self._rows[:n][:, self._nodes[:n]]
        self._inv[: n + 1, : n + 1] = np.linalg.inv(M)
        self._coef[1 : n + 1] = self.truth[self._nodes[:n]]
        self._coef[0] = 0.0
        self._coef[: n + 1] = self._inv[: n + 1, : n + 1] @ self._coef[: n + 1]
        self._updates = 0

    def _kernel_sum(self, v: NDArray, count: int) -> NDArray:
        """``sum_{j < count} v_j K(x, x_j)`` over the first ``count`` slots, at every node: ``(m,)``
        or ``(m, C)`` for ``v`` of shape ``(count,)`` or ``(count, C)``."""
        if self._fft is not None and count > FFT_THRESHOLD:
            return self._convolve(v, count)
        return self._rows[:count].T @ v

    def _full_recon(self) -> None:
        n = self.n
        if n == 0:
            self.recon = np.zeros_like(self.truth, dtype=np.float64)
        else:
            self.recon = self._kernel_sum(self._coef[1 : n + 1], n) + self._coef[0]

    def _finish(self) -> None:
        n = self.n
        self._updates += 1
        if self._updates >= self.refresh:
            self._reinvert()
            self._full_recon()
        diff = self.recon - self.truth
        err = np.einsum("ij,ij->i", diff, diff)
        err *= 1.0 / 3.0
        err[self._nodes[:n]] = 0.0
        self.node_error = err
        self.sse = float(err.sum())

    def _convolve(self, w: NDArray, count: int) -> NDArray:
        """``sum_j w_j G(x - x_j)`` at every node as a circular convolution (FFT)."""
        g_hat, a, b, mirror = self._fft
        nodes = self._nodes[:count]
        wt = w.T
        image = np.zeros(wt.shape[:-1] + (N_PHI, N_PHI))
        image[..., a[nodes], b[nodes]] = wt
        if mirror:  # each sample also stands at its mirror image (diagonal nodes: twice)
            image[..., b[nodes], a[nodes]] += wt
        out = scipy.fft.irfft2(scipy.fft.rfft2(image) * g_hat, s=(N_PHI, N_PHI))
        return out[..., a, b].T

    # --- updates -----------------------------------------------------------------------------
    def add(self, node: int) -> None:
        """Add a sample at ``node`` and update the reconstruction (rank-1 in the columns)."""
        node = int(node)
        if self.sampled[node]:
            raise ValueError(f"node {node} already holds a sample")
        n = self.n
        if n == len(self._nodes):
            self._grow()
        row = self.K[node]
        y = self.truth[node]
        if n == 0:
            d = row[node]
            self._inv[:2, :2] = [[-d, 1.0], [1.0, 0.0]]
            self._coef[0], self._coef[1] = y, 0.0
            self.recon = np.broadcast_to(y, self.truth.shape).astype(np.float64)
        else:
            inv = self._inv[: n + 1, : n + 1]
            coef = self._coef[: n + 1]
            b = np.empty(n + 1)
            b[0] = 1.0
            b[1:] = row[self._nodes[:n]]
            u = inv @ b
            s = row[node] - b @ u
            # bordered inverse and solution: e = (f(x_new) - y_new) / s; the interpolant changes
            # by -h e with h(x) = K(x, x_new) - u_0 - sum_j u_j K(x, x_j) (one kernel sum)
            e = (b @ coef - y) / s
            h = row - u[0] - self._kernel_sum(u[1:], n)
            coef += np.outer(u, e)
            self._coef[n + 1] = -e
            inv += np.outer(u, u / s)
            self._inv[: n + 1, n + 1] = -u / s
            self._inv[n + 1, : n + 1] = -u / s
            self._inv[n + 1, n + 1] = 1.0 / s
            self.recon -= np.outer(h, e)
        self._rows[n] = row
        self._nodes[n] = node
        self.sampled[node] = True
        self.n = n + 1
        self._finish()

    def remove(self, node: int) -> None:
        """Remove the sample at ``node`` and update the reconstruction (rank-1 in the columns)."""
        node = int(node)
        if not self.sampled[node]:
            raise ValueError(f"node {node} holds no sample")
        n = self.n
        j = int(np.flatnonzero(self._nodes[:n] == node)[0])
        last = n - 1
        if j != last:  # move the removed slot to the end
            self._rows[[j, last]] = self._rows[[last, j]]
            self._nodes[[j, last]] = self._nodes[[last, j]]
            a, b = j + 1, last + 1
            self._inv[[a, b], : n + 1] = self._inv[[b, a], : n + 1]
            self._inv[: n + 1, [a, b]] = self._inv[: n + 1, [b, a]]
            self._coef[[a, b]] = self._coef[[b, a]]
        if n > 1:
            B = self._inv[: n + 1, : n + 1]
            v = B[:, n] / B[n, n]  # v[n] = 1
            # leave-one-out: x' = x - v x_last; the interpolant changes by -q x_last with
            # q(x) = v_0 + sum_j v_j K(x, x_j) over all current slots (one kernel sum)
            c_last = self._coef[n].copy()
            q = v[0] + self._kernel_sum(v[1:], n)
            self.recon -= np.outer(q, c_last)
            self._coef[:n] -= np.outer(v[:n], c_last)
            B[:n, :n] -= np.outer(B[:n, n], v[:n])
        else:
            self.recon = np.zeros_like(self.truth, dtype=np.float64)
        self.sampled[node] = False
        self.n = n - 1
        self._finish()


class FrozenAlgorithm1:
    """State of Algorithm 1 over one truth (one material, or a database stacked along columns).

    Parameters
    ----------
    truth
        ``(29161, C)`` true values at the reciprocal samples (``C = 3`` for one RGB material,
        ``3 * M`` for a database of ``M`` materials).
    reserved
        Reciprocal-sample ids that are sampled from the start and never removed.
    compress
        For many columns (a database): replace each subspace's truth ``Y`` (``m x C``) by ``Y V_r``,
        ``V_r`` the leading eigenvectors of ``Y^T Y`` holding all but a fraction ``compress`` of
        its energy. Node errors and SSEs are sums over orthogonal components
        (``||(R - I) Y||^2 = sum_k s_k^2 ||(R - I) u_k||^2`` for the linear reconstruction ``R``),
        so this only drops the components of smallest energy: exact for ``compress=0``. None: off.
    """

    def __init__(self, truth: ArrayLike, reserved: Iterable[int] = (), compress: float | None = None) -> None:
        truth = np.asarray(truth)
        if truth.ndim != 2 or truth.shape[0] != N_RECIPROCAL_SAMPLES:
            raise BRDFValueError(f"Algorithm 1 needs truth of shape (29161, C), got {truth.shape}")
        self.subspaces = subspaces()
        self.materials = truth.shape[1] / 3.0
        self.splines = [
            FrozenIncrementalSpline(s.kind, compress_columns(truth[s.sample_ids], compress), capacity=64)
            for s in self.subspaces
        ]
        self.reserved: set[int] = set()
        sub_of, node_of = _id_to_location()
        for rid in np.unique(np.asarray(list(reserved), dtype=np.int64)):
            self.splines[sub_of[rid]].add(node_of[rid])
            self.reserved.add(int(rid))
        self.history: list[tuple[str, float]] = []

    # --- measures ----------------------------------------------------------------------------
    @property
    def count(self) -> int:
        """Number of samples now placed."""
        return sum(sp.n for sp in self.splines)

    @property
    def sse(self) -> float:
        """Total error over all reciprocal samples (sum of node errors)."""
        return float(sum(sp.sse for sp in self.splines))

    @property
    def psnr(self) -> float:
        """PSNR of the current reconstruction (metrics.py's definition; mean over materials' SSE)."""
        sse = self.sse / self.materials
        return float("inf") if sse == 0 else float(10.0 * np.log10(N_RECIPROCAL_SAMPLES / sse))

    def subspace_psnr(self) -> NDArray:
        """PSNR ``10 log10(m / SSE)`` of each of the 21 subspaces (per material for a database)."""
        mse = np.array([sp.sse / sp.m / self.materials for sp in self.splines])
        with np.errstate(divide="ignore"):
            return 10.0 * np.log10(1.0 / mse)

    def sample_ids(self) -> NDArray:
        """Reciprocal-sample ids of the current samples, ascending."""
        ids = [s.sample_ids[sp.nodes] for s, sp in zip(self.subspaces, self.splines, strict=True)]
        return np.sort(np.concatenate(ids))

    def positions(self) -> NDArray:
        """Canonical positions ``(n, 4)`` of the current samples."""
        return reciprocal_positions()[self.sample_ids()]

    def reconstruction(self) -> NDArray:
        """Current reconstruction at the reciprocal samples, ``(29161, C)`` (uncompressed truth only)."""
        out = np.empty((N_RECIPROCAL_SAMPLES, self.splines[0].C))
        for s, sp in zip(self.subspaces, self.splines, strict=True):
            out[s.sample_ids] = sp.recon if sp.n else 0.0
        return out

    # --- the steps ---------------------------------------------------------------------------
    def step1(self) -> None:
        """Step 1: in each subspace without a sample, the node closest to the subspace mean."""
        for sp in self.splines:
            if sp.n == 0:
                d = sp.truth - sp.truth.mean(axis=0, keepdims=True)
                sp.add(int(np.argmin(np.einsum("ij,ij->i", d, d))))

    def lowest_psnr_subspace(self) -> int:
        """Step 3: index of the subspace of lowest PSNR among those with an unsampled node."""
        mse = np.array([sp.mse if sp.n < sp.m else -1.0 for sp in self.splines])
        return int(np.argmax(mse))

    def max_error_node(self, subspace: int) -> int:
        """Step 4's location: the unsampled node of largest error in ``subspace``."""
        sp = self.splines[subspace]
        err = np.where(sp.sampled, -1.0, sp.node_error)
        return int(np.argmax(err))

    def add_step(self) -> tuple[int, int]:
        """Steps 3-4 (and 2, as the spline updates): add one sample; returns (subspace, node)."""
        s = self.lowest_psnr_subspace()
        node = self.max_error_node(s)
        self.splines[s].add(node)
        return s, node

    def grow(self, count: int, progress=None) -> None:
        """Steps 2-5: add samples until ``count`` are placed."""
        while self.count < count:
            self.add_step()
            if progress is not None:
                progress.update(1)

    def refine_pass(self, progress=None) -> None:
        """Step 6: every non-reserved sample not alone in its subspace is removed, then steps 2-4."""
        snapshot = [
            (k, int(node))
            for k, (s, sp) in enumerate(zip(self.subspaces, self.splines, strict=True))
            for node in sp.nodes
            if int(s.sample_ids[node]) not in self.reserved
        ]
        for k, node in snapshot:
            sp = self.splines[k]
            if sp.n > 1 and sp.sampled[node]:
                sp.remove(node)
                self.add_step()
            if progress is not None:
                progress.update(1)

    def run(self, count: int, passes: int = DEFAULT_PASSES, progress: bool = False) -> NDArray:
        """Steps 1-7; returns the sample ids of the best pattern seen (see the module docstring)."""
        n_sub = len(self.subspaces)
        minimum = self.count + sum(1 for sp in self.splines if sp.n == 0)
        if not minimum <= count <= N_RECIPROCAL_SAMPLES:
            raise BRDFValueError(
                f"Algorithm 1 needs between {minimum} (one sample per each of the {n_sub} subspaces"
                f"{' plus the reserved ones' if self.reserved else ''}) and {N_RECIPROCAL_SAMPLES} "
                f"samples, got {count}"
            )
        bar = tqdm(total=count + passes * count, desc="adaptive", unit="step", disable=not progress)
        self.step1()
        bar.update(self.count)
        self.grow(count, bar)
        best_sse, best_ids = self.sse, self.sample_ids()
        self.history = [("step 5", self.psnr)]
        for p in range(passes):
            self.refine_pass(bar)
            self.history.append((f"pass {p + 1}", self.psnr))
            if self.sse < best_sse:
                best_sse, best_ids = self.sse, self.sample_ids()
        bar.close()
        self.best_sse = best_sse
        return best_ids


# --- the tests ----------------------------------------------------------------------------------

MATERIALS = ("m020_fabric20", "m041_fabric55", "m106_leather02")
COUNTS = (60, 297, 466)


@pytest.fixture(scope="module")
def tables(model_table):
    return {name: model_table(name) for name in MATERIALS}


def _frozen(truth: NDArray, count: int, passes: int, threads: int = 1, **kw) -> tuple[NDArray, list]:
    with threadpool_limits(limits=threads):  # as the code under test runs (adaptive: one thread)
        algo = FrozenAlgorithm1(truth, **kw)
        ids = algo.run(count, passes=passes)
    return ids, algo.history


def _history(history: list) -> list:
    return [[k, round(v, 4)] for k, v in history]


@pytest.mark.parametrize("name", MATERIALS)
def test_adaptive_patterns_are_the_frozen_algorithm_s(tables, name):
    """All counts in one run = the frozen algorithm run once per count: same ids, same histories."""
    table = tables[name]
    truth = sample_values(table.values)
    together = adaptive_patterns(table, COUNTS[::-1], passes=DEFAULT_PASSES)[::-1]  # any order
    for count, pattern in zip(COUNTS, together, strict=True):
        ids, history = _frozen(truth, count, DEFAULT_PASSES)
        assert pattern.count == count
        np.testing.assert_array_equal(np.sort(pattern.sample_ids), ids)
        assert pattern.parameters["psnr_history"] == _history(history)
    alone = adaptive_pattern(table, COUNTS[1])
    np.testing.assert_array_equal(alone.sample_ids, together[1].sample_ids)


def test_run_counts_equals_separate_runs_step_by_step(tables):
    """Every result of a multi-count run, and the state it ends in, equal the separate runs'."""
    truth = sample_values(tables["m041_fabric55"].values)
    counts = [240, 90, 240, 150]
    with threadpool_limits(limits=1):
        algo = Algorithm1(truth)
        results = algo.run_counts(counts, passes=1)
        for count, result in zip(counts, results, strict=True):
            alone = Algorithm1(truth)
            ids = alone.run(count, passes=1)
            np.testing.assert_array_equal(result.sample_ids, ids)
            assert result.history == alone.history and result.best_sse == alone.best_sse
        last = Algorithm1(truth)
        last.run(max(counts), passes=1)
    assert algo.history == last.history
    for sp, ref in zip(algo.splines, last.splines, strict=True):
        np.testing.assert_array_equal(sp.nodes, ref.nodes)
        np.testing.assert_array_equal(sp.recon, ref.recon)


def test_global_patterns_are_the_frozen_algorithm_s():
    """The global pattern (stacked database, compressed, 48 reserved samples) is unchanged."""
    db = [synthesize_material(n) for n in ("m020_fabric20", "m041_fabric55", "m106_leather02")]
    counts = (110, 180)
    patterns = global_patterns(db, counts, passes=2, workers=1, align=False)
    truth = database_truth(db)
    for count, pattern in zip(counts, patterns, strict=True):
        ids, history = _frozen(truth, count, 2, reserved=alignment_sample_ids(), compress=1e-9)
        np.testing.assert_array_equal(np.sort(pattern.sample_ids), ids)
        assert pattern.parameters["psnr_history"] == _history(history)
        assert pattern.parameters["reserved_alignment_samples"] == 48
    alone = global_pattern(db, counts[0], passes=2, workers=1, align=False)
    np.testing.assert_array_equal(alone.sample_ids, patterns[0].sample_ids)


@pytest.mark.parametrize("kind,count,columns", [("line", 40, 3), ("diagonal", 160, 3), ("full", 200, 3),
                                                ("full", 100, 11)])
def test_spline_state_is_bitwise_the_frozen_spline_s(kind, count, columns):
    """Additions and removals (with growth, re-inversion, both kernel-sum paths): bitwise equal."""
    rng = np.random.default_rng(count + columns)
    m = node_kernel(kind)[0].shape[0]
    truth = rng.random((m, columns))
    new = IncrementalSpline(kind, truth, capacity=16, refresh=97)
    old = FrozenIncrementalSpline(kind, truth, capacity=16, refresh=97)
    copy = None
    order = rng.permutation(m)[:count]
    for step, node in enumerate(order):
        for sp in (new, old) + ((copy,) if copy is not None else ()):
            sp.add(node)
        if step % 4 == 3:  # remove a random sample (every slot position gets exercised)
            drop = rng.choice(old.nodes)
            for sp in (new, old) + ((copy,) if copy is not None else ()):
                sp.remove(drop)
        if step == count // 2:
            copy = new.copy()
        for sp in (new,) + ((copy,) if copy is not None else ()):
            np.testing.assert_array_equal(sp.recon, old.recon)
            np.testing.assert_array_equal(sp.node_error, old.node_error)
            assert sp.sse == old.sse
            np.testing.assert_array_equal(sp.nodes, old.nodes)
    assert old.n > FFT_THRESHOLD or kind == "line"


def test_outer_product_into_buffer_is_numpy_s():
    rng = np.random.default_rng(3)
    x, y = rng.standard_normal(37), rng.standard_normal(53) / 3.1
    out = np.full((37, 53), np.nan)
    np.testing.assert_array_equal(tps._outer_into(x, y, out), np.outer(x, y))
    assert np.shares_memory(tps._outer_into(x, y, out), out) and np.array_equal(out, np.outer(x, y))


def test_the_producer_computes_all_counts_of_a_material_in_one_run(tables, monkeypatch):
    """The store asks for every count of a material at once (``batch_counts``), and one run serves them."""
    import brdfval.sampling.adaptive as adaptive
    from brdfval.sampling.method import Artefact
    from brdfval.sampling.resources import Resources

    calls = []
    real = adaptive.adaptive_patterns

    def counting(table, counts, passes=DEFAULT_PASSES, progress=False):
        calls.append(list(counts))
        return real(table, counts, passes=passes, progress=progress)

    monkeypatch.setattr(adaptive, "adaptive_patterns", counting)
    assert ADAPTIVE_PATTERN.batch_counts
    name = "m020_fabric20"
    resources = Resources(tables={name: tables[name]})
    artefacts = [Artefact.of(ADAPTIVE_PATTERN, c, {"passes": 1}, name) for c in (120, 60)]
    patterns = resources.patterns(artefacts)
    assert calls == [[120, 60]] and [p.count for p in patterns] == [120, 60]


def test_both_inverse_update_paths_are_bitwise_the_frozen_spline_s(monkeypatch):
    """The in-place ``dgemm`` update (where this BLAS adds rounded products) and the fallback."""
    assert isinstance(tps._gemm_adds_rounded_products(), bool)
    for gemm in (True, False):
        monkeypatch.setattr(tps, "_gemm_adds_rounded_products", lambda gemm=gemm: gemm)
        rng = np.random.default_rng(11)
        truth = rng.random((1176, 3))
        new, old = IncrementalSpline("diagonal", truth, capacity=8), FrozenIncrementalSpline("diagonal", truth, capacity=8)
        for step, node in enumerate(rng.permutation(1176)[:90]):
            new.add(node)
            old.add(node)
            if step % 3 == 2:
                drop = rng.choice(old.nodes)
                new.remove(drop)
                old.remove(drop)
        np.testing.assert_array_equal(new.recon, old.recon)
        np.testing.assert_array_equal(new._inv[: new.n + 1, : new.n + 1], old._inv[: old.n + 1, : old.n + 1])
