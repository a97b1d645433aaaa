"""The paper's cross-validation comparison of sampling methods (Filip & Vavra 2014, Section 8).

Every method x sample count x material: choose the pattern (the query's values read only where
the method asks, `brdfval.sampling.measurement.TableMeasurer`), reconstruct, and score the PSNR
against the query's table (`brdfval.data.metrics`). The methods are those of the registry
(`brdfval.sampling.METHODS`); each says what it learns from the database, whether it leaves the
query out, and which shared patterns it reads. Output folder::

    results.csv            material, category, method, count, psnr, seconds, status, error
    summary.json           means, instability IS, timings, failures, provenance, and the paired
                           statistics (``statistics``: which differences hold, which method to
                           use per category and count; `brdfval.experiments.significance`)
    comparisons.csv        every paired comparison: scope, count, methods, n, mean difference and
                           its bootstrap 95 % interval, win rate, Wilcoxon p, Holm-adjusted p, holds
    patterns/<method>/<count>/<material>.json   every pattern used
    figures/               Figure 6 (fig6_<count>.png/.svg) and Figure 7 (fig7.png/.svg)
    cache/                 task records (cache/tasks/) and their patterns (cache/patterns/),
                           shared patterns (cache/adaptive/, cache/uniform/, cache/global/:
                           `brdfval.sampling.artefacts`); elsewhere with ``cache`` (``--cache``),
                           a folder that runs on several databases may share

One writer, and only this run's outputs: `run_evaluate` holds the folder's lock
(`brdfval.data.formats._lock`) for the run, so a second ``evaluate --out`` of the folder is refused
with the holder's pid; it holds its cache folder's lock too (``OUT/cache`` or ``cache``), so a
second run sharing that cache is refused the same way instead of computing the same shared
patterns again beside it (the lock is ``flock``: a killed run leaves none behind). The folder
carries `RESULTS_MARKER`, listing the pattern and figure files
evaluate wrote there (every file a run may write is listed before it is written); at the end of a
run the listed files that are not this run's outputs (the figures and patterns of an earlier run
with other counts, methods or materials, the pattern of a task that now failed) are removed, and
nothing else is. A folder that is neither new, empty, marked nor one of an earlier brdfval (only
evaluate's entries, its ``summary.json`` one evaluate wrote) is refused.

Cached and resumable, by content: each task is keyed by a SHA-256 of its inputs (method, count,
material, the method's parameters, what it learns from, the identity of the method's code and of
the metric, `brdfval.sampling.artefacts.code_identity`, and the keys of the shared patterns it
reads, which carry their own parameters, code and sources). What it learns from: for a method
that reads the database (`SamplingMethod.learns`: the template methods, lin.comb., linbasis,
global, tuned uniform, the oracle; with the query left out or not) the database's identity
(`brdfval.sampling.artefacts.database_digest`: every member's name, properties and checksum, the
query's included, since the code reads the whole database and leaves the query out itself); for
one that does not (adaptive, slices, untuned uniform) only the query's own table
(`brdfval.sampling.artefacts.table_digest`) and category. The adaptive patterns of Algorithm 1 are
keyed by their material's table alone. So a run on a database whose materials are a subset of
another's, sharing its cache folder (``cache``), reuses that run's adaptive patterns and its
tasks of the methods that learn nothing from the database, and a changed table re-runs only what
reads it. A task whose record exists, and whose pattern file is the one it recorded (its SHA-256),
is not run again, so a rerun after an interruption redoes nothing finished, and a changed
parameter or a change in a method's code re-runs only the tasks that depend on it.

Execution (`SCHEDULES`, `GRANULARITIES`): a dependency graph. The shared computations (the
adaptive patterns of the database materials, needed by *adaptive*, *proposed1* and the *oracle*;
the fixed *uniform* and *global* patterns) and the units of per-material tasks (by default one per
method and material over all its counts, run in turn by one worker, so that what a method keeps
per material, such as a leave-one-out basis, serves every count) are run as soon as what they read
is stored: there is no barrier between the two kinds, so no worker waits for the last Algorithm 1
while tasks that need none are left. Ready work is taken by upward rank (the longest chain of
estimated work from it to the end of the run: first what many costly units wait for, then the
largest units), on local processes (``workers``) or on an existing Dask cluster (``scheduler``
address), which receives every ready node with its priority. With many workers a unit is cut into
fewer counts so that none is a large part of a worker's share. ``schedule="phases"`` runs the
previous order (every shared pattern, then the tasks one by one in the plan's order); the results
are the same either way (tests/experiments/test_evaluate_schedule.py). ``seconds`` is the time the
method took to choose its pattern (Algorithm 1's run for *adaptive*; the tuning or search of the
fixed patterns is shared and not included).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import datetime as _dt
import functools
import hashlib
import heapq
import io
import json
import math
import multiprocessing
import os
import platform
import sys
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as futures_wait
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from brdfval import __version__
from brdfval.data.database import load_database
from brdfval.data.database.copies import database_copies
from brdfval.data.formats._atomic import ensure_folder, write_text_atomic
from brdfval.data.formats._lock import LOCK_NAME, folder_lock
from brdfval.data.formats._owned import read_marker, write_marker
from brdfval.data.formats.pattern import read_pattern, write_pattern
from brdfval.data.grid import N_RECIPROCAL_SAMPLES
from brdfval.data.metrics import instability, psnr
from brdfval.errors import BRDFFormatError, BRDFPathError, BRDFValueError
from brdfval.experiments.figures import write_figures
from brdfval.experiments.significance import NO_INTERVAL, compare_methods, describe_statistics, recommend
from brdfval.sampling import PAPER_COUNTS
from brdfval.sampling.artefacts import ArtefactStore, code_identity, database_digest
from brdfval.sampling.measurement import SamplingResult, TableMeasurer
from brdfval.sampling.method import Artefact, MethodContext, SamplingMethod, make_parameters
from brdfval.sampling.registry import METHODS, default_methods, get_method, reference_method
from brdfval.sampling.resources import Resources

__all__ = [
    "EvaluateConfig",
    "RunStats",
    "run_evaluate",
    "reconstruct_result",
    "summarise",
    "paired_statistics",
    "format_results_table",
    "format_recommendations",
    "SCORE_MODULES",
    "RESULTS_MARKER",
    "RESULTS_FORMAT",
    "SCHEDULES",
    "GRANULARITIES",
    "simulate_schedule",
]

CSV_COLUMNS = ("material", "category", "method", "count", "psnr", "seconds", "status", "error")
#: Columns of ``comparisons.csv`` (`brdfval.experiments.significance.PairedComparison`).
COMPARISON_COLUMNS = ("family", "scope", "count", "method_a", "method_b", "n", "mean_difference", "ci_low",
                      "ci_high", "win_rate", "p_value", "p_adjusted", "holds")
#: Code that scores a task besides the method's own: its identity is part of every task key.
SCORE_MODULES = ("brdfval.data.metrics",)


@dataclass
class EvaluateConfig:
    """What to run.

    Parameters
    ----------
    db
        Database folder (`brdfval.data.database.load_database`).
    out
        Results folder.
    methods, counts
        Methods (names in `brdfval.sampling.METHODS`; default: all but the bounds) and sample
        counts.
    materials
        Query materials (``None``: every material of the database).
    passes
        Refinement passes of Algorithm 1 for the adaptive patterns: *adaptive*'s, and the
        templates of proposed1 and the oracle (the parameters that name the shared option
        ``passes``); ``None``: their default.
    parameters
        Per method, parameters by name (``{"proposed2": {"batch": 4}}``); the rest keep their
        defaults (`brdfval.sampling.make_parameters`).
    workers
        Local worker processes (1 = in this process).
    scheduler
        Address of a running Dask scheduler (``tcp://host:port``); overrides ``workers``.
    schedule
        ``graph`` (default): a task starts as soon as the shared patterns it reads exist, the
        most urgent first; ``phases``: every shared pattern first, then the tasks in the plan's
        order (`SCHEDULES`). Results are the same; only the order and so the wall time differ.
    granularity
        How tasks are grouped into what one worker runs at a time (`GRANULARITIES`): ``auto``
        (default) one unit per method and material over its counts, cut where many workers
        would otherwise wait for a long unit.
    cache
        Folder of the task records and shared patterns (``None``: ``OUT/cache``). Runs on
        different databases may share one: what depends on one material only is keyed by its
        table, what depends on the database by the database (module docstring).
    """

    db: str
    out: str
    methods: Sequence[str] = field(default_factory=default_methods)
    counts: Sequence[int] = PAPER_COUNTS
    materials: Sequence[str] | None = None
    passes: int | None = None
    parameters: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    workers: int = 2
    scheduler: str | None = None
    schedule: str = "graph"
    granularity: str = "auto"
    cache: str | None = None

    def method_parameters(self, method: str) -> Any:
        """The parameters of ``method`` in this run (an instance of its parameters dataclass)."""
        entry = get_method(method)
        return make_parameters(entry, self.parameters.get(method), shared={"passes": self.passes})


@dataclass
class RunStats:
    """What a run did: tasks executed now, found in the cache, failed; seconds of wall time.

    ``shared_executed`` counts the shared computations run now (one per producer, parameters and
    material, over its counts where the producer batches them: one Algorithm 1 run per material),
    ``shared_cached`` those whose patterns were all stored already.
    ``interrupted``: the run was stopped (Ctrl-C) and wrote its outputs as a partial run.
    ``shared_seconds`` is the wall time until the last shared pattern was stored (0 when none was
    computed) and ``task_seconds`` the rest of the run: with the ``graph`` schedule per-material
    tasks run during the first part too. ``shared_work_seconds`` and ``task_work_seconds`` are
    the workers' seconds summed (work, not wall time); ``slots`` the tasks run at once, ``units``
    what the per-material tasks were grouped into; ``peak_rss_mib`` the peak resident memory of
    this process (``main``) and of the largest local worker process (``worker``; not known for a
    Dask cluster), from ``getrusage``.
    """

    executed: int = 0
    cached: int = 0
    failed: int = 0
    shared_executed: int = 0
    shared_cached: int = 0
    skipped: int = 0
    wall_seconds: float = 0.0
    shared_seconds: float = 0.0
    task_seconds: float = 0.0
    shared_work_seconds: float = 0.0
    task_work_seconds: float = 0.0
    slots: int = 1
    units: int = 0
    peak_rss_mib: dict[str, float] = field(default_factory=dict)
    executed_keys: list[str] = field(default_factory=list)
    interrupted: bool = False


def _sha(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


# --- worker side -------------------------------------------------------------------------------


@lru_cache(maxsize=2)
def _database(db_path: str):
    return load_database(db_path)


@lru_cache(maxsize=2)
def _resources(db_path: str, store_root: str, digest: str) -> Resources:
    """One worker's resources: the database, its template libraries and the run's artefact store."""
    return Resources(database=_database(db_path), store=ArtefactStore(store_root, digest))


_Task = Callable[[dict[str, Any]], dict[str, Any]]


def _one_blas_thread(fn: _Task) -> _Task:
    """Run a task with one BLAS thread: the pool's processes are the parallelism (no oversubscription)."""

    @functools.wraps(fn)
    def wrapper(payload: dict[str, Any]) -> dict[str, Any]:
        with threadpool_limits(limits=1):
            return fn(payload)

    return wrapper


@_one_blas_thread
def _run_shared(payload: dict[str, Any]) -> dict[str, Any]:
    """One shared computation: artefacts of one producer, parameters and material (any counts)."""
    t0 = time.perf_counter()
    try:
        _resources(payload["db"], payload["store"], payload["digest"]).compute(payload["artefacts"])
        return {"key": payload["key"], "status": "ok", "error": "", "seconds": time.perf_counter() - t0}
    except Exception as exc:  # recorded, the run goes on
        return {"key": payload["key"], "status": "failed", "error": f"{type(exc).__name__}: {exc}",
                "seconds": time.perf_counter() - t0, "traceback": traceback.format_exc()}


def _context(method: SamplingMethod, parameters: Any, resources: Resources, count: int, material: str,
             query=None, name: str | None = None) -> MethodContext:
    """What ``method`` may know about the task (leave-one-out, the truth for bounds only).

    Leave-one-out leaves out the query and the database's copies of it (`database_copies`).
    """
    exclude: tuple[str, ...] = ()
    if method.leave_one_out:
        copies = database_copies(resources.database).get(material, ()) if resources.has_database else ()
        exclude = (material, *copies)
    return MethodContext(count=int(count), parameters=parameters, resources=resources, query=material,
                         exclude=exclude,
                         truth=query if method.kind == "bound" else None, name=name)


def _select_and_score(payload: dict[str, Any]) -> tuple[Any, Any, float]:
    method = get_method(payload["method"])
    count, material = int(payload["count"]), payload["material"]
    if payload.get("shared_error"):
        raise BRDFValueError(f"its pattern could not be computed: {payload['shared_error']}")
    resources = _resources(payload["db"], payload["store"], payload["digest"])
    query = resources.database[material]
    parameters = make_parameters(method, payload["parameters"])
    context = _context(method, parameters, resources, count, material, query)
    measurer = TableMeasurer(query)
    t0 = time.perf_counter()
    result = method.select(measurer, context)
    seconds = float(result.info.get("seconds", time.perf_counter() - t0))
    if method.kind != "bound":
        # a method reads the query only at its pattern, and at the nodes of its sweeps (slices: the
        # counted samples are the sweeps' adaptive representation, all of which were measured)
        asked, expected = measurer.asked_ids, result.pattern.sample_ids
        if result.info.get("swept_ids") is not None:
            expected = np.union1d(expected, result.info["swept_ids"])
        if not np.array_equal(asked, expected):
            raise BRDFValueError(f"{method.name} read the query at {asked.size} samples but its pattern has "
                                 f"{result.pattern.count}")
    return result.pattern, method.reconstruct(result, context), seconds


def _run_task(payload: dict[str, Any]) -> dict[str, Any]:
    """One (method, count, material): select, reconstruct, score; writes the pattern and record."""
    record = {k: payload[k] for k in ("key", "method", "count", "material", "category")}
    t_task = time.perf_counter()
    try:
        pattern, recon, seconds = _select_and_score(payload)
        db = _database(payload["db"])
        pattern.parameters.setdefault("query", payload["material"])
        write_pattern(pattern, _pattern_copy_path(payload))  # the cache's copy, restored on a cache hit
        write_pattern(pattern, payload["pattern_path"])
        record["pattern_sha256"] = _file_sha256(payload["pattern_path"])
        record.update(psnr=float(psnr(db[payload["material"]], recon)), seconds=float(seconds),
                      status="ok", error="", template=pattern.source_material, samples=pattern.count)
    except Exception as exc:  # recorded, the run goes on
        record.update(psnr=float("nan"), seconds=float("nan"), status="failed",
                      error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
    record["wall_seconds"] = time.perf_counter() - t_task
    write_text_atomic(payload["record_path"], json.dumps(record, indent=1, default=str) + "\n")
    return record


@_one_blas_thread
def _run_unit(payload: dict[str, Any]) -> dict[str, Any]:
    """Tasks of one method and material (one or more counts) in turn, in one worker: what the method
    keeps per material between counts (its leave-one-out basis, the query's table) is reused."""
    return {"records": [_run_task(t) for t in payload["tasks"]]}


# --- executors ---------------------------------------------------------------------------------


class _Executor:
    """Local processes, this process, or a Dask cluster, behind ``submit(fn, payload, priority)`` and
    ``wait_first``.

    ``slots`` is how many tasks run at once (the workers, or the threads of the cluster's workers
    when it is asked); ``capacity`` how many the scheduler keeps submitted: as many as the slots
    for local processes, whose queue is first in first out (a task submitted early could not be
    overtaken by a more urgent one that becomes ready later), and no limit on a Dask cluster,
    which orders what it holds by ``priority`` itself and spreads it over however many workers it
    has.
    """

    def __init__(self, workers: int, scheduler: str | None) -> None:
        self._client = None
        self._pool = None
        if scheduler:
            from distributed import Client

            self._client = Client(scheduler)
            self.slots = max(1, sum(self._client.nthreads().values()))
            self.capacity: int | None = None
        else:
            if workers > 1:
                ctx = multiprocessing.get_context("spawn")
                self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
            self.slots = self.capacity = max(1, int(workers))
        self.description = (f"dask scheduler {scheduler}" if scheduler else
                            f"{workers} local processes" if workers > 1 else "this process")

    def submit(self, fn: Callable, payload: dict, priority: int) -> Future:
        if self._client is not None:
            return self._client.submit(fn, payload, pure=False, priority=priority)
        if self._pool is not None:
            return self._pool.submit(fn, payload)
        done: Future = Future()  # in this process: run now, hand back a finished future
        try:
            done.set_result(fn(payload))
        except BaseException as exc:  # re-raised by .result(), as a pool would
            done.set_exception(exc)
        return done

    def wait_first(self, futures: Iterable[Any]) -> set[Any]:
        """The futures of ``futures`` that are done, waiting until at least one is."""
        if self._client is not None:
            from distributed import wait

            return set(wait(list(futures), return_when="FIRST_COMPLETED").done)
        return set(futures_wait(list(futures), return_when=FIRST_COMPLETED).done)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)


# --- the schedule --------------------------------------------------------------------------------

#: Schedules of a run (`EvaluateConfig.schedule`): ``graph`` starts every task as soon as the
#: shared patterns it reads exist, most urgent first; ``phases`` is the order of brdfval before
#: it (every shared pattern first, then the per-material tasks one by one in the plan's order), kept
#: to compare against.
SCHEDULES = ("graph", "phases")
#: How per-material tasks are grouped into the units a worker runs (`EvaluateConfig.granularity`):
#: ``auto`` one unit per method and material over its counts, split where a unit would be a large
#: part of a slot's share of the work (many workers); ``material`` always one per method and
#: material; ``task`` one per method, count and material.
GRANULARITIES = ("auto", "material", "task")

#: Seconds of one task (choose + reconstruct + score): ``(fixed, per 1000 samples, share)``, where
#: ``share`` is the part that grows in proportion to the database (150 materials = 1). A model for
#: ordering and cutting only (results never depend on it), fitted to the per-task wall times of
#: the main job and the full run on database v3 (``benchmarks/bench_experiment.py --results`` prints
#: the measured ones); only the ratios matter.
_TASK_COST = {
    "adaptive": (0.1, 0.1, 0.0), "uniform": (0.2, 0.1, 0.0), "global": (0.1, 0.1, 0.0),
    "lincomb": (2.5, 0.3, 0.8), "linbasis": (3.5, 0.5, 0.5), "slices": (1.0, 0.2, 0.0),
    "proposed1": (0.2, 0.05, 0.5), "proposed2": (0.0, 8.0, 0.5), "oracle": (7.0, 4.5, 0.8),
}
#: Seconds of a shared computation, the same model (samples: of all the counts it computes):
#: Algorithm 1 on one material, and the database-wide global pattern and uniform tuning.
_SHARED_COST = {"adaptive": (0.0, 8.0, 0.0), "global": (15.0, 40.0, 1.0), "uniform": (0.0, 6.0, 1.0)}
#: A unit's cost target as a share of one slot's part of the run's estimated work (``auto``).
_UNIT_SHARE = 1 / 8


def _cost(table: Mapping[str, tuple[float, float, float]], name: str, samples: float, n_db: int) -> float:
    fixed, per_1000, share = table.get(name, (1.0, 1.0, 0.5))
    return (fixed + per_1000 * samples / 1000) * (1 - share + share * n_db / 150)


@dataclass
class _Node:
    """One thing a worker runs: a shared computation, or a unit of per-material tasks."""

    name: str
    fn: Callable[[dict[str, Any]], dict[str, Any]]
    payload: dict[str, Any]
    deps: frozenset[str]
    cost: float
    tasks: int = 0  # per-material tasks it covers (0: a shared computation)


def _shared_node(job: dict[str, Any], n_db: int) -> _Node:
    samples = sum(int(a.count) for a in job["artefacts"])
    return _Node(job["key"], _run_shared, job, frozenset(), _cost(_SHARED_COST, job["kind"], samples, n_db))


def _units(tasks: list[dict], costs: list[float], limit: float | None) -> list[tuple[list[dict], float]]:
    """Tasks grouped per method and material (in the plan's order), each group cut into units of
    consecutive tasks costing at most ``limit`` (``None``: no cut); one task alone is never cut."""
    groups: dict[tuple[str, str], list[int]] = {}
    for i, t in enumerate(tasks):
        groups.setdefault((t["method"], t["material"]), []).append(i)
    units: list[tuple[list[dict], float]] = []
    for members in groups.values():
        current: list[dict] = []
        total = 0.0
        for i in members:
            if current and limit is not None and total + costs[i] > limit:
                units.append((current, total))
                current, total = [], 0.0
            current.append(tasks[i])
            total += costs[i]
        units.append((current, total))
    return units


def _graph(shared: list[dict], tasks: list[dict], n_db: int, slots: int, schedule: str,
           granularity: str) -> tuple[dict[str, _Node], list[str]]:
    """The nodes of a run and their priority order (most urgent first).

    ``graph``: each unit waits for the shared computations its tasks read (no barrier), and the
    order is by upward rank, the longest chain of estimated work from a node to the end of the run
    (a shared computation that many costly units wait for first, then the largest units first).
    ``phases``: the shared computations first, then each task alone in the plan's order, every
    task waiting for every shared computation.
    """
    nodes = {job["key"]: _shared_node(job, n_db) for job in shared}
    task_costs = [_cost(_TASK_COST, t["method"], int(t["count"]), n_db) for t in tasks]
    if schedule == "phases":
        granularity = "task"
    limit: float | None = None
    if granularity == "task":
        limit = 0.0
    elif granularity == "auto":
        work = sum(task_costs) + sum(n.cost for n in nodes.values())
        limit = work / max(1, slots) * _UNIT_SHARE
    barrier = frozenset(nodes)
    units = []
    for members, cost in _units(tasks, task_costs, limit):
        reads = barrier if schedule == "phases" else barrier & {k for t in members for k in t["shared"]}
        counts = "+".join(str(t["count"]) for t in members)
        name = f"{members[0]['method']}/{members[0]['material']}/{counts}"
        units.append(name)
        nodes[name] = _Node(name, _run_unit, {"tasks": members}, reads, cost, len(members))
    if schedule == "phases":
        return nodes, [job["key"] for job in shared] + units
    dependents: dict[str, list[str]] = {}
    for node in nodes.values():
        for d in node.deps:
            dependents.setdefault(d, []).append(node.name)
    rank: dict[str, float] = {}
    for name in units:  # units are the ends of every chain
        rank[name] = nodes[name].cost
    for job in shared:
        key = job["key"]
        rank[key] = nodes[key].cost + max((rank[d] for d in dependents.get(key, ())), default=0.0)
    position = {name: i for i, name in enumerate(nodes)}
    return nodes, sorted(nodes, key=lambda n: (-rank[n], position[n]))


def _graph_state(nodes: Mapping[str, _Node], order: list[str]
                 ) -> tuple[dict[str, int], dict[str, set[str]], dict[str, list[str]], list[tuple[int, str]]]:
    """The start of a list schedule shared by `_run_graph` and `simulate_schedule`: each node's
    priority (earlier in ``order`` = more urgent), what it still waits for, who waits for it, and
    the heap of the nodes ready now."""
    priority = {name: len(order) - i for i, name in enumerate(order)}
    waiting = {name: set(node.deps) for name, node in nodes.items()}
    dependents: dict[str, list[str]] = {}
    for node in nodes.values():
        for d in node.deps:
            dependents.setdefault(d, []).append(node.name)
    ready = [(-priority[n], n) for n in order if not waiting[n]]
    heapq.heapify(ready)
    return priority, waiting, dependents, ready


def _run_graph(executor: _Executor, nodes: dict[str, _Node], order: list[str],
               prepare: Callable[[_Node], None]) -> Iterable[tuple[_Node, dict[str, Any]]]:
    """Run ``nodes``, each once every node it waits for is done, the most urgent ready one first.

    Yields ``(node, result)`` as they finish; a node's dependents are released after the caller
    has taken its result (``prepare(node)`` is called just before a node is submitted, so it sees
    every result of what the node waits for).
    """
    priority, waiting, dependents, ready = _graph_state(nodes, order)
    inflight: dict[Any, str] = {}
    while ready or inflight:
        while ready and (executor.capacity is None or len(inflight) < executor.capacity):
            _, name = heapq.heappop(ready)
            node = nodes[name]
            prepare(node)
            inflight[executor.submit(node.fn, node.payload, priority[name])] = name
        for future in sorted(executor.wait_first(inflight), key=lambda f: -priority[inflight[f]]):
            name = inflight.pop(future)
            yield nodes[name], future.result()
            for d in dependents.get(name, ()):
                waiting[d].discard(name)
                if not waiting[d]:
                    heapq.heappush(ready, (-priority[d], d))


def simulate_schedule(nodes: Mapping[str, _Node], order: list[str], slots: int,
                      seconds: Mapping[str, float] | None = None) -> float:
    """Wall seconds the schedule `_run_graph` follows would take on ``slots`` workers.

    A list schedule in simulated time: whenever a slot is free it takes the most urgent ready
    node. ``seconds`` gives each node's time (measured; default: its estimated ``cost``).
    """
    seconds = seconds or {}
    priority, waiting, dependents, ready = _graph_state(nodes, order)
    running: list[tuple[float, str]] = []
    now = 0.0
    while ready or running:
        while ready and len(running) < slots:
            _, name = heapq.heappop(ready)
            heapq.heappush(running, (now + float(seconds.get(name, nodes[name].cost)), name))
        now, name = heapq.heappop(running)
        for d in dependents.get(name, ()):
            waiting[d].discard(name)
            if not waiting[d]:
                heapq.heappush(ready, (-priority[d], d))
    return now


# --- the run -------------------------------------------------------------------------------------


def _provenance(db_path: Path, n_materials: int, digest: str) -> dict[str, Any]:
    return {
        "brdfval_version": __version__,
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"node": platform.node(), "system": platform.platform(), "cpus": os.cpu_count(),
                    "processor": platform.processor() or platform.machine()},
        "python": sys.version.split()[0],
        "database": {"path": str(db_path), "index_sha256": digest, "n_materials": n_materials},
    }


