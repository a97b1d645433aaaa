"""Move ordering: planned tours beat the naive order and are permutations; plan files round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.capture.planner import (
    _nearest_neighbour,
    make_plan,
    order_moves,
    read_plan,
    tour_time,
    write_plan,
)
from brdfval.capture.rig import Rig
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import reciprocal_positions
from brdfval.errors import BRDFFormatError


def _pattern(n: int, seed: int = 0) -> SamplingPattern:
    rng = np.random.default_rng(seed)
    return SamplingPattern(reciprocal_positions()[rng.choice(29161, n, replace=False)], method="uniform")


def test_planned_order_is_a_permutation_and_faster():
    rig = Rig.default()
    plan = make_plan(rig, _pattern(400))
    e = plan.estimate
    assert e["planned_moves_s"] < 0.5 * e["naive_moves_s"]
    assert e["planned_s"] == pytest.approx(e["planned_moves_s"] + 400 * plan.capture_s)
    pattern_ids = {tuple(p) for p in _pattern(400).positions}
    assert {tuple(p) for p in plan.grid} == pattern_ids


def test_two_opt_never_worsens_nearest_neighbour():
    rig = Rig.default()
    rng = np.random.default_rng(3)
    pos = rig.quantise(
        rig.axis_positions(
            np.column_stack(
                [
                    rng.integers(0, 6, 300) * 15.0,
                    rng.integers(0, 48, 300) * 7.5,
                    rng.integers(0, 6, 300) * 15.0,
                    rng.integers(0, 48, 300) * 7.5,
                ]
            )
        )[0]
    )
    start = np.array([a.min_deg for a in rig.axes])
    nn = _nearest_neighbour(rig, pos, start)
    best = order_moves(rig, pos, start)
    assert sorted(best.tolist()) == list(range(300))
    assert tour_time(rig, pos, best, start) <= tour_time(rig, pos, nn, start) + 1e-9
    assert tour_time(rig, pos, best, start) < tour_time(rig, pos, np.arange(300), start)


def test_plan_file_round_trip_and_errors(tmp_path):
    rig = Rig.default()
    plan = make_plan(rig, _pattern(50))
    path = write_plan(plan, tmp_path / "plan.json")
    back = read_plan(path)
    assert back.digest() == plan.digest()
    assert np.array_equal(back.grid, plan.grid) and np.allclose(back.axes, plan.axes)
    path.write_text(path.read_text().replace('"count": 50', '"count": 51'))
    with pytest.raises(BRDFFormatError, match="count 51"):
        read_plan(path)
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(BRDFFormatError, match="not a capture plan"):
        read_plan(tmp_path / "x.json")
