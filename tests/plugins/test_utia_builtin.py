"""Mitsuba's built-in BSDFs tabulated on the UTIA grid and rendered through the ``utia`` plugin.

Why the render bounds hold: the table samples the BRDF every 15 degrees in elevation and 7.5
degrees in azimuth (Filip & Vavra 2014, Section 3) and the plugin interpolates linearly, so
the error is the interpolation error of the lobe, about ``h^2 / 8 * f''``. The lobes chosen
here are rough (GGX alpha 0.3 / 0.6, roughplastic alpha 0.3: reflected lobes 30 to 60 degrees
wide), where that error is a few percent of the lobe; it is largest at the peak and near the
silhouette (elevations above 75 degrees are extrapolated). Measured on 32x32 images (shared
2-core machine, Mitsuba 3.9.1 llvm_ad_rgb), relative L1 image distances were: roughconductor
0.029 (directional light, noise-free) and 0.013 (environment, path traced, 256 spp, noise
included); roughplastic 0.005 and 0.005. The bounds below leave a factor 1.7 to 3.
"""

from __future__ import annotations

import numpy as np
import pytest

BUILTINS = {
    "roughconductor": ({"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.3, "alpha_v": 0.6,
                        "material": "Au"}, 0.05, 0.03),
    "roughplastic": ({"type": "roughplastic", "distribution": "ggx", "alpha": 0.3,
                      "diffuse_reflectance": {"type": "rgb", "value": [0.5, 0.3, 0.2]}}, 0.015, 0.015),
}


@pytest.fixture(scope="module")
def tabulated(mi):
    from brdfval.rendering.tabulate import tabulate_bsdf

    return {name: tabulate_bsdf(mi.load_dict(entry), name=f"m950_{name}01")
            for name, (entry, _, _) in BUILTINS.items()}


@pytest.mark.parametrize("name", list(BUILTINS))
def test_plugin_at_grid_nodes_equals_tabulation(mi, tabulated, name):
    import brdfval_mitsuba as bm

    from brdfval.rendering.tabulate import tabulate_bsdf

    table = tabulated[name]
    assert np.isfinite(table.values).all() and table.values.max() > 0
    again = tabulate_bsdf(mi.load_dict(bm.utia_dict(table)))
    np.testing.assert_allclose(again.values, table.values, rtol=1e-4, atol=1e-5 * table.values.max())


def test_anisotropic_conductor_table_is_anisotropic(tabulated):
    """alpha_u != alpha_v shows: rotating the table by 90 degrees changes it."""
    table = tabulated["roughconductor"]
    assert np.abs(table.rotated(12).values - table.values).max() > 0.2 * table.values.max()


@pytest.mark.parametrize("name", list(BUILTINS))
def test_renders_close_to_builtin(mi, tabulated, render_sphere, rel_l1, name):
    import brdfval_mitsuba as bm

    entry, bound_direct, bound_env = BUILTINS[name]
    table = tabulated[name]
    direct = rel_l1(render_sphere(entry), render_sphere(bm.utia_dict(table)))
    assert direct < bound_direct, f"{name}: relative L1 {direct:.4f} >= {bound_direct} (directional light)"
    reference = render_sphere(entry, environment=True, spp=256)
    image = render_sphere(bm.utia_dict(table), environment=True, spp=256)
    env = rel_l1(reference, image)
    assert env < bound_env, f"{name}: relative L1 {env:.4f} >= {bound_env} (environment, path traced)"
    assert abs(image.mean() / reference.mean() - 1) < 0.01


def test_wrong_table_is_detected(mi, tabulated, render_sphere, rel_l1):
    """Control: the tabulated conductor rotated by 90 degrees is far from the built-in render."""
    import brdfval_mitsuba as bm

    entry = BUILTINS["roughconductor"][0]
    rotated = bm.utia_dict(tabulated["roughconductor"], rotation=90.0)
    far = rel_l1(render_sphere(entry), render_sphere(rotated))
    assert far > 3 * BUILTINS["roughconductor"][1]