def _plan(config: EvaluateConfig, out: Path) -> tuple[list[dict], list[dict], dict[str, Any]]:
    """Shared and per-material task payloads (with keys and paths) and the run's identity."""
    db_path = str(Path(config.db).expanduser().resolve())
    db = _database(db_path)
    digest = database_digest(db_path)
    methods = list(dict.fromkeys(config.methods))
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise BRDFValueError(f"unknown method(s) {', '.join(unknown)}; known: {', '.join(METHODS)}")
    counts = [int(c) for c in dict.fromkeys(config.counts)]
    materials = list(db.names) if config.materials is None else list(config.materials)
    missing = [m for m in materials if m not in db]
    if missing:
        raise BRDFValueError(f"material(s) {', '.join(missing[:5])} are not in the database at {db_path}")
    cache = Path(config.cache).expanduser() if config.cache is not None else out / "cache"
    store = ArtefactStore(cache, digest)
    resources = Resources(database=db, store=store)
    copies = {m: c for m, c in database_copies(db).items() if m in materials}
    if copies:
        pairs = "; ".join(f"{m} = {', '.join(c)}" for m, c in list(copies.items())[:5])
        warnings.warn(f"the database at {db_path} holds materials with the same values ({pairs}"
                      f"{'; ...' if len(copies) > 5 else ''}): each is left out of the others' leave-one-out "
                      "database as the query itself", stacklevel=2)
    parameters = {m: config.method_parameters(m) for m in methods}
    code = {m: code_identity(METHODS[m].modules + SCORE_MODULES) for m in methods}
    learns = {m: METHODS[m].learns(parameters[m]) for m in methods}
    base = {"db": db_path, "store": str(cache), "digest": digest}
    # shared computations: one per artefact, or per (producer, parameters, material) over all
    # counts where the producer batches them (the uniform tuning)
    jobs: dict[tuple, dict] = {}
    job_of: dict[Artefact, str] = {}
    tasks: list[dict] = []
    for name in methods:
        method = METHODS[name]
        params = parameters[name]
        params_dict = dataclasses.asdict(params)
        for c in counts:
            for m in materials:
                artefacts = method.artefacts(_context(method, params, resources, c, m))
                for a in artefacts:
                    if a in job_of:
                        continue
                    batch_count = None if a.producer.batch_counts else a.count
                    group = (a.producer, a.parameters, a.material, batch_count)
                    label = "/".join(str(x) for x in (a.producer.name, store.key(a)[:16], a.material,
                                                      batch_count) if x is not None)
                    job = jobs.setdefault(group, {**base, "kind": a.producer.name, "key": label,
                                                  "per_material": a.producer.per_material,
                                                  "artefacts": [], "paths": []})
                    job["artefacts"].append(a)
                    job["paths"].append(str(store.path(a)))
                    job_of[a] = label
                key_src = {"method": name, "count": c, "material": m, "parameters": params_dict,
                           "code": code[name], "artefacts": sorted({store.key(a) for a in artefacts})}
                if learns[name]:
                    key_src["database"] = digest  # the whole database, the query's entry included
                else:  # the query alone: its table and the category its record reports
                    key_src["query"] = {"table": store.material_digest(m),
                                        "category": str(db.metadata[m].get("category", "?"))}
                key = _sha(key_src)
                tasks.append({**base, "key": key, "method": name, "count": c, "material": m,
                              "category": str(db.metadata[m].get("category", "?")),
                              "parameters": params_dict,
                              "shared": sorted({job_of[a] for a in artefacts}),
                              "record_path": str(cache / "tasks" / f"{key}.json"),
                              "pattern_path": str(out / "patterns" / name / str(c) / f"{m}.json")})
    damaged = [e for e in (store.damaged(a) for a in job_of) if e is not None]
    if damaged:  # every task reading it would fail, on every rerun: said once, before any work
        more = (f" ({len(damaged) - 1} more: {', '.join(e.path for e in damaged[1:4])}"
                f"{', ...' if len(damaged) > 4 else ''})") if len(damaged) > 1 else ""
        raise BRDFFormatError(damaged[0].path, damaged[0].problem + more)
    shared = sorted(jobs.values(), key=lambda j: j["per_material"])  # database-wide ones take longest
    # material by material, every method at a count before the next: an interrupted run leaves
    # complete comparisons for the materials it reached
    rank = {m: k for k, m in enumerate(methods)}
    tasks.sort(key=lambda t: (counts.index(t["count"]), materials.index(t["material"]), rank[t["method"]]))
    method_parameters = {m: dataclasses.asdict(parameters[m]) for m in methods}
    identity = {"methods": methods, "counts": counts, "materials": materials, "db": digest,
                "parameters": method_parameters}
    info = {"db_path": db_path, "digest": digest, "n_db": len(db.names), "methods": methods,
            "counts": counts, "materials": materials, "run_id": _sha(identity)[:16],
            "parameters": {"passes": config.passes, "method_parameters": method_parameters,
                           "code_identity": {m: code[m][:16] for m in methods},
                           "executor": "dask" if config.scheduler else f"local x{config.workers}"}}
    return shared, tasks, info


