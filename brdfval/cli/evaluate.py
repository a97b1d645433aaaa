"""``brdfval evaluate``: the paper's comparison of sampling methods (Section 8, Figures 6 and 7)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from brdfval.cli import add_command
from brdfval.cli._arguments import nonnegative_int, positive_int
from brdfval.cli.sampling import add_method_options, method_options, sample_count
from brdfval.databases import default_database
from brdfval.experiments.evaluate import (
    GRANULARITIES,
    SCHEDULES,
    EvaluateConfig,
    format_recommendations,
    format_results_table,
    run_evaluate,
)
from brdfval.sampling import METHODS, PAPER_COUNTS, default_methods

__all__ = ["register", "failure_lines"]


def _evaluate(args: argparse.Namespace) -> int:
    db = args.db
    if db is None:
        db = str(default_database(0).path)  # built first when missing
    parameters = {m: method_options(args, m) for m in METHODS}
    config = EvaluateConfig(
        db=db, out=args.out, methods=args.methods, counts=args.counts, materials=args.materials,
        passes=args.passes, parameters={m: p for m, p in parameters.items() if p},
        workers=args.workers, scheduler=args.scheduler, schedule=args.schedule, granularity=args.granularity,
        cache=args.cache,
    )
    stats = run_evaluate(config, progress=not args.quiet)
    summary = json.loads((Path(args.out) / "summary.json").read_text(encoding="utf-8"))
    print(f"{stats.executed} tasks run, {stats.cached} cached, {stats.failed} failed "
          f"in {stats.wall_seconds:.1f} s; complete: {summary['complete']}")
    print(format_results_table(summary))
    print(format_recommendations(summary))
    print(f"results in {args.out}")
    for line in failure_lines(summary):
        print(f"brdfval evaluate: {line}", file=sys.stderr)
    return 0 if summary["complete"] else 1


def failure_lines(summary: dict, limit: int = 5) -> list[str]:
    """What failed, said where the user looks (not only in ``summary.json``): each distinct error
    once, with the tasks it stopped (a count out of a method's range fails every task of it)."""
    by_error: dict[str, list[str]] = {}
    for f in summary.get("failed") or []:
        by_error.setdefault(str(f.get("error", "")), []).append(f"{f['method']} {f['count']} {f['material']}")
    lines = []
    for error, tasks in list(by_error.items())[:limit]:
        more = f" and {len(tasks) - 1} more" if len(tasks) > 1 else ""
        lines.append(f"failed: {tasks[0]}{more}: {' '.join(error.split())}")
    if len(by_error) > limit:
        lines.append(f"... and {len(by_error) - limit} more distinct errors (summary.json's \"failed\")")
    missing = summary.get("missing") or []
    if missing:
        lines.append(f"{len(missing)} tasks not run (listed in summary.json's \"missing\")")
    return lines


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers, "evaluate",
        help="cross-validate sampling methods on a database (the paper's Figures 6 and 7)",
        example="brdfval evaluate --methods adaptive proposed1 lincomb --counts 297 1438 "
                "--materials m076_fabric111 m003_carpet01 --out results/small",
        description=(
            "Every method x count x material: choose the pattern (the query read only where the method "
            "asks), reconstruct, score the PSNR; template methods and lin.comb. leave the query out. "
            "Writes results.csv, summary.json, patterns/ and figures/ under --out. Cached and "
            "resumable: a rerun redoes nothing finished; a changed parameter, or a change in a "
            f"method's code, re-runs only what depends on it. A task starts as soon as the shared "
            "patterns it reads (Algorithm 1 on the database materials, the global and uniform "
            "patterns) are stored, the longest chains of work first, on local processes or on a Dask "
            f"cluster (--scheduler). Methods: {', '.join(METHODS)} "
            f"(default: all but the bounds, {', '.join(default_methods())})."
        ),
    )
    p.add_argument("--db", default=None, help="database folder (default: the built-in database)")
    p.add_argument("--methods", nargs="+", default=list(default_methods()), choices=tuple(METHODS),
                   metavar="METHOD", help="methods to compare")
    p.add_argument("--counts", nargs="+", type=sample_count, default=list(PAPER_COUNTS), help="sample counts")
    p.add_argument("--materials", nargs="+", default=None, help="query materials (default: all)")
    p.add_argument("--out", required=True, help="results folder")
    p.add_argument("--cache", default=None, metavar="DIR",
                   help="folder of the task records and shared patterns (default: OUT/cache); runs on "
                        "other databases may share it: a material's adaptive patterns, and the tasks of "
                        "methods that learn nothing from the database, are keyed by its own table")
    p.add_argument("--passes", type=nonnegative_int, default=None,
                   help="Algorithm 1 refinement passes of the adaptive patterns: adaptive's, proposed1's "
                        "and the oracle's templates (default: their own)")
    p.add_argument("--workers", type=positive_int, default=2, help="local worker processes")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler (tcp://host:8786); overrides --workers")
    p.add_argument("--schedule", choices=SCHEDULES, default="graph",
                   help="graph: each task as soon as what it reads exists; phases: every shared pattern "
                        "first, then the tasks (the order before; same results)")
    p.add_argument("--granularity", choices=GRANULARITIES, default="auto",
                   help="what one worker runs at a time: a method and material over its counts "
                        "(material), one task (task), or material cut for many workers (auto)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_method_options(p)
    p.set_defaults(func=_evaluate)
