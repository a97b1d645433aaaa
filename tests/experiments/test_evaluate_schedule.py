"""The dependency-aware schedule (issue 16) gives the results of the previous run order.

`_previous_run` is a frozen copy of the driver before the schedule: every shared pattern first, in
the plan's order, then every per-material task alone in the plan's order, all in this process. A
run with the new schedule (units of a method and material over its counts, started as soon as the
shared patterns they read exist, on two local processes, and on a Dask cluster of two worker
processes, the last one marked slow) must give the same PSNR and status for every task and the same
patterns.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from brdfval.data.database import material_names
from brdfval.data.formats import read_pattern
from brdfval.experiments import evaluate
from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate, simulate_schedule
from brdfval.sampling import METHODS

DB_NAMES = [material_names()[i] for i in (2, 20, 45, 101)]
QUERIES = DB_NAMES[1:3]
COUNTS = [297, 320]


def _config(db, out, **kw) -> EvaluateConfig:
    base = dict(db=str(db), out=str(out), methods=list(METHODS), counts=COUNTS, materials=QUERIES, passes=0,
                parameters={"oracle": {"candidates": 2}}, workers=2)
    base.update(kw)
    return EvaluateConfig(**base)


def _previous_run(config: EvaluateConfig) -> dict[tuple, dict]:
    """The run order before issue 16 (frozen copy), without the outputs: records by task."""
    out = Path(config.out)
    out.mkdir(parents=True)
    shared, tasks, _ = evaluate._plan(config, out)
    failed = {}
    for job in shared:
        if not all(Path(p).is_file() for p in job["paths"]):
            rec = evaluate._run_shared(job)
            if rec["status"] != "ok":
                failed[rec["key"]] = rec["error"]
    records = {}
    for t in tasks:
        errors = [failed[k] for k in t.pop("shared") if k in failed]
        if errors:
            t["shared_error"] = errors[0]
        rec = evaluate._run_unit({"tasks": [t]})["records"][0]
        records[rec["material"], rec["method"], int(rec["count"])] = {**rec, "pattern": t["pattern_path"]}
    return records


def _rows(out: Path) -> dict[tuple, dict]:
    with open(out / "results.csv", newline="", encoding="utf-8") as fh:
        return {(r["material"], r["method"], int(r["count"])): r for r in csv.DictReader(fh)}


def _same_as_previous(previous: dict[tuple, dict], out: Path, methods=tuple(METHODS)) -> None:
    previous = {k: v for k, v in previous.items() if k[1] in methods}
    rows = _rows(out)
    assert set(rows) == set(previous)
    for key, rec in previous.items():
        assert rec["status"] == "ok", (key, rec.get("error"))
        assert rows[key]["status"] == "ok" and rows[key]["psnr"] == f"{rec['psnr']:.6f}", key
        old = read_pattern(rec["pattern"])
        new = read_pattern(out / "patterns" / key[1] / str(key[2]) / f"{key[0]}.json")
        np.testing.assert_array_equal(new.positions, old.positions, err_msg=str(key))
        assert new.source_material == old.source_material


@pytest.fixture(scope="module")
def db(tmp_path_factory, built_db):
    return built_db(tmp_path_factory.mktemp("schedule-db") / "db", DB_NAMES)


@pytest.fixture(scope="module")
def previous(db, tmp_path_factory):
    root = tmp_path_factory.mktemp("schedule")
    return db, root, _previous_run(_config(db, root / "previous", workers=1))


def test_graph_schedule_on_two_processes_equals_the_previous_order(previous):
    db, root, records = previous
    out = root / "graph"
    stats = run_evaluate(_config(db, out, granularity="material"), progress=False)
    assert stats.executed == len(records) and stats.failed == 0
    assert stats.units == len(METHODS) * len(QUERIES)  # one unit per method and material: both counts
    _same_as_previous(records, out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["run"]["units"] == stats.units
    again = run_evaluate(_config(db, out), progress=False)
    assert again.executed == 0 and again.cached == len(records)


def test_phases_schedule_and_single_tasks_equal_the_previous_order(previous):
    db, root, records = previous
    out = root / "phases"
    stats = run_evaluate(_config(db, out, schedule="phases", workers=1), progress=False)
    assert stats.units == len(records)  # every task alone
    _same_as_previous(records, out)


@pytest.mark.slow
def test_dask_cluster_of_two_processes_equals_the_previous_order(previous):
    """Slow (a cluster of two spawned worker processes, 15 s on 2 cores): the default run covers
    its parts, the Dask path giving the local results (``test_evaluate.py::
    test_dask_cluster_equals_local_run``) and tasks on other processes giving the previous
    order's (`test_graph_schedule_on_two_processes_equals_the_previous_order`)."""
    from distributed import LocalCluster

    db, root, records = previous
    out = root / "dask"
    methods = ["adaptive", "uniform", "lincomb", "proposed1", "proposed2"]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, protocol="tcp", host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        stats = run_evaluate(_config(db, out, methods=methods, scheduler=cluster.scheduler_address,
                                     granularity="task"), progress=False)
    assert stats.slots == 2 and stats.executed == len(methods) * len(QUERIES) * len(COUNTS)
    assert stats.failed == 0
    _same_as_previous(records, out, methods)


