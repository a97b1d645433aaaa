"""Thin-plate splines on the periodic azimuthal grid: kernels, direct solve, incremental updates.

Filip & Vavra 2014 reconstruct missing values with thin-plate splines in each azimuthal subspace
(Section 6). A subspace is periodic in both azimuths, so the spline used here is the thin-plate
spline *on the torus*: the interpolant minimising the bending energy

    E[f] = integral over the torus of f_xx^2 + 2 f_xy^2 + f_yy^2  (= integral of (Laplacian f)^2)

subject to ``f(x_j) = y_j``. Its kernel is the biharmonic Green's function of the torus of side
``L = 48`` (grid units, one unit = 7.5 degrees),

    G(x) = 1 / L^2 * sum_{k in Z^2, k != 0} exp(2 pi i k.x / L) / |2 pi k / L|^4,

which is ``r^2 log r / (8 pi)`` (the planar thin-plate kernel) plus a smooth function and is exactly
periodic, so a sample near ``phi = 352.5`` informs ``phi = 0``. The null space of ``E`` on the torus
is the constants (linear functions are not periodic), so the spline is

    f(x) = c + sum_j w_j G(x - x_j),   sum_j w_j = 0,

one bordered linear system ``[[G_SS + lambda I, 1], [1^T, 0]] [w; c] = [y; 0]`` that is
non-singular for any ``n >= 1`` distinct nodes (``G`` is positive definite on zero-sum weights).
Consequently there is no degenerate case: one sample gives a constant, two give the smoothest
periodic bump through both. The kernel is evaluated on the 48x48 node offsets by an inverse FFT of
``|k|^-4`` with the aliases ``k + 48 j`` summed.

A subspace with an elevation-0 direction is 1-D (the view azimuth only): the same construction in
one dimension is the periodic cubic spline (minimiser of the integral of ``f''^2``). A diagonal
subspace (``theta_i = theta_v``) is symmetric, ``B(phi_i, phi_v) = B(phi_v, phi_i)``: each sample
also counts at its mirror image, with the same weight, which gives the kernel
``G(x - y) + G(x - sigma y)`` (``sigma`` swaps the two azimuths) on the 1176 nodes
``phi_i <= phi_v``.

All three RGB channels (or all channels of a whole database) are solved with one factorisation and
a multi-column right-hand side. `IncrementalSpline` keeps the inverse of the bordered system and
updates it in ``O(n^2)`` when a node is added (bordering) or removed (block-inverse downdate), and
evaluates the reconstruction at every node as one matrix product with the precomputed kernel
rows (an FFT convolution for many samples): the machinery that makes Algorithm 1 take about a
second per BRDF (Section 6 reports 70 minutes). Its updates perform the same floating-point
operations as the plain formulas, only without temporaries, so its results are bit for bit
reproducible against the straightforward implementation (tests/sampling/test_adaptive_identity.py).

The private flags ``periodic=False`` (planar ``r^2 log r`` with a linear polynomial, azimuths not
wrapped) and ``mirror=False`` (diagonal subspaces not symmetrised) exist for tests and benchmarks
showing what wrap and reciprocity contribute; production code never clears them.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.fft
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_PHI
from brdfval.reconstruction.subspaces import subspaces

try:  # the transforms behind scipy.fft.rfft2 / irfft2 (IncrementalSpline calls them without the wrapper)
    from scipy.fft._pocketfft import pypocketfft as _pocketfft
except ImportError:  # pragma: no cover - another scipy layout: the public functions (same results)
    _pocketfft = None
from scipy.linalg.blas import dgemm as _dgemm
from scipy.linalg.blas import dger as _dger

__all__ = [
    "torus_kernel_2d",
    "circle_kernel_1d",
    "node_coordinates",
    "node_kernel",
    "bordered_system",
    "solve_spline",
    "FactoredSpline",
    "reconstruct_subspace",
    "IncrementalSpline",
    "FFT_THRESHOLD",
]

_ALIASES = 6

#: Above this many samples, `IncrementalSpline` evaluates a 2-D subspace by FFT convolution
#: (cost independent of the sample count) instead of a product with the kernel rows.
FFT_THRESHOLD = 64


@lru_cache(maxsize=4)
def torus_kernel_2d(period: int = N_PHI, aliases: int = _ALIASES) -> NDArray:
    """Biharmonic Green's function of the torus at the integer offsets, shape ``(L, L)``.

    ``G[a, b] = G((a, b))`` with offsets taken modulo ``L``; the series over ``k`` is summed over
    ``(2 * aliases + 1)^2`` aliases of each FFT bin (its tail is below 1e-6 relative).
    """
    L = int(period)
    q = np.fft.fftfreq(L, d=1.0 / L)
    j = np.arange(-aliases, aliases + 1) * L
    kx = (q[:, None] + j[None, :]).ravel()
    k2 = kx[:, None] ** 2 + kx[None, :] ** 2
    with np.errstate(divide="ignore"):
        spec = np.where(k2 > 0, 1.0 / np.where(k2 > 0, k2, 1.0) ** 2, 0.0)
    spec = spec.reshape(L, 2 * aliases + 1, L, 2 * aliases + 1).sum(axis=(1, 3))
    g = np.real(np.fft.ifft2(spec)) * (L / (2.0 * np.pi)) ** 4
    g.setflags(write=False)
    return g


@lru_cache(maxsize=4)
def circle_kernel_1d(period: int = N_PHI, aliases: int = 64) -> NDArray:
    """Green's function of ``d^4/dx^4`` on the circle at the integer offsets (periodic cubic spline)."""
    L = int(period)
    q = np.fft.fftfreq(L, d=1.0 / L)
    k = (q[:, None] + np.arange(-aliases, aliases + 1)[None, :] * L)
    with np.errstate(divide="ignore"):
        spec = np.where(k != 0, 1.0 / np.where(k != 0, k, 1.0) ** 4, 0.0).sum(axis=1)
    g = np.real(np.fft.ifft(spec)) * (L / (2.0 * np.pi)) ** 4
    g.setflags(write=False)
    return g