def _read_record(path: str | Path) -> dict[str, Any] | None:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


# --- the results folder: its lock, its marker, exactly this run's outputs ------------------------

#: The marker of a results folder: the pattern and figure files evaluate wrote there.
RESULTS_MARKER = ".brdfval-results.json"
RESULTS_FORMAT = "brdfval-results"
#: What a results folder of an earlier brdfval (before the marker) holds.
_RESULTS_LAYOUT = {"results.csv", "summary.json", "comparisons.csv", "patterns", "figures", "cache",
                   LOCK_NAME, RESULTS_MARKER}


def _file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _pattern_copy_path(task: dict[str, Any]) -> Path:
    """The cache's copy of a task's pattern: ``cache/patterns/<key>.json``."""
    return Path(task["record_path"]).parent.parent / "patterns" / f"{task['key']}.json"


def _restore_pattern(task: dict[str, Any], record: dict[str, Any]) -> bool:
    """Whether a cached task's pattern file is the one its record wrote, restored from the cache's
    copy when another run's pattern (or a lost, emptied or edited file) is there."""
    path = Path(task["pattern_path"])
    digest = record.get("pattern_sha256")
    if digest is None:  # a record of an earlier brdfval, without the digest
        try:
            return path.is_file() and read_pattern(path).count == record.get("samples", -1)
        except BRDFFormatError:
            return False
    if path.is_file() and _file_sha256(path) == digest:
        return True
    copy = _pattern_copy_path(task)
    if not (copy.is_file() and _file_sha256(copy) == digest):
        return False
    write_text_atomic(path, copy.read_text(encoding="utf-8"))
    return True


