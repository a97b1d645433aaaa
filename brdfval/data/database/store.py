"""Building, caching and loading the built-in database: ``.bin`` files plus ``index.json``.

A database folder holds one UTIA ``.bin`` file per material (SPEC.md layout), ``build.json`` (the
generator version, seed and noise the folder is built with, written first) and ``index.json`` (every
material's name, category, Table-1 properties, true rotation, model parameters, checksum and value
range; written last). Each ``.bin`` is written atomically, so an interrupted build leaves only whole
files: a rerun builds just what is missing. A folder built by another generator version, seed or
noise level is refused, never silently reused or mixed.

The default folder is ``platformdirs.user_cache_dir("brdfval")/db-v<GENERATOR_VERSION>-s<seed>``;
the environment variable ``BRDFVAL_DB`` overrides it.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import threading
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from brdfval.data.database.anisotropy import anisotropy_index
from brdfval.data.database.catalogue import (
    CLASS_ORDER,
    DEFAULT_ALIGNMENT_TEMPLATE,
    GENERATOR_VERSION,
    MaterialSpec,
    material_names,
    material_spec,
)
from brdfval.data.database.synth import synthesize_spec
from brdfval.data.formats._atomic import write_text_atomic
from brdfval.data.formats.utia_bin import BIN_SIZE, write_bin
from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.table import BRDFTable, luminance
from brdfval.errors import BRDFFormatError, BRDFValueError

__all__ = [
    "INDEX_FILE",
    "MANIFEST_FILE",
    "DATABASE_FORMAT",
    "Database",
    "default_database_path",
    "build_database",
    "load_database",
    "read_index",
]

INDEX_FILE = "index.json"
MANIFEST_FILE = "build.json"
DATABASE_FORMAT = "brdfval-database"


def default_database_path(seed: int = 0) -> Path:
    """Folder of the cached database: ``$BRDFVAL_DB`` if set, else the user cache folder.

    ``platformdirs.user_cache_dir("brdfval") / f"db-v{GENERATOR_VERSION}-s{seed}"``.
    """
    env = os.environ.get("BRDFVAL_DB")
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("brdfval")) / f"db-v{GENERATOR_VERSION}-s{int(seed)}"


# --- building ------------------------------------------------------------------------------


def _file_facts(path: Path, spec: MaterialSpec) -> dict[str, Any]:
    """Index entry of one built material: its spec plus facts read back from the file."""
    data = path.read_bytes()
    values = np.frombuffer(data, dtype="<f8").reshape(TABLE_SHAPE)
    table = BRDFTable(values, name=spec.name)
    entry = spec.to_json()
    entry.update(
        file=path.name,
        sha256=hashlib.sha256(data).hexdigest(),
        min=float(values.min()),
        max=float(values.max()),
        mean_rgb=[float(x) for x in values.reshape(3, -1).mean(axis=1)],
        measured_anisotropy_index=anisotropy_index(table),
    )
    return entry


def _build_one(folder: str, index: int, seed: int, noise: float) -> dict[str, Any]:
    """Synthesise material ``index`` and write its ``.bin`` atomically (runs in a worker)."""
    spec = material_spec(index, seed)
    table = synthesize_spec(spec, noise=noise)
    path = Path(folder) / f"{spec.name}.bin"
    write_bin(table, path)
    return _file_facts(path, spec)


def _pool_context() -> multiprocessing.context.BaseContext:
    """``fork`` when this process runs no other thread (fast: nothing is imported again), else
    ``spawn`` (forking a process with other threads, such as Mitsuba's, can deadlock). tqdm's
    sleeping monitor thread does not count: the workers never touch tqdm."""
    main = threading.main_thread()
    others = [t for t in threading.enumerate() if t is not main and t.name != "tqdm_monitor"]
    if not others and "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def _manifest(seed: int, noise: float) -> dict[str, Any]:
    return {"format": DATABASE_FORMAT, "generator_version": GENERATOR_VERSION, "seed": int(seed),
            "noise": float(noise)}


def _check_same_build(path: Path, found: dict[str, Any], wanted: dict[str, Any]) -> None:
    keys = ("generator_version", "seed", "noise")
    if any(found.get(k) != wanted[k] for k in keys):
        have = ", ".join(f"{k} {found.get(k)!r}" for k in keys)
        want = ", ".join(f"{k} {wanted[k]!r}" for k in keys)
        raise BRDFFormatError(
            path,
            f"this database folder was built with {have}; this build needs {want}. "
            "Use another folder (--out DIR) or delete this one; it is never reused silently",
        )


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


def _prepare_folder(folder: Path, seed: int, noise: float) -> None:
    wanted = _manifest(seed, noise)
    manifest = folder / MANIFEST_FILE
    index = folder / INDEX_FILE
    if manifest.exists():
        _check_same_build(manifest, _read_json(manifest), wanted)
    elif index.exists():
        _check_same_build(index, _read_json(index), wanted)
    elif folder.exists() and any(p for p in folder.iterdir() if not p.name.startswith(".")):
        raise BRDFFormatError(
            folder, f"holds files but no {MANIFEST_FILE}: not a brdfval database folder; "
            "choose an empty or new folder (--out DIR)",
        )
    folder.mkdir(parents=True, exist_ok=True)
    if not manifest.exists():
        write_text_atomic(manifest, json.dumps(wanted, indent=2) + "\n")


def _select(all_names: list[str], names: Sequence[str] | None) -> list[str]:
    if names is None:
        return list(all_names)
    unknown = [n for n in names if n not in set(all_names)]
    if unknown:
        raise BRDFValueError(
            f"unknown material name(s) {', '.join(map(repr, unknown[:5]))}; names look like "
            f"{all_names[0]} (see `brdfval db list`)"
        )
    wanted = set(names)
    return [n for n in all_names if n in wanted]


def _complete_bin(path: Path) -> bool:
    try:
        return path.stat().st_size == BIN_SIZE
    except FileNotFoundError:
        return False


def build_database(
    out: str | os.PathLike[str] | None = None,
    seed: int = 0,
    workers: int = 2,
    progress: bool = True,
    names: list[str] | None = None,
    noise: float = 0.0,
) -> Path:
    """Build (or complete) the synthetic database folder and return its path.

    Parameters
    ----------
    out
        Folder; ``None`` is `default_database_path` of ``seed``.
    seed
        Database seed (model parameters and specimen rotations).
    workers
        Processes synthesising in parallel (a pool of ``spawn``-ed workers; 1 = in this process).
    progress
        Show a tqdm bar (count, rate, time left).
    names
        Build only these materials (others already in the folder are kept and indexed).
    noise
        Relative measurement noise of every material (0 = none); part of the folder's identity.

    Returns
    -------
    Path
        The folder. Only missing ``.bin`` files are synthesised; ``index.json`` is rewritten last
        and lists every material present.

    Raises
    ------
    BRDFFormatError
        The folder was built with another generator version, seed or noise, or is not a database
        folder.
    """
    folder = Path(out).expanduser() if out is not None else default_database_path(seed)
    _prepare_folder(folder, seed, noise)
    all_names = material_names()
    todo = [material_spec(n, seed) for n in _select(all_names, names)
            if not _complete_bin(folder / f"{n}.bin")]
    entries: dict[str, dict[str, Any]] = {}
    if todo:
        from tqdm.auto import tqdm

        bar = None
        try:
            if workers <= 1 or len(todo) <= 2:
                bar = _bar(tqdm, len(todo), folder, progress)
                for s in todo:
                    entries[s.name] = _build_one(str(folder), s.index, seed, noise)
                    bar.update()
            else:
                n_workers = min(workers, len(todo))
                with ProcessPoolExecutor(max_workers=n_workers, mp_context=_pool_context()) as pool:
                    pending = {pool.submit(_build_one, str(folder), s.index, seed, noise) for s in todo}
                    bar = _bar(tqdm, len(todo), folder, progress)  # its monitor thread after the fork
                    try:
                        while pending:
                            done, pending = wait(pending, return_when=FIRST_COMPLETED)
                            for future in done:
                                entry = future.result()
                                entries[entry["name"]] = entry
                                bar.update()
                    except BaseException:
                        for future in pending:
                            future.cancel()
                        raise
        finally:
            if bar is not None:
                bar.close()
    if not todo and _index_is_current(folder, all_names):
        return folder
    _write_index(folder, all_names, seed, noise, entries)
    return folder


def _index_is_current(folder: Path, all_names: list[str]) -> bool:
    """Whether ``index.json`` lists exactly the whole ``.bin`` files present (nothing to rewrite)."""
    try:
        listed = [m["name"] for m in _read_json(folder / INDEX_FILE)["materials"]]
    except (BRDFFormatError, KeyError, TypeError):
        return False
    return listed == [n for n in all_names if _complete_bin(folder / f"{n}.bin")]


def _bar(tqdm, total: int, folder: Path, progress: bool):
    return tqdm(total=total, unit="material", desc=f"synthesising into {folder.name}", disable=not progress,
                dynamic_ncols=True)


def _write_index(
    folder: Path, all_names: list[str], seed: int, noise: float, fresh: dict[str, dict[str, Any]]
) -> None:
    materials = []
    for name in all_names:
        path = folder / f"{name}.bin"
        if name in fresh:
            materials.append(fresh[name])
        elif _complete_bin(path):
            materials.append(_file_facts(path, material_spec(name, seed)))
    counts = {c: sum(1 for m in materials if m["category"] == c) for c in CLASS_ORDER}
    index = dict(_manifest(seed, noise))
    index.update(
        count=len(materials),
        complete=len(materials) == len(all_names),
        default_alignment_template=DEFAULT_ALIGNMENT_TEMPLATE,
        category_counts=counts,
        materials=materials,
    )
    write_text_atomic(folder / INDEX_FILE, json.dumps(index, indent=1) + "\n")


# --- loading -------------------------------------------------------------------------------


def read_index(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check ``index.json`` of a database folder (clear `BRDFFormatError` when bad)."""
    folder = Path(folder)
    path = folder / INDEX_FILE
    if folder.is_dir() and not path.exists():
        raise BRDFFormatError(
            path, "does not exist: the folder is not a built database (an interrupted build writes "
            "it last); run `brdfval db synth --out DIR` to complete it",
        )
    index = _read_json(path)
    if index.get("format") != DATABASE_FORMAT:
        raise BRDFFormatError(path, f"is not a brdfval database index (format {index.get('format')!r})")
    materials = index.get("materials")
    if not isinstance(materials, list):
        raise BRDFFormatError(path, "has no 'materials' list")
    required = ("name", "category", "file")
    for k, m in enumerate(materials):
        if not isinstance(m, dict) or any(key not in m for key in required):
            raise BRDFFormatError(path, f"material entry {k} lacks one of the keys {required}")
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
        self, path: Path, names: list[str], metadata: dict[str, dict[str, Any]], arrays: _Arrays,
        rows: list[int], info: dict[str, Any] | None = None,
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
        return Database(self.path, chosen, self.metadata, self._arrays,
                        [self._rows[self._pos[n]] for n in chosen], self.info)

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
                raise BRDFFormatError(path, f"content differs from the checksum in {self.path / INDEX_FILE} "
                                      "(damaged or edited); delete it and run `brdfval db synth` again")

    @property
    def template(self) -> str | None:
        """Name of the alignment template material when present (`DEFAULT_ALIGNMENT_TEMPLATE`)."""
        for n in self.names:
            if self.metadata[n].get("template_candidate"):
                return n
        return None


def load_database(
    path: str | os.PathLike[str] | None = None, names: list[str] | None = None, build: bool = True
) -> Database:
    """Open a database folder.

    Parameters
    ----------
    path
        Folder (or its ``index.json``). ``None``: `default_database_path` (seed 0), built first when
        missing and ``build`` is true.
    names
        Load only these materials.
    build
        Whether a missing default database may be built (about a minute on 2 cores).

    Raises
    ------
    BRDFFormatError
        ``index.json`` missing or damaged, or a ``.bin`` it lists missing (the file is named).
    """
    if path is None:
        folder = default_database_path(0)
        if build and not (folder / INDEX_FILE).exists():
            build_database(folder, seed=0)
    else:
        folder = Path(path).expanduser()
        if folder.name == INDEX_FILE and folder.is_file():
            folder = folder.parent
    if not folder.exists():
        raise BRDFFormatError(folder, "does not exist (build it with `brdfval db synth --out DIR`)")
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
                file, f"is listed in {folder / INDEX_FILE} but missing; rebuild with "
                f"`brdfval db synth --out {folder}`",
            )
        files.append(file)
    info = {k: v for k, v in index.items() if k != "materials"}
    return Database(folder, order, entries, _Arrays(files), list(range(len(order))), info)

