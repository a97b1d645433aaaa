"""Template-based sampling *proposed2* (Filip & Vavra 2014, Section 7, Algorithm 3).

After the 48 alignment samples (Section 8: the template methods allocate them first) and the
query's rotation estimated from them:

1. measure 16 sparse samples (4 x 4, azimuths 0, 90, 180, 270 degrees for both directions) in
   every subspace, in the aligned frame;
2. find the database material ``M`` nearest (L1 after ``L_U ~ a + k L_D``,
   `brdfval.sampling.matching`) on all samples taken so far, the query excluded;
3. reconstruct ``M`` from its own values at the same positions (thin-plate splines);
4. add a sample where ``M``'s reconstruction error is largest (mean over RGB of the squared
   error, as the PSNR; positions not yet taken);
5. go to 2 until the count is reached. ``M`` may change at any step; `SamplingResult.info`
   records the chosen material at every step (``history``).

The count includes the 48 alignment samples and the 4 x 4 grids (231 distinct reciprocal samples:
a diagonal subspace's grid is symmetric and the elevation-0 rows are single directions), so the
smallest possible count is 279.

Speed (the paper: about 2 minutes at 1438 samples; here well under a second,
``benchmarks/bench_methods.py``). A subspace's spline system depends only on which of its nodes
are taken, never on the material, so it is shared by every candidate and grown by one row per
sample (`_Subspace2D`: the inverse Cholesky factor of the kernel shifted by a constant, bordered
in ``O(n^2)``; kernel sums by FFT above `brdfval.reconstruction.tps.FFT_THRESHOLD` samples). Only
the subspace that received the new sample changes the chosen material's reconstruction; it is
updated with that sample's cardinal spline (shared by every material) and re-solved after
`RESYNC` updates or after a switch of material. The nearest material is found by a bounded search
(`_Matcher`: a lower bound on every candidate's L1 distance carried across steps, exact distances
only where the bound does not exclude a candidate). Both fast paths round differently from the
direct computation (at most about 5e-10 relative on the real database); wherever the largest
error, or the smallest distance, is within `TIE_TOLERANCE` of the next, the step is decided on the
first implementation's own arithmetic (`_reference_error`, `brdfval.sampling.matching.
match_distances`), so the patterns and template choices are those of the direct computation
(``tests/sampling/test_proposed2_identical.py``, ``bench_methods.py --check``). ``batch`` > 1
adds that many samples per step (the largest errors), a speed option; the paper's algorithm is
``batch = 1`` (the default).

Reconstruction: thin-plate splines from the measured pattern (`brdfval.reconstruction`).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import numpy as np
import scipy.fft
import scipy.linalg
from numpy.typing import NDArray
from threadpoolctl import ThreadpoolController

from brdfval.data.grid import N_PHI, N_RECIPROCAL_SAMPLES, N_THETA, reciprocal_positions, reciprocal_sample_id
from brdfval.data.table import LUMINANCE_WEIGHTS, luminance
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import alignment_slice_positions, estimate_shift_from_slice
from brdfval.reconstruction import locate, subspaces
from brdfval.reconstruction.tps import (
    FFT_THRESHOLD,
    FactoredSpline,
    node_coordinates,
    node_kernel,
    torus_kernel_2d,
)
from brdfval.sampling.matching import match_distances
from brdfval.sampling.measurement import Steps, make_result, rotate_positions, unique_positions
from brdfval.sampling.method import MethodContext, SamplingMethod
from brdfval.sampling.templates import TemplateLibrary

__all__ = ["grid_positions", "proposed2_steps", "GRID_STEPS", "TIE_TOLERANCE", "Proposed2Parameters",
           "METHOD"]

#: Azimuth indices of the 4 x 4 initial grid (0, 90, 180, 270 degrees).
GRID_STEPS = (0, N_PHI // 4, N_PHI // 2, 3 * N_PHI // 4)

_RP = reciprocal_positions()

#: Relative gap below which two errors (or two match distances) count as a near tie, decided on
#: the first implementation's own arithmetic: 2000 times the largest rounding difference of the
#: fast paths seen on the real database (5e-10 relative), below the smallest real gaps seen there
#: (2e-6) so that such decisions stay rare.
TIE_TOLERANCE = 1e-6

#: Cardinal-spline updates of a subspace's reconstruction before it is solved afresh (rounding
#: from the updates stays far below `TIE_TOLERANCE`).
RESYNC = 32


def grid_positions() -> NDArray:
    """The 4 x 4 samples of every subspace (Algorithm 3, step 1), distinct, canonical."""
    g = np.array(GRID_STEPS)
    ti, tv, pi, pv = np.meshgrid(np.arange(N_THETA), np.arange(N_THETA), g, g, indexing="ij")
    p = np.stack([ti.ravel(), pi.ravel(), tv.ravel(), pv.ravel()], axis=1)
    return unique_positions(p)


class _Kernels:
    """Kernel rows of the 2-D subspaces taken straight from the torus kernel image.

    ``row(j)[x] = G(x_j - x)`` (plus the mirror term ``G(x_j - sigma x)`` on a diagonal
    subspace): the kernel image reflected and rolled to ``x_j``, the values of
    `brdfval.reconstruction.tps.node_kernel`'s rows without building its ``(m, m)`` matrices.
    """

    def __init__(self) -> None:
        self.g = torus_kernel_2d()
        self.g_hat = scipy.fft.rfft2(self.g)
        flip = -np.arange(N_PHI) % N_PHI
        self.reflected = self.g[np.ix_(flip, flip)]  # G(-x) as an image
        self.coords: dict[str, tuple[NDArray, NDArray]] = {}
        for kind in ("diagonal", "full"):
            x = node_coordinates(kind)
            self.coords[kind] = (x[:, 0], x[:, 1])
        self.flat = {kind: a * N_PHI + b for kind, (a, b) in self.coords.items()}

    def row(self, kind: str, node: int) -> NDArray:
        """``(m,)`` kernel row of ``node``."""
        a, b = self.coords[kind]
        image = np.roll(self.reflected, (int(a[node]), int(b[node])), axis=(0, 1))
        if kind == "diagonal":
            return (image + image.T).ravel()[self.flat[kind]]
        return image.ravel()


class _Subspace2D:
    """The material-independent spline system of one 2-D subspace, grown as samples are taken.

    The bordered system ``[[K_SS, 1], [1^T, 0]]`` (`brdfval.reconstruction.tps.bordered_system`)
    has the same solution ``w`` with ``K_SS`` replaced by ``K_SS + C 1 1^T`` (``1^T w = 0``
    absorbs the constant), and for ``C > 0`` that matrix is positive definite (the torus kernel
    is positive semi-definite with the constants as its null space). The inverse ``R = L^-1`` of
    its Cholesky factor, in the order the nodes were taken, grows by one row per sample
    (``O(n^2)``, no refactorisation) and is shared by every candidate material: a material's
    spline is two products with ``R``, ``c = (z_1 . z_y) / (z_1 . z_1)`` with ``z = R (.)`` and
    ``w = R^T (z_y - c z_1)``, and its values at all ``m`` nodes one product with the kernel rows
    (few samples) or one circular convolution (FFT, as
    `brdfval.reconstruction.tps.IncrementalSpline` does above `FFT_THRESHOLD` samples).
    """

    def __init__(self, sub, kernels: _Kernels) -> None:
        self.sub = sub
        self.kernels = kernels
        self.kind = sub.kind
        self.shift = float(kernels.g[0, 0]) * (2.0 if sub.kind == "diagonal" else 1.0)
        a, b = kernels.coords[sub.kind]
        self.flat, self.mirror = a * N_PHI + b, b * N_PHI + a  # node -> pixel of the 48x48 image
        cap = 64
        self.rows = np.empty((FFT_THRESHOLD, sub.size))
        self.nodes = np.empty(cap, dtype=np.int64)
        self.R = np.zeros((cap, cap))
        self.z1 = np.zeros(cap)
        self.n = 0
        self._cardinal: tuple[int, NDArray] | None = None

    def _grow(self, need: int) -> None:
        cap = max(2 * len(self.nodes), need)
        n = self.n
        nodes, R, z1 = np.empty(cap, dtype=np.int64), np.zeros((cap, cap)), np.zeros(cap)
        nodes[:n], R[:n, :n], z1[:n] = self.nodes[:n], self.R[:n, :n], self.z1[:n]
        self.nodes, self.R, self.z1 = nodes, R, z1

    def add(self, nodes: NDArray) -> None:
        nodes = np.asarray(nodes, dtype=np.int64)
        if self.n + len(nodes) > len(self.nodes):
            self._grow(self.n + len(nodes))
        for node in nodes:
            n = self.n
            row = self.kernels.row(self.kind, int(node))
            if n < FFT_THRESHOLD:
                self.rows[n] = row
            self.nodes[n] = node
            kk = row[self.nodes[: n + 1]] + self.shift
            # bordering: L_new = [[L, 0], [l^T, d]], l = R k, d^2 = k_nn - l.l; R_new's last row
            # is [-l^T R / d, 1 / d]
            R = self.R[:n, :n]
            lv = R @ kk[:n]
            d = float(np.sqrt(kk[n] - lv @ lv))
            self.R[n, :n] = -(lv @ R) / d
            self.R[n, n] = 1.0 / d
            self.z1[n] = (1.0 - lv @ self.z1[:n]) / d
            self.n = n + 1

    def _kernel_sum(self, w: NDArray) -> NDArray:
        """``sum_j w_j K(x, x_j)`` at every node, ``(m, C)`` for ``w`` ``(n, C)``."""
        n = self.n
        if n <= FFT_THRESHOLD:
            return self.rows[:n].T @ w
        nodes = self.nodes[:n]
        C = w.shape[1]
        image = np.zeros((C, N_PHI * N_PHI))
        image[:, self.flat[nodes]] = w.T
        if self.kind == "diagonal":  # each sample also stands at its mirror image
            image[:, self.mirror[nodes]] += w.T
        out = scipy.fft.irfft2(scipy.fft.rfft2(image.reshape(C, N_PHI, N_PHI)) * self.kernels.g_hat,
                               s=(N_PHI, N_PHI)).reshape(C, -1)
        if self.kind == "diagonal":
            out = out[:, self.flat]
        return out.T

    def reconstruct(self, truth: NDArray) -> NDArray:
        """Spline through ``truth`` at the taken nodes, at every node of the subspace ``(m, C)``."""
        n = self.n
        R, z1 = self.R[:n, :n], self.z1[:n]
        zy = R @ truth[self.nodes[:n]]
        c = (z1 @ zy) / (z1 @ z1)
        return self._kernel_sum(R.T @ (zy - np.outer(z1, c))) + c

    def cardinal(self) -> NDArray:
        """``(m, 1)``: the spline that is 1 at the node taken last and 0 at the others.

        Splines are linear in the values: a spline through ``S`` plus ``(y_new - f(x_new))``
        times this one is the spline through ``S`` and the new node, for any material.
        """
        n = self.n
        if self._cardinal is None or self._cardinal[0] != n:
            R, z1 = self.R[:n, :n], self.z1[:n]
            zy = np.zeros(n)
            zy[n - 1] = R[n - 1, n - 1]  # R e_last: R is lower triangular
            c = (z1[n - 1] * zy[n - 1]) / (z1 @ z1)
            self._cardinal = (n, self._kernel_sum((R.T @ (zy - c * z1))[:, None]) + c)
        return self._cardinal[1]


def _reference_error(library: TemplateLibrary, m: int, sub, taken: NDArray) -> NDArray:
    """Material ``m``'s per-node error in ``sub``, computed exactly as the first implementation.

    The nodes in ascending order, the kernel rows of `node_kernel`, `FactoredSpline`: the values
    (bit for bit) that decided every choice before the fast path existed; used where the fast
    path's values cannot separate the largest error from the next (`_ErrorCache.argmax`), and
    for the cheap subspaces (point, lines, empty).
    """
    truth = library.samples[m, sub.sample_ids]
    nodes = np.flatnonzero(taken[sub.sample_ids])
    if sub.kind == "point" or not len(nodes):
        e = np.mean((truth - (truth[nodes].mean(axis=0) if len(nodes) else 0.0)) ** 2, axis=1)
    else:
        K, P = node_kernel(sub.kind)
        rows = K[nodes]
        w, c = FactoredSpline(rows[:, nodes], P[nodes]).solve(truth[nodes])
        e = np.mean((rows.T @ w + P @ c - truth) ** 2, axis=1)
    e[nodes] = -np.inf
    return e


@dataclass
class _Material:
    """One candidate's cached state in `_ErrorCache`: per sample and per subspace."""

    err: NDArray  # (29161,) error at every sample, taken ones -inf
    stamp: NDArray  # subspace version each subspace's errors belong to
    exact: NDArray  # whether a subspace's errors are the reference arithmetic's
    smax: NDArray  # largest error per subspace
    sarg: NDArray  # its sample id
    truth: dict  # subspace -> (m, 3) values
    recon: dict  # subspace -> (m, 3) spline reconstruction
    updates: NDArray  # cardinal updates since the last fresh solve, per subspace


