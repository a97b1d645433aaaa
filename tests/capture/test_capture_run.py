"""Measurement runs against the simulator over ptys: full captures reproduce the material within
the noise, sparse captures reconstruct like the offline reconstruction, live methods drive the
run sample by sample and resume by replay."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from brdfval.capture.assemble import table_from_bonn, table_from_grid_samples
from brdfval.capture.instrument import InstrumentDisconnected
from brdfval.capture.planner import make_plan
from brdfval.capture.rig import Rig
from brdfval.capture.run import resume_capture, run_capture
from brdfval.capture.sim import Faults, GonioSimulator, builtin_material
from brdfval.data.formats import read_brdf, read_pattern
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import reciprocal_positions
from brdfval.data.lookup import evaluate
from brdfval.databases import measure_material, measured_table
from brdfval.experiments.metrics import psnr
from brdfval.reconstruction import reconstruct

RIG = Rig.default()


@pytest.fixture(scope="module")
def fabric():
    return builtin_material("m010_fabric03")  # a built-in database material


def _truth_at(material, directions_deg):
    return evaluate(material, *np.radians(np.asarray(directions_deg)).T)


def _random_plan(n, seed=0):
    rng = np.random.default_rng(seed)
    return make_plan(
        RIG, SamplingPattern(reciprocal_positions()[rng.choice(29161, n, replace=False)], method="uniform")
    )


def _samples(run_dir, field):
    recs = [json.loads(x) for x in (run_dir / "journal.jsonl").read_text().splitlines()]
    samples = sorted((r for r in recs if r["type"] == "sample"), key=lambda r: r["seq"])
    return np.array([r[field] for r in samples])


def _actual(run_dir):
    return _samples(run_dir, "actual")


@pytest.mark.parametrize("drift", [0.0, 0.3])
def test_noise_free_capture_is_exact_and_drift_corrected(fabric, tmp_path, drift):
    plan = _random_plan(80, seed=4)
    with GonioSimulator(fabric, RIG, noise=False, texture_contrast=0.0, drift_per_hour=drift) as sim:
        result = run_capture(plan, sim.instrument(), tmp_path / "run", assemble=False, durable=False)
        clock = sim.clock.now
    truth = _truth_at(fabric, _actual(tmp_path / "run"))
    rel = result.values / truth - 1
    if drift == 0:
        assert np.abs(rel).max() < 1e-9  # dark, HDR, white, cosines: the chain is exact
    else:
        # an exaggerated 30 %/h drift would bias by up to drift * hours; the white references take it out
        hours = clock / 3600
        assert drift * hours > 0.03
        assert np.abs(rel).max() < 0.05 * drift * hours
    # units: per steradian relative to the white standard, the material's own scale
    assert result.summary["units"].startswith("1/sr")


def test_full_81x81_capture_reproduces_the_material_within_the_noise(fabric, tmp_path):
    # three exposure-only brackets (one light level): two exchanges and a lean camera per capture
    brackets = ((1.0, 0.064), (1.0, 0.016), (1.0, 0.004))
    plan = make_plan(RIG, kind="bonn", brackets=brackets, optimise=False)  # ordering: test_capture_planner
    assert plan.count == 6561
    with GonioSimulator(fabric, RIG, dialect="grbl", drift_per_hour=0.01, seed=2) as sim:
        result = run_capture(plan, sim.instrument(), tmp_path / "run", durable=False)
        clock = sim.clock.now
    s = result.summary
    assert s["samples"] == 6561 and s["saturated_samples"] == 0 and s["nudged_samples"] == 81
    # a nine-hour-class measurement ran on the virtual clock; its true duration is reported
    assert 3 * 3600 < clock < 24 * 3600
    assert s["instrument_time_s"] == pytest.approx(clock, rel=0.1)
    assert s["planned_s"] == pytest.approx(clock, rel=0.1)
    # per sample: noise of a few 0.1 %, unbiased to the references' own noise (16 frames averaged)
    rel = result.values / _truth_at(fabric, _actual(tmp_path / "run")) - 1
    assert abs(rel.mean()) < 1e-3 and np.sqrt((rel**2).mean()) < 1e-2
    # the table's error is that of resampling the 6,561 directions (the noise-free resampling
    # against the material) plus the noise's (the table against that resampling), independent ...
    ideal = table_from_bonn(result.directions, _truth_at(fabric, result.directions))
    captured, resampling, noise = psnr(fabric, result.table), psnr(fabric, ideal), psnr(ideal, result.table)
    assert captured == pytest.approx(-10 * np.log10(10 ** (-resampling / 10) + 10 ** (-noise / 10)), abs=0.5)
    # ... and the noise is the instrument's: the capture is as close to the material as the virtual
    # gonioreflectometer's own measurements of the same specimen, resampled (three batches; 1 dB
    # allowed for what differs: the rig reads its positions back where the database's arms err by
    # 0.03 degrees, its brackets and references). A lost or corrupted sample costs 10 dB or more.
    offline = [psnr(fabric, measured_table(measure_material(fabric.name, 0, repeat))) for repeat in range(3)]
    assert min(offline) - 1.0 < captured < resampling, (captured, offline, resampling)
    assert np.array_equal(read_brdf(tmp_path / "run" / "table.bin").values, result.table.values)


@pytest.mark.slow
def test_full_grid_capture_reproduces_the_table_within_the_noise(fabric, tmp_path):
    plan = make_plan(RIG, kind="full")
    with GonioSimulator(fabric, RIG, drift_per_hour=0.01) as sim:
        result = run_capture(plan, sim.instrument(), tmp_path / "run", durable=False)
    assert result.summary["samples"] == 29161
    reference = fabric.reciprocal()
    assert psnr(reference, result.table) > 50.0
    rel = result.values / _truth_at(fabric, _actual(tmp_path / "run")) - 1
    # a 20 h run loses 20 % of its light; the white references at both ends take it out to about
    # 0.1 % (the run's modelled clock and the simulator's differ by the serial overheads)
    assert abs(rel.mean()) < 2e-3 and np.sqrt((rel**2).mean()) < 5e-3


def _sparse_case(fabric, tmp_path, pattern):
    """A capture of ``pattern`` and the offline reconstruction of the same samples, noise-free, at
    the directions the rig reached: a pair inside the arms' forbidden zone is measured nudged out
    of it (``(0, 0, 0, 0)`` at 1.5 degrees, opposite azimuths) and filed under its grid position.

    Asserts what the capture may add to the offline reconstruction's error: the instrument's
    noise and nothing else. Per sample the values are unbiased and within a few 0.1 % of the truth
    at the reached directions (one corrupted sample of 1438 would raise the RMS above 1 %); the
    table's error is the offline reconstruction's plus the noise's as propagated by the
    reconstruction (the two are independent, so their squares add, as for the 81 x 81 capture).
    Returns ``(captured, offline, noise, result)`` in dB."""
    plan = make_plan(RIG, pattern)
    with GonioSimulator(fabric, RIG, seed=9) as sim:
        result = run_capture(plan, sim.instrument(), tmp_path / "run", durable=False)
    run = tmp_path / "run"
    assert result.summary["samples"] == pattern.count
    rel = result.values / _truth_at(fabric, _actual(run)) - 1
    assert abs(rel.mean()) < 1e-3 and np.sqrt((rel**2).mean()) < 1e-2, (rel.mean(), np.sqrt((rel**2).mean()))
    offline_table = table_from_grid_samples(_samples(run, "grid"), _truth_at(fabric, _actual(run)))
    captured, offline = psnr(fabric, result.table), psnr(fabric, offline_table)
    noise = psnr(offline_table, result.table)
    combined = -10 * np.log10(10 ** (-offline / 10) + 10 ** (-noise / 10))
    assert captured == pytest.approx(combined, abs=0.5), (captured, offline, noise)
    assert captured <= offline + 0.1, (captured, offline)
    return captured, offline, noise, result


DATA = Path(__file__).parent / "data"


def test_adaptive_1438_capture_reconstructs_within_its_noise(fabric, tmp_path):
    """The comparison with a fixed adaptive pattern (Algorithm 1's for this material at 1438
    samples, stored as test data: computing it takes a few seconds; the slow test below checks
    that it is still what Algorithm 1 gives). The pattern fits the material so well (86 dB at the
    reached directions) that the instrument's noise is felt: about 1 dB here, against 0.01 dB for
    the uniform pattern at 74 dB."""
    pattern = read_pattern(DATA / "adaptive_1438_m010_fabric03.json")
    assert pattern.count == 1438 and pattern.method == "adaptive"
    captured, offline, _, _ = _sparse_case(fabric, tmp_path, pattern)
    assert offline > 80.0, offline


@pytest.mark.slow
def test_uniform_1438_capture_reconstructs_within_its_noise(fabric, tmp_path):
    from brdfval.sampling.uniform import uniform_pattern

    captured, offline, _, _ = _sparse_case(fabric, tmp_path, uniform_pattern(1438))
    assert abs(captured - offline) < 0.1, (captured, offline)


@pytest.mark.slow
def test_stored_adaptive_pattern_is_algorithm_1s(fabric):
    """The test data above is Algorithm 1's pattern for the material today (regenerate it with
    ``write_pattern(adaptive_pattern(builtin_material("m010_fabric03"), 1438), PATH)`` when the
    algorithm or the built-in database changes).

    Equal to rounding, not bit for bit: Algorithm 1 is greedy (the largest error, step 4), and
    on another CPU BLAS rounds differently and flips near-ties; the pattern made on the previous
    machine shares 1238 of its 1438 positions with this machine's (AMD EPYC, 2026-12-24), its
    reconstruction 6e-4 dB apart. A stale pattern (an earlier database: 280 positions in common,
    56 dB against 89 dB) fails both checks.
    """
    from brdfval.reconstruction import reconstruct_pattern
    from brdfval.sampling.adaptive import adaptive_pattern

    stored = read_pattern(DATA / "adaptive_1438_m010_fabric03.json")
    fresh = adaptive_pattern(fabric, 1438)
    stored_set, fresh_set = ({tuple(p) for p in np.asarray(x.positions)} for x in (stored, fresh))
    common = stored_set & fresh_set
    assert stored.count == fresh.count == 1438 and len(common) >= 0.8 * 1438, len(common)
    quality = [psnr(fabric, reconstruct_pattern(fabric, p)) for p in (stored, fresh)]
    assert abs(quality[0] - quality[1]) < 0.01, quality


def test_live_method_drives_the_run_and_resumes_by_replay(fabric, tmp_path, toy_live_method):
    from brdfval.sampling.measurement import StepSource

    slices_steps = toy_live_method  # a database-free method deciding batch by batch (conftest)

    count = 120
    plan = _random_plan(1)  # the plan supplies rig and brackets; the method supplies the samples
    with GonioSimulator(fabric, RIG, seed=1, drift_per_hour=0.0) as sim:
        source = StepSource(slices_steps(count))
        whole = run_capture(plan, sim.instrument(), tmp_path / "whole", source=source, durable=False)
    assert whole.summary["samples"] == count
    assert source.result is not None and source.result.pattern.count == count
    chosen = {tuple(p) for p in source.result.pattern.positions}
    from brdfval.data.grid import canonical_positions

    measured = {
        tuple(p)
        for p in canonical_positions(
            np.array(
                [
                    json.loads(x)["grid"]
                    for x in (tmp_path / "whole" / "journal.jsonl").read_text().splitlines()
                    if '"type":"sample"' in x
                ]
            )
        )
    }
    assert measured == chosen
    # interrupted by a disconnect, resumed on a fresh instrument with a fresh method: same run
    with GonioSimulator(
        fabric, RIG, seed=1, drift_per_hour=0.0, faults=Faults(at={"disconnect": {400}})
    ) as sim:
        with pytest.raises(InstrumentDisconnected):
            run_capture(
                plan,
                sim.instrument(timeout=0.05),
                tmp_path / "cut",
                source=StepSource(slices_steps(count)),
            )
    with GonioSimulator(fabric, RIG, seed=1, drift_per_hour=0.0) as sim:
        resumed = resume_capture(
            tmp_path / "cut", sim.instrument(), source=StepSource(slices_steps(count))
        )
    assert resumed.summary["segments"] == 2 and resumed.summary["samples"] == count
    a, b = np.lexsort(whole.directions.T), np.lexsort(resumed.directions.T)
    assert np.array_equal(whole.directions[a], resumed.directions[b])
    assert np.allclose(whole.values[a], resumed.values[b], rtol=1e-12)


def test_live_proposed2_chooses_each_sample_from_the_values_measured_so_far(fabric, tmp_path):
    from brdfval.data.database.catalogue import material_names
    from brdfval.data.database.synth import synthesize_material
    from brdfval.sampling.measurement import StepSource, TableMeasurer, run_steps
    from brdfval.sampling.proposed2 import proposed2_steps
    from brdfval.sampling.templates import TemplateLibrary

    names = [n for n in material_names() if n != fabric.name][::30]  # a small library, query left out
    library = TemplateLibrary.from_tables(synthesize_material(n) for n in names)
    count = 300
    source = StepSource(proposed2_steps(library, count))
    with GonioSimulator(fabric, RIG, seed=3) as sim:
        result = run_capture(
            _random_plan(1), sim.instrument(), tmp_path / "run", source=source, durable=False
        )
    records = [json.loads(x) for x in (tmp_path / "run" / "journal.jsonl").read_text().splitlines()]
    samples = [r for r in records if r["type"] == "sample"]
    assert len(samples) == count and all("fed" in r for r in samples)
    from brdfval.data.grid import canonical_positions

    measured = {tuple(p) for p in canonical_positions(np.array([r["grid"] for r in samples]))}
    assert measured == {tuple(p) for p in source.result.pattern.positions}
    offline = run_steps(proposed2_steps(library, count), TableMeasurer(fabric)).pattern
    reference = reconstruct(offline.positions, fabric.at(offline.positions))
    assert abs(psnr(fabric, result.table) - psnr(fabric, reference)) < 1.0


def test_proposed1_live_capture_at_1438_within_1db_of_offline(fabric, tmp_path):
    """Algorithm 2 driving the instrument: its 90 initial samples choose the template, whose adaptive
    pattern is then measured; the captured reconstruction is within 1 dB of the offline one."""
    from brdfval.data.database import load_database
    from brdfval.databases import build_database
    from brdfval.sampling.measurement import StepSource
    from brdfval.sampling.pattern_store import AdaptivePatternStore
    from brdfval.sampling.proposed1 import proposed1_steps
    from brdfval.sampling.templates import TemplateLibrary

    names = ["m009_fabric01", "m011_fabric04", "m020_fabric20", "m076_fabric111"]
    db = load_database(build_database(tmp_path / "db", names=names, progress=False), build=False)
    store = AdaptivePatternStore(tmp_path / "templates")  # patterns computed on demand, cached
    library = TemplateLibrary.from_database(db, pattern_source=store.source(db))
    with GonioSimulator(fabric, RIG, seed=9) as sim:
        source = StepSource(proposed1_steps(library, 1438, exclude="m010_fabric03"))
        result = run_capture(_random_plan(1), sim.instrument(), tmp_path / "run", source=source,
                             durable=False)
    pattern = source.result.pattern
    # the paper's budget: the 42 matching samples come on top of the 1438; the four matching
    # slices are swept whole (their nodes are measured, 42 of them kept as knots)
    assert pattern.method == "proposed1" and pattern.count == 1438 + pattern.parameters["uncounted"]
    assert pattern.source_material in names
    swept = np.union1d(pattern.sample_ids, source.result.info["swept_ids"])
    # every swept or counted sample measured, each direction once (a sweep of the symmetric 60/60
    # subspace also measures reciprocal twins, light and camera exchanged)
    assert len(swept) <= result.summary["samples"] <= 48 + 4 * 48 + pattern.count - 90
    offline = reconstruct(pattern.positions, fabric.at(pattern.positions))
    captured, expected = psnr(fabric, result.table), psnr(fabric, offline)
    assert abs(captured - expected) < 1.0, (captured, expected)


def test_a_live_run_on_a_rig_that_cannot_reach_every_direction_is_refused_before_it_starts(tmp_path):
    """A live method may ask for any grid direction; on a rig whose light arm stops at 60 deg a
    run whose method asked for theta_i = 75 deg stopped there, with samples measured, and stopped
    there again at every resume. Refused before the folder is made, naming the rig and the axis."""
    from dataclasses import replace

    from brdfval.sampling.measurement import StepSource, make_result

    def steps():
        first = reciprocal_positions()[[5, 50]]
        yield first
        yield np.array([[5, 0, 1, 24]])  # theta_i 75 deg, after two samples were measured
        return make_result(first, np.ones((2, 3)), method="toy")

    axes = list(RIG.axes)
    axes[1] = replace(axes[1], max_deg=60.0)
    short = replace(RIG, axes=tuple(axes), name="short-arm")
    plan = make_plan(short, SamplingPattern(reciprocal_positions()[[5, 50]], method="uniform"))
    words = r"rig 'short-arm' cannot reach them all \(axis 'light_elevation'"
    with GonioSimulator(builtin_material("sim_anisotropic"), short) as sim, sim.instrument() as inst:
        with pytest.raises(ValueError, match=words):
            run_capture(plan, inst, tmp_path / "run", source=StepSource(steps()), durable=False)
    assert not (tmp_path / "run").exists()
