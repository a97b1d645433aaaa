"""Evaluation of the ``utia`` BSDF against the database reader's lookup (real Mitsuba, llvm_ad_rgb)."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.continuation import continued_lookup
from brdfval.data.formats import write_brdf
from brdfval.data.lookup import evaluate_directions


def _dirs(theta_deg, phi_deg) -> np.ndarray:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)


def _eval(mi, bsdf, wi: np.ndarray, wo: np.ndarray, what: str = "eval"):
    import drjit as dr

    wi = np.atleast_2d(wi).astype(np.float32)
    wo = np.atleast_2d(wo).astype(np.float32)
    n = max(len(wi), len(wo))
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(np.broadcast_to(wi, (n, 3)).T.copy())
    wo_v = mi.Vector3f(np.broadcast_to(wo, (n, 3)).T.copy())
    ctx = mi.BSDFContext()
    if what == "eval":
        return np.array(bsdf.eval(ctx, si, wo_v)).reshape(3, -1).T
    if what == "pdf":
        return np.array(bsdf.pdf(ctx, si, wo_v)).ravel()
    value, pdf = bsdf.eval_pdf(ctx, si, wo_v)
    return np.array(value).reshape(3, -1).T, np.array(pdf).ravel()


def test_grid_nodes_equal_table(mi, random_table):
    """At the nodes the plugin returns the (non-reciprocal) table entry: wi indexes illumination."""
    import brdfval_mitsuba as bm

    bsdf = mi.load_dict(bm.utia_dict(random_table))
    rng = np.random.default_rng(5)
    pos = np.stack([rng.integers(0, 6, 4000), rng.integers(0, 48, 4000),
                    rng.integers(0, 6, 4000), rng.integers(0, 48, 4000)], axis=1)
    wi = _dirs(pos[:, 0] * 15.0, pos[:, 1] * 7.5)
    wo = _dirs(pos[:, 2] * 15.0, pos[:, 3] * 7.5)
    got = _eval(mi, bsdf, wi, wo) / wo[:, 2:3]
    expected = random_table.at(pos)
    # theta = 0 nodes: every azimuth is the same direction; the table's copies differ (random)
    keep = (pos[:, 0] > 0) & (pos[:, 2] > 0)
    np.testing.assert_allclose(got[keep], expected[keep], rtol=1e-4, atol=1e-5)


def test_transpose_swaps_illumination_and_view(mi, random_table):
    import brdfval_mitsuba as bm

    plain = mi.load_dict(bm.utia_dict(random_table))
    swapped = mi.load_dict(bm.utia_dict(random_table, transpose=True))
    rng = np.random.default_rng(9)
    wi = _dirs(rng.uniform(0, 80, 1000), rng.uniform(0, 360, 1000))
    wo = _dirs(rng.uniform(0, 80, 1000), rng.uniform(0, 360, 1000))
    np.testing.assert_allclose(_eval(mi, swapped, wi, wo) / wo[:, 2:3], _eval(mi, plain, wo, wi) / wi[:, 2:3],
                               rtol=1e-4, atol=1e-6)
    assert np.abs(_eval(mi, swapped, wi, wo) - _eval(mi, plain, wi, wo)).max() > 0.01


@pytest.mark.parametrize("grazing", ["hold", "extrapolate"])
def test_between_nodes_matches_numpy_lookup(mi, random_table, grazing):
    """Quadrilinear lookup and azimuth wrapping as brdfval.data.lookup; beyond 75 degrees the
    continuation (`continued_lookup`: the 75-degree row held, or the reader's extrapolation)."""
    import brdfval_mitsuba as bm

    table = random_table.replace(random_table.values - 0.3)  # negative values: the clamp shows
    bsdf = mi.load_dict(bm.utia_dict(table, grazing=grazing))
    rng = np.random.default_rng(7)
    n = 20000
    wi = _dirs(rng.uniform(0.5, 89.5, n), rng.uniform(0, 360, n))
    wo = _dirs(rng.uniform(0.5, 89.5, n), rng.uniform(0, 360, n))
    got = _eval(mi, bsdf, wi, wo)
    expected = continued_lookup(table, wi, wo, grazing) * wo[:, 2:3]
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=2e-5)
    inner = (np.degrees(np.arccos(wi[:, 2])) < 75) & (np.degrees(np.arccos(wo[:, 2])) < 75)
    reader = np.clip(evaluate_directions(table, wi, wo), 0.0, None) * wo[:, 2:3]
    np.testing.assert_allclose(got[inner], reader[inner], rtol=1e-4, atol=2e-5)
    assert (~inner).sum() > 1000 and (expected == 0).any()