class _ErrorCache:
    """Per-material reconstruction error at every reciprocal sample, re-solved per stale subspace.

    A subspace's spline system depends only on which of its nodes are taken, so it is shared by
    every material (`_Subspace2D`); a material's error in a subspace is one solve and one
    product, cached with the subspace's version. Fast values may differ from the first
    implementation's (`_reference_error`) by rounding; `argmax` therefore accepts a winner only
    when no other node's error is within a relative `TIE_TOLERANCE` of it, and otherwise decides
    on the reference values, so the choice is the first implementation's.
    """

    def __init__(self, library: TemplateLibrary) -> None:
        self.library = library
        self.sub_of, self.node_of = locate(_RP)
        self.subs = subspaces()
        kernels = _Kernels()
        self.systems = {s.index: _Subspace2D(s, kernels) for s in self.subs if s.kind in ("diagonal", "full")}
        self.version = np.zeros(len(self.subs), dtype=np.int64)
        self.taken = np.zeros(N_RECIPROCAL_SAMPLES, dtype=bool)
        self.cache: dict[int, _Material] = {}
        self.reference_calls = 0

    def add(self, ids: NDArray) -> None:
        ids = np.asarray(ids, dtype=np.int64)
        self.taken[ids] = True
        subs = self.sub_of[ids]
        np.add.at(self.version, subs, 1)
        for s in np.unique(subs):
            if int(s) in self.systems:
                self.systems[int(s)].add(self.node_of[ids[subs == s]])

    def errors(self, m: int) -> NDArray:
        """Material ``m``'s error at every sample (taken ones ``-inf``), stale subspaces re-solved.

        A subspace one sample behind is brought up to date with that sample's cardinal spline
        (`_Subspace2D.cardinal`, shared by every material); after `RESYNC` such updates, or
        further behind, it is solved afresh.
        """
        entry = self.cache.get(m)
        if entry is None:
            n_sub = len(self.subs)
            entry = _Material(np.zeros(N_RECIPROCAL_SAMPLES), np.full(n_sub, -1), np.zeros(n_sub, dtype=bool),
                              np.zeros(n_sub), np.zeros(n_sub, dtype=np.int64), {}, {},
                              np.zeros(n_sub, dtype=np.int64))
            self.cache[m] = entry
        err, stamp = entry.err, entry.stamp
        for s in np.flatnonzero(stamp != self.version):
            sub = self.subs[s]
            system = self.systems.get(int(s))
            if system is None or system.n == 0:
                e = _reference_error(self.library, m, sub, self.taken)
                entry.exact[s] = True
            else:
                truth = entry.truth.get(s)
                if truth is None:
                    truth = entry.truth[s] = self.library.samples[m, sub.sample_ids]
                recon = entry.recon.get(s)
                if recon is not None and stamp[s] == self.version[s] - 1 and entry.updates[s] < RESYNC:
                    last = system.nodes[system.n - 1]
                    recon += system.cardinal() * (truth[last] - recon[last])
                    entry.updates[s] += 1
                else:
                    recon = entry.recon[s] = system.reconstruct(truth)
                    entry.updates[s] = 0
                d = recon - truth
                e = np.einsum("ij,ij->i", d, d) / 3.0
                e[system.nodes[: system.n]] = -np.inf
                entry.exact[s] = False
            err[sub.sample_ids] = e
            i = int(np.argmax(e))
            entry.smax[s], entry.sarg[s] = e[i], sub.sample_ids[i]
            stamp[s] = self.version[s]
        return err

    def argmax(self, m: int) -> int:
        """The sample with material ``m``'s largest error (lowest id among equal ones), as before."""
        err = self.errors(m)
        entry = self.cache[m]
        exact, smax, sarg = entry.exact, entry.smax, entry.sarg
        top = float(smax.max())
        limit = top - TIE_TOLERANCE * abs(top)
        near = np.flatnonzero(smax >= limit)
        if len(near) == 1 and exact[near[0]]:
            return int(sarg[near[0]])
        ids = np.concatenate([self.subs[s].sample_ids for s in near])
        ids = ids[err[ids] >= limit]
        if len(ids) == 1:
            return int(ids[0])
        # a near tie: decide on the reference values of the subspaces involved
        self.reference_calls += 1
        values = np.empty(len(ids))
        for s in near:
            sub = self.subs[s]
            inside = self.sub_of[ids] == s
            if inside.any():
                e = err[sub.sample_ids] if exact[s] else _reference_error(self.library, m, sub, self.taken)
                values[inside] = e[self.node_of[ids[inside]]]
        order = np.argsort(ids)
        ids, values = ids[order], values[order]
        return int(ids[int(np.argmax(values))])


