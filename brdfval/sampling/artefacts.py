"""Content-addressed results: every stored artefact is filed under a key of everything that made it.

A stored result (a pattern shared by many experiment tasks, such as the adaptive pattern of a
database material or the uniform and global patterns of a count, and every task record of
`brdfval.experiments.evaluate`) is keyed by the SHA-256 of

* its parameters (the method's parameter dataclass, and the count and material in its path),
* what it was computed from: for a pattern of one material (``PatternProducer.per_material``:
  Algorithm 1 on that material, Section 6) the material's name and its own table
  (`table_digest`, the SHA-256 of its values as little-endian float64, which is the SHA-256 of
  its UTIA ``.bin`` file); for a pattern of the whole database (the uniform tuning, the global
  pattern) the database's identity (`database_digest`, the SHA-256 of its ``index.json``, which
  lists every material's name, properties and checksum), and
* the identity of the code that made it (`code_identity`): a hash over the source of the named
  modules and of every ``brdfval`` module they import, directly or through others, imports
  inside functions included. Docstrings, comments and layout are left out (the hash is over the
  syntax tree), so only a change of the code itself gives a new key.

So a material's adaptive pattern computed in an experiment on one database is found again by an
experiment on any other database that holds the same table under the same name (the main job's
72-material training database and the 150-material built-in one, sharing a cache folder), and a
changed table invalidates that material's patterns only.

A changed input gives a new key and so a new file; a file is never reused for other inputs, and
there is no revision number to bump by hand. The layout of an `ArtefactStore`::

    ROOT/<producer>/<key16>/key.json                  what the folder's key was made of (for people)
    ROOT/<producer>/<key16>/<count>.json              one pattern for the database (uniform, global)
    ROOT/<producer>/<key16>/<count>/<material>.<sha16>.json
                                                      one pattern per material (adaptive); <sha16>:
                                                      the first 16 hex digits of its table's digest

For a per-material producer ``<key16>`` is made of the producer, its parameters and its code (no
database); for a database-wide one of those and the database's identity. Stores written before
per-material keys (adaptive patterns at ``<count>/<material>.json``, in a folder whose
key held the database's digest) are not read: their folders have other keys, so their patterns
are computed again under the new layout, and the old files are left where they are (they are not
this code's to delete; remove ``ROOT/adaptive/<key16>`` folders without ``.<sha16>`` file names by
hand to reclaim the space).

``ROOT`` is ``DB_DIR/templates`` for ``brdfval sample`` (`default_store_root`) and the
experiment's cache folder (``OUT/cache/``, or ``--cache``) for ``brdfval evaluate``.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import sys
from collections.abc import Callable, Iterable, Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import platformdirs

from brdfval.data.formats._atomic import write_text_atomic
from brdfval.data.formats.pattern import SamplingPattern, read_pattern, write_pattern
from brdfval.errors import BRDFFormatError, BRDFValueError
from brdfval.sampling.method import Artefact, PatternProducer

__all__ = [
    "ArtefactStore",
    "code_identity",
    "code_manifest",
    "content_key",
    "database_digest",
    "damaged_entry",
    "default_store_root",
    "module_closure",
    "clear_identity_cache",
    "table_digest",
]

#: Packages whose modules count towards a code identity (third-party code is pinned by version).
_PACKAGE = "brdfval"
_SOURCE_ROOT = Path(__file__).resolve().parents[2]


def content_key(parts: Mapping[str, Any]) -> str:
    """SHA-256 of ``parts`` as canonical JSON (sorted keys; tuples as lists)."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()


def table_digest(values: Any) -> str:
    """SHA-256 of one material's table: its values as little-endian float64 in the UTIA order.

    ``values`` is a `brdfval.data.table.BRDFTable` or its ``(3, 6, 48, 6, 48)`` array. For a
    table read from a UTIA ``.bin`` file this is the SHA-256 of the file (the ``sha256`` its
    database's index records), computed from the values actually read, so a table edited after
    its index was written still gets its own key.
    """
    array = np.ascontiguousarray(getattr(values, "values", values), dtype="<f8")
    return hashlib.sha256(array.tobytes()).hexdigest()


def database_digest(db_path: str | os.PathLike[str]) -> str:
    """SHA-256 of a database folder's ``index.json`` (its identity)."""
    index = Path(db_path) / "index.json"
    try:
        return hashlib.sha256(index.read_bytes()).hexdigest()
    except OSError as exc:
        raise BRDFFormatError(index, f"cannot be read ({exc.strerror or exc})") from exc


