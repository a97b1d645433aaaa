"""Slices measured as sweeps in the live capture (issue 12), through the real pty simulator.

A plan of a method that sweeps (a proposed1-like pattern: its alignment slice, a diagonal slice
and an elevation-0 line, plus 30 other samples) measured with the axes moving continuously
through each slice, the camera capturing on the fly: faster in simulated time than the same
nodes point by point, the journal exact (positions from the motion profile, smear), the smear
modelled by the simulator, an interrupted sweep resumed without loss or repeat, and a controller
that cannot sweep falling back point by point.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from brdfval.capture.assemble import table_from_grid_samples
from brdfval.capture.instrument import InstrumentDisconnected
from brdfval.capture.journal import JOURNAL_NAME, read_journal, unique_samples
from brdfval.capture.planner import make_plan, read_plan
from brdfval.capture.rig import Rig
from brdfval.capture.run import _results, resume_capture, run_capture
from brdfval.capture.sim import Faults, GonioSimulator, builtin_material
from brdfval.capture.sweeps import sweep_nodes
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import reciprocal_positions
from brdfval.data.lookup import evaluate
from brdfval.experiments.metrics import psnr
from brdfval.sampling.proposed1 import ALIGNMENT_SLICE

RIG = Rig.default()
SWEEPS = [ALIGNMENT_SLICE.to_list(), [4, 4, "diagonal", 24], [0, 3, "line", 0]]


@pytest.fixture(scope="module")
def fabric():
    return builtin_material("m010_fabric03")


@pytest.fixture(scope="module")
def plan():
    rng = np.random.default_rng(0)
    others = reciprocal_positions()[rng.choice(29161, 30, replace=False)]
    pattern = SamplingPattern(np.concatenate([ALIGNMENT_SLICE.positions(), others]), method="proposed1",
                              parameters={"sweeps": SWEEPS})
    return make_plan(RIG, pattern)


def _samples(run_dir, extra=None):
    records = sorted((r for r in read_journal(run_dir / JOURNAL_NAME) if r["type"] == "sample"),
                     key=lambda r: r["seq"])
    return [r for r in records if extra is None or bool(r.get("extra")) == extra]


def _truth(material, records):
    return evaluate(material, *np.radians(np.array([r["actual"] for r in records])).T)


@pytest.fixture(scope="module")
def both(fabric, plan, tmp_path_factory):
    """The plan measured with sweeps and point by point, on simulators alike (seed 3)."""
    out = {}
    for sweeps in (True, False):
        run_dir = tmp_path_factory.mktemp("sweeps") / "run"
        with GonioSimulator(fabric, RIG, seed=3) as sim, sim.instrument() as inst:
            sim.frame_log = []
            result = run_capture(plan, inst, run_dir, durable=False, sweeps=sweeps)
            out[sweeps] = (result, run_dir, sim.clock.now, sim.frame_log)
    return out


def test_the_plan_keeps_its_sweeps(plan, tmp_path):
    assert plan.sweeps == SWEEPS
    from brdfval.capture.planner import write_plan

    write_plan(plan, tmp_path / "plan.json")
    again = read_plan(tmp_path / "plan.json")
    assert again.sweeps == SWEEPS and again.digest() == plan.digest()
    bare = make_plan(RIG, SamplingPattern(plan.grid[:5]))
    assert "sweeps" not in bare.to_json()  # a plan without keeps the digest it always had
    doc = json.loads((tmp_path / "plan.json").read_text())
    doc["sweeps"][1] = [4, 9, "diagonal", 24]
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(Exception, match="sweep 1"):
        read_plan(tmp_path / "bad.json")


def test_sweeps_take_less_simulated_time_than_point_by_point(both, plan):
    (swept, _, t_sweep, _), (points, _, t_points, _) = both[True], both[False]
    assert swept.summary["sweeps"]["mode"] == "sweeps" and swept.summary["sweeps"]["reason"] is None
    assert points.summary["sweeps"]["mode"] == "point by point"
    # the same samples measured either way: every node of every slice, and the plan's others
    nodes = {tuple(g) for n in sweep_nodes(RIG, SWEEPS) for g in n.grid} | {tuple(g) for g in plan.grid}
    for _, run_dir, _, _ in both.values():
        records = _samples(run_dir)
        assert {tuple(r["grid"]) for r in records} == nodes
        assert len(records) == len({r["key"] for r in records}) == swept.summary["samples"] + \
            swept.summary["swept_extra_samples"]
    assert swept.summary["samples"] == points.summary["samples"] == plan.count
    ratio = t_sweep / t_points
    print(f"\nsimulated time with sweeps {t_sweep:.0f} s, point by point {t_points:.0f} s: ratio {ratio:.3f} "
          f"(plan estimate {plan.estimate['sweep_s'] / plan.estimate['sweep_points_s']:.3f}); "
          f"load {os.getloadavg()[0]:.1f}")
    assert ratio < 0.95
    assert swept.summary["sweeps"]["nodes_on_the_fly"] > 100


def test_swept_nodes_are_journaled_exactly(both, fabric):
    result, run_dir, _, frames = both[True]
    records = _samples(run_dir)
    on_the_fly = [r for r in records if "speed_deg_s" in r.get("sweep", {})]
    assert len(on_the_fly) == result.summary["sweeps"]["nodes_on_the_fly"]
    brackets = len(read_plan(run_dir / "plan.json").brackets)
    references = 2 * 16 * brackets  # dark and white frames before the first sample
    for r in records:
        target, readback = np.array(r["target"]), np.array(r["readback"])
        assert np.allclose(r["actual"], RIG.directions(readback)[0])
        own = frames[references + brackets * r["seq"]: references + brackets * (r["seq"] + 1)]
        travel = max(float(np.max(np.abs(b - a))) for _, _, a, b in own)  # the simulator's motion
        if r in on_the_fly:
            # captured around its node: the window's middle within half the window's travel of it
            assert np.abs(readback - target).max() <= r["sweep"]["window_deg"] / 2 + RIG.accuracy_deg
            # the smear the host computed from the profile it commanded is what the axes did
            assert r["sweep"]["smear_deg"] == pytest.approx(travel, abs=1e-4)
        else:
            assert travel == 0.0 and np.abs(readback - target).max() <= RIG.accuracy_deg
    assert 0.5 < result.summary["sweeps"]["largest_smear_deg"] < 15


def test_the_simulator_measures_at_the_moving_position(fabric, plan, tmp_path):
    """Noise-free: point by point the chain is exact; on the fly the frames see the specimen along
    the path of each exposure (smear), so the values differ from those at the node, by an amount
    bounded by how much the material varies over the travel."""
    values = {}
    for sweeps in (True, False):
        with GonioSimulator(fabric, RIG, noise=False, texture_contrast=0.0, drift_per_hour=0.0) as sim, \
                sim.instrument() as inst:
            run_capture(plan, inst, tmp_path / f"run{sweeps}", durable=False, assemble=False, sweeps=sweeps)
        records = _samples(tmp_path / f"run{sweeps}")
        _, _, v, _, (_, ev) = _results(tmp_path / f"run{sweeps}", None, False)
        plan_records = [r for r in records if not r.get("extra")]
        extra_records = [r for r in records if r.get("extra")]
        rel = np.concatenate([v / _truth(fabric, plan_records) - 1, ev / _truth(fabric, extra_records) - 1])
        values[sweeps] = (records, rel)
    assert np.abs(values[False][1]).max() < 1e-9
    moving = np.array(["speed_deg_s" in r.get("sweep", {}) for r in
                       [r for r in values[True][0] if not r.get("extra")] +
                       [r for r in values[True][0] if r.get("extra")]])
    rel = np.abs(values[True][1])
    assert rel[~moving].max() < 1e-9  # the first node of each movement is captured at rest
    assert rel[moving].max() > 1e-4  # smear is modelled: the test cannot pass trivially
    assert np.median(rel[moving]) < 0.02


def test_a_sweep_capture_reconstructs_like_the_offline_reconstruction(both, fabric):
    """Tolerance 0.5 dB: the captured table against the reconstruction, from the same samples'
    true values at the directions the rig reached, that the offline experiment makes."""
    for sweeps, (result, run_dir, _, _) in both.items():
        records = _samples(run_dir, extra=False)
        offline = table_from_grid_samples(np.array([r["grid"] for r in records]), _truth(fabric, records))
        captured = psnr(fabric, result.table)
        assert abs(captured - psnr(fabric, offline)) < 0.5, (sweeps, captured, psnr(fabric, offline))
    with np.load(both[True][1] / "samples.npz") as npz:
        assert len(npz["values"]) == both[True][0].summary["samples"]
        assert len(npz["swept_values"]) == both[True][0].summary["swept_extra_samples"] > 0


def test_an_interrupted_sweep_resumes_without_loss_or_repeat(fabric, plan, both, tmp_path):
    run_dir = tmp_path / "cut"
    with GonioSimulator(fabric, RIG, seed=3, faults=Faults(at={"disconnect": {70}})) as sim, \
            pytest.raises(InstrumentDisconnected):
        run_capture(plan, sim.instrument(timeout=0.05), run_dir, durable=False)
    before = _samples(run_dir)
    last = before[-1]
    assert "speed_deg_s" in last.get("sweep", {}), "the cut should fall inside a movement"
    same_sweep = [r for r in before if r.get("sweep", {}).get("index") == last["sweep"]["index"]]
    n_nodes = len(sweep_nodes(RIG, SWEEPS)[last["sweep"]["index"]].grid)
    assert 2 < len(same_sweep) < n_nodes - 2  # the cut is mid-sweep
    with GonioSimulator(fabric, RIG, seed=3) as sim, sim.instrument() as inst:
        resumed = resume_capture(run_dir, inst)
    after = _samples(run_dir)
    samples, duplicates = unique_samples(after)
    assert duplicates == 0 and len(after) == len(samples)
    assert [r["key"] for r in after[: len(before)]] == [r["key"] for r in before]  # nothing re-measured
    whole = both[True][1]
    assert {r["key"] for r in after} == {r["key"] for r in _samples(whole)}  # nothing lost
    assert resumed.summary["segments"] == 2 and resumed.summary["sweeps"]["mode"] == "sweeps"
    # the rest of the interrupted slice was swept, not measured point by point
    rest = [r for r in after[len(before):] if r.get("sweep", {}).get("index") == last["sweep"]["index"]]
    assert rest and any("speed_deg_s" in r["sweep"] for r in rest)
    reference = both[True][0]
    order_whole = np.lexsort(reference.directions.T)
    order_resumed = np.lexsort(resumed.directions.T)
    assert np.array_equal(reference.directions[order_whole], resumed.directions[order_resumed])
    np.testing.assert_allclose(resumed.values[order_resumed], reference.values[order_whole], rtol=0.05)


@pytest.mark.parametrize("controller", ["zaber firmware 6", "grbl"])
def test_a_controller_that_cannot_sweep_falls_back_point_by_point(fabric, plan, both, tmp_path, controller):
    kwargs = {"zaber_firmware": 6.06} if controller.startswith("zaber") else {"dialect": "grbl"}
    with GonioSimulator(fabric, RIG, seed=3, **kwargs) as sim, sim.instrument() as inst:
        result = run_capture(plan, inst, tmp_path / "run", durable=False, assemble=False)
        clock = sim.clock.now
    info = result.summary["sweeps"]
    assert info["mode"] == "point by point" and info["nodes_on_the_fly"] == 0
    assert ("firmware 6.06" if controller.startswith("zaber") else "GRBL") in info["reason"]
    assert result.summary["samples"] == plan.count
    assert {r["key"] for r in _samples(tmp_path / "run")} == {r["key"] for r in _samples(both[False][1])}
    if controller.startswith("zaber"):  # the same moves as a run told not to sweep
        assert clock == pytest.approx(both[False][2], abs=1.0)


def test_cli_sweeps_over_the_camera_pty(fabric, plan, tmp_path, capsys):
    """`capture run` on the simulator's ptys: the camera's clock (TIME/WAIT) times the captures."""
    from brdfval.capture.planner import write_plan
    from brdfval.cli import main

    small = make_plan(RIG, SamplingPattern(ALIGNMENT_SLICE.positions(), method="proposed1",
                                           parameters={"sweeps": SWEEPS[:1]}))
    write_plan(small, tmp_path / "plan.json")
    with GonioSimulator(fabric, RIG, seed=3) as sim:
        argv = ["capture", "run", "--port", sim.port, "--camera-port", sim.camera_port, "--plan",
                str(tmp_path / "plan.json"), "--out", str(tmp_path / "run"), "--quiet", "--no-table"]
        assert main(argv) == 0
        out = capsys.readouterr().out
        assert "1 slices measured as continuous sweeps" in out and "captured on the fly" in out
        assert main(["capture", "run", "--port", sim.url, "--plan", str(tmp_path / "plan.json"), "--out",
                     str(tmp_path / "points"), "--quiet", "--no-table", "--no-sweeps"]) == 0
        assert "point by point: sweeps switched off" in capsys.readouterr().out
    on_the_fly = [r for r in _samples(tmp_path / "run") if "speed_deg_s" in r.get("sweep", {})]
    assert len(on_the_fly) >= 40