def test_eval_pdf_agree_and_back_side(mi, aniso_table):
    import brdfval_mitsuba as bm

    bsdf = mi.load_dict(bm.utia_dict(aniso_table))
    rng = np.random.default_rng(2)
    wi = _dirs(rng.uniform(0, 85, 3000), rng.uniform(0, 360, 3000))
    wo = _dirs(rng.uniform(0, 85, 3000), rng.uniform(0, 360, 3000))
    value = _eval(mi, bsdf, wi, wo)
    pdf = _eval(mi, bsdf, wi, wo, "pdf")
    value2, pdf2 = _eval(mi, bsdf, wi, wo, "eval_pdf")
    np.testing.assert_allclose(value2, value, rtol=1e-6)
    np.testing.assert_allclose(pdf2, pdf, rtol=1e-6)
    nonzero = value.max(axis=1) > 0
    assert nonzero.mean() > 0.95  # zeros only where the (75, 90] extrapolation is negative
    np.testing.assert_array_equal(pdf > 0, nonzero)
    below = wo * [1, 1, -1]
    assert np.all(_eval(mi, bsdf, wi, below) == 0) and np.all(_eval(mi, bsdf, wi, below, "pdf") == 0)
    assert np.all(_eval(mi, bsdf, wi * [1, 1, -1], wo) == 0)
    two = mi.load_dict(bm.utia_dict(aniso_table, two_sided=True))
    np.testing.assert_allclose(_eval(mi, two, wi * [1, 1, -1], below), value, rtol=1e-6)


def test_rotation_and_scale(mi, aniso_table):
    """rotation = 4 azimuth steps equals the table rotated by 4 steps (SPEC rotation convention)."""
    import brdfval_mitsuba as bm

    rotated = mi.load_dict(bm.utia_dict(aniso_table, rotation=30.0, scale=2.5))
    reference = mi.load_dict(bm.utia_dict(aniso_table.rotated(4)))
    rng = np.random.default_rng(3)
    wi = _dirs(rng.uniform(0, 80, 2000), rng.uniform(0, 360, 2000))
    wo = _dirs(rng.uniform(0, 80, 2000), rng.uniform(0, 360, 2000))
    np.testing.assert_allclose(_eval(mi, rotated, wi, wo), 2.5 * _eval(mi, reference, wi, wo),
                               rtol=1e-4, atol=1e-6)


def test_filename_in_xml_and_dict(mi, aniso_table, tmp_path):
    """The same table from .bin, .exr (XML scene and load_dict) and the key registry."""
    import brdfval_mitsuba as bm

    write_brdf(aniso_table, tmp_path / "m900_aniso01.bin")
    write_brdf(aniso_table, tmp_path / "m900_aniso01.exr")
    (tmp_path / "scene.xml").write_text(
        '<scene version="3.0.0"><shape type="sphere" id="s"><bsdf type="utia">'
        '<string name="filename" value="m900_aniso01.exr"/><float name="rotation" value="15"/>'
        "</bsdf></shape></scene>"
    )
    scene = mi.load_file(str(tmp_path / "scene.xml"))
    from_xml = scene.shapes()[0].bsdf()
    bin_path = str(tmp_path / "m900_aniso01.bin")
    from_bin = mi.load_dict({"type": "utia", "filename": bin_path, "rotation": 15.0})
    key = bm.register_table(aniso_table, "aniso-test")
    from_key = mi.load_dict({"type": "utia", "table_key": key, "rotation": 15.0})
    reference = mi.load_dict(bm.utia_dict(aniso_table, rotation=15.0))
    rng = np.random.default_rng(4)
    wi = _dirs(rng.uniform(0, 80, 500), rng.uniform(0, 360, 500))
    wo = _dirs(rng.uniform(0, 80, 500), rng.uniform(0, 360, 500))
    expected = _eval(mi, reference, wi, wo)
    for bsdf in (from_xml, from_bin, from_key):
        np.testing.assert_allclose(_eval(mi, bsdf, wi, wo), expected, rtol=1e-3, atol=1e-6)
    assert "UTIABSDF" in str(from_xml) and "m900_two_highlight01" in str(reference)
    bm.unregister_table(key)
    with pytest.raises(Exception, match="no table registered under .aniso-test"):
        mi.load_dict({"type": "utia", "table_key": key})


