"""The bundled scenes: loading from XML (file parameter and in-memory BSDF), shading frames, and real
llvm renders with the highlight where the geometry puts it and the anisotropy axis visible."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.formats import write_brdf
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.mitsuba_env import import_mitsuba
from brdfval.rendering.render import render_brdf
from brdfval.rendering.scenes import SCENE_NAMES, SCENES_DIR, load_scene, scene_path

SHARP = {"type": "roughconductor", "distribution": "ggx", "alpha": 0.04}


def glossy_table(alpha_s: float = 0.12, alpha_t: float = 0.5, name: str = "m900_aniso01") -> BRDFTable:
    """A diffuse base plus a half-vector lobe, narrow along the tangent s and wide along t."""

    def fn(ti, pi, tv, pv):
        wi = np.stack([np.sin(ti) * np.cos(pi), np.sin(ti) * np.sin(pi), np.cos(ti)], -1)
        wv = np.stack([np.sin(tv) * np.cos(pv), np.sin(tv) * np.sin(pv), np.cos(tv)], -1)
        h = wi + wv
        h /= np.linalg.norm(h, axis=-1, keepdims=True)
        lobe = 4.0 * np.exp(-((h[..., 0] / alpha_s) ** 2) - (h[..., 1] / alpha_t) ** 2)
        return np.stack([0.05 + lobe, 0.04 + lobe, 0.03 + lobe], -1)

    return BRDFTable.from_function(fn, name=name)


def mirror_pixel(center_cam: np.ndarray, light_at, radius_fn, fov_deg: float, size: tuple[int, int]):
    """Pixel (row, col) of the mirror point found by brute force over surface points.

    ``radius_fn(u, v) -> (points, normals)``; ``light_at(p)`` gives the unit direction to the light.
    """
    u, v = np.meshgrid(np.linspace(0, 1, 801), np.linspace(0, 1, 801))
    p, n = radius_fn(u.ravel(), v.ravel())
    to_cam = center_cam - p
    to_cam /= np.linalg.norm(to_cam, axis=1, keepdims=True)
    h = to_cam + light_at(p)
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    k = int(np.argmax(np.sum(h * n, axis=1)))
    q = p[k] - center_cam  # camera looks along -z, up +y
    t = np.tan(np.radians(fov_deg) / 2)
    height, width = size
    scale = min(height, width) / 2
    col = width / 2 + scale * (q[0] / -q[2]) / t
    row = height / 2 - scale * (q[1] / -q[2]) / t
    return row, col


def bright_centroid(image: np.ndarray, level: float = 0.5) -> tuple[float, float]:
    lum = image.mean(axis=-1)
    mask = lum >= level * lum.max()
    rows, cols = np.nonzero(mask)
    w = lum[mask]
    return float(np.average(rows, weights=w)), float(np.average(cols, weights=w))


def test_scene_files_exist_and_resolve():
    for name in SCENE_NAMES:
        assert scene_path(name) == SCENES_DIR / f"{name}.xml"
    with pytest.raises(BRDFValueError, match="neither a bundled scene"):
        scene_path("teapot")


def test_xml_loads_with_brdf_parameter(tmp_path):
    """mi.load_file(path, brdf=FILE) after `import brdfval_mitsuba`, with resolution/spp params."""
    mi = import_mitsuba()
    import brdfval_mitsuba  # noqa: F401

    path = write_brdf(glossy_table(), tmp_path / "m.bin")
    for name in SCENE_NAMES:
        scene = mi.load_file(str(scene_path(name)), brdf=str(path), width="24", height="16", spp="4")
        assert tuple(scene.sensors()[0].film().crop_size()) == (24, 16)
        assert scene.sensors()[0].sampler().sample_count() == 4
        assert str(scene.shapes()[0].bsdf()).startswith("UTIABSDF[table='m'")
        image = np.array(mi.render(scene, seed=0))
        assert image.shape == (16, 24, 3) and image.max() > 0


def test_in_memory_bsdf_replaces_the_material_of_the_same_xml():
    mi = import_mitsuba()
    scene = load_scene("sphere", SHARP, width=20, height=10, spp=2, env=0.5)
    bsdf = scene.shapes()[0].bsdf()
    assert "RoughConductor" in str(bsdf)
    assert tuple(scene.sensors()[0].film().crop_size()) == (20, 10)
    assert scene.sensors()[0].sampler().sample_count() == 2
    # the utia node of the XML is never built, so its default file need not exist
    assert len(scene.shapes()) == 1 and len(scene.emitters()) == 2
    assert isinstance(bsdf, mi.BSDF)


def test_scene_without_material_is_refused(tmp_path):
    xml = tmp_path / "plain.xml"
    xml.write_text('<scene version="3.0.0"><shape type="sphere"><bsdf type="diffuse"/></shape></scene>')
    with pytest.raises(BRDFValueError, match="no BSDF with id='material'"):
        load_scene(xml, SHARP)
    broken = tmp_path / "broken.xml"
    broken.write_text("<scene version='3.0.0'><shape type='sphere'>")
    with pytest.raises(BRDFValueError, match="broken.xml could not be parsed"):
        load_scene(broken, SHARP)


def _frame_at(scene_name: str, origin, direction):
    mi = import_mitsuba()
    scene = load_scene(scene_name, {"type": "diffuse"}, width=8, height=8, spp=1)
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*origin), mi.Vector3f(*(float(x) for x in d))))
    return (np.array(si.sh_frame.s).ravel(), np.array(si.sh_frame.t).ravel(), np.array(si.sh_frame.n).ravel())


def test_shading_frames_follow_the_spec():
    # sphere, pole up: s along the latitude circle (horizontal), t along the meridian (up)
    s, t, n = _frame_at("sphere", (0.3, 0.4, 4.2), (0, 0, -1))
    assert abs(s[1]) < 1e-6 and abs(np.dot(s, n)) < 1e-6
    assert t[1] > 0.8
    # cylinder along x: s circumferential (in the y-z plane), t the axis
    s, t, n = _frame_at("cylinder", (0.7, 0.2, 4.5), (0, 0, -1))
    assert abs(s[0]) < 1e-6
    assert np.allclose(np.abs(t), [1, 0, 0], atol=1e-6)


def test_sphere_highlight_where_the_light_puts_it():
    size = (48, 48)
    image = render_brdf(SHARP, "sphere", spp=16, width=size[1], height=size[0], seed=1)
    assert image.shape == (48, 48, 3) and image.min() >= 0
    assert image[24, 24].sum() > 0 and image[0, 0].sum() == 0  # lit sphere, hidden background

    def sphere(u, v):
        theta, phi = np.pi * v, 2 * np.pi * u
        n = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], 1)
        return n, n

    to_light = np.array([-0.5, 0.5, 1.0]) / np.linalg.norm([0.5, 0.5, 1.0])
    row, col = mirror_pixel(np.array([0, 0, 4.2]), lambda p: to_light, sphere, 30.0, size)
    got = bright_centroid(image)
    assert row < 24 and col < 24  # upper left, towards the light
    assert abs(got[0] - row) < 2.0 and abs(got[1] - col) < 2.0, (got, (row, col))


def test_cylinder_highlight_just_above_the_middle():
    size = (40, 64)
    image = render_brdf(SHARP, "cylinder", spp=16, width=size[1], height=size[0], seed=1)
    assert image.shape == (40, 64, 3)
    light = np.array([0.0, 1.5, 4.5])

    def cylinder(u, v):
        a = 2 * np.pi * v
        x = (u - 0.5) * 4
        n = np.stack([np.zeros_like(a), np.sin(a), np.cos(a)], 1)
        p = n * 0.8
        p[:, 0] = x
        return p, n

    def to_light(p):
        d = light - p
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    row, col = mirror_pixel(np.array([0, 0, 4.5]), to_light, cylinder, 28.0, size)
    got = bright_centroid(image)
    assert row < 20 and abs(col - 32) < 1
    assert abs(got[0] - row) < 1.5 and abs(got[1] - col) < 2.0, (got, (row, col))


def test_sky_sphere_renders_lit_from_the_same_side():
    image = render_brdf(SHARP, "sphere_sky", spp=16, width=48, height=48, seed=1)
    assert image[0, 0].sum() == 0 and image[24, 24].sum() > 0
    row, col = bright_centroid(image)
    assert abs(row - 18.3) < 2.5 and abs(col - 18.3) < 2.5  # the sun sits where sphere.xml's light is


def _elongation(image: np.ndarray) -> float:
    """Vertical over horizontal extent of the highlight (second moments of the bright pixels)."""
    lum = image.mean(axis=-1)
    mask = lum >= 0.5 * lum.max()
    rows, cols = np.nonzero(mask)
    return float(np.std(rows) / max(np.std(cols), 1e-9))


def test_anisotropy_axis_visible_on_the_sphere():
    """A lobe narrow along s (horizontal latitude circles) makes a tall highlight; turned 90 degrees
    (rotated by 12 azimuth steps) the highlight lies down."""
    table = glossy_table()
    tall = render_brdf(table, "sphere", spp=32, width=48, height=48, seed=2)
    wide = render_brdf(table.rotated(12), "sphere", spp=32, width=48, height=48, seed=2)
    assert tall.max() > 0 and wide.max() > 0
    assert _elongation(tall) > 1.5
    assert _elongation(wide) < 1 / 1.5


def test_anisotropy_axis_visible_on_the_cylinder():
    """Narrow along s (around the cylinder): a long highlight along the axis; narrow along the axis
    (rotated by 90 degrees): a short one."""
    table = glossy_table()
    along = render_brdf(table, "cylinder", spp=32, width=64, height=40, seed=2)
    across = render_brdf(table.rotated(12), "cylinder", spp=32, width=64, height=40, seed=2)
    assert _elongation(along) < 0.2
    assert _elongation(across) > 5 * _elongation(along)


def test_load_scene_and_render_keep_the_variant_the_user_set(run_python):
    """A user who set ``llvm_ad_mono`` (or spectral) gets scenes and renders in it: `load_scene`
    and `render_brdf` used `import_mitsuba()`, which on its first call switched to the project's
    variant silently. Without a variant set, the project's choice is still made."""
    code = (
        "import mitsuba as mi\n"
        "mi.set_variant('llvm_ad_mono')\n"
        "from brdfval.rendering.scenes import load_scene\n"
        "from brdfval.rendering.render import render_brdf\n"
        "scene = load_scene('sphere', {'type': 'diffuse'}, width=8, height=8, spp=1)\n"
        "print(mi.variant(), isinstance(scene, mi.Scene))\n"
        "image = render_brdf({'type': 'diffuse'}, 'sphere', spp=1, width=8, height=8)\n"
        "print(mi.variant(), image.shape)\n"
    )
    out = run_python(code)
    # (Mitsuba's log lines share stdout and may leave colour codes before a line)
    assert "llvm_ad_mono True" in out.stdout and "llvm_ad_mono (8, 8, 1)" in out.stdout, out.stdout
    code = ("from brdfval.rendering.scenes import load_scene\n"
            "from brdfval.mitsuba_env import variant_report\n"
            "import mitsuba as mi\n"
            "load_scene('sphere', {'type': 'diffuse'}, width=8, height=8, spp=1)\n"
            "print(mi.variant() == variant_report().variant)\n")
    assert run_python(code).stdout.strip().endswith("True")