def node_coordinates(kind: str) -> NDArray:
    """Azimuth indices of the nodes of a subspace kind: ``(m, 2)`` (``phi_i, phi_v``) or ``(m, 1)``."""
    sub = {s.kind: s for s in subspaces()}[kind]
    if kind == "point":
        return np.zeros((1, 1), dtype=np.int64)
    if kind == "line":
        return sub.positions[:, 3:4].copy()
    return sub.positions[:, [1, 3]].copy()


def _planar_tps(d2: NDArray) -> NDArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(d2 > 0, 0.5 * d2 * np.log(np.where(d2 > 0, d2, 1.0)), 0.0)


@lru_cache(maxsize=16)
def node_kernel(kind: str, periodic: bool = True, mirror: bool = True) -> tuple[NDArray, NDArray]:
    """Kernel matrix between all nodes of a subspace kind, and its polynomial basis.

    Returns
    -------
    K : NDArray
        ``(m, m)`` symmetric kernel matrix (``m`` = 1, 48, 1176 or 2304).
    P : NDArray
        ``(m, p)`` polynomial basis: the constant (``p = 1``) for the periodic spline; ``1, x(, y)``
        for the planar one (``periodic=False``).
    """
    x = node_coordinates(kind)
    m = len(x)
    if kind == "point":
        K, P = np.zeros((1, 1)), np.ones((1, 1))
    elif kind == "line":
        d = x[:, 0][:, None] - x[:, 0][None, :]
        if periodic:
            K, P = circle_kernel_1d()[d % N_PHI], np.ones((m, 1))
        else:
            K = np.abs(d).astype(float) ** 3
            P = np.column_stack([np.ones(m), x[:, 0]]).astype(float)
    else:
        a, b = x[:, 0], x[:, 1]
        sym = kind == "diagonal" and mirror
        if periodic:
            g = torus_kernel_2d()
            K = g[(a[:, None] - a[None, :]) % N_PHI, (b[:, None] - b[None, :]) % N_PHI]
            if sym:
                K = K + g[(a[:, None] - b[None, :]) % N_PHI, (b[:, None] - a[None, :]) % N_PHI]
            P = np.ones((m, 1))
        else:
            d2 = (a[:, None] - a[None, :]) ** 2 + (b[:, None] - b[None, :]) ** 2
            K = _planar_tps(d2.astype(float))
            if sym:
                d2m = (a[:, None] - b[None, :]) ** 2 + (b[:, None] - a[None, :]) ** 2
                K = K + _planar_tps(d2m.astype(float))
                P = np.column_stack([np.ones(m), a + b]).astype(float)
            else:
                P = np.column_stack([np.ones(m), a, b]).astype(float)
    K = np.ascontiguousarray(K, dtype=np.float64)
    K.setflags(write=False)
    P.setflags(write=False)
    return K, P