def _output_name(*parts: Any) -> str | None:
    """A relative output path from names, or None when a name could leave the folder."""
    names = [str(p) for p in parts]
    if any(not n or n in (".", "..") or any(c in n for c in "/\\\0") for n in names):
        return None
    return "/".join(names)


def _pattern_output(method: Any, count: Any, material: Any) -> str | None:
    return _output_name("patterns", method, count, f"{material}.json")


def _figure_outputs(counts: Iterable[Any]) -> set[str]:
    stems = [f"fig6_{int(c)}" for c in counts] + ["fig7"]
    return {f"figures/{stem}.{ext}" for stem in stems for ext in ("png", "svg")}


def _earlier_outputs(out: Path) -> set[str]:
    """Outputs of a results folder written before the marker: from its summary and task records."""
    files: set[str] = set()
    summary: Any = None
    with contextlib.suppress(OSError, ValueError, RecursionError):
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    if isinstance(summary, dict):
        with contextlib.suppress(TypeError, ValueError):
            for m in summary.get("methods") or []:
                for c in summary.get("counts") or []:
                    files |= {_pattern_output(m, int(c), mat) for mat in summary.get("materials") or []}
            files |= _figure_outputs(int(c) for c in summary.get("counts") or [])
    for path in sorted((out / "cache" / "tasks").glob("*.json")):
        rec = _read_record(path)
        if isinstance(rec, dict):
            files.add(_pattern_output(rec.get("method"), rec.get("count"), rec.get("material")))
    return {f for f in files if f and (out / f).is_file()}


