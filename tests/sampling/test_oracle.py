"""The oracle bound: every candidate scored as proposed1 would measure it, and the best one kept."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.database import material_names
from brdfval.data.grid import reciprocal_positions
from brdfval.data.metrics import psnr
from brdfval.reconstruction import reconstruct
from brdfval.sampling.adaptive import adaptive_pattern
from brdfval.sampling.measurement import TableMeasurer, rotate_positions, run_steps
from brdfval.sampling.oracle import oracle_pattern
from brdfval.sampling.proposed1 import proposed1_steps
from brdfval.sampling.templates import TemplateLibrary

COUNT = 400


@pytest.fixture(scope="module")
def library_and_query(model_table):
    """Four materials; the templates are random patterns but one material's, which is the query's
    own adaptive pattern: a candidate that is far better than the others, yet not the nearest
    (the first material other than the one proposed1's matching picks)."""
    tables = [model_table(material_names()[i]) for i in (20, 45, 62, 101)]
    query = tables[2]
    rng = np.random.default_rng(5)
    random = {t.name: reciprocal_positions()[rng.choice(29161, COUNT, replace=False)] for t in tables}
    probe = TemplateLibrary.from_tables(tables, pattern_source=lambda name, count: random[name][:count])
    nearest = run_steps(proposed1_steps(probe, COUNT, exclude=[query.name]), TableMeasurer(query))
    good = next(t.name for t in tables if t.name not in (query.name, nearest.pattern.source_material))
    own = adaptive_pattern(query, COUNT, passes=0).positions
    # the query's pattern expressed in ``good``'s own frame, so that in the aligned frame it is the
    # query's (frames: brdfval.sampling.templates)
    shift = int(probe.shifts[probe.index(good)]) - int(probe.shifts[probe.index(query.name)])
    random[good] = rotate_positions(own, shift)
    library = TemplateLibrary.from_tables(tables, pattern_source=lambda name, count: random[name][:count])
    return library, query, good


def _proposed1_with(library, query, template):
    """proposed1 made to choose ``template``: every other material left out."""
    others = [n for n in library.names if n != template]
    result = run_steps(proposed1_steps(library, COUNT, exclude=others), TableMeasurer(query))
    assert result.pattern.source_material == template
    return result


def test_oracle_scores_every_candidate_as_proposed1_measures_it_and_keeps_the_best(library_and_query):
    library, query, good = library_and_query
    oracle = oracle_pattern(query, library, COUNT, exclude=query.name)
    scores = oracle.info["psnr"]
    assert set(scores) == set(library.names) - {query.name}
    for name, score in scores.items():
        p1 = _proposed1_with(library, query, name)
        assert psnr(query, reconstruct(p1.pattern.positions, p1.values)) == pytest.approx(score, abs=1e-3)
    best = max(scores, key=scores.get)
    assert best == good and oracle.pattern.source_material == good
    assert max(scores.values()) > sorted(scores.values())[-2] + 1.0  # the choice matters here
    assert oracle.info["proposed1_choice"] != good  # proposed1's matching picks another material
    chosen = _proposed1_with(library, query, good).pattern
    np.testing.assert_array_equal(oracle.pattern.positions, chosen.positions)
    # the paper's budget: the 42 matching samples on top of the count
    assert oracle.pattern.count == COUNT + oracle.pattern.parameters["uncounted"] == COUNT + 42


def test_candidates_limits_the_search_to_the_nearest(library_and_query):
    library, query, _ = library_and_query
    one = oracle_pattern(query, library, COUNT, exclude=query.name, candidates=1)
    assert list(one.info["psnr"]) == [one.info["proposed1_choice"]] == [one.pattern.source_material]
    p1 = run_steps(proposed1_steps(library, COUNT, exclude=query.name), TableMeasurer(query))
    np.testing.assert_array_equal(one.pattern.positions, p1.pattern.positions)