def bordered_system(K_ss: NDArray, P_s: NDArray, smoothing: float = 0.0) -> NDArray:
    """The bordered spline matrix ``[[K_ss + smoothing I, P_s], [P_s^T, 0]]``, ``(n + p, n + p)``.

    The one construction of the interpolation system (module docstring) behind `solve_spline`
    and `FactoredSpline`.
    """
    n, p = P_s.shape
    A = np.zeros((n + p, n + p))
    A[:n, :n] = K_ss
    if smoothing:
        A[np.arange(n), np.arange(n)] += float(smoothing)
    A[:n, n:] = P_s
    A[n:, :n] = P_s.T
    return A


def _bordered_rhs(y: NDArray, p: int) -> NDArray:
    rhs = np.zeros((len(y) + p, y.shape[1]))
    rhs[: len(y)] = y
    return rhs


def solve_spline(K_ss: NDArray, P_s: NDArray, y: NDArray, smoothing: float = 0.0) -> tuple[NDArray, NDArray]:
    """Weights ``w (n, C)`` and polynomial coefficients ``c (p, C)`` of the bordered spline system.

    ``[[K_ss + smoothing I, P_s], [P_s^T, 0]] [w; c] = [y; 0]`` (`bordered_system`), one
    factorisation for all ``C`` right-hand-side columns. Where the planar system is singular (fewer
    samples than polynomial terms, or collinear samples) the minimum-norm least-squares solution is
    used.
    """
    n, p = P_s.shape
    A = bordered_system(K_ss, P_s, smoothing)
    rhs = _bordered_rhs(y, p)
    try:
        sol = scipy.linalg.solve(A, rhs, assume_a="sym", check_finite=False)
        if not np.all(np.isfinite(sol)):
            raise np.linalg.LinAlgError("non-finite solution")
    except (np.linalg.LinAlgError, scipy.linalg.LinAlgError):
        sol = np.linalg.lstsq(A, rhs, rcond=None)[0]
    return sol[:n], sol[n:]


class FactoredSpline:
    """The LU factorisation of one bordered spline system, for many right-hand sides.

    Where the same sample nodes serve many value sets that arrive one at a time (proposed2
    reconstructs each candidate material from the positions measured so far), the system of
    `bordered_system` is factorised once and `solve` costs one pair of triangular solves.

    Parameters
    ----------
    K_ss, P_s
        Kernel between the sample nodes ``(n, n)`` and their polynomial basis ``(n, p)``; the
        periodic system is non-singular for any distinct nodes (module docstring).
    """

    def __init__(self, K_ss: NDArray, P_s: NDArray) -> None:
        self.n, self.p = P_s.shape
        self._lu = scipy.linalg.lu_factor(bordered_system(K_ss, P_s), check_finite=False)

    def solve(self, y: NDArray) -> tuple[NDArray, NDArray]:
        """Weights ``w (n, C)`` and coefficients ``c (p, C)`` for sample values ``y (n, C)``."""
        sol = scipy.linalg.lu_solve(self._lu, _bordered_rhs(y, self.p), check_finite=False)
        return sol[: self.n], sol[self.n :]


