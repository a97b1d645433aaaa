"""Which differences between sampling methods are real: paired statistics over materials.

Filip & Vavra 2014 compare methods by their mean PSNR over the 150 materials (Section 8, Figures
6 and 7). A mean can be carried by a few materials; a material scientist needs to know whether
method A beats method B on *their* materials. Every method is scored on the same materials, so
the comparisons are paired: for a count and a set of materials (all, or one category) and two
methods A and B, with ``d_k = PSNR_A(k) - PSNR_B(k)`` over the materials ``k`` scored by both:

* **mean difference** ``mean(d)`` [dB] with a **bootstrap 95 % interval**
  (`scipy.stats.bootstrap`, BCa, 9,999 resamples of the materials; the seed is derived from the
  comparison itself, so a rerun gives the same interval);
* the **win rate**: the fraction of materials where A's PSNR is higher (ties count one half);
* a **paired test**: the Wilcoxon signed-rank test (`scipy.stats.wilcoxon`, two-sided, zero
  differences dropped; exact for small samples), robust to the heavy tails of PSNR differences,
  with **Holm's correction** for the comparisons made at one count and scope (all pairs of
  ranked methods over all materials; the best method against each other one within a category);
* a difference **holds** when the corrected p-value is below ``alpha`` (0.05) *and* the interval
  excludes 0 (both the rank test and the mean agree).

Intervals are given only from `smallest_decisive_n` materials on (6 at ``alpha = 0.05``): with
fewer, the exact signed-rank test cannot reach ``alpha`` even when one method is better on every
material (its smallest two-sided p-value is ``2 / 2^n``), and a bootstrap of so few values returns
little more than their range (two materials have three distinct resamples), which a "95 %
interval" would overstate. A category of the built-in database with 2 to 4 materials (paper,
wallpaper, plaster, others) gets its best mean, no interval, and every other method as tied.

Differences below `TIE_DB` are zero (floating-point noise between identical reconstructions), so
two identical methods never differ: p = 1, interval [0, 0], win rate 0.5.

`recommend` says, per category and count, which method to use: the highest mean PSNR, the
interval of its mean, the methods it does not beat (the "tied" ones), and its margin over the
runner-up with that interval. Only ranked methods take part (the registry's ``fixed`` and
``measurement`` kinds; the *adaptive* reference and the *oracle* bound are not choices for an
unknown material).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

__all__ = [
    "ALPHA",
    "N_RESAMPLES",
    "TIE_DB",
    "ALL",
    "smallest_decisive_n",
    "NO_INTERVAL",
    "PairedComparison",
    "Recommendation",
    "holm",
    "paired_difference",
    "compare_pairs",
    "compare_methods",
    "recommend",
    "mean_interval",
    "describe_statistics",
]

#: Family-wise error rate of the corrected tests.
ALPHA = 0.05
#: Bootstrap resamples of the materials.
N_RESAMPLES = 9999
#: PSNR differences [dB] smaller than this are ties.
TIE_DB = 1e-9
#: The scope of the comparisons over every material.
ALL = "all materials"
_CONFIDENCE = 0.95
#: Shown in place of an interval that was not computed (fewer materials than `smallest_decisive_n`).
NO_INTERVAL = "(too few materials for an interval)"


@dataclass(frozen=True)
class PairedComparison:
    """Method A against method B at one count over the materials of one scope.

    ``mean_difference``, ``ci_low``, ``ci_high`` are ``PSNR_A - PSNR_B`` in dB; ``win_rate`` is
    the fraction of materials where A is better (ties one half); ``p_value`` the Wilcoxon
    signed-rank p-value, ``p_adjusted`` Holm's over the comparisons of the same count and scope;
    ``holds`` as in the module docstring.
    """

    scope: str
    count: int
    method_a: str
    method_b: str
    n: int
    mean_difference: float
    ci_low: float
    ci_high: float
    win_rate: float
    p_value: float
    p_adjusted: float
    holds: bool

    def to_dict(self) -> dict[str, Any]:
        """As a JSON-ready dict (undefined numbers, NaN, as ``None``)."""
        return _json_ready(asdict(self))


@dataclass(frozen=True)
class Recommendation:
    """The method to use for one category at one count (see `recommend`)."""

    scope: str
    count: int
    method: str
    n: int
    mean_psnr: float
    ci_low: float
    ci_high: float
    tied: tuple[str, ...]
    runner_up: str | None
    margin: float | None
    margin_ci_low: float | None
    margin_ci_high: float | None

    def to_dict(self) -> dict[str, Any]:
        """As a JSON-ready dict (undefined numbers, NaN, as ``None``)."""
        d = _json_ready(asdict(self))
        d["tied"] = list(self.tied)
        return d


def _json_ready(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


def holm(p_values: ArrayLike) -> NDArray:
    """Holm's step-down adjusted p-values (family-wise error control under any dependence).

    The ``i``-th smallest of ``m`` p-values is multiplied by ``m - i + 1`` (``i`` from 1), made
    non-decreasing in that order and capped at 1 (Holm 1979). ``NaN`` entries stay ``NaN`` and do
    not count in ``m``.
    """
    p = np.asarray(p_values, dtype=np.float64).ravel()
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    if ok.size == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    factors = ok.size - np.arange(ok.size)
    out[order] = np.minimum(1.0, np.maximum.accumulate(factors * p[order]))
    return out


def _seed(*parts: Any) -> int:
    """A seed made from what is compared (the same interval however the comparisons are ordered)."""
    return int.from_bytes(hashlib.sha256(repr(parts).encode()).digest()[:8], "little")


def smallest_decisive_n(alpha: float = ALPHA) -> int:
    """Fewest pairs at which the exact two-sided Wilcoxon signed-rank test can give ``p < alpha``.

    Its smallest p-value, every difference of one sign, is ``2 / 2^n``: 6 pairs at ``alpha = 0.05``
    (``p = 0.031``; 5 give 0.0625).
    """
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    n = 1
    while 2.0 ** (1 - n) >= alpha:
        n += 1
    return n


def mean_interval(x: ArrayLike, seed: int = 0, n_resamples: int = N_RESAMPLES,
                  method: str = "BCa", min_n: int = 2) -> tuple[float, float]:
    """Bootstrap 95 % interval of the mean of ``x`` (`scipy.stats.bootstrap`).

    A constant sample has the interval ``[x, x]``; fewer than ``min_n`` values (at least 2) give
    ``(nan, nan)``.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    if x.size < max(2, min_n):
        return (math.nan, math.nan)
    if np.ptp(x) == 0:
        return (float(x[0]), float(x[0]))
    ci = stats.bootstrap((x,), np.mean, confidence_level=_CONFIDENCE, n_resamples=int(n_resamples),
                         method=method, vectorized=True, rng=np.random.default_rng(seed)).confidence_interval
    return (float(ci.low), float(ci.high))


