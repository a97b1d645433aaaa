"""proposed1 (Algorithm 2): twin choice, leave-one-out, reads only its pattern, exact budget."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.database import material_names, synthesize_material
from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions, reciprocal_sample_id
from brdfval.sampling.measurement import TableMeasurer, run_steps
from brdfval.sampling.proposed1 import N_MATCHING, initial_positions, proposed1_steps
from brdfval.sampling.templates import TemplateLibrary, compose_budget

NAMES = [material_names()[i] for i in (2, 20, 45, 62, 75, 101, 130)]


def _stub_patterns(name: str, count: int) -> np.ndarray:
    rng = np.random.default_rng(abs(hash(name)) % 2**32 + count)
    return reciprocal_positions()[rng.choice(N_RECIPROCAL_SAMPLES, count, replace=False)]


@pytest.fixture(scope="module")
def tables():
    return [synthesize_material(n) for n in NAMES]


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
    assert result.pattern.count == 466
    # the query was read exactly at the pattern, nowhere else, each sample once
    assert np.array_equal(measurer.asked_ids, result.pattern.sample_ids)
    assert measurer.reads == 466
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


def test_initial_samples_and_budget():
    align, match = initial_positions()
    assert len(align) == 48 and len(match) == N_MATCHING
    assert np.all(match[:, [0, 2]] == 4)  # the 60/60 subspace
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
    assert len(shared) >= 911 - 90  # only the 90 initial samples displace template samples
