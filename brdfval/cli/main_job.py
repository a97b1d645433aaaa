"""``brdfval main``: the main job on the built-in database.

For now it builds (or reuses) the database and prints its summary (Table 1 of Filip & Vavra 2014
counted from the built files). `run_main` is the single place later work extends with the sampling
comparison and report.
"""

from __future__ import annotations

import argparse

from brdfval.cli import add_command

__all__ = ["register", "run_main", "add_main_arguments"]


def add_main_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``brdfval main`` (extend here)."""
    p.add_argument("--db", default=None, help="database folder (default: $BRDFVAL_DB or the user cache)")
    p.add_argument("--seed", type=int, default=0, help="database seed")
    p.add_argument("--workers", type=int, default=2, help="worker processes for building")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def run_main(args: argparse.Namespace) -> int:
    """Build the database if needed, then print its summary; returns the exit status."""
    from brdfval.cli.database import resolve_db
    from brdfval.data.database import build_database, read_index
    from brdfval.data.database.summary import format_summary

    folder = resolve_db(args.db, args.seed)
    build_database(folder, seed=args.seed, workers=args.workers, progress=not args.quiet)
    print(format_summary(read_index(folder), str(folder)))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "main", "the main job: build the database and summarise it",
                    "brdfval main --db /tmp/brdfdb")
    add_main_arguments(p)
    p.set_defaults(func=run_main)
