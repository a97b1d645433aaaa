"""The database *store*: a folder of UTIA ``.bin`` tables plus ``index.json``, and its reader.

A database folder holds one UTIA ``.bin`` file per material (SPEC.md layout), a manifest (written
first: what made the folder, so a rerun can complete it and a different build is refused) and
``index.json`` (written last: every material's name, category, Table-1 properties, checksum, value
range, measured anisotropy index and largest directional albedo, plus what made it). That albedo is
the table's as the ``utia`` BSDF renders it (`brdfval.data.albedo`), the figure ``brdfval info``
reports for the same table. Folders are made by
`brdfval.databases`: the built-in generator (`brdfval.databases.build_database`, manifest
``build.json``) and the importer of real collections (`brdfval.databases.import_collection`,
manifest ``import.json``). This module only reads them, and holds the helpers both writers share
(`prepare_folder`, `table_facts`, `write_index`).

The default folder of the built-in database is
``platformdirs.user_cache_dir("brdfval")/db-v<GENERATOR_VERSION>-s<seed>``; the environment
variable ``BRDFVAL_DB`` overrides it. `load_database` never builds it: that is
`brdfval.databases.default_database`.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from brdfval.data.albedo import albedo_summary
from brdfval.data.continuation import DEFAULT_CONTINUATION
from brdfval.data.database.anisotropy import anisotropy_index
from brdfval.data.database.catalogue import CLASS_ORDER, GENERATOR_VERSION
from brdfval.data.formats._atomic import ensure_folder, write_text_atomic
from brdfval.data.formats.utia_bin import BIN_SIZE
from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.table import BRDFTable, luminance
from brdfval.errors import BRDFFormatError, BRDFPathError, BRDFValueError

__all__ = [
    "INDEX_FILE",
    "BUILD_MANIFEST",
    "IMPORT_MANIFEST",
    "DATABASE_FORMAT",
    "TABLE_EXTENSIONS",
    "Database",
    "default_database_path",
    "load_database",
    "read_index",
    "read_json_object",
    "prepare_folder",
    "complete_bin",
    "table_facts",
    "facts_current",
    "refresh_facts",
    "ALBEDO_RULE",
    "write_index",
]

INDEX_FILE = "index.json"
BUILD_MANIFEST = "build.json"
IMPORT_MANIFEST = "import.json"
MANIFEST_FILE = BUILD_MANIFEST  # the name of earlier versions
DATABASE_FORMAT = "brdfval-database"
#: How ``max_albedo`` of an index entry was computed (recorded as ``max_albedo_rule``): an entry
#: written under another rule has its facts computed again from its ``.bin``.
ALBEDO_RULE = f"brdfval.data.albedo, utia lookup, {DEFAULT_CONTINUATION} continuation"
#: Extensions of BRDF table files a folder without an index may hold (`brdfval db import` reads them).
TABLE_EXTENSIONS = (".bin", ".exr", ".binary", ".bsdf")


def default_database_path(seed: int = 0) -> Path:
    """Folder of the cached database: ``$BRDFVAL_DB`` if set, else the user cache folder.

    ``platformdirs.user_cache_dir("brdfval") / f"db-v{GENERATOR_VERSION}-s{seed}"``.
    """
    env = os.environ.get("BRDFVAL_DB")
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("brdfval")) / f"db-v{GENERATOR_VERSION}-s{int(seed)}"


# --- writing helpers (shared by the generator and the importer) -------------------------------


def read_json_object(path: Path) -> dict[str, Any]:
    """A JSON object from ``path`` (clear `BRDFFormatError` when missing, unreadable or not an object)."""
    return _read_json(path)


def prepare_folder(
    folder: Path, manifest_name: str, wanted: dict[str, Any], keys: Sequence[str], redo_hint: str
) -> None:
    """Create ``folder`` for a database made as ``wanted`` describes, or check that it already is.

    The manifest ``manifest_name`` is written first; a folder whose manifest (or index) differs in
    any of ``keys`` is refused, as is a folder holding other files without one (never reused or
    mixed silently). ``redo_hint`` tells the user what to run instead.
    """
    manifest = folder / manifest_name
    index = folder / INDEX_FILE
    if os.path.lexists(folder) and not folder.is_dir():
        raise BRDFPathError(folder, "is a file, not a folder: a database is a folder (choose another --out)")
    if manifest.exists():
        _check_same(manifest, _read_json(manifest), wanted, keys)
    elif index.exists():
        _check_same(index, _read_json(index), wanted, keys)
    elif folder.exists() and any(p for p in folder.iterdir() if not p.name.startswith(".")):
        raise BRDFFormatError(
            folder,
            f"holds files but no {manifest_name}: not a folder this command made; "
            f"choose an empty or new folder ({redo_hint})",
        )
    ensure_folder(folder)  # refuses, naming it, a file in the way
    if not manifest.exists():
        write_text_atomic(manifest, json.dumps(wanted, indent=2, sort_keys=True) + "\n")


def _check_same(path: Path, found: dict[str, Any], wanted: dict[str, Any], keys: Sequence[str]) -> None:
    if any(found.get(k) != wanted.get(k) for k in keys):
        differ = [k for k in keys if found.get(k) != wanted.get(k)]
        have = ", ".join(f"{k} {found.get(k)!r}" for k in differ)
        want = ", ".join(f"{k} {wanted.get(k)!r}" for k in differ)
        raise BRDFFormatError(
            path,
            f"this database folder was made with {have}; this run needs {want}. "
            "Use another folder (--out DIR) or delete this one; it is never reused silently",
        )


def complete_bin(path: Path) -> bool:
    """Whether ``path`` is a whole UTIA ``.bin`` file (files are written atomically)."""
    try:
        return path.stat().st_size == BIN_SIZE
    except FileNotFoundError:
        return False


def table_facts(path: Path, entry: dict[str, Any], albedo: bool = True) -> dict[str, Any]:
    """``entry`` plus the facts read back from the ``.bin`` at ``path``: file, SHA-256, value range,
    mean RGB, measured anisotropy index and (``albedo``) the largest directional albedo of the table
    as rendered (`brdfval.data.albedo.albedo_summary`, ``max``: what ``brdfval info`` reports),
    with the `ALBEDO_RULE` it was computed by."""
    data = path.read_bytes()
    values = np.frombuffer(data, dtype="<f8").reshape(TABLE_SHAPE)
    table = BRDFTable(values, name=str(entry.get("name", path.stem)))
    out = dict(entry)
    out.update(
        file=path.name,
        sha256=hashlib.sha256(data).hexdigest(),
        min=float(values.min()),
        max=float(values.max()),
        mean_rgb=[float(x) for x in values.reshape(3, -1).mean(axis=1)],
        measured_anisotropy_index=anisotropy_index(table),
    )
    if albedo:
        out["max_albedo"] = float(albedo_summary(table)["max"])
        out["max_albedo_rule"] = ALBEDO_RULE
    return out


def facts_current(entry: dict[str, Any]) -> bool:
    """Whether an index entry's facts were computed by this version's rules (`ALBEDO_RULE`)."""
    return entry.get("max_albedo_rule") == ALBEDO_RULE


def refresh_facts(path: Path, entry_file: Path) -> tuple[dict[str, Any], bool]:
    """The index entry stored at ``entry_file``, its facts computed again from the ``.bin`` at
    ``path`` (and the entry rewritten atomically) when they were written under another rule;
    with whether that happened. Nothing is measured again: the facts are read off the table."""
    entry = read_json_object(entry_file)
    if facts_current(entry):
        return entry, False
    entry = table_facts(path, entry)
    write_text_atomic(entry_file, json.dumps(entry, indent=1) + "\n")
    return entry, True


def write_index(folder: Path, header: dict[str, Any], materials: list[dict[str, Any]]) -> Path:
    """Write ``index.json`` (``header`` keys, ``count``, ``category_counts``, ``materials``) atomically."""
    counts: dict[str, int] = {}
    for c in CLASS_ORDER:
        counts[c] = sum(1 for m in materials if m.get("category") == c)
    for m in materials:
        c = str(m.get("category"))
        if c not in counts:
            counts[c] = sum(1 for x in materials if x.get("category") == c)
    index = {
        "format": DATABASE_FORMAT,
        **header,
        "count": len(materials),
        "category_counts": {k: v for k, v in counts.items() if v},
        "materials": materials,
    }
    return write_text_atomic(folder / INDEX_FILE, json.dumps(index, indent=1) + "\n")


# --- loading -------------------------------------------------------------------------------


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BRDFFormatError(path, "does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc})") from exc
    except json.JSONDecodeError as exc:
        raise BRDFFormatError(path, f"is not valid JSON ({exc.msg} at line {exc.lineno})") from exc
    if not isinstance(data, dict):
        raise BRDFFormatError(path, "is not a JSON object")
    return data


def _missing_index_problem(folder: Path) -> str:
    """What to tell a user whose folder has no ``index.json``."""
    if (folder / BUILD_MANIFEST).exists():
        return (
            "does not exist: the built-in database in this folder is not complete (a build writes "
            f"the index last); run `brdfval db synth --out {folder}` to complete it"
        )
    if (folder / IMPORT_MANIFEST).exists():
        return (
            "does not exist: the import into this folder did not finish (the index is written last); "
            "rerun the same `brdfval db import ... --out` command to complete it"
        )
    tables = sorted(p.name for p in folder.iterdir() if p.suffix.lower() in TABLE_EXTENSIONS)
    if tables:
        shown = ", ".join(tables[:3]) + (", ..." if len(tables) > 3 else "")
        return (
            f"does not exist: the folder holds {len(tables)} BRDF table file(s) ({shown}) but is not a "
            f"brdfval database; make one from them with `brdfval db import {folder} --out DIR`"
        )
    return (
        "does not exist: the folder is not a brdfval database (build one with `brdfval db synth --out "
        "DIR` or import a collection with `brdfval db import SRC --out DIR`)"
    )


def read_index(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check ``index.json`` of a database folder (clear `BRDFFormatError` when bad).

    Checked: the format, a ``materials`` list, and in every entry a non-empty string ``name``,
    ``category`` and ``file``, the file a plain name in the folder (not a path, which would read
    a table from elsewhere), the names distinct (a repeated one would hide a material). A damaged
    index is refused naming it, never read as another database (issue 15; property tests in
    ``tests/data/database/test_database_index_properties.py``).
    """
    folder = Path(folder)
    path = folder / INDEX_FILE
    if folder.is_dir() and not path.exists():
        raise BRDFFormatError(path, _missing_index_problem(folder))
    index = _read_json(path)
    if index.get("format") != DATABASE_FORMAT:
        raise BRDFFormatError(path, f"is not a brdfval database index (format {index.get('format')!r})")
    materials = index.get("materials")
    if not isinstance(materials, list):
        raise BRDFFormatError(path, "has no 'materials' list")
    required = ("name", "category", "file")
    seen: dict[str, int] = {}
    for k, m in enumerate(materials):
        if not isinstance(m, dict) or any(key not in m for key in required):
            raise BRDFFormatError(path, f"material entry {k} lacks one of the keys {required}")
        for key in required:
            if not isinstance(m[key], str) or not m[key]:
                raise BRDFFormatError(path, f"material entry {k} has {key} {m[key]!r}, not a non-empty "
                                            "string")
        # a table is a file of the folder itself (the writers record ``path.name``): a path
        # would read a table from elsewhere, or the folder itself
        file = m["file"]
        if "/" in file or "\\" in file or file in (".", "..") or "\0" in file:
            raise BRDFFormatError(path, f"material entry {k} ({m['name']!r}) names the table file {file!r}, "
                                        "not a file name in the database folder")
        if m["name"] in seen:
            raise BRDFFormatError(path, f"material entries {seen[m['name']]} and {k} have the same name "
                                        f"{m['name']!r}: one of them would be lost")
        seen[m["name"]] = k
    return index


