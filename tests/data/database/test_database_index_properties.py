"""Property-based tests (Hypothesis) of the database index reader (issue 15).

Any corruption or truncation of a database folder's ``index.json`` ends, in `read_index` and
`load_database`, in a `BRDFFormatError` naming the index (or the table file it lists), or in a
database that is exactly what the index says: every listed material once, under its name, its
table the file the index names inside the folder. Never another exception (a bare traceback)
and never a silently different database (a material lost to a repeated name, a table read from
outside the folder).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from _adversarial import PROPERTY_SETTINGS, mutate, mutations, read_outcome
from hypothesis import given
from hypothesis import strategies as st

from brdfval.data.database import INDEX_FILE, default_database_path, load_database, read_index
from brdfval.errors import BRDFFormatError

KEEP = 3


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A small database folder: the first materials of the built-in database's index and tables
    (or, without it, of a freshly built one)."""
    source = default_database_path(0)
    if not (source / INDEX_FILE).exists():
        from brdfval.databases import build_database

        source = build_database(tmp_path_factory.mktemp("src") / "db", names=["m121_wood01", "m137_plastic01",
                                "m076_fabric111"], workers=1, progress=False)
    index = json.loads((source / INDEX_FILE).read_text())
    index["materials"] = index["materials"][:KEEP]
    index["count"] = KEEP
    out = tmp_path_factory.mktemp("index") / "db"
    out.mkdir()
    for m in index["materials"]:
        shutil.copyfile(source / m["file"], out / m["file"])
    (out / INDEX_FILE).write_text(json.dumps(index, indent=1))
    return out


def _scratch(folder: Path, tmp_path: Path, data: bytes) -> Path:
    db = tmp_path / "db"
    if db.exists():
        shutil.rmtree(db)
    db.mkdir()
    for p in folder.iterdir():
        if p.name != INDEX_FILE:
            (db / p.name).symlink_to(p)
    (db / INDEX_FILE).write_bytes(data)
    return db


def _consistent(db, index_bytes: bytes, folder: Path) -> None:
    """The loaded database is exactly what the (mutated) index lists."""
    listed = json.loads(index_bytes)["materials"]
    names = [m["name"] for m in listed]
    assert db.names == names and len(set(names)) == len(names)
    for k, m in enumerate(listed):
        assert db.metadata[m["name"]] is not None
        path = db._arrays.files[k]
        assert path == folder / m["file"] and Path(os.path.normpath(path)).parent == folder


def _load(db_folder: Path):
    try:
        return load_database(db_folder)
    except BRDFFormatError as exc:
        # a listed table's own error names that table, inside the folder; any other names the index
        if not str(exc).startswith(str(db_folder / INDEX_FILE)):
            assert Path(exc.path).parent == db_folder, f"error names neither the index nor a table: {exc}"
            raise BRDFFormatError(db_folder / INDEX_FILE, f"(table) {exc.problem}") from exc
        raise


@PROPERTY_SETTINGS(120)
@given(ops=mutations)
def test_index_reader_under_any_byte_mutation(folder, tmp_path, ops):
    data = mutate((folder / INDEX_FILE).read_bytes(), ops)
    db_folder = _scratch(folder, tmp_path, data)
    read_outcome("database-index", lambda p: read_index(p.parent), db_folder / INDEX_FILE, lambda i: None)
    if read_outcome("database-load", lambda p: _load(p.parent), db_folder / INDEX_FILE,
                    lambda db: _consistent(db, data, db_folder)) == "read":
        db = load_database(db_folder)
        assert len(db) == len(json.loads(data)["materials"])


@PROPERTY_SETTINGS(40)
@given(cut=st.integers(0, 10**7))
def test_a_truncated_index_is_refused_naming_it(folder, tmp_path, cut):
    data = (folder / INDEX_FILE).read_bytes()
    cut = cut % len(data)  # strictly shorter: a JSON object cut anywhere is no longer whole
    db_folder = _scratch(folder, tmp_path, data[:cut])
    assert read_outcome("database-index", lambda p: read_index(p.parent), db_folder / INDEX_FILE,
                        lambda i: None) == "refused" or data[:cut].strip() == data.strip()


_VALUES = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True),
                    st.text(max_size=12), st.lists(st.integers(), max_size=3),
                    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
                    st.sampled_from(["../outside.bin", "/etc/passwd", "", ".", "m001_paper01.bin"]))


@PROPERTY_SETTINGS(120)
@given(edits=st.lists(st.tuples(st.integers(0, KEEP - 1), st.sampled_from(["name", "file", "category", "drop",
                                                                          "duplicate"]), _VALUES),
                      min_size=1, max_size=4),
       top=st.sampled_from([None, "format", "materials", "count"]), top_value=_VALUES)
def test_index_reader_under_structural_corruption(folder, tmp_path, edits, top, top_value):
    """Valid JSON with wrong types, missing or repeated entries, escaping file names."""
    index = json.loads((folder / INDEX_FILE).read_text())
    for k, key, value in edits:
        entries = index["materials"]
        if not isinstance(entries, list) or not entries:
            break
        m = entries[k % len(entries)]
        if key == "drop":
            m.pop("file", None)
        elif key == "duplicate":
            entries.append(dict(m))
        else:
            m[key] = value
    if top is not None:
        index[top] = top_value
    data = json.dumps(index).encode()
    db_folder = _scratch(folder, tmp_path, data)
    read_outcome("database-index", lambda p: read_index(p.parent), db_folder / INDEX_FILE, lambda i: None)
    read_outcome("database-load", lambda p: _load(p.parent), db_folder / INDEX_FILE,
                 lambda db: _consistent(db, data, db_folder))