def paired_difference(a: ArrayLike, b: ArrayLike, seed: int = 0, n_resamples: int = N_RESAMPLES,
                      min_n: int = 2) -> dict[str, float]:
    """Paired statistics of ``a - b`` (PSNR of two methods on the same materials).

    Pairs where either value is not finite are left out. Returns ``n``, ``mean_difference``,
    ``ci_low``, ``ci_high`` (NaN from fewer than ``min_n`` pairs), ``win_rate`` and the
    uncorrected Wilcoxon ``p_value`` (1 when every difference is a tie, NaN without pairs).
    """
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    if a.shape != b.shape:
        raise ValueError(f"paired values need equal lengths, got {a.size} and {b.size}")
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    d = np.where(np.abs(d) < TIE_DB, 0.0, d)
    n = int(d.size)
    if n == 0:
        return {"n": 0, "mean_difference": math.nan, "ci_low": math.nan, "ci_high": math.nan,
                "win_rate": math.nan, "p_value": math.nan}
    win_rate = float((np.sum(d > 0) + 0.5 * np.sum(d == 0)) / n)
    p = 1.0 if not np.any(d) else float(stats.wilcoxon(d, zero_method="wilcox").pvalue)
    low, high = mean_interval(d, seed, n_resamples, min_n=min_n)
    return {"n": n, "mean_difference": float(d.mean()), "ci_low": low, "ci_high": high,
            "win_rate": win_rate, "p_value": p}


def compare_pairs(psnr: Mapping[str, Mapping[str, float]], pairs: Sequence[tuple[str, str]], scope: str,
                  count: int, alpha: float = ALPHA, n_resamples: int = N_RESAMPLES) -> list[PairedComparison]:
    """One family of comparisons: ``pairs`` of methods over the materials of ``psnr[method]``
    (material -> PSNR), Holm-corrected together."""
    raw = []
    for a, b in pairs:
        mats = sorted(set(psnr.get(a, {})) & set(psnr.get(b, {})))
        raw.append(paired_difference([psnr[a][m] for m in mats], [psnr[b][m] for m in mats],
                                     seed=_seed(scope, count, a, b), n_resamples=n_resamples,
                                     min_n=smallest_decisive_n(alpha)))
    adjusted = holm([r["p_value"] for r in raw])
    out = []
    for (a, b), r, p_adj in zip(pairs, raw, adjusted, strict=True):
        holds = bool(np.isfinite(p_adj) and p_adj < alpha and np.isfinite(r["ci_low"])
                     and (r["ci_low"] > 0 or r["ci_high"] < 0))
        out.append(PairedComparison(scope=scope, count=int(count), method_a=a, method_b=b, n=r["n"],
                                    mean_difference=r["mean_difference"], ci_low=r["ci_low"],
                                    ci_high=r["ci_high"], win_rate=r["win_rate"], p_value=r["p_value"],
                                    p_adjusted=float(p_adj), holds=holds))
    return out


