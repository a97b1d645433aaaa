"""RGL-EPFL ``.bsdf`` reader: the real measured files, evaluated on the grid through Mitsuba."""

from __future__ import annotations

import functools
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

from brdfval.data.formats import read_brdf
from brdfval.data.formats.rgl import TENSOR_MAGIC, grid_directions, read_rgl, tabulate_bsdf
from brdfval.data.grid import PHIS_DEG, THETAS_DEG
from brdfval.errors import BRDFFormatError
from brdfval.mitsuba_env import import_mitsuba


@functools.lru_cache(maxsize=4)
def _read_cached(path):
    return read_brdf(path)


@pytest.fixture
def paper_white(rgl_dir):
    return _read_cached(rgl_dir / "paper_white_rgb.bsdf")


def mitsuba_eval_at_nodes(path, nodes):
    """Mitsuba's own eval of the file at grid nodes, built independently with drjit's sphdir."""
    mi = import_mitsuba()
    import drjit as dr

    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    ti, pi, tv, pv = (np.radians(a).astype(np.float32) for a in (
        THETAS_DEG[nodes[:, 0]], PHIS_DEG[nodes[:, 1]], THETAS_DEG[nodes[:, 2]], PHIS_DEG[nodes[:, 3]]))
    si = dr.zeros(mi.SurfaceInteraction3f, len(nodes))
    wi = dr.sphdir(mi.Float(ti), mi.Float(pi))
    # the pole as (+0, +0, 1): sphdir's signed zeros would give Mitsuba azimuth 180 there
    pole = mi.Bool(nodes[:, 0] == 0)
    si.wi = dr.select(pole, mi.Vector3f(0, 0, 1), wi)
    wo = dr.sphdir(mi.Float(tv), mi.Float(pv))
    value = bsdf.eval(mi.BSDFContext(), si, wo) / mi.Frame3f.cos_theta(wo)
    return np.asarray(value, dtype=np.float64).reshape(3, -1)


def test_table_equals_mitsubas_own_eval_at_the_nodes(rgl_dir, paper_white):
    rng = np.random.default_rng(3)
    nodes = rng.integers(0, [6, 48, 6, 48], size=(600, 4))
    nodes = np.vstack([nodes, [[0, 0, 0, 0], [0, 17, 3, 5], [5, 47, 5, 23], [2, 0, 2, 24]]])
    expected = mitsuba_eval_at_nodes(rgl_dir / "paper_white_rgb.bsdf", nodes)
    got = paper_white.values[:, nodes[:, 0], nodes[:, 1], nodes[:, 2], nodes[:, 3]]
    # equal up to the float32 rounding of the directions (largest near the mirror peaks)
    np.testing.assert_allclose(got, expected, rtol=5e-3, atol=1e-6)
    assert np.median(np.abs(got / expected - 1)) < 1e-5
    assert paper_white.metadata["description"].startswith("White A4 paper")


def test_values_are_plausible(rgl_dir, paper_white):
    felt = read_rgl(rgl_dir / "acrylic_felt_green_rgb.bsdf")
    assert felt.negative_count == 0 and paper_white.negative_count == 0
    # white paper: nearly neutral, albedo-like pi * B of 0.7 to 1 near normal incidence
    white = paper_white.values[:, 0, 0, 0, 0]
    assert np.all(0.7 < np.pi * white) and np.all(np.pi * white < 1.1)
    mean = paper_white.values.reshape(3, -1).mean(axis=1)
    assert mean.max() / mean.min() < 1.3
    # green felt: green above red and blue, and darker than paper
    r, g, b = felt.values.reshape(3, -1).mean(axis=1)
    assert g > 1.5 * r and g > 3 * b
    assert felt.luminance.mean() < 0.5 * paper_white.luminance.mean()
    # theta = 0 is one direction: its 48 azimuth copies are equal
    assert paper_white.theta0_error == 0.0
    # isotropic tensors: rotating the specimen about the normal changes nothing (off the normal,
    # where the file's own data varies with the view azimuth)
    rotated = paper_white.rotated(7).values
    np.testing.assert_allclose(rotated[:, 1:], paper_white.values[:, 1:], rtol=1e-2)


def test_azimuth_convention_follows_spec():
    """An anisotropic built-in BSDF: alpha_u is Mitsuba's tangent (x), phi = atan2(y, x) of SPEC."""
    mi = import_mitsuba()
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.05, "alpha_v": 0.4})
    table = tabulate_bsdf(bsdf, name="aniso")
    v = table.luminance
    # mirror direction of (theta, phi) is (theta, phi + 180): the peak of each incident row lies at
    # phi + 180, and in the narrow (x-z) plane at the mirror elevation
    for ti, pi in [(3, 0), (2, 24), (4, 0), (3, 12), (2, 30), (5, 7)]:
        tv, pv = np.unravel_index(np.argmax(v[ti, pi]), v[ti, pi].shape)
        assert pv == (pi + 24) % 48
        if pi in (0, 24):
            assert tv == ti
    # light in the x-z plane (phi 0): a view azimuth step tilts h along y, where the lobe is wide;
    # light in the y-z plane (phi 90): the same step tilts h along x, where it is narrow
    along_y = v[3, 0, 3, 25] / v[3, 0, 3, 24]
    along_x = v[3, 12, 3, 37] / v[3, 12, 3, 36]
    assert along_y > 0.5 and along_x < 0.3 * along_y
    # directions are SPEC's: (sin t cos p, sin t sin p, cos t), row 48 * ti + pi
    d = grid_directions()
    np.testing.assert_allclose(d[48 * 2 + 12], [0.5 * np.cos(np.pi / 2), 0.5, np.cos(np.radians(30))],
                               atol=1e-12)
    assert np.all(d[:48] == [0.0, 0.0, 1.0])


