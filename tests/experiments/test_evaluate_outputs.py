"""The outputs of an evaluate run are exactly that run's; one writer per folder (issue 15, items 3, 4)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from brdfval.cli import main
from brdfval.data.database import material_names
from brdfval.data.formats import read_pattern
from brdfval.errors import BRDFPathError, FolderInUseError
from brdfval.experiments.evaluate import RESULTS_MARKER, EvaluateConfig, run_evaluate

ROOT = Path(__file__).resolve().parents[2]
DB_NAMES = [material_names()[i] for i in (2, 20, 45)]
QUERIES = DB_NAMES[:2]
METHODS = ["slices", "lincomb"]


@pytest.fixture(scope="module")
def db(tmp_path_factory, built_db):
    return built_db(tmp_path_factory.mktemp("outputs") / "db", DB_NAMES)


def _run(db, out, counts=(150, 297), **kw):
    config = dict(db=str(db), out=str(out), methods=METHODS, counts=list(counts), materials=QUERIES,
                  workers=1)
    config.update(kw)
    return run_evaluate(EvaluateConfig(**config), progress=False)


def _listed(out):
    return set(json.loads((out / RESULTS_MARKER).read_text())["files"])


def _outputs(out):
    return {p.relative_to(out).as_posix() for sub in ("patterns", "figures") for p in (out / sub).rglob("*")
            if p.is_file()}


def test_a_rerun_with_other_counts_keeps_no_figure_or_pattern_of_the_earlier_run(db, tmp_path):
    out = tmp_path / "out"
    _run(db, out, counts=(150, 297))
    assert {"figures/fig6_150.png", "patterns/slices/150/" + QUERIES[0] + ".json"} <= _outputs(out)
    (out / "figures" / "my_plot.png").write_bytes(b"mine")  # not evaluate's: never touched
    _run(db, out, counts=(297,))
    outputs = _outputs(out)
    assert not any("150" in f for f in outputs), outputs
    assert not (out / "patterns" / "slices" / "150").exists()
    assert _listed(out) == outputs - {"figures/my_plot.png"}
    assert (out / "figures" / "my_plot.png").read_bytes() == b"mine"
    from brdfval.reports.report import _run_figures

    assert [p.name for p in _run_figures(out)] == ["fig6_297.png", "fig7.png"]


def test_an_emptied_pattern_of_a_complete_run_is_restored_or_recomputed(db, tmp_path):
    out = tmp_path / "out"
    _run(db, out, counts=(150,))
    pattern = out / "patterns" / "lincomb" / "150" / f"{QUERIES[0]}.json"
    good = pattern.read_bytes()
    pattern.write_bytes(b"")
    again = _run(db, out, counts=(150,))
    assert again.executed == 0 and pattern.read_bytes() == good  # from the cache's copy
    pattern.write_bytes(b"")
    shutil.rmtree(out / "cache" / "patterns")
    again = _run(db, out, counts=(150,))
    assert again.executed == 1  # only the emptied one: the others still hold their own patterns
    assert read_pattern(pattern).count == 150


def test_an_earlier_brdfvals_results_folder_is_adopted_and_cleaned(db, tmp_path):
    out = tmp_path / "out"
    _run(db, out, counts=(150, 297))
    (out / RESULTS_MARKER).unlink()  # as evaluate wrote folders before the marker
    _run(db, out, counts=(297,))
    assert not any("150" in f for f in _outputs(out))


def test_a_folder_that_is_not_a_results_folder_is_refused_untouched(db, tmp_path, capsys):
    work = tmp_path / "work"
    work.mkdir()
    (work / "thesis.txt").write_text("four years")
    with pytest.raises(BRDFPathError, match="thesis.txt"):
        _run(db, work)
    assert sorted(p.name for p in work.iterdir()) == ["thesis.txt"]
    afile = tmp_path / "file"
    afile.write_text("x")
    rc = main(["evaluate", "--db", str(db), "--methods", "slices", "--counts", "150", "--materials",
               QUERIES[0], "--out", str(afile / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1 and f"{afile}: is a file, not a folder" in err and len(err.strip().splitlines()) == 1


def test_a_second_evaluate_of_a_folder_is_refused_with_the_holders_pid(db, tmp_path):
    out = tmp_path / "out"
    hold = ("import sys, time; from brdfval.data.formats._lock import FolderLock; "
            "FolderLock(sys.argv[1], 'brdfval evaluate').acquire(); print('held', flush=True); "
            "time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", hold, str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(FolderInUseError, match=f"in use by process {proc.pid}"):
            _run(db, out)
        assert sorted(p.name for p in out.iterdir()) == [".brdfval.lock"]
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    assert _run(db, out, counts=(150,)).failed == 0  # the killed holder's lock is gone with it


def test_two_runs_sharing_a_cache_are_one_writer_at_a_time(db, tmp_path, capsys):
    """A real ``brdfval evaluate`` process and a second run (here, in this process), other results
    folders, one ``--cache``: the second is refused naming the first's pid (it would have computed
    the same shared patterns beside it); once the first is gone (killed: flock leaves no stale
    lock), the second runs."""
    cache = tmp_path / "shared-cache"
    args = ["--db", str(db), "--methods", "adaptive", "proposed1", "--materials", *QUERIES, "--cache",
            str(cache), "--workers", "1", "--quiet"]
    first = subprocess.Popen([sys.executable, "-m", "brdfval", "evaluate", *args, "--counts", "150", "297",
                              "466", "911", "--out", str(tmp_path / "a")], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        from brdfval.data.formats._lock import lock_holder

        deadline = time.monotonic() + 60
        while (lock_holder(cache) or {}).get("pid") != first.pid:
            assert first.poll() is None, first.stderr.read()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        capsys.readouterr()
        rc = main(["evaluate", *args, "--counts", "150", "--out", str(tmp_path / "b")])
        assert first.poll() is None, "the first run ended before the second tried: the test proves nothing"
        assert rc == 1
        assert f"{cache}: is in use by process {first.pid} (brdfval evaluate" in capsys.readouterr().err
        assert not (tmp_path / "b" / "summary.json").exists()
    finally:
        os.kill(first.pid, signal.SIGKILL)  # a killed holder: its lock goes with it (flock)
        first.wait(10)
    rc = main(["evaluate", *args, "--counts", "150", "--out", str(tmp_path / "b")])
    assert rc == 0 and json.loads((tmp_path / "b" / "summary.json").read_text())["complete"]
