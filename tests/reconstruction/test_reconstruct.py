"""Whole-table reconstruction: exactness, smooth functions, periodic wrap, reciprocity, theta = 0."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.grid import reciprocal_positions
from brdfval.data.metrics import psnr
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.reconstruction import reconstruct, subspace_index, subspaces
from brdfval.reconstruction.subspaces import assemble_table, locate, sample_values, table_sample_ids
from brdfval.sampling.uniform import uniform_pattern


def _smooth_table() -> BRDFTable:
    def f(ti, pi, tv, pv):
        s = np.sin(ti) * np.sin(tv)
        v = (1.0 + 0.5 * s * np.cos(pi - pv) + 0.2 * np.sin(ti) ** 2 * np.cos(2 * pi)
             + 0.2 * np.sin(tv) ** 2 * np.cos(2 * pv) + 0.3 * np.cos(ti) * np.cos(tv))
        return np.stack([v, 0.7 * v, 0.4 * v + 0.1], axis=-1)

    return BRDFTable.from_function(f, name="smooth").reciprocal()


def test_subspaces_partition_the_reciprocal_samples():
    ids = np.concatenate([s.sample_ids for s in subspaces()])
    assert len(subspaces()) == 21 and np.array_equal(np.sort(ids), np.arange(29161))
    kinds = [s.kind for s in subspaces()]
    assert kinds.count("point") == 1 and kinds.count("line") == 5
    assert kinds.count("diagonal") == 5 and kinds.count("full") == 10
    assert subspace_index(3, 1) == subspace_index(1, 3)
    sub, node = locate([[2, 5, 1, 7]])  # reciprocal order: in subspace (1, 2)
    assert subspaces()[sub[0]].ti == 1 and subspaces()[sub[0]].tv == 2
    t = _smooth_table()
    np.testing.assert_allclose(assemble_table(sample_values(t.values)), t.values)
    assert table_sample_ids().shape == (6, 48, 6, 48)


def test_exact_at_samples_and_structurally_consistent(random_table):
    rng = np.random.default_rng(0)
    pos = reciprocal_positions()[rng.choice(29161, 700, replace=False)]
    # give half of them in the other reciprocal order
    pos[::2] = pos[::2][:, [2, 3, 0, 1]]
    out = reconstruct(pos, random_table.at(pos))
    np.testing.assert_allclose(out.at(pos), random_table.at(pos), atol=1e-9)
    np.testing.assert_allclose(out.at(pos[:, [2, 3, 0, 1]]), random_table.at(pos), atol=1e-9)
    assert out.reciprocity_error == 0.0 and out.theta0_error == 0.0


def test_reproduces_smooth_function_between_samples():
    t = _smooth_table()
    pattern = uniform_pattern(911)
    out = reconstruct(pattern.positions, t.at(pattern.positions))
    assert psnr(t, out) > 38.0


def test_periodic_wrap_helps():
    """Samples near phi = 352.5 inform phi = 0: a wrapped spline beats the planar one."""
    t = _smooth_table()
    pattern = uniform_pattern(466)
    y = t.at(pattern.positions)
    wrapped = psnr(t, reconstruct(pattern.positions, y))
    planar = psnr(t, reconstruct(pattern.positions, y, _periodic=False))
    assert wrapped > planar + 3.0


def test_reciprocity_mirroring_helps_diagonal_subspaces():
    t = _smooth_table()
    rng = np.random.default_rng(5)
    pos = np.concatenate([s.positions[rng.choice(s.size, 40, replace=False)]
                          for s in subspaces() if s.kind == "diagonal"]
                         + [s.positions[:1] for s in subspaces() if s.kind != "diagonal"])
    y = t.at(pos)
    diag = np.concatenate([s.sample_ids for s in subspaces() if s.kind == "diagonal"])

    def diag_error(out):
        return float(np.mean((sample_values(out.values)[diag] - sample_values(t.values)[diag]) ** 2))

    mirrored = diag_error(reconstruct(pos, y))
    plain = diag_error(reconstruct(pos, y, _mirror=False))
    assert mirrored < 0.8 * plain


def test_theta0_direction_is_one_value():
    t = _smooth_table()
    # a sample given at azimuth 17 of the normal is the sample at azimuth 0 and at every copy
    out = reconstruct([[0, 17, 3, 5], [3, 9, 0, 30]], [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    assert np.allclose(out.values[:, 0, :, 3, 5].T, [1.0, 2.0, 3.0])
    assert np.allclose(out.values[:, 3, 9, 0, :].T, [4.0, 5.0, 6.0])
    one = reconstruct([[0, 0, 0, 0]], t.at([[0, 0, 0, 0]]))
    assert np.allclose(one.values[:, 0, :, 0, :], t.values[:, 0, 0, 0, 0][:, None, None])


def test_empty_subspaces_filled_from_nearest_elevations():
    s12 = subspaces()[subspace_index(1, 2)]
    s23 = subspaces()[subspace_index(2, 3)]
    pos = np.concatenate([s12.positions[:10], s23.positions[:10]])
    vals = np.concatenate([np.full((10, 3), 1.0), np.full((10, 3), 3.0)])
    out = reconstruct(pos, vals)
    # distance |ti - ti'| + |tv - tv'|: (1, 1) is nearest (1, 2); (3, 3) nearest (2, 3);
    # (1, 3) is equidistant (1 and 1): the mean of both
    assert np.allclose(out.values[:, 1, :, 1, :], 1.0)
    assert np.allclose(out.values[:, 3, :, 3, :], 3.0)
    assert np.allclose(out.values[:, 1, :, 3, :], 2.0)
    assert np.allclose(out.values[:, 3, :, 1, :], 2.0)


def test_duplicates_averaged_and_bad_input_refused():
    out = reconstruct([[1, 2, 3, 4], [3, 4, 1, 2]], [[1.0, 1.0, 1.0], [3.0, 3.0, 3.0]])
    assert out.values[0, 1, 2, 3, 4] == pytest.approx(2.0)
    with pytest.raises(BRDFValueError, match="zero samples"):
        reconstruct(np.zeros((0, 4)), np.zeros((0, 3)))
    with pytest.raises(BRDFValueError, match="2 sample positions but 1"):
        reconstruct([[1, 2, 3, 4], [1, 3, 3, 4]], [[1.0, 1.0, 1.0]])
    with pytest.raises(BRDFValueError, match="outside"):
        reconstruct([[6, 0, 0, 0]], [[1.0, 1.0, 1.0]])
    with pytest.raises(BRDFValueError, match="non-finite"):
        reconstruct([[1, 0, 1, 0]], [[np.nan, 1.0, 1.0]])


@pytest.mark.parametrize("positions, values, message", [
    ([[1, 2.7, 3, 4]], [[1.0, 1.0, 1.0]], "must be integers, got 1 non-integral value"),
    ([[1, 2, 3, np.nan]], [[1.0, 1.0, 1.0]], "non-integral"),
    ([[True, False, True, False]], [[1.0, 1.0, 1.0]], "integers, got an array of bool"),
    ([["1", "2", "3", "4"]], [[1.0, 1.0, 1.0]], "integers, got an array of <U1"),
    (np.arange(24).reshape(8, 3) % 5, np.ones((6, 3)), r"an \(n, 4\) array .* got shape \(8, 3\)"),
    (np.ones((1, 2, 4), dtype=int), np.ones((2, 3)), r"got shape \(1, 2, 4\)"),
    ([[1, 2, 3, 4]], np.ones((1, 3, 1)), r"an \(n, C\) array .* got shape \(1, 3, 1\)"),
    ([[1, 2, 3, 4]], [["a", "b", "c"]], "sample values must be numbers"),
])
def test_positions_and_values_are_never_reshaped_or_truncated(positions, values, message):
    """Found by the audit of 2026-12-24: positions 2.7 were truncated to 2 (the value of another
    sample reconstructed there), an (8, 3) array was read as (6, 4) positions, bools and strings
    passed as positions, and (n, 3, 1) values ended in numpy's broadcasting error."""
    with pytest.raises(BRDFValueError, match=message):
        reconstruct(positions, values)