def test_scalar_variant_gives_the_same_table(rgl_dir, paper_white, tmp_path):
    out = tmp_path / "scalar.npy"
    code = (
        "import sys, numpy as np\n"
        "from brdfval.data.formats.rgl import read_rgl\n"
        "t = read_rgl(sys.argv[1], progress=False)\n"
        "assert t.metadata['mitsuba_variant'] == 'scalar_rgb', t.metadata\n"
        "np.save(sys.argv[2], t.values)\n"
    )
    env = dict(os.environ, BRDFVAL_VARIANT="scalar_rgb")
    subprocess.run([sys.executable, "-c", code, str(rgl_dir / "paper_white_rgb.bsdf"), str(out)],
                   check=True, env=env, timeout=300)
    np.testing.assert_allclose(np.load(out), paper_white.values, rtol=1e-4)


def tensor_file(fields: dict[str, np.ndarray]) -> bytes:
    """A Mitsuba tensor file holding float32 fields (header, then 8-byte aligned data)."""
    header = TENSOR_MAGIC + bytes([1, 0]) + struct.pack("<I", len(fields))
    entries = [(name.encode(), np.asarray(a, np.float32)) for name, a in fields.items()]
    size = len(header) + sum(2 + len(n) + 2 + 1 + 8 + 8 * a.ndim for n, a in entries)
    offset, blobs, table = (size + 7) // 8 * 8, [], b""
    for name, a in entries:
        table += struct.pack("<H", len(name)) + name + struct.pack("<HBQ", a.ndim, 10, offset)
        table += struct.pack(f"<{a.ndim}Q", *a.shape)
        blobs.append(a.tobytes() + b"\0" * (-a.nbytes % 8))
        offset += a.nbytes + (-a.nbytes % 8)
    body = header + table
    return body + b"\0" * ((size + 7) // 8 * 8 - len(body)) + b"".join(blobs)


def test_bad_files_have_clear_errors(tmp_path, rgl_dir):
    good = (rgl_dir / "paper_white_rgb.bsdf").read_bytes()
    cases = {
        "png.bsdf": (b"\x89PNG\r\n\x1a\n" + b"\0" * 64, "is a PNG file"),
        "text.bsdf": (b"hello world, not a tensor", "no 'tensor_file' magic"),
        "cut_header.bsdf": (good[:60], "field table ends early"),
        "cut_data.bsdf": (good[:300_000], "truncated: field 'vndf' needs bytes"),
        "empty.bsdf": (b"", "no 'tensor_file' magic"),
        "other_tensor.bsdf": (tensor_file({"foo": np.ones(4)}), "not a measured BSDF"),
    }
    for name, (data, message) in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(BRDFFormatError, match=message) as info:
            read_brdf(tmp_path / name)
        assert name in str(info.value)
    # a tensor with all the fields but nonsense shapes: Mitsuba's own refusal, named and wrapped
    fields = {k: np.ones(2) for k in ("theta_i", "phi_i", "ndf", "sigma", "vndf", "luminance", "rgb")}
    (tmp_path / "shapes.bsdf").write_bytes(tensor_file(fields))
    with pytest.raises(BRDFFormatError, match="shapes.bsdf: .*Mitsuba") :
        read_brdf(tmp_path / "shapes.bsdf")


def test_reading_keeps_a_spectral_callers_variant_and_gives_the_rgb_table(rgl_dir, paper_white, tmp_path):
    """``measured`` is tabulated in an RGB variant; a caller in ``llvm_ad_spectral`` gets the same
    table as in RGB and is left in ``llvm_ad_spectral`` (the reader once switched it for good)."""
    code = (
        "import sys, numpy as np\n"
        "import mitsuba as mi\n"
        "mi.set_variant('llvm_ad_spectral')\n"
        "from brdfval.mitsuba_env import import_mitsuba\n"
        "assert import_mitsuba().variant() == 'llvm_ad_spectral'\n"
        "from brdfval.data.formats.rgl import read_rgl\n"
        "table = read_rgl(sys.argv[1], progress=False)\n"
        "np.save(sys.argv[2], table.values)\n"
        "print('variant after', mi.variant())\n"
    )
    target = tmp_path / "values.npy"
    out = subprocess.run([sys.executable, "-c", code, str(rgl_dir / "paper_white_rgb.bsdf"), str(target)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "variant after llvm_ad_spectral" in out.stdout, out.stdout
    np.testing.assert_array_equal(np.load(target), paper_white.values)