class _Arrays:
    """Values of the materials of one loaded index, read once when first asked for."""

    def __init__(self, files: list[Path]) -> None:
        self.files = files
        self._values: NDArray | None = None
        self._luminance: NDArray | None = None

    def read_one(self, k: int) -> NDArray:
        path = self.files[k]
        try:
            data = np.fromfile(path, dtype="<f8")
        except OSError as exc:
            raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
        if data.size * 8 != BIN_SIZE:
            raise BRDFFormatError(path, f"has {data.size * 8} bytes; a UTIA .bin table is {BIN_SIZE}")
        bad = ~np.isfinite(data)
        if bad.any():  # as read_bin refuses it: a damaged table must not enter db.values
            raise BRDFFormatError(
                path, f"holds {int(bad.sum())} NaN or infinite value(s) (first at flat index "
                      f"{int(np.flatnonzero(bad)[0])}): damaged; rerun the command that made the folder "
                      "(`brdfval db synth --out` or the same `brdfval db import`): it rewrites such a table")
        return data.reshape(TABLE_SHAPE)

    @property
    def values(self) -> NDArray:
        if self._values is None:
            out = np.empty((len(self.files),) + TABLE_SHAPE, dtype=np.float64)
            for k in range(len(self.files)):
                out[k] = self.read_one(k)
            self._values = out
        return self._values

    @property
    def luminance(self) -> NDArray:
        if self._luminance is None:
            self._luminance = luminance(self.values, axis=1)
        return self._luminance


