"""Reference adaptive sampling: Algorithm 1 of Filip & Vavra 2014 (Section 6).

The algorithm, as the paper lists it, over the 21 reciprocal-distinct subspaces
(`brdfval.reconstruction.subspaces`; the pair ``(tv, ti)`` is the transpose of ``(ti, tv)`` and
holds the same reciprocal samples):

1. select one sample in each subspace: the node whose value is closest to the subspace mean;
2. reconstruct the missing values (periodic thin-plate splines, `brdfval.reconstruction.tps`);
3. select the subspace with the lowest PSNR;
4. add a sample where the distance of the reconstructed and true values is largest in it;
5. go to 2 until the requested number of samples is reached;
6. for each sample not alone in its subspace: remove it and perform steps 2-4;
7. repeat step 6 (``passes`` times).

Definitions, consistent with `brdfval.data.metrics` (mean over RGB of the squared error):

* the *error of a node* is the mean over RGB of its squared reconstruction error, summed over
  materials when the truth holds several (the *global* pattern); "distance" in steps 1 and 4 is
  this quantity, so step 4 picks the node of largest error;
* the *subspace PSNR* is ``10 log10(m / SSE)`` over the subspace's ``m`` reciprocal samples, so
  "lowest PSNR" is "largest mean node error" (a subspace with every node sampled is never chosen);
* step 6 iterates over the samples as they are when the pass starts; reserved samples (the
  alignment slice of *global*) are never removed.

The result is the best pattern seen, over the pattern after step 5 and after every pass: a pass
of step 6 is a greedy move that can lose PSNR, so returning its last state could be worse than
not refining at all.

Speed: only the subspace a change touches is updated, by bordering or downdating the inverse of
its spline system (`IncrementalSpline`), and its reconstruction at all nodes is one kernel sum
(a product with precomputed kernel rows, or an FFT convolution for many samples). An update
costs ``O(n^2)`` for the ``n`` samples of that subspace (up to ~400 of 2304 at 1438 samples),
and the refinement passes, ``2 * count`` updates each, take most of the time. The rank-1
updates run as single BLAS/numpy calls over preallocated buffers and each spline publishes its
step-3 score into one array, with the same floating-point operations as the plain formulas: the
patterns are bit for bit those of the code before (tested against a frozen copy of it). Steps
2-5 do not depend on the count they stop at, so `Algorithm1.run_counts` / `adaptive_patterns`
add the samples once for several counts and refine a copy of the state at each
(``ADAPTIVE_PATTERN`` gets all counts of a material together). The paper reports 70 minutes for
1438 samples of one BRDF; this takes under a second on one core (median over the benchmark's
materials; ``benchmarks/bench_adaptive.py`` prints it next to the previous code's figure).
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.reconstruction.subspaces import _id_to_location, sample_values, subspaces
from brdfval.reconstruction.tps import IncrementalSpline
from brdfval.sampling._database import compress_columns
from brdfval.sampling.measurement import Measurer, SamplingResult
from brdfval.sampling.method import (
    Artefact,
    MethodContext,
    PatternProducer,
    SamplingMethod,
    check_counts,
    check_passes,
)

__all__ = ["Algorithm1", "Algorithm1Result", "adaptive_pattern", "adaptive_patterns", "DEFAULT_PASSES",
           "AdaptiveParameters", "ADAPTIVE_PATTERN", "METHOD"]

#: Refinement passes (steps 6-7) by default; see benchmarks/RESULTS.md for the PSNR-vs-passes curve.
DEFAULT_PASSES = 2


class Algorithm1:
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
            IncrementalSpline(s.kind, compress_columns(truth[s.sample_ids], compress), capacity=64)
            for s in self.subspaces
        ]
        # step 3's scores (each subspace's mean node error), kept current by the splines themselves
        self._scores = np.empty(len(self.splines))
        for k, sp in enumerate(self.splines):
            sp.publish_score(self._scores, k)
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
        """Step 3: index of the subspace of lowest PSNR among those with an unsampled node.

        The largest mean node error (``-1`` where every node is sampled), read from the scores
        each spline publishes after every update (`IncrementalSpline.publish_score`).
        """
        return int(np.argmax(self._scores))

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

    def copy(self) -> Algorithm1:
        """An independent copy of the state that evolves bit for bit as this one would."""
        new = object.__new__(Algorithm1)
        new.__dict__.update(self.__dict__)
        new.splines = [sp.copy() for sp in self.splines]
        new._scores = self._scores.copy()
        for k, sp in enumerate(new.splines):
            sp.publish_score(new._scores, k)
        new.reserved = set(self.reserved)
        new.history = list(self.history)
        return new

    def _check_count(self, count: int) -> None:
        n_sub = len(self.subspaces)
        minimum = self.count + sum(1 for sp in self.splines if sp.n == 0)
        if not minimum <= count <= N_RECIPROCAL_SAMPLES:
            raise BRDFValueError(
                f"Algorithm 1 needs between {minimum} (one sample per each of the {n_sub} subspaces"
                f"{' plus the reserved ones' if self.reserved else ''}) and {N_RECIPROCAL_SAMPLES} "
                f"samples, got {count}"
            )

    def _refine(self, passes: int, progress=None) -> NDArray:
        """Steps 6-7 from the state after step 5; the best pattern seen (module docstring)."""
        best_sse, best_ids = self.sse, self.sample_ids()
        self.history = [("step 5", self.psnr)]
        for p in range(passes):
            self.refine_pass(progress)
            self.history.append((f"pass {p + 1}", self.psnr))
            if self.sse < best_sse:
                best_sse, best_ids = self.sse, self.sample_ids()
        self.best_sse = best_sse
        return best_ids

    def run(self, count: int, passes: int = DEFAULT_PASSES, progress: bool = False) -> NDArray:
        """Steps 1-7; returns the sample ids of the best pattern seen (see the module docstring)."""
        (result,) = self.run_counts([count], passes=passes, progress=progress)
        return result.sample_ids

    def run_counts(self, counts: Iterable[int], passes: int = DEFAULT_PASSES,
                   progress: bool = False) -> list[Algorithm1Result]:
        """Steps 1-7 for several counts in one run: one result per count, in the order given.

        Steps 2-5 do not depend on the count they stop at, so the additions that reach a smaller
        count are the first additions towards a larger one: the samples are added once, in
        ascending order of the counts, and at each count a copy of the state (`copy`, bit for
        bit) is refined (steps 6-7) while the original grows on. Each result is the one
        ``Algorithm1(...).run(count, passes)`` returns, exactly; this object ends in the state
        of the largest count (its `history` and ``best_sse``).
        """
        counts = [int(c) for c in counts]
        for c in counts:
            self._check_count(c)
        order = sorted(set(counts))
        bar = tqdm(total=sum(c + passes * c for c in order), desc="adaptive", unit="step",
                   disable=not progress)
        self.step1()
        bar.update(self.count)
        done: dict[int, Algorithm1Result] = {}
        for k, c in enumerate(order):
            t0 = time.perf_counter()
            self.grow(c, bar)
            state = self if k == len(order) - 1 else self.copy()
            ids = state._refine(int(passes), bar)
            done[c] = Algorithm1Result(ids, list(state.history), float(state.best_sse),
                                       time.perf_counter() - t0)
        bar.close()
        return [done[c] for c in counts]


@dataclass(frozen=True)
class Algorithm1Result:
    """One count's outcome of `Algorithm1.run_counts`.

    Attributes
    ----------
    sample_ids
        Reciprocal-sample ids of the best pattern seen, ascending.
    history
        ``(stage, PSNR)`` after step 5 and after each pass.
    best_sse
        Total node error of that pattern.
    seconds
        This count's share of the run: the additions since the previous (smaller) count and its
        refinement passes; the shares of a run add up to its time.
    """

    sample_ids: NDArray
    history: list[tuple[str, float]]
    best_sse: float
    seconds: float


def adaptive_patterns(
    table: BRDFTable, counts: Iterable[int], passes: int = DEFAULT_PASSES, progress: bool = False
) -> list[SamplingPattern]:
    """Algorithm 1 (Section 6) for one material at several counts in one run (`Algorithm1.run_counts`).

    Each pattern is exactly ``adaptive_pattern(table, count, passes)``; steps 2-5 run once, up
    to the largest count. Each pattern's ``seconds`` parameter is its count's share of the run
    (`Algorithm1Result.seconds`). The linear algebra runs on one BLAS thread.
    """
    counts, passes = check_counts(counts), check_passes(passes)
    if not isinstance(table, BRDFTable):
        raise BRDFValueError(f"Algorithm 1 needs a BRDFTable (brdfval.BRDFTable(values) of an array), "
                             f"got {type(table).__name__}")
    # one BLAS thread: the updates are products of a few hundred, where threads only add
    # synchronisation (and on a busy machine cost several times the work)
    with threadpool_limits(limits=1):
        algo = Algorithm1(sample_values(table.values))
        results = algo.run_counts(counts, passes=passes, progress=progress)
    return [
        SamplingPattern(
            reciprocal_positions()[r.sample_ids],
            method="adaptive",
            source_material=table.name,
            parameters={"passes": passes, "psnr_history": [[k, round(v, 4)] for k, v in r.history],
                        "seconds": round(r.seconds, 4)},
        )
        for r in results
    ]


def adaptive_pattern(
    table: BRDFTable, count: int, passes: int = DEFAULT_PASSES, progress: bool = False
) -> SamplingPattern:
    """Algorithm 1 (Section 6) for one material: the reference adaptive pattern of ``count`` samples.

    Parameters
    ----------
    table
        The material's full table (the truth that guides sample placement).
    count
        Number of reciprocal samples, at least 21 (one per subspace).
    passes
        Refinement passes of steps 6-7 (`DEFAULT_PASSES`).
    progress
        Show a tqdm progress bar.

    Returns
    -------
    SamplingPattern
        ``method="adaptive"``, parameters recording ``passes``, the PSNR after each pass and the
        ``seconds`` the run took.
    """
    (pattern,) = adaptive_patterns(table, [count], passes=passes, progress=progress)
    return pattern


# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class AdaptiveParameters:
    """Parameters of Algorithm 1 (also those of the template patterns of proposed1 and the oracle)."""

    passes: int = field(default=DEFAULT_PASSES,
                        metadata={"help": "refinement passes of Algorithm 1 (steps 6-7)", "shared": "passes"})


def _compute_patterns(table: BRDFTable, counts: list[int], parameters: dict[str, Any], progress: bool = False,
                      threads: int = 1) -> list[SamplingPattern]:
    return adaptive_patterns(table, counts, passes=int(parameters["passes"]), progress=progress)


#: Algorithm 1 on one material: the artefact behind *adaptive*, and the template patterns of
#: *proposed1* and the *oracle* (one per database material and count). ``batch_counts``: the
#: experiment asks for all counts of a material at once, computed in one run (`adaptive_patterns`).
ADAPTIVE_PATTERN = PatternProducer("adaptive", modules=(__name__,), compute=_compute_patterns,
                                   per_material=True, batch_counts=True)


def _artefacts(context: MethodContext) -> list[Artefact]:
    return [Artefact.of(ADAPTIVE_PATTERN, context.count, context.parameters, context.query)]


def _select(measurer: Measurer, context: MethodContext) -> SamplingResult:
    """The query's adaptive pattern (computed on its whole table), then measured there."""
    (artefact,) = _artefacts(context)
    pattern = context.resources.pattern(artefact, progress=context.progress)
    return SamplingResult(pattern, measurer.measure(pattern.positions),
                          info={"seconds": float(pattern.parameters.get("seconds", 0.0))})


METHOD = SamplingMethod(
    name="adaptive",
    kind="reference",
    summary="Algorithm 1 on the query's own table (Section 6): the reference of a count",
    parameters=AdaptiveParameters,
    select=_select,
    artefacts=_artefacts,
    modules=(__name__,),
    style={"color": "tab:blue", "lw": 2.0},
)
