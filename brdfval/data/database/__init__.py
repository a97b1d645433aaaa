"""The built-in database: 150 synthetic anisotropic BRDFs mirroring the UTIA collection.

Filip & Vavra 2014, Section 4 and Table 1. See `catalogue` (the 150 specs), `models` (reflectance
models), `synth` (synthesis on the grid) and `store` (building, caching and loading).
"""

from __future__ import annotations

from brdfval.data.database.anisotropy import anisotropy_index, isotropic_part, second_highlight_ratio
from brdfval.data.database.catalogue import (
    CATEGORY_COUNTS,
    CLASS_ORDER,
    DEFAULT_ALIGNMENT_TEMPLATE,
    GENERATOR_VERSION,
    TABLE1,
    MaterialSpec,
    material_names,
    material_spec,
    material_specs,
)
from brdfval.data.database.store import (
    INDEX_FILE,
    Database,
    build_database,
    default_database_path,
    load_database,
    read_index,
)
from brdfval.data.database.synth import synthesize_material, synthesize_spec

__all__ = [
    "GENERATOR_VERSION",
    "DEFAULT_ALIGNMENT_TEMPLATE",
    "CATEGORY_COUNTS",
    "CLASS_ORDER",
    "TABLE1",
    "MaterialSpec",
    "material_specs",
    "material_spec",
    "material_names",
    "synthesize_material",
    "synthesize_spec",
    "anisotropy_index",
    "isotropic_part",
    "second_highlight_ratio",
    "Database",
    "build_database",
    "load_database",
    "default_database_path",
    "read_index",
    "INDEX_FILE",
]
