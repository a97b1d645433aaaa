import json

import numpy as np
import pytest

from brdfval.data.formats import SamplingPattern, read_pattern, write_pattern
from brdfval.errors import BRDFFormatError, BRDFValueError


def test_pattern_round_trip_in_canonical_order(tmp_path):
    p = SamplingPattern(np.array([[3, 5, 1, 7], [0, 9, 0, 3], [2, 2, 2, 1]]), method="adaptive",
                        source_material="m001_fabric01", parameters={"passes": 2})
    assert p.positions.tolist() == [[0, 0, 0, 0], [1, 7, 3, 5], [2, 1, 2, 2]]
    path = write_pattern(p, tmp_path / "p.json")
    doc = json.loads(path.read_text())
    assert doc["count"] == 3 and doc["method"] == "adaptive"
    q = read_pattern(path)
    assert q.positions.tolist() == p.positions.tolist() and q.parameters == {"passes": 2}


def test_duplicates_and_bad_files(tmp_path):
    with pytest.raises(BRDFValueError, match="twice"):
        SamplingPattern(np.array([[3, 5, 1, 7], [1, 7, 3, 5]]))
    (tmp_path / "a.json").write_text("{nope")
    with pytest.raises(BRDFFormatError, match="a.json: is not valid JSON"):
        read_pattern(tmp_path / "a.json")
    (tmp_path / "b.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(BRDFFormatError, match="not a sampling pattern"):
        read_pattern(tmp_path / "b.json")
    doc = {"format": "brdfval-sampling-pattern", "version": 1, "count": 2, "samples": [[1, 2, 3, 4]]}
    (tmp_path / "c.json").write_text(json.dumps(doc))
    with pytest.raises(BRDFFormatError, match="count 2 but lists 1"):
        read_pattern(tmp_path / "c.json")
    doc["samples"] = [[1, 2, 9, 4]]
    doc["count"] = 1
    (tmp_path / "d.json").write_text(json.dumps(doc))
    with pytest.raises(BRDFFormatError, match="outside"):
        read_pattern(tmp_path / "d.json")


@pytest.mark.parametrize("name", ["p.bin", "p.txt", "p", "p.json.partial"])
def test_write_pattern_refuses_a_name_not_ending_in_json(tmp_path, name):
    """Found by the audit of 2026-12-24: a pattern was written as JSON under any name (``p.bin``
    would then pass for a table file)."""
    with pytest.raises(BRDFFormatError, match=r"extension .*\*\.json"):
        write_pattern(SamplingPattern(np.array([[1, 2, 3, 4]])), tmp_path / name)
    assert not list(tmp_path.iterdir())
    assert write_pattern(SamplingPattern(np.array([[1, 2, 3, 4]])), tmp_path / "P.JSON").exists()
