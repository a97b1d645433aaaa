"""L1 matching after the least-squares fit L_U ~ a + k L_D (Section 7)."""

from __future__ import annotations

import numpy as np

from brdfval.sampling.matching import match_distances, nearest_material


def test_gain_and_offset_do_not_matter():
    rng = np.random.default_rng(0)
    D = rng.random((6, 90))
    u = 3.0 * D[4] + 0.2
    res = match_distances(u, D)
    assert res.best == 4
    assert res.distances[4] < 1e-10
    np.testing.assert_allclose([res.gains[4], res.offsets[4]], [3.0, 0.2])


def test_excluded_material_is_never_chosen():
    rng = np.random.default_rng(1)
    D = rng.random((5, 40))
    assert nearest_material(D[2], D) == 2
    mask = np.zeros(5, dtype=bool)
    mask[2] = True
    assert nearest_material(D[2], D, mask) != 2
    assert np.isinf(match_distances(D[2], D, mask).distances[2])


def test_constant_candidate_fits_offset_only():
    D = np.vstack([np.full(10, 2.0), np.arange(10.0)])
    res = match_distances(np.arange(10.0) * 0.5, D)
    assert res.gains[0] == 0.0 and res.best == 1
