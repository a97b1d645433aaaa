"""Shared fixtures: small deterministic tables and the path of the real measured RGL files."""

from __future__ import annotations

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
