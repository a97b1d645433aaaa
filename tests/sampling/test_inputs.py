"""Counts, passes, tables and method parameters given to the sampling API: each refused with a
clear `BRDFValueError` before any work, never truncated or taken for something else."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.sampling import (
    adaptive_pattern,
    adaptive_patterns,
    get_method,
    global_pattern,
    make_parameters,
    sample_source,
    sample_table,
    uniform_pattern,
    uniform_patterns,
)


@pytest.mark.parametrize("call, message", [
    (lambda t: adaptive_pattern(t, 1438.5), "must be an integer, got 1438.5"),
    (lambda t: adaptive_pattern(t, True), "must be an integer, got True"),
    (lambda t: adaptive_pattern(t, "297"), "must be an integer, got '297'"),
    (lambda t: adaptive_pattern(t, 297, passes=-1), "passes must be an integer >= 0"),
    (lambda t: adaptive_pattern(t, 297, passes=1.5), "passes must be an integer >= 0"),
    (lambda t: adaptive_pattern(t.values, 297), "needs a BRDFTable"),
    (lambda t: adaptive_patterns(t, []), "no sample count given"),
    (lambda t: uniform_pattern(100.5), "must be an integer, got 100.5"),
    (lambda t: uniform_patterns([]), "no sample count given"),
    (lambda t: sample_table("adaptive", t, count=1438.5), "must be an integer, got 1438.5"),
    (lambda t: sample_table("adaptive", t.values, count=297), "must be a BRDFTable"),
    (lambda t: sample_source("proposed2", count=2007.5), "must be an integer, got 2007.5"),
])
def test_counts_and_passes_are_integers_never_truncated(call, message):
    """Found by the audit of 2026-12-24: 1438.5 samples gave a 1438-sample pattern, True one of 1
    (its error said 'got 1'), '297' was accepted, passes -1 and 1.5 ran, and an array for the
    table ended in AttributeError."""
    table = BRDFTable(np.full((3, 6, 48, 6, 48), 0.5))
    with pytest.raises(BRDFValueError, match=message):
        call(table)


def test_impossible_counts_are_refused_before_the_database_is_used(monkeypatch):
    """Found by the audit of 2026-12-24: ``global_pattern(db, 20)`` aligned and stacked the whole
    database (minutes on 150 materials) before Algorithm 1 said the count was below its 68;
    ``uniform_pattern(20, db)`` tuned on the database first."""
    import importlib

    # brdfval.sampling.global_pattern is also the name of the function the package exports
    global_module = importlib.import_module("brdfval.sampling.global_pattern")
    uniform_module = importlib.import_module("brdfval.sampling.uniform")

    def no_work(*args, **kwargs):
        raise AssertionError("the database was used before the count was checked")

    monkeypatch.setattr(global_module, "database_truth", no_work)
    monkeypatch.setattr(uniform_module, "tune_uniform", no_work)
    with pytest.raises(BRDFValueError, match=r"68\.\.29161 \(the 48 alignment samples and one in each other"):
        global_pattern([], 67)
    with pytest.raises(BRDFValueError, match=r"21\.\.29161 \(one matrix per subspace"):
        uniform_pattern(20, [])


@pytest.mark.parametrize("method, values, message", [
    ("adaptive", {"passes": -1}, "parameter passes: expected an integer >= 0, got -1"),
    ("adaptive", {"passes": True}, "expected an integer >= 0, got True"),
    ("slices", {"interpolation": "foo"}, "interpolation: expected one of slices, splines, got 'foo'"),
    ("slices", {"between": "lin"}, "between: expected one of log, linear"),
    ("proposed1", {"budget": "Paper"}, "budget: expected one of paper, strict"),
    ("oracle", {"budget": "x"}, "budget: expected one of paper, strict"),
    ("global", {"compress": -1.0}, "compress: expected a finite number >= 0"),
    ("global", {"compress": float("nan")}, "compress: expected a finite number >= 0"),
    ("proposed2", {"batch": 0}, "batch: expected an integer >= 1"),
    ("uniform", {"tuned": 1}, "tuned: expected True or False"),
])
def test_method_parameters_are_checked_where_they_are_made(method, values, message):
    """Found by the audit of 2026-12-24: ``sample --method slices --slices-interpolation foo`` wrote
    a pattern (the value was refused only when reconstructing, in evaluate), ``--global-compress
    -1`` ran, and from Python ``make_parameters`` took any value (passes -1, batch 0)."""
    with pytest.raises(BRDFValueError, match=message):
        make_parameters(get_method(method), values)
    assert make_parameters(get_method("oracle"), {"candidates": 3}).candidates == 3