class _Matcher:
    """`brdfval.sampling.matching.match_distances`'s choice on a growing sample set, bounded.

    The L1 residual of every candidate after its least-squares line (Section 7) is not needed
    to find the nearest one: each candidate keeps a lower bound on it, carried from step to step
    (when the line moves from ``(a, k)`` to ``(a', k')``, the residual over the old samples
    drops by at most ``n |a' - a| + |k' - k| sum |d|``; each new sample adds its own residual),
    and only candidates whose bound does not exceed the best distance found are evaluated
    exactly (the previous winner first). Running sums give every line in ``O(N)`` per step.

    The winner is the exact search's: candidates are set aside only when their bound exceeds
    the best distance by a relative `TIE_TOLERANCE`, far above rounding; where the two nearest
    are within it (or a candidate is constant on the samples), the step runs
    `match_distances` itself on the full matrix, as the first implementation did.
    """

    def __init__(self, library: TemplateLibrary, capacity: int, mask: NDArray) -> None:
        self.lum = library.luminance
        N = self.lum.shape[0]
        cap = int(capacity)
        self.D = np.empty((N, cap), order="F")  # the first implementation's layout, for the fallback
        self.Dc = np.empty((N, cap))  # candidates' rows contiguous, for exact evaluations
        self.u = np.empty(cap)
        self.n = 0
        self.mask = np.asarray(mask, dtype=bool)
        self.active = ~self.mask
        self.sd, self.sdd, self.sdu, self.sabs = (np.zeros(N) for _ in range(4))
        self.su = 0.0
        self.sabs_u = 0.0
        self.a, self.k = np.zeros(N), np.zeros(N)
        self.bound = np.full(N, -np.inf)
        self.degenerate = False
        self.previous = -1
        self.fallbacks = 0

    def add(self, ids: NDArray, lum: NDArray) -> None:
        ids = np.asarray(ids, dtype=np.int64)
        lum = np.asarray(lum, dtype=np.float64)
        k, n0 = len(ids), self.n
        cols = self.lum[:, ids]
        self.D[:, n0:n0 + k] = cols
        self.Dc[:, n0:n0 + k] = cols
        self.u[n0:n0 + k] = lum
        sabs_old = self.sabs.copy()
        self.sd += cols.sum(axis=1)
        self.sdd += np.einsum("ij,ij->i", cols, cols)
        self.sdu += cols @ lum
        self.sabs += np.abs(cols).sum(axis=1)
        self.su += float(lum.sum())
        self.sabs_u += float(np.abs(lum).sum())
        self.n = n = n0 + k
        var = self.sdd - self.sd * self.sd / n
        cov = self.sdu - self.sd * (self.su / n)
        self.degenerate = bool(np.any(var[self.active] <= 1e-9 * self.sdd[self.active]))
        gain = np.where(var > 0, cov / np.where(var > 0, var, 1.0), 0.0)
        offset = self.su / n - gain * self.sd / n
        new = np.abs(lum[None, :] - offset[:, None] - gain[:, None] * cols).sum(axis=1)
        with np.errstate(invalid="ignore"):
            self.bound = self.bound - n0 * np.abs(offset - self.a) - np.abs(gain - self.k) * sabs_old + new
        self.a, self.k = offset, gain

    def _exact(self, which: NDArray) -> NDArray:
        d = self.Dc[which, : self.n]
        r = self.u[None, : self.n] - self.a[which, None] - self.k[which, None] * d
        return np.abs(r).sum(axis=1)

    def best(self) -> int:
        slack = 1e-12 * self.sabs_u
        if not self.degenerate:
            found = np.zeros(len(self.active), dtype=bool)
            which = np.array([self.previous]) if self.previous >= 0 else np.flatnonzero(self.active)
            top = np.inf
            while len(which):
                d = self._exact(which)
                self.bound[which] = d
                found[which] = True
                top = min(top, float(d.min()))
                limit = top + TIE_TOLERANCE * top + slack
                which = np.flatnonzero(self.active & ~found & (self.bound <= limit))
            cand = np.flatnonzero(found)
            d = self.bound[cand]
            i = int(np.argmin(d))
            if len(cand) == 1 or np.partition(d, 1)[1] > limit:
                self.previous = int(cand[i])
                return self.previous
        self.fallbacks += 1
        dist = match_distances(self.u[: self.n], self.D[:, : self.n], self.mask).distances
        self.bound = np.where(self.active, dist, -np.inf)
        self.previous = int(np.argmin(dist))
        return self.previous


