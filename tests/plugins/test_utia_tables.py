"""The ``utia`` BSDF's device tables: the per-node alias tables of the sampling density."""

from __future__ import annotations

import types

import numpy as np
import pytest

from brdfval.data.grid import N_PHI, N_THETA

N_CELLS = N_THETA * N_PHI  # view cells per incident node
N_NODES = (N_THETA + 1) * N_PHI  # incident nodes of the continued grid (rows 0..90 degrees)


def _implied(pairs: np.ndarray) -> np.ndarray:
    """Per block, the probability of every cell that drawing from the alias table ``(q, a)`` gives."""
    pairs = np.asarray(pairs, dtype=np.float64).reshape(-1, N_CELLS, 2)
    q, alias = pairs[..., 0], pairs[..., 1]
    assert np.all((q >= 0) & (q <= 1)), "an alias probability outside [0, 1]"
    assert np.array_equal(alias, np.round(alias)) and alias.min() >= 0 and alias.max() < N_CELLS
    implied = q / N_CELLS
    for block in range(len(pairs)):
        np.add.at(implied[block], alias[block].astype(np.int64), (1.0 - q[block]) / N_CELLS)
    return implied


def _weights(rng: np.random.Generator) -> np.ndarray:
    """Blocks that stress the sweep: uniform, one spike over a floor, a few heavy cells, ramps,
    a lognormal spread over eight decades, and exact ties at the mean."""
    blocks = [np.ones(N_CELLS)]
    spike = np.full(N_CELLS, 1e-4)
    spike[137] = 1.0
    blocks.append(spike)
    few = np.full(N_CELLS, 1e-3)
    few[[0, 5, 287]] = [3.0, 1.0, 7.0]
    blocks.append(few)
    blocks.append(np.arange(1, N_CELLS + 1, dtype=np.float64))
    blocks.append(np.arange(N_CELLS, 0, -1, dtype=np.float64))
    blocks.append(np.exp(rng.normal(0.0, 4.0, N_CELLS)))
    ties = np.ones(N_CELLS)
    ties[::2] = 0.5
    ties[1::2] = 1.5
    blocks.append(ties)
    blocks += [rng.random(N_CELLS) for _ in range(5)]
    return np.stack(blocks).astype(np.float32)


def _scalar_backend():
    import drjit as dr
    from brdfval_mitsuba.utia_tables import backend

    return backend(types.SimpleNamespace(Float=dr.scalar.ArrayXf), dr)


def test_alias_table_draws_every_cell_with_its_weight(mi):
    """Uniform slot + keep-or-alias reproduces ``w / sum(w)`` per block to float32 precision, in the
    JIT backend and in the scalar one (the same construction on host arrays), identically."""
    import drjit as dr
    from brdfval_mitsuba.utia_tables import alias_table, backend

    weights = _weights(np.random.default_rng(4))
    target = weights.astype(np.float64) / weights.astype(np.float64).sum(1, keepdims=True)
    results = {}
    for name, arrays in (("jit", backend(mi, dr)), ("scalar", _scalar_backend())):
        pairs = alias_table(dr, arrays, arrays.Float(weights.ravel()))
        results[name] = np.asarray(pairs, dtype=np.float32)
        implied = _implied(results[name])
        np.testing.assert_allclose(implied, target, rtol=2e-6, atol=1e-12, err_msg=name)
    np.testing.assert_array_equal(results["jit"], results["scalar"])


def test_implied_distribution_detects_a_wrong_table(mi):
    """Negative control: one wrong alias or probability moves the implied distribution."""
    import drjit as dr
    from brdfval_mitsuba.utia_tables import alias_table, backend

    arrays = backend(mi, dr)
    weights = _weights(np.random.default_rng(5))[5]
    target = weights / weights.astype(np.float64).sum()
    pairs = np.asarray(alias_table(dr, arrays, arrays.Float(weights)), dtype=np.float64).reshape(N_CELLS, 2)
    light = int(np.argmin(pairs[:, 0]))
    wrong_alias, wrong_q = pairs.copy(), pairs.copy()
    wrong_alias[light, 1] = (wrong_alias[light, 1] + 1) % N_CELLS
    wrong_q[light, 0] = min(1.0, wrong_q[light, 0] + 0.05)
    for wrong in (wrong_alias, wrong_q):
        with pytest.raises(AssertionError):
            np.testing.assert_allclose(_implied(wrong)[0], target, rtol=2e-6, atol=1e-12)


def test_plugin_tables_sample_cells_by_the_pdf_weights(mi, aniso_table):
    """The loaded BSDF's alias tables give each view cell of each incident node the probability
    that the pdf assigns it (the cell's mean corner density times its area, normalised)."""
    import brdfval_mitsuba as bm
    from brdfval_mitsuba.utia_tables import PHI_STEP, U_EDGES

    tables = mi.load_dict(bm.utia_dict(aniso_table)).m_tables
    density = np.asarray(tables.density, dtype=np.float64).reshape(N_NODES, N_CELLS, 4)
    half_area = np.repeat(0.5 * PHI_STEP * np.diff(U_EDGES), N_PHI)  # dphi du / 2 of each view cell
    weight = density.mean(-1) * half_area
    np.testing.assert_allclose(_implied(tables.alias), weight / weight.sum(1, keepdims=True), rtol=1e-5)
    totals = np.asarray(tables.totals).reshape(N_CELLS, 4)
    np.testing.assert_allclose(totals[:, 0], weight.sum(1)[:N_CELLS], rtol=1e-5)
