"""proposed2 (Algorithm 3): switching materials, leave-one-out, the live step interface."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.database import material_names
from brdfval.data.grid import reciprocal_sample_id
from brdfval.preprocessing.alignment import alignment_slice_positions
from brdfval.sampling.measurement import StepSource, TableMeasurer, rotate_positions, run_steps
from brdfval.sampling.proposed2 import grid_positions, proposed2_steps
from brdfval.sampling.templates import TemplateLibrary

NAMES = [material_names()[i] for i in (20, 45, 62, 75, 101)]


@pytest.fixture(scope="module")
def tables(model_table):
    return [model_table(n, rotation_deg=0.0) for n in NAMES]


def test_switches_material_when_the_evidence_changes(tables):
    query = tables[2]
    lib0 = TemplateLibrary.from_tables([query], template=tables[3])
    shift = int(lib0.shifts[0])
    # decoy: equal to the query on the alignment slice and the 4x4 grids, different elsewhere
    initial = np.concatenate([alignment_slice_positions(), rotate_positions(grid_positions(), shift)])
    ids = np.unique(reciprocal_sample_id(initial))
    other = tables[0].scaled(query.values.mean() / tables[0].values.mean())
    from brdfval.reconstruction import assemble_table

    decoy_s = other.reciprocal_samples().copy()
    decoy_s[ids] = query.reciprocal_samples()[ids]
    decoy = query.replace(assemble_table(decoy_s), name="m998_decoy01")
    # the true twin: the query with 2% noise everywhere
    noise = 1 + 0.02 * np.random.default_rng(1).standard_normal(query.values.shape)
    twin = query.replace(query.values * noise, name="m997_twin01").reciprocal()
    lib = TemplateLibrary.from_tables([decoy, twin, tables[1]], template=tables[3])
    result = run_steps(proposed2_steps(lib, 330, exclude=query.name), TableMeasurer(query))
    history = result.info["history"]
    assert history[0] == "m998_decoy01"
    assert history[-1] == "m997_twin01"
    assert result.info["switches"] >= 1
    assert result.pattern.count == 330


def test_leave_one_out_and_reads(tables):
    lib = TemplateLibrary.from_tables(tables)
    query = tables[1]
    m = TableMeasurer(query)
    result = run_steps(proposed2_steps(lib, 300, exclude=query.name), m)
    assert query.name not in result.info["materials_used"]
    assert np.array_equal(m.asked_ids, result.pattern.sample_ids)
    assert m.reads == 300


def test_step_source_drives_it_sample_by_sample(tables):
    lib = TemplateLibrary.from_tables(tables)
    query = tables[4]
    offline = run_steps(proposed2_steps(lib, 290, exclude=query.name), TableMeasurer(query))
    source = StepSource(proposed2_steps(lib, 290, exclude=query.name))
    measured = None
    calls = 0
    while (pos := source.next_positions(measured)) is not None:
        measured = query.at(pos)  # what a capture run would measure
        calls += 1
    assert calls > 3  # alignment slice, grids, then one sample at a time
    assert np.array_equal(source.result.pattern.positions, offline.pattern.positions)
    assert source.next_positions(None) is None