def test_bad_properties_are_refused(mi, aniso_table):
    import brdfval_mitsuba as bm

    with pytest.raises(Exception, match="exactly one of"):
        mi.load_dict({"type": "utia"})
    with pytest.raises(Exception, match="248832"):
        mi.load_dict({"type": "utia", "values": mi.TensorXf(np.ones(10, dtype=np.float32))})
    with pytest.raises(Exception, match="sampling"):
        mi.load_dict(bm.utia_dict(aniso_table, sampling="uniform"))
    bad = np.ones((3, 6, 48, 6, 48), dtype=np.float32)
    bad[1, 2, 3, 4, 5] = np.nan
    with pytest.raises(Exception, match="1 non-finite"):
        mi.load_dict({"type": "utia", "values": mi.TensorXf(bad)})
    with pytest.raises(Exception, match="does not exist"):
        mi.load_dict({"type": "utia", "filename": "/nonexistent/m000_none.bin"})


def test_traverse_updates_rendering(mi, aniso_table):
    """Changing ``scale`` and ``values`` through traverse changes the image; kernels are reused."""
    import brdfval_mitsuba as bm
    import drjit as dr

    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "direct"},
        "sensor": {"type": "perspective", "fov": 35,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4], target=[0, 0, 0],
                                                              up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 24, "height": 24},
                   "sampler": {"type": "independent", "sample_count": 64}},
        "sphere": {"type": "sphere", "bsdf": bm.utia_dict(aniso_table)},
        "light": {"type": "directional", "direction": [0.3, -0.4, -1.0], "irradiance": 3.0},
    })
    base = np.array(mi.render(scene, seed=1))
    params = mi.traverse(scene)
    params["sphere.bsdf.scale"] = 2.0
    params.update()
    doubled = np.array(mi.render(scene, seed=1))
    np.testing.assert_allclose(doubled, 2.0 * base, rtol=1e-4, atol=1e-6)
    params["sphere.bsdf.values"] = params["sphere.bsdf.values"] * 0.25
    params["sphere.bsdf.scale"] = 3.0
    params.update()
    with dr.scoped_set_flag(dr.JitFlag.KernelHistory):
        quarter = np.array(mi.render(scene, seed=1))
        history = dr.kernel_history([dr.KernelType.JIT])
    np.testing.assert_allclose(quarter, 0.75 * base, rtol=1e-4, atol=1e-6)
    assert history and all(k["cache_hit"] for k in history), "a parameter change recompiled a kernel"


def test_scalar_variant_smoke(random_table, tmp_path, run_python):
    """scalar_rgb: the plugin loads, evaluates like the JIT variant, samples and renders."""
    path = tmp_path / "t.bin"
    write_brdf(random_table, path)
    code = (
        "import numpy as np\n"
        "from brdfval.mitsuba_env import import_mitsuba\n"
        "mi = import_mitsuba(); assert mi.variant() == 'scalar_rgb'\n"
        "import drjit as dr, brdfval_mitsuba\n"
        f"b = mi.load_dict({{'type': 'utia', 'filename': {str(path)!r}}})\n"
        "si = dr.zeros(mi.SurfaceInteraction3f); si.wi = dr.normalize(mi.Vector3f(0.3, 0.2, 0.9))\n"
        "wo = dr.normalize(mi.Vector3f(-0.2, 0.5, 0.7))\n"
        "v = b.eval(mi.BSDFContext(), si, wo)\n"
        "bs, w = b.sample(mi.BSDFContext(), si, 0.7, mi.Point2f(0.3, 0.6))\n"
        "v2, p2 = b.eval_pdf(mi.BSDFContext(), si, bs.wo)\n"
        "assert abs(p2 - bs.pdf) < 1e-5 * bs.pdf and bs.pdf > 0\n"
        "scene = mi.load_dict({'type': 'scene', 'integrator': {'type': 'path', 'max_depth': 2},\n"
        "    'sensor': {'type': 'perspective', 'film': {'type': 'hdrfilm', 'width': 4, 'height': 4},\n"
        "               'sampler': {'type': 'independent', 'sample_count': 1},\n"
        "               'to_world': mi.ScalarTransform4f().look_at([0, 0, 3], [0, 0, 0], [0, 1, 0])},\n"
        f"    'sphere': {{'type': 'sphere', 'bsdf': {{'type': 'utia', 'filename': {str(path)!r}}}}},\n"
        "    'env': {'type': 'constant'}})\n"
        "image = np.array(mi.render(scene))\n"
        "assert np.isfinite(image).all() and image[1:3, 1:3].mean() > 0\n"
        "print(v[0], v[1], v[2])\n"
    )
    out = run_python(code, variant="scalar_rgb", timeout=120)
    got = np.array([float(x) for x in out.stdout.split()[-3:]])
    wi = np.array([0.3, 0.2, 0.9]) / np.linalg.norm([0.3, 0.2, 0.9])
    wo = np.array([-0.2, 0.5, 0.7]) / np.linalg.norm([-0.2, 0.5, 0.7])
    expected = evaluate_directions(random_table, wi, wo)[0] * wo[2]
    np.testing.assert_allclose(got, expected, rtol=1e-4)


