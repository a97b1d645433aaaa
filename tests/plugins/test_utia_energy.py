"""Energy of the ``utia`` BSDF (issue 14, item 3): the albedo it reports, warns about and bounds.

``eval_diffuse_reflectance`` is the table's directional albedo at ``si.wi`` (the albedo a diffuse
surface of the same energy has), the same figure `brdfval info` reports
(`brdfval.data.albedo`); it is checked against a Monte Carlo integral of ``eval`` itself.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest

from brdfval.data.albedo import directional_albedo
from brdfval.data.table import BRDFTable
from brdfval.rendering.tabulate import tabulate_bsdf

_names = itertools.count()


def _dir(theta_deg: float, phi_deg: float) -> np.ndarray:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.array([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])


def _interaction(mi, wi: np.ndarray):
    import drjit as dr

    wi = np.atleast_2d(wi).astype(np.float32)
    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = mi.Vector3f(wi.T.copy())
    return si


def _diffuse_reflectance(mi, bsdf, wi: np.ndarray) -> np.ndarray:
    return np.array(bsdf.eval_diffuse_reflectance(_interaction(mi, wi))).reshape(3, -1).T


def _monte_carlo_albedo(mi, bsdf, wi: np.ndarray, n: int = 400_000, seed: int = 0):
    """``integral eval(wi, wo) dwo`` with cosine-weighted ``wo`` (mean, standard error)."""
    rng = np.random.default_rng(seed)
    u = rng.random((2, n), dtype=np.float32)
    wo = mi.warp.square_to_cosine_hemisphere(mi.Point2f(u[0], u[1]))
    pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
    si = _interaction(mi, np.broadcast_to(wi, (n, 3)))
    values = np.array(bsdf.eval(mi.BSDFContext(), si, wo) / pdf, dtype=np.float64).reshape(3, -1)
    return values.mean(axis=1), values.std(axis=1) / np.sqrt(n)


def _unique(table: BRDFTable) -> BRDFTable:
    """The table under a fresh name (the energy warning is given once per table)."""
    return BRDFTable(table.values, name=f"m996_energy{next(_names):02d}")


def test_diffuse_reflectance_is_the_directional_albedo(mi, aniso_table):
    import brdfval_mitsuba as bm

    bsdf = mi.load_dict(bm.utia_dict(aniso_table, scale=1.5))
    albedo = 1.5 * directional_albedo(aniso_table)  # (3, 7, 48) at the incident nodes
    nodes = [(1, 5), (3, 20), (5, 47), (2, 0)]
    wi = np.array([_dir(15.0 * t, 7.5 * p) for t, p in nodes])
    expected = np.array([albedo[:, t, p] for t, p in nodes])
    np.testing.assert_allclose(_diffuse_reflectance(mi, bsdf, wi), expected, rtol=1e-4)
    for theta, phi in ((33.0, 71.0), (62.0, 200.0), (84.0, 300.0)):
        wi = _dir(theta, phi)
        mean, err = _monte_carlo_albedo(mi, bsdf, wi)
        got = _diffuse_reflectance(mi, bsdf, wi)[0]
        assert np.all(np.abs(got - mean) < 5 * err + 1e-4), f"wi=({theta}, {phi}): {got} vs {mean} +- {err}"


def test_lambertian_table_matches_the_builtin_diffuse(mi):
    import brdfval_mitsuba as bm

    rho = [0.7, 0.45, 0.2]
    builtin = mi.load_dict({"type": "diffuse", "reflectance": {"type": "rgb", "value": rho}})
    table = tabulate_bsdf(builtin, name="m995_lambert01", progress=False)
    plugin = mi.load_dict(bm.utia_dict(table))
    wi = np.array([_dir(t, p) for t, p in ((0, 0), (40, 100), (80, 250), (89, 10))])
    expected = np.broadcast_to(_diffuse_reflectance(mi, builtin, wi), (len(wi), 3))
    np.testing.assert_allclose(_diffuse_reflectance(mi, plugin, wi), expected, rtol=1e-5)


def test_energy_gain_warns_once_and_max_albedo_bounds_it(mi):
    """A tabulated GGX conductor with alpha 0.1 gains energy (the 15-degree grid spreads its narrow
    peak): one warning per table; ``max_albedo=1`` scales it to at most 1 everywhere."""
    import brdfval_mitsuba as bm

    glossy = {"type": "roughconductor", "distribution": "ggx", "alpha": 0.1}
    table = _unique(tabulate_bsdf(mi.load_dict(glossy), progress=False))
    top = float(directional_albedo(table).max())
    assert top > 1.2
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = mi.load_dict(bm.utia_dict(table))
        mi.load_dict(bm.utia_dict(table, rotation=10.0))
    energy = [w for w in caught if issubclass(w.category, bm.UTIAEnergyWarning)]
    assert len(energy) == 1 and f"reaches {top:.3f}" in str(energy[0].message)
    assert "max_albedo=1" in str(energy[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error", bm.UTIAEnergyWarning)
        bounded = mi.load_dict(bm.utia_dict(_unique(table), max_albedo=1.0))
        conserving = mi.load_dict(bm.utia_dict(_unique(table.replace(table.values / (1.05 * top)))))
    grazing = [_dir(t, 30.0) for t in (0.0, 45.0, 75.0, 80.0, 85.0, 89.0)]
    for wi in grazing:
        mean, err = _monte_carlo_albedo(mi, bounded, wi, n=200_000)
        assert np.all(mean < 1.0 + 4 * err), f"bounded albedo {mean} at wi={wi}"
        unbounded = _diffuse_reflectance(mi, first, wi)
        np.testing.assert_allclose(_diffuse_reflectance(mi, bounded, wi), unbounded / top, rtol=1e-4)
    assert float(_diffuse_reflectance(mi, conserving, np.array(grazing)).max()) < 1.0
    # eval is scaled as the reflectance is
    si = _interaction(mi, grazing[2])
    wo = mi.Vector3f(*map(float, _dir(70.0, 210.0)))
    ratio = np.array(bounded.eval(mi.BSDFContext(), si, wo)) / np.array(first.eval(mi.BSDFContext(), si, wo))
    np.testing.assert_allclose(ratio, 1.0 / top, rtol=1e-4)


def test_max_albedo_is_refused_when_negative(mi, aniso_table):
    import brdfval_mitsuba as bm

    with pytest.raises(Exception, match="'max_albedo' must be a positive number"):
        mi.load_dict(bm.utia_dict(aniso_table, max_albedo=-1.0))