def _claim_results_folder(out: Path) -> set[str]:
    """The outputs earlier runs wrote in ``out``; refuse a folder evaluate cannot prove is its own."""
    marker = read_marker(out / RESULTS_MARKER, RESULTS_FORMAT)
    if marker is not None:
        return {f for f in marker.get("files") or [] if isinstance(f, str)}
    entries = sorted(p.name for p in out.iterdir() if p.name != LOCK_NAME)
    if not entries:
        return set()
    foreign = [e for e in entries if e not in _RESULTS_LAYOUT]
    if not foreign and ((out / "summary.json").exists() or (out / "results.csv").exists()):
        summary = _read_record(out / "summary.json")
        if not (isinstance(summary, dict) and "run_id" in summary):
            foreign = ["a summary.json or results.csv that evaluate did not write"]
    if foreign:
        raise BRDFPathError(out, f"holds {foreign[0]} and is not a brdfval results folder (no "
                                 f"{RESULTS_MARKER}): evaluate writes into a new or empty folder, or "
                                 "one it wrote before")
    return _earlier_outputs(out)


def _planned_outputs(config: EvaluateConfig) -> set[str]:
    """Every pattern and figure file a run of ``config`` may write (listed before any is written)."""
    db = _database(str(Path(config.db).expanduser().resolve()))
    materials = [m for m in (db.names if config.materials is None else config.materials) if m in db]
    methods = [m for m in dict.fromkeys(config.methods) if m in METHODS]
    counts = [int(c) for c in dict.fromkeys(config.counts)]
    files = {_pattern_output(m, c, mat) for m in methods for c in counts for mat in materials}
    return {f for f in files if f} | _figure_outputs(counts)


