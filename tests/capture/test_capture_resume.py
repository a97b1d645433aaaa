"""A run really killed (SIGKILL of the `brdfval capture run` process) and resumed equals an
uninterrupted run: nothing lost, nothing repeated, the same table."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from brdfval.capture.journal import read_journal
from brdfval.capture.planner import make_plan, write_plan
from brdfval.capture.rig import Rig
from brdfval.capture.run import results_from_journal, resume_capture, run_capture
from brdfval.capture.sim import GonioSimulator, builtin_material
from brdfval.cli import main
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import reciprocal_positions
from brdfval.errors import BRDFFormatError

ROOT = Path(__file__).resolve().parents[2]


def test_sigkilled_run_resumes_to_the_uninterrupted_result(tmp_path, capsys):
    rig = Rig.default()
    material = builtin_material("sim_anisotropic")
    rng = np.random.default_rng(21)
    pattern = SamplingPattern(reciprocal_positions()[rng.choice(29161, 50, replace=False)], method="uniform")
    plan = make_plan(rig, pattern)
    plan_path = write_plan(plan, tmp_path / "plan.json")
    run_dir = tmp_path / "killed"
    journal = run_dir / "journal.jsonl"
    with GonioSimulator(material, rig, seed=4, drift_per_hour=0.0) as sim:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "brdfval",
                "capture",
                "run",
                "--port",
                sim.port,
                "--camera-port",
                sim.camera_port,
                "--plan",
                str(plan_path),
                "--out",
                str(run_dir),
                "--quiet",
                "--no-table",
            ],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        try:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and proc.poll() is None:
                if journal.exists() and journal.read_bytes().count(b'"type":"sample"') >= 15:
                    break
                time.sleep(0.01)
            assert proc.poll() is None, proc.communicate()[1].decode()[-2000:]
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(10)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == -signal.SIGKILL
        before = [r for r in read_journal(journal) if r["type"] == "sample"]
        assert 15 <= len(before) < plan.count
        assert not any(r["type"] == "end" for r in read_journal(journal))
        # resume through the CLI, on the same simulator (its pty is in run.json)
        assert main(["capture", "resume", str(run_dir), "--quiet"]) == 0
        assert "50 samples" in capsys.readouterr().out
    records = read_journal(journal)
    samples = [r for r in records if r["type"] == "sample"]
    keys = [r["key"] for r in samples]
    assert len(keys) == len(set(keys)) == plan.count and set(keys) == set(plan.sample_keys())
    assert [r["key"] for r in samples[: len(before)]] == [r["key"] for r in before]  # journal kept as it was
    assert sum(r["type"] == "segment" for r in records) == 2

    with GonioSimulator(material, rig, seed=4, drift_per_hour=0.0) as sim:
        whole = run_capture(plan, sim.instrument(), tmp_path / "whole", durable=False, assemble=False)
    assert not (run_dir / "table.bin").exists()
    resumed = np.load(run_dir / "samples.npz")
    a, b = np.lexsort(resumed["directions"].T), np.lexsort(whole.directions.T)
    assert np.array_equal(resumed["directions"][a], whole.directions[b])
    assert np.allclose(resumed["values"][a], whole.values[b], rtol=1e-12, atol=0)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["samples"] == 50 and summary["segments"] == 2


def test_torn_last_record_is_dropped_and_cut(tmp_path):
    path = tmp_path / "journal.jsonl"
    path.write_bytes(b'{"type":"start"}\n{"type":"segment","segment":0}\n{"type":"sam')
    assert [r["type"] for r in read_journal(path)] == ["start", "segment"]
    read_journal(path, repair=True)
    assert path.read_bytes().endswith(b'"segment":0}\n')
    path.write_bytes(b'{"type":"start"}\nnot json\n{"type":"end"}\n')
    with pytest.raises(ValueError, match="line 2"):
        read_journal(path)


def test_a_journal_of_another_run_is_refused_before_anything_moves(tmp_path):
    """A run folder whose journal came from another run (copied or restored by hand) holds
    samples its plan does not: resume refused them with the line, before homing; so does the
    result (they entered the table as measured: 568 samples for a 466-sample plan)."""
    rig = Rig.default()
    ids = np.random.default_rng(3).choice(29161, 16, replace=False)
    plans = [make_plan(rig, SamplingPattern(reciprocal_positions()[part], method="uniform"))
             for part in (ids[:8], ids[8:])]
    with GonioSimulator(builtin_material("sim_anisotropic"), rig, seed=1, drift_per_hour=0.0) as sim:
        with sim.instrument() as inst:
            run_capture(plans[0], inst, tmp_path / "a", durable=False, assemble=False)
        other = tmp_path / "b"
        other.mkdir()
        write_plan(plans[1], other / "plan.json")
        meta = json.loads((tmp_path / "a" / "run.json").read_text())
        (other / "run.json").write_text(json.dumps({**meta, "plan_digest": plans[1].digest()}))
        lines = (tmp_path / "a" / "journal.jsonl").read_text().splitlines(keepends=True)
        (other / "journal.jsonl").write_text("".join(x for x in lines if '"type":"end"' not in x))
        first = next(n for n, x in enumerate(lines, start=1) if '"type":"sample"' in x)
        with sim.instrument() as inst:
            commands = sim.commands
            words = rf"line {first} is a sample at .* does not hold \(8 such sample records\): a journal of"
            with pytest.raises(BRDFFormatError, match=words):
                resume_capture(other, inst)
            assert sim.commands == commands  # not homed, nothing measured
    with pytest.raises(BRDFFormatError, match="a journal of another run"):
        results_from_journal(other)
    assert not (other / "summary.json").exists()



def test_ctrl_c_stops_the_run_and_names_the_resume(tmp_path, capsys, monkeypatch):
    """Ctrl-C during a capture (the KeyboardInterrupt Python raises wherever the main thread is,
    here in the camera's capture of the third sample) ends `capture run` with status 130, the
    journal's last record an ``error``, and a message naming the resume (it said only
    'interrupted'); the resumed run measures every sample once."""
    from brdfval.capture.sim.camera import SimulatedCamera

    rig = Rig.default()
    plan = make_plan(rig, SamplingPattern(reciprocal_positions()[::4000], method="uniform"))
    plan_path = write_plan(plan, tmp_path / "plan.json")
    run_dir = tmp_path / "run"
    capture, calls = SimulatedCamera.capture, [0]
    references = 2 * 16 * len(plan.brackets)  # dark and white, 16 frames per bracket

    def interrupted(self):
        calls[0] += 1
        if calls[0] == references + 2 * len(plan.brackets) + 1:
            raise KeyboardInterrupt
        return capture(self)

    with GonioSimulator(builtin_material("sim_anisotropic"), rig, seed=2, drift_per_hour=0.0) as sim:
        monkeypatch.setattr(SimulatedCamera, "capture", interrupted)
        argv = ["capture", "run", "--port", sim.url, "--plan", str(plan_path), "--out", str(run_dir),
                "--quiet", "--no-table"]
        assert main(argv) == 130
        err = capsys.readouterr().err
        assert f"continue with `brdfval capture resume {run_dir}`" in err
        records = read_journal(run_dir / "journal.jsonl")
        assert records[-1]["type"] == "error" and records[-1]["error"] == "KeyboardInterrupt"
        assert sum(r["type"] == "sample" for r in records) == 2
        monkeypatch.setattr(SimulatedCamera, "capture", capture)
        assert main(["capture", "resume", str(run_dir), "--quiet"]) == 0
    keys = [r["key"] for r in read_journal(run_dir / "journal.jsonl") if r["type"] == "sample"]
    assert sorted(keys) == sorted(plan.sample_keys())


def test_sigint_to_the_process_group_stops_the_run_at_once(tmp_path):
    """A real SIGINT to the `brdfval capture run` process group (a terminal's Ctrl-C) stops it
    with status 130 within seconds, the journal ending in an ``error`` record."""
    rig = Rig.default()
    plan = make_plan(rig, SamplingPattern(reciprocal_positions()[::1000], method="uniform"))
    plan_path = write_plan(plan, tmp_path / "plan.json")
    run_dir = tmp_path / "run"
    with GonioSimulator(builtin_material("sim_anisotropic"), rig, seed=2, drift_per_hour=0.0) as sim:
        argv = [sys.executable, "-m", "brdfval", "capture", "run", "--port", sim.port, "--camera-port",
                sim.camera_port, "--plan", str(plan_path), "--out", str(run_dir), "--quiet", "--no-table"]
        # the default SIGINT handler, even where the test runner was started with SIGINT ignored
        proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        try:
            journal = run_dir / "journal.jsonl"
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and proc.poll() is None:
                if journal.exists() and journal.read_bytes().count(b'"type":"sample"') >= 2:
                    break
                time.sleep(0.01)
            t_signal = time.monotonic()
            os.killpg(proc.pid, signal.SIGINT)
            _, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 130, err.decode()
    assert time.monotonic() - t_signal < 10, "Ctrl-C did not stop the run at once"
    assert "brdfval capture resume" in err.decode()
    records = read_journal(journal)
    assert records[-1]["type"] == "error" and records[-1]["error"] == "KeyboardInterrupt"


class _FullDisk:
    """A journal's file on a disk that fills up at the fourth sample record: part of it written."""

    def __init__(self, fh):
        self.fh, self.samples = fh, 0

    def write(self, text):
        if '"type":"sample"' in text:
            self.samples += 1
            if self.samples == 4:
                self.fh.write(text[:20])
                raise OSError(errno.ENOSPC, "No space left on device")
        return self.fh.write(text)

    def __getattr__(self, name):
        return getattr(self.fh, name)


def test_a_disk_that_refuses_the_journal_stops_the_run_naming_it_and_loses_nothing(tmp_path, monkeypatch):
    """A journal write the disk refuses (full, gone read-only) stops the run with an error naming
    the journal and the resume (it was a bare '[Errno 28] No space left on device'); the records
    before it stay, and the resumed run measures every sample once."""
    from brdfval.capture.journal import Journal, JournalWriteError

    rig = Rig.default()
    plan = make_plan(rig, SamplingPattern(reciprocal_positions()[::4000], method="uniform"))
    run_dir = tmp_path / "run"
    opened = Journal.__init__

    def on_a_full_disk(self, *args, **kwargs):
        opened(self, *args, **kwargs)
        self._fh = _FullDisk(self._fh)

    with GonioSimulator(builtin_material("sim_anisotropic"), rig, seed=2, drift_per_hour=0.0) as sim:
        monkeypatch.setattr(Journal, "__init__", on_a_full_disk)
        with sim.instrument() as inst, pytest.raises(JournalWriteError) as info:
            run_capture(plan, inst, run_dir, durable=False, assemble=False)
        words = str(info.value)
        assert words.startswith(f"{run_dir / 'journal.jsonl'}: cannot be written (No space left on device)")
        assert f"continue with `brdfval capture resume {run_dir}`" in words
        before = [r["key"] for r in read_journal(run_dir / "journal.jsonl") if r["type"] == "sample"]
        assert len(before) == 3
        monkeypatch.setattr(Journal, "__init__", opened)
        with sim.instrument() as inst:
            result = resume_capture(run_dir, inst)
    keys = [r["key"] for r in read_journal(run_dir / "journal.jsonl") if r["type"] == "sample"]
    assert keys[:3] == before and sorted(keys) == sorted(plan.sample_keys())
    assert result.summary["samples"] == plan.count
