"""The highlight-aware step (Section 5, Figure 4) on synthetic highlights."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.grid import N_PHI
from brdfval.preprocessing.highlights import (
    detect_highlights,
    highlight_nodes,
    interpolate_along_line,
    line_coordinates,
    wrap_angle,
)
from brdfval.preprocessing.resample import resample_subspace

ANTI_C = np.radians(210.0)  # anisotropic highlight phi_i + phi_v = 210 degrees


def _subspace(pi, pv, specular=1.0, anisotropic=0.5, width_deg=5.0):
    """A subspace with a narrow specular ridge, a narrow anti-diagonal ridge and a floor, in radians."""
    w = np.radians(width_deg)
    d_spec = wrap_angle(pv - pi - np.pi)
    d_anti = wrap_angle(pi + pv - ANTI_C)
    value = (0.1 + 0.05 * np.cos(pi - pv) + specular * np.exp(-0.5 * (d_spec / w) ** 2)
             * (1 + 0.3 * np.cos(pi)) + anisotropic * np.exp(-0.5 * (d_anti / w) ** 2))
    return np.stack([value, 0.9 * value, 0.8 * value], axis=-1)


def _raw(n=24, **kw):
    phi = np.arange(n) * 360.0 / n
    pi, pv = np.meshgrid(np.radians(phi), np.radians(phi), indexing="ij")
    return phi, _subspace(pi, pv, **kw)


def _truth(**kw):
    g = np.arange(N_PHI) * 2 * np.pi / N_PHI
    pi, pv = np.meshgrid(g, g, indexing="ij")
    return np.moveaxis(_subspace(pi, pv, **kw), -1, 0)


def test_detects_the_specular_and_anisotropic_lines():
    phi, rgb = _raw()
    found = detect_highlights(np.radians(phi), np.radians(phi), rgb[..., 1])
    assert found.specular
    assert len(found.anisotropic) == 1
    assert abs(float(wrap_angle(found.anisotropic[0] - ANTI_C))) < 1e-6
    none = detect_highlights(np.radians(phi), np.radians(phi), _raw(specular=0, anisotropic=0)[1][..., 1])
    assert not none.specular and not none.anisotropic


def test_line_interpolation_is_linear_along_the_line():
    phi, rgb = _raw()
    points, values = interpolate_along_line(np.radians(phi), np.radians(phi), rgb, "diag", np.pi)
    d, _ = line_coordinates(points[:, 0], points[:, 1], "diag", np.pi)
    assert np.abs(d).max() < 1e-12 and points.shape == (48, 2)
    # Even grid positions are raw samples (exact); odd ones are the mean of their two neighbours.
    on = rgb[np.arange(24), (np.arange(24) + 12) % 24]
    np.testing.assert_allclose(values[::2], on)
    np.testing.assert_allclose(values[1::2], 0.5 * (on + np.roll(on, -1, axis=0)))


def test_added_nodes_keep_their_distance():
    phi, rgb = _raw(n=20)
    nodes, values, lines = highlight_nodes(np.radians(phi), np.radians(phi), rgb)
    assert lines.specular and len(nodes) > 0 and values.shape == (len(nodes), 3)
    gi, gv = np.meshgrid(np.radians(phi), np.radians(phi), indexing="ij")
    allp = np.concatenate([np.stack([gi.ravel(), gv.ravel()], 1), nodes])
    di = wrap_angle(allp[:, None, 0] - allp[None, :, 0])
    dv = wrap_angle(allp[:, None, 1] - allp[None, :, 1])
    dist = np.hypot(di, dv) + np.eye(len(allp)) * 10
    assert dist.min() >= np.radians(3.75) - 1e-9


@pytest.mark.parametrize("n", [24, 20])
def test_highlight_step_reduces_the_error(n):
    phi, rgb = _raw(n=n)
    truth = _truth()
    plain, added0 = resample_subspace(phi, phi, rgb, highlights=False)
    aware, added = resample_subspace(phi, phi, rgb, highlights=True)
    assert added0 == 0 and added > 0
    rmse = lambda x: float(np.sqrt(np.mean((x - truth) ** 2)))  # noqa: E731
    assert rmse(aware) < 0.85 * rmse(plain)
    # Along the specular line the step restores the continuous highlight.
    k = np.arange(N_PHI)
    line = (slice(None), k, (k + 24) % N_PHI)
    assert np.abs(aware[line] - truth[line]).max() < 0.5 * np.abs(plain[line] - truth[line]).max()


def test_no_highlight_no_change():
    phi, rgb = _raw(specular=0.0, anisotropic=0.0)
    plain, _ = resample_subspace(phi, phi, rgb, highlights=False)
    aware, added = resample_subspace(phi, phi, rgb, highlights=True)
    assert added == 0
    np.testing.assert_array_equal(plain, aware)


def test_dark_lines_are_not_ridges():
    """A line whose median and neighbours are all 0 had an infinite contrast (0/0 taken as a
    ridge): an all-zero subspace got highlight nodes, and in a subspace whose far side is dark
    (values 0 after dark-frame subtraction) the dark lines took both anisotropic slots from the
    real highlight."""
    phi = np.arange(24) * 15.0
    pi, pv = np.meshgrid(np.radians(phi), np.radians(phi), indexing="ij")
    zero = np.zeros((24, 24))
    found = detect_highlights(np.radians(phi), np.radians(phi), zero)
    assert not found.specular and not found.anisotropic
    assert resample_subspace(phi, phi, np.zeros((24, 24, 3)), highlights=True)[1] == 0
    lit = np.abs(wrap_angle(pi + pv - ANTI_C)) < np.radians(100.0)  # the far side dark
    rgb = _subspace(pi, pv, specular=0.0) * lit[..., None]
    found = detect_highlights(np.radians(phi), np.radians(phi), rgb[..., 1])
    assert len(found.anisotropic) == 1
    assert abs(float(wrap_angle(found.anisotropic[0] - ANTI_C))) < 1e-6
    assert all(np.isfinite(found.contrast))
