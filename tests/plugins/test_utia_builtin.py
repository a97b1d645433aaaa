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


# --- rotation and sides against the built-in, on a transformed shape --------------------------
ANISOTROPIC = {"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.2, "alpha_v": 0.6,
               "material": "Au"}


@pytest.fixture(scope="module")
def render_plane(mi):
    """``render(bsdf, angle=0, below=False) -> (32, 32, 3)``: a large plane (scaled and rotated
    about its normal by ``angle`` degrees through ``to_world``, which turns its tangent) under a
    directional light, seen obliquely with a wide field of view so that the view direction sweeps
    the lobe; emitter sampling only (same seed: only the BRDFs differ). ``below`` puts the
    camera and the light under the plane (its back side)."""
    transform = mi.ScalarTransform4f

    def render(bsdf: dict, angle: float = 0.0, below: bool = False) -> np.ndarray:
        side = -1.0 if below else 1.0
        scene = mi.load_dict({
            "type": "scene",
            "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
            "sensor": {"type": "perspective", "fov": 70,
                       "to_world": transform().look_at(origin=[0.0, -1.2, 1.6 * side], target=[0, 0.3, 0],
                                                       up=[0, 0, 1]),
                       "film": {"type": "hdrfilm", "width": 32, "height": 32, "rfilter": {"type": "box"}},
                       "sampler": {"type": "independent", "sample_count": 4}},
            # large enough to fill the view at any angle: only the tangent turns, not the outline
            "plane": {"type": "rectangle", "bsdf": bsdf,
                      "to_world": transform().rotate([0, 0, 1], angle).scale(50.0)},
            "light": {"type": "directional", "direction": [0.0, -0.6, -side], "irradiance": 3.0},
        })
        return np.array(mi.render(scene, seed=1), dtype=np.float64)

    return render


@pytest.fixture(scope="module")
def anisotropic_table(mi):
    from brdfval.rendering.tabulate import tabulate_bsdf

    return tabulate_bsdf(mi.load_dict(ANISOTROPIC), name="m951_roughconductor01")


def test_rotation_matches_the_builtin_on_a_plane_turned_about_its_normal(mi, render_plane, rel_l1,
                                                                         anisotropic_table):
    """``rotation = r`` on a plain plane renders like the built-in anisotropic conductor on the
    plane turned by ``r`` about its normal (``to_world``): the rotation is counter-clockwise about
    the normal, as the shape's tangent turns. Turning it the other way, or not at all, is far.
    Relative L1 measured (32 x 32, llvm_ad_rgb, r = 35 / 120 degrees): 0.056 / 0.063 (the
    interpolation of the alpha 0.2 lobe on the grid); with -r 0.80 / 0.78, with 0 0.49 / 0.65."""
    import brdfval_mitsuba as bm

    for angle in (35.0, 120.0):
        reference = render_plane(ANISOTROPIC, angle=angle)
        assert reference.mean() > 0.1
        near = rel_l1(reference, render_plane(bm.utia_dict(anisotropic_table, rotation=angle)))
        assert near < 0.1, f"rotation {angle}: relative L1 {near:.3f} against the turned built-in"
        for wrong in (-angle, 0.0):
            far = rel_l1(reference, render_plane(bm.utia_dict(anisotropic_table, rotation=wrong)))
            assert far > 3 * near, f"rotation {wrong} is as close as {angle}: {far:.3f} vs {near:.3f}"
        # the same table unrotated on the turned plane: the identical image (the plugin sees only
        # the shading frame)
        on_plane = render_plane(bm.utia_dict(anisotropic_table), angle=angle)
        np.testing.assert_allclose(on_plane, render_plane(bm.utia_dict(anisotropic_table, rotation=angle)),
                                   rtol=1e-4, atol=1e-5)


def test_back_side_matches_the_builtin_one_sided_and_two_sided(mi, render_plane, rel_l1, anisotropic_table):
    """Seen and lit from below the plane: black one-sided (as the built-in), and with
    ``two_sided`` like Mitsuba's ``twosided`` wrapper of the built-in (relative L1 measured 0.033;
    0.056 with rotation 35 against the wrapper on the plane turned by 35 degrees)."""
    import brdfval_mitsuba as bm

    assert render_plane(ANISOTROPIC, below=True).max() == 0
    assert render_plane(bm.utia_dict(anisotropic_table), below=True).max() == 0
    reference = render_plane({"type": "twosided", "bsdf": ANISOTROPIC}, below=True)
    assert reference.mean() > 0.1
    two_sided = render_plane(bm.utia_dict(anisotropic_table, two_sided=True, rotation=35.0), below=True)
    twosided_turned = render_plane({"type": "twosided", "bsdf": ANISOTROPIC}, angle=35.0, below=True)
    turned = rel_l1(twosided_turned, two_sided)
    plain = rel_l1(reference, render_plane(bm.utia_dict(anisotropic_table, two_sided=True), below=True))
    assert turned < 0.1 and plain < 0.1