def reconstruct_subspace(
    kind: str,
    nodes: ArrayLike,
    values: ArrayLike,
    *,
    smoothing: float = 0.0,
    periodic: bool = True,
    mirror: bool = True,
) -> NDArray:
    """Spline reconstruction of one subspace at all its nodes from samples at some of them.

    Parameters
    ----------
    kind
        ``point``, ``line``, ``diagonal`` or ``full`` (`brdfval.reconstruction.subspaces`).
    nodes
        ``(n,)`` distinct node indices of the samples within the subspace, ``n >= 1``.
    values
        ``(n, C)`` sample values (``C = 3`` for RGB; any number of columns is solved at once).
    smoothing
        Ridge ``lambda`` added to the kernel diagonal (0: exact interpolation). In units of the
        kernel, i.e. the trade-off between squared residuals and bending energy in grid units.

    Returns
    -------
    NDArray
        ``(m, C)`` values at every node; equal to ``values`` at ``nodes`` when ``smoothing == 0``.
    """
    nodes = np.asarray(nodes, dtype=np.int64).ravel()
    y = np.asarray(values, dtype=np.float64).reshape(len(nodes), -1)
    if len(nodes) == 0:
        raise ValueError("a subspace spline needs at least one sample")
    if len(np.unique(nodes)) != len(nodes):
        raise ValueError("reconstruct_subspace got the same node twice")
    if kind == "point":
        return y.mean(axis=0, keepdims=True)
    K, P = node_kernel(kind, periodic, mirror)
    w, c = solve_spline(K[np.ix_(nodes, nodes)], P[nodes], y, smoothing)
    return K[:, nodes] @ w + P @ c


def _outer_into(x: NDArray, y: NDArray, out: NDArray) -> NDArray:
    """``x y^T`` into the C-contiguous ``out`` ``(len(x), len(y))``: each entry the rounded product.

    BLAS ``dger`` on a zeroed matrix (``0 + x_i y_k``, one rounding: the product itself, as
    `numpy.outer` gives it, fused multiply-add or not; only an exactly zero product may come out
    as ``+0`` where numpy gives ``-0``, a difference the updates never divide by) in one call,
    where numpy's broadcast product loops over short rows.
    """
    out.fill(0.0)
    return _dger(1.0, y, x, a=out.T, overwrite_a=True).T


@lru_cache(maxsize=1)
def _gemm_adds_rounded_products() -> bool:
    """Whether BLAS ``dgemm`` with one inner term and ``beta = 1`` updates ``C`` in place as
    ``C + (+-x_i y_k)``, the product rounded first (as ``C += np.outer(x, y)``), on this machine.

    A BLAS computes ``alpha * (0 + x_i y_k) + C``, which is that for ``alpha = +-1``; a library
    that fused the product into ``C`` instead would not be, so it is checked once, on the shapes
    the updates use, and `IncrementalSpline` falls back to `_outer_into` plus an add otherwise.
    """
    rng = np.random.default_rng(0)
    for rows, width in ((3, 5), (65, 129), (300, 513)):
        for alpha in (1.0, -1.0):
            c = rng.standard_normal((rows, width))
            x, y = rng.standard_normal(rows), rng.standard_normal(width) / 3.0
            expected = c + alpha * np.outer(x, y)
            out = _dgemm(alpha, y[:, None], x[None, :], beta=1.0, c=c.T, overwrite_c=True)
            if not (np.shares_memory(out, c) and np.array_equal(c, expected)):
                return False
    return True