def proposed2_steps(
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
    lum = luminance(np.concatenate(vals), axis=1)
    mask = library.exclude_mask(exclude)
    if mask.all():
        raise BRDFValueError("no database material is left to choose from (all excluded)")
    cache = _ErrorCache(library)
    cache.add(np.asarray(ids))
    history: list[str] = []
    controller = ThreadpoolController()
    # tiny solves: BLAS threads would only contend; where every pool already runs one thread (the
    # experiment's workers), the per-step limit would cost more than the step's own work
    single = all(info.get("num_threads", 1) == 1 for info in controller.info())
    matcher = _Matcher(library, count, mask)
    matcher.add(np.asarray(ids), lum)
    query_positions = rotate_positions(_RP, shift)  # every sample in the query's frame, once
    weights = LUMINANCE_WEIGHTS.reshape(1, 3)
    while len(ids) < count:
        with contextlib.nullcontext() if single else controller.limit(limits=1):
            m = matcher.best()
            history.append(library.names[m])
            k = min(batch, count - len(ids))
            if k == 1:
                new = np.array([cache.argmax(m)])
            else:
                new = np.argpartition(-cache.errors(m), k - 1)[:k]  # taken samples hold -inf
        v = yield query_positions[new]
        v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
        ids.extend(int(i) for i in new)
        vals.append(v)
        # `luminance`'s own product (np.tensordot reduces to it), without its per-call overhead
        lv = np.dot(weights, v.T).reshape(-1)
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


# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Proposed2Parameters:
    """Parameters of proposed2."""

    batch: int = field(default=1, metadata={"help": "samples added per step (1 = the paper's algorithm)",
                                            "minimum": 1})


def _steps(context: MethodContext) -> Steps:
    return proposed2_steps(context.resources.library(), context.count, context.excluded,
                           batch=int(context.parameters.batch))


METHOD = SamplingMethod(
    name="proposed2",
    kind="measurement",
    summary="template-based, Algorithm 3: the template is re-chosen after every sample",
    parameters=Proposed2Parameters,
    steps=_steps,
    learns_from_database=True,
    leave_one_out=True,
    modules=(__name__,),
    style={"color": "c"},
)
