"""What the simulated camera sees: the specimen and a white standard, lit by a drifting lamp.

This is the simulator's only camera and light physics, behind a small interface (`CameraPhysics`):
`~CameraPhysics.radiance` (noise-free ROI signal per unit light level and second of exposure at
given axis positions), `~CameraPhysics.light_drift` (relative lamp output at a time), the
white-standard reflectance, and `~CameraPhysics.frame` (one exposure as the camera reads it).
The emulated controllers and the clock know nothing of it.

The parts are those of the virtual gonioreflectometer that measures the built-in database
(`brdfval.databases.instrument`, Filip & Vavra 2014, Section 3): the LED's photon irradiance
(12,000 lux at 1.1 m, scaled to the rig's light arm by the inverse square law), the camera's
optics and sensor (electrons per unit radiance, full well, read noise, dark current, offset,
quantisation, per-pixel saturation of a textured spot: `~brdfval.databases.instrument.Camera`),
the spot's pixel count (`~brdfval.databases.instrument.SpotGeometry`), the white standard
(`~brdfval.databases.instrument.WhiteStandard`) and the light's random fluctuation
(`~brdfval.databases.instrument.LightSource.fluctuation_at`). What is the capture rig's own:
the linear lamp drift (``drift_per_hour``, chosen per simulator), the arms' forbidden zone (a
pair inside it is shadowed: 10 % of the light) and the framing: the sample ROI encloses the
specimen, which fills ``cos(theta_v)`` of it (its projected area) against a dark background, so
the ROI mean is ``bias + dark current + f cos(theta_i) cos(theta_v) * electrons per radiance *
level * drift(t) * exposure`` (the convention `brdfval.capture.calibration` inverts). A
Lambertian white tile beside the specimen fills the second ROI the same way.

A frame is the two ROIs in `FRAME_PIXELS` bins of their sensor pixels, in units of the full well
(full scale 1.0): a bin reads the ROI's mean, except one bin per saturated sensor pixel (all of
them when more saturate), which reads full scale, the remaining bins keeping the ROI's mean. The
run sees a bracket with a saturated pixel as the databases' HDR merge does (a spot counts as
saturated from half an expected pixel at full well). Noise is seeded by the setting and by how
many frames of that setting were taken in a row, so a sample measured twice (for example after a
resume) reads the same.
"""

from __future__ import annotations

import dataclasses
import zlib

import numpy as np
from numpy.typing import NDArray

from brdfval.capture.camera import ROI
from brdfval.capture.rig import Rig, separation_deg
from brdfval.data.lookup import evaluate
from brdfval.data.table import BRDFTable
from brdfval.databases.instrument import InstrumentSettings, WhiteStandard
from brdfval.databases.measure import DEFAULT_SETTINGS

__all__ = ["CameraPhysics", "WHITE_REFLECTANCE", "DEFAULT_ROIS", "FRAME_PIXELS", "TEXTURE_CONTRAST"]

#: Reflectance of the simulated white standard (the virtual instrument's; BRDF = 0.99 / pi).
WHITE_REFLECTANCE = WhiteStandard().reflectance
#: Bins per ROI row of a simulated frame.
FRAME_PIXELS = 32
#: Row 0 of a frame is the specimen, row 1 the white standard.
DEFAULT_ROIS = {"sample": ROI(0, 1, 0, FRAME_PIXELS), "white": ROI(1, 2, 0, FRAME_PIXELS)}
#: Log-normal spread of the pixel values of a specimen without its own figure (the database
#: measurement's default, `brdfval.databases.measure`), and of the white tile.
TEXTURE_CONTRAST = 0.2
_WHITE_TEXTURE_CONTRAST = 0.02
#: The fluctuation's realisation spans this long (held beyond): longer than any plan.
_FLUCTUATION_SPAN_S = 72 * 3600.0