class IncrementalSpline:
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

    Every rank-1 update runs in place or into preallocated buffers (no ``np.outer`` temporaries):
    the inverse's as one ``dgemm`` over its whole padded rows where this BLAS adds the rounded
    products (`_gemm_adds_rounded_products`), else as a ``dger`` product plus an add. And
    the one-vector convolutions call the transforms behind `scipy.fft.rfft2` / `scipy.fft.irfft2`
    directly on a preallocated image: the same floating-point operations in the same order as
    the straightforward formulas, so the results (and Algorithm 1's choices) are bit for bit
    those of the textbook updates, at a fraction of the interpreter and allocation overhead.

    Parameters
    ----------
    kind
        Subspace kind (`node_kernel`).
    truth
        ``(m, C)`` true values at every node: samples are read from it.
    capacity
        Largest number of samples the spline will hold (preallocation; grows by doubling).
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
        self._inv = np.zeros((cap + 1, cap + 1))  # zeros: the padding columns take part in updates
        self._coef = np.zeros((cap + 1, self.C))  # [c; w], kept equal to inv @ [0; y]
        self._square = np.empty((cap + 1) ** 2)  # rank-1 term of the inverse's update (padded rows)
        self._border = np.empty(cap + 1)  # [1; K(S, x_new)]
        self._padded = np.zeros(cap + 1)  # the row factor of that term, zero in the padding
        self._column = np.empty((self.m, self.C))  # rank-1 term of the reconstruction's update
        self._diff = np.empty((self.m, self.C))
        self.n = 0
        self.sampled = np.zeros(self.m, dtype=bool)
        self.refresh = int(refresh)
        self._updates = 0
        self.recon = np.zeros((self.m, self.C))
        self._fft = None
        if kind in ("full", "diagonal"):
            coords = node_coordinates(kind)
            flat = coords[:, 0] * N_PHI + coords[:, 1]
            mirror = coords[:, 1] * N_PHI + coords[:, 0] if kind == "diagonal" else None
            self._fft = (np.fft.rfft2(torus_kernel_2d()), coords[:, 0], coords[:, 1], flat, mirror)
            self._image = np.zeros((N_PHI, N_PHI))
        self.node_error = np.sum(self.truth**2, axis=1) / 3.0
        self.sse = float(self.node_error.sum())
        self._score: tuple[NDArray, int] | None = None

    # --- state -------------------------------------------------------------------------------
    @property
    def nodes(self) -> NDArray:
        """Node indices of the current samples (slot order)."""
        return self._nodes[: self.n].copy()

    @property
    def mse(self) -> float:
        """Mean over nodes of the per-node error (mean over RGB of the squared error)."""
        return self.sse / self.m

    def publish_score(self, scores: NDArray, index: int) -> None:
        """Keep ``scores[index]`` equal to `mse` (``-1`` once every node is sampled) after each update.

        Algorithm 1's step 3 reads the 21 subspaces' scores from one array instead of asking each
        spline (`brdfval.sampling.adaptive.Algorithm1.lowest_psnr_subspace`).
        """
        self._score = (scores, int(index))
        self._publish()

    def _publish(self) -> None:
        if self._score is not None:
            scores, index = self._score
            scores[index] = self.sse / self.m if self.n < self.m else -1.0

    def copy(self) -> IncrementalSpline:
        """An independent copy of the state (the kernel and truth, read-only here, are shared).

        The copy evolves bit for bit as the original would: every array is copied with its
        capacity. It publishes no score until `publish_score` is called on it.
        """
        new = object.__new__(IncrementalSpline)
        shared = (id(self.K), id(self.truth))
        new.__dict__.update({k: v.copy() if isinstance(v, np.ndarray) and id(v) not in shared else v
                             for k, v in self.__dict__.items()})
        new._score = None
        return new

    def _grow(self) -> None:
        cap = 2 * len(self._nodes)
        rows, nodes = np.empty((cap, self.m)), np.empty(cap, dtype=np.int64)
        inv, coef = np.zeros((cap + 1, cap + 1)), np.zeros((cap + 1, self.C))
        rows[: self.n], nodes[: self.n] = self._rows[: self.n], self._nodes[: self.n]
        inv[: self.n + 1, : self.n + 1] = self._inv[: self.n + 1, : self.n + 1]
        coef[: self.n + 1] = self._coef[: self.n + 1]
        self._rows, self._nodes, self._inv, self._coef = rows, nodes, inv, coef
        self._square, self._border = np.empty((cap + 1) ** 2), np.empty(cap + 1)
        self._padded = np.zeros(cap + 1)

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
            self.recon.fill(0.0)
        else:
            self.recon[...] = self._kernel_sum(self._coef[1 : n + 1], n) + self._coef[0]

    def _finish(self) -> None:
        n = self.n
        self._updates += 1
        if self._updates >= self.refresh:
            self._reinvert()
            self._full_recon()
        diff = np.subtract(self.recon, self.truth, out=self._diff)
        err = np.einsum("ij,ij->i", diff, diff)
        err *= 1.0 / 3.0
        err[self._nodes[:n]] = 0.0
        self.node_error = err
        self.sse = float(err.sum())
        self._publish()

    def _convolve(self, w: NDArray, count: int) -> NDArray:
        """``sum_j w_j G(x - x_j)`` at every node as a circular convolution (FFT)."""
        g_hat, a, b, flat, mirror = self._fft
        nodes = self._nodes[:count]
        if w.ndim == 1 and _pocketfft is not None:
            # one weight vector (every add/remove): the transforms scipy.fft.rfft2/irfft2 run
            # (same plan, same normalisation, so the same bits) without their argument handling
            image = self._image
            image.fill(0.0)
            pixels = image.reshape(-1)
            pixels[flat[nodes]] = w
            if mirror is not None:  # each sample also stands at its mirror image (diagonal nodes: twice)
                pixels[mirror[nodes]] += w
            spectrum = _pocketfft.r2c(image, (0, 1), True, 0, None, 1)
            spectrum *= g_hat
            return _pocketfft.c2r(spectrum, (0, 1), N_PHI, False, 2, None, 1).reshape(-1).take(flat)
        wt = w.T
        image = np.zeros(wt.shape[:-1] + (N_PHI, N_PHI))
        image[..., a[nodes], b[nodes]] = wt
        if mirror is not None:
            image[..., b[nodes], a[nodes]] += wt
        out = scipy.fft.irfft2(scipy.fft.rfft2(image) * g_hat, s=(N_PHI, N_PHI))
        return out[..., a, b].T

    def _rank1_rows(self, x: NDArray, y: NDArray, rows: int, sign: float) -> None:
        """``inv[:rows, :len(y)] += sign * x y^T``, as the separately rounded ``x_i y_k`` added.

        The update runs over whole padded rows of the inverse's storage (one contiguous range,
        the padding columns getting ``x_i * 0``), so numpy and BLAS see one long vector instead
        of ``rows`` short ones; padding columns are overwritten before they are ever read.
        """
        padded = self._padded
        padded[: len(y)] = y
        padded[len(y):] = 0.0
        width = len(padded)
        if _gemm_adds_rounded_products():  # one pass over the rows instead of three
            _dgemm(sign, padded[:, None], np.ascontiguousarray(x)[None, :], beta=1.0,
                   c=self._inv[:rows].T, overwrite_c=True)
            return
        flat = self._inv.reshape(-1)[: rows * width]
        term = _outer_into(x, padded, self._square[: rows * width].reshape(rows, width)).reshape(-1)
        if sign > 0:
            flat += term
        else:
            flat -= term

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
            self.recon[...] = y
        else:
            inv = self._inv[: n + 1, : n + 1]
            coef = self._coef[: n + 1]
            b = self._border[: n + 1]
            b[0] = 1.0
            np.take(row, self._nodes[:n], out=b[1:])
            u = inv @ b
            s = row[node] - b @ u
            # bordered inverse and solution: e = (f(x_new) - y_new) / s; the interpolant changes
            # by -h e with h(x) = K(x, x_new) - u_0 - sum_j u_j K(x, x_j) (one kernel sum)
            e = (b @ coef - y) / s
            h = row - u[0] - self._kernel_sum(u[1:], n)
            coef += u[:, None] * e
            self._coef[n + 1] = -e
            us = u / s
            self._rank1_rows(u, us, n + 1, 1.0)
            np.negative(us, out=us)
            self._inv[: n + 1, n + 1] = us
            self._inv[n + 1, : n + 1] = us
            self._inv[n + 1, n + 1] = 1.0 / s
            self.recon -= _outer_into(h, e, self._column)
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
            self.recon -= _outer_into(q, c_last, self._column)
            self._coef[:n] -= v[:n, None] * c_last
            self._rank1_rows(B[:n, n], v[:n], n, -1.0)
        else:
            self.recon.fill(0.0)
        self.sampled[node] = False
        self.n = n - 1
        self._finish()
