import numpy as np
import pytest

from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.metrics import instability, psnr, psnr_many
from brdfval.data.table import BRDFTable


def test_psnr_hand_computed():
    ref = BRDFTable(np.zeros(TABLE_SHAPE))
    est = np.zeros(TABLE_SHAPE)
    # one reciprocal sample (ti=2,pi=3,tv=4,pv=5) off by 0.1 in R only: mean-RGB squared error 0.01/3
    est[0, 2, 3, 4, 5] = 0.1
    assert psnr(ref, est) == pytest.approx(10 * np.log10(29161 / (0.01 / 3)))
    # its reciprocal twin is the same sample: it is not counted twice
    est[0, 4, 5, 2, 3] = 0.1
    assert psnr(ref, est) == pytest.approx(10 * np.log10(29161 / (0.01 / 3)))
    # a uniform error of 0.01 in every channel: SSE = n_s * 1e-4, PSNR = 40 dB
    assert psnr(ref, np.full(TABLE_SHAPE, 0.01)) == pytest.approx(40.0)
    assert psnr(ref, ref) == float("inf")
    stack = np.stack([np.full(TABLE_SHAPE, 0.01), np.full(TABLE_SHAPE, 0.001)])
    np.testing.assert_allclose(psnr_many(ref.values, stack), [40.0, 60.0])


def test_psnr_of_values_whose_squares_overflow_is_finite_without_warnings():
    # a uniform error of 2e300 in every channel: SSE = n_s * 4e600, PSNR = -10 log10(4e600) dB
    ref = np.full(TABLE_SHAPE, 1e300)
    expected = -6000.0 - 10 * np.log10(4.0)
    with np.errstate(all="raise"):  # no overflow or invalid value on the way
        assert psnr(ref, -ref) == pytest.approx(expected, abs=1e-9)
        assert psnr(ref, ref) == float("inf")
        stack = np.stack([np.full(TABLE_SHAPE, 0.01), -ref, ref])
        out = psnr_many(ref, stack)
    assert out[1] == pytest.approx(expected, abs=1e-9) and out[2] == float("inf")
    assert out[0] == pytest.approx(psnr(ref, stack[0]))
    ref_small = np.zeros(TABLE_SHAPE)
    np.testing.assert_allclose(psnr_many(ref_small, np.stack([np.full(TABLE_SHAPE, 0.01)])), [40.0])


def test_instability_hand_computed():
    # differences 1, 3 -> population std 1
    assert instability([40.0, 45.0], [39.0, 42.0]) == pytest.approx(1.0)
    assert instability([40.0, 41.0, 42.0], [38.0, 39.0, 40.0]) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="equal-length"):
        instability([1.0], [1.0, 2.0])


def test_psnr_at_samples_is_psnr_of_the_assembled_tables():
    from brdfval.data.metrics import psnr_at_samples
    from brdfval.reconstruction.subspaces import assemble_table, sample_values

    rng = np.random.default_rng(7)
    truth = rng.lognormal(size=(29161, 3))
    estimate = truth * rng.normal(1.0, 0.05, size=truth.shape)
    tables = assemble_table(truth), assemble_table(estimate)
    assert psnr_at_samples(truth.T, estimate.T) == psnr(*tables)  # bit for bit
    np.testing.assert_array_equal(sample_values(tables[0]), truth)
    assert psnr_at_samples(truth.T, truth.T) == float("inf")
    huge = truth.T * 1e200
    assert np.isfinite(psnr_at_samples(huge, huge * 1.01))  # squares overflow: scored in logarithms
    with pytest.raises(ValueError, match="29161"):
        psnr_at_samples(truth.T[:, :100], estimate.T[:, :100])