def _check_config(config: EvaluateConfig) -> None:
    """Refuse, naming the value, a run that cannot start: before anything is created or written.

    The database must open; methods, materials, schedule and granularity must be known; every
    count must lie in 1..n_s (`N_RECIPROCAL_SAMPLES`: there are no more distinct samples to
    choose); the cache folder must not be a file. A method's own lower bound of a count
    (Algorithm 1's one sample per subspace, proposed1's initial samples) is its own and is
    reported by its tasks.
    """
    if config.schedule not in SCHEDULES:
        raise BRDFValueError(f"schedule {config.schedule!r} is not one of {', '.join(SCHEDULES)}")
    if config.granularity not in GRANULARITIES:
        raise BRDFValueError(f"granularity {config.granularity!r} is not one of {', '.join(GRANULARITIES)}")
    unknown = [m for m in dict.fromkeys(config.methods) if m not in METHODS]
    if unknown:
        raise BRDFValueError(f"unknown method(s) {', '.join(unknown)}; known: {', '.join(METHODS)}")
    if not list(config.methods) or not list(config.counts):
        raise BRDFValueError("a run needs at least one method and one count")
    for c in config.counts:
        integer = isinstance(c, int | np.integer) and not isinstance(c, bool)
        if not integer or not 1 <= int(c) <= N_RECIPROCAL_SAMPLES:
            raise BRDFValueError(f"count {c!r} is not an integer in 1..{N_RECIPROCAL_SAMPLES} (the number of "
                                 "distinct reciprocal samples)")
    db_path = str(Path(config.db).expanduser().resolve())
    db = _database(db_path)
    if config.materials is not None:
        missing = [m for m in config.materials if m not in db]
        if missing:
            raise BRDFValueError(f"material(s) {', '.join(missing[:5])} are not in the database at {db_path}")
    if config.cache is not None:
        cache = Path(config.cache).expanduser()
        if os.path.lexists(cache) and not cache.is_dir():
            raise BRDFPathError(cache, "is not a folder: --cache names the folder of the task records and "
                                       "shared patterns")


def _holding_results_folder(fn: Callable[..., RunStats]) -> Callable[..., RunStats]:
    """Run ``fn(config, ...)`` holding the lock of ``config.out``, its outputs listed in its marker first."""

    @functools.wraps(fn)
    def wrapper(config: EvaluateConfig, *args: Any, **kwargs: Any) -> RunStats:
        out = Path(config.out).expanduser()
        _check_config(config)  # a refused run creates nothing: not even the folder or its lock
        if out.is_dir():
            _claim_results_folder(out)  # refuse a foreign folder before writing even the lock file
        ensure_folder(out)
        cache = Path(config.cache).expanduser() if config.cache is not None else out / "cache"
        # the cache too has one writer: two runs sharing it would compute the same shared patterns
        # twice (their writes are atomic, so only the work is lost); the default one is locked as
        # well, since another run may name it with --cache
        with folder_lock(out, "brdfval evaluate"), folder_lock(cache, "brdfval evaluate"):
            listed = _claim_results_folder(out) | _planned_outputs(config)
            write_marker(out / RESULTS_MARKER, RESULTS_FORMAT, files=sorted(listed))
            return fn(config, *args, **kwargs)

    return wrapper


