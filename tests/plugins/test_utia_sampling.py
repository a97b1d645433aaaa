"""Importance sampling of the ``utia`` BSDF: Mitsuba's chi2 test, weights, reciprocity, energy."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.grid import N_PHI, N_THETA

DIRECTIONS = [(30.0, 20.0), (50.0, 200.0), (10.0, 100.0), (65.0, 300.0), (42.0, 137.0)]


def _dir(theta_deg: float, phi_deg: float) -> list[float]:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return [float(np.sin(t) * np.cos(p)), float(np.sin(t) * np.sin(p)), float(np.cos(t))]


def _chi2(mi, entry: dict, wi_deg: tuple[float, float], seed: int, bsdf_type: str = "utia"):
    from mitsuba.chi2 import BSDFAdapter, ChiSquareTest, SphericalDomain

    sample, pdf = BSDFAdapter(bsdf_type, entry, wi=mi.Vector3f(*_dir(*wi_deg)))
    test = ChiSquareTest(SphericalDomain(), sample, pdf, sample_dim=3, seed=seed)
    return test.run(quiet=True), test


@pytest.mark.parametrize("kind", ["iso_table", "aniso_table"])
@pytest.mark.parametrize("seed", [0, 7])
def test_chi2_sampling_matches_pdf(mi, kind, seed, request):
    """Mitsuba's Pearson test accepts sample() against pdf() at ordinary incident directions."""
    import brdfval_mitsuba as bm

    table = request.getfixturevalue(kind)
    entry = bm.utia_dict(table)
    for wi in DIRECTIONS[seed % 2::2] + [DIRECTIONS[-1]]:
        ok, test = _chi2(mi, entry, wi, seed)
        assert ok, f"chi2 rejected {kind} at wi={wi}, seed={seed}:\n{test.messages}"


def test_chi2_rotated_two_sided_and_pure_table(mi, aniso_table):
    import brdfval_mitsuba as bm

    for options, wi in (({"rotation": 40.0}, (35.0, 80.0)),
                        ({"defensive": 0.0}, (45.0, 10.0)),
                        ({"two_sided": True}, (180.0 - 40.0, 250.0))):
        ok, test = _chi2(mi, bm.utia_dict(aniso_table, **options), wi, seed=3)
        assert ok, f"chi2 rejected options {options} at wi={wi}:\n{test.messages}"


@pytest.fixture(scope="module")
def wrong_pdf_plugin(mi):
    """Negative control: a subclass whose pdf() forgets the cosine lobe of the mixture."""
    import brdfval_mitsuba as bm

    base = bm.bsdf_class()

    class WrongPdf(base):
        def pdf(self, ctx, si, wo, active=True):
            saved = self.m_defensive
            self.m_defensive = 0.0
            try:
                return base.pdf(self, ctx, si, wo, active)
            finally:
                self.m_defensive = saved

    mi.register_bsdf("utia_wrong_pdf", lambda props: WrongPdf(props))
    return "utia_wrong_pdf"


def test_chi2_rejects_wrong_pdf(mi, aniso_table, wrong_pdf_plugin, tmp_path, monkeypatch):
    import brdfval_mitsuba as bm

    monkeypatch.chdir(tmp_path)  # a rejected test writes chi2_data.py into the working folder

    entry = bm.utia_dict(aniso_table, defensive=0.5)
    entry["type"] = wrong_pdf_plugin
    for wi in DIRECTIONS[:2]:
        ok, _ = _chi2(mi, entry, wi, seed=1, bsdf_type=wrong_pdf_plugin)
        assert not ok, f"the chi2 test accepted a wrong pdf at wi={wi}"


def _sample(mi, bsdf, wi, n: int, seed: int, weights_only: bool = False):
    import drjit as dr

    rng = np.random.default_rng(seed)
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(*wi)
    dr.make_opaque(si.wi)  # one compiled kernel for every incident direction
    ctx = mi.BSDFContext()
    bs, weight = bsdf.sample(ctx, si, mi.Float(rng.random(n, dtype=np.float32)),
                             mi.Point2f(rng.random(n, dtype=np.float32), rng.random(n, dtype=np.float32)))
    if weights_only:
        return np.array(weight).reshape(3, -1)
    value, pdf = bsdf.eval_pdf(ctx, si, bs.wo)
    return (np.array(bs.wo).reshape(3, -1), np.array(bs.pdf).ravel(), np.array(weight).reshape(3, -1),
            np.array(value).reshape(3, -1), np.array(pdf).ravel(), np.array(bsdf.pdf(ctx, si, bs.wo)).ravel())


