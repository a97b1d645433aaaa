"""``brdfval main``: the main job on the built-in database, rendered into a report.

Builds (or reuses) the built-in database and prints its summary (Table 1 of Filip & Vavra 2014
counted from the built files), then runs the sampling comparison and writes its report under
``reports/``. The default is a subset experiment sized to finish in about three minutes on two cores:
twelve query materials covering every kind of Table 1 (strong and weak anisotropy, one and two
highlights, two colours, isotropic; fabric, wood, leather, carpet, plastic, paper, others), every
registered method (`brdfval.sampling.METHODS`: the paper's seven, linbasis and the oracle bound), three
sample counts, and a 72-material training database (the queries plus materials spread over the
categories) that the template methods, lin.comb. and global learn from, with the query left out
where the paper leaves it out. ``--full`` runs the paper's whole experiment: all 150 materials,
the five counts, the whole database.

The job is the top of the layers (docs/architecture.md): it drives the database, the experiment
and the report, so it lives with the command line.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

from brdfval.cli import add_command
from brdfval.cli._arguments import nonnegative_int, positive_int
from brdfval.cli.database import resolve_db
from brdfval.data.database import (
    INDEX_FILE,
    default_database_path,
    load_database,
    material_specs,
    read_index,
)
from brdfval.data.database.store import BUILD_MANIFEST, read_json_object
from brdfval.data.database.summary import format_summary
from brdfval.databases import build_database
from brdfval.databases.build import ENTRIES_DIR, build_manifest
from brdfval.errors import BRDFFormatError, BRDFPathError
from brdfval.experiments.evaluate import EvaluateConfig, format_results_table, run_evaluate
from brdfval.reports import build_report
from brdfval.reports.report import report_folder_problem
from brdfval.sampling import METHODS

__all__ = ["register", "run_main", "add_main_arguments", "MainJobPlan", "plan_main_job", "run_main_job",
           "MAIN_COUNTS", "choose_queries", "is_foreign", "seed_from_built"]

#: Sample counts of the default (subset) main job: the paper's smallest, a middle and its headline
#: budget (Figure 6).
MAIN_COUNTS = (297, 911, 1438)
FULL_COUNTS = (297, 466, 911, 1438, 2007)

# (category, anisotropy, highlights, two_colors) kinds the twelve queries cover, in order.
_QUERY_KINDS = (
    ("fabric", "strong", 1, False),
    ("fabric", "strong", 2, False),
    ("fabric", "strong", 2, True),
    ("fabric", "weak", 1, False),
    ("fabric", "weak", 2, False),
    ("fabric", "none", 0, False),
    ("wood", "strong", 1, False),
    ("leather", "weak", 1, False),
    ("carpet", "weak", 1, False),
    ("plastic", "none", 0, False),
    ("paper", "none", 0, False),
    ("others", "weak", 1, False),
)


@dataclass(frozen=True)
class MainJobPlan:
    """What the main job runs: queries, training database materials, counts and folders."""

    queries: tuple[str, ...]
    database: tuple[str, ...] | None  # None: the whole built-in database
    counts: tuple[int, ...]
    results_dir: Path
    report_dir: Path
    db_dir: Path
    cache_dir: Path | None = None  # None: results_dir/cache (`EvaluateConfig.cache`)


def choose_queries(specs: Sequence, kinds: Sequence[tuple] = _QUERY_KINDS) -> list[str]:
    """The first material of each kind (deterministic); kinds absent from the database are skipped."""
    chosen = []
    for kind in kinds:
        for spec in specs:
            if (spec.category, spec.anisotropy, spec.highlights, spec.two_colors) == kind \
                    and spec.name not in chosen:
                chosen.append(spec.name)
                break
    return chosen


def _training_set(specs: Sequence, queries: Sequence[str], size: int) -> list[str]:
    """``queries`` plus further materials taken round-robin over categories up to ``size``."""
    chosen = list(queries)
    by_category: dict[str, list[str]] = {}
    for spec in specs:
        if spec.name not in chosen:
            by_category.setdefault(spec.category, []).append(spec.name)
    queues = [by_category[c] for c in sorted(by_category, key=lambda c: -len(by_category[c]))]
    while len(chosen) < size and any(queues):
        for queue in queues:
            if queue and len(chosen) < size:
                chosen.append(queue.pop(len(queue) // 2))
    return sorted(chosen)


def plan_main_job(
    root: str | os.PathLike[str] = ".",
    full: bool = False,
    seed: int = 0,
    training_size: int = 72,
    counts: Sequence[int] | None = None,
    db: str | os.PathLike[str] | None = None,
) -> MainJobPlan:
    """Plan the main job under ``root`` (results in ``runs/``, the report in ``reports/``).

    ``db``: an existing database folder that is not the built-in one (for example one made by
    ``brdfval db import``): every material is a query (up to twelve, one per kind first) and the
    whole folder is the training database.
    """
    root = Path(root)
    if db is not None and is_foreign(db):
        keys = ("name", "category", "anisotropy", "highlights", "two_colors")
        imported = [SimpleNamespace(**{k: m.get(k) for k in keys}) for m in read_index(db)["materials"]]
        queries = choose_queries(imported) or [s.name for s in imported]
        queries += [s.name for s in imported if s.name not in queries][: max(0, 12 - len(queries))]
        name = "full" if full else "main"
        return MainJobPlan(queries=tuple(queries), database=None, counts=tuple(counts or MAIN_COUNTS),
                           results_dir=root / "runs" / name, report_dir=root / "reports" / name,
                           db_dir=Path(db))
    specs = material_specs(seed)
    if full:
        return MainJobPlan(
            queries=tuple(s.name for s in specs),
            database=None,
            counts=tuple(counts or FULL_COUNTS),
            results_dir=root / "runs" / "full",
            report_dir=root / "reports" / "full",
            db_dir=default_database_path(seed),
        )
    queries = choose_queries(specs)
    return MainJobPlan(
        queries=tuple(queries),
        database=tuple(_training_set(specs, queries, training_size)),
        counts=tuple(counts or MAIN_COUNTS),
        results_dir=root / "runs" / "main",
        report_dir=root / "reports" / "main",
        db_dir=root / "runs" / "main-db",
    )


def is_foreign(db: str | os.PathLike[str]) -> bool:
    """Whether ``db`` is a database folder not made by the built-in generator (never rebuilt)."""
    try:
        return read_json_object(Path(db) / INDEX_FILE).get("kind") not in (None, "built-in")
    except BRDFFormatError:
        return False


def seed_from_built(target: str | os.PathLike[str], source: str | os.PathLike[str], names: Sequence[str],
                    seed: int = 0) -> int:
    """Copy materials ``source`` has built into the subset database ``target`` (not yet built there).

    A material of the built-in database is a function of its name, the seed, the generator and
    the instrument alone, so the training database of the main job can take the files the
    built-in database (``source``) already holds instead of measuring them again. Only done when
    both folders are (or ``target`` is about to be) built-in databases of the same identity
    (``build.json``); `brdfval.databases.build_database` then checks each copy against the
    checksum in its entry, measures what is still missing and writes the index. Returns how many
    materials were copied.
    """
    target, source = Path(target), Path(source)
    want = json.loads(json.dumps(build_manifest(seed)))
    try:
        if read_json_object(source / BUILD_MANIFEST) != want:
            return 0
        if (target / BUILD_MANIFEST).exists():
            if read_json_object(target / BUILD_MANIFEST) != want:
                return 0  # build_database refuses the folder, with its own message
        elif target.exists() and any(not p.name.startswith(".") for p in target.iterdir()):
            return 0  # not a database folder: build_database refuses it
    except BRDFFormatError:
        return 0
    (target / ENTRIES_DIR).mkdir(parents=True, exist_ok=True)
    copied = 0
    for name in names:
        pairs = [(source / f"{name}.bin", target / f"{name}.bin"),
                 (source / ENTRIES_DIR / f"{name}.json", target / ENTRIES_DIR / f"{name}.json")]
        if pairs[0][1].exists() or not all(src.is_file() for src, _ in pairs):
            continue
        for src, dst in pairs[::-1]:  # the entry first: a table without its entry is never taken
            part = dst.with_name(f".{dst.name}.part")
            shutil.copyfile(src, part)
            os.replace(part, dst)
        copied += 1
    if not (target / BUILD_MANIFEST).exists():
        shutil.copyfile(source / BUILD_MANIFEST, target / BUILD_MANIFEST)
    return copied


def run_main_job(
    plan: MainJobPlan,
    workers: int = 2,
    seed: int = 0,
    render: bool = True,
    spp: int = 64,
    resolution: int = 128,
    pdf: bool = False,
    progress: bool = True,
    source: str | os.PathLike[str] | None = None,
) -> Path:
    """Build the database (subset), run the experiment (cached, resumable), write the report.

    ``source``: the built-in database whose materials the subset database copies
    (`seed_from_built`; default: the cached one of ``seed``).

    Returns
    -------
    Path
        The report's ``index.html``.
    """
    problem = report_folder_problem(plan.report_dir)
    if problem:  # said before minutes of experiment, not after them
        raise BRDFPathError(plan.report_dir, f"{problem}: the main job writes its report there and replaces "
                                             "only a report folder it wrote; move this folder away first")
    foreign = is_foreign(plan.db_dir)
    if not foreign:
        if plan.database is not None:
            seed_from_built(plan.db_dir, source if source is not None else default_database_path(seed),
                            plan.database, seed)
        build_database(plan.db_dir, seed=seed, workers=workers, progress=progress,
                       names=list(plan.database) if plan.database is not None else None)
    config = EvaluateConfig(db=str(plan.db_dir), out=str(plan.results_dir), methods=tuple(METHODS),
                            counts=plan.counts, materials=list(plan.queries), workers=workers,
                            cache=None if plan.cache_dir is None else str(plan.cache_dir))
    run_evaluate(config, progress=progress)
    db = load_database(plan.db_dir, build=False)
    detail = list(plan.queries) if plan.database is not None or foreign else None
    return build_report(plan.results_dir, plan.report_dir, db=db, materials=detail,
                        render=render, spp=spp, resolution=resolution, pdf=pdf, progress=progress,
                        workers=workers,
                        title=(f"brdfval main job: sparse sampling of the database {plan.db_dir.name}"
                               if foreign else "brdfval main job: sparse sampling of the built-in database"
                               + (" (full experiment)" if plan.database is None else " (subset)")))


def add_main_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``brdfval main``."""
    p.add_argument("--full", action="store_true",
                   help="the paper's whole experiment: 150 materials, 5 counts, the whole database")
    p.add_argument("--db", default=None,
                   help="database folder: the built-in one (built when missing; default: $BRDFVAL_DB or the "
                        "user cache) or an imported one (`brdfval db import`), used as it is")
    p.add_argument("--root", default=".", help="project folder: results go to runs/, the report to reports/")
    p.add_argument("--cache", default=None, metavar="DIR",
                   help="cache folder of the experiment (default: its results folder's cache/); give the "
                        "one of a `brdfval evaluate --cache DIR` or `brdfval main --full --cache DIR` run "
                        "to reuse its adaptive patterns of the same materials")
    p.add_argument("--seed", type=nonnegative_int, default=0, help="database seed")
    p.add_argument("--workers", type=positive_int, default=2, help="worker processes")
    p.add_argument("--spp", type=positive_int, default=64,
                   help="samples per pixel of the comparison renderings")
    p.add_argument("--resolution", type=positive_int, default=128, help="comparison rendering size in pixels")
    p.add_argument("--no-render", action="store_true", help="skip the comparison renderings")
    p.add_argument("--pdf", action="store_true", help="also print the report as PDF")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def run_main(args: argparse.Namespace) -> int:
    """Build the database, summarise it, run the comparison and write the report."""
    folder = resolve_db(args.db, args.seed)
    foreign = is_foreign(folder)
    if not foreign:  # an imported database is used as it is
        build_database(folder, seed=args.seed, workers=args.workers, progress=not args.quiet)
    print(format_summary(read_index(folder), str(folder)))
    plan = plan_main_job(args.root, full=args.full, seed=args.seed, db=folder if foreign else None)
    if args.full and not foreign:
        plan = dataclasses.replace(plan, db_dir=folder)
    if args.cache is not None:
        plan = dataclasses.replace(plan, cache_dir=Path(args.cache))
    print(f"\n{'full' if args.full else 'subset'} experiment: {len(plan.queries)} query materials, "
          f"counts {list(plan.counts)}, training database "
          f"{'all' if plan.database is None else len(plan.database)} materials")
    index = run_main_job(plan, workers=args.workers, seed=args.seed, render=not args.no_render,
                         spp=args.spp, resolution=args.resolution, pdf=args.pdf, progress=not args.quiet,
                         source=None if foreign else folder)
    summary = json.loads((plan.results_dir / "summary.json").read_text(encoding="utf-8"))
    print("\n" + format_results_table(summary))
    print(f"\nreport: {index}")
    return 0 if summary.get("complete") else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "main",
                    "the main job: database, sampling comparison and report (reports/main/)",
                    "brdfval main            # subset, about 3 min on 2 cores; --full for the paper's run")
    add_main_arguments(p)
    p.set_defaults(func=run_main)
