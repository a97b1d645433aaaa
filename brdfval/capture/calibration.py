"""From recorded frames to BRDF values: dark subtraction, HDR merge, white reference, drift, cosines.

Section 3 of the paper: HDR from about five combinations of light intensity and exposure,
radiometric calibration before each measurement, compensation of the illuminated-area
foreshortening. Here, for bracket ``b`` (intensity ``I_b``, exposure ``e_b``) with ROI mean
``m_b`` and dark mean ``d_b`` (light off, same exposure):

``x = sum_b w_b (m_b - d_b) / (I_b e_b) / sum_b w_b``, ``w_b = I_b e_b`` for brackets without a
saturated pixel (none left: the shortest bracket, flagged).

The white standard (Lambertian, reflectance ``rho``) measured at geometry ``(theta_i, theta_v)``
gives the instrument constant ``K = x_white / (rho / pi * cos theta_i * cos theta_v)``; ``K(t)``
is interpolated linearly in time between the white references (start and end of the run and of
each resumed segment), which corrects a slow light drift. A sample's BRDF is then
``x / (K(t) cos theta_i cos theta_v)`` at the directions actually reached (irradiance
foreshortening ``cos theta_i``; the ROI encloses the specimen, whose projected area goes as
``cos theta_v``). Units: per steradian (1/sr), absolute relative to the white standard.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.errors import BRDFValueError

__all__ = ["hdr_merge", "Calibration", "UNITS"]

UNITS = "1/sr (BRDF relative to a Lambertian white standard of the given reflectance)"


def hdr_merge(
    means: ArrayLike, saturated: ArrayLike, dark: ArrayLike, brackets: ArrayLike
) -> tuple[NDArray, NDArray]:
    """Merge bracketed ROI means into signal per unit intensity and exposure (vectorised).

    Parameters
    ----------
    means, saturated, dark
        ``(..., B, 3)`` ROI means, saturated-pixel fractions and dark means per bracket.
    brackets
        ``(B, 2)`` intensity and exposure.

    Returns
    -------
    value
        ``(..., 3)`` merged signal.
    clipped
        ``(..., 3)`` bool: every bracket was saturated (the shortest one was used).
    """
    m = np.asarray(means, dtype=np.float64)
    sat = np.asarray(saturated, dtype=np.float64) > 0
    br = np.asarray(brackets, dtype=np.float64)
    scale = (br[:, 0] * br[:, 1])[:, None]  # (B, 1)
    x = (m - np.asarray(dark, dtype=np.float64)) / scale
    w = np.where(sat, 0.0, scale)
    total = w.sum(axis=-2)
    clipped = total <= 0
    merged = (w * x).sum(axis=-2) / np.where(clipped, 1.0, total)
    shortest = int(np.argmin(scale[:, 0]))
    return np.where(clipped, x[..., shortest, :], merged), clipped


class Calibration:
    """Dark levels and the time-dependent instrument constant from a run's reference records.

    Parameters
    ----------
    darks
        ``dark`` journal records (``frames``: ``(B, 3)`` means with the light off).
    whites
        ``white`` journal records (``frames``, ``saturated``, ``t_model``, ``directions``).
    brackets
        ``(B, 2)`` intensity and exposure.
    white_reflectance
        Reflectance of the white standard.
    """

    def __init__(
        self,
        darks: list[dict[str, Any]],
        whites: list[dict[str, Any]],
        brackets: ArrayLike,
        white_reflectance: float = 0.99,
    ) -> None:
        if not darks or not whites:
            raise BRDFValueError("calibration needs at least one dark and one white reference")
        self.brackets = np.asarray(brackets, dtype=np.float64)
        self.dark = np.mean([r["frames"] for r in darks], axis=0)  # (B, 3)
        x, clipped = hdr_merge(
            [r["frames"] for r in whites], [r["saturated"] for r in whites], self.dark, self.brackets
        )
        if clipped.any():
            raise BRDFValueError("the white reference saturated in every bracket; shorten the exposures")
        d = np.radians(np.array([r["direction"] for r in whites], dtype=np.float64))
        geometry = white_reflectance / np.pi * np.cos(d[:, 0]) * np.cos(d[:, 2])
        k = x / geometry[:, None]
        t = np.array([r["t_model"] for r in whites], dtype=np.float64)
        order = np.argsort(t, kind="stable")
        self.t, self.k = t[order], k[order]

    def constant(self, t: ArrayLike) -> NDArray:
        """``K(t)`` ``(n, 3)``: linear in time between white references, constant beyond them."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        return np.stack([np.interp(t, self.t, self.k[:, c]) for c in range(3)], axis=-1)

    def brdf(
        self, frames: ArrayLike, saturated: ArrayLike, directions_deg: ArrayLike, t: ArrayLike
    ) -> tuple[NDArray, NDArray]:
        """BRDF values ``(n, 3)`` in `UNITS` and the all-brackets-saturated flags."""
        x, clipped = hdr_merge(frames, saturated, self.dark, self.brackets)
        d = np.radians(np.asarray(directions_deg, dtype=np.float64).reshape(-1, 4))
        cosines = np.cos(d[:, 0]) * np.cos(d[:, 2])
        return x.reshape(-1, 3) / (self.constant(t) * cosines[:, None]), clipped.reshape(-1, 3)
