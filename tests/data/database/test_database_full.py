"""The full 150-material build (slow): time, Table 1 from index.json, every material checked."""

from __future__ import annotations

import json
import multiprocessing
import time

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.data.database import (
    TABLE1,
    build_database,
    load_database,
    second_highlight_ratio,
    store,
)
from brdfval.data.database.summary import table1_counts


@pytest.mark.slow
def test_full_build_under_two_minutes_and_matches_table1(tmp_path, capsys):
    start = time.perf_counter()
    folder = build_database(tmp_path / "db", workers=2, progress=False)
    elapsed = time.perf_counter() - start
    with capsys.disabled():
        print(f"\nfull database build (150 materials, 2 workers): {elapsed:.1f} s (limit 120 s)")
    assert elapsed < 120.0
    index = json.loads((folder / "index.json").read_text())
    assert index["count"] == 150 and index["complete"] is True
    counts = table1_counts(index["materials"])
    for category, (total, strong, weak, one, two, colours) in TABLE1.items():
        assert list(counts[category].values()) == [total, strong, weak, one, two, colours], category
    assert list(counts["total"].values()) == [150, 37, 57, 63, 31, 6]

    db = load_database(folder)
    assert db.values.nbytes < 2**30
    for k, name in enumerate(db.names):
        m = db.metadata[name]
        table = db[k]
        assert np.isfinite(table.values).all() and table.values.min() >= 0, name
        assert table.reciprocity_error < 1e-12 and table.theta0_error < 1e-12, name
        a = m["measured_anisotropy_index"]
        assert {"none": a < 1e-9, "weak": 0.02 < a < 0.2, "strong": a > 0.25}[m["anisotropy"]], name
        if m["category"] in ("fabric", "wood") and m["highlights"]:
            ratio = second_highlight_ratio(table)
            assert (ratio < 0.15) if m["highlights"] == 1 else (ratio > 0.25), name

    # Rerunning finds everything built (what `brdfval main` does first), then the summary.
    start = time.perf_counter()
    assert main(["db", "synth", "--out", str(folder), "--quiet"]) == 0
    assert time.perf_counter() - start < 10.0
    assert main(["db", "summary", "--db", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "materials:  150" in out and "incomplete" not in out
    total = next(x for x in out.splitlines() if x.startswith("total"))
    assert total.split() == ["total", "150", "37", "57", "63", "31", "6"]


@pytest.mark.slow
def test_spawned_workers_give_the_same_bytes(tmp_path, monkeypatch):
    names = ["m020_fabric20", "m121_wood01", "m150_others04"]
    forked = build_database(tmp_path / "fork", names=names, workers=2, progress=False)
    monkeypatch.setattr(store, "_pool_context", lambda: multiprocessing.get_context("spawn"))
    spawned = build_database(tmp_path / "spawn", names=names, workers=2, progress=False)
    for n in names:
        assert (forked / f"{n}.bin").read_bytes() == (spawned / f"{n}.bin").read_bytes()
