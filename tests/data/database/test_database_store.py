"""Building, caching and loading database folders: determinism, resumability, refusals, errors."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from brdfval.data.database import (
    DEFAULT_ALIGNMENT_TEMPLATE,
    GENERATOR_VERSION,
    INDEX_FILE,
    build_database,
    default_database_path,
    load_database,
    store,
    synthesize_material,
)
from brdfval.data.formats.utia_bin import BIN_SIZE
from brdfval.errors import BRDFFormatError, BRDFValueError

NAMES = ["m003_carpet01", "m076_fabric111", "m137_plastic01"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("db") / "db"
    build_database(folder, names=NAMES, workers=1, progress=False)
    return folder


def test_build_writes_bins_manifest_and_index(built):
    for name in NAMES:
        assert (built / f"{name}.bin").stat().st_size == BIN_SIZE
    manifest = json.loads((built / store.MANIFEST_FILE).read_text())
    assert manifest["generator_version"] == GENERATOR_VERSION and manifest["seed"] == 0
    index = json.loads((built / INDEX_FILE).read_text())
    assert index["count"] == 3 and index["complete"] is False
    assert index["category_counts"]["fabric"] == 1 and index["category_counts"]["carpet"] == 1
    assert index["default_alignment_template"] == DEFAULT_ALIGNMENT_TEMPLATE
    for entry in index["materials"]:
        data = (built / entry["file"]).read_bytes()
        assert entry["sha256"] == hashlib.sha256(data).hexdigest()
        for key in ("category", "anisotropy", "highlights", "two_colors", "rotation_deg", "params", "seed",
                    "generator_version", "max", "measured_anisotropy_index"):
            assert key in entry
        table = synthesize_material(entry["name"])
        np.testing.assert_array_equal(np.frombuffer(data, "<f8").reshape(table.values.shape), table.values)


def test_same_seed_gives_identical_bytes_in_a_pool_other_seed_differs(built, tmp_path):
    pooled = build_database(tmp_path / "pool", names=NAMES, workers=2, progress=False)
    other = build_database(tmp_path / "seed1", names=NAMES, seed=1, workers=1, progress=False)
    for name in NAMES:
        ref = (built / f"{name}.bin").read_bytes()
        assert (pooled / f"{name}.bin").read_bytes() == ref
        assert (other / f"{name}.bin").read_bytes() != ref


def test_rebuild_builds_only_what_is_missing(tmp_path, monkeypatch):
    folder = build_database(tmp_path / "db", names=NAMES, workers=1, progress=False)
    stamps = {n: (folder / f"{n}.bin").stat().st_mtime_ns for n in NAMES}
    (folder / "m076_fabric111.bin").unlink()
    (folder / "m003_carpet01.bin").write_bytes(b"\0" * 100)  # a damaged file is rebuilt too
    built_now: list[int] = []
    real = store._build_one

    def counting(folder_, index, seed, noise):
        built_now.append(index)
        return real(folder_, index, seed, noise)

    monkeypatch.setattr(store, "_build_one", counting)
    build_database(folder, names=NAMES, workers=1, progress=False)
    assert sorted(built_now) == [3, 76]
    assert (folder / "m137_plastic01.bin").stat().st_mtime_ns == stamps["m137_plastic01"]
    assert (folder / "m076_fabric111.bin").stat().st_size == BIN_SIZE
    built_now.clear()
    build_database(folder, names=NAMES, workers=1, progress=False)
    assert built_now == []
    # A later build of other names keeps and indexes what is there.
    build_database(folder, names=["m001_paper01"], workers=1, progress=False)
    assert load_database(folder).names == ["m001_paper01"] + NAMES


def test_interrupted_build_has_no_index_and_is_reported(tmp_path):
    folder = tmp_path / "db"
    build_database(folder, names=NAMES[:1], workers=1, progress=False)
    (folder / INDEX_FILE).unlink()  # as if killed before the index was written
    with pytest.raises(BRDFFormatError, match=r"index\.json.*does not exist"):
        load_database(folder)
    build_database(folder, names=NAMES[:1], workers=1, progress=False)
    assert len(load_database(folder)) == 1


def test_other_seed_version_or_foreign_folder_is_refused(built, tmp_path):
    with pytest.raises(BRDFFormatError, match="seed 0.*seed 1"):
        build_database(built, seed=1, names=NAMES, progress=False)
    with pytest.raises(BRDFFormatError, match="noise"):
        build_database(built, noise=0.01, names=NAMES, progress=False)
    old = tmp_path / "old"
    old.mkdir()
    manifest = {"format": store.DATABASE_FORMAT, "generator_version": GENERATOR_VERSION - 1, "seed": 0,
                "noise": 0.0}
    (old / store.MANIFEST_FILE).write_text(json.dumps(manifest))
    with pytest.raises(BRDFFormatError, match=f"generator_version {GENERATOR_VERSION - 1}"):
        build_database(old, names=NAMES[:1], progress=False)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(BRDFFormatError, match="not a brdfval database folder"):
        build_database(foreign, names=NAMES[:1], progress=False)


def test_damaged_index_and_missing_files_are_named(built, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(built, copy)
    (copy / INDEX_FILE).write_text('{"format": "brdfval-database", "materials": [')
    with pytest.raises(BRDFFormatError, match=r"index\.json: is not valid JSON"):
        load_database(copy)
    (copy / INDEX_FILE).write_text('{"format": "brdfval-database", "materials": [{"name": "x"}]}')
    with pytest.raises(BRDFFormatError, match="lacks one of the keys"):
        load_database(copy)
    shutil.copy(built / INDEX_FILE, copy / INDEX_FILE)
    (copy / "m076_fabric111.bin").unlink()
    with pytest.raises(BRDFFormatError, match=r"m076_fabric111\.bin: is listed in .* but missing"):
        load_database(copy)
    with pytest.raises(BRDFFormatError, match="does not exist"):
        load_database(tmp_path / "nowhere")
    shutil.copy(built / "m076_fabric111.bin", copy / "m076_fabric111.bin")
    load_database(copy).verify()
    data = bytearray((copy / "m137_plastic01.bin").read_bytes())
    data[8:16] = np.float64(0.5).tobytes()
    (copy / "m137_plastic01.bin").write_bytes(bytes(data))
    with pytest.raises(BRDFFormatError, match=r"m137_plastic01\.bin: content differs from the checksum"):
        load_database(copy).verify()


def test_database_views(built):
    db = load_database(built)
    assert len(db) == 3 and db.names == NAMES and db.path == built
    assert db.values.shape == (3, 3, 6, 48, 6, 48) and db.values.dtype == np.float64
    assert db.luminance.shape == (3, 6, 48, 6, 48)
    assert db.values is db.values  # read once
    t = db["m076_fabric111"]
    np.testing.assert_array_equal(t.values, db[1].values)
    np.testing.assert_array_equal(t.values, db[-2].values)
    assert t.metadata["category"] == "fabric" and t.metadata["template_candidate"]
    assert db.template == DEFAULT_ALIGNMENT_TEMPLATE
    loo = db.without("m076_fabric111")
    assert loo.names == ["m003_carpet01", "m137_plastic01"] and "m076_fabric111" not in loo
    np.testing.assert_array_equal(loo.values[1], db.values[2])
    np.testing.assert_array_equal(loo.luminance[0], db.luminance[0])
    assert db.subset(["m137_plastic01", "m003_carpet01"]).names == ["m003_carpet01", "m137_plastic01"]
    assert db.categories() == {"carpet": ["m003_carpet01"], "fabric": ["m076_fabric111"],
                               "plastic": ["m137_plastic01"]}
    assert [x.name for x in db] == NAMES
    with pytest.raises(KeyError):
        db["m001_paper01"]
    with pytest.raises(IndexError):
        db[3]
    lazy = load_database(built, names=["m137_plastic01"])
    assert lazy.names == ["m137_plastic01"] and lazy["m137_plastic01"].values.max() > 1.0
    with pytest.raises(BRDFValueError, match="m001_paper01"):
        load_database(built, names=["m001_paper01"])


def test_default_path_and_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("BRDFVAL_DB", raising=False)
    path = default_database_path(3)
    assert path.name == f"db-v{GENERATOR_VERSION}-s3" and "brdfval" in str(path)
    monkeypatch.setenv("BRDFVAL_DB", str(tmp_path / "mine"))
    assert default_database_path() == tmp_path / "mine"
    with pytest.raises(BRDFFormatError, match="does not exist"):
        load_database(build=False)


def test_unknown_names_are_refused(tmp_path):
    with pytest.raises(BRDFValueError, match="m999_x"):
        build_database(tmp_path / "db", names=["m999_x"], progress=False)
