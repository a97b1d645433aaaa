"""One writer per run folder, a sample counted once, an empty plan refused (issue 15, items 3, 5).

Real processes: two ``brdfval capture resume`` of one run folder started together, a lock holder
killed with SIGKILL.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from brdfval.capture.journal import JOURNAL_NAME, read_journal, unique_samples
from brdfval.capture.planner import make_plan, read_plan, write_plan
from brdfval.capture.rig import Rig
from brdfval.capture.run import results_from_journal, resume_capture, run_capture
from brdfval.capture.sim import GonioSimulator, builtin_material
from brdfval.cli import main
from brdfval.data.formats._lock import LOCK_NAME, FolderLock, lock_holder
from brdfval.data.formats.pattern import SamplingPattern, write_pattern
from brdfval.data.grid import reciprocal_positions
from brdfval.errors import BRDFPathError, BRDFValueError, FolderInUseError

ROOT = Path(__file__).resolve().parents[2]
RIG = Rig.default()
HOLD = ("import sys, time; from brdfval.data.formats._lock import FolderLock; "
        "FolderLock(sys.argv[1], 'test holder').acquire(); print('held', flush=True); time.sleep(60)")


def _pattern(n: int, seed: int = 5) -> SamplingPattern:
    rng = np.random.default_rng(seed)
    return SamplingPattern(reciprocal_positions()[rng.choice(29161, n, replace=False)], method="uniform")


def _holder(folder: Path) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], cwd=ROOT, stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_writer_is_refused_with_the_holders_pid_until_it_is_killed(tmp_path):
    folder = tmp_path / "run"
    proc = _holder(folder)
    try:
        with pytest.raises(FolderInUseError, match=f"in use by process {proc.pid}") as info:
            FolderLock(folder, "second").acquire()
        assert info.value.holder == proc.pid and "test holder" in str(info.value)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    with FolderLock(folder, "after the kill") as lock:  # the kernel released the killed holder's lock
        assert lock.held and lock_holder(folder)["pid"] == os.getpid()
    with FolderLock(folder, "again"), FolderLock(folder, "nested, same process"):
        pass
    assert (folder / LOCK_NAME).is_file()


def _killed_run(tmp_path: Path, sim: GonioSimulator, n: int) -> tuple[Path, Path]:
    plan_path = write_plan(make_plan(RIG, _pattern(n)), tmp_path / "plan.json")
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "brdfval", "capture", "run", "--port", sim.port, "--camera-port",
         sim.camera_port, "--plan", str(plan_path), "--out", str(run_dir), "--quiet", "--no-table"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    journal = run_dir / JOURNAL_NAME
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.exists() and journal.read_bytes().count(b'"type":"sample"') >= 10:
                break
            time.sleep(0.01)
        assert proc.poll() is None, proc.communicate()[1].decode()[-2000:]
    finally:
        proc.kill()
        proc.wait(10)
    return run_dir, plan_path


def test_two_concurrent_resumes_one_proceeds_the_other_is_refused(tmp_path, monkeypatch):
    procs: list[subprocess.Popen] = []
    render = GonioSimulator.render_frame

    def while_both_run(self, exposure):
        # the winner's frames wait while the other resume is still starting: the two overlap
        # however fast the run is (it finished first once the camera pty was quick)
        if len(procs) == 2 and all(p.poll() is None for p in procs):
            time.sleep(0.05)
        return render(self, exposure)

    monkeypatch.setattr(GonioSimulator, "render_frame", while_both_run)
    with GonioSimulator(builtin_material("sim_anisotropic"), RIG, seed=4, drift_per_hour=0.0) as sim:
        run_dir, _ = _killed_run(tmp_path, sim, 50)
        argv = [sys.executable, "-m", "brdfval", "capture", "resume", str(run_dir), "--quiet"]
        procs += [subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                  for _ in range(2)]
        outcomes = [(p, *p.communicate(timeout=120)) for p in procs]
    ok = [o for o in outcomes if o[0].returncode == 0]
    refused = [o for o in outcomes if o[0].returncode != 0]
    assert len(ok) == 1 and len(refused) == 1, [o[2][-500:] for o in outcomes]
    winner, (loser, _, err) = ok[0][0], refused[0]
    assert loser.returncode == 1 and f"in use by process {winner.pid}" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    samples = [r for r in read_journal(run_dir / JOURNAL_NAME) if r["type"] == "sample"]
    keys = [r["key"] for r in samples]
    assert len(keys) == len(set(keys)) == 50
    assert json.loads((run_dir / "summary.json").read_text())["samples"] == 50


def test_a_duplicated_journal_record_counts_once(tmp_path):
    plan = make_plan(RIG, _pattern(12))
    with GonioSimulator(builtin_material("sim_anisotropic"), RIG, seed=4, drift_per_hour=0.0) as sim, \
            sim.instrument() as inst:
        first = run_capture(plan, inst, tmp_path / "run", durable=False, assemble=False)
    journal = tmp_path / "run" / JOURNAL_NAME
    lines = journal.read_text().splitlines()
    copies = []
    for line in lines:
        rec = json.loads(line)
        if rec["type"] == "sample" and len(copies) < 3:  # a second writer's measurement of a done sample
            rec["seq"] += 1000
            rec["frames"] = [[2.0 * v for v in f] for f in rec["frames"]]
            copies.append(json.dumps(rec))
    journal.write_text("\n".join(lines[:-1] + copies + lines[-1:]) + "\n")
    unique, duplicates = unique_samples(read_journal(journal))
    assert len(unique) == 12 and duplicates == 3
    with pytest.warns(RuntimeWarning, match="3 sample records repeat"):
        _, directions, values, info = results_from_journal(tmp_path / "run", plan, assemble=False)
    assert info["samples"] == 12 and info["duplicate_samples_ignored"] == 3
    assert np.array_equal(values, first.values)  # the first measurement of each sample is kept


def test_a_run_refused_before_connecting_leaves_no_run_folder(tmp_path, capsys):
    plan_path = write_plan(make_plan(RIG, _pattern(3)), tmp_path / "plan.json")
    out = tmp_path / "run"
    assert main(["capture", "run", "--port", "/dev/ttyS99", "--plan", str(plan_path), "--out", str(out)]) == 1
    assert "no camera: give --camera-port" in capsys.readouterr().err
    assert not out.exists()  # refused before the lock, which would have made the folder


def test_a_run_folder_holding_other_files_is_refused(tmp_path):
    plan = make_plan(RIG, _pattern(5))
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "notes.txt").write_text("mine")
    with pytest.raises(BRDFPathError, match="notes.txt"):
        run_capture(plan, None, tmp_path / "run")  # type: ignore[arg-type]
    assert (tmp_path / "run" / "notes.txt").read_text() == "mine"


def test_an_empty_pattern_is_refused_at_plan_and_at_run(tmp_path, capsys):
    empty = write_pattern(SamplingPattern(np.zeros((0, 4), dtype=np.int64), method="uniform"),
                          tmp_path / "empty.json")
    assert main(["capture", "plan", "--pattern", str(empty), "--out", str(tmp_path / "plan.json")]) == 1
    err = capsys.readouterr().err
    assert f"{empty}: has no samples" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(BRDFValueError, match="no samples"):
        make_plan(RIG, SamplingPattern(np.zeros((0, 4), dtype=np.int64)))
    # a plan file with no samples (made by hand or by an older brdfval) is refused by run and resume
    plan_path = write_plan(make_plan(RIG, _pattern(3)), tmp_path / "three.json")
    doc = json.loads(plan_path.read_text())
    doc["samples"], doc["count"] = [], 0
    plan_path.write_text(json.dumps(doc))
    plan = read_plan(plan_path)
    assert plan.count == 0
    with pytest.raises(BRDFValueError, match="no samples"):
        run_capture(plan, None, tmp_path / "run")  # type: ignore[arg-type]
    assert not (tmp_path / "run").exists()
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / JOURNAL_NAME).write_text("")
    (tmp_path / "old" / "plan.json").write_text(plan_path.read_text())
    (tmp_path / "old" / "run.json").write_text(json.dumps({"plan_digest": plan.digest()}))
    with pytest.raises(BRDFValueError, match="no samples"):
        resume_capture(tmp_path / "old", None)  # type: ignore[arg-type]
