"""Synthesised materials: valid BRDF tables, the anisotropy of Table 1, the true rotation."""

from __future__ import annotations

import time

import numpy as np
import pytest

from brdfval.data.database import (
    DEFAULT_ALIGNMENT_TEMPLATE,
    anisotropy_index,
    material_specs,
    second_highlight_ratio,
    synthesize_material,
)
from brdfval.data.database.models import evaluate
from brdfval.data.grid import PHI_STEP_DEG
from brdfval.errors import BRDFValueError


def sample_specs(seed: int = 0) -> list:
    """A representative third of the materials: every 4th, the two-colour ones, the template
    and every non-fabric anisotropic class (the slow test checks all 150 in the built database)."""
    specs = material_specs(seed)
    seen: set[str] = set()
    out = []
    for s in specs:
        first_of_kind = (s.category, s.anisotropy, s.highlights) not in seen
        seen.add((s.category, s.anisotropy, s.highlights))
        if s.index % 4 == 0 or s.two_colors or s.template_candidate or first_of_kind:
            out.append(s)
    return out


@pytest.fixture(scope="module")
def all_tables():
    """The sample of materials of seed 0, synthesised (a few seconds)."""
    return {s.name: (s, synthesize_material(s.index)) for s in sample_specs(0)}


def test_synthesis_is_fast_and_carries_the_spec():
    start = time.perf_counter()
    t = synthesize_material("m076_fabric111")
    assert time.perf_counter() - start < 1.0
    assert t.name == "m076_fabric111"
    assert t.metadata["category"] == "fabric"
    assert t.metadata["template_candidate"] is True
    assert t.metadata["params"]["fibres"]
    assert t.metadata["noise"] == 0.0


def test_tables_are_valid_brdfs(all_tables):
    for name, (_spec, t) in all_tables.items():
        v = t.values
        assert np.isfinite(v).all() and v.min() >= 0.0, name
        assert t.reciprocity_error < 1e-12, name
        assert t.theta0_error < 1e-12, name


def test_value_scale_is_like_utia(all_tables):
    diffuse_like = [float(np.median(t.values)) for _, t in all_tables.values()]
    assert 0.01 < min(diffuse_like) and max(diffuse_like) < 0.8
    peaks = np.array([t.values.max() for _, t in all_tables.values()])
    assert peaks.max() > 20.0, "some materials must be very glossy"
    assert (peaks < 0.6).sum() >= 5, "and some nearly diffuse"
    assert peaks.max() < 500.0


def test_anisotropy_strength_is_measurable(all_tables):
    for name, (spec, t) in all_tables.items():
        index = anisotropy_index(t)
        assert index == pytest.approx(spec.anisotropy_index, abs=1e-5), name
        if spec.anisotropy == "none":
            assert index < 1e-9, name
        elif spec.anisotropy == "weak":
            assert 0.02 < index < 0.2, name
        else:
            assert index > 0.25, name


def test_a_strong_material_changes_when_rotated(all_tables):
    for name, (spec, t) in all_tables.items():
        s = t.luminance[4, :, 4, :]
        change = np.abs(t.rotated(6).luminance[4, :, 4, :] - s).sum() / s.sum()  # 45 degrees
        if spec.anisotropy == "strong":
            assert change > 0.2, name
        elif spec.anisotropy == "none":
            assert change < 1e-9, name


def test_number_of_thread_highlights_is_measurable(all_tables):
    for name, (spec, t) in all_tables.items():
        if spec.category not in ("fabric", "wood") or spec.highlights == 0:
            continue
        ratio = second_highlight_ratio(t)
        if spec.highlights == 1:
            assert ratio < 0.15, name
        else:
            assert ratio > 0.25, name


def test_two_colour_materials_change_hue_between_highlights(all_tables):
    for name, (spec, _t) in all_tables.items():
        if not spec.two_colors:
            continue
        colours = [np.asarray(f["color"]) / np.sum(f["color"]) for f in spec.params["fibres"]]
        assert np.abs(colours[0] - colours[1]).max() > 0.05, name


def test_recorded_rotation_is_the_true_rotation():
    name = "m121_wood01"
    t = synthesize_material(name)
    rotation = t.metadata["rotation_deg"]
    unrotated = synthesize_material(name, rotation_deg=0.0)
    # Exact: a rotation by whole azimuth steps is the diagonal circular shift (Section 5).
    for k in (0, 5, 17):
        shifted = synthesize_material(name, rotation_deg=k * PHI_STEP_DEG)
        np.testing.assert_allclose(shifted.values, unrotated.rotated(k).values, rtol=1e-9, atol=1e-12)
    # The recorded (arbitrary) rotation is found again by searching circular shifts.
    s = t.luminance[5, :, 5, :]
    errors = [np.abs(unrotated.rotated(k).luminance[5, :, 5, :] - s).sum() for k in range(48)]
    best = int(np.argmin(errors)) * PHI_STEP_DEG
    diff = (best - rotation + 180.0) % 360.0 - 180.0
    assert abs(diff) <= PHI_STEP_DEG / 2 + 1e-9


def test_noise_is_seeded_and_off_by_default():
    clean = synthesize_material(3)
    a = synthesize_material(3, noise=0.02)
    b = synthesize_material(3, noise=0.02)
    np.testing.assert_array_equal(a.values, b.values)
    rel = np.abs(a.values - clean.values) / clean.values
    assert 0.005 < float(np.median(rel)) < 0.03
    assert a.reciprocity_error < 1e-12
    assert not np.array_equal(synthesize_material(3, seed=1, noise=0.02).values - synthesize_material(
        3, seed=1).values, a.values - clean.values)
    with pytest.raises(BRDFValueError, match="noise"):
        synthesize_material(3, noise=-1.0)


def test_models_are_reciprocal_and_mirror_convention():
    spec = material_specs(0)[int(DEFAULT_ALIGNMENT_TEMPLATE[1:4]) - 1]
    rng = np.random.default_rng(3)
    ti, tv = rng.uniform(0, 1.3, 50), rng.uniform(0, 1.3, 50)
    pi, pv = rng.uniform(0, 6.3, 50), rng.uniform(0, 6.3, 50)
    a = evaluate(spec.params, ti, pi, tv, pv, rotation_deg=33.0)
    b = evaluate(spec.params, tv, pv, ti, pi, rotation_deg=33.0)
    np.testing.assert_allclose(a, b, rtol=1e-12)
    # The specular (GGX) peak is at the mirror direction (theta, phi + 180).
    lobe = {"specular": [{"alpha": [0.1, 0.1], "axis_deg": 0.0, "f0": [0.04] * 3, "scale": 1.0}]}
    phis = np.radians(np.arange(0, 360, 7.5))
    values = evaluate(lobe, np.radians(45.0), np.radians(30.0), np.radians(45.0), phis)[:, 1]
    assert np.degrees(phis[int(np.argmax(values))]) == pytest.approx(210.0)
