"""MERL ``.binary`` reader: real files written from an analytic isotropic BRDF, read back on the grid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfval.data.formats import read_brdf
from brdfval.data.formats.merl import (
    MERL_SCALE,
    MERL_SHAPE,
    half_diff_angles,
    merl_sample_angles,
    read_merl,
    write_merl,
)
from brdfval.data.grid import PHIS_DEG, THETAS_DEG
from brdfval.errors import BRDFFormatError

TINT = np.array([0.9, 0.6, 0.3])


def analytic(theta_h, theta_d, phi_d):
    """A smooth isotropic RGB BRDF of half/difference angles.

    phi_d matters only where it is defined (theta_h > 0 and theta_d > 0), as for a physical BRDF.
    """
    theta_h, theta_d, phi_d = np.broadcast_arrays(theta_h, theta_d, phi_d)
    lobe = 0.2 + 0.8 * np.exp(-((theta_h / 0.35) ** 2)) * (1.0 + 0.5 * np.cos(theta_d))
    lobe = lobe * (1.0 + 0.3 * np.sin(theta_h) ** 2 * np.sin(theta_d) ** 2 * np.cos(2.0 * phi_d))
    return TINT.reshape((3,) + (1,) * lobe.ndim) * lobe


def merl_values(missing_theta_d_from: int | None = None) -> np.ndarray:
    th, td, pd = merl_sample_angles()
    values = analytic(th[:, None, None], td[None, :, None], pd[None, None, :])
    assert values.shape == MERL_SHAPE
    if missing_theta_d_from is not None:
        values[:, :, missing_theta_d_from:, :] = -1.0
    return values


@pytest.fixture(scope="module")
def merl_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("merl") / "analytic.binary"
    write_merl(merl_values(), path)
    return path


def node_angles():
    return np.meshgrid(np.radians(THETAS_DEG), np.radians(PHIS_DEG), np.radians(THETAS_DEG),
                       np.radians(PHIS_DEG), indexing="ij")


def test_half_diff_angles_hand_computed():
    r = np.radians
    # i = (45, 0), v = (45, 90): h = (1, 1, 2)/sqrt(6), theta_h = acos(sqrt(2/3)); theta_d = 30, phi_d = -90
    th, ph, td, pd = np.degrees(half_diff_angles(r(45), 0.0, r(45), r(90)))
    assert th == pytest.approx(math.degrees(math.acos(math.sqrt(2 / 3))))
    assert (ph, td, pd) == (pytest.approx(45), pytest.approx(30), pytest.approx(-90))
    # i = (60, 90), v = normal: h halfway, theta_h = theta_d = 30, phi_h = 90, phi_d = 0
    th, ph, td, pd = np.degrees(half_diff_angles(r(60), r(90), 0.0, 0.0))
    assert (th, ph, td, pd) == (pytest.approx(30), pytest.approx(90), pytest.approx(30), pytest.approx(0))
    # retro-reflection: h = i, theta_d = 0
    th, ph, td, _ = np.degrees(half_diff_angles(r(30), r(10), r(30), r(10)))
    assert (th, ph, td) == (pytest.approx(30), pytest.approx(10), pytest.approx(0, abs=1e-6))
    # mirror pair: h = normal, theta_d = theta_i
    th, _, td, _ = np.degrees(half_diff_angles(r(45), 0.0, r(45), r(180)))
    assert th == pytest.approx(0, abs=1e-6) and td == pytest.approx(45)


def test_file_layout_is_byte_exact(tmp_path):
    values = np.zeros(MERL_SHAPE)
    values[2, 10, 20, 30] = 1.66 / 1500 * 7.0
    path = write_merl(values, tmp_path / "one.binary")
    data = path.read_bytes()
    assert np.frombuffer(data[:12], "<i4").tolist() == [90, 90, 180]
    flat = np.frombuffer(data[12:], "<f8")
    assert flat.size == 3 * 90 * 90 * 180
    assert flat[2 * 90 * 90 * 180 + 10 * 90 * 180 + 20 * 180 + 30] == pytest.approx(7.0)
    assert np.count_nonzero(flat) == 1


def independent_half_diff(ti, pi, tv, pv):
    """theta_h, theta_d, phi_d from the half-vector frame's basis vectors (not by rotating i)."""
    wi = np.stack([np.sin(ti) * np.cos(pi), np.sin(ti) * np.sin(pi), np.cos(ti)], -1)
    wv = np.stack([np.sin(tv) * np.cos(pv), np.sin(tv) * np.sin(pv), np.cos(tv)], -1)
    h = wi + wv
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    th = np.arccos(np.clip(h[..., 2], -1, 1))
    ph = np.arctan2(h[..., 1], h[..., 0])
    e1 = np.stack([np.cos(ph) * np.cos(th), np.sin(ph) * np.cos(th), -np.sin(th)], -1)
    e2 = np.stack([-np.sin(ph), np.cos(ph), np.zeros_like(ph)], -1)
    td = np.arccos(np.clip((wi * h).sum(-1), -1, 1))
    pd = np.arctan2((wi * e2).sum(-1), (wi * e1).sum(-1))
    return th, td, pd


