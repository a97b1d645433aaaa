"""Paired statistics over materials: against direct computations, and negative and positive
controls (two identical methods never differ; a real difference holds)."""

from __future__ import annotations

import csv
import itertools
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from brdfval.data.database import material_names
from brdfval.experiments.evaluate import EvaluateConfig, format_recommendations, run_evaluate
from brdfval.experiments.significance import (
    ALL,
    compare_methods,
    holm,
    mean_interval,
    paired_difference,
    recommend,
    smallest_decisive_n,
)
from brdfval.sampling import METHODS


def _rows(table: dict[str, dict[str, float]], count: int = 466, categories: dict[str, str] | None = None):
    return [{"material": m, "category": (categories or {}).get(m, "fabric"), "method": meth, "count": count,
             "psnr": v, "status": "ok"} for meth, per in table.items() for m, v in per.items()]


def test_mean_difference_and_win_rate_are_the_direct_ones():
    rng = np.random.default_rng(1)
    a, b = rng.normal(40, 4, 30), rng.normal(39, 4, 30)
    b[:3] = a[:3]  # three ties
    r = paired_difference(a, b, seed=3, n_resamples=999)
    d = a - b
    assert r["n"] == 30
    assert r["mean_difference"] == pytest.approx(d.mean(), abs=1e-12)
    assert r["win_rate"] == pytest.approx((np.sum(d > 0) + 1.5) / 30)


def test_wilcoxon_p_value_matches_the_exact_sign_flip_enumeration():
    """The exact two-sided signed-rank p-value by enumerating all 2^n sign patterns."""
    d = np.array([1.3, -0.4, 2.2, 0.9, -1.7, 3.1, 0.25, 1.05, -0.6, 2.7])
    ranks = stats.rankdata(np.abs(d))
    observed = ranks[d > 0].sum()
    signs = np.array(list(itertools.product([0, 1], repeat=d.size)))
    w = signs @ ranks
    centre = ranks.sum() / 2
    direct = np.mean(np.abs(w - centre) >= abs(observed - centre) - 1e-12)
    p = paired_difference(d, np.zeros_like(d), n_resamples=99)["p_value"]
    assert p == pytest.approx(direct, rel=1e-9)


def test_bootstrap_interval_matches_a_direct_resampling():
    rng = np.random.default_rng(5)
    x = rng.normal(1.0, 2.0, 40)
    low, high = mean_interval(x, seed=11, n_resamples=9999, method="percentile")
    means = x[np.random.default_rng(12).integers(0, x.size, (40000, x.size))].mean(axis=1)
    d_low, d_high = np.percentile(means, [2.5, 97.5])
    se = x.std(ddof=1) / np.sqrt(x.size)
    assert abs(low - d_low) < 0.06 * se and abs(high - d_high) < 0.06 * se
    # BCa (the default) is near the normal-theory interval for normal data (a little narrower:
    # the bootstrap knows no t quantile)
    b_low, b_high = mean_interval(x, seed=11)
    t_low, t_high = stats.t.interval(0.95, x.size - 1, loc=x.mean(), scale=se)
    assert abs(b_low - t_low) < 0.25 * se and abs(b_high - t_high) < 0.25 * se
    assert mean_interval(np.full(7, 2.5)) == (2.5, 2.5)


def test_holm_matches_its_definition():
    p = np.array([0.01, 0.04, 0.03, 0.005, 0.2, np.nan])
    adj = holm(p)
    order = [3, 0, 2, 1, 4]  # ascending
    running, expected = 0.0, {}
    for i, k in enumerate(order):
        running = max(running, min(1.0, (5 - i) * p[k]))
        expected[k] = running
    np.testing.assert_allclose([adj[k] for k in range(5)], [expected[k] for k in range(5)])
    assert np.isnan(adj[5])


def test_negative_control_identical_methods_never_differ():
    rng = np.random.default_rng(2)
    psnr = rng.normal(40, 6, 25)
    table = {"a": dict(zip(map(str, range(25)), psnr, strict=True)),
             "b": dict(zip(map(str, range(25)), psnr + 1e-12, strict=True))}
    (c,) = compare_methods(_rows(table), ["a", "b"], [466])
    assert not c.holds and c.p_value == 1.0 and c.win_rate == 0.5
    assert c.mean_difference == 0.0 and c.ci_low == c.ci_high == 0.0


def test_negative_control_exchangeable_methods_keep_the_family_wise_error():
    """Seven methods with the same distribution on every material: the corrected family of 21
    comparisons rejects anything in at most about alpha of the runs."""
    rng = np.random.default_rng(7)
    false_families = 0
    runs = 60
    for _ in range(runs):
        base = rng.normal(40, 6, 20)
        table = {f"m{k}": {str(i): v for i, v in enumerate(base + rng.normal(0, 1.5, 20))} for k in range(7)}
        comps = compare_methods(_rows(table), list(table), [466], n_resamples=199)
        false_families += any(c.holds for c in comps)
    assert false_families <= 0.05 * runs + 2 * np.sqrt(0.05 * 0.95 * runs)


