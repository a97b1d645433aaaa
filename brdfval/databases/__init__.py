"""Making database folders: the measured built-in database and real collections.

Layer ``brdfval.databases`` (above `brdfval.preprocessing`, below `brdfval.sampling`):

* `instrument`: physics of the virtual gonioreflectometer (light, camera, spot, white standard,
  HDR merge; Filip & Vavra 2014, Section 3), usable frame by frame by the capture simulator;
* `measure`: a specimen measured at the 81 x 81 raw directions into a
  `~brdfval.preprocessing.RawMeasurement`, then resampled (Sections 3 and 5);
* `build`: the built-in database, generator version 3 (`build_database`, `default_database`);
* `importer`: real collections (UTIA ``.bin`` / ``.exr``, MERL, RGL, raw 81 x 81, capture runs) as
  databases (`import_collection`, ``brdfval db import``);
* `realism`: what a database allows a linear method: singular values, the leave-one-out bound.

The store (`brdfval.data.database.Database`, `load_database`) and the specimens' noise-free models
stay in `brdfval.data`.
"""

from __future__ import annotations

from brdfval.databases.build import build_database, default_database
from brdfval.databases.importer import import_collection
from brdfval.databases.instrument import Camera, InstrumentSettings, LightSource, SpotGeometry, WhiteStandard
from brdfval.databases.measure import (
    DEFAULT_SETTINGS,
    measure_material,
    measure_specimen,
    measured_table,
    raw_psnr,
    repeat_psnr,
)
from brdfval.databases.realism import RealismReport, realism_report

__all__ = [
    "build_database",
    "default_database",
    "import_collection",
    "measure_material",
    "measure_specimen",
    "measured_table",
    "measured_material",
    "repeat_psnr",
    "raw_psnr",
    "DEFAULT_SETTINGS",
    "InstrumentSettings",
    "Camera",
    "LightSource",
    "SpotGeometry",
    "WhiteStandard",
    "RealismReport",
    "realism_report",
]


def measured_material(which: int | str, seed: int = 0):
    """The *measured* table of a built-in material: the measurement its database holds, made and
    resampled now (about a second) instead of read from a folder.

    Equal to the database's table to about 1e-12 relative, not bit for bit: the resampling's
    linear algebra runs on as many BLAS threads as the process has, and the sums' order follows
    them (with one thread, as the database builder's workers, the two are identical).
    """
    return measured_table(measure_material(which, seed))
