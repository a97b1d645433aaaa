"""The store: loading database folders, views, checksums, and what a user is told when it fails."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from brdfval.data.database import INDEX_FILE, default_database_path, load_database, read_index
from brdfval.data.database.store import BUILD_MANIFEST
from brdfval.data.formats import write_brdf
from brdfval.databases import build_database
from brdfval.errors import BRDFFormatError, BRDFValueError

NAMES = ["m076_fabric111", "m121_wood01", "m137_plastic01"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return build_database(tmp_path_factory.mktemp("store") / "db", names=NAMES, workers=1, progress=False)


def test_load_reads_every_table_with_its_entry(built):
    db = load_database(built)
    assert db.names == NAMES and len(db) == 3 and "m121_wood01" in db
    assert db.values.shape == (3, 3, 6, 48, 6, 48)
    for k, name in enumerate(NAMES):
        table = db[name]
        np.testing.assert_array_equal(table.values, db[k].values)
        np.testing.assert_array_equal(table.values, db.values[k])
        assert table.metadata["category"] == db.metadata[name]["category"]
        assert table.metadata["source"].endswith(f"{name}.bin")
    assert db.info["generator_version"] == 3 and "materials" not in db.info
    assert db.template == "m076_fabric111"
    np.testing.assert_allclose(db.luminance[1], db["m121_wood01"].luminance)


def test_views_share_the_values(built):
    db = load_database(built)
    loo = db.without("m121_wood01")
    assert loo.names == ["m076_fabric111", "m137_plastic01"]
    np.testing.assert_array_equal(loo.values[1], db.values[2])
    assert db.subset(["m137_plastic01", "m076_fabric111"]).names == ["m076_fabric111", "m137_plastic01"]
    assert db.categories() == {
        "fabric": ["m076_fabric111"],
        "wood": ["m121_wood01"],
        "plastic": ["m137_plastic01"],
    }
    with pytest.raises(KeyError, match="m001_paper01"):
        db.without("m001_paper01")
    with pytest.raises(IndexError):
        db[7]
    lazy = load_database(built, names=["m137_plastic01"])
    assert lazy.names == ["m137_plastic01"]
    with pytest.raises(BRDFValueError, match="m001_paper01"):
        load_database(built, names=["m001_paper01"])


def test_damage_is_named(built, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(built, copy)
    load_database(copy).verify()
    raw = bytearray((copy / "m121_wood01.bin").read_bytes())
    raw[100] ^= 1
    (copy / "m121_wood01.bin").write_bytes(bytes(raw))
    with pytest.raises(BRDFFormatError, match=r"m121_wood01\.bin: content differs"):
        load_database(copy).verify()
    (copy / "m121_wood01.bin").unlink()
    with pytest.raises(BRDFFormatError, match=r"m121_wood01\.bin: is listed in .* but missing"):
        load_database(copy)
    (copy / INDEX_FILE).write_text("{oops", encoding="utf-8")
    with pytest.raises(BRDFFormatError, match="is not valid JSON"):
        load_database(copy)
    (copy / INDEX_FILE).write_text(json.dumps({"format": "something"}), encoding="utf-8")
    with pytest.raises(BRDFFormatError, match="not a brdfval database index"):
        read_index(copy)
    with pytest.raises(BRDFFormatError, match="does not exist"):
        load_database(tmp_path / "nowhere")


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_table_with_nan_is_refused_naming_its_file(built, tmp_path, bad):
    """A damaged table of the right size used to be read silently into ``db.values`` (NaN in
    every PSNR and fit computed from it), and ``db[name]`` failed without naming the file."""
    copy = tmp_path / "copy"
    shutil.copytree(built, copy)
    path = copy / "m121_wood01.bin"
    values = np.fromfile(path, dtype="<f8")
    values[1000] = bad
    values.tofile(path)
    for read in (lambda db: db.values, lambda db: db["m121_wood01"], lambda db: db.luminance):
        with pytest.raises(BRDFFormatError, match=r"m121_wood01\.bin: holds 1 NaN or infinite value.*"
                                                  r"flat index 1000"):
            read(load_database(copy))
    assert load_database(copy)["m076_fabric111"].name == "m076_fabric111"  # the others still read


def test_a_folder_without_an_index_says_what_to_run(built, tmp_path):
    tables = tmp_path / "tables"
    tables.mkdir()
    write_brdf(load_database(built)["m121_wood01"], tables / "m121_wood01.bin")
    with pytest.raises(BRDFFormatError, match=r"1 BRDF table file.*brdfval db import"):
        load_database(tables)
    unfinished = tmp_path / "unfinished"
    unfinished.mkdir()
    shutil.copy(built / BUILD_MANIFEST, unfinished / BUILD_MANIFEST)
    with pytest.raises(BRDFFormatError, match=r"not complete.*brdfval db synth --out"):
        load_database(unfinished)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(BRDFFormatError, match="not a brdfval database"):
        load_database(empty)


def test_load_database_never_builds(tmp_path, monkeypatch):
    monkeypatch.setenv("BRDFVAL_DB", str(tmp_path / "mine"))
    assert default_database_path() == tmp_path / "mine"
    with pytest.raises(BRDFFormatError, match=r"not built here yet.*brdfval db synth"):
        load_database()
    assert not (tmp_path / "mine").exists()
    with pytest.raises(BRDFValueError, match="default_database"):
        load_database(build=True)
    monkeypatch.delenv("BRDFVAL_DB")
    assert default_database_path(3).name == "db-v3-s3"