def test_linear_lookup_matches_the_analytic_brdf(merl_file):
    table = read_brdf(merl_file)
    assert table.name == "analytic" and table.metadata["format"] == "MERL"
    assert table.metadata["merl_missing_values"] == 0
    th, td, pd = independent_half_diff(*node_angles())
    expected = analytic(th, td, pd)
    np.testing.assert_allclose(table.values, expected, rtol=2e-3)
    # an isotropic, reciprocal BRDF: the table is reciprocal and rotation-invariant
    assert table.reciprocity_error < 1e-9
    np.testing.assert_allclose(table.rotated(5).values, table.values, atol=1e-12)
    assert table.theta0_error < 1e-12


def reference_bin(theta_in, phi_in, theta_out, phi_out):
    """The MERL reference reader's bins, one sample at a time (math module, scalar)."""
    def direction(t, p):
        return (math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t))

    def rotate(v, axis, angle):
        c, s = math.cos(angle), math.sin(angle)
        dot = sum(a * b for a, b in zip(axis, v, strict=True))
        cross = (axis[1] * v[2] - axis[2] * v[1], axis[2] * v[0] - axis[0] * v[2],
                 axis[0] * v[1] - axis[1] * v[0])
        return tuple(v[k] * c + axis[k] * dot * (1 - c) + cross[k] * s for k in range(3))

    wi, wo = direction(theta_in, phi_in), direction(theta_out, phi_out)
    h = tuple(a + b for a, b in zip(wi, wo, strict=True))
    n = math.sqrt(sum(x * x for x in h))
    h = tuple(x / n for x in h)
    theta_h = math.acos(max(-1.0, min(1.0, h[2])))
    phi_h = math.atan2(h[1], h[0])
    d = rotate(rotate(wi, (0, 0, 1), -phi_h), (0, 1, 0), -theta_h)
    theta_d = math.acos(max(-1.0, min(1.0, d[2])))
    phi_d = math.atan2(d[1], d[0])
    eps = 1e-9
    ih = 0 if theta_h <= 0 else min(89, int(math.sqrt(math.degrees(theta_h) * 90) + eps))
    id_ = max(0, min(89, int(math.degrees(theta_d) + eps)))
    if phi_d < 0:
        phi_d += math.pi
    ip = max(0, min(179, int(math.degrees(phi_d) + eps)))
    return ih, id_, ip


def reference_bins(*angles):
    """Acceptable bins: phi_d within rounding of 0 or 180 degrees may land in bin 0 or 179."""
    ih, id_, ip = reference_bin(*angles)
    return [(ih, id_, p) for p in ({0, 179} if ip in (0, 179) else {ip})]