def _settle_outputs(out: Path, tasks: list[dict], records: dict[str, dict], figures: list[Path],
                    run_id: str) -> None:
    """Remove the listed outputs that are not this run's; list exactly this run's in the marker."""
    marker = read_marker(out / RESULTS_MARKER, RESULTS_FORMAT) or {}
    listed = {f for f in marker.get("files") or [] if isinstance(f, str)}
    current = {Path(p).resolve().relative_to(out.resolve()).as_posix() for p in figures if Path(p).is_file()}
    for t in tasks:
        rec = records.get(t["key"])
        name = _pattern_output(t["method"], t["count"], t["material"])
        if rec is not None and rec.get("status") == "ok" and name and (out / name).is_file():
            current.add(name)
    for name in sorted(listed - current):
        path = out / name
        if _output_name(*name.split("/")) != name or name.split("/")[0] not in ("patterns", "figures"):
            continue  # not a path evaluate writes: never touched
        if path.is_file() and not path.is_symlink():
            path.unlink()
        for folder in path.parents:
            if folder == out or not folder.is_dir() or any(folder.iterdir()):
                break
            folder.rmdir()
    write_marker(out / RESULTS_MARKER, RESULTS_FORMAT, run_id=run_id, files=sorted(current))


@_holding_results_folder
def run_evaluate(config: EvaluateConfig, progress: bool = True, max_tasks: int | None = None) -> RunStats:
    """Run (or resume) the experiment and write ``results.csv``, ``summary.json`` and figures.

    Parameters
    ----------
    config
        What to run (`EvaluateConfig`).
    progress
        tqdm bars with counts and time left (shared patterns, per-material tasks).
    max_tasks
        Stop after this many newly executed per-material tasks (an interruption, for tests); the
        summary then says ``complete: false`` and lists the missing tasks.

    Returns
    -------
    RunStats
    """
    t_start = time.perf_counter()
    if config.schedule not in SCHEDULES:
        raise BRDFValueError(f"schedule {config.schedule!r} is not one of {', '.join(SCHEDULES)}")
    if config.granularity not in GRANULARITIES:
        raise BRDFValueError(f"granularity {config.granularity!r} is not one of {', '.join(GRANULARITIES)}")
    out = Path(config.out).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    shared, tasks, info = _plan(config, out)
    stats = RunStats()
    todo_shared = [s for s in shared if not all(Path(p).is_file() for p in s["paths"])]
    stats.shared_cached = len(shared) - len(todo_shared)
    todo = []
    for t in tasks:  # a task's key holds the keys of the shared patterns it reads: checked before they exist
        rec = _read_record(t["record_path"])
        if (rec is not None and rec.get("key") == t["key"] and rec.get("status") == "ok"
                and _restore_pattern(t, rec)):
            stats.cached += 1
            continue
        todo.append(t)
    if max_tasks is not None:
        stats.skipped = max(0, len(todo) - int(max_tasks))
        todo = todo[: int(max_tasks)]
    executor = _Executor(max(1, int(config.workers)), config.scheduler)
    stats.slots = executor.slots
    nodes, order = _graph(todo_shared, todo, info["n_db"], executor.slots, config.schedule,
                          config.granularity)
    stats.units = sum(1 for n in nodes.values() if n.tasks)
    shared_failed: dict[str, str] = {}

    def prepare(node: _Node) -> None:
        for t in node.payload.get("tasks", ()):
            failed = [shared_failed[k] for k in t.pop("shared", ()) if k in shared_failed]
            if failed:
                t["shared_error"] = failed[0]

    shared_left = len(todo_shared)
    bars = [tqdm(total=len(todo_shared), desc="shared patterns", unit="task", disable=not progress,
                 position=0),
            tqdm(total=len(todo), desc=f"evaluate ({executor.description})", unit="task",
                 disable=not progress, position=1)]
    interrupted = False
    try:
        for node, result in _run_graph(executor, nodes, order, prepare):
            if not node.tasks:
                if result["status"] != "ok":
                    shared_failed[result["key"]] = result["error"]
                stats.shared_work_seconds += float(result["seconds"])
                stats.shared_executed += 1
                shared_left -= 1
                if not shared_left:
                    stats.shared_seconds = time.perf_counter() - t_start
                bars[0].update(1)
                continue
            for rec in result["records"]:
                stats.executed += 1
                stats.executed_keys.append(rec["key"])
                stats.failed += rec["status"] != "ok"
                stats.task_work_seconds += float(rec.get("wall_seconds", 0.0))
            bars[1].update(len(result["records"]))
    except KeyboardInterrupt:
        # Ctrl-C: the folder is made to describe this run (its finished tasks, the rest listed as
        # missing) before the interruption goes on, so that its summary never names an earlier run
        # whose patterns this one has begun to replace
        interrupted = True
    finally:
        for bar in bars:
            bar.close()
        executor.close()
    stats.task_seconds = time.perf_counter() - t_start - stats.shared_seconds
    stats.peak_rss_mib = _peak_rss_mib(worker=config.scheduler is None and int(config.workers) > 1)
    records = {}
    for t in tasks:
        rec = _read_record(t["record_path"])
        if rec is not None and rec.get("key") == t["key"]:
            records[t["key"]] = rec
    stats.wall_seconds = time.perf_counter() - t_start
    stats.interrupted = interrupted
    _write_outputs(out, tasks, records, info, shared_failed, stats)
    if interrupted:
        raise KeyboardInterrupt
    return stats


