"""The anisotropic BRDF table: RGB values on the UTIA 6x48x6x48 grid.

Values are plain BRDF values (the cosine factor not included) on a relative scale, stored as
float64 in the layout ``[channel][theta_i][phi_i][theta_v][phi_v]`` of the UTIA ``.bin`` file
(Filip & Vavra 2014, Section 3).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import (
    N_DIRECTIONS,
    N_PHI,
    N_THETA,
    PHI_STEP_DEG,
    TABLE_SHAPE,
    reciprocal_positions,
)
from brdfval.errors import BRDFValueError

__all__ = ["BRDFTable", "LUMINANCE_WEIGHTS", "luminance"]


def _rec709_luminance_weights() -> NDArray:
    import colour

    matrix = colour.RGB_COLOURSPACES["ITU-R BT.709"].matrix_RGB_to_XYZ
    return np.asarray(matrix[1], dtype=np.float64)


#: Rec.709 / sRGB relative luminance weights (the Y row of the RGB-to-XYZ matrix), from
#: colour-science: about (0.2126, 0.7152, 0.0722).
LUMINANCE_WEIGHTS: NDArray = _rec709_luminance_weights()


def luminance(rgb: ArrayLike, axis: int = 0) -> NDArray:
    """Luminance of RGB values along ``axis``: the Rec.709 Y-weighted average (SPEC, Metrics)."""
    rgb = np.asarray(rgb, dtype=np.float64)
    return np.tensordot(LUMINANCE_WEIGHTS, np.moveaxis(rgb, axis, 0), axes=(0, 0))


@dataclass
class BRDFTable:
    """An RGB anisotropic BRDF sampled on the UTIA grid.

    Parameters
    ----------
    values
        Array of shape ``(3, 6, 48, 6, 48)``: ``[c][theta_i][phi_i][theta_v][phi_v]``.
    name
        Material name, for example ``m072_fabric107``.
    metadata
        Free-form properties: ``category``, ``source``, ``notes`` and whatever a producer adds
        (the database records the true specimen rotation here).

    Notes
    -----
    Construction validates the shape and refuses NaN and infinite values; it does not change the
    values. Clamping of negative values, reciprocity and the elevation-0 rule are explicit
    operations that return a new table.
    """

    values: NDArray
    name: str = "unnamed"
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=np.float64)
        if values.shape != TABLE_SHAPE:
            raise BRDFValueError(
                f"BRDF table values must have shape {TABLE_SHAPE}, got {values.shape}"
            )
        finite = np.isfinite(values)
        if not finite.all():
            c, ti, pi, tv, pv = (int(x[0]) for x in np.nonzero(~finite))
            raise BRDFValueError(
                f"BRDF table {self.name!r} holds {int((~finite).sum())} non-finite values, first "
                f"{values[c, ti, pi, tv, pv]} at channel {c}, (ti, pi, tv, pv) = {(ti, pi, tv, pv)}"
            )
        self.values = values

    # --- construction ---------------------------------------------------------------------
    @classmethod
    def from_mosaic(cls, mosaic: ArrayLike, name: str = "unnamed", **metadata: Any) -> BRDFTable:
        """Table from the 288x288x3 mosaic (row ``48*ti + pi``, column ``48*tv + pv``)."""
        m = np.asarray(mosaic, dtype=np.float64)
        if m.shape != (N_DIRECTIONS, N_DIRECTIONS, 3):
            raise BRDFValueError(f"a UTIA mosaic is 288x288x3, got shape {m.shape}")
        values = m.reshape(N_THETA, N_PHI, N_THETA, N_PHI, 3).transpose(4, 0, 1, 2, 3)
        return cls(np.ascontiguousarray(values), name=name, metadata=dict(metadata))

    @classmethod
    def from_function(cls, fn, name: str = "unnamed", **metadata: Any) -> BRDFTable:
        """Table from ``fn(theta_i, phi_i, theta_v, phi_v) -> (..., 3)`` evaluated at the nodes.

        Angles are passed in radians as broadcast arrays of shape ``(6, 48, 6, 48)``.
        """
        ti, pi, tv, pv = np.meshgrid(
            np.radians(np.arange(N_THETA) * 15.0),
            np.radians(np.arange(N_PHI) * 7.5),
            np.radians(np.arange(N_THETA) * 15.0),
            np.radians(np.arange(N_PHI) * 7.5),
            indexing="ij",
        )
        rgb = np.asarray(fn(ti, pi, tv, pv), dtype=np.float64)
        return cls(np.moveaxis(rgb, -1, 0), name=name, metadata=dict(metadata))

    def replace(self, values: ArrayLike | None = None, **changes: Any) -> BRDFTable:
        """Copy with new values and/or fields; metadata is copied, never shared."""
        new_values = self.values.copy() if values is None else values
        metadata = dict(changes.pop("metadata", self.metadata))
        return dataclasses.replace(self, values=new_values, metadata=metadata, **changes)

    # --- views ----------------------------------------------------------------------------
    @property
    def mosaic(self) -> NDArray:
        """The 288x288x3 mosaic (a copy): row ``48*ti + pi``, column ``48*tv + pv``."""
        return np.ascontiguousarray(
            self.values.transpose(1, 2, 3, 4, 0).reshape(N_DIRECTIONS, N_DIRECTIONS, 3)
        )

    def subspace(self, theta_i_index: int, theta_v_index: int) -> NDArray:
        """The 48x48 azimuthal subspace ``(3, phi_i, phi_v)`` of one elevation pair (a view)."""
        return self.values[:, theta_i_index, :, theta_v_index, :]

    @property
    def luminance(self) -> NDArray:
        """Luminance table ``(6, 48, 6, 48)`` (Rec.709 Y weights)."""
        return luminance(self.values, axis=0)

    def at(self, positions: ArrayLike) -> NDArray:
        """RGB values ``(n, 3)`` at grid positions ``(n, 4)`` of ``(ti, pi, tv, pv)``."""
        p = np.asarray(positions, dtype=np.int64).reshape(-1, 4)
        return self.values[:, p[:, 0], p[:, 1], p[:, 2], p[:, 3]].T

    def reciprocal_samples(self) -> NDArray:
        """RGB values ``(29161, 3)`` at the reciprocal samples, in canonical order."""
        return self.at(reciprocal_positions())

    # --- properties and checks ------------------------------------------------------------
    @property
    def negative_count(self) -> int:
        """Number of negative values (measured files hold a few small ones)."""
        return int((self.values < 0).sum())

    @property
    def reciprocity_error(self) -> float:
        """Largest ``|B(i, v) - B(v, i)|`` relative to the largest value (0 when reciprocal)."""
        transposed = self.values.transpose(0, 3, 4, 1, 2)
        peak = float(np.abs(self.values).max()) or 1.0
        return float(np.abs(self.values - transposed).max()) / peak

    @property
    def theta0_error(self) -> float:
        """Largest spread of the copies of an elevation-0 direction, relative to the peak."""
        v = self.values
        peak = float(np.abs(v).max()) or 1.0
        spread_i = np.ptp(v[:, 0, :, :, :], axis=1).max()
        spread_v = np.ptp(v[:, :, :, 0, :], axis=3).max()
        return float(max(spread_i, spread_v)) / peak

    # --- operations returning new tables ---------------------------------------------------
    def clamped(self) -> tuple[BRDFTable, int]:
        """Negative values set to 0; returns the new table and how many were clamped.

        The count is also recorded in the new table's metadata (``clamped_negatives``).
        """
        count = self.negative_count
        table = self.replace(np.maximum(self.values, 0.0))
        table.metadata["clamped_negatives"] = table.metadata.get("clamped_negatives", 0) + count
        return table, count

    def with_theta0_rule(self) -> BRDFTable:
        """Elevation-0 directions made single: their 48 azimuth copies replaced by their mean."""
        v = self.values.copy()
        v[:, 0, :, :, :] = v[:, 0, :, :, :].mean(axis=1, keepdims=True)
        v[:, :, :, 0, :] = v[:, :, :, 0, :].mean(axis=3, keepdims=True)
        return self.replace(v)

    def reciprocal(self) -> BRDFTable:
        """Reciprocity enforced: ``B(i, v)`` and ``B(v, i)`` both replaced by their mean.

        The elevation-0 rule is applied as well, as both describe the same physical sample set.
        """
        v = 0.5 * (self.values + self.values.transpose(0, 3, 4, 1, 2))
        return self.replace(v).with_theta0_rule()

    def scaled(self, factor: float) -> BRDFTable:
        """Values multiplied by ``factor``."""
        return self.replace(self.values * float(factor))

    def rotated(self, steps: int) -> BRDFTable:
        """The specimen rotated about its normal by ``steps`` azimuth steps (7.5 degrees each).

        A rotation by ``alpha`` maps ``B'(phi_i, phi_v) = B(phi_i - alpha, phi_v - alpha)``: the
        diagonal circular shift of every azimuthal subspace (Section 5). ``steps`` is a whole number
        (a rotation between grid azimuths is not a shift; 1.5 steps was silently 1).
        """
        number = not isinstance(steps, (bool, np.bool_)) and isinstance(steps, (int, float, np.integer,
                                                                                 np.floating))
        if not (number and np.isfinite(steps) and steps == round(steps)):
            raise BRDFValueError(f"a rotation is a whole number of {PHI_STEP_DEG:g}-degree azimuth steps, "
                                 f"got {steps!r}")
        v = np.roll(self.values, shift=(int(steps), int(steps)), axis=(2, 4))
        return self.replace(v)

    def __repr__(self) -> str:
        category = self.metadata.get("category", "?")
        return (
            f"BRDFTable(name={self.name!r}, category={category!r}, "
            f"range=[{self.values.min():.4g}, {self.values.max():.4g}])"
        )