class Database:
    """A loaded database: materials by name or position, all values as one array when needed.

    Attributes
    ----------
    names
        Material names in global order.
    metadata
        ``name -> index.json entry`` (category, anisotropy, highlights, two_colors,
        rotation_deg, params, sha256, ...).
    path
        The database folder.

    Notes
    -----
    ``db[k]`` with an integer is the ``k``-th material of this view (0-based, negative allowed);
    ``db["m076_fabric111"]`` by name. `values` (``(N, 3, 6, 48, 6, 48)``, about 2 MB per material)
    is read once and shared by `subset` / `without` views (a view's own array is a copy of its rows,
    made once).
    """

    def __init__(
        self,
        path: Path,
        names: list[str],
        metadata: dict[str, dict[str, Any]],
        arrays: _Arrays,
        rows: list[int],
        info: dict[str, Any] | None = None,
    ) -> None:
        self.path = path
        self.names = list(names)
        self.metadata = {n: metadata[n] for n in self.names}
        self.info = dict(info or {})
        self._arrays = arrays
        self._rows = list(rows)
        self._pos = {n: k for k, n in enumerate(self.names)}
        self._values: NDArray | None = None
        self._luminance: NDArray | None = None

    # --- container ---------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.names)

    def __contains__(self, name: object) -> bool:
        return name in self._pos

    def __iter__(self) -> Iterator[BRDFTable]:
        for k in range(len(self)):
            yield self[k]

    def position(self, key: int | str) -> int:
        """0-based position in this view of a material given by name or position."""
        if isinstance(key, str):
            if key not in self._pos:
                raise KeyError(f"no material {key!r} in the database at {self.path} ({len(self)} materials)")
            return self._pos[key]
        k = int(key)
        if not -len(self) <= k < len(self):
            raise IndexError(f"material position {key} is outside 0..{len(self) - 1}")
        return k % len(self)

    def __getitem__(self, key: int | str) -> BRDFTable:
        k = self.position(key)
        name = self.names[k]
        if self._arrays._values is not None:
            values = self._arrays._values[self._rows[k]].copy()
        else:
            values = np.array(self._arrays.read_one(self._rows[k]))
        meta = dict(self.metadata[name])
        meta["source"] = str(self._arrays.files[self._rows[k]])
        meta.pop("name", None)
        return BRDFTable(values, name=name, metadata=meta)

    def __repr__(self) -> str:
        return f"Database({len(self)} materials at {self.path})"

    # --- arrays ------------------------------------------------------------------------
    def _whole(self) -> bool:
        return self._rows == list(range(len(self._arrays.files)))

    @property
    def values(self) -> NDArray:
        """All values ``(N, 3, 6, 48, 6, 48)`` float64 (read once; do not modify)."""
        if self._whole():
            return self._arrays.values
        if self._values is None:
            self._values = self._arrays.values[self._rows]
        return self._values

    @property
    def luminance(self) -> NDArray:
        """Luminance ``(N, 6, 48, 6, 48)`` (Rec.709 Y weights), computed once."""
        if self._whole():
            return self._arrays.luminance
        if self._luminance is None:
            self._luminance = self._arrays.luminance[self._rows]
        return self._luminance

    # --- views -------------------------------------------------------------------------
    def subset(self, names: Iterable[str]) -> Database:
        """View of the given materials (kept in this database's order)."""
        wanted = list(names)
        missing = [n for n in wanted if n not in self._pos]
        if missing:
            raise KeyError(f"not in the database at {self.path}: {', '.join(missing[:5])}")
        keep = set(wanted)
        chosen = [n for n in self.names if n in keep]
        return Database(
            self.path,
            chosen,
            self.metadata,
            self._arrays,
            [self._rows[self._pos[n]] for n in chosen],
            self.info,
        )

    def without(self, name: str | Iterable[str]) -> Database:
        """Leave-one-out view: every material except ``name`` (or except each of several)."""
        drop = {name} if isinstance(name, str) else set(name)
        missing = drop - set(self.names)
        if missing:
            raise KeyError(f"not in the database at {self.path}: {', '.join(sorted(missing))}")
        return self.subset([n for n in self.names if n not in drop])

    def categories(self) -> dict[str, list[str]]:
        """``category -> names`` (classes of Table 1 in the database's order; empty ones left out)."""
        out: dict[str, list[str]] = {}
        for n in self.names:
            out.setdefault(self.metadata[n]["category"], []).append(n)
        order = {c: k for k, c in enumerate(CLASS_ORDER)}
        return dict(sorted(out.items(), key=lambda kv: order.get(kv[0], len(order))))

    def verify(self) -> None:
        """Check every file against the SHA-256 recorded in ``index.json``.

        Raises `BRDFFormatError` naming the first file whose content changed since it was built.
        """
        for k, name in enumerate(self.names):
            path = self._arrays.files[self._rows[k]]
            want = self.metadata[name].get("sha256")
            if want and hashlib.sha256(path.read_bytes()).hexdigest() != want:
                raise BRDFFormatError(
                    path,
                    f"content differs from the checksum in {self.path / INDEX_FILE} "
                    "(damaged or edited); delete it and rerun the command that made the folder",
                )

    @property
    def template(self) -> str | None:
        """Name of the alignment template material when present: the index's
        ``alignment_template`` (imported databases, ``--template``), else the material marked as
        template candidate (the built-in `DEFAULT_ALIGNMENT_TEMPLATE`)."""
        named = self.info.get("alignment_template")
        if isinstance(named, str) and named in self._pos:
            return named
        for n in self.names:
            if self.metadata[n].get("template_candidate"):
                return n
        return None


