"""Bad numbers and arrays given to the preprocessing API: each a `BRDFValueError` naming the value,
never a silent default, a table of NaN or zeros, or an error from deep inside numpy or scipy."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.preprocessing import (
    RBFSettings,
    add_noise,
    align,
    estimate_shift,
    estimate_shift_from_slice,
    raw_from_function,
    raw_from_material,
)


def _raw():
    return raw_from_function(lambda ti, pi, tv, pv: np.stack([np.cos(ti) * np.cos(tv) + 0.1] * 3, axis=-1))


@pytest.mark.parametrize("settings, message", [
    ({"smoothing": -1.0}, "smoothing must be a finite number >= 0, got -1.0"),
    ({"smoothing": float("nan")}, "smoothing must be a finite number >= 0, got nan"),
    ({"epsilon": 0.0}, "epsilon must be a finite number > 0, got 0.0"),
    ({"epsilon": float("inf")}, "epsilon must be a finite number > 0"),
    ({"degree": 1.5}, "degree must be None or an integer >= -1, got 1.5"),
])
def test_rbf_settings_are_checked_when_made(settings, message):
    """Found by the audit of 2026-12-24: NaN smoothing resampled to a table of NaN (refused only
    when the table was made), epsilon 0 ended in scipy's 'Singular matrix'."""
    with pytest.raises(BRDFValueError, match=message):
        RBFSettings(**settings)
    assert RBFSettings(kernel="gaussian", epsilon=2.0, degree=-1, smoothing=0.5).smoothing == 0.5


@pytest.mark.parametrize("options, message", [
    ({"rotation_deg": float("nan")}, "rotation must be a finite number of degrees, got nan"),
    ({"noise": float("nan")}, "noise level must be a finite number >= 0, got nan"),
    ({"noise": -0.01}, "noise level must be a finite number >= 0, got -0.01"),
    ({"seed": -1}, "database seed must be an integer >= 0, got -1"),
])
def test_raw_from_material_refuses_what_it_would_ignore(options, message):
    """Found by the audit of 2026-12-24: a NaN rotation gave a measurement of zeros, a NaN or
    negative noise no noise, silently; seed -1 ended in numpy's ValueError."""
    with pytest.raises(BRDFValueError, match=message):
        raw_from_material("m076_fabric111", **options)


@pytest.mark.parametrize("level", [float("nan"), float("inf"), -1.0])
def test_add_noise_refuses_a_level_that_is_not_finite(level):
    with pytest.raises(BRDFValueError, match="noise level must be a finite number >= 0"):
        add_noise(_raw(), relative=level)
    with pytest.raises(BRDFValueError, match="absolute noise level"):
        add_noise(_raw(), absolute=level)


def test_alignment_checks_arrays_as_it_checks_tables(random_table):
    """Found by the audit of 2026-12-24: an array with a NaN (as query or template) made every
    cost NaN and the shift 0, a template slice of NaN likewise; an array of the wrong shape ended in
    IndexError, an elevation index 1.5 was truncated to 1 and ``align(array)`` in AttributeError."""
    values = random_table.values.copy()
    values[0, 4, 3, 4, 5] = np.nan
    with pytest.raises(BRDFValueError, match=r"1 non-finite values, first nan .* = \(4, 3, 4, 5\)"):
        estimate_shift(values, random_table)
    with pytest.raises(BRDFValueError, match="non-finite"):
        estimate_shift(random_table, values)
    with pytest.raises(BRDFValueError, match=r"must have shape \(3, 6, 48, 6, 48\)"):
        estimate_shift(np.ones((3, 6, 48, 6)), random_table)
    with pytest.raises(BRDFValueError, match="two integer elevation indices"):
        estimate_shift(random_table, random_table, subspaces=[(1.5, 2)])
    with pytest.raises(BRDFValueError, match="template's alignment slice values contain NaN"):
        estimate_shift_from_slice(np.arange(48.0), np.full(48, np.nan))
    with pytest.raises(BRDFValueError, match="align needs a BRDFTable"):
        align(random_table.values, random_table)
    assert estimate_shift(random_table.values, BRDFTable(random_table.values)) == 0
