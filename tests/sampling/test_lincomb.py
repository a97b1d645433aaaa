"""lin.comb.: exact for database members and their combinations, leave-one-out, conditioning."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.database import material_names, synthesize_material
from brdfval.data.grid import N_RECIPROCAL_SAMPLES
from brdfval.data.metrics import psnr
from brdfval.sampling.lincomb import lincomb_reconstruct, lincomb_sample_ids, lincomb_steps, ridge_gcv
from brdfval.sampling.measurement import TableMeasurer, run_steps
from brdfval.sampling.templates import TemplateLibrary

NAMES = [material_names()[i] for i in (2, 20, 45, 62, 75, 101, 130, 140)]


@pytest.fixture(scope="module")
def lib(model_table):
    return TemplateLibrary.from_tables([model_table(n) for n in NAMES])


def _run(lib, query, count, exclude):
    m = TableMeasurer(query)
    r = run_steps(lincomb_steps(lib, count, exclude), m)
    assert np.array_equal(m.asked_ids, r.pattern.sample_ids)
    rec = lincomb_reconstruct(lib, r.pattern.positions, r.values, r.pattern.parameters["alignment_shift"],
                              exclude=r.pattern.parameters["excluded"] or None)
    return r, rec


def test_reconstructs_a_database_member_exactly(lib):
    query = synthesize_material(NAMES[3])
    r, rec = _run(lib, query, 297, exclude=None)
    assert r.pattern.count == 297
    assert psnr(query, rec) > 60.0


def test_reconstructs_a_combination_of_members(lib):
    a, b = synthesize_material(NAMES[1]), synthesize_material(NAMES[5])
    # in the aligned frame: the combination of two aligned members, rotated like a
    ia, ib = lib.index(a.name), lib.index(b.name)
    from brdfval.reconstruction import assemble_table

    mix = 0.3 * lib.samples[ia] + 0.8 * lib.samples[ib]
    query = a.replace(assemble_table(mix), name="m996_mix01").rotated(int(lib.shifts[ia]))
    _, rec = _run(lib, query, 297, exclude=None)
    assert psnr(query, rec) > 50.0


def test_leave_one_out_excludes_the_query(lib):
    query = synthesize_material(NAMES[3])
    r, rec = _run(lib, query, 297, exclude=query.name)
    assert r.pattern.parameters["basis"] == len(NAMES) - 1
    assert rec.metadata["basis"] == len(NAMES) - 1
    _, exact = _run(lib, query, 297, exclude=None)
    assert psnr(query, rec) < psnr(query, exact) - 5


def test_sample_set_is_better_conditioned_than_random():
    rng = np.random.default_rng(3)
    n = N_RECIPROCAL_SAMPLES
    X = rng.random((12, 4)) @ rng.random((4, n)) + 0.01 * rng.random((12, n))
    ids = lincomb_sample_ids(X, 40, initial=[5, 7])
    assert list(ids[:2]) == [5, 7] and len(set(ids.tolist())) == 40
    def smallest_sv(cols):
        return np.linalg.svd(X[:, cols], compute_uv=False)[-1]
    random_svs = [smallest_sv(rng.choice(N_RECIPROCAL_SAMPLES, 40, replace=False)) for _ in range(20)]
    assert smallest_sv(ids) > np.max(random_svs)


def test_ridge_gcv_recovers_noise_free_solution():
    rng = np.random.default_rng(0)
    A = rng.random((60, 8))
    w = rng.random((8, 2))
    got, lam = ridge_gcv(A, A @ w)
    np.testing.assert_allclose(got, w, rtol=1e-4, atol=1e-6)
    assert lam.shape == (2,)
