"""Folders brdfval can prove it made: markers, staging folders and their stale leftovers.

A command that replaces or deletes a folder (``brdfval report --out``) or files in one
(``brdfval evaluate --out``) first checks a marker file it wrote there: a small JSON manifest
naming the kind of folder, the run it came from and the files written. Anything without one is
refused. A folder is built in a staging folder beside its target, ``.NAME.new-PID-TOKEN``, itself
marked (`STAGING_MARKER`: pid, host, target) so that a later run can remove a stale one left by a
killed process, and only such a one.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import secrets
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from brdfval.data.formats._atomic import ensure_folder, pid_alive, umask_mode, write_text_atomic
from brdfval.errors import BRDFPathError

__all__ = ["STAGING_MARKER", "pid_alive", "read_marker", "write_marker", "make_staging_folder",
           "clean_stale_staging", "folder_files", "refuse_overlap"]

STAGING_MARKER = ".brdfval-staging.json"


def read_marker(path: str | os.PathLike[str], fmt: str) -> dict[str, Any] | None:
    """The JSON marker at ``path`` when it declares ``"format": fmt``; None otherwise."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    return doc if isinstance(doc, dict) and doc.get("format") == fmt else None


def write_marker(path: str | os.PathLike[str], fmt: str, **fields: Any) -> Path:
    """Write a marker declaring ``fmt`` with ``fields``, atomically."""
    return write_text_atomic(path, json.dumps({"format": fmt, "version": 1, **fields}, indent=1,
                                              default=str) + "\n")


def folder_files(folder: Path, ignore: Iterable[str] = ()) -> set[str]:
    """Paths (POSIX, relative to ``folder``) of every file, link and empty folder under ``folder``."""
    skip = set(ignore)
    found: set[str] = set()
    for dirpath, dirnames, filenames in os.walk(folder):
        base = Path(dirpath)
        rel = base.relative_to(folder)
        links = [d for d in dirnames if (base / d).is_symlink()]
        for name in [*filenames, *links]:
            path = (rel / name).as_posix()
            if path not in skip:
                found.add(path)
        dirnames[:] = [d for d in dirnames if d not in links]
        if not filenames and not dirnames and rel != Path("."):
            found.add(rel.as_posix() + "/")
    return found


def make_staging_folder(target: Path, purpose: str) -> Path:
    """A new, marked staging folder beside ``target`` (mode from the umask, as ``mkdir`` makes)."""
    ensure_folder(target.parent)
    staging = target.parent / f".{target.name}.new-{os.getpid()}-{secrets.token_hex(4)}"
    os.mkdir(staging, umask_mode(0o777))
    (staging / STAGING_MARKER).write_text(json.dumps(
        {"pid": os.getpid(), "host": platform.node(), "target": target.name, "purpose": purpose}) + "\n",
        encoding="utf-8")
    return staging


def _stale_pid(name: str, prefix: str) -> int | None:
    """The pid in ``PREFIX<pid>-<token>`` when that process is gone, else None."""
    pid_text = name[len(prefix):].split("-", 1)[0]
    if not pid_text.isdigit():
        return None
    pid = int(pid_text)
    return None if pid_alive(pid) else pid


def clean_stale_staging(target: Path, purpose: str) -> list[Path]:
    """Remove the staging folders of ``target`` left by killed processes; returns those removed.

    Only a folder named ``.NAME.new-PID-...`` whose `STAGING_MARKER` names this target, this
    host, this purpose and the same PID, of a process that no longer runs, is removed.
    """
    removed = []
    prefix = f".{target.name}.new-"
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        for entry in target.parent.iterdir():
            if not entry.name.startswith(prefix) or entry.is_symlink() or not entry.is_dir():
                continue
            pid = _stale_pid(entry.name, prefix)
            try:
                marker = json.loads((entry / STAGING_MARKER).read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if (pid is not None and isinstance(marker, dict) and marker.get("pid") == pid
                    and marker.get("host") == platform.node() and marker.get("target") == target.name
                    and marker.get("purpose") == purpose):
                shutil.rmtree(entry)
                removed.append(entry)
    return removed


def refuse_overlap(out: Path, other: Path, out_option: str, other_option: str) -> None:
    """Refuse an output folder equal to, inside, or containing an input folder."""
    a, b = out.resolve(), other.resolve()
    if a == b:
        raise BRDFPathError(out, f"{out_option} is the {other_option} folder; writing it would destroy "
                                 "what it is made from: choose another folder")
    if b in a.parents:
        raise BRDFPathError(out, f"{out_option} lies inside the {other_option} folder {other}: choose a "
                                 "folder outside it")
    if a in b.parents:
        raise BRDFPathError(out, f"{out_option} contains the {other_option} folder {other}: replacing it "
                                 "would delete it; choose another folder")
