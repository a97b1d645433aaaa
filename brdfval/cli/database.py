"""``brdfval db ...``: build, import, list, summarise, verify and picture databases.

The built-in database mirrors the paper's 150 measured materials (Filip & Vavra 2014, Section 4,
Table 1), each specimen measured by a virtual gonioreflectometer and resampled (Section 3); see
`brdfval.databases`. ``db import`` makes a database of real measurements.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from brdfval.cli import add_command
from brdfval.cli._arguments import nonnegative_int, positive_int

__all__ = ["register", "DEFAULT_SHEET_NAMES", "resolve_db"]

#: Materials drawn by ``brdfval db mosaics`` by default: one of each kind of behaviour.
DEFAULT_SHEET_NAMES: tuple[str, ...] = (
    "m076_fabric111",
    "m033_fabric42",
    "m019_fabric18",
    "m121_wood01",
    "m139_plastic03",
    "m105_leather01",
    "m003_carpet01",
    "m001_paper01",
)


def resolve_db(db: str | None, seed: int = 0) -> Path:
    """The database folder: ``db`` when given, else the default cache folder of ``seed``."""
    from brdfval.data.database import default_database_path

    return Path(db).expanduser() if db else default_database_path(seed)


def _synth(args: argparse.Namespace) -> int:
    from brdfval.data.database import read_index
    from brdfval.databases import build_database

    folder = resolve_db(args.out, args.seed)
    start = time.perf_counter()
    build_database(
        folder,
        seed=args.seed,
        workers=args.workers,
        progress=not args.quiet,
        names=args.names or None,
        highlights=not args.no_highlights,
        keep_raw=args.raw,
    )
    index = read_index(folder)
    print(
        f"database ready at {folder}: {index['count']} materials "
        f"(generator v{index['generator_version']}, seed {index['seed']}, measured and resampled) "
        f"in {time.perf_counter() - start:.1f} s"
    )
    return 0


def _import(args: argparse.Namespace) -> int:
    from brdfval.data.database import read_index
    from brdfval.databases import import_collection

    start = time.perf_counter()
    folder = import_collection(
        args.sources, args.out, categories=args.categories, template=args.template, progress=not args.quiet
    )
    index = read_index(folder)
    print(f"imported {index['count']} materials into {folder} in {time.perf_counter() - start:.1f} s")
    for m in index["materials"]:
        print(
            f"  {m['name']:<28} {m['category']:<10} {m['source_format']:<11} "
            f"anisotropy {m['measured_anisotropy_index']:.3f}  rotation {m['rotation_estimate_deg']:5.1f} deg"
            + (f"  ({m['clamped_negatives']} negatives set to 0)" if m.get("clamped_negatives") else "")
        )
    if index.get("skipped"):
        print(f"skipped {len(index['skipped'])} file(s) of other kinds: {', '.join(index['skipped'][:5])}")
    return 0


#: Keys of a ``db list --json`` row: the built-in database's (true rotation, style) and an imported
#: one's (rotation estimate against the template, source format); null where a database has none.
_LIST_KEYS = (
    "index",
    "name",
    "category",
    "anisotropy",
    "highlights",
    "two_colors",
    "rotation_deg",
    "rotation_estimate_deg",
    "rotation_symmetry_deg",
    "anisotropy_index",
    "template_candidate",
    "style",
    "source_format",
)


def _entries(db: str | None, seed: int, params: bool) -> tuple[list[dict], str]:
    """Index entries of a built database, or the specs when it is not built (with a note)."""
    from brdfval.data.database import INDEX_FILE, material_specs, read_index

    folder = resolve_db(db, seed)
    if db or (folder / INDEX_FILE).exists():
        return read_index(folder)["materials"], str(folder)
    return [s.to_json(params=params) for s in material_specs(seed)], f"(not built; specs of seed {seed})"


def _list(args: argparse.Namespace) -> int:
    try:
        return _print_list(args)
    except BrokenPipeError:  # `brdfval db list | head`
        import os
        import sys

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _print_list(args: argparse.Namespace) -> int:
    materials, where = _entries(args.db, args.seed, args.params)
    if args.json:
        rows = [
            {k: m.get(k) for k in _LIST_KEYS} | ({"params": m.get("params")} if args.params else {})
            for m in materials
        ]
        print(json.dumps(rows, indent=1))
        return 0
    print(f"# {where}")
    print(f"{'name':<18} {'class':<10} {'aniso.':<7}{'HL':>3} {'2col':<5}{'rot.':>7} {'index':>6}  style")
    for m in materials:
        mark = "  [template]" if m.get("template_candidate") else ""
        rot = m.get("rotation_deg", m.get("rotation_estimate_deg"))
        index = m.get("measured_anisotropy_index", m.get("anisotropy_index"))
        hl = "-" if m.get("highlights") is None else m["highlights"]
        two = {True: "yes", False: "-", None: "?"}[m.get("two_colors")]
        print(
            f"{m['name']:<18} {m['category']:<10} {str(m.get('anisotropy', '?')):<7}{hl:>3} "
            f"{two:<5}{'' if rot is None else f'{rot:.2f}':>7} "
            f"{'' if index is None else f'{index:.3f}':>6}  "
            f"{m.get('style', m.get('source_format', ''))}{mark}"
        )
    return 0


def _summary(args: argparse.Namespace) -> int:
    from brdfval.data.database import load_database, read_index
    from brdfval.data.database.summary import format_summary
    from brdfval.databases.realism import format_realism, realism_report

    folder = resolve_db(args.db, args.seed)
    index = read_index(folder)
    print(format_summary(index, str(folder)))
    if not args.no_realism:
        print()
        print(format_realism(realism_report(load_database(folder))))
    return 0


def _verify(args: argparse.Namespace) -> int:
    from brdfval.data.database import load_database
    from brdfval.data.database.copies import database_copies

    folder = resolve_db(args.db, args.seed)
    db = load_database(folder)
    db.verify()  # raises naming the first file whose content changed
    print(f"{folder}: {len(db)} tables match the checksums of index.json")
    copies = database_copies(db)
    for name, others in copies.items():
        print(f"  {name} has the values of {', '.join(others)} (one measurement; experiments leave "
              "each out with the other)")
    return 0


def _mosaics(args: argparse.Namespace) -> int:
    from brdfval.cli.show import load_table, write_mosaic_sheet

    names = args.names or list(DEFAULT_SHEET_NAMES)
    tables = [load_table(n, seed=args.seed, db=args.db) for n in names]
    out = write_mosaic_sheet(tables, args.out, columns=args.columns)
    print(f"wrote {out}: mosaics of {', '.join(names)}")
    return 0


def _add_database_options(parser: argparse.ArgumentParser,
                          db_help: str = "database folder (default: the cached one)",
                          seed_help: str = "seed of the default folder") -> None:
    """``--db`` and ``--seed``: which database folder a command reads (`resolve_db`)."""
    parser.add_argument("--db", default=None, help=db_help)
    parser.add_argument("--seed", type=nonnegative_int, default=0, help=seed_help)


def register(subparsers: argparse._SubParsersAction) -> None:
    db = add_command(
        subparsers,
        "db",
        "databases: the built-in 150 materials, real collections",
        "brdfval db synth --workers 2",
    )
    sub = db.add_subparsers(dest="db_command", metavar="DB_COMMAND")
    db.set_defaults(func=lambda args: (db.print_help(), 2)[1])

    p = add_command(
        sub,
        "synth",
        "build (or complete) the built-in database: every specimen measured by the "
        "virtual gonioreflectometer and resampled",
        "brdfval db synth --out /tmp/brdfdb --seed 0 --workers 2",
    )
    p.add_argument("--out", default=None, help="folder (default: $BRDFVAL_DB or the user cache folder)")
    p.add_argument("--seed", type=nonnegative_int, default=0,
                   help="database seed (parameters, rotations, noise)")
    p.add_argument("--workers", type=positive_int, default=2, help="worker processes")
    p.add_argument("--names", nargs="+", default=None, help="build only these materials")
    p.add_argument("--no-highlights", action="store_true", help="resample without the highlight-aware step")
    p.add_argument("--raw", action="store_true", help="also keep each raw 81x81 measurement (raw/NAME.npz)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_synth)

    p = add_command(
        sub,
        "import",
        "make a database of real measurements: UTIA .bin/.exr, MERL .binary, "
        "RGL .bsdf, raw 81x81 .npz/.csv (resampled), capture run folders (their table.bin)",
        "brdfval db import ../shared/data/rgl my_tables/ --out /tmp/realdb --categories cats.csv",
        description=(
            "Each SRC is a file, a capture run folder or a folder of them (one level). A name "
            "mNNN_<class><NN> gives the class; others are 'unknown' unless the CSV (columns "
            "name,category[,anisotropy,highlights,two_colors]) names them. Writes one .bin per "
            "material and index.json (class, measured anisotropy index, rotation estimate "
            "against the template, checksum, source path and SHA-256) atomically; rerunning "
            "the same command resumes."
        ),
    )
    p.add_argument("sources", nargs="+", metavar="SRC", help="files or folders to import")
    p.add_argument("--out", required=True, help="the database folder to write")
    p.add_argument("--categories", default=None, metavar="FILE.csv", help="classes of the materials")
    p.add_argument(
        "--template",
        default=None,
        metavar="NAME",
        help="imported material to align to (default: the built-in m076_fabric111 model)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_import)

    p = add_command(
        sub, "list", "list the materials and their Table-1 properties", "brdfval db list --json | head"
    )
    _add_database_options(p, seed_help="seed of the default folder / specs")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--params", action="store_true", help="with --json: include model parameters")
    p.set_defaults(func=_list)

    p = add_command(
        sub,
        "summary",
        "Table 1 counted from index.json, value ranges, and realism: the "
        "singular-value spectrum and the leave-one-out linear-fit bound",
        "brdfval db summary --db /tmp/brdfdb",
    )
    _add_database_options(p)
    p.add_argument("--no-realism", action="store_true", help="leave out the spectrum and the bound")
    p.set_defaults(func=_summary)

    p = add_command(
        sub,
        "verify",
        "check every table against the checksum index.json recorded, and name tables that are "
        "copies of one measurement",
        "brdfval db verify --db ~/brdf/real",
    )
    _add_database_options(p)
    p.set_defaults(func=_verify)

    p = add_command(
        sub,
        "mosaics",
        "labelled picture of the mosaics of a few materials",
        "brdfval db mosaics --out docs/images/database_mosaics.png --names m076_fabric111 m121_wood01",
    )
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument(
        "--names", nargs="+", default=None, help=f"materials (default: {' '.join(DEFAULT_SHEET_NAMES)})"
    )
    _add_database_options(p, db_help="read from this database folder (default: the built-in one)",
                          seed_help="database seed")
    p.add_argument("--columns", type=positive_int, default=4, help="mosaics per row")
    p.set_defaults(func=_mosaics)
