"""Real collections as databases: ``brdfval db import SRC... --out DIR``.

Each source is a file or a folder of files:

==========================  ==================================================================
source                      read as
==========================  ==================================================================
``.bin``                    UTIA table (SPEC.md layout)
``.exr``                    UTIA OpenEXR mosaic
``.binary``                 MERL isotropic BRDF, tabulated onto the grid
``.bsdf``                   RGL-EPFL tensor file, through Mitsuba's ``measured`` BSDF
``.npz`` / ``.csv``         raw 81 x 81 measurement (`brdfval.preprocessing.raw`), resampled on
                            import (`brdfval.preprocessing.resample`, highlight-aware)
capture run folder          its ``table.bin`` (a folder holding ``run.json`` and ``table.bin``)
==========================  ==================================================================

A folder is searched one level deep (its files and the capture runs in it); files of other kinds
are skipped and reported. The material's name is the file's stem (a run: ``run.json``'s
``material``, else the folder's name); a name ``mNNN_<class><NN>`` gives the class, otherwise it
is ``unknown`` unless the CSV given with ``--categories`` (columns ``name,category[,anisotropy,
highlights,two_colors]``) names it.

The output is the database layout brdfval already uses (`brdfval.data.database.store`): one
``.bin`` per material and ``index.json`` with, per material, class, measured anisotropy index, the
rotation estimate against the alignment template (the paper's ``s-hat``, Section 5;
``--template NAME`` picks an imported material, else the built-in ``m076_fabric111`` model), the
table's checksum and largest directional albedo, the source path and the source's SHA-256. Small
negative values of real measurements are set to 0 and counted (``clamped_negatives``).

Everything is written atomically: ``import.json`` first (the sources, template and categories the
folder is made from), then each ``.bin`` with its entry (``entries/NAME.json``), ``index.json``
last. Rerunning the same command resumes (what is imported and unchanged is kept); a folder made
from other sources is refused. Refused before anything is written: two sources with one name (both
files named), a source that does not exist, a folder with nothing importable, a template not among
the sources, a bad categories file. A source that cannot be read (wrong size, not what its
extension says) stops the import with an error naming it; what was imported before stays.
Sources that are one measurement (equal values, `brdfval.data.database.copies`: a file and its
EXR export) are imported, with one warning naming them: an experiment leaves each out with the
other.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import re
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from brdfval.data.database.copies import database_copies
from brdfval.data.database.store import (
    DATABASE_FORMAT,
    IMPORT_MANIFEST,
    INDEX_FILE,
    complete_bin,
    load_database,
    prepare_folder,
    read_json_object,
    refresh_facts,
    table_facts,
    write_index,
)
from brdfval.data.formats import read_brdf
from brdfval.data.formats._atomic import write_text_atomic
from brdfval.data.formats.utia_bin import write_bin
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError, BRDFValueError

__all__ = ["Source", "find_sources", "read_categories", "import_collection", "IMPORT_KINDS", "UNKNOWN"]

#: Extension -> kind of the files `find_sources` imports.
IMPORT_KINDS: dict[str, str] = {
    ".bin": "utia-bin",
    ".exr": "utia-exr",
    ".binary": "merl",
    ".bsdf": "rgl",
    ".npz": "raw-npz",
    ".csv": "raw-csv",
}
#: Class of a material whose name and the categories file say nothing.
UNKNOWN = "unknown"
RUN_TABLE = "table.bin"
RUN_META = "run.json"
ENTRIES_DIR = "entries"
_NAME_CLASS = re.compile(r"^m\d{3}_([a-z]+?)\d+$")
_IDENTITY = ("format", "kind", "sources", "template", "categories")


@dataclass(frozen=True)
class Source:
    """One material to import: the file (or run folder), its kind and the name it gets."""

    path: Path
    kind: str
    name: str

    @property
    def data_file(self) -> Path:
        """The file whose bytes are the material (a run's ``table.bin``)."""
        return self.path / RUN_TABLE if self.kind == "capture-run" else self.path


def _is_run(folder: Path) -> bool:
    return (folder / RUN_TABLE).is_file() and (folder / RUN_META).is_file()


def _clean_name(text: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", text.strip()).strip("._")
    return name or "material"


def _run_name(folder: Path) -> str:
    try:
        meta = json.loads((folder / RUN_META).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        meta = {}
    material = meta.get("material") if isinstance(meta, dict) else None
    if isinstance(material, str) and material and Path(material).name == material:
        return _clean_name(Path(material).stem)
    return _clean_name(folder.name)


def _source(path: Path) -> Source | None:
    if path.is_dir():
        return Source(path, "capture-run", _run_name(path)) if _is_run(path) else None
    kind = IMPORT_KINDS.get(path.suffix.lower())
    return Source(path, kind, _clean_name(path.stem)) if kind else None


def find_sources(sources: Iterable[str | os.PathLike[str]]) -> tuple[list[Source], list[Path]]:
    """The materials of ``sources`` (files, run folders, folders of them) and the skipped files.

    Raises `BRDFFormatError` for a source that does not exist, a file of a kind not importable and
    a folder with nothing importable; `BRDFValueError` for two sources with one name.
    """
    found: list[Source] = []
    skipped: list[Path] = []
    for src in sources:
        path = Path(src).expanduser()
        if not path.exists():
            raise BRDFFormatError(path, "does not exist")
        one = _source(path)
        if one is not None:
            found.append(one)
            continue
        if path.is_file():
            raise BRDFFormatError(
                path,
                f"is not importable: extension {path.suffix!r}; importable: "
                f"{', '.join(IMPORT_KINDS)} files and capture run folders",
            )
        inside = []
        for child in sorted(path.iterdir()):
            if child.name.startswith("."):
                continue
            item = _source(child)
            if item is not None:
                inside.append(item)
            elif child.is_file():
                skipped.append(child)
        if not inside:
            raise BRDFFormatError(
                path,
                "holds nothing importable (no UTIA .bin/.exr, MERL .binary, RGL .bsdf, "
                "raw .npz/.csv file or capture run folder)",
            )
        found += inside
    by_name: dict[str, Source] = {}
    for s in found:
        if s.name in by_name:
            raise BRDFValueError(
                f"two sources have the material name {s.name!r}: {by_name[s.name].path} and "
                f"{s.path}; rename one (names come from the file names)"
            )
        by_name[s.name] = s
    return found, skipped


_TRUE = {"1", "true", "yes", "y"}
_FALSE = {"0", "false", "no", "n", ""}


def read_categories(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """``name -> {category[, anisotropy, highlights, two_colors]}`` from a categories CSV."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a spreadsheet's "CSV UTF-8" starts with a BOM
    except FileNotFoundError:
        raise BRDFFormatError(path, "does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BRDFFormatError(path, f"cannot be read as text ({exc})") from None
    rows = list(csv.reader(line for line in text.splitlines() if line.strip() and not line.startswith("#")))
    if not rows:
        raise BRDFFormatError(
            path, "is empty; expected the columns name,category[,anisotropy,highlights,two_colors]"
        )
    head = [c.strip().lower() for c in rows[0]]
    allowed = ("name", "category", "anisotropy", "highlights", "two_colors")
    if head[:2] != ["name", "category"] or any(c not in allowed for c in head):
        raise BRDFFormatError(
            path, f"columns must be name,category[,anisotropy,highlights,two_colors], got {','.join(head)}"
        )
    out: dict[str, dict[str, Any]] = {}
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(head):
            raise BRDFFormatError(path, f"line {line} has {len(row)} values for {len(head)} columns")
        cells = dict(zip(head, (c.strip() for c in row), strict=True))
        name = cells.pop("name")
        if not name or not cells["category"]:
            raise BRDFFormatError(path, f"line {line}: name and category must not be empty")
        if name in out:
            raise BRDFFormatError(path, f"line {line}: material {name!r} is listed twice")
        entry: dict[str, Any] = {"category": cells["category"].lower()}
        if "anisotropy" in cells and cells["anisotropy"]:
            if cells["anisotropy"].lower() not in ("strong", "weak", "none"):
                raise BRDFFormatError(
                    path, f"line {line}: anisotropy {cells['anisotropy']!r} is not strong, weak or none"
                )
            entry["anisotropy"] = cells["anisotropy"].lower()
        if "highlights" in cells and cells["highlights"]:
            if cells["highlights"] not in ("0", "1", "2"):
                raise BRDFFormatError(
                    path, f"line {line}: highlights {cells['highlights']!r} is not 0, 1 or 2"
                )
            entry["highlights"] = int(cells["highlights"])
        if "two_colors" in cells:
            v = cells["two_colors"].lower()
            if v not in _TRUE | _FALSE:
                raise BRDFFormatError(path, f"line {line}: two_colors {cells['two_colors']!r} is not yes/no")
            if v:
                entry["two_colors"] = v in _TRUE
        out[name] = entry
    return out


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _read(source: Source) -> tuple[BRDFTable, dict[str, Any]]:
    """The table of one source and what its reading did."""
    if source.kind in ("raw-npz", "raw-csv"):
        from brdfval.preprocessing.raw import read_raw
        from brdfval.preprocessing.resample import resample

        raw = read_raw(source.path)
        table = resample(raw, highlights=True)
        return table, {
            "resampled": "raw 81x81, highlight-aware RBF",
            "resample_highlight_nodes": table.metadata.get("resample_highlight_nodes"),
        }
    if source.kind == "rgl":
        return read_brdf(source.path, name=source.name, progress=False), {}
    return read_brdf(source.data_file, name=source.name), {}


def _class_of(name: str, categories: dict[str, dict[str, Any]]) -> dict[str, Any]:
    if name in categories:
        props = dict(categories[name])
    else:
        m = _NAME_CLASS.match(name)
        props = {"category": m.group(1) if m else UNKNOWN}
    props.setdefault("anisotropy", UNKNOWN)
    props.setdefault("highlights", None)
    props.setdefault("two_colors", None)
    return props


def _entry_path(folder: Path, name: str) -> Path:
    return folder / ENTRIES_DIR / f"{name}.json"


def _done(folder: Path, source: Source, source_sha: str) -> bool:
    entry = _entry_path(folder, source.name)
    if not (entry.is_file() and complete_bin(folder / f"{source.name}.bin")):
        return False
    try:
        recorded = read_json_object(entry)
    except BRDFFormatError:
        return False
    return recorded.get("source_sha256") == source_sha and recorded.get("sha256") == _sha256(
        folder / f"{source.name}.bin"
    )


def import_collection(
    sources: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    categories: str | os.PathLike[str] | None = None,
    template: str | None = None,
    progress: bool = True,
) -> Path:
    """Import real BRDF files into a database folder (see the module notes) and return its path.

    Parameters
    ----------
    sources
        Files, capture run folders, or folders of them.
    out
        The database folder (new, empty, or one this import made before: then it resumes).
    categories
        CSV ``name,category[,anisotropy,highlights,two_colors]``.
    template
        Name of the imported material to align to (default: the built-in template model).
    progress
        Show a tqdm bar.

    Raises
    ------
    BRDFFormatError, BRDFValueError
        Naming the file or value at fault (see the module notes).
    """
    from brdfval.preprocessing.alignment import default_template, estimate_shift

    found, skipped = find_sources(sources)
    cats = read_categories(categories) if categories is not None else {}
    names = [s.name for s in found]
    if template is not None and template not in names:
        raise BRDFValueError(
            f"template {template!r} is not among the imported materials "
            f"({', '.join(names[:6])}{', ...' if len(names) > 6 else ''})"
        )
    folder = Path(out).expanduser()
    manifest = {
        "format": DATABASE_FORMAT,
        "kind": "imported",
        "sources": sorted(str(s.path.resolve()) for s in found),
        "template": template,
        "categories": {"path": str(Path(categories).resolve()), "sha256": _sha256(Path(categories))}
        if categories is not None
        else None,
    }
    prepare_folder(
        folder, IMPORT_MANIFEST, manifest, _IDENTITY, "--out DIR; rerun exactly the same import to resume it"
    )
    from tqdm.auto import tqdm

    order = sorted(found, key=lambda s: (s.name != template, s.name))  # the template first
    template_table = None
    bar = tqdm(
        total=len(order),
        unit="material",
        desc=f"importing into {folder.name}",
        disable=not progress,
        dynamic_ncols=True,
    )
    kept = 0
    try:
        for source in order:
            sha = _sha256(source.data_file)
            if _done(folder, source, sha):
                refresh_facts(folder / f"{source.name}.bin", _entry_path(folder, source.name))
                if source.name == template:
                    template_table = read_brdf(folder / f"{source.name}.bin")
                kept += 1
                bar.update()
                continue
            try:
                table, how = _read(source)
            except BRDFFormatError as exc:
                # the folder is made from exactly these sources (import.json): leaving the file
                # out would be another import, so say how to use what is already there
                raise BRDFFormatError(
                    exc.path,
                    f"{exc.problem}. Import stopped; the {kept} material(s) already imported into "
                    f"{folder} are kept: repair or replace this file and rerun the same command "
                    "to resume (without it, it is another set of sources: another --out folder)",
                ) from exc
            table, clamped = table.clamped()
            if source.name == template:
                template_table = table
            reference = template_table if template_table is not None else default_template()
            shift = int(estimate_shift(table, reference))
            path = write_bin(table.replace(name=source.name), folder / f"{source.name}.bin")
            entry: dict[str, Any] = {
                "name": source.name,
                **_class_of(source.name, cats),
                "template_candidate": source.name == template,
            }
            entry.update(
                source=str(source.path.resolve()),
                source_format=source.kind,
                source_sha256=sha,
                clamped_negatives=int(clamped),
                alignment_shift_steps=shift,
                rotation_estimate_deg=7.5 * shift,
                **how,
            )
            entry = table_facts(path, entry)
            entry["anisotropy_index"] = entry["measured_anisotropy_index"]
            write_text_atomic(_entry_path(folder, source.name), json.dumps(entry, indent=1) + "\n")
            kept += 1
            bar.update()
    finally:
        bar.close()
    materials = [read_json_object(_entry_path(folder, s.name)) for s in sorted(found, key=lambda s: s.name)]
    header = {k: v for k, v in manifest.items() if k != "format"}
    header.update(
        complete=True,
        alignment_template=template,
        alignment_reference=template or "built-in m076_fabric111 model (rotation 0)",
        skipped=[str(p) for p in skipped],
        units="as the sources (UTIA tables: relative; RGL and MERL: 1/sr)",
        source="imported by `brdfval db import`",
    )
    write_index(folder, header, materials)
    copies = database_copies(load_database(folder))
    if copies:
        pairs = "; ".join(f"{m} = {', '.join(c)}" for m, c in list(copies.items())[:5])
        warnings.warn(f"{folder}: sources with the same values, one measurement under several names ({pairs}"
                      f"{'; ...' if len(copies) > 5 else ''}); an experiment leaves each out with the other",
                      stacklevel=2)
    return folder


def imported(folder: str | os.PathLike[str]) -> bool:
    """Whether ``folder`` is a database made by `import_collection`."""
    try:
        return read_json_object(Path(folder) / INDEX_FILE).get("kind") == "imported"
    except BRDFFormatError:
        return False
