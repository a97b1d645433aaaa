"""The global pattern: Algorithm 1 over a database, alignment slice reserved."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.grid import reciprocal_sample_id
from brdfval.data.metrics import psnr
from brdfval.preprocessing.alignment import alignment_slice_positions
from brdfval.reconstruction import reconstruct_pattern
from brdfval.reconstruction.subspaces import sample_values
from brdfval.sampling import Algorithm1, global_pattern
from brdfval.sampling._database import database_truth


@pytest.fixture(scope="module")
def small_db(model_table):
    return [model_table(n) for n in ("m020_fabric20", "m041_fabric55", "m106_leather02")]


def test_alignment_slice_reserved_and_counted(small_db):
    p = global_pattern(small_db, 150, passes=1, align=False)
    assert p.method == "global" and p.count == 150
    slice_ids = set(reciprocal_sample_id(alignment_slice_positions()).tolist())
    assert len(slice_ids) == 48 and slice_ids <= set(p.sample_ids.tolist())
    assert p.parameters["reserved_alignment_samples"] == 48 and p.parameters["materials"] == 3


def test_database_truth_stacks_materials(small_db):
    y = database_truth(small_db)
    assert y.shape == (29161, 9)
    np.testing.assert_array_equal(y[:, 3:6], sample_values(small_db[1].values))


def test_compression_keeps_the_error_measure(small_db):
    y = database_truth(small_db)
    exact = Algorithm1(y)
    packed = Algorithm1(y, compress=1e-12)
    assert sum(sp.C for sp in packed.splines) < sum(sp.C for sp in exact.splines)
    exact.step1()
    exact.grow(80)
    for sp_exact, sp_packed in zip(exact.splines, packed.splines, strict=True):
        for node in sp_exact.nodes:
            sp_packed.add(node)
    # same samples: the same total and per-subspace errors (compression drops no energy here)
    assert packed.sse == pytest.approx(exact.sse, rel=1e-8)
    np.testing.assert_allclose(packed.subspace_psnr(), exact.subspace_psnr(), atol=1e-6)
    assert packed.lowest_psnr_subspace() == exact.lowest_psnr_subspace()


def test_global_serves_the_database_better_than_any_one_material_pattern(small_db):
    # Refined as global is by default (steps 6-7): the greedy steps 1-5 alone optimise each
    # addition, not the whole pattern, and on these three tables they come out 0.01 dB below
    # material 0's own pattern (measured), so the claim is made for the refined patterns.
    from brdfval.sampling import adaptive_pattern

    g = global_pattern(small_db, 200, passes=1, align=False, reserve_alignment=False)
    mean_g = np.mean([psnr(t, reconstruct_pattern(t, g)) for t in small_db])
    for own in small_db:
        a = adaptive_pattern(own, 200, passes=1)
        mean_a = np.mean([psnr(t, reconstruct_pattern(t, a)) for t in small_db])
        assert mean_g > mean_a, own.name


def test_rotate_pattern_and_pattern_for_query(small_db):
    from brdfval.preprocessing.alignment import estimate_shift_from_slice, slice_values
    from brdfval.sampling import alignment_sample_ids
    from brdfval.sampling.global_pattern import pattern_for_query, rotate_pattern

    g = global_pattern(small_db, 120, passes=0)
    assert g.parameters["aligned"] is True
    t = small_db[1]
    p = g.positions
    q = p.copy()
    q[:, 1], q[:, 3] = (q[:, 1] + 5) % 48, (q[:, 3] + 5) % 48
    np.testing.assert_allclose(t.rotated(5).at(q), t.at(p))
    assert set(rotate_pattern(g, 5).sample_ids.tolist()) == set(reciprocal_sample_id(q).tolist())
    query = small_db[0]
    placed = pattern_for_query(g, slice_values(query))
    assert placed.count == 120
    assert placed.parameters["rotation_steps"] == estimate_shift_from_slice(slice_values(query))
    assert set(alignment_sample_ids().tolist()) <= set(placed.sample_ids.tolist())
