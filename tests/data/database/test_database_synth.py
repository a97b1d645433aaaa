"""Model tables and models: valid BRDFs, Table-1 anisotropy, the true rotation, energy, physics."""

from __future__ import annotations

import time

import numpy as np
import pytest

from brdfval.data.database import (
    DEFAULT_ALIGNMENT_TEMPLATE,
    anisotropy_index,
    material_spec,
    material_specs,
    models,
    second_highlight_ratio,
    synthesize_material,
)
from brdfval.data.database.albedo import local_albedo, outgoing_directions, specimen_albedo
from brdfval.data.grid import PHI_STEP_DEG
from brdfval.errors import BRDFValueError


def sample_specs(seed: int = 0) -> list:
    """Two materials of every kind (class, anisotropy, highlights), the two-colour ones and the
    template (the same kinds as the catalogue's and the realism tests: their models are shared)."""
    seen: dict = {}
    out = []
    for s in material_specs(seed):
        key = (s.category, s.anisotropy, s.highlights)
        if seen.get(key, 0) < 2 or s.two_colors or s.template_candidate:
            seen[key] = seen.get(key, 0) + 1
            out.append(s)
    return out


@pytest.fixture(scope="module")
def all_tables(model_table):
    """The sample of materials of seed 0 as model tables (about 15 s)."""
    return {s.name: (s, model_table(s.name)) for s in sample_specs(0)}


def test_synthesis_is_fast_and_carries_the_spec():
    _ = material_spec("m076_fabric111").params  # the calibrated model is cached per process
    start = time.perf_counter()
    t = synthesize_material("m076_fabric111")
    assert time.perf_counter() - start < 2.0
    assert t.name == "m076_fabric111"
    assert t.metadata["category"] == "fabric"
    assert t.metadata["template_candidate"] is True
    assert t.metadata["params"]["fibres"] and t.metadata["units"] == "1/sr"
    assert "not measured" in t.metadata["source"]


def test_tables_are_valid_brdfs(all_tables):
    for name, (_spec, t) in all_tables.items():
        v = t.values
        assert np.isfinite(v).all() and v.min() >= 0.0, name
        assert t.reciprocity_error < 1e-12, name
        assert t.theta0_error < 1e-12, name


def test_values_are_physical_brdfs_in_inverse_steradians(all_tables):
    medians = [float(np.median(t.values)) for _, t in all_tables.values()]
    assert 0.003 < min(medians) and max(medians) < 0.32  # no median above a white Lambertian's 1/pi
    peaks = np.array([t.values.max() for _, t in all_tables.values()])
    assert peaks.max() > 20.0, "some materials must be very glossy"
    assert (peaks < 1.0).sum() >= 5, "and some nearly diffuse"


def test_anisotropy_strength_is_measurable(all_tables):
    for name, (spec, t) in all_tables.items():
        index = anisotropy_index(t)
        if spec.anisotropy == "none":
            assert index < 0.02, name
        else:
            assert index == pytest.approx(spec.anisotropy_index, abs=1e-5), name
            assert (0.03 < index < 0.17) if spec.anisotropy == "weak" else (index > 0.15), name


def test_a_strong_material_changes_when_rotated(all_tables):
    for name, (spec, t) in all_tables.items():
        s = t.luminance[4, :, 4, :]
        change = np.abs(t.rotated(6).luminance[4, :, 4, :] - s).sum() / s.sum()  # 45 degrees
        if spec.anisotropy == "strong":
            assert change > 0.15, name
        elif spec.anisotropy == "none":
            assert change < 0.03, name


def test_two_highlight_weaves_show_a_second_highlight(all_tables):
    ratios = {1: [], 2: []}
    for _name, (spec, t) in all_tables.items():
        if spec.category in ("fabric", "wood") and spec.highlights:
            ratios[spec.highlights].append(second_highlight_ratio(t))
    assert np.median(ratios[1]) < 0.15 < np.median(ratios[2])


def test_two_colour_materials_dye_warp_and_weft_differently(all_tables):
    for name, (spec, _t) in all_tables.items():
        if not spec.two_colors:
            continue
        dyes = [np.asarray(f["absorption"]) / np.sum(f["absorption"]) for f in spec.params["fibres"]]
        assert np.abs(dyes[0] - dyes[1]).max() > 0.05, name


def test_recorded_rotation_is_the_true_rotation():
    name = "m121_wood01"
    t = synthesize_material(name)
    rotation = t.metadata["rotation_deg"]
    unrotated = synthesize_material(name, rotation_deg=0.0)
    # Exact: a rotation by whole azimuth steps is the diagonal circular shift (Section 5).
    for k in (0, 5, 17):
        shifted = synthesize_material(name, rotation_deg=k * PHI_STEP_DEG)
        np.testing.assert_allclose(shifted.values, unrotated.rotated(k).values, rtol=1e-9, atol=1e-12)
    s = t.luminance[5, :, 5, :]
    errors = [np.abs(unrotated.rotated(k).luminance[5, :, 5, :] - s).sum() for k in range(48)]
    best = int(np.argmin(errors)) * PHI_STEP_DEG
    diff = (best - rotation + 180.0) % 360.0 - 180.0
    assert abs(diff) <= PHI_STEP_DEG / 2 + 1e-9


