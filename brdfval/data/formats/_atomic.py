"""Atomic file writes: a temporary file in the target folder, flushed, then renamed.

Before anything is written the target is checked (`check_target`): a folder, a path under a file,
a device, or an existing file of another kind than the writer's (`FileKind`) is refused with one
error naming it, so a write never replaces what brdfval could not have written.

The temporary file is ``.NAME.PID-HOST-RANDOM.partial.EXT`` beside the target (``HOST`` a tag of
this machine's name). An error removes it; a SIGKILL or a power cut cannot, so each write of a
target first removes that target's temporaries left by processes of this host that no longer run
(`partial_files`): the next write, or the rerun of a killed command, leaves no partial file
behind, and nothing another process may still be writing, or that brdfval did not name, is
touched.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import re
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from brdfval.data.formats._sniff import HEAD_BYTES, FileKind
from brdfval.errors import BRDFPathError

__all__ = ["atomic_path", "write_bytes_atomic", "write_text_atomic", "check_target", "ensure_folder",
           "umask_mode", "partial_files", "pid_alive"]

#: This machine in temporary file names: a pid says whether a writer still runs only on its host.
HOST_TAG = hashlib.sha256(platform.node().encode("utf-8")).hexdigest()[:8]


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _partial_prefix(target: Path) -> str:
    return f".{target.name}."


def _partial_suffix(target: Path) -> str:
    return ".partial" + "".join(target.suffixes[-1:])


def partial_files(path: str | os.PathLike[str]) -> list[Path]:
    """Temporary files of ``path`` left by killed writers: named by `atomic_path` for this target,
    with this host's tag and the pid of a process that no longer runs (regular files only)."""
    target = Path(path)
    prefix, suffix = _partial_prefix(target), _partial_suffix(target)
    pattern = re.compile(re.escape(prefix) + r"(\d+)-" + HOST_TAG + r"-[A-Za-z0-9_]+" + re.escape(suffix))
    found = []
    try:
        entries = os.scandir(target.parent)
    except OSError:  # no folder yet, or not readable: nothing of ours can be there
        return []
    with entries:
        for entry in entries:
            if not entry.name.startswith(prefix):
                continue
            match = pattern.fullmatch(entry.name)
            if match and entry.is_file(follow_symlinks=False) and not pid_alive(int(match.group(1))):
                found.append(Path(entry.path))
    return sorted(found)


def umask_mode(mode: int = 0o666) -> int:
    """``mode`` less the process umask: what ``open()`` (0o666) or ``mkdir`` (0o777) would create."""
    umask = os.umask(0)
    os.umask(umask)
    return mode & ~umask


def _first_existing(path: Path) -> Path:
    probe = path
    while not os.path.lexists(probe) and probe.parent != probe:
        probe = probe.parent
    return probe


def ensure_folder(path: str | os.PathLike[str]) -> Path:
    """Create folder ``path`` (and its parents, with the umask's mode); refuse a file in the way."""
    folder = Path(path)
    existing = _first_existing(folder)
    if not existing.is_dir():
        if existing == folder:
            raise BRDFPathError(folder, "is a file, not a folder")
        raise BRDFPathError(existing, f"is a file, not a folder: {folder} cannot be made inside it")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def check_target(path: str | os.PathLike[str], kind: FileKind | None = None) -> Path:
    """Check that ``path`` may be written: refuse, naming the path, what must not be replaced.

    Refused: a path whose folder is a file, a folder, a device or pipe, and (with ``kind``) an
    existing non-empty file that is not of that kind.
    """
    target = Path(path)
    existing = _first_existing(target.parent)
    if not existing.is_dir():
        raise BRDFPathError(existing, f"is a file, not a folder: {target.name} cannot be written inside it")
    if target.is_dir():
        raise BRDFPathError(target, "is a folder; give the name of a file to write")
    if os.path.lexists(target):
        if not target.is_file():
            raise BRDFPathError(target, "is not a regular file (a device, pipe, socket or broken link); "
                                        "refusing to replace it")
        if kind is not None:
            size = target.stat().st_size
            if size:
                with open(target, "rb") as fh:
                    head = fh.read(HEAD_BYTES)
                if not kind.test(head, size):
                    raise BRDFPathError(
                        target, f"exists and is not {kind.name}: brdfval replaces only a file of the "
                                "kind it writes (remove it yourself or choose another name)")
    return target


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], kind: FileKind | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``.

    An exception, a kill or a power cut never leaves a partial file under the final name: the
    temporary file is removed on error and the rename is atomic on POSIX file systems; one left
    by a kill is removed by the next write of the target (`partial_files`). The target is
    checked first (`check_target`, with ``kind``).
    """
    target = check_target(path, kind)
    ensure_folder(target.parent)
    for stale in partial_files(target):  # left by a killed writer of this target
        with contextlib.suppress(FileNotFoundError):
            stale.unlink()
    fd, tmp_name = tempfile.mkstemp(
        prefix=f"{_partial_prefix(target)}{os.getpid()}-{HOST_TAG}-", suffix=_partial_suffix(target),
        dir=target.parent,
    )
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp creates owner-only files; give the result the mode an ordinary open() would.
    os.chmod(tmp, umask_mode(0o666))
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def _write_atomic(path: str | os.PathLike[str], writer: Callable[[Path], None],
                  kind: FileKind | None) -> Path:
    with atomic_path(path, kind) as tmp:
        writer(tmp)
    return Path(path)


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes, kind: FileKind | None = None) -> Path:
    """Write ``data`` to ``path`` atomically (an existing file is replaced only if of ``kind``)."""
    return _write_atomic(path, lambda tmp: tmp.write_bytes(data), kind)


def write_text_atomic(path: str | os.PathLike[str], text: str, kind: FileKind | None = None) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (an existing file is replaced only if of ``kind``)."""
    return _write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"), kind)
