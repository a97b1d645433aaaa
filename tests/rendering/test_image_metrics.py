"""Image metrics against hand-computed values: PSNR, CIEDE2000, FLIP."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfval.errors import BRDFValueError
from brdfval.rendering.image_metrics import (
    display_srgb,
    flip_error,
    image_metrics,
    image_psnr,
    mean_ciede2000,
    psnr,
)


def test_psnr_of_a_known_difference():
    a = np.zeros((4, 5, 3))
    b = np.full((4, 5, 3), 0.1)  # MSE 0.01 -> 20 dB at peak 1
    assert psnr(a, b) == pytest.approx(20.0, abs=1e-9)
    assert psnr(a, b, peak=2.0) == pytest.approx(20.0 + 20 * math.log10(2.0), abs=1e-9)
    c = a.copy()
    c[0, 0, 0] = 1.0  # one error of 1 among 60 values: 10 log10(60)
    assert psnr(a, c) == pytest.approx(10 * math.log10(60.0), abs=1e-9)


def test_identical_images_give_infinite_psnr():
    a = np.random.default_rng(0).random((3, 3, 3))
    assert psnr(a, a) == math.inf
    assert image_psnr(a, a, exposure=0.5) == math.inf


def test_display_srgb_uses_the_srgb_curve_and_exposure():
    linear = np.array([[[0.0, 1.0, 0.0031308]]])
    assert display_srgb(linear) == pytest.approx(np.array([[[0.0, 1.0, 12.92 * 0.0031308]]]), abs=1e-6)
    # 0.2140411 is sRGB 0.5; exposure 2 maps linear 0.107 there; values beyond 1 are clipped
    assert display_srgb(np.full((1, 1, 3), 0.10702055), exposure=2.0) == pytest.approx(0.5, abs=1e-5)
    assert display_srgb(np.full((1, 1, 3), 7.0)) == pytest.approx(1.0)


def test_image_psnr_is_on_display_values():
    ref = np.zeros((2, 2, 3))
    cand = ref.copy()
    cand[0] = 1.0  # half the pixels white: MSE 0.5 -> 10 log10(2) dB
    assert image_psnr(ref, cand) == pytest.approx(10 * math.log10(2.0), abs=1e-9)
    # sRGB 0.5 against black: MSE 0.25 -> 6.02 dB
    grey = np.full((2, 2, 3), 0.21404114)
    assert image_psnr(ref, grey) == pytest.approx(10 * math.log10(4.0), abs=1e-4)


def test_ciede2000_black_against_white_is_100():
    black = np.zeros((2, 2, 3))
    white = np.ones((2, 2, 3))
    assert mean_ciede2000(black, white) == pytest.approx(100.0, abs=1e-3)
    half = black.copy()
    half[0] = 1.0  # half the pixels differ by 100, half by 0
    assert mean_ciede2000(black, half) == pytest.approx(50.0, abs=1e-3)
    assert mean_ciede2000(white, white) == 0.0
    # exposure brings a dim image to white: 0.25 * 4 = 1
    assert mean_ciede2000(black, np.full((2, 2, 3), 0.25), exposure=4.0) == pytest.approx(100.0, abs=1e-3)


def test_ciede2000_sees_hue_where_luminance_is_equal():
    grey = np.full((4, 4, 3), 0.2)
    tinted = grey * np.array([1.1, 0.97, 1.0])
    assert 0.5 < mean_ciede2000(grey, tinted) < 10.0


def test_flip_zero_for_identical_and_growing_with_the_error():
    rng = np.random.default_rng(3)
    ref = rng.random((32, 32, 3)) * 0.5
    assert flip_error(ref, ref) == 0.0
    small = flip_error(ref, ref * 1.05)
    large = flip_error(ref, ref * 1.5)
    assert 0.0 < small < large
    assert flip_error(np.zeros((16, 16, 3)), np.ones((16, 16, 3))) > 0.5


def test_image_metrics_bundle_and_errors():
    ref = np.full((8, 8, 3), 0.3)
    m = image_metrics(ref, ref)
    assert m == {"psnr_db": math.inf, "ciede2000": 0.0, "flip": 0.0}
    with pytest.raises(BRDFValueError, match="differ in shape"):
        psnr(ref, ref[:4])
    with pytest.raises(BRDFValueError, match=r"\(height, width, 3\)"):
        psnr(ref[..., 0], ref[..., 0])
    bad = ref.copy()
    bad[1, 1, 1] = np.nan
    with pytest.raises(BRDFValueError, match="candidate image holds 1 non-finite"):
        image_psnr(ref, bad)