def load_database(
    path: str | os.PathLike[str] | None = None, names: list[str] | None = None, build: bool = False
) -> Database:
    """Open a database folder (built-in or imported); never builds one.

    Parameters
    ----------
    path
        Folder (or its ``index.json``). ``None``: `default_database_path` (seed 0), which must
        have been built (`brdfval.databases.default_database` builds it, as does
        ``brdfval db synth``).
    names
        Load only these materials.
    build
        Kept for compatibility: ``True`` is refused (building belongs to `brdfval.databases`).

    Raises
    ------
    BRDFFormatError
        The folder is missing, has no ``index.json`` (a folder of tables is told to run
        ``brdfval db import``), the index is damaged, or a ``.bin`` it lists is missing.
    """
    if build:
        raise BRDFValueError(
            "load_database does not build databases; use brdfval.databases.default_database() "
            "(or `brdfval db synth`) to build the built-in one"
        )
    if path is None:
        folder = default_database_path(0)
        if not (folder / INDEX_FILE).exists():
            raise BRDFFormatError(
                folder,
                "the built-in database is not built here yet; build it with `brdfval db synth` "
                "(about 3 minutes on 2 cores) or brdfval.databases.default_database(), or pass a "
                "database folder (--db DIR)",
            )
    else:
        folder = Path(path).expanduser()
        if folder.name == INDEX_FILE and folder.is_file():
            folder = folder.parent
    if not folder.exists():
        raise BRDFFormatError(
            folder,
            "does not exist (build the built-in database with `brdfval db synth "
            "--out DIR`, or import a collection with `brdfval db import SRC --out DIR`)",
        )
    index = read_index(folder)
    entries = {m["name"]: m for m in index["materials"]}
    order = [m["name"] for m in index["materials"]]
    if names is not None:
        unknown = [n for n in names if n not in entries]
        if unknown:
            raise BRDFValueError(
                f"material(s) {', '.join(unknown[:5])} are not in the database at {folder} "
                f"({len(order)} materials)"
            )
        keep = set(names)
        order = [n for n in order if n in keep]
    files = []
    for n in order:
        file = folder / entries[n]["file"]
        if not file.is_file():
            raise BRDFFormatError(
                file,
                f"is listed in {folder / INDEX_FILE} but missing; rerun the command that made "
                f"the folder (`brdfval db synth --out {folder}` or the same `brdfval db import`)",
            )
        files.append(file)
    info = {k: v for k, v in index.items() if k != "materials"}
    return Database(folder, order, entries, _Arrays(files), list(range(len(order))), info)