def test_several_bsdfs_in_one_scene(mi, aniso_table, iso_table):
    """Two utia instances and a built-in BSDF: Mitsuba dispatches through a symbolic vcall."""
    import brdfval_mitsuba as bm

    def render(objects: dict) -> np.ndarray:
        scene = {
            "type": "scene", "integrator": {"type": "path", "max_depth": 4},
            "sensor": {"type": "perspective", "fov": 40,
                       "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 6], target=[0, 0, 0],
                                                                  up=[0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": 32, "height": 16},
                       "sampler": {"type": "independent", "sample_count": 16}},
            "env": {"type": "constant", "radiance": 1.0},
        }
        scene.update(objects)
        return np.array(mi.render(mi.load_dict(scene), seed=3))

    left = {"type": "sphere", "center": [-1.2, 0, 0], "radius": 1.0, "bsdf": bm.utia_dict(aniso_table)}
    right = {"type": "sphere", "center": [1.2, 0, 0], "radius": 1.0,
             "bsdf": bm.utia_dict(iso_table, rotation=10.0)}
    floor = {"type": "rectangle", "bsdf": {"type": "diffuse"},
             "to_world": mi.ScalarTransform4f().translate([0, -1, 0]).rotate([1, 0, 0], -90).scale(5)}
    both = render({"left": left, "right": right, "floor": floor})
    assert np.isfinite(both).all() and both[:, 16:].mean() > 0.1
    # a second utia BSDF on a small sphere far behind the camera: same image as one BSDF alone
    hidden = {"type": "sphere", "center": [0, 0, 40], "radius": 0.5, "bsdf": bm.utia_dict(iso_table)}
    np.testing.assert_allclose(render({"left": left, "hidden": hidden}), render({"left": left}),
                               rtol=0.02, atol=0.02)


def test_gradients_of_scale_and_values(mi, aniso_table):
    """``scale`` and ``values`` are differentiable (prb): AD matches a finite difference.

    prb's gradient is its own Monte Carlo estimate, not the derivative of the primal render's
    samples: over seeds 1-5 it differed from the finite difference by up to 1.7 % (both
    sampling schemes the plugin has had) at 4 spp and 0.6 % at 64 spp, hence 64 spp for a 2 %
    tolerance.
    """
    import brdfval_mitsuba as bm
    import drjit as dr

    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "prb", "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 30,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4], target=[0, 0, 0],
                                                              up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 16, "height": 16},
                   "sampler": {"type": "independent", "sample_count": 64}},
        "sphere": {"type": "sphere", "bsdf": bm.utia_dict(aniso_table)},
        "env": {"type": "constant"},
    })
    params = mi.traverse(scene)

    def loss() -> float:
        return float(np.array(mi.render(scene, params, seed=1), dtype=np.float64).mean())

    base = loss()
    params["sphere.bsdf.scale"] = 1.1
    params.update()
    finite_difference = (loss() - base) / 0.1
    params["sphere.bsdf.scale"] = 1.0
    params.update()
    for key in ("sphere.bsdf.scale", "sphere.bsdf.values"):
        dr.enable_grad(params[key])
        params.update()
        value = dr.mean(mi.render(scene, params, seed=1), axis=None)
        dr.backward(value)
        grad = np.array(dr.grad(params[key])).ravel()
        dr.disable_grad(params[key])
        params.update()
        if key.endswith("scale"):
            assert grad[0] == pytest.approx(finite_difference, rel=0.02)
        else:  # loss is linear in the values: sum(grad * values) = loss
            values = np.array(params[key]).ravel()
            assert float(grad @ values) == pytest.approx(finite_difference, rel=0.02)
