"""`brdfval sample` with the registered database-driven methods, end to end on a small database."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.data.database import material_names
from brdfval.data.database.store import build_database
from brdfval.data.formats import read_pattern
from brdfval.sampling import METHODS
from brdfval.sampling.template_methods import METHOD_SPECS


def test_methods_are_registered():
    for name in METHOD_SPECS:
        assert name in METHODS


@pytest.fixture(scope="module")
def small_db(tmp_path_factory):
    names = [material_names()[i] for i in (20, 45, 62, 101)]
    return build_database(tmp_path_factory.mktemp("db") / "db", names=names, workers=1, progress=False), names


@pytest.mark.parametrize("method", ["proposed1", "proposed2", "lincomb", "slices"])
def test_sample_command(small_db, tmp_path, method, capsys):
    db, names = small_db
    query = db / f"{names[1]}.bin"
    out = tmp_path / f"{method}.json"
    rc = main(["sample", "--method", method, "--brdf", str(query), "--db", str(db), "--count", "300",
               "--passes", "0", "--out", str(out)])
    assert rc == 0
    pattern = read_pattern(out)
    assert pattern.method == method and pattern.count == 300
    if method == "proposed1":
        # leave-one-out: the query (a database member) is never its own template
        assert pattern.source_material in names and pattern.source_material != names[1]
        assert (db / "templates").is_dir()
    doc = json.loads(out.read_text())
    assert np.asarray(doc["samples"]).shape == (300, 4)