def default_store_root(db_path: str | os.PathLike[str]) -> Path:
    """``DB_DIR/templates`` when writable, else the user cache folder keyed by the database digest."""
    root = Path(db_path) / "templates"
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = root / ".write-test"
        probe.write_text("", encoding="utf-8")
        probe.unlink()
        return root
    except OSError:
        return Path(platformdirs.user_cache_dir("brdfval")) / "templates" / database_digest(db_path)[:16]


# --- code identity -------------------------------------------------------------------------------


def _module_file(name: str) -> Path | None:
    """Source file of a module: a ``brdfval`` module by its path, any other one if imported."""
    if name == _PACKAGE or name.startswith(_PACKAGE + "."):
        base = _SOURCE_ROOT.joinpath(*name.split("."))
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                return candidate
        return None
    module = sys.modules.get(name)
    origin = getattr(module, "__file__", None)
    return Path(origin) if origin and origin.endswith(".py") else None


def _read_source(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def _strip_docstrings(tree: ast.AST) -> ast.AST:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None),
                                                                       ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
    return tree


@lru_cache(maxsize=512)
def _parsed(name: str) -> tuple[str, tuple[str, ...]]:
    """``(digest of the module's code, brdfval modules it imports)``; ``("", ())`` when unknown."""
    path = _module_file(name)
    if path is None:
        return "", ()
    tree = ast.parse(_read_source(path), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    imported: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            imported.add(module)
            # ``from package import submodule`` depends on the submodule itself
            imported.update(f"{module}.{alias.name}" for alias in node.names
                            if _module_file(f"{module}.{alias.name}") is not None)
    own = tuple(sorted(m for m in imported if m == _PACKAGE or m.startswith(_PACKAGE + ".")))
    digest = hashlib.sha256(ast.dump(_strip_docstrings(tree), include_attributes=False).encode()).hexdigest()
    return digest, own


def module_closure(modules: Iterable[str]) -> list[str]:
    """The named modules and every ``brdfval`` module they import, directly or not, sorted."""
    seen: set[str] = set()
    todo = list(modules)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(_parsed(name)[1])
    return sorted(seen)


def code_manifest(modules: Iterable[str]) -> dict[str, str]:
    """``{module: digest}`` of `module_closure` (16 hex digits each; unknown modules: ``""``)."""
    return {name: _parsed(name)[0][:16] for name in module_closure(modules)}


def code_identity(modules: Iterable[str]) -> str:
    """SHA-256 identifying the code of ``modules`` and of the ``brdfval`` modules they depend on.

    Editing any module in `module_closure` (anything but its docstrings and comments) changes it;
    editing a module they do not import leaves it unchanged. Sources are read once per process
    (`clear_identity_cache` reads them again).
    """
    return _code_identity(tuple(modules))


@lru_cache(maxsize=256)
def _code_identity(modules: tuple[str, ...]) -> str:
    return content_key(code_manifest(modules))


def clear_identity_cache() -> None:
    """Forget parsed sources (after editing modules in a running process, e.g. in tests)."""
    _parsed.cache_clear()
    _code_identity.cache_clear()


# --- the store -------------------------------------------------------------------------------------


def damaged_entry(path: str | os.PathLike[str], problem: str) -> BRDFFormatError:
    """The error of a damaged stored pattern: what is wrong and what to do (it is never replaced
    without asking: the store overwrites only files of the kind it writes)."""
    return BRDFFormatError(path, f"{problem}: a damaged entry of the pattern cache; remove the file and run "
                                 "again to compute it anew")


class ArtefactStore:
    """Shared patterns on disk, each under its content key (see the module docstring).

    Parameters
    ----------
    root
        Folder of the store.
    database
        Identity of the database the database-wide patterns are computed on (`database_digest`);
        ``None`` for patterns of tables that are not a database's.
    tables
        The table of a material by name (a function or a mapping): the per-material patterns are
        keyed by its `table_digest`. ``None``: set by the `brdfval.sampling.resources.Resources`
        the store serves (its ``table``), so that a pattern is keyed by the very table it is
        computed from.

    Attributes
    ----------
    hits, misses
        How many patterns `load` read and `save` wrote (a count of computations, for tests and
        benchmarks; per process).
    """

    def __init__(self, root: str | os.PathLike[str], database: str | None,
                 tables: Callable[[str], Any] | Mapping[str, Any] | None = None) -> None:
        self.root = Path(root)
        self.database = database
        self.tables = tables
        self.hits = 0
        self.misses = 0
        self._keys: dict[tuple, tuple[str, dict[str, Any]]] = {}
        self._digests: dict[str, str] = {}

    def _key(self, producer: PatternProducer, parameters: tuple) -> tuple[str, dict[str, Any]]:
        """Key of the folder of ``producer``'s patterns with ``parameters`` (and what made it)."""
        code = code_identity(producer.modules)
        cached = (producer.name, parameters, code)
        if cached not in self._keys:
            parts: dict[str, Any] = {"producer": producer.name, "parameters": dict(parameters), "code": code}
            if producer.per_material:
                # each file is keyed by its own material's table (its name): no database in the key
                parts["material"] = "the table of each file's material (table_digest, in its name)"
            else:
                parts["database"] = self.database
            self._keys[cached] = (content_key(parts), parts)
        return self._keys[cached]

    def material_digest(self, name: str) -> str:
        """`table_digest` of material ``name``'s table (from ``tables``; computed once per store)."""
        if name not in self._digests:
            if self.tables is None:
                raise BRDFValueError(f"the artefact store at {self.root} cannot key the pattern of material "
                                     f"{name!r}: it was given no tables to read it from")
            table = self.tables[name] if isinstance(self.tables, Mapping) else self.tables(name)
            self._digests[name] = table_digest(table)
        return self._digests[name]

    def forget_material(self, name: str) -> None:
        """Read material ``name``'s table again when next keying its patterns (it was replaced)."""
        self._digests.pop(name, None)

    def key(self, artefact: Artefact) -> str:
        """The content key of ``artefact`` (its parameters, code and database; for a per-material
        artefact its folder's key with its material's name and `table_digest`)."""
        folder_key = self._key(artefact.producer, artefact.parameters)[0]
        if not artefact.producer.per_material:
            return folder_key
        return content_key({"folder": folder_key, "material": artefact.material,
                            "table": self.material_digest(str(artefact.material))})

    def folder(self, artefact: Artefact) -> Path:
        return self.root / artefact.producer.name / self._key(artefact.producer, artefact.parameters)[0][:16]

    def path(self, artefact: Artefact) -> Path:
        """Where ``artefact`` is stored."""
        folder = self.folder(artefact)
        if not artefact.producer.per_material:
            return folder / f"{int(artefact.count)}.json"
        if artefact.material is None:
            raise BRDFValueError(f"a {artefact.producer.name} pattern is one material's: it names none")
        digest = self.material_digest(str(artefact.material))
        return folder / str(int(artefact.count)) / f"{artefact.material}.{digest[:16]}.json"

    def has(self, artefact: Artefact) -> bool:
        return self.path(artefact).is_file()

    def load(self, artefact: Artefact) -> SamplingPattern:
        """The stored pattern; a damaged file is one error naming it and the way out."""
        path = self.path(artefact)
        try:
            pattern = read_pattern(path)
        except BRDFFormatError as exc:
            raise damaged_entry(path, exc.problem) from exc
        self.hits += 1
        return pattern

    def damaged(self, artefact: Artefact) -> BRDFFormatError | None:
        """The error of a stored file of ``artefact`` that cannot be read (None: absent or sound)."""
        path = self.path(artefact)
        if not path.is_file():
            return None
        try:
            read_pattern(path)
        except BRDFFormatError as exc:
            return damaged_entry(path, exc.problem)
        return None

    def save(self, artefact: Artefact, pattern: SamplingPattern) -> Path:
        """Store ``pattern`` as ``artefact`` (atomically), with the folder's ``key.json``."""
        folder = self.folder(artefact)
        manifest = folder / "key.json"
        if not manifest.is_file():
            key, parts = self._key(artefact.producer, artefact.parameters)
            doc = {**parts, "key": key, "modules": code_manifest(artefact.producer.modules)}
            write_text_atomic(manifest, json.dumps(doc, indent=1, sort_keys=True, default=str) + "\n")
        path = write_pattern(pattern, self.path(artefact))
        self.misses += 1
        return path