@pytest.mark.parametrize("smoothing", [-1.0, float("nan"), float("inf")])
def test_smoothing_must_be_finite_and_not_negative(smoothing):
    """Found by the audit of 2026-12-24: NaN and inf ended in LAPACK's 'illegal value' noise and a
    LinAlgError, or ran for minutes; -1 returned a table (the CLI refused all three, the Python API
    none)."""
    with pytest.raises(BRDFValueError, match="smoothing must be a finite number >= 0"):
        reconstruct([[1, 2, 3, 4], [1, 3, 3, 4]], np.ones((2, 3)), smoothing=smoothing)


def test_reconstruct_samples_refuses_ids_it_cannot_place():
    from brdfval.reconstruction import reconstruct_samples

    with pytest.raises(BRDFValueError, match=r"in 0\.\.29160, got 29161"):
        reconstruct_samples([0, 29161], np.ones((2, 3)))
    with pytest.raises(BRDFValueError, match="distinct"):
        reconstruct_samples([5, 5], np.ones((2, 3)))
    with pytest.raises(BRDFValueError, match=r"need \(2, C\) values, got shape \(3, 3\)"):
        reconstruct_samples([4, 5], np.ones((3, 3)))
    with pytest.raises(BRDFValueError, match="non-integral"):
        reconstruct_samples([4.5], np.ones((1, 3)))


@pytest.mark.slow
def test_all_samples_reproduce_the_table(random_table):
    """The full set of 82,944 positions (every sample and its reciprocal twin) reproduces a
    reciprocal table; the splines are exact at the samples, so this holds to rounding."""
    table = random_table.reciprocal()
    grid = np.stack(np.meshgrid(*[np.arange(n) for n in (6, 48, 6, 48)], indexing="ij"), -1).reshape(-1, 4)
    rebuilt = reconstruct(grid, table.at(grid))
    np.testing.assert_allclose(rebuilt.values, table.values, rtol=0, atol=1e-9 * table.values.max())


def test_the_docstring_example_runs():
    """Found by the audit of 2026-12-24: reconstruct's example imported read_brdf, used neither
    it nor anything it defined (``pattern``, ``truth``) and was skipped, so nobody could run it."""
    import doctest
    import importlib

    module = importlib.import_module("brdfval.reconstruction.reconstruct")  # not the function of that name
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 6 and result.failed == 0
