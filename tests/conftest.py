"""Shared fixtures: small deterministic tables, the path of the real measured RGL files, a fresh
interpreter for code that must choose its own Mitsuba variant, and the built-in materials'
model tables and measured databases, each made once per test session."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.table import BRDFTable

ROOT = Path(__file__).resolve().parents[1]
RGL_DIR = ROOT.parent / "shared" / "data" / "rgl"


@pytest.fixture
def random_table() -> BRDFTable:
    """A table of random positive values (not reciprocal), fixed seed."""
    rng = np.random.default_rng(1234)
    return BRDFTable(rng.random(TABLE_SHAPE) + 0.01, name="m999_random01",
                     metadata={"category": "others"})


@pytest.fixture
def rgl_dir() -> Path:
    """Folder of real RGL-EPFL measurements; skips the test where it is absent."""
    if not RGL_DIR.is_dir() or not list(RGL_DIR.glob("*.bsdf")):
        pytest.skip(f"real measured BRDFs not present at {RGL_DIR}")
    return RGL_DIR


@pytest.fixture
def run_python() -> Callable[..., subprocess.CompletedProcess]:
    """``run_python(code, variant=None, timeout=300)``: run ``code`` in a fresh interpreter, as a
    user's script (a process sets its Mitsuba variant once), with ``BRDFVAL_VARIANT=variant`` when
    given; asserts that it exits 0 (showing its stderr) and returns the completed process."""

    def run(code: str, variant: str | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
        env = dict(os.environ) if variant is None else dict(os.environ, BRDFVAL_VARIANT=variant)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             timeout=timeout)
        assert out.returncode == 0, out.stderr[-3000:]
        return out

    return run


@pytest.fixture(scope="session")
def built_db(tmp_path_factory) -> Callable[[Path, Sequence[str]], Path]:
    """``built_db(folder, names)``: what ``build_database(folder, names=names)`` (seed 0, the
    default instrument) makes, each material measured once per test session.

    A material of the built-in database is a function of its name, the seed, the generator and
    the instrument alone, so a later database takes copies of the files measured for an earlier
    one (`brdfval.cli.main_job.seed_from_built`, as the main job does); `build_database` then
    checks each copy against its entry's checksum and writes the index. The folder is the test's
    own. For tests that need a database; the tests of building one call `build_database`.
    """
    from brdfval.cli.main_job import seed_from_built
    from brdfval.databases import build_database

    measured = tmp_path_factory.mktemp("measured") / "db"

    def build(folder: Path, names: Sequence[str]) -> Path:
        build_database(measured, names=list(names), workers=1, progress=False)
        seed_from_built(folder, measured, names)
        return build_database(folder, names=list(names), workers=1, progress=False)

    return build


@pytest.fixture(scope="session")
def model_table() -> Callable[..., BRDFTable]:
    """``model_table(which, rotation_deg=None)``: ``synthesize_material(which, rotation_deg=...)``
    (seed 0, no noise), synthesized once per test session: several modules read the same models
    (seconds each for a calibrated fabric). The values are read-only, shared by the tests that
    ask for the same table; the metadata is each caller's own copy."""
    from brdfval.data.database import material_spec, synthesize_material

    tables: dict[tuple[str, float | None], BRDFTable] = {}

    def get(which: int | str, rotation_deg: float | None = None) -> BRDFTable:
        key = (material_spec(which).name, None if rotation_deg is None else float(rotation_deg))
        if key not in tables:
            table = synthesize_material(key[0], rotation_deg=rotation_deg)
            table.values.setflags(write=False)
            tables[key] = table
        return tables[key].replace(tables[key].values)

    return get
