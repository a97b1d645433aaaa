"""Image differences between a reference rendering and a candidate: PSNR, CIEDE2000 and FLIP.

The paper compares renderings by eye, with absolute difference images scaled 10x (Filip & Vavra
2014, Section 8, Figures 8 and 9); these numbers summarise the same comparison. All three judge the
images as displayed: the linear renderings are multiplied by one common ``exposure`` and clipped to
[0, 1], then

- PSNR is over every pixel and channel of the sRGB-encoded values (IEC 61966-2-1, through
  colour-science), with peak 1: ``10 log10(1 / MSE)``; identical images give ``inf``;
- CIEDE2000 is the mean over pixels of ``colour.delta_E(..., method="CIE 2000")`` between the CIE
  L*a*b* (D65) values of the linear sRGB pixels;
- FLIP is the mean of NVIDIA's LDR-FLIP error map (``flip_evaluator``) on the sRGB-encoded values.

These are image metrics; the PSNR of BRDF tables over the reciprocal samples (SPEC, Metrics) is in
`brdfval.experiments.metrics`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.errors import BRDFValueError

__all__ = [
    "display_srgb",
    "psnr",
    "image_psnr",
    "mean_ciede2000",
    "flip_error",
    "image_metrics",
]


def _pair(reference: ArrayLike, candidate: ArrayLike) -> tuple[NDArray, NDArray]:
    ref = np.asarray(reference, dtype=np.float64)
    cand = np.asarray(candidate, dtype=np.float64)
    if ref.shape != cand.shape:
        raise BRDFValueError(f"images differ in shape: reference {ref.shape}, candidate {cand.shape}")
    if ref.ndim != 3 or ref.shape[-1] != 3:
        raise BRDFValueError(f"images must be (height, width, 3) RGB arrays, got shape {ref.shape}")
    for label, image in (("reference", ref), ("candidate", cand)):
        if not np.isfinite(image).all():
            bad = int((~np.isfinite(image)).sum())
            raise BRDFValueError(f"the {label} image holds {bad} non-finite values")
    return ref, cand


def display_srgb(image: ArrayLike, exposure: float = 1.0) -> NDArray:
    """sRGB-encoded display values in [0, 1] (float) of a linear image scaled by ``exposure``."""
    import colour

    linear = np.clip(np.asarray(image, dtype=np.float64) * float(exposure), 0.0, 1.0)
    return np.asarray(colour.cctf_encoding(linear, function="sRGB"), dtype=np.float64)


def psnr(reference: ArrayLike, candidate: ArrayLike, peak: float = 1.0) -> float:
    """``10 log10(peak**2 / MSE)`` over all pixels and channels; ``inf`` for identical images."""
    ref, cand = _pair(reference, candidate)
    mse = float(np.mean((ref - cand) ** 2))
    if mse == 0.0:
        return math.inf
    return 10.0 * math.log10(float(peak) ** 2 / mse)


def image_psnr(reference: ArrayLike, candidate: ArrayLike, exposure: float = 1.0) -> float:
    """PSNR (dB, peak 1) of the sRGB-encoded display images of two linear renderings."""
    ref, cand = _pair(reference, candidate)
    return psnr(display_srgb(ref, exposure), display_srgb(cand, exposure), peak=1.0)


def _lab(linear: NDArray) -> NDArray:
    import colour

    srgb = colour.RGB_COLOURSPACES["sRGB"]
    xyz = colour.RGB_to_XYZ(linear, srgb, apply_cctf_decoding=False)
    return np.asarray(colour.XYZ_to_Lab(xyz, illuminant=srgb.whitepoint))


def mean_ciede2000(reference: ArrayLike, candidate: ArrayLike, exposure: float = 1.0) -> float:
    """Mean CIEDE2000 colour difference between the pixels of two linear sRGB renderings.

    The images are scaled by ``exposure`` and clipped to [0, 1] (as displayed), converted to CIE XYZ
    and to CIE L*a*b* under the sRGB white point (D65), and compared with ``colour.delta_E``
    (``method="CIE 2000"``).
    """
    import colour

    ref, cand = _pair(reference, candidate)
    scale = float(exposure)
    lab_ref = _lab(np.clip(ref * scale, 0.0, 1.0))
    lab_cand = _lab(np.clip(cand * scale, 0.0, 1.0))
    return float(np.mean(colour.delta_E(lab_ref, lab_cand, method="CIE 2000")))


def flip_error(reference: ArrayLike, candidate: ArrayLike, exposure: float = 1.0) -> float:
    """Mean LDR-FLIP error (``flip_evaluator``) of the sRGB-encoded display images; 0 when equal."""
    import flip_evaluator

    ref, cand = _pair(reference, candidate)
    ref_display = np.ascontiguousarray(display_srgb(ref, exposure), dtype=np.float32)
    cand_display = np.ascontiguousarray(display_srgb(cand, exposure), dtype=np.float32)
    _, mean_error, _ = flip_evaluator.evaluate(
        ref_display, cand_display, "LDR", inputsRGB=True, applyMagma=False, computeMeanError=True
    )
    return float(mean_error)


def image_metrics(reference: ArrayLike, candidate: ArrayLike, exposure: float = 1.0) -> dict[str, float]:
    """All three metrics of a candidate against the reference: ``psnr_db``, ``ciede2000``, ``flip``."""
    return {
        "psnr_db": image_psnr(reference, candidate, exposure),
        "ciede2000": mean_ciede2000(reference, candidate, exposure),
        "flip": flip_error(reference, candidate, exposure),
    }