def _peak_rss_mib(worker: bool) -> dict[str, float]:
    """Peak resident memory of this process and of its largest finished child (MiB; Linux units)."""
    try:
        import resource
    except ImportError:  # not on this platform
        return {}
    peaks = {"main": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    if worker:
        peaks["worker"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {k: round(v, 1) for k, v in peaks.items()}


def summarise(rows: list[dict[str, Any]], methods: list[str], counts: list[int]) -> dict[str, Any]:
    """Mean PSNR, instability IS (against *adaptive*, `reference_method`) and mean seconds per method
    and count."""
    reference = reference_method()
    ok = [r for r in rows if r["status"] == "ok" and math.isfinite(float(r["psnr"]))]
    by = {(r["method"], int(r["count"]), r["material"]): r for r in ok}
    mean_psnr: dict[str, dict[str, float | None]] = {}
    inst: dict[str, dict[str, float | None]] = {}
    secs: dict[str, dict[str, float | None]] = {}
    for m in methods:
        mean_psnr[m], inst[m], secs[m] = {}, {}, {}
        for c in counts:
            these = [r for r in ok if r["method"] == m and int(r["count"]) == c]
            mean_psnr[m][str(c)] = float(np.mean([float(r["psnr"]) for r in these])) if these else None
            secs[m][str(c)] = float(np.mean([float(r["seconds"]) for r in these])) if these else None
            pairs = [(float(by[reference, c, r["material"]]["psnr"]), float(r["psnr"])) for r in these
                     if (reference, c, r["material"]) in by]
            inst[m][str(c)] = instability([a for a, _ in pairs], [b for _, b in pairs]) if pairs else None
    return {"mean_psnr": mean_psnr, "instability": inst, "mean_seconds": secs}


def paired_statistics(rows: list[dict[str, Any]], methods: list[str], counts: list[int]
                      ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Which differences are real (`brdfval.experiments.significance`), over the ranked methods.

    Returns the ``statistics`` entry of ``summary.json`` (how they were made, the recommendation
    per scope and count, the comparisons of all pairs over all materials) and every comparison
    made, the rows of ``comparisons.csv``: family ``pairs`` (all pairs over all materials, one
    Holm family per count) and family ``best`` (per scope and count, the best method against each
    other one, the comparisons the recommendations rest on).
    """
    ranked = [m for m in methods if m in METHODS and METHODS[m].ranked]
    pairs = compare_methods(rows, ranked, counts)
    recs, per_scope = recommend(rows, ranked, counts)
    comparisons = ([{**c.to_dict(), "family": "pairs"} for c in pairs]
                   + [{**c.to_dict(), "family": "best"} for c in per_scope])
    statistics = {**describe_statistics(), "methods": ranked,
                  "recommendations": [r.to_dict() for r in recs],
                  "comparisons": [c.to_dict() for c in pairs]}
    return statistics, comparisons


def format_results_table(summary: dict[str, Any]) -> str:
    """The mean-PSNR (IS) table of a ``summary.json`` as text, one method per line."""
    counts = [str(c) for c in summary["counts"]]
    lines = ["mean PSNR [dB] (IS)  " + "  ".join(f"{c:>13}" for c in counts)]
    for m in summary["methods"]:
        cells = []
        for c in counts:
            v, s = summary["mean_psnr"][m].get(c), summary["instability"][m].get(c)
            cell = f"{'-' if v is None else f'{v:6.2f}'} ({'-' if s is None else f'{s:4.2f}'})"
            cells.append(cell.rjust(13))
        lines.append(f"{m:<20} " + "  ".join(cells))
    return "\n".join(lines)


def format_recommendations(summary: dict[str, Any]) -> str:
    """Which method to use per scope and count (``summary.json``'s statistics) as text."""
    statistics = summary.get("statistics") or {}
    lines = [f"which method (paired over materials; a difference holds when {statistics.get('holds', '?')}):"]
    for r in statistics.get("recommendations", []):
        if r["ci_low"] is None and r["ci_high"] is None:
            interval = f"{NO_INTERVAL} (n = {r['n']})"
        else:
            low, high = (f"{x:.2f}" if x is not None else "-" for x in (r["ci_low"], r["ci_high"]))
            interval = f"[{low}, {high}]"
        line = f"  {r['scope']:<15} {r['count']:>5}: {r['method']} {r['mean_psnr']:.2f} dB {interval}"
        if r["tied"]:
            line += f", not distinguished from {', '.join(r['tied'])}"
        elif r["runner_up"] is not None:
            line += f", {r['margin']:+.2f} dB over {r['runner_up']} (holds)"
        lines.append(line)
    return "\n".join(lines)


def _write_outputs(out: Path, tasks: list[dict], records: dict[str, dict], info: dict[str, Any],
                   shared_failed: dict[str, str], stats: RunStats) -> None:
    rows, failed, missing = [], [], []
    for t in tasks:
        rec = records.get(t["key"])
        if rec is None:
            missing.append({"material": t["material"], "method": t["method"], "count": t["count"]})
            continue
        row = {k: rec.get(k, "") for k in CSV_COLUMNS}
        rows.append(row)
        if rec["status"] != "ok":
            failed.append({"material": t["material"], "method": t["method"], "count": t["count"],
                           "error": rec.get("error", "")})
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({**r, "psnr": f"{float(r['psnr']):.6f}", "seconds": f"{float(r['seconds']):.6f}"})
    write_text_atomic(out / "results.csv", buf.getvalue())
    summary = {
        "run_id": info["run_id"],
        "complete": not failed and not missing,
        "methods": info["methods"],
        "counts": info["counts"],
        "materials": info["materials"],
        **summarise(rows, info["methods"], info["counts"]),
        "failed": failed,
        "missing": missing,
        "shared_failures": shared_failed,
        "parameters": info["parameters"],
        "run": {"executed": stats.executed, "cached": stats.cached, "failed": stats.failed,
                "shared_executed": stats.shared_executed, "shared_cached": stats.shared_cached,
                "wall_seconds": round(stats.wall_seconds, 3),
                "shared_seconds": round(stats.shared_seconds, 3),
                "task_seconds": round(stats.task_seconds, 3),
                "shared_work_seconds": round(stats.shared_work_seconds, 3),
                "task_work_seconds": round(stats.task_work_seconds, 3),
                "slots": stats.slots, "units": stats.units, "peak_rss_mib": stats.peak_rss_mib,
                "interrupted": stats.interrupted},
        "provenance": _provenance(Path(info["db_path"]), info["n_db"], info["digest"]),
    }
    summary["statistics"], comparisons = paired_statistics(rows, info["methods"], info["counts"])
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COMPARISON_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(comparisons)
    write_text_atomic(out / "comparisons.csv", buf.getvalue())
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=1, default=str) + "\n")
    figures: list[Path] = []
    try:
        figures = write_figures(out, rows, summary)
    except Exception as exc:  # figures are a view; the numbers are written already
        print(f"brdfval evaluate: figures not written: {exc}", file=sys.stderr)
    _settle_outputs(out, tasks, records, figures, info["run_id"])


@lru_cache(maxsize=2)
def _resources_of(db: Any) -> Resources:
    """One `Resources` per database object: its aligned template library is built once for every
    reconstruction (lin.comb., linbasis) of a report, as a worker of the run builds it once."""
    return Resources(database=db)


def reconstruct_result(results_dir: str | os.PathLike[str], method: str, count: int, material: str, db=None):
    """Rebuild a reconstruction of an experiment from its stored pattern.

    Parameters
    ----------
    results_dir
        The experiment folder.
    method, count, material
        Which result.
    db
        The `Database` (default: the one recorded in ``summary.json``); the query's values are read
        from it at the pattern's positions, and methods that reconstruct from the database (lin.comb.)
        use it, leaving out what the pattern records as left out.

    Returns
    -------
    BRDFTable
    """
    folder = Path(results_dir)
    path = folder / "patterns" / method / str(int(count)) / f"{material}.json"
    if not path.is_file():
        raise BRDFFormatError(path, "does not exist: no such result in this experiment")
    pattern = read_pattern(path)
    summary_path = folder / "summary.json"
    summary = json.loads(summary_path.read_text(encoding="utf-8")) if summary_path.is_file() else {}
    if db is None:
        db = _database(summary["provenance"]["database"]["path"])
    entry = get_method(method)
    recorded = (summary.get("parameters") or {}).get("method_parameters", {}).get(method)
    parameters = make_parameters(entry, recorded)
    query = db[material]
    context = _context(entry, parameters, _resources_of(db), count, material,
                       name=f"{material}_{method}_{int(count)}")
    return entry.reconstruct(SamplingResult(pattern, query.at(pattern.positions)), context)
