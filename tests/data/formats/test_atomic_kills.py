"""A write killed by SIGKILL between its temporary file and the rename (docs/reliability.md:
"an error, a kill or a full disk leaves the old file whole and no partial file").

A SIGKILL cannot be caught, so the killed process cannot remove its temporary file; the next
write of the same target removes it, and only temporaries it can prove were left by a process of
this host that no longer runs."""

import os
import subprocess
import sys
import textwrap

import numpy as np

from brdfval.data.formats import read_brdf, write_brdf
from brdfval.data.formats._atomic import partial_files
from brdfval.data.table import BRDFTable

_KILL_BEFORE_RENAME = textwrap.dedent("""
    import os, sys, signal
    import numpy as np
    import brdfval.data.formats._atomic as atomic
    from brdfval.data.formats import write_brdf
    from brdfval.data.table import BRDFTable

    def killed(src, dst):
        os.kill(os.getpid(), signal.SIGKILL)   # the temporary file is complete, not yet renamed

    atomic.os.replace = killed
    write_brdf(BRDFTable(np.full((3, 6, 48, 6, 48), 0.25)), sys.argv[1])
""")


def _killed_write(target) -> int:
    return subprocess.run([sys.executable, "-c", _KILL_BEFORE_RENAME, str(target)]).returncode


def _hidden(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_a_killed_write_leaves_the_old_file_and_the_next_write_removes_its_temporary(tmp_path):
    target = tmp_path / "table.bin"
    old = BRDFTable(np.full((3, 6, 48, 6, 48), 0.5))
    write_brdf(old, target)
    assert _killed_write(target) == -9
    assert np.array_equal(read_brdf(target).values, old.values)  # the old file whole
    left = _hidden(tmp_path)
    assert len(left) == 1 and ".partial" in left[0]  # what a SIGKILL cannot help leaving
    assert [p.name for p in partial_files(target)] == left
    write_brdf(old.scaled(3.0), target)  # the next write of the same target
    assert _hidden(tmp_path) == []
    assert read_brdf(target).values[0, 0, 0, 0, 0] == 1.5


def test_only_temporaries_of_dead_processes_of_this_target_are_removed(tmp_path):
    target = tmp_path / "table.exr"
    assert _killed_write(target) == -9
    (stale,) = partial_files(target)
    # the same name pattern with the pid of a live process (this one), another target, another
    # host's tag, and a user's file that merely looks alike: none of them is touched
    pid, host, rest = stale.name[len(".table.exr."):].split("-", 2)
    live = tmp_path / f".table.exr.{os.getpid()}-{host}-{rest}"
    other_target = tmp_path / f".other.exr.{pid}-{host}-{rest}"
    other_host = tmp_path / f".table.exr.{pid}-00000000-{rest}"
    lookalike = tmp_path / ".table.exr.notes.partial.exr"
    for p in (live, other_target, other_host, lookalike):
        p.write_bytes(b"keep")
    write_brdf(BRDFTable(np.ones((3, 6, 48, 6, 48))), target)
    assert not stale.exists()
    assert all(p.read_bytes() == b"keep" for p in (live, other_target, other_host, lookalike))
