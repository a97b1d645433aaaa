"""Bad input as a plugin user gives it: one clear error naming the parameter and the value.

Mitsuba hands the plugin whatever the scene says: a dictionary may give ``"rotation": "abc"``
or ``"two_sided": "false"`` (a string), an XML ``<string>`` where a ``<float>`` was meant, a
NaN or a list through ``mi.traverse``. Each must be refused at load or update time with a
`BRDFValueError` naming the parameter (not a bare ``float()`` or drjit message, not a silent
``bool("false") == True``, not a NaN image later).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.errors import BRDFValueError


def _dirs(theta_deg, phi_deg) -> np.ndarray:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)


def _eval(mi, bsdf, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    import drjit as dr

    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = mi.Vector3f(wi.T)
    si.sh_frame = mi.Frame3f(mi.Vector3f(1, 0, 0), mi.Vector3f(0, 1, 0), mi.Vector3f(0, 0, 1))
    return np.array(bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(wo.T))).T


@pytest.mark.parametrize("key, value", [("rotation", "abc"), ("scale", "x"), ("defensive", "0.2x"),
                                        ("max_albedo", "one")])
def test_a_number_given_as_text_that_is_not_one_names_the_parameter(mi, aniso_table, key, value):
    import brdfval_mitsuba as bm

    with pytest.raises(Exception, match=f"'{key}' must be a number, got '{value}'"):
        mi.load_dict(bm.utia_dict(aniso_table, **{key: value}))


def test_a_number_given_as_text_is_read(mi, aniso_table):
    import brdfval_mitsuba as bm

    rng = np.random.default_rng(0)
    wi, wo = _dirs(rng.uniform(0, 70, 200), rng.uniform(0, 360, 200)), _dirs(rng.uniform(0, 70, 200),
                                                                            rng.uniform(0, 360, 200))
    as_text = mi.load_dict(bm.utia_dict(aniso_table, rotation="30", scale="2"))
    as_number = mi.load_dict(bm.utia_dict(aniso_table, rotation=30.0, scale=2.0))
    np.testing.assert_allclose(_eval(mi, as_text, wi, wo), _eval(mi, as_number, wi, wo), rtol=1e-6)


@pytest.mark.parametrize("key, value", [("rotation", float("nan")), ("rotation", float("inf")),
                                        ("scale", float("nan")), ("scale", float("inf")),
                                        ("scale", -1.0)])
def test_non_finite_rotation_or_scale_and_negative_scale_are_refused_at_load(mi, aniso_table, key, value):
    import brdfval_mitsuba as bm

    with pytest.raises(Exception, match=f"utia BSDF: '{key}' must be a"):
        mi.load_dict(bm.utia_dict(aniso_table, **{key: value}))


def test_boolean_options_given_as_text(mi, aniso_table, tmp_path):
    """``"false"`` is false (``bool("false")`` would be true), in a dictionary and in XML."""
    import brdfval_mitsuba as bm

    rng = np.random.default_rng(1)
    below = [1, 1, -1]
    wi, wo = _dirs(rng.uniform(0, 70, 300), rng.uniform(0, 360, 300)) * below, _dirs(
        rng.uniform(0, 70, 300), rng.uniform(0, 360, 300)) * below
    for text, lit in (("false", False), ("False", False), ("0", False), ("true", True), ("1", True)):
        bsdf = mi.load_dict(bm.utia_dict(aniso_table, two_sided=text))
        assert (_eval(mi, bsdf, wi, wo).max() > 0) == lit, text
    key = bm.register_table(aniso_table)
    (tmp_path / "m.xml").write_text(
        f'<bsdf version="3.0.0" type="utia"><string name="table_key" value="{key}"/>'
        '<string name="two_sided" value="false"/></bsdf>')
    bsdf = mi.load_file(str(tmp_path / "m.xml"))
    assert _eval(mi, bsdf, wi, wo).max() == 0
    bm.unregister_table(key)
    with pytest.raises(Exception, match="'transpose' must be true or false, got 'maybe'"):
        mi.load_dict(bm.utia_dict(aniso_table, transpose="maybe"))


@pytest.mark.parametrize("key, value, match", [
    ("rotation", float("nan"), "'rotation' must be a finite number"),
    ("rotation", float("inf"), "'rotation' must be a finite number"),
    ("scale", float("nan"), "'scale' must be a finite number"),
    ("scale", -2.0, "'scale' must be a finite number >= 0"),
    ("rotation", [10.0, 20.0], "'rotation' must be one number, got 2"),
])
def test_update_refuses_bad_rotation_and_scale(mi, aniso_table, key, value, match):
    import brdfval_mitsuba as bm

    bsdf = mi.load_dict(bm.utia_dict(aniso_table))
    params = mi.traverse(bsdf)
    params[key] = value
    with pytest.raises(BRDFValueError, match=match):
        params.update()
    params[key] = 1.0  # a good value makes the BSDF usable again
    params.update()
    wi, wo = _dirs(np.full(4, 30.0), np.arange(4) * 90.0), _dirs(np.full(4, 40.0), np.arange(4) * 45.0)
    assert np.isfinite(_eval(mi, bsdf, wi, wo)).all()


@pytest.mark.parametrize("shape", [(6, 3, 48, 6, 48), (3, 6, 48, 6, 47), (248832, 1), (2,)])
def test_table_bitmap_refuses_other_shapes(mi, shape):
    import brdfval_mitsuba as bm

    with pytest.raises(BRDFValueError, match=r"must be \(3, 6, 48, 6, 48\) or flat"):
        bm.table_bitmap(np.ones(shape))


def test_complex_or_text_values_are_refused_not_cast(mi, aniso_table):
    import brdfval_mitsuba as bm

    values = aniso_table.values.astype(complex)
    for make in (bm.table_bitmap, bm.utia_dict, bm.register_table):
        with pytest.raises(BRDFValueError, match="real numbers, got complex"):
            make(values)
    bsdf = mi.load_dict(bm.utia_dict(aniso_table))
    params = mi.traverse(bsdf)
    with pytest.raises(BRDFValueError, match="real numbers, got complex"):
        bm.utia_bsdf.table_values(values, mi)
    assert "values" in params


def test_scalar_variant_rotation_and_scale_are_updatable(aniso_table, tmp_path, run_python):
    """scalar_rgb: ``params["rotation"] = 30`` works as in the JIT variants (a float is no
    nanobind object that Mitsuba's `SceneParameters` could assign in place)."""
    from brdfval.data.formats import write_brdf

    path = tmp_path / "m900_aniso01.bin"
    write_brdf(aniso_table, path)
    code = (
        "import numpy as np\n"
        "from brdfval.mitsuba_env import import_mitsuba\n"
        "mi = import_mitsuba(); assert mi.variant() == 'scalar_rgb'\n"
        "import drjit as dr, brdfval_mitsuba\n"
        f"b = mi.load_dict({{'type': 'utia', 'filename': {str(path)!r}}})\n"
        f"r = mi.load_dict({{'type': 'utia', 'filename': {str(path)!r}, 'rotation': 30.0, 'scale': 2.0}})\n"
        "si = dr.zeros(mi.SurfaceInteraction3f); si.wi = dr.normalize(mi.Vector3f(0.3, 0.2, 0.9))\n"
        "wo = dr.normalize(mi.Vector3f(-0.4, 0.1, 0.7))\n"
        "p = mi.traverse(b)\n"
        "p['rotation'] = 30.0\n"
        "p['scale'] = 2.0\n"
        "p.update()\n"
        "got, want = b.eval(mi.BSDFContext(), si, wo), r.eval(mi.BSDFContext(), si, wo)\n"
        "print(float(p['rotation'][0]), got[0], want[0], got[2], want[2])\n"
        "p['rotation'] = float('nan')\n"
        "try:\n"
        "    p.update()\n"
        "except ValueError as e:\n"
        "    print('refused', e)\n"
    )
    out = run_python(code, variant="scalar_rgb", timeout=180)
    first, refused = out.stdout.strip().splitlines()[-2:]
    rotation, got_r, want_r, got_b, want_b = (float(x) for x in first.split())
    assert rotation == 30.0
    assert want_r > 0 and got_r == pytest.approx(want_r, rel=1e-6)
    assert got_b == pytest.approx(want_b, rel=1e-6)
    assert refused.startswith("refused") and "'rotation' must be a finite number" in refused


def test_values_gradient_in_a_spectral_variant_is_refused_at_update(aniso_table, tmp_path, run_python):
    """``values`` is documented as not differentiable in spectral variants; enabling its gradient
    is refused at ``params.update()`` naming the parameter and the variant, instead of Mitsuba's
    integrator failing later with "not attached to the AD graph"."""
    from brdfval.data.formats import write_brdf

    path = tmp_path / "m900_aniso01.bin"
    write_brdf(aniso_table, path)
    code = (
        "from brdfval.mitsuba_env import import_mitsuba\n"
        "mi = import_mitsuba(); assert mi.variant() == 'llvm_ad_spectral'\n"
        "import drjit as dr, brdfval_mitsuba\n"
        f"b = mi.load_dict({{'type': 'utia', 'filename': {str(path)!r}}})\n"
        "p = mi.traverse(b)\n"
        "dr.enable_grad(p['rotation']); p.update(); dr.disable_grad(p['rotation']); p.update()\n"
        "dr.enable_grad(p['values'])\n"
        "try:\n"
        "    p.update()\n"
        "except ValueError as e:\n"
        "    print('refused', e)\n"
    )
    out = run_python(code, variant="llvm_ad_spectral", timeout=180)
    last = out.stdout.strip().splitlines()[-1]
    assert "refused" in last and "'values' is not differentiable" in last and "llvm_ad_spectral" in last


def test_utia_dict_loads_after_a_variant_switch(iso_table, run_python):
    """After ``mi.set_variant(other)`` an entry made by `utia_dict` loads without calling
    ``register()`` by hand (it was Mitsuba's 'Plugin "utia" not found!')."""
    code = (
        "import numpy as np\n"
        "from brdfval.mitsuba_env import import_mitsuba\n"
        "mi = import_mitsuba('llvm_ad_rgb')\n"
        "import brdfval_mitsuba as bm\n"
        "values = np.full((3, 6, 48, 6, 48), 0.1)\n"
        "mi.load_dict(bm.utia_dict(values))\n"
        "mi.set_variant('llvm_ad_mono')\n"
        "print(mi.load_dict(bm.utia_dict(values)))\n"
    )
    out = run_python(code, timeout=180)
    assert "variant='llvm_ad_mono'" in out.stdout


def test_a_missing_table_file_names_where_it_was_looked_for(mi, aniso_table, tmp_path):
    """A relative ``filename`` is resolved against the scene's folder: when it is not there the
    error names the file and the folders searched (it named the bare file only)."""
    from brdfval.data.formats import write_brdf

    write_brdf(aniso_table, tmp_path / "m900_aniso01.bin")  # beside, not in, the scene's folder
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "m.xml").write_text('<bsdf version="3.0.0" type="utia">'
                                  '<string name="filename" value="m900_aniso01.bin"/></bsdf>')
    with pytest.raises(Exception, match=r"m900_aniso01.bin: does not exist \(looked in the working "
                                        rf"directory and \[.*'{scenes}'"):
        mi.load_file(str(scenes / "m.xml"))
    (scenes / "m900_aniso01.bin").write_bytes((tmp_path / "m900_aniso01.bin").read_bytes())
    assert "UTIABSDF" in str(mi.load_file(str(scenes / "m.xml")))


