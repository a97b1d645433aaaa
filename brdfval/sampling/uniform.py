"""Uniform sampling: regular per-subspace matrices with resolutions tuned on a database (Section 8).

"The uniform sampling places samples to each BRDF subspace by means of regular matrices with
resolution tuned independently in a way to achieve the [best] PSNR across the entire database for
required count of samples" (Filip & Vavra 2014, Section 8).

A *regular matrix* of resolution ``r`` along an azimuth takes the indices ``floor(48 k / r)``,
``k = 0..r-1`` (exactly every ``48 / r``-th azimuth when ``r`` divides 48). Per subspace kind
(`brdfval.reconstruction.subspaces`):

* ``full`` (``ti < tv``): ``r_i x r_v`` matrix, ``r_i * r_v`` samples, ``r`` a divisor of 48
  (`FULL_RESOLUTIONS`);
* ``diagonal``: the symmetric ``r x r`` matrix, ``r (r + 1) / 2`` distinct reciprocal samples,
  ``r`` a divisor of 48;
* ``line`` (elevation 0 against 48 view azimuths): ``r`` samples, ``1 <= r <= 48``;
* ``point``: its one sample.

Tuning: each subspace is reconstructed independently, so the database error of a subspace depends
only on its own resolution. The error of every candidate resolution is computed once for the whole
database (`lattice_spline`: on a regular lattice of the torus the periodic spline is diagonal in
Fourier space, so a candidate costs a few FFTs; the 1-D subspaces are solved directly), then an
exact dynamic programme over the sample count picks, for any required count, the resolutions of
least total error summed over the materials (each weighted by its inverse error under the
equal-density pattern, so that the sum tracks the mean PSNR over materials, see `tune_uniform`).
Without a database, the resolutions are those of
about equal density and square cells: the same programme minimises the proxy
``sum_s m_s (h_i^2 + h_v^2)``, ``h = 48 / r`` the spacing of the matrix (``h^2`` for 1-D subspaces).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import N_PHI, N_RECIPROCAL_SAMPLES
from brdfval.errors import BRDFValueError
from brdfval.reconstruction.reconstruct import reconstruct_samples
from brdfval.reconstruction.subspaces import Subspace, subspaces
from brdfval.reconstruction.tps import node_coordinates, node_kernel, solve_spline, torus_kernel_2d
from brdfval.sampling._database import compress_columns, database_names, database_truth
from brdfval.sampling.measurement import Measurer, SamplingResult
from brdfval.sampling.method import Artefact, MethodContext, PatternProducer, SamplingMethod, check_counts

__all__ = [
    "uniform_pattern",
    "uniform_patterns",
    "UniformTuning",
    "tune_uniform",
    "regular_indices",
    "subspace_matrix_nodes",
    "FULL_RESOLUTIONS",
    "lattice_spline",
    "REFERENCE_COUNT",
    "UniformParameters",
    "UNIFORM_PATTERN",
    "METHOD",
]

#: Resolutions of the 2-D matrices: the divisors of 48, so the matrices are exactly regular
#: (every ``48 / r``-th azimuth), and their splines have the closed form of `lattice_spline`.
FULL_RESOLUTIONS = (1, 2, 3, 4, 6, 8, 12, 16, 24)
DIAGONAL_RESOLUTIONS = (1, 2, 3, 4, 6, 8, 12, 16, 24, 48)
LINE_RESOLUTIONS = tuple(range(1, 49))
#: Count of the equal-density pattern whose per-material errors weight the tuning (the paper's
#: middle count), fixed so that a count's pattern does not depend on the other counts requested.
REFERENCE_COUNT = 911


def regular_indices(r: int) -> NDArray:
    """Azimuth indices of a regular matrix of resolution ``r`` along one axis."""
    if not 1 <= r <= N_PHI:
        raise ValueError(f"resolution {r} outside 1..{N_PHI}")
    return (np.arange(r) * N_PHI) // r


def subspace_matrix_nodes(sub: Subspace, resolution: tuple[int, ...]) -> NDArray:
    """Node indices (within ``sub``) of its regular matrix of the given resolution."""
    if sub.kind == "point":
        return np.array([0])
    if sub.kind == "line":
        return regular_indices(resolution[0])
    a = regular_indices(resolution[0])
    b = regular_indices(resolution[-1])
    pi, pv = np.meshgrid(a, b, indexing="ij")
    pi, pv = pi.ravel(), pv.ravel()
    if sub.kind == "diagonal":
        keep = pi <= pv
        pi, pv = pi[keep], pv[keep]
        # node index of (pi, pv) with pi <= pv in the row-major upper triangle
        return pi * N_PHI - pi * (pi - 1) // 2 + (pv - pi)
    return pi * N_PHI + pv


def _lattice_spectrum(image: NDArray, r_i: int, r_v: int) -> NDArray:
    si, sv = N_PHI // r_i, N_PHI // r_v
    if si * r_i != N_PHI or sv * r_v != N_PHI:
        raise ValueError(f"lattice resolutions must divide {N_PHI}, got {r_i} x {r_v}")
    y = image[::si, ::sv]
    c = y.mean(axis=(0, 1))
    out = np.zeros(image.shape, dtype=complex)
    if r_i * r_v > 1:
        g_hat = _kernel_spectrum()
        alias = g_hat.reshape(si, r_i, sv, r_v).sum(axis=(0, 2))
        alias[0, 0] = 1.0
        omega = np.fft.fft2(y - c, axes=(0, 1)) / alias[..., None] * (N_PHI * N_PHI / (r_i * r_v))
        omega[0, 0] = 0.0
        out = g_hat[..., None] * np.tile(omega, (si, sv, 1))
    out[0, 0] = N_PHI * N_PHI * c
    return out


@lru_cache(maxsize=1)
def _kernel_spectrum() -> NDArray:
    return np.real(np.fft.fft2(torus_kernel_2d()))


def lattice_spline(image: NDArray, r_i: int, r_v: int) -> NDArray:
    """Periodic thin-plate spline through ``image`` sampled on the regular ``r_i x r_v`` lattice.

    ``image`` is ``(48, 48, C)``; only its values at ``(48 / r_i) a, (48 / r_v) b`` are used; the
    spline (`brdfval.reconstruction.tps`) is returned at all ``48 x 48`` nodes. On a lattice the
    weight image is lattice-periodic in frequency, so with ``G^`` the kernel's spectrum and
    ``A(q) = sum_{k = q mod r} G^(k)`` the weights' coarse spectrum is
    ``48^2 / (r_i r_v) * DFT_r(y - mean y) / A`` and the spline ``mean y + IDFT(G^ * tiled weights)``:
    exactly what the bordered solve gives, in ``O(m log m)`` per candidate.
    """
    return np.real(np.fft.ifft2(_lattice_spectrum(image, r_i, r_v), axes=(0, 1)))


def _candidates(sub: Subspace, max_count: int) -> list[tuple[int, ...]]:
    if sub.kind == "point":
        return [(1,)]
    if sub.kind == "line":
        return [(r,) for r in LINE_RESOLUTIONS if r <= max_count]
    if sub.kind == "diagonal":
        return [(r,) for r in DIAGONAL_RESOLUTIONS if r * (r + 1) // 2 <= max_count]
    return [(a, b) for a in FULL_RESOLUTIONS for b in FULL_RESOLUTIONS if a * b <= max_count]


@dataclass
class UniformTuning:
    """Database error of every candidate resolution of every subspace.

    ``options[s]`` lists ``(resolution, count, error)`` for subspace ``s``; error is the sum over
    materials of the subspace's SSE (mean over RGB), or the density proxy without a database.
    """

    options: list[list[tuple[tuple[int, ...], int, float]]]
    source: str

    def resolutions(self, count: int) -> list[tuple[int, ...]]:
        """Least-error resolutions of the 21 subspaces with exactly ``count`` samples in all."""
        inf = float("inf")
        best = np.full(count + 1, inf)
        best[0] = 0.0
        choice = []
        for opts in self.options:
            new = np.full(count + 1, inf)
            arg = np.full(count + 1, -1)
            for k, (_, c, err) in enumerate(opts):
                if c > count:
                    continue
                cand = np.full(count + 1, inf)
                cand[c:] = best[: count + 1 - c] + err
                better = cand < new
                new[better], arg[better] = cand[better], k
            best = new
            choice.append(arg)
        if not np.isfinite(best[count]):
            raise BRDFValueError(f"no combination of regular matrices has exactly {count} samples")
        out: list[tuple[int, ...]] = []
        t = count
        for opts, arg in zip(reversed(self.options), reversed(choice), strict=True):
            k = int(arg[t])
            out.append(opts[k][0])
            t -= opts[k][1]
        return out[::-1]


def _relative_weights(truth: NDArray, count: int) -> NDArray:
    """Per-column weights ``1 / SSE_j`` of each material's reconstruction from the equal-density
    pattern of ``count`` samples (repeated over its three channels)."""
    ref = _pattern(tune_uniform(None, max_count=count), count)
    ids = ref.sample_ids
    recon = reconstruct_samples(ids, truth[ids])
    sse = ((recon - truth) ** 2).reshape(len(truth), -1, 3).sum(axis=(0, 2))
    sse = np.where(sse > 0, sse, sse[sse > 0].min() if np.any(sse > 0) else 1.0)
    return np.repeat(1.0 / sse, 3)


def tune_uniform(
    db: Any | None = None, max_count: int = 2007, progress: bool = False, weighting: str = "relative"
) -> UniformTuning:
    """Candidate errors for `UniformTuning` (see the module docstring); ``db`` None: density proxy.

    ``weighting="relative"`` (default) weights each material's squared error by the inverse of its
    error under the equal-density pattern of `REFERENCE_COUNT` samples: the first-order expansion of
    the *mean PSNR over the materials* (``-10 log10 SSE_j`` averaged), so the matrices serve every
    material rather than the brightest (materials are on relative scales). ``"absolute"``: plain
    sum of squared errors over the database.
    """
    if weighting not in ("relative", "absolute"):
        raise ValueError(f"weighting must be 'relative' or 'absolute', got {weighting!r}")
    subs = subspaces()
    cands = [_candidates(s, max_count) for s in subs]
    if db is None:
        options = []
        for s, cs in zip(subs, cands, strict=True):
            opts = []
            for r in cs:
                c = len(subspace_matrix_nodes(s, r))
                spacing = (N_PHI / np.asarray(r, dtype=float)) ** 2
                proxy = s.size * (2 * spacing[0] if s.kind == "diagonal" else spacing.sum())
                opts.append((r, c, 0.0 if s.kind == "point" else float(proxy)))
            options.append(opts)
        return UniformTuning(options, "equal density")
    truth = database_truth(db)
    if weighting == "relative":
        truth *= np.sqrt(_relative_weights(truth, REFERENCE_COUNT))
    options: list[list] = [[] for _ in subs]
    bar = tqdm(total=sum(len(c) for c in cands), desc="uniform tuning", unit="matrix", disable=not progress)
    for s, cs in zip(subs, cands, strict=True):
        y = compress_columns(truth[s.sample_ids], 1e-12)  # exact sums of errors, fewer columns
        if s.kind in ("full", "diagonal"):
            image = np.zeros((N_PHI, N_PHI, y.shape[1]))
            x = node_coordinates(s.kind)
            if s.kind == "diagonal":  # symmetric: the lower triangle mirrors the upper one
                image[x[:, 1], x[:, 0]] = y
            image[x[:, 0], x[:, 1]] = y
            image_hat = np.fft.fft2(image, axes=(0, 1))
        for r in cs:
            nodes = subspace_matrix_nodes(s, r)
            if s.kind == "point":
                err = 0.0
            elif s.kind == "line":
                K, P = node_kernel("line")
                w, c = solve_spline(K[np.ix_(nodes, nodes)], P[nodes], y[nodes])
                diff = K[:, nodes] @ w + P @ c - y
                err = float(np.einsum("ij,ij->", diff, diff)) / 3.0
            elif s.kind == "full":  # every node of the image counts: Parseval, no inverse FFT
                diff = _lattice_spectrum(image, r[0], r[-1]) - image_hat
                err = float(np.sum(diff.real**2 + diff.imag**2)) / (N_PHI * N_PHI) / 3.0
            else:
                recon = lattice_spline(image, r[0], r[-1])
                diff = recon[x[:, 0], x[:, 1]] - y
                err = float(np.einsum("ij,ij->", diff, diff)) / 3.0
            options[s.index].append((r, len(nodes), err))
            bar.update(1)
    bar.close()
    return UniformTuning(options, f"database of {len(database_names(db))} materials")


def _pattern(tuning: UniformTuning, count: int) -> SamplingPattern:
    if not len(subspaces()) <= count <= N_RECIPROCAL_SAMPLES:
        raise BRDFValueError(
            f"uniform sampling needs between 21 and {N_RECIPROCAL_SAMPLES} samples, got {count}"
        )
    res = tuning.resolutions(count)
    pos = np.concatenate(
        [s.positions[subspace_matrix_nodes(s, r)] for s, r in zip(subspaces(), res, strict=True)]
    )
    return SamplingPattern(
        pos,
        method="uniform",
        source_material=tuning.source,
        parameters={
            "resolutions": {f"{s.ti},{s.tv}": list(r) for s, r in zip(subspaces(), res, strict=True)}
        },
    )


def uniform_patterns(
    counts: Iterable[int], db: Any | None = None, progress: bool = False
) -> list[SamplingPattern]:
    """Uniform patterns for several counts from one tuning run (the tuning is count-independent)."""
    # checked before the tuning on the database
    counts = check_counts(counts, minimum=len(subspaces()), why="one matrix per subspace")
    tuning = tune_uniform(db, max_count=max(counts), progress=progress)
    return [_pattern(tuning, c) for c in counts]


def uniform_pattern(count: int, db: Any | None = None, progress: bool = False) -> SamplingPattern:
    """Uniform pattern of ``count`` samples: per-subspace regular matrices tuned on ``db`` (Section 8).

    Parameters
    ----------
    count
        Number of reciprocal samples (at least 21, one per subspace).
    db
        `Database` (or sequence of tables) to tune the resolutions on; None: equal sample density.
    """
    return uniform_patterns([count], db, progress)[0]


# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class UniformParameters:
    """Parameters of the uniform patterns."""

    tuned: bool = field(default=True, metadata={
        "help": "tune the matrix resolutions on the database (off: equal density, no database)"})


def _compute_patterns(db: Any, counts: list[int], parameters: dict[str, Any], progress: bool = False,
                      threads: int = 1) -> list[SamplingPattern]:
    if parameters["tuned"] and db is None:
        raise BRDFValueError("tuned uniform patterns need a database (or tuned=False: equal density)")
    return uniform_patterns(counts, db if parameters["tuned"] else None, progress=progress)


#: The uniform patterns of a database: one tuning serves every count.
UNIFORM_PATTERN = PatternProducer("uniform", modules=(__name__,), compute=_compute_patterns,
                                  batch_counts=True)


def _artefacts(context: MethodContext) -> list[Artefact]:
    return [Artefact.of(UNIFORM_PATTERN, context.count, context.parameters)]


def _select(measurer: Measurer, context: MethodContext) -> SamplingResult:
    """The database's uniform pattern of the count, measured on the query."""
    (artefact,) = _artefacts(context)
    pattern = context.resources.pattern(artefact, progress=context.progress)
    return SamplingResult(pattern, measurer.measure(pattern.positions))


METHOD = SamplingMethod(
    name="uniform",
    kind="fixed",
    summary="regular matrices per subspace, resolutions tuned on the database (Section 8)",
    parameters=UniformParameters,
    select=_select,
    artefacts=_artefacts,
    learns_from_database=lambda parameters: bool(parameters.tuned),
    modules=(__name__,),
    style={"color": "tab:green"},
)
