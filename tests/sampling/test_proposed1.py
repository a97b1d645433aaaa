"""proposed1 (Algorithm 2): twin choice, leave-one-out, adaptive matching samples on four swept
slices, reads only its pattern and sweeps, both budget conventions."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.database import material_names
from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions, reciprocal_sample_id
from brdfval.errors import BRDFValueError
from brdfval.sampling.measurement import TableMeasurer, run_steps
from brdfval.sampling.proposed1 import (
    N_MATCHING,
    initial_positions,
    matching_slices,
    measured_count,
    proposed1_steps,
)
from brdfval.sampling.slices import SliceSpec, represent_slices
from brdfval.sampling.templates import TemplateLibrary, compose_budget

NAMES = [material_names()[i] for i in (2, 20, 45, 62, 75, 101, 130)]


def _stub_patterns(name: str, count: int) -> np.ndarray:
    rng = np.random.default_rng(abs(hash(name)) % 2**32 + count)
    return reciprocal_positions()[rng.choice(N_RECIPROCAL_SAMPLES, count, replace=False)]


@pytest.fixture(scope="module")
def tables(model_table):
    return [model_table(n) for n in NAMES]


def test_picks_near_copy_of_query(tables):
    query = tables[3]
    twin = query.scaled(1.7).replace(name="m999_twin01")  # a brighter near-copy, rotated
    noise = 1 + 0.01 * np.random.default_rng(0).standard_normal(twin.values.shape)
    twin = twin.replace(twin.values * noise)
    twin = twin.rotated(5).reciprocal()
    lib = TemplateLibrary.from_tables(tables + [twin], pattern_source=_stub_patterns)
    measurer = TableMeasurer(query)
    result = run_steps(proposed1_steps(lib, 466, exclude=query.name), measurer)
    assert result.pattern.source_material == "m999_twin01"
    # the paper's budget: the 42 matching samples on top of the 466
    assert result.pattern.count == 466 + N_MATCHING and result.pattern.parameters["uncounted"] == N_MATCHING
    # the query was read at the pattern and the four sweeps, nowhere else
    expected = np.union1d(result.pattern.sample_ids, result.info["swept_ids"])
    assert np.array_equal(measurer.asked_ids, expected)
    np.testing.assert_array_equal(result.values, query.at(result.pattern.positions))


def test_leave_one_out_never_uses_query(tables):
    lib = TemplateLibrary.from_tables(tables, pattern_source=_stub_patterns)
    for query in tables[:4]:
        result = run_steps(proposed1_steps(lib, 297, exclude=query.name), TableMeasurer(query))
        assert result.pattern.source_material != query.name
        assert query.name not in result.info["ranking"]
        # without the exclusion the query's own copy is the nearest
        own = run_steps(proposed1_steps(lib, 297), TableMeasurer(query))
        assert own.pattern.source_material == query.name


def test_matching_samples_are_placed_adaptively_on_four_swept_slices(tables):
    """42 knots of the four slices' adaptive representation, crossing the specular line of the
    60/60 subspace perpendicularly; where the slices change, the knots are dense."""
    lib = TemplateLibrary.from_tables(tables, pattern_source=_stub_patterns)
    query = tables[4].rotated(3)
    init = initial_positions(query, lib.template_slice)
    align, match = init["positions"][:48], init["positions"][48:]
    assert len(match) == N_MATCHING and np.all(match[:, [0, 2]] == 4)  # the 60/60 subspace
    # on the four slices, in the query's frame (the aligned slices turned by the estimated shift)
    alignment, *sweeps = [SliceSpec(*s) for s in init["sweeps"]]
    np.testing.assert_array_equal(alignment.positions(), align)  # the alignment slice is swept too
    assert [s.kind for s in sweeps] == ["diagonal"] * 4
    assert [(s.offset - 2 * init["shift"]) % 48 for s in sweeps] == [m.offset for m in matching_slices()]
    on = np.unique(np.concatenate([reciprocal_sample_id(s.positions()) for s in sweeps]))
    assert np.isin(reciprocal_sample_id(match), on).all()
    assert not np.isin(reciprocal_sample_id(match), reciprocal_sample_id(align)).any()
    # adaptive: the knots are the four sweeps' adaptive representation (slices' criterion), the
    # alignment samples on them known already
    ids = np.stack([reciprocal_sample_id(s.positions()) for s in sweeps])
    knots = represent_slices(ids, query.reciprocal_samples(), N_MATCHING, known=reciprocal_sample_id(align))
    np.testing.assert_array_equal(reciprocal_sample_id(match), knots)
    np.testing.assert_array_equal(init["values"], query.at(init["positions"]))


def test_both_budget_conventions(tables):
    lib = TemplateLibrary.from_tables(tables, pattern_source=_stub_patterns)
    query = tables[2]
    paper = run_steps(proposed1_steps(lib, 466, exclude=query.name), TableMeasurer(query))
    strict = run_steps(proposed1_steps(lib, 466, exclude=query.name, budget="strict"), TableMeasurer(query))
    assert measured_count(466, "paper") == paper.pattern.count == 466 + 42
    assert measured_count(466, "strict") == strict.pattern.count == 466
    assert paper.pattern.parameters["budget"] == "paper" and strict.pattern.parameters["uncounted"] == 0
    # the same 90 initial samples and template; the strict pattern is the paper's minus 42 samples
    assert paper.pattern.source_material == strict.pattern.source_material
    assert np.isin(strict.pattern.sample_ids, paper.pattern.sample_ids).all()
    with pytest.raises(BRDFValueError, match="budget"):
        run_steps(proposed1_steps(lib, 466, budget="loose"), TableMeasurer(query))


def test_compose_budget_is_exact():
    align = reciprocal_positions()[np.arange(48) * 11]
    match = reciprocal_positions()[np.arange(42) * 13 + 5000]
    pattern = reciprocal_positions()[np.arange(0, 29161, 29)][:500]
    full = compose_budget(np.concatenate([align, match]), pattern, 466)
    assert len(full) == 466
    assert len(np.unique([tuple(p) for p in full], axis=0)) == 466


def test_measures_the_templates_pattern_on_the_querys_axis(tables):
    """The pattern is the chosen template's pattern rotated by the query's estimated shift."""
    from brdfval.sampling.measurement import rotate_positions

    query = tables[1].rotated(7)
    lib = TemplateLibrary.from_tables(tables, pattern_source=_stub_patterns)
    result = run_steps(proposed1_steps(lib, 911, exclude=query.name), TableMeasurer(query))
    i = lib.index(result.pattern.source_material)
    shift = result.pattern.parameters["alignment_shift"]
    template_q = rotate_positions(lib.template_positions(i, 911), shift)
    shared = np.intersect1d(reciprocal_sample_id(template_q), result.pattern.sample_ids)
    assert len(shared) >= 911 - 48  # paper budget: only the 48 alignment samples displace template samples
