"""Measurement interface: rotations of positions, the table measurer, the step source."""

from __future__ import annotations

import numpy as np

from brdfval.data.grid import reciprocal_positions
from brdfval.sampling.measurement import StepSource, TableMeasurer, make_result, rotate_positions, run_steps


def test_rotate_positions_matches_table_rotation(random_table):
    t = random_table.reciprocal()
    p = reciprocal_positions()[::97]
    for s in (1, 7, 30):
        np.testing.assert_array_equal(t.rotated(s).at(rotate_positions(p, s)), t.at(p))


def _two_step():
    v1 = yield np.array([[1, 0, 1, 0]])
    v2 = yield np.array([[2, 3, 2, 5], [3, 1, 4, 4]])
    return make_result(np.array([[1, 0, 1, 0], [2, 3, 2, 5], [3, 1, 4, 4]]), np.vstack([v1, v2]), "test")


def test_run_steps_and_step_source_agree(random_table):
    m = TableMeasurer(random_table)
    a = run_steps(_two_step(), m)
    assert m.reads == 3 and a.pattern.count == 3
    src = StepSource(_two_step())
    got = None
    while (pos := src.next_positions(got)) is not None:
        got = random_table.at(pos)
    np.testing.assert_array_equal(src.result.values, a.values)
    np.testing.assert_array_equal(a.values, random_table.at(a.pattern.positions))
