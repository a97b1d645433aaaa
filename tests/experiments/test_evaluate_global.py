"""The *global* pattern is placed on each query through its alignment slice (Section 8)."""

from __future__ import annotations

import numpy as np

from brdfval.data.database import load_database
from brdfval.data.formats import read_pattern
from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate
from brdfval.preprocessing.alignment import alignment_slice_positions, estimate_shift_from_slice
from brdfval.sampling.global_pattern import rotate_pattern

NAMES = ["m009_fabric01", "m020_fabric20", "m121_wood01"]


def test_global_pattern_is_turned_onto_the_query(tmp_path, built_db):
    db_path = built_db(tmp_path / "db", NAMES)
    out = tmp_path / "run"
    run_evaluate(EvaluateConfig(db=str(db_path), out=str(out), methods=["global"], counts=[120],
                                materials=["m020_fabric20"], workers=1), progress=False)
    shared = sorted((out / "cache" / "global").rglob("120.json"))
    assert len(shared) == 1
    aligned = read_pattern(shared[0])
    used = read_pattern(out / "patterns" / "global" / "120" / "m020_fabric20.json")
    query = load_database(db_path, build=False)["m020_fabric20"]
    shift = estimate_shift_from_slice(query.at(alignment_slice_positions()))
    assert shift % 24 != 0, "choose a query that is not already in the template's frame"
    np.testing.assert_array_equal(used.positions, rotate_pattern(aligned, shift).positions)
    assert used.count == aligned.count == 120
