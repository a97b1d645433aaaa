"""Reliability leftovers of issue 15: an empty journal, ``samples.npz`` written atomically, grid
positions of a plan range-checked."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from brdfval.capture.journal import JOURNAL_NAME
from brdfval.capture.planner import make_plan, read_plan, write_plan
from brdfval.capture.rig import Rig
from brdfval.capture.run import results_from_journal, resume_capture, run_capture
from brdfval.capture.sim import GonioSimulator, builtin_material
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import reciprocal_positions
from brdfval.errors import BRDFFormatError

RIG = Rig.default()


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    plan = make_plan(RIG, SamplingPattern(reciprocal_positions()[[5, 700, 20000]]))
    run_dir = tmp_path_factory.mktemp("reliability") / "run"
    with GonioSimulator(builtin_material("sim_anisotropic"), RIG, seed=1, drift_per_hour=0.0) as sim, \
            sim.instrument() as inst:
        run_capture(plan, inst, run_dir, durable=False, assemble=False)
    return run_dir


def _copy(run_dir, to, journal: bytes | None = None):
    to.mkdir()
    for name in ("plan.json", "run.json", JOURNAL_NAME):
        (to / name).write_bytes((run_dir / name).read_bytes())
    if journal is not None:
        (to / JOURNAL_NAME).write_bytes(journal)
    return to


@pytest.mark.parametrize("keep", ["nothing", "references"])
def test_a_journal_without_samples_is_a_named_error(finished, tmp_path, keep):
    lines = (finished / JOURNAL_NAME).read_bytes().splitlines(keepends=True)
    kept = b"" if keep == "nothing" else b"".join(x for x in lines if json.loads(x)["type"] != "sample")
    run_dir = _copy(finished, tmp_path / "run", kept)
    for assemble in (False, True):
        with pytest.raises(BRDFFormatError) as err:
            results_from_journal(run_dir, assemble=assemble)
        assert str(err.value).startswith(str(run_dir / JOURNAL_NAME))
        assert "no sample records" in str(err.value) and "capture resume" in str(err.value)


def test_samples_npz_is_written_atomically(finished, tmp_path, monkeypatch):
    run_dir = _copy(finished, tmp_path / "run")
    (run_dir / "samples.npz").write_bytes((finished / "samples.npz").read_bytes())
    before = (run_dir / "samples.npz").read_bytes()
    with np.load(run_dir / "samples.npz") as npz:
        assert npz["values"].shape == (3, 3)

    import brdfval.data.formats._atomic as atomic

    def failing_replace(src, dst):  # the process dies between writing the new file and renaming it
        raise OSError("simulated crash before the rename")

    monkeypatch.setattr(atomic.os, "replace", failing_replace)
    with GonioSimulator(builtin_material("sim_anisotropic"), RIG, seed=1, drift_per_hour=0.0) as sim, \
            sim.instrument() as inst, pytest.raises(OSError, match="simulated crash"):
        resume_capture(run_dir, inst)  # a finished run: only the results are written again
    assert (run_dir / "samples.npz").read_bytes() == before  # the old file, whole
    assert not [p for p in os.listdir(run_dir) if ".partial" in p]  # no torn temporary left
    monkeypatch.undo()
    (run_dir / "samples.npz").write_bytes(b"not an archive, someone else's file")
    with GonioSimulator(builtin_material("sim_anisotropic"), RIG, seed=1, drift_per_hour=0.0) as sim, \
            sim.instrument() as inst, pytest.raises(Exception, match="is not a zip"):
        resume_capture(run_dir, inst)  # a file brdfval could not have written is not replaced


def _plan_doc(tmp_path):
    plan = make_plan(RIG, SamplingPattern(reciprocal_positions()[[5, 700, 20000]]))
    write_plan(plan, tmp_path / "plan.json")
    return json.loads((tmp_path / "plan.json").read_text())


@pytest.mark.parametrize(("column", "value"), [(0, 6), (2, -2), (1, 48), (3, -1), (3, 1000)])
def test_plan_grid_positions_out_of_range_are_refused(tmp_path, column, value):
    doc = _plan_doc(tmp_path)
    doc["samples"][1]["grid"][column] = value
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(BRDFFormatError) as err:
        read_plan(path)
    message = str(err.value)
    assert message.startswith(str(path)) and "sample 1" in message and str(value) in message
    assert ("elevation" if column in (0, 2) else "azimuth") in message


def test_plan_rows_off_the_grid_and_bonn_plans_still_read(tmp_path):
    doc = _plan_doc(tmp_path)
    doc["samples"][0]["grid"] = [-1, -1, -1, -1]  # a direction that is no grid node
    (tmp_path / "off.json").write_text(json.dumps(doc))
    assert read_plan(tmp_path / "off.json").grid[0].tolist() == [-1, -1, -1, -1]
    bonn = make_plan(RIG, kind="bonn", optimise=False)
    write_plan(bonn, tmp_path / "bonn.json")
    assert (read_plan(tmp_path / "bonn.json").grid == bonn.grid).all()
