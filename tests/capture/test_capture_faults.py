"""Every injected fault either recovers or stops with a clear error and a resumable journal,
and the finished run equals an uninterrupted one (both dialects, over real ptys). Lost steps are
recovered only where an encoder measures the position; open loop they pass unseen, and the
summary says so."""

from __future__ import annotations

import json
from dataclasses import replace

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
from brdfval.capture.run import resume_capture, run_capture
from brdfval.capture.sim import Faults, GonioSimulator, builtin_material
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import reciprocal_positions

RIG = Rig.default()
ENCODER_RIG = replace(RIG, axes=tuple(replace(a, encoder=True) for a in RIG.axes))


@pytest.fixture(scope="module")
def material():
    return builtin_material("sim_anisotropic")


def _pattern():
    rng = np.random.default_rng(11)
    return SamplingPattern(reciprocal_positions()[rng.choice(29161, 30, replace=False)], method="uniform")


@pytest.fixture(scope="module")
def plan():
    return make_plan(RIG, _pattern())


def _sim(material, dialect, faults=None, rig=RIG):
    return GonioSimulator(material, rig, dialect=dialect, faults=faults, seed=5, drift_per_hour=0.0)


def _connect(sim):
    return sim.instrument(timeout=0.05, motion_timeout_s=0.3, move_time_factor=0.0)


@pytest.fixture(scope="module")
def reference(material, plan, tmp_path_factory):
    """Uninterrupted, fault-free runs, one per dialect."""
    out = {}
    for dialect in ("zaber", "grbl"):
        with _sim(material, dialect) as sim, _connect(sim) as inst:
            out[dialect] = run_capture(
                plan, inst, tmp_path_factory.mktemp(dialect) / "run", assemble=dialect == "zaber"
            )
    return out


def _check_journal(run_dir, plan):
    lines = (run_dir / "journal.jsonl").read_text().splitlines()
    samples = [json.loads(x) for x in lines if '"type":"sample"' in x]
    keys = [s["key"] for s in samples]
    assert len(keys) == len(set(keys)) == plan.count  # nothing lost, nothing repeated
    assert set(keys) == set(plan.sample_keys())


def _same(result, ref):
    order, ref_order = np.lexsort(result.directions.T), np.lexsort(ref.directions.T)
    assert np.array_equal(result.directions[order], ref.directions[ref_order])
    return np.allclose(result.values[order], ref.values[ref_order], rtol=1e-12, atol=0)


# (fault spec, dialects where it recovers in-run, dialects where it stops with this error)
CASES = [
    ("drop=0.05", ("zaber", "grbl"), {}),
    ("garble=0.05", ("zaber", "grbl"), {}),
    ("reject@50", ("zaber",), {"grbl": (CommandRejected, "GRBL rejected")}),
    # a stalled axis is named with where it stands and where it was going
    ("timeout@50", (), {d: (MotionTimeout, r"still busy .*axis: '[a-z_]+' at -?[\d.]+ deg for -?[\d.]+")
                        for d in ("zaber", "grbl")}),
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
            with _connect(sim) as inst:
                result = run_capture(plan, inst, run_dir, assemble=False)
            assert sum(sim.counts.values()) >= 1, "the fault was never injected"
        else:
            error, words = stops[dialect]
            with _connect(sim) as inst, pytest.raises(error, match=words) as info:
                run_capture(plan, inst, run_dir, assemble=dialect == "zaber")
            assert "capture resume" in str(info.value)
            records = [json.loads(x) for x in (run_dir / "journal.jsonl").read_text().splitlines()]
            assert records[-1]["type"] == "error" and records[-1]["error"] == error.__name__
            done = sum(r["type"] == "sample" for r in records)
            assert 0 < done < plan.count
            if "disconnect" in spec:  # the line is gone: resume on a fresh instrument
                with _sim(material, dialect) as fresh, _connect(fresh) as inst:
                    result = resume_capture(run_dir, inst)
            else:
                with _connect(sim) as inst:
                    result = resume_capture(run_dir, inst)
            assert result.summary["segments"] == 2
    _check_journal(run_dir, plan)
    ref = reference[dialect]
    assert _same(result, ref)
    if result.table is not None and ref.table is not None:  # resumed zaber runs: the whole table
        assert np.allclose(result.table.values, ref.table.values, rtol=1e-9, atol=1e-12)


def test_lost_steps_are_recovered_with_encoders_and_pass_unseen_open_loop(material, reference, tmp_path):
    # Zaber stages with encoders: encoder.pos shows the slip; re-homed and moved again
    with _sim(material, "zaber", Faults.parse("lost_steps@50"), ENCODER_RIG) as sim, _connect(sim) as inst:
        result = run_capture(make_plan(ENCODER_RIG, _pattern()), inst, tmp_path / "encoder", assemble=False)
    assert sim.counts["lost_steps"] == 1
    assert any("lost steps" in m for m in result.summary["recoveries"])
    assert result.summary["open_loop_axes"] == [] and "readback_note" not in result.summary
    assert _same(result, reference["zaber"])
    # open loop (steppers without encoders, GRBL): the count says all is well, the camera saw the slip
    for dialect in ("zaber", "grbl"):
        with _sim(material, dialect, Faults.parse("lost_steps@50")) as sim, _connect(sim) as inst:
            plan = make_plan(RIG, _pattern())
            result = run_capture(plan, inst, tmp_path / dialect, assemble=False)
        assert sim.counts["lost_steps"] == 1
        assert not result.summary["recoveries"]
        assert result.summary["open_loop_axes"] == list(RIG.names)
        assert "cannot fire" in result.summary["readback_note"]
        assert not _same(result, reference[dialect]), "a slipped axis must change what the camera saw"


class DarkLight:
    """A light whose commands go nowhere (as a GRBL output held off by laser mode)."""

    def on(self) -> None: ...

    def off(self) -> None: ...

    def set_intensity(self, fraction: float) -> None: ...


def test_a_light_that_never_comes_on_stops_the_run_at_the_first_white_reference(material, plan, tmp_path):
    with _sim(material, "grbl") as sim, _connect(sim) as inst:
        inst.light = DarkLight()
        with pytest.raises(InstrumentError, match="white standard reads no more light.*did not switch on"):
            run_capture(plan, inst, tmp_path / "run", assemble=False)
    records = [json.loads(x) for x in (tmp_path / "run" / "journal.jsonl").read_text().splitlines()]
    assert not any(r["type"] == "sample" for r in records) and records[-1]["type"] == "error"


def test_errors_are_instrument_errors_and_resume_of_a_finished_run_measures_nothing(material, plan, tmp_path):
    assert issubclass(MotionTimeout, InstrumentError)
    with _sim(material, "zaber") as sim:
        with _connect(sim) as inst:
            first = run_capture(plan, inst, tmp_path / "run", assemble=False)
        with _connect(sim) as inst:
            commands = sim.commands
            again = resume_capture(tmp_path / "run", inst)
            assert sim.commands == commands
    assert np.array_equal(first.values, again.values)
    with pytest.raises(ValueError, match="already holds a run journal"):
        run_capture(plan, None, tmp_path / "run")  # type: ignore[arg-type]
