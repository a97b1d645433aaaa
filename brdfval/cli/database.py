"""``brdfval db ...``: the built-in database (filled in by the database work)."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    return None
