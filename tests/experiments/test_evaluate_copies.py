"""Leave-one-out against copies: a collection holding one measurement twice (a file and its EXR
copy) must not let either serve as the other's template (Filip & Vavra 2014, Section 7: "computed
with the query material excluded from the database")."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfval.data.database import load_database, material_names, synthesize_material
from brdfval.data.database.copies import copies_in, database_copies
from brdfval.data.formats import read_pattern, write_brdf
from brdfval.data.table import BRDFTable
from brdfval.databases.importer import import_collection
from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate


@pytest.fixture(scope="module")
def collection(tmp_path_factory):
    root = tmp_path_factory.mktemp("copies")
    names = [material_names()[i] for i in (20, 45, 62)]
    sources = [write_brdf(synthesize_material(n), root / f"{n}.bin") for n in names]
    twin = BRDFTable(synthesize_material(names[0]).values, name="twin")
    sources.append(write_brdf(twin, root / "twin.exr"))  # float32: equal to 6e-8 relative
    with pytest.warns(UserWarning, match=f"one measurement under several names .*{names[0]} = twin"):
        folder = import_collection(sources, root / "db", progress=False)
    return folder, names


def test_copies_are_found_and_distinct_materials_are_not(collection):
    """The import warned (the fixture); the copies are exactly the twin pair, and a copy of a
    table is found in the database by `copies_in` while a 1 % noisy measurement is not."""
    db_path, names = collection
    db = load_database(db_path)
    assert database_copies(db) == {names[0]: ("twin",), "twin": (names[0],)}
    values = synthesize_material(names[1]).values
    assert copies_in(db, values.astype(np.float16)) == (names[1],)
    noisy = values * (1 + 0.01 * np.random.default_rng(0).standard_normal(values.shape))
    assert copies_in(db, noisy) == ()


def test_evaluate_leaves_the_copy_out_with_the_query(collection, tmp_path):
    db_path, names = collection
    out = tmp_path / "run"
    with pytest.warns(UserWarning, match=f"same values .*{names[0]} = twin"):
        run_evaluate(EvaluateConfig(db=str(db_path), out=str(out), methods=["proposed1"], counts=[150],
                                    materials=[names[0]], passes=0, workers=1), progress=False)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True
    pattern = read_pattern(out / "patterns" / "proposed1" / "150" / f"{names[0]}.json")
    assert sorted(pattern.parameters["excluded"]) == sorted([names[0], "twin"])
    assert pattern.source_material not in (names[0], "twin")
    assert np.isfinite(float(summary["mean_psnr"]["proposed1"]["150"]))