def test_positive_control_a_real_difference_holds():
    rng = np.random.default_rng(3)
    base = rng.normal(40, 6, 20)
    table = {"good": {str(i): v + 1.0 + rng.normal(0, 0.3) for i, v in enumerate(base)},
             "plain": {str(i): v for i, v in enumerate(base)}}
    (c,) = compare_methods(_rows(table), ["plain", "good"], [466])
    assert c.method_a == "good" and c.holds and c.ci_low > 0.5 and c.win_rate > 0.9


def test_recommendations_per_category_name_the_tied_methods():
    rng = np.random.default_rng(4)
    mats = [str(i) for i in range(24)]
    cats = {m: ("wood" if int(m) < 12 else "fabric") for m in mats}
    base = rng.normal(40, 5, 24)
    a = base + np.where(np.arange(24) < 12, 3.0, 0.0) + rng.normal(0, 0.2, 24)  # better on wood only
    b = base + rng.normal(0, 0.2, 24)
    table = {"a": dict(zip(mats, a, strict=True)), "b": dict(zip(mats, b, strict=True))}
    recs, comps = recommend(_rows(table, categories=cats), ["a", "b"], [466])
    by_scope = {r.scope: r for r in recs}
    assert set(by_scope) == {ALL, "fabric", "wood"}
    assert by_scope["wood"].method == "a" and by_scope["wood"].tied == ()
    assert by_scope["wood"].margin == pytest.approx(np.mean(a[:12] - b[:12]))
    assert by_scope["fabric"].tied in ((), ("a",), ("b",))
    assert len(by_scope["fabric"].tied) == 1  # no real difference on fabric
    lo, hi = by_scope["wood"].ci_low, by_scope["wood"].ci_high
    assert lo < np.mean(a[:12]) < hi
    assert all(c.scope in by_scope for c in comps)


@pytest.fixture
def twin_method(monkeypatch):
    """A registered copy of slices under another name: the same method twice."""
    monkeypatch.setitem(METHODS, "slices_twin", replace(METHODS["slices"], name="slices_twin"))


def test_negative_control_through_evaluate(tmp_path, twin_method, built_db):
    names = [material_names()[i] for i in (2, 20, 45, 62, 101, 130)]
    db = built_db(tmp_path / "db", names)
    out = tmp_path / "run"
    run_evaluate(EvaluateConfig(db=str(db), out=str(out), methods=["uniform", "slices", "slices_twin"],
                                counts=[297], workers=1), progress=False)
    summary = json.loads((out / "summary.json").read_text())
    stats_ = summary["statistics"]
    assert stats_["methods"] == ["uniform", "slices", "slices_twin"]
    twins = [c for c in stats_["comparisons"] if {c["method_a"], c["method_b"]} == {"slices", "slices_twin"}]
    assert len(twins) == 1 and not twins[0]["holds"] and twins[0]["p_value"] == 1.0
    with (out / "comparisons.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {r["family"] for r in rows} == {"pairs", "best"}
    assert sum(r["family"] == "pairs" for r in rows) == 3
    assert any(r["scope"] == ALL for r in stats_["recommendations"])
    text = format_recommendations(summary)
    assert f"{ALL}" in text and " 297: " in text
    # six materials over several categories: every category has fewer than six
    lines = text.splitlines()[1:]
    assert len(lines) == len(stats_["recommendations"]) > 1
    assert all(("too few materials" in line) != line.strip().startswith(ALL) for line in lines)


def test_smallest_decisive_n_is_where_the_exact_test_can_reach_alpha():
    """Every difference of one sign is the most extreme outcome: ``p = 2 / 2^n`` exactly."""
    assert smallest_decisive_n(0.05) == 6 and smallest_decisive_n(0.01) == 8
    for n in (5, 6):
        p = stats.wilcoxon(np.arange(1.0, n + 1), method="exact").pvalue
        assert p == pytest.approx(2.0 ** (1 - n))
        assert (p < 0.05) == (n >= smallest_decisive_n(0.05))


@pytest.mark.parametrize("n", [2, 3, 5])
def test_too_few_materials_give_no_interval_and_no_holding_difference(n):
    """Two to five materials (the built-in database's paper, wallpaper, plaster and others): a
    method better on every one of them by 3 dB is reported without an interval (a bootstrap of
    2 values gave [min, max] as a "95 % interval") and does not hold; from 6 on it does."""
    mats = [str(i) for i in range(n)]
    base = np.linspace(30.0, 40.0, n)
    table = {"a": dict(zip(mats, base + 3.0 + 0.1 * np.arange(n), strict=True)),
             "b": dict(zip(mats, base, strict=True))}
    cats = dict.fromkeys(mats, "paper")
    recs, comps = recommend(_rows(table, categories=cats), ["a", "b"], [466])
    assert all(math.isnan(c.ci_low) and math.isnan(c.ci_high) and not c.holds for c in comps)
    assert all(math.isnan(r.ci_low) and r.tied == ("b",) for r in recs)
    more = [str(i) for i in range(6)]
    table6 = {"a": {m: 33.0 + int(m) + 0.1 * int(m) for m in more}, "b": {m: 30.0 + int(m) for m in more}}
    (c,) = compare_methods(_rows(table6), ["a", "b"], [466])
    assert c.holds and c.ci_low > 0
