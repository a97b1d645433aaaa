"""Synthesis of one database material on the UTIA grid, and measures of what was synthesised.

A material's spec (`brdfval.data.database.catalogue`) is evaluated with the reflectance models of
`brdfval.data.database.models` at the 6x48x6x48 grid nodes, the specimen turned by its true
rotation. Optional measurement noise (relative Gaussian plus a small additive floor, seeded) is
applied to the raw values, then reciprocity and the theta = 0 rule are enforced, as the measured
UTIA BRDFs were (Filip & Vavra 2014, Section 3: "finally enforced reciprocity").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from brdfval.data.database.catalogue import MaterialSpec, material_spec
from brdfval.data.database.models import evaluate
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError

__all__ = [
    "synthesize_material",
    "synthesize_spec",
    "NOISE_FLOOR",
]

#: Additive noise floor relative to the noise level: ``sigma * NOISE_FLOOR`` absolute, the dark
#: level of the camera; it makes some values slightly negative, as in the measured files.
NOISE_FLOOR = 0.01


def synthesize_spec(spec: MaterialSpec, noise: float = 0.0, rotation_deg: float | None = None) -> BRDFTable:
    """The BRDF table of ``spec``; see `synthesize_material`."""
    if noise < 0 or not np.isfinite(noise):
        raise BRDFValueError(f"noise level must be a finite number >= 0, got {noise}")
    rotation = spec.rotation_deg if rotation_deg is None else float(rotation_deg)
    metadata: dict[str, Any] = spec.to_json()
    metadata.pop("name")
    metadata.update(
        source="brdfval synthetic database", noise=float(noise), rotation_deg=rotation,
        notes=f"synthetic {spec.style}; reflectance models in brdfval.data.database.models",
    )
    table = BRDFTable.from_function(
        lambda ti, pi, tv, pv: evaluate(spec.params, ti, pi, tv, pv, rotation_deg=rotation),
        name=spec.name, **metadata,
    )
    if noise > 0:
        rng = np.random.default_rng(np.random.SeedSequence([spec.seed, spec.index, 7919]))
        v = table.values
        noisy = v * (1.0 + noise * rng.standard_normal(v.shape)) + noise * NOISE_FLOOR * rng.standard_normal(
            v.shape
        )
        table = table.replace(noisy)
    return table.reciprocal()


def synthesize_material(
    which: int | str, seed: int = 0, noise: float = 0.0, rotation_deg: float | None = None
) -> BRDFTable:
    """Synthesise one material of the built-in database.

    Parameters
    ----------
    which
        Global 1-based index (1..150) or name (``"m076_fabric111"``).
    seed
        Database seed (draws parameters and rotations).
    noise
        Relative measurement noise (standard deviation; 0 = none). Seeded by ``seed`` and the
        material, so the same call gives the same values.
    rotation_deg
        Override of the specimen rotation (``None``: the spec's true rotation). ``0`` gives the
        material in its own frame, its main thread direction along phi = 0.

    Returns
    -------
    BRDFTable
        Reciprocal table (theta = 0 rule applied) whose metadata holds the spec
        (`MaterialSpec.to_json`), ``noise`` and the rotation used.
    """
    return synthesize_spec(material_spec(which, seed), noise=noise, rotation_deg=rotation_deg)