def test_nearest_lookup_is_the_reference_bin(merl_file):
    table = read_merl(merl_file, lookup="nearest", name="n")
    values = merl_values()
    rng = np.random.default_rng(7)
    nodes = rng.integers(0, [6, 48, 6, 48], size=(1500, 4))
    nodes = np.vstack([nodes, [[3, 0, 3, 24], [3, 0, 3, 12], [4, 12, 0, 0], [2, 5, 2, 5]]])
    for ti, pi, tv, pv in nodes:
        bins = reference_bins(*np.radians([THETAS_DEG[ti], PHIS_DEG[pi], THETAS_DEG[tv], PHIS_DEG[pv]]))
        got = table.values[:, ti, pi, tv, pv]
        assert any(np.allclose(got, values[:, ih, id_, ip], rtol=1e-12, atol=0) for ih, id_, ip in bins), (
            f"node {(ti, pi, tv, pv)}: {got} is not the value of reference bin {bins[0]}"
        )
    # hand-computed: i = (45, 0), v = (45, 90) -> theta_h 35.26 (u_h = 56.3), theta_d 30, phi_d -90 + 180
    assert reference_bin(*np.radians([45, 0, 45, 90])) == (56, 30, 90)
    np.testing.assert_allclose(table.values[:, 3, 0, 3, 12], values[:, 56, 30, 90], rtol=1e-12)
    # nearest and linear agree to the bin size
    linear = read_merl(merl_file)
    np.testing.assert_allclose(table.values, linear.values, rtol=0.1)
    assert not np.allclose(table.values, linear.values, rtol=1e-6)


def test_missing_values_become_zero_and_are_counted(tmp_path):
    path = write_merl(merl_values(missing_theta_d_from=60), tmp_path / "holes.binary")
    with pytest.warns(RuntimeWarning, match="missing MERL"):
        table = read_merl(path, lookup="nearest")
    _, td, _ = independent_half_diff(*node_angles())
    holes = np.degrees(td) >= 60 - 1e-9
    assert holes.any()
    assert table.metadata["merl_missing_values"] == 3 * int(holes.sum())
    assert np.all(table.values[:, holes] == 0) and np.all(table.values[:, ~holes] > 0)
    # linear: a node just below the holes uses its valid neighbours only
    with pytest.warns(RuntimeWarning):
        linear = read_merl(path)
    assert np.all(linear.values[:, ~holes] > 0)


def test_scale_factors_are_applied(tmp_path):
    raw = np.ones(MERL_SHAPE)
    path = tmp_path / "flat.binary"
    path.write_bytes(np.array([90, 90, 180], "<i4").tobytes() + raw.astype("<f8").tobytes())
    table = read_merl(path)
    np.testing.assert_allclose(table.values.reshape(3, -1).mean(axis=1), MERL_SCALE, rtol=1e-12)
    np.testing.assert_allclose(MERL_SCALE, [1 / 1500, 1.15 / 1500, 1.66 / 1500])


def test_bad_merl_files_have_clear_errors(tmp_path, merl_file):
    good = merl_file.read_bytes()
    cases = {
        "short.binary": (good[:-8], "truncated"),
        "long.binary": (good + b"\0" * 8, "too long"),
        "dims.binary": (np.array([90, 90, 90], "<i4").tobytes() + good[12:], r"dimensions \(90, 90, 90\)"),
        "tiny.binary": (b"\x01\x02", "only 2 bytes"),
        "png.binary": (b"\x89PNG\r\n\x1a\n" + b"\0" * 64, "PNG"),
    }
    nan = bytearray(good)
    nan[12 + 8 * 5:12 + 8 * 6] = np.array([np.nan]).tobytes()
    cases["nan.binary"] = (bytes(nan), "NaN or infinite")
    for name, (data, message) in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(BRDFFormatError, match=message) as info:
            read_brdf(tmp_path / name)
        assert name in str(info.value)