def test_sample_weight_is_eval_over_pdf(mi, aniso_table):
    import brdfval_mitsuba as bm

    bsdf = mi.load_dict(bm.utia_dict(aniso_table, rotation=10.0))
    for wi_deg in DIRECTIONS:
        wo, bs_pdf, weight, value, pdf, pdf_only = _sample(mi, bsdf, _dir(*wi_deg), 50000, seed=11)
        ok = bs_pdf > 0
        assert ok.mean() > 0.99 and (wo[2, ok] > 0).all()
        np.testing.assert_allclose(bs_pdf[ok], pdf[ok], rtol=1e-4)
        np.testing.assert_allclose(pdf_only, pdf, rtol=1e-6)
        np.testing.assert_allclose(weight[:, ok], value[:, ok] / pdf[ok], rtol=1e-4, atol=1e-7)
        assert np.all(weight[:, ~ok] == 0)


def test_reciprocity_on_grid(mi, aniso_table):
    """For a reciprocal table, f(i, v) = f(v, i) at the grid nodes (eval / cos of the view)."""
    import brdfval_mitsuba as bm
    import drjit as dr

    assert aniso_table.reciprocity_error < 1e-12
    bsdf = mi.load_dict(bm.utia_dict(aniso_table, rotation=22.5))
    t = np.radians(np.arange(N_THETA) * 15.0)
    p = np.radians(np.arange(N_PHI) * 7.5)
    tt, pp = np.meshgrid(t, p, indexing="ij")
    dirs = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1).reshape(-1, 3)
    a = np.repeat(dirs, len(dirs), axis=0).astype(np.float32)
    b = np.tile(dirs, (len(dirs), 1)).astype(np.float32)

    def f(wi, wo):
        si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
        si.wi = mi.Vector3f(wi.T.copy())
        return np.array(bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(wo.T.copy()))).reshape(3, -1) / wo[:, 2]

    np.testing.assert_allclose(f(a, b), f(b, a), rtol=1e-4, atol=1e-6)


def _albedo_upper_bound(values: np.ndarray) -> np.ndarray:
    """Upper bound of the directional albedo at every incident node, ``(3, 6, 48)``.

    At a node the lookup is linear in theta_v (extrapolated beyond 75 degrees) and in phi_v;
    clamping after the azimuth interpolation is bounded by interpolating clamped values, and
    the trapezoid rule in phi is exact for the piecewise-linear azimuth profile.
    """
    theta = np.radians(np.arange(0.125, 90.0, 0.25))
    step = theta / np.radians(15.0)
    lower = np.clip(np.floor(step), 0, N_THETA - 2).astype(int)
    w = step - lower
    interp = np.zeros((len(theta), N_THETA))
    interp[np.arange(len(theta)), lower] = 1.0 - w
    interp[np.arange(len(theta)), lower + 1] += w
    g = np.einsum("kt,cijtp->cijkp", interp, values, optimize=True)  # (3, 6, 48, n_theta, 48)
    per_theta = np.clip(g, 0, None).sum(axis=-1) * (2 * np.pi / N_PHI)
    return (per_theta * (np.sin(theta) * np.cos(theta) * np.radians(0.25))).sum(axis=-1)


def test_energy_mean_weight_below_one(mi, aniso_table, iso_table):
    """Scaled to albedo <= 0.95 the mean sample weight stays below 1 and equals cosine sampling's."""
    import brdfval_mitsuba as bm

    for table in (aniso_table, iso_table):
        scale = 0.95 / _albedo_upper_bound(table.values).max()
        conserving = table.replace(table.values * scale)
        bsdf = mi.load_dict(bm.utia_dict(conserving))
        cosine = mi.load_dict(bm.utia_dict(conserving, sampling="cosine"))
        for wi_deg in DIRECTIONS[:3] + [(0.0, 0.0), (75.0, 45.0)]:
            wi = _dir(*wi_deg)
            weight = _sample(mi, bsdf, wi, 100000, seed=5, weights_only=True)
            mean, err = weight.mean(axis=1), weight.std(axis=1) / np.sqrt(weight.shape[1])
            assert np.all(mean + 4 * err < 1.0), f"{table.name} wi={wi_deg}: mean weight {mean}"
            w_cos = _sample(mi, cosine, wi, 100000, seed=6, weights_only=True)
            err_cos = w_cos.std(axis=1) / np.sqrt(w_cos.shape[1])
            assert np.all(np.abs(mean - w_cos.mean(axis=1)) < 5 * np.hypot(err, err_cos)), (
                f"{table.name} wi={wi_deg}: importance {mean} vs cosine {w_cos.mean(axis=1)}"
            )
            assert np.all(err < err_cos), "importance sampling is noisier than cosine sampling"