def _table(rows: Iterable[Mapping[str, Any]], count: int,
           materials: set[str] | None) -> dict[str, dict[str, float]]:
    """method -> material -> PSNR of the successful rows at ``count`` (``materials``: a scope)."""
    out: dict[str, dict[str, float]] = {}
    for r in rows:
        if int(r["count"]) != int(count) or str(r.get("status", "ok")) != "ok":
            continue
        if materials is not None and r["material"] not in materials:
            continue
        value = float(r["psnr"])
        if math.isfinite(value) or value == math.inf:
            out.setdefault(str(r["method"]), {})[str(r["material"])] = value
    return out


def _scopes(rows: Sequence[Mapping[str, Any]]) -> dict[str, set[str] | None]:
    categories: dict[str, set[str]] = {}
    for r in rows:
        categories.setdefault(str(r.get("category", "?")), set()).add(str(r["material"]))
    return {ALL: None, **{c: categories[c] for c in sorted(categories)}}


def _means(table: Mapping[str, Mapping[str, float]], methods: Sequence[str]) -> dict[str, float]:
    out = {}
    for m in methods:
        v = np.array([x for x in table.get(m, {}).values() if math.isfinite(x)])
        if v.size:
            out[m] = float(v.mean())
    return out


def compare_methods(rows: Sequence[Mapping[str, Any]], methods: Sequence[str], counts: Sequence[int],
                    alpha: float = ALPHA, n_resamples: int = N_RESAMPLES) -> list[PairedComparison]:
    """Every pair of ``methods`` at every count over all materials (one Holm family per count);
    each pair ordered so that ``method_a`` has the higher mean PSNR."""
    out: list[PairedComparison] = []
    for c in counts:
        table = _table(rows, c, None)
        means = _means(table, methods)
        ranked = sorted(means, key=lambda m: (-means[m], list(methods).index(m)))
        pairs = [(ranked[i], ranked[j]) for i in range(len(ranked)) for j in range(i + 1, len(ranked))]
        out += compare_pairs(table, pairs, ALL, c, alpha, n_resamples)
    return out


def recommend(rows: Sequence[Mapping[str, Any]], methods: Sequence[str], counts: Sequence[int],
              alpha: float = ALPHA, n_resamples: int = N_RESAMPLES
              ) -> tuple[list[Recommendation], list[PairedComparison]]:
    """Per scope (all materials, then each category) and count, the method to use.

    The method of highest mean PSNR is compared with every other method (one Holm family per
    scope and count); the methods it does not beat by a difference that holds are ``tied`` with
    it. Returns the recommendations and the comparisons they rest on.
    """
    recs: list[Recommendation] = []
    comparisons: list[PairedComparison] = []
    for scope, materials in _scopes(rows).items():
        for c in counts:
            table = _table(rows, c, materials)
            means = _means(table, methods)
            if not means:
                continue
            ranked = sorted(means, key=lambda m: (-means[m], list(methods).index(m)))
            best = ranked[0]
            family = compare_pairs(table, [(best, m) for m in ranked[1:]], scope, c, alpha, n_resamples)
            comparisons += family
            values = [v for v in table[best].values() if math.isfinite(v)]
            low, high = mean_interval(values, _seed(scope, c, best), n_resamples,
                                      min_n=smallest_decisive_n(alpha))
            first = family[0] if family else None
            recs.append(Recommendation(
                scope=scope, count=int(c), method=best, n=len(values), mean_psnr=means[best],
                ci_low=low, ci_high=high, tied=tuple(f.method_b for f in family if not f.holds),
                runner_up=first.method_b if first else None,
                margin=first.mean_difference if first else None,
                margin_ci_low=first.ci_low if first else None,
                margin_ci_high=first.ci_high if first else None))
    return recs, comparisons


def describe_statistics(alpha: float = ALPHA, n_resamples: int = N_RESAMPLES) -> dict[str, Any]:
    """How the statistics were made (for ``summary.json`` and the report)."""
    return {
        "paired_over": "materials scored by both methods",
        "difference": "PSNR_a - PSNR_b [dB], method_a the one of higher mean PSNR",
        "interval": f"bootstrap {int(_CONFIDENCE * 100)} % (BCa, {int(n_resamples)} resamples, "
                    "scipy.stats.bootstrap)",
        "test": "Wilcoxon signed-rank, two-sided, zero differences dropped (scipy.stats.wilcoxon)",
        "correction": "Holm, per count and scope (all pairs over all materials; best against each "
                      "other method within a category)",
        "alpha": float(alpha),
        "holds": "corrected p < alpha and the interval excludes 0",
        "min_materials": smallest_decisive_n(alpha),
        "ties_below_db": TIE_DB,
    }