@pytest.mark.parametrize("variant", ["llvm_ad_rgb", "scalar_rgb"])
def test_a_refused_update_changes_nothing(aniso_table, variant, run_python, tmp_path):
    """After a refused ``params.update()`` the BSDF renders as before and ``params`` shows the
    accepted values again (the traversal had already written the refused ones into the BSDF: a
    NaN ``scale`` rendered NaN until the user set a good one)."""
    path = tmp_path / "table.npy"
    np.save(path, aniso_table.values)
    out = run_python(
        "import numpy as np, drjit as dr, mitsuba as mi\n"
        f"mi.set_variant({variant!r})\n"
        "import brdfval_mitsuba as bm\n"
        "from brdfval.data.table import BRDFTable\n"
        f"table = BRDFTable(np.load({str(path)!r}), name='t')\n"
        "bsdf = mi.load_dict(bm.utia_dict(table, rotation=20.0, scale=0.5))\n"
        "si = dr.zeros(mi.SurfaceInteraction3f)\n"
        "si.wi = mi.Vector3f(0.3, 0.2, 0.93)\n"
        "si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))\n"
        "wo = mi.Vector3f(-0.4, 0.1, 0.91)\n"
        "def value():\n"
        "    return np.array(bsdf.eval(mi.BSDFContext(), si, wo)).ravel()\n"
        "before = value()\n"
        "params = mi.traverse(bsdf)\n"
        "for key, bad in (('scale', float('nan')), ('rotation', float('inf')),\n"
        "                 ('values', mi.TensorXf(np.full((3, 6, 48, 6, 48), np.nan, np.float32)))):\n"
        "    params[key] = bad\n"
        "    try:\n"
        "        params.update()\n"
        "    except Exception as e:\n"
        "        print('refused', key, type(e).__name__)\n"
        "    assert np.array_equal(value(), before), (key, value(), before)\n"
        "first = lambda key: float(np.ravel(params[key])[0])\n"
        "print('scale', first('scale'), 'rotation', first('rotation'),\n"
        "      'values', tuple(params['values'].shape))\n"
        "params['scale'] = 1.0\n"
        "params.update()\n"
        "assert np.allclose(value(), 2 * before, rtol=1e-5)\n"
        "print('ok')\n")
    lines = out.stdout.strip().splitlines()
    assert lines[-5:-2] == ["refused scale BRDFValueError", "refused rotation BRDFValueError",
                            "refused values BRDFValueError"]
    assert lines[-2] == "scale 0.5 rotation 20.0 values (3, 6, 48, 6, 48)"
    assert lines[-1] == "ok"
