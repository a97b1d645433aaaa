"""The cross-validation experiment on a small subset: outputs, resumability, Dask equals local."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest

from brdfval.data.database import material_names
from brdfval.data.metrics import psnr
from brdfval.experiments.evaluate import EvaluateConfig, reconstruct_result, run_evaluate

DB_NAMES = [material_names()[i] for i in (2, 20, 45, 62, 101)]
QUERIES = DB_NAMES[1:3]
METHODS = ["adaptive", "lincomb", "slices", "proposed1", "proposed2", "oracle"]


def _config(db, out, **kw):
    base = dict(db=str(db), out=str(out), methods=METHODS, counts=[297], materials=QUERIES, passes=0,
                parameters={"oracle": {"candidates": 2}}, workers=1)
    base.update(kw)
    return EvaluateConfig(**base)


def _rows(out):
    with open(out / "results.csv", newline="", encoding="utf-8") as fh:
        return {(r["material"], r["method"], int(r["count"])): r for r in csv.DictReader(fh)}


@pytest.fixture(scope="module")
def run(tmp_path_factory, built_db):
    root = tmp_path_factory.mktemp("evaluate")
    db = built_db(root / "db", DB_NAMES)
    out = root / "out"
    stats = run_evaluate(_config(db, out), progress=False)
    return db, out, stats, root


def test_outputs(run):
    db, out, stats, _ = run
    assert stats.executed == len(METHODS) * len(QUERIES) and stats.failed == 0
    rows = _rows(out)
    assert len(rows) == len(METHODS) * len(QUERIES)
    assert all(r["status"] == "ok" and np.isfinite(float(r["psnr"])) for r in rows.values())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is True and summary["failed"] == [] and summary["missing"] == []
    assert set(summary["mean_psnr"]) == set(METHODS)
    assert summary["instability"]["adaptive"]["297"] == 0.0
    assert summary["provenance"]["database"]["n_materials"] == len(DB_NAMES)
    assert len(summary["provenance"]["database"]["index_sha256"]) == 64
    for m in METHODS:
        for q in QUERIES:
            assert (out / "patterns" / m / "297" / f"{q}.json").is_file()
    for f in ("fig6_297.png", "fig6_297.svg", "fig7.png", "fig7.svg"):
        assert (out / "figures" / f).stat().st_size > 1000
    # leave-one-out: no template method used the query itself
    for m in ("proposed1", "oracle"):
        for q in QUERIES:
            pat = json.loads((out / "patterns" / m / "297" / f"{q}.json").read_text())
            assert pat["source_material"] != q and pat["count"] == 297 + pat["parameters"]["uncounted"]


def test_reconstruct_result_reproduces_the_score(run):
    from brdfval.data.database.store import load_database

    db, out, _, _ = run
    database = load_database(db)
    rows = _rows(out)
    for method in ("lincomb", "proposed2"):
        rec = reconstruct_result(out, method, 297, QUERIES[0], database)
        assert psnr(database[QUERIES[0]], rec) == pytest.approx(float(rows[QUERIES[0], method, 297]["psnr"]),
                                                                abs=1e-4)


def test_rerun_redoes_nothing_and_changed_parameter_redoes_only_its_tasks(run):
    db, out, _, _ = run
    again = run_evaluate(_config(db, out), progress=False)
    assert again.executed == 0 and again.cached == len(METHODS) * len(QUERIES)
    batch4 = {"oracle": {"candidates": 2}, "proposed2": {"batch": 4}}
    changed = run_evaluate(_config(db, out, parameters=batch4), progress=False)
    assert changed.executed == len(QUERIES)  # only proposed2's tasks depend on its batch
    back = run_evaluate(_config(db, out), progress=False)
    assert back.executed == 0  # the original records are still there


def test_interrupted_run_resumes(run):
    db, out, _, root = run
    out2 = root / "interrupted"
    shutil.copytree(out / "cache" / "adaptive", out2 / "cache" / "adaptive")
    methods = ["slices", "lincomb", "proposed1"]
    first = run_evaluate(_config(db, out2, methods=methods), progress=False, max_tasks=2)
    assert first.executed == 2
    summary = json.loads((out2 / "summary.json").read_text())
    assert summary["complete"] is False and len(summary["missing"]) == len(methods) * len(QUERIES) - 2
    second = run_evaluate(_config(db, out2, methods=methods), progress=False)
    assert second.executed == len(methods) * len(QUERIES) - 2 and second.cached == 2
    assert json.loads((out2 / "summary.json").read_text())["complete"] is True


def test_dask_cluster_equals_local_run(run):
    from distributed import LocalCluster

    db, out, _, root = run
    out3 = root / "dask"
    methods = ["adaptive", "proposed1", "proposed2"]
    shutil.copytree(out / "cache" / "adaptive", out3 / "cache" / "adaptive")
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        stats = run_evaluate(_config(db, out3, methods=methods, scheduler=cluster.scheduler_address),
                             progress=False)
    assert stats.executed == len(methods) * len(QUERIES)
    local, remote = _rows(out), _rows(out3)
    assert set(remote) == {k for k in local if k[1] in methods}
    for key in remote:
        assert remote[key]["psnr"] == local[key]["psnr"], key
    b = json.loads((out3 / "summary.json").read_text())
    a = json.loads((out / "summary.json").read_text())
    for m in methods:
        assert a["mean_psnr"][m] == b["mean_psnr"][m]


def test_cli_help_has_an_example(capsys):
    from brdfval.cli import main

    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    assert "example:" in capsys.readouterr().out
