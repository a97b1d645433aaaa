import numpy as np
import pytest

from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.table import LUMINANCE_WEIGHTS, BRDFTable
from brdfval.errors import BRDFValueError


def test_mosaic_layout_matches_spec(random_table):
    m = random_table.mosaic
    assert m.shape == (288, 288, 3)
    # row = 48*ti + pi, column = 48*tv + pv
    assert m[48 * 2 + 5, 48 * 4 + 11, 1] == random_table.values[1, 2, 5, 4, 11]
    back = BRDFTable.from_mosaic(m)
    np.testing.assert_array_equal(back.values, random_table.values)
    sub = random_table.subspace(2, 4)
    assert sub.shape == (3, 48, 48)
    np.testing.assert_array_equal(sub, m[96:144, 192:240].transpose(2, 0, 1))


def test_luminance_uses_rec709_weights(random_table):
    np.testing.assert_allclose(LUMINANCE_WEIGHTS, [0.2126, 0.7152, 0.0722], atol=1e-3)
    y = random_table.luminance
    v = random_table.values
    assert y.shape == (6, 48, 6, 48)
    np.testing.assert_allclose(y[1, 2, 3, 4], LUMINANCE_WEIGHTS @ v[:, 1, 2, 3, 4])


def test_reciprocity_and_theta0_rule(random_table):
    assert random_table.reciprocity_error > 0.1
    r = random_table.reciprocal()
    assert r.reciprocity_error < 1e-12
    assert r.theta0_error < 1e-12
    np.testing.assert_allclose(r.values[:, 2, 3, 4, 5], r.values[:, 4, 5, 2, 3])
    # the sample count it is evaluated over is the reciprocal set
    assert r.reciprocal_samples().shape == (29161, 3)


def test_clamping_is_counted_not_silent():
    v = np.ones(TABLE_SHAPE)
    v[0, 1, 2, 3, 4] = -0.5
    v[2, 0, 0, 0, 0] = -1e-6
    t = BRDFTable(v)
    assert t.negative_count == 2
    c, n = t.clamped()
    assert n == 2 and c.negative_count == 0
    assert c.metadata["clamped_negatives"] == 2
    assert t.negative_count == 2  # the original is unchanged


def test_invalid_values_are_refused():
    with pytest.raises(BRDFValueError, match="shape"):
        BRDFTable(np.ones((3, 6, 48, 6)))
    v = np.ones(TABLE_SHAPE)
    v[1, 2, 3, 4, 5] = np.nan
    with pytest.raises(BRDFValueError, match=r"non-finite.*\(2, 3, 4, 5\)"):
        BRDFTable(v, name="bad")


def test_rotation_is_a_diagonal_circular_shift(random_table):
    r = random_table.rotated(5)
    np.testing.assert_array_equal(r.values[:, 2, 10, 3, 20], random_table.values[:, 2, 5, 3, 15])
    np.testing.assert_array_equal(r.rotated(-5).values, random_table.values)


@pytest.mark.parametrize("steps", [1.5, float("nan"), float("inf"), True, "2"])
def test_rotated_takes_whole_steps_only(random_table, steps):
    """Found by the audit of 2026-12-24: ``rotated(1.5)`` returned ``rotated(1)`` (a user asking for
    11.25 degrees got 7.5), ``rotated(nan)`` ended in 'cannot convert float NaN to integer'."""
    with pytest.raises(BRDFValueError, match="whole number of 7.5-degree azimuth steps"):
        random_table.rotated(steps)
    np.testing.assert_array_equal(random_table.rotated(2.0).values, random_table.rotated(2).values)
    np.testing.assert_array_equal(random_table.rotated(np.int64(-3)).values, random_table.rotated(45).values)
