"""Every injected fault either recovers or stops with a clear error and a resumable journal,
and the finished run equals an uninterrupted one (both dialects, over real ptys)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfval.capture.instrument import (
    CommandRejected,
    InstrumentDisconnected,
    InstrumentError,
    MotionTimeout,
)
from brdfval.capture.planner import make_plan
from brdfval.capture.rig import Rig
from brdfval.capture.run import connect, resume_capture, run_capture
from brdfval.capture.simulator import Faults, GonioSimulator, builtin_material
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import reciprocal_positions

RIG = Rig.default()


@pytest.fixture(scope="module")
def material():
    return builtin_material("sim_anisotropic")


@pytest.fixture(scope="module")
def plan():
    rng = np.random.default_rng(11)
    pattern = SamplingPattern(reciprocal_positions()[rng.choice(29161, 30, replace=False)], method="uniform")
    return make_plan(RIG, pattern)


def _sim(material, dialect, faults=None):
    return GonioSimulator(material, RIG, dialect=dialect, faults=faults, seed=5, drift_per_hour=0.0)


def _connect(sim, dialect):
    return connect(sim.url, RIG, dialect=dialect, timeout=0.05, motion_timeout_s=0.3, move_time_factor=0.0)


@pytest.fixture(scope="module")
def reference(material, plan, tmp_path_factory):
    """Uninterrupted, fault-free runs, one per dialect."""
    out = {}
    for dialect in ("zaber", "grbl"):
        with _sim(material, dialect) as sim:
            out[dialect] = run_capture(
                plan,
                _connect(sim, dialect),
                tmp_path_factory.mktemp(dialect) / "run",
                assemble=dialect == "zaber",
            )
    return out


def _check_journal(run_dir, plan):
    lines = (run_dir / "journal.jsonl").read_text().splitlines()
    samples = [json.loads(x) for x in lines if '"type":"sample"' in x]
    keys = [s["key"] for s in samples]
    assert len(keys) == len(set(keys)) == plan.count  # nothing lost, nothing repeated
    assert set(keys) == set(plan.sample_keys())


# (fault spec, dialects where it recovers in-run, dialects where it stops with this error)
CASES = [
    ("drop=0.05", ("zaber", "grbl"), {}),
    ("garble=0.05", ("zaber", "grbl"), {}),
    ("reject@50", ("zaber",), {"grbl": (CommandRejected, "GRBL rejected")}),
    ("lost_steps@50", ("zaber", "grbl"), {}),
    ("timeout@50", (), {"zaber": (MotionTimeout, "still busy"), "grbl": (MotionTimeout, "still busy")}),
    (
        "disconnect@60",
        (),
        {"zaber": (InstrumentDisconnected, "went away"), "grbl": (InstrumentDisconnected, "went away")},
    ),
]


@pytest.mark.parametrize("dialect", ["zaber", "grbl"])
@pytest.mark.parametrize("spec, recovers, stops", CASES, ids=[c[0] for c in CASES])
def test_fault_recovers_or_stops_resumably(
    material, plan, reference, tmp_path, dialect, spec, recovers, stops
):
    faults = Faults.parse(spec, seed=3)
    run_dir = tmp_path / "run"
    with _sim(material, dialect, faults) as sim:
        if dialect in recovers:
            result = run_capture(plan, _connect(sim, dialect), run_dir, assemble=False)
            assert sum(sim.counts.values()) >= 1, "the fault was never injected"
            if "lost_steps" in spec:
                assert any("lost steps" in m for m in result.summary["recoveries"])
        else:
            error, words = stops[dialect]
            with pytest.raises(error, match=words) as info:
                run_capture(plan, _connect(sim, dialect), run_dir, assemble=dialect == "zaber")
            assert "capture resume" in str(info.value)
            records = [json.loads(x) for x in (run_dir / "journal.jsonl").read_text().splitlines()]
            assert records[-1]["type"] == "error" and records[-1]["error"] == error.__name__
            done = sum(r["type"] == "sample" for r in records)
            assert 0 < done < plan.count
            if "disconnect" in spec:  # the line is gone: resume on a fresh instrument
                with _sim(material, dialect) as fresh:
                    result = resume_capture(run_dir, _connect(fresh, dialect))
            else:
                result = resume_capture(run_dir, _connect(sim, dialect))
            assert result.summary["segments"] == 2
    _check_journal(run_dir, plan)
    ref = reference[dialect]
    order = np.lexsort(result.directions.T)
    ref_order = np.lexsort(ref.directions.T)
    assert np.array_equal(result.directions[order], ref.directions[ref_order])
    assert np.allclose(result.values[order], ref.values[ref_order], rtol=1e-12, atol=0)
    if result.table is not None and ref.table is not None:  # resumed zaber runs: the whole table
        assert np.allclose(result.table.values, ref.table.values, rtol=1e-9, atol=1e-12)


def test_errors_are_instrument_errors_and_resume_of_a_finished_run_measures_nothing(material, plan, tmp_path):
    assert issubclass(MotionTimeout, InstrumentError)
    with _sim(material, "zaber") as sim:
        first = run_capture(plan, _connect(sim, "zaber"), tmp_path / "run", assemble=False)
        instrument = _connect(sim, "zaber")
        commands = sim.commands
        again = resume_capture(tmp_path / "run", instrument)
        assert sim.commands == commands
    assert np.array_equal(first.values, again.values)
    with pytest.raises(ValueError, match="already holds a run journal"):
        run_capture(plan, None, tmp_path / "run")  # type: ignore[arg-type]