class _Clock:
    """An executor in simulated time: a node takes ``seconds[name]``; records when each started."""

    def __init__(self, nodes, seconds, slots):
        self.nodes, self.seconds, self.capacity = nodes, seconds, slots
        self.now, self.started, self.done, self.running = 0.0, {}, set(), {}

    def submit(self, fn, payload, priority):
        from concurrent.futures import Future

        name = next(n for n, node in self.nodes.items() if node.payload is payload)
        assert self.nodes[name].deps <= self.done, name  # everything it reads is there
        self.started[name] = self.now
        future = Future()
        future.set_result({"key": name, "status": "ok", "records": []})
        self.running[future] = (self.now + self.seconds[name], name)
        return future

    def wait_first(self, futures):
        future = min(futures, key=lambda f: self.running[f])
        self.now, name = self.running.pop(future)
        self.done.add(name)
        return {future}


def test_units_start_as_soon_as_what_they_read_exists(db, tmp_path):
    """No barrier: while one long shared computation runs, units that do not read it run beside it;
    a unit never starts before what it reads is stored. The loop and `simulate_schedule` agree."""
    config = _config(db, tmp_path / "plan")
    shared, tasks, info = evaluate._plan(config, tmp_path / "plan")
    nodes, order = evaluate._graph(shared, tasks, info["n_db"], 2, "graph", "auto")
    long = next(n for n in nodes if n.startswith("global/"))
    seconds = {n: (100.0 if n == long else 1.0) for n in nodes}
    clock = _Clock(nodes, seconds, 2)
    for _ in evaluate._run_graph(clock, nodes, order, lambda node: None):
        pass
    assert set(clock.started) == set(nodes)
    others = [n for n in nodes if nodes[n].tasks and long not in nodes[n].deps]
    assert others and all(clock.started[n] < 100.0 for n in others)  # all beside the long one
    assert clock.now == pytest.approx(simulate_schedule(nodes, order, 2, seconds))
    barrier = evaluate._graph(shared, tasks, info["n_db"], 2, "phases", "task")
    phase_seconds = {n: (100.0 if n == long else 1.0) for n in barrier[0]}
    assert clock.now < simulate_schedule(*barrier, 2, phase_seconds)


def test_units_are_cut_for_many_workers_and_cover_every_task_once(db, tmp_path):
    config = _config(db, tmp_path / "plan")
    shared, tasks, info = evaluate._plan(config, tmp_path / "plan")
    keys = sorted(t["key"] for t in tasks)
    sizes = {}
    for slots, granularity in ((2, "material"), (2, "auto"), (1000, "auto")):
        nodes, order = evaluate._graph(shared, tasks, info["n_db"], slots, "graph", granularity)
        units = [n for n in nodes.values() if n.tasks]
        assert sorted(t["key"] for u in units for t in u.payload["tasks"]) == keys
        for u in units:  # one method and material per unit, its counts in the plan's order
            assert len({(t["method"], t["material"]) for t in u.payload["tasks"]}) == 1
            assert [t["count"] for t in u.payload["tasks"]] == sorted(t["count"] for t in u.payload["tasks"])
        sizes[slots, granularity] = len(units)
    assert sizes[2, "material"] == len(METHODS) * len(QUERIES)
    assert sizes[2, "material"] <= sizes[2, "auto"] < sizes[1000, "auto"] == len(tasks)
