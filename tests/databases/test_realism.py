"""Realism figures: the leave-one-out bound is exact least squares; exact dependences show."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.database import material_specs
from brdfval.data.grid import reciprocal_positions
from brdfval.databases.realism import PSNR_CAP_DB, loo_psnr, loo_residuals, singular_values


def test_loo_residuals_are_least_squares_fits():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((12, 300))
    res = loo_residuals(x)
    for m in range(12):
        others = np.delete(x, m, axis=0)
        coef, *_ = np.linalg.lstsq(others.T, x[m], rcond=None)
        assert res[m] == pytest.approx(np.sum((others.T @ coef - x[m]) ** 2), rel=1e-9)


def test_an_exact_dependence_is_reproduced_exactly():
    rng = np.random.default_rng(1)
    x = rng.random((3, 6, 500))
    x[:, 5] = 0.3 * x[:, 1] + 0.7 * x[:, 2]  # material 5 is a mix of 1 and 2
    bound = loo_psnr(x)
    assert bound[5] > 200 and bound[1] > 200 and bound[2] > 200 and bound[0] < 80
    assert PSNR_CAP_DB == 300.0
    s = singular_values(x[0])
    assert s[-1] / s[0] < 1e-12


def test_the_models_have_no_exact_or_near_exact_linear_dependence(model_table):
    """Issue 11 (v2: rank 120 of 150, held-out materials reproduced at ~130 dB): noise-free model
    tables of two materials of every kind are linearly independent and none is reproduced by the
    others near-exactly (the measured database adds noise on top: benchmarks/RESULTS.md)."""
    seen: dict = {}
    chosen = []
    for s in material_specs(0):
        key = (s.category, s.anisotropy, s.highlights)
        if seen.get(key, 0) < 2:
            seen[key] = seen.get(key, 0) + 1
            chosen.append(s)
    p = reciprocal_positions()
    values = np.stack(
        [model_table(s.name).values[:, p[:, 0], p[:, 1], p[:, 2], p[:, 3]] for s in chosen], axis=1
    )
    for c in range(3):
        s = singular_values(values[c])
        assert s[-1] / s[0] > 1e-9, c  # full rank, far above rounding
    bound = loo_psnr(values)
    assert bound.max() < 120.0, dict(zip((s.name for s in chosen), bound.round(1), strict=True))