class CameraPhysics:
    """The specimen and white standard as the camera sees them (see the module notes).

    Parameters
    ----------
    material
        The specimen (values taken as BRDF in 1/sr).
    rig
        Kinematics (axis positions to directions), arm lengths, forbidden zone.
    seed
        Noise seed.
    drift_per_hour
        Relative loss of light output per hour (linear in time); ``0``: a steady lamp.
    settings
        The virtual instrument (camera, light, spot, white standard); the built-in database's
        by default.
    noise
        ``False``: expected values (no shot, read or quantisation noise, no light fluctuation).
    light_fluctuation
        Relative standard deviation of the lamp's random fluctuation around its drift
        (`~brdfval.databases.instrument.LightSource.fluctuation_at`). Default: the instrument's
        (``settings.light.fluctuation``) for a drifting lamp, none for a steady one
        (``drift_per_hour=0``, whose frames then do not depend on when they are taken).
    texture_contrast
        Log-normal spread of the specimen's pixel values; default its model's
        ``texture_contrast`` when the table carries one, else `TEXTURE_CONTRAST`. ``0``: a
        uniform specimen (its spot saturates only when its mean does).
    read_noise, full_well, dark_level, dark_current
        Overrides of the camera's read noise (electrons), full well (electrons), offset
        (electrons) and dark current (electrons per second).
    """

    full_scale = 1.0

    def __init__(
        self,
        material: BRDFTable,
        rig: Rig,
        seed: int = 0,
        drift_per_hour: float = 0.01,
        settings: InstrumentSettings = DEFAULT_SETTINGS,
        noise: bool = True,
        light_fluctuation: float | None = None,
        texture_contrast: float | None = None,
        read_noise: float | None = None,
        full_well: float | None = None,
        dark_level: float | None = None,
        dark_current: float | None = None,
    ) -> None:
        overrides = {"read_noise_e": read_noise, "full_well_e": full_well, "bias_e": dark_level,
                     "dark_current_e_s": dark_current}
        camera = dataclasses.replace(settings.camera, **{k: float(v) for k, v in overrides.items()
                                                          if v is not None})
        self.settings = dataclasses.replace(settings, camera=camera)
        self.material, self.rig, self.seed = material, rig, int(seed)
        self.drift_per_hour = float(drift_per_hour)
        self.noise = bool(noise)
        if texture_contrast is None:
            params = material.metadata.get("params")
            texture_contrast = params.get("texture_contrast") if isinstance(params, dict) else None
        self.texture_contrast = float(TEXTURE_CONTRAST if texture_contrast is None else texture_contrast)
        self.white_reflectance = self.settings.white.reflectance
        # electrons per pixel and second per unit f cos(theta_i) at full light, at the rig's arm
        inverse_square = (self.settings.light.distance_m / rig.light_distance_m) ** 2
        self._electrons = self.settings.electrons_per_radiance() * inverse_square
        self._roi_pixels = float(self.settings.geometry.pixels_in_spot(camera, 1.0))
        self.rois = dict(DEFAULT_ROIS)
        self._spd = np.array([a.steps_per_degree for a in rig.axes])
        self._min = np.array([a.min_deg for a in rig.axes])
        self._cache: dict[tuple[int, ...], tuple[NDArray, float]] = {}
        self._last_setting: tuple | None = None
        self._repeat = 0
        self._fluctuation_grid = np.linspace(0.0, _FLUCTUATION_SPAN_S, 8193)
        if light_fluctuation is None:
            light_fluctuation = self.settings.light.fluctuation if self.drift_per_hour != 0.0 else 0.0
        self.light_fluctuation = float(light_fluctuation)
        if self.noise and self.light_fluctuation > 0.0:
            lamp = dataclasses.replace(self.settings.light, fluctuation=self.light_fluctuation)
            rng = np.random.default_rng([self.seed, 0x11647])
            self._fluctuation = lamp.fluctuation_at(self._fluctuation_grid, rng, _FLUCTUATION_SPAN_S)
        else:
            self._fluctuation = np.zeros_like(self._fluctuation_grid)

    def _steps(self, positions_deg: NDArray) -> tuple[int, ...]:
        return tuple(int(s) for s in np.rint((np.asarray(positions_deg) - self._min) * self._spd))

    def light_drift(self, t_s: float) -> float:
        """Lamp output at virtual time ``t_s`` relative to its output at time 0: the linear drift
        and the light's random fluctuation."""
        u = float(np.interp(float(t_s), self._fluctuation_grid, self._fluctuation))
        return 1.0 - self.drift_per_hour * float(t_s) / 3600.0 + u

    def _lit(self, positions_deg: NDArray) -> tuple[NDArray, float]:
        """``(2, 3)`` electrons per pixel and second per unit level (specimen, white) and the
        view cosine at axis positions ``(4,)`` (cached per microstep position)."""
        key = self._steps(positions_deg)
        if key not in self._cache:
            pos = np.asarray(positions_deg, dtype=np.float64)
            d = self.rig.directions(pos[None])[0]
            ti, pi, tv, pv = np.radians(d)
            brdf = np.maximum(evaluate(self.material, ti, pi, tv, pv).reshape(3), 0.0)
            sep = float(separation_deg(d[0], pos[2], d[2]))
            shadow = 0.1 if sep < self.rig.min_separation_deg - 0.01 else 1.0
            irradiance = max(np.cos(ti), 0.0) * self._electrons
            white = np.full(3, self.white_reflectance / np.pi)
            self._cache[key] = (np.stack([brdf * shadow, white]) * irradiance, max(float(np.cos(tv)), 0.0))
        return self._cache[key]

    def _lit_path(self, path: NDArray) -> tuple[NDArray, NDArray]:
        """`_lit` at axis positions ``(m, 4)`` at once (the positions an exposure passes; not
        cached): ``(m, 2, 3)`` and the view cosines ``(m,)``."""
        d = self.rig.directions(path)
        ti, pi, tv, pv = np.radians(d).T
        brdf = np.maximum(evaluate(self.material, ti, pi, tv, pv).reshape(-1, 3), 0.0)
        sep = separation_deg(d[:, 0], path[:, 2], d[:, 2])
        shadow = np.where(sep < self.rig.min_separation_deg - 0.01, 0.1, 1.0)
        irradiance = np.maximum(np.cos(ti), 0.0)[:, None] * self._electrons  # (m, 3) or (m, 1)
        white = np.broadcast_to(self.white_reflectance / np.pi, brdf.shape)
        lit = np.stack([brdf * shadow[:, None], white], axis=1) * irradiance[:, None, :]
        return lit, np.maximum(np.cos(tv), 0.0)

    def radiance(self, positions_deg: NDArray) -> NDArray:
        """Noise-free ROI signal ``(2, 3)`` (specimen, white; full scale 1.0, dark level left out)
        per unit level and second of exposure at axis positions ``(4,)``."""
        lit, cos_view = self._lit(positions_deg)
        return lit * cos_view / self.settings.camera.full_well_e

    def frame(self, positions_deg: NDArray, level: float, exposure_s: float, t_s: float) -> NDArray:
        """One exposure ``(2, FRAME_PIXELS, 3)`` (row 0 specimen, row 1 white; full scale 1.0).

        ``positions_deg``: the axis positions ``(4,)``, or ``(m, 4)`` the positions the axes
        passed during the exposure (a capture on the fly), whose signal is averaged: the spot's
        electrons are the mean over them of its radiance times its projected area (smear).
        Consecutive frames of one setting (an averaged reference) get fresh noise; the k-th frame
        of a setting always reads the same, so a resumed run sees what an uninterrupted one saw.
        """
        cam = self.settings.camera
        path = np.asarray(positions_deg, dtype=np.float64).reshape(-1, 4)
        steps = self._steps(path[0])
        setting = (steps, round(level, 6), round(exposure_s, 9))
        if len(path) > 1:
            setting += (self._steps(path[-1]),)
        self._repeat = self._repeat + 1 if setting == self._last_setting else 0
        self._last_setting = setting
        rng = (np.random.default_rng([self.seed, zlib.crc32(repr((*setting, self._repeat)).encode())])
               if self.noise else None)
        lit, cos_view = self._lit(path[0])
        if len(path) > 1:
            lits, cosines = self._lit_path(path)
            cos_view = float(cosines.mean())
            lit = (lits * cosines[:, None, None]).mean(axis=0) / cos_view if cos_view > 0 else lit
        electrons = lit * (level * self.light_drift(t_s) * exposure_s)
        n_roi = self._roi_pixels
        n_lit = n_roi * cos_view  # the specimen's (and the tile's) projected area in the ROI
        rows = []
        for k, contrast in enumerate((self.texture_contrast, _WHITE_TEXTURE_CONTRAST)):
            spot, saturated = cam.roi_mean(electrons[k], exposure_s, n_lit, contrast, rng)
            background = cam.dark_mean(exposure_s, max(n_roi - n_lit, 1.0), rng)
            mean = (n_lit * spot + (n_roi - n_lit) * background) / n_roi
            rows.append(_bins(mean / cam.full_well_e, saturated * n_lit))
        return np.stack(rows)


def _bins(mean: NDArray, saturated_pixels: NDArray) -> NDArray:
    """``(FRAME_PIXELS, 3)`` bins of a ROI of ``mean`` (full scale 1.0) with ``saturated_pixels``
    expected at full well per channel: that many bins (rounded, at most all) read full scale, the
    others the rest of the mean."""
    full = np.minimum(np.floor(np.asarray(saturated_pixels, dtype=np.float64) + 0.5), FRAME_PIXELS)
    rest = FRAME_PIXELS - full
    with np.errstate(divide="ignore", invalid="ignore"):
        others = np.where(rest > 0, (FRAME_PIXELS * mean - full) / np.maximum(rest, 1.0), 1.0)
    bins = np.where(np.arange(FRAME_PIXELS)[:, None] < full[None, :], 1.0, np.clip(others, 0.0, 1.0)[None, :])
    return np.minimum(bins, 1.0)