def test_half_turn_symmetry_is_as_recorded():
    for name in ("m033_fabric42", "m076_fabric111", "m121_wood01"):
        spec = material_spec(name)
        t = synthesize_material(name, rotation_deg=0.0)
        error = np.abs(t.rotated(24).values - t.values).max() / t.values.max()
        assert (error < 1e-9) == (spec.rotation_symmetry_deg == 180), name


def test_noise_stand_in_is_seeded_and_off_by_default():
    clean = synthesize_material(3)
    a = synthesize_material(3, noise=0.02)
    np.testing.assert_array_equal(a.values, synthesize_material(3, noise=0.02).values)
    rel = np.abs(a.values - clean.values) / clean.values
    assert 0.005 < float(np.median(rel)) < 0.03
    assert a.reciprocity_error < 1e-12
    with pytest.raises(BRDFValueError, match="noise"):
        synthesize_material(3, noise=-1.0)


def test_models_are_reciprocal():
    spec = material_spec(DEFAULT_ALIGNMENT_TEMPLATE)
    rng = np.random.default_rng(3)
    ti, tv = rng.uniform(0, 1.4, 200), rng.uniform(0, 1.4, 200)
    pi, pv = rng.uniform(0, 6.3, 200), rng.uniform(0, 6.3, 200)
    for params in (spec.params, material_spec("m121_wood01").params, material_spec("m003_carpet01").params):
        a = models.evaluate(params, ti, pi, tv, pv, rotation_deg=33.0)
        b = models.evaluate(params, tv, pv, ti, pi, rotation_deg=33.0)
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-14)


def test_microfacet_peak_is_at_the_mirror_direction():
    lobe = {
        "specular": [
            {"family": "ggx", "alpha": [0.1, 0.1], "weight": 1.0},
            {"family": "beckmann", "alpha": [0.3, 0.3], "weight": 0.3},
        ],
        "fresnel": {"ior": 1.5},
    }
    phis = np.radians(np.arange(0, 360, 7.5))
    values = models.evaluate(lobe, np.radians(45.0), np.radians(30.0), np.radians(45.0), phis)[:, 1]
    assert np.degrees(phis[int(np.argmax(values))]) == pytest.approx(210.0)


def test_fresnel_is_exact():
    n = 1.5
    assert models.fresnel_dielectric(1.0, n) == pytest.approx(((n - 1) / (n + 1)) ** 2)
    assert models.fresnel_dielectric(1e-9, n) == pytest.approx(1.0, abs=1e-6)
    # a conductor with k = 0 is a dielectric
    c = np.linspace(0.05, 1.0, 7)
    np.testing.assert_allclose(
        models.fresnel_conductor(c, n, 0.0)[:, 0], models.fresnel_dielectric(c, n), rtol=1e-9
    )


def test_microfacet_mixture_conserves_energy_with_a_perfect_mirror_fresnel():
    """Smith masking of the mixture (Lambda = sum w_j Lambda_j) keeps single scattering <= 1."""
    perfect = {"ior": [1e-4] * 3, "k": [1e4] * 3}  # |F| = 1
    params = {
        "specular": [
            {"family": "ggx", "alpha": [0.08, 0.3], "axis_deg": 20.0, "weight": 1.0},
            {"family": "beckmann", "alpha": [0.5, 0.5], "weight": 0.4},
        ],
        "fresnel": perfect,
    }
    o = outgoing_directions()
    a = local_albedo(params, o)[:, 0]
    assert a.max() <= 1.0 and a[0] > 0.9
    brute = specimen_albedo(params, o[::9], n_mu=96, n_phi=384)[:, 0]
    np.testing.assert_allclose(a[::9][:-1], brute[:-1], rtol=0.03)  # the quadratures agree


def test_body_colour_changes_with_angle():
    """Multiple scattering saturates a dyed medium's colour; single scattering (grazing) less so."""
    params = {"body": {"albedo": models.hapke_gamma_for_reflectance([0.6, 0.3, 0.1]), "asymmetry": 0.2}}
    near = models.evaluate(params, 0.2, 0.0, 0.3, np.pi)
    grazing = models.evaluate(params, np.radians(80.0), 0.0, np.radians(80.0), np.pi)
    assert abs(near[0] / near[2] - grazing[0] / grazing[2]) / (near[0] / near[2]) > 0.1


def test_directional_albedo_is_at_most_one_everywhere():
    """Brute force over incident directions of the full specimen (mesoscale facets included), at
    outgoing directions down to grazing, for one material of every class: albedo <= 1 (issue 11)."""
    out = np.array(
        [
            models.direction(np.radians(t), np.radians(p))
            for t, p in ((0, 0), (45, 30), (75, 100), (85, 200), (89, 10))
        ]
    )
    names = [
        "m001_paper01",
        "m003_carpet01",
        "m076_fabric111",
        "m033_fabric42",
        "m105_leather01",
        "m121_wood01",
        "m139_plastic03",
        "m145_plaster01",
        "m150_others04",
    ]
    for name in names:
        spec = material_spec(name)
        glossy = min(min(c["alpha"]) for c in spec.params.get("specular") or [{"alpha": [1.0]}]) < 0.1
        # narrow lobes need a fine incident quadrature (a coarse one lands nodes on the peak)
        a = specimen_albedo(spec.params, out, n_mu=96 if glossy else 32, n_phi=384 if glossy else 128)
        assert a.max() <= 1.0, (name, a.max())
        assert a.max() <= spec.max_albedo * 1.1 + 0.005, name  # the local bound, within quadrature error
