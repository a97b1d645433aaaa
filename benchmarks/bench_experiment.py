"""Time of the whole experiment and of the main job: measured, broken down, and scaled out.

Targets (issue 16): the full experiment (150 materials x 5 counts, every method) in at most 15
minutes on the 2-core machine, with its peak memory; the main job (``brdfval main``, default
subset) in at most 3 minutes; the experiment on a Dask cluster, with the speed-up of 1 and 2
workers measured and the wall time on 100 workers estimated. Three parts, any of them::

    .venv/bin/python benchmarks/bench_experiment.py --results RUN_DIR     # a run, finished or not
    .venv/bin/python benchmarks/bench_experiment.py --results RUN_DIR --cache DIR  # run made with --cache
    .venv/bin/python benchmarks/bench_experiment.py --scale-out           # Dask LocalCluster 1 vs 2
    .venv/bin/python benchmarks/bench_experiment.py --main                # the main job, by stage
    .venv/bin/python benchmarks/bench_experiment.py --warm-main           # main job, cold vs warm

``--results`` reads a run folder (never writes to it): its wall time and peak memory
(``summary.json``, when finished), the workers' seconds per stage (Algorithm 1 and the other
shared patterns from the stored patterns' ``seconds``, each method's tasks from
``cache/tasks/*.json``, or ``--cache DIR``'s for a run made with ``brdfval evaluate --cache DIR``:
a shared cache also holds other runs' records, which then inform the estimate of tasks not run),
and replays the measured times through the scheduler
(`brdfval.experiments.evaluate.simulate_schedule`): the previous order (every shared pattern
first, a barrier, then the tasks), the dependency-aware schedule on 2 workers, and on 100 workers
with the units cut for 100. Tasks not yet run are given the mean of their method and count.
``--scale-out`` runs one subset experiment on a Dask LocalCluster of 1 and of 2 single-threaded
worker processes (fresh folders, so both compute everything) and prints the speed-up.
``--main`` runs the main job's stages under a temporary root (database, experiment, report) and
times each (``brdfval main --quiet`` does the same work). ``--warm-main`` runs, on the built-in
150-material database, a full-database run into a cache folder (``--full-methods``, default the
methods whose results are keyed by one material: adaptive and slices, and proposed1, whose
templates are Algorithm 1 on every database material; ``--full-counts``, default the main job's),
then the main job's database and experiment twice: cold (its own empty cache) and warm (on the
full run's cache, ``EvaluateConfig.cache``), and prints both wall times, the shared computations
(Algorithm 1 per material, the uniform tuning, the global pattern) and tasks each executed, and
whether every task's PSNR, status and pattern agree (they must: the reuse is exact). The report
stage is left out (nothing in it is cached). Timings on a shared machine are upper bounds: the
load average is printed with them.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import tempfile
import time
from collections import defaultdict
from pathlib import Path

__all__ = ["main"]

#: Today's figures (the integrator's, measured on the quiet 2-core machine) and the targets.
TODAY_FULL_MIN = 35.8  # database v2, 7 methods, 2026-12-13 (benchmarks/RESULTS.md)
TODAY_MAIN_MIN = 5 + 39 / 60  # database v2; about 17 min on v3 under load 5 to 10
TARGET_FULL_MIN = 15.0
TARGET_MAIN_MIN = 3.0
FULL_COUNTS = (297, 466, 911, 1438, 2007)


def _load() -> str:
    return "load average " + " / ".join(f"{x:.1f}" for x in os.getloadavg())


def _read(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _measured(cache: Path) -> tuple[dict[tuple, float], dict[tuple, float]]:
    """Worker seconds per finished task ``(method, count, material)`` and per stored shared pattern
    ``(producer, count, material or None)`` of the cache folder ``cache``."""
    tasks = {}
    for f in (cache / "tasks").glob("*.json"):
        r = _read(f)
        if isinstance(r, dict) and r.get("status") == "ok" and "wall_seconds" in r:
            tasks[r["method"], int(r["count"]), r["material"]] = float(r["wall_seconds"])
    shared = {}
    for producer in ("adaptive", "global", "uniform"):
        for f in (cache / producer).glob("*/**/*.json"):
            if f.name == "key.json":
                continue
            p = _read(f)
            seconds = ((p or {}).get("parameters") or {}).get("seconds")
            if seconds is None:
                continue
            if f.parent.parent.parent.name == producer:  # <producer>/<key>/<count>/<material>.<sha16>.json
                shared[producer, int(f.parent.name), f.stem.rpartition(".")[0] or f.stem] = float(seconds)
            else:  # <producer>/<key>/<count>.json
                shared[producer, int(f.stem), None] = float(seconds)
    return tasks, shared


def _per_task(task_s: dict, n_db: int):
    """Seconds of a task ``(method, count, material)``: measured, else the mean of its method and
    count, else a line through its two nearest measured counts (one: the scheduler's cost model
    through it), else that model."""
    from brdfval.experiments import evaluate

    by_mc = defaultdict(list)
    for (m, c, _), s in task_s.items():
        by_mc[m, c].append(s)
    means = {k: statistics.mean(v) for k, v in by_mc.items()}

    def seconds(method: str, count: int, material: str) -> tuple[float, bool]:
        if (method, count, material) in task_s:
            return task_s[method, count, material], True
        if (method, count) in means:
            return means[method, count], False
        model = functools.partial(evaluate._cost, evaluate._TASK_COST, method, n_db=n_db)
        measured = sorted((c for (m, c) in means if m == method), key=lambda c: abs(c - count))
        if len(measured) >= 2:  # a straight line through the two nearest measured counts
            (c0, c1) = measured[:2]
            slope = (means[method, c1] - means[method, c0]) / (c1 - c0)
            return max(0.0, means[method, c0] + slope * (count - c0)), False
        if measured:  # one count measured: the model's shape through it
            return means[method, measured[0]] * model(count) / model(measured[0]), False
        return model(count), False

    return seconds


def _node_seconds(nodes, task_s: dict, shared_s: dict, n_db: int) -> tuple[dict[str, float], int, int]:
    """Seconds of each node from measured times (`_per_task`; shared patterns likewise)."""
    from brdfval.experiments import evaluate

    task_seconds = _per_task(task_s, n_db)
    by_pc = defaultdict(list)
    for (p, c, _), s in shared_s.items():
        by_pc[p, c].append(s)
    seconds, measured, total = {}, 0, 0
    for name, node in nodes.items():
        s = 0.0
        if node.tasks:
            for t in node.payload["tasks"]:
                value, known = task_seconds(t["method"], int(t["count"]), t["material"])
                s += value
                measured += known
                total += 1
        else:
            for a in node.payload["artefacts"]:
                key = (a.producer.name, int(a.count), a.material)
                near = by_pc.get(key[:2])
                model = evaluate._cost(evaluate._SHARED_COST, key[0], key[1], n_db)
                guess = statistics.mean(near) if near else model
                s += shared_s.get(key, guess)
        seconds[name] = s
    return seconds, measured, total


def analyse(results: Path, db: str | None, methods: list[str] | None, counts: list[int] | None,
            workers: int, many: int, cache: Path | None = None) -> None:
    from brdfval.experiments import evaluate
    from brdfval.experiments.evaluate import EvaluateConfig, simulate_schedule
    from brdfval.sampling import METHODS

    summary = _read(results / "summary.json")
    if isinstance(summary, dict):
        db = db or summary["provenance"]["database"]["path"]
        methods = methods or summary["methods"]
        counts = counts or summary["counts"]
        materials = summary["materials"]
        parameters = summary["parameters"]["method_parameters"]
        passes = summary["parameters"].get("passes")
    else:
        db = db or str(Path("~/.cache/brdfval/db-v3-s0").expanduser())
        methods, counts = methods or list(METHODS), counts or list(FULL_COUNTS)
        materials, parameters, passes = None, {}, None
    cache = cache if cache is not None else results / "cache"
    if not (cache / "tasks").is_dir():
        raise SystemExit(f"{cache}: no task records (cache/tasks/); a run made with `brdfval evaluate "
                         "--cache DIR` keeps them in DIR: pass --cache DIR")
    task_s, shared_s = _measured(cache)
    with tempfile.TemporaryDirectory() as scratch:  # the plan is made for a scratch folder: never the run's
        config = EvaluateConfig(db=db, out=scratch, methods=methods, counts=counts, materials=materials,
                                passes=passes, parameters=parameters)
        shared, tasks, info = evaluate._plan(config, Path(scratch))
    n_db = info["n_db"]
    print(f"run {results}: {len(info['materials'])} materials, {n_db}-material database, counts {counts}, "
          f"{len(methods)} methods ({', '.join(methods)}); {len(tasks)} tasks, {len(shared)} shared "
          "computations")
    if isinstance(summary, dict):
        run = summary.get("run", {})
        wall = float(run.get("wall_seconds", float("nan")))
        print(f"measured wall time: {wall / 60:.1f} min (today {TODAY_FULL_MIN} min on database v2, "
              f"7 methods; target {TARGET_FULL_MIN:.0f} min); shared patterns done after "
              f"{run.get('shared_seconds', 0) / 60:.1f} min; {summary['parameters'].get('executor')}")
        if run.get("peak_rss_mib"):
            peaks = run["peak_rss_mib"]
            worker = (f"largest worker {peaks['worker']:.0f} MiB" if "worker" in peaks
                      else "workers not measured (one worker: in the main process; Dask: its own)")
            print(f"peak memory: main process {peaks.get('main', 0):.0f} MiB, {worker}")
    else:
        print("no summary.json (the run is not finished): times of what has been run so far")
    print("workers' seconds by stage (CPU-minutes; measured / all):")
    for producer in ("adaptive", "global", "uniform"):
        got = [s for k, s in shared_s.items() if k[0] == producer and k[1] in counts]
        if got:
            print(f"  shared {producer:<14} {sum(got) / 60:8.1f}   ({len(got)} patterns)")
    for m in methods:
        got = [s for k, s in task_s.items() if k[0] == m and k[1] in counts]
        if got:
            per = {c: statistics.mean(v) for c in counts
                   if (v := [s for k, s in task_s.items() if k[0] == m and k[1] == c])}
            detail = ", ".join(f"{c}: {v:.2f} s" for c, v in per.items())
            print(f"  tasks  {m:<14} {sum(got) / 60:8.1f}   ({len(got)} tasks; per task {detail})")
    rows = []
    for label, slots, schedule, granularity in (
            (f"previous order (barrier), {workers} workers", workers, "phases", "task"),
            (f"dependency-aware, {workers} workers", workers, "graph", "auto"),
            (f"dependency-aware, {many} workers", many, "graph", "auto")):
        nodes, order = evaluate._graph(shared, tasks, n_db, slots, schedule, granularity)
        seconds, measured, total = _node_seconds(nodes, task_s, shared_s, n_db)
        work = sum(seconds.values())
        span = simulate_schedule(nodes, order, slots, seconds)
        rows.append((label, span, work, len(nodes), max(seconds.values())))
    print(f"replayed through the scheduler ({measured} of {total} task times measured, the rest from "
          f"their method's measured ones):")
    for label, span, work, n, longest in rows:
        print(f"  {label:<40} {span / 60:7.1f} min wall   (work {work / 60:.1f} CPU-min, {n} nodes, "
              f"longest {longest:.0f} s, busy {work / span / int(label.split(', ')[-1].split()[0]):.0%})")
    print(f"  ({_load()} now; the tasks' times were taken under the load of their run)")


def scale_out(db_size: int, queries: int, counts: list[int]) -> None:
    from distributed import LocalCluster

    from brdfval.cli.main_job import seed_from_built
    from brdfval.data.database import default_database_path, material_specs
    from brdfval.databases import build_database
    from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate
    from brdfval.sampling import METHODS

    specs = material_specs(0)
    names = [s.name for s in specs[:: max(1, len(specs) // db_size)]][:db_size]
    with tempfile.TemporaryDirectory() as root:
        db = Path(root) / "db"
        seed_from_built(db, default_database_path(0), names)
        build_database(db, names=names, workers=2, progress=False)
        times = {}
        for n in (1, 2):
            with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                config = EvaluateConfig(db=str(db), out=str(Path(root) / f"out{n}"), methods=list(METHODS),
                                        counts=counts, materials=names[:queries],
                                        scheduler=cluster.scheduler_address)
                t0 = time.perf_counter()
                stats = run_evaluate(config, progress=False)
                times[n] = time.perf_counter() - t0
                print(f"dask LocalCluster, {n} worker(s): {times[n]:.1f} s wall, {stats.executed} tasks in "
                      f"{stats.units} units, {stats.failed} failed ({_load()})", flush=True)
        print(f"speed-up 2 workers / 1 worker: {times[1] / times[2]:.2f}x (ideal 2x; {db_size}-material "
              f"database, {queries} queries, counts {counts}, {len(METHODS)} methods)")
        # what the schedule allows with the 1-worker run's own task times (no start-up, no load)
        from brdfval.experiments import evaluate
        from brdfval.experiments.evaluate import simulate_schedule

        task_s, shared_s = _measured(Path(root) / "out1")
        config = EvaluateConfig(db=str(db), out=str(Path(root) / "plan"), methods=list(METHODS),
                                counts=counts, materials=names[:queries])
        shared, tasks, info = evaluate._plan(config, Path(root) / "plan")
        spans = {}
        for n in (1, 2):
            nodes, order = evaluate._graph(shared, tasks, info["n_db"], n, "graph", "auto")
            seconds, _, _ = _node_seconds(nodes, task_s, shared_s, info["n_db"])
            spans[n] = simulate_schedule(nodes, order, n, seconds)
        print(f"the same work replayed through the scheduler: {spans[1]:.1f} s on 1 worker, {spans[2]:.1f} s "
              f"on 2: {spans[1] / spans[2]:.2f}x (the rest of the measured wall time is start-up and load)")


def main_job(workers: int) -> None:
    from brdfval.cli.main_job import plan_main_job, seed_from_built
    from brdfval.data.database import default_database_path, load_database
    from brdfval.databases import build_database
    from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate
    from brdfval.reports import build_report
    from brdfval.sampling import METHODS

    with tempfile.TemporaryDirectory() as root:
        plan = plan_main_job(root)
        stages = {}
        t0 = time.perf_counter()
        seed_from_built(plan.db_dir, default_database_path(0), plan.database)
        build_database(plan.db_dir, workers=workers, progress=False, names=list(plan.database))
        stages["training database (copied from the built-in one)"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        config = EvaluateConfig(db=str(plan.db_dir), out=str(plan.results_dir), methods=tuple(METHODS),
                                counts=plan.counts, materials=list(plan.queries), workers=workers)
        stats = run_evaluate(config, progress=False)
        stages["experiment"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        build_report(plan.results_dir, plan.report_dir, db=load_database(plan.db_dir, build=False),
                     materials=list(plan.queries), progress=False, title="bench", workers=workers)
        stages["report (reconstructions, renderings)"] = time.perf_counter() - t0
        total = sum(stages.values())
        print(f"main job: {total / 60:.1f} min (today {TODAY_MAIN_MIN:.1f} min on v2; target "
              f"{TARGET_MAIN_MIN:.0f} min), {_load()}")
        for name, s in stages.items():
            print(f"  {name:<50} {s:7.1f} s")
        print(f"  experiment: shared patterns done after {stats.shared_seconds:.1f} s; workers' seconds: "
              f"shared {stats.shared_work_seconds:.0f}, tasks {stats.task_work_seconds:.0f}; peak memory "
              f"{stats.peak_rss_mib} MiB")


def warm_main(workers: int, full_methods: list[str], full_counts: list[int] | None,
              keep: Path | None) -> None:
    from brdfval.cli.main_job import plan_main_job, seed_from_built
    from brdfval.data.formats.pattern import read_pattern
    from brdfval.databases import build_database, default_database
    from brdfval.experiments.evaluate import EvaluateConfig, _plan, run_evaluate
    from brdfval.sampling import METHODS

    t0 = time.perf_counter()
    full_db = default_database(0, workers=workers, progress=False).path
    print(f"built-in database at {full_db} ({time.perf_counter() - t0:.0f} s to open or build), {_load()}")
    with tempfile.TemporaryDirectory() as tmp:
        root = keep if keep is not None else Path(tmp)
        cache = root / "shared-cache"
        plan = plan_main_job(root / "cold")
        counts = list(full_counts or plan.counts)
        t0 = time.perf_counter()
        full = run_evaluate(EvaluateConfig(db=str(full_db), out=str(root / "full"), methods=full_methods,
                                           counts=counts, materials=list(plan.queries), workers=workers,
                                           cache=str(cache)), progress=False)
        print(f"full-database run ({len(full_methods)} methods, counts {counts}, the main job's "
              f"{len(plan.queries)} queries on all the database): {time.perf_counter() - t0:.1f} s, "
              f"{full.shared_executed} shared computations, {full.executed} tasks, {_load()}")
        runs = {}
        for name, cache_dir in (("cold", None), ("warm", cache)):
            p = plan_main_job(root / name)
            t0 = time.perf_counter()
            seed_from_built(p.db_dir, full_db, p.database)
            build_database(p.db_dir, workers=workers, progress=False, names=list(p.database))
            t_db = time.perf_counter() - t0
            config = EvaluateConfig(db=str(p.db_dir), out=str(p.results_dir), methods=tuple(METHODS),
                                    counts=p.counts, materials=list(p.queries), workers=workers,
                                    cache=None if cache_dir is None else str(cache_dir))
            t0 = time.perf_counter()
            stats = run_evaluate(config, progress=False)
            t_exp = time.perf_counter() - t0
            runs[name] = (p, config, stats)
            print(f"main job, {name:<4} cache: database {t_db:5.1f} s + experiment {t_exp:6.1f} s = "
                  f"{(t_db + t_exp) / 60:.2f} min; shared computations (Algorithm 1 per material, uniform, "
                  f"global) run {stats.shared_executed}, found {stats.shared_cached}; tasks run "
                  f"{stats.executed}, cached {stats.cached}, failed {stats.failed}; {_load()}")
        # the warm run's results are the cold run's, task by task
        same, differ = 0, []
        tasks = {}
        for name, (p, config, _) in runs.items():
            _, planned, _ = _plan(config, p.results_dir)
            tasks[name] = {(t["method"], t["count"], t["material"]): t for t in planned}
        for key, t in tasks["cold"].items():
            w = tasks["warm"][key]
            rc = _read(Path(t["record_path"]))
            rw = _read(Path(w["record_path"]))
            pc = read_pattern(t["pattern_path"]).positions
            pw = read_pattern(w["pattern_path"]).positions
            if all(rc[f] == rw[f] for f in ("psnr", "status", "samples")) and (pc == pw).all():
                same += 1
            else:
                differ.append(key)
        print(f"warm vs cold: {same} of {len(tasks['cold'])} tasks identical (PSNR, status, pattern)"
              + (f"; DIFFERENT: {differ[:5]}" if differ else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, help="a run folder of brdfval evaluate (read only)")
    parser.add_argument("--cache", type=Path, default=None,
                        help="the run's cache folder when it was made with --cache (default RUN_DIR/cache)")
    parser.add_argument("--db", help="its database, when the run has no summary.json yet")
    parser.add_argument("--methods", nargs="+", help="its methods, when the run has no summary.json yet")
    parser.add_argument("--counts", type=int, nargs="+",
                        help="its counts, when the run has no summary.json yet")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--many", type=int, default=100, help="workers of the scale-out estimate")
    parser.add_argument("--scale-out", action="store_true",
                        help="measure Dask LocalCluster with 1 and 2 workers")
    parser.add_argument("--scale-db", type=int, default=12, help="database size of the scale-out run")
    parser.add_argument("--scale-queries", type=int, default=4)
    parser.add_argument("--scale-counts", type=int, nargs="+", default=[297, 911])
    parser.add_argument("--main", action="store_true", help="time the main job's stages")
    parser.add_argument("--warm-main", action="store_true",
                        help="time the main job cold and on the cache of a full-database run")
    parser.add_argument("--full-methods", nargs="+", default=["adaptive", "slices", "proposed1"],
                        help="methods of the full-database run of --warm-main")
    parser.add_argument("--full-counts", type=int, nargs="+", default=None,
                        help="counts of the full-database run of --warm-main (default: the main job's)")
    parser.add_argument("--keep", type=Path, default=None,
                        help="folder for the runs of --warm-main (default: a temporary one, removed)")
    args = parser.parse_args()
    if not (args.results or args.scale_out or args.main or args.warm_main):
        parser.error("say what to measure: --results DIR, --scale-out, --main, --warm-main")
    if args.results:
        analyse(args.results, args.db, args.methods, args.counts, args.workers, args.many, args.cache)
    if args.scale_out:
        scale_out(args.scale_db, args.scale_queries, args.scale_counts)
    if args.main:
        main_job(args.workers)
    if args.warm_main:
        warm_main(args.workers, args.full_methods, args.full_counts, args.keep)


if __name__ == "__main__":
    main()
