"""Selection time of the database-driven sampling methods at 1438 samples (Filip & Vavra 2014, Section 8).

Paper (one core of an Intel Xeon E5-2643): proposed1 2 s, proposed2 about 2 min, slices 8 s,
lin.comb. pattern search about one day (33 iterations); linbasis (Ali et al. 2012) has no
figure there. Targets here: proposed1 < 50 ms, proposed2 < 1 s, slices < 1 s, lin.comb. and
linbasis searches < 10 min. Every figure is taken on one BLAS thread (the experiment's workers run
one each) and printed next to the figure before the 2026-12-20 speed-up ("before": commit bfa675b's
code, load average in brackets; proposed2 before that on database v2: 3.97 s quiet) and the paper's.

Run: ``.venv/bin/python benchmarks/bench_methods.py [--db DIR] [--count 1438] [--query NAME]
[--check K]``. The built-in 150-material database is used (built when missing). proposed1 is
timed after its chosen template's adaptive pattern is in the cache (the paper's patterns are
precomputed as well); the library construction (aligning the database, once per session) is timed
separately. lin.comb. and linbasis are timed on a fresh search (linbasis making its basis; its
rows scaled once per library are kept, like the library) and, separately, resumed from this
process's search of the next smaller paper count (as ``brdfval sample --count 297 ... 2007`` and
the experiment's workers ask them).

``--check K`` also runs proposed2 and the verbatim copy of its first implementation
(``tests/sampling/test_proposed2_identical.py``) at 2007 samples on every K-th database material
(leave-one-out) and reports whether every measured position, in order, and every template choice
agree (a run at 2007 contains the runs at every smaller count: the steps are the same up to the
count).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

__all__ = ["main"]

PAPER = {"proposed1": "2 s", "proposed2": "~2 min", "slices": "8 s", "lincomb": "~1 day", "linbasis": "-"}
TARGET = {"proposed1": 0.05, "proposed2": 1.0, "slices": 1.0, "lincomb": 600.0, "linbasis": 600.0}
#: Before the speed-up (commit bfa675b's own bench_methods.py), query m072_fabric107, 1438 samples,
#: one BLAS thread, on the quiet 2-core machine (2026-12-20 12:51 UTC, load average 0.5); linbasis
#: (not in that script) was measured with bfa675b's code on the shared machine (load 4.8, its
#: basis computed, as here).
BEFORE = {"proposed1": "0.0069 s [0.5]", "proposed2": "1.65 s [0.5]", "slices": "0.10 s [0.5]",
          "lincomb": "0.64 s [0.5]", "linbasis": "1.23 s [4.8]"}
PAPER_COUNTS = (297, 466, 911, 1438, 2007)


def _reference_module():
    path = Path(__file__).resolve().parents[1] / "tests" / "sampling" / "test_proposed2_identical.py"
    spec = importlib.util.spec_from_file_location("_proposed2_reference", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", default=None)
    parser.add_argument("--count", type=int, default=1438)
    parser.add_argument("--query", default="m072_fabric107")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--check", type=int, default=0, metavar="K",
                        help="compare proposed2 with its first implementation on every K-th material")
    args = parser.parse_args()

    import numpy as np
    from threadpoolctl import threadpool_limits

    from brdfval.data.database.store import load_database
    from brdfval.databases import default_database
    from brdfval.sampling import METHODS, MethodContext, make_parameters
    from brdfval.sampling import linbasis as linbasis_module
    from brdfval.sampling import lincomb as lincomb_module
    from brdfval.sampling.measurement import TableMeasurer, run_steps
    from brdfval.sampling.proposed2 import proposed2_steps
    from brdfval.sampling.registry import open_resources

    db = default_database() if args.db is None else load_database(args.db)  # built when missing
    query = db[args.query]

    def context(method: str, count: int | None = None) -> MethodContext:
        entry = METHODS[method]
        params = make_parameters(entry)
        return MethodContext(count=count or args.count, parameters=params, resources=resources,
                             query=query.name, exclude=(query.name,))

    resources = open_resources(METHODS["proposed1"], make_parameters(METHODS["proposed1"]), db)
    t0 = time.perf_counter()
    library = resources.library()
    _ = library.luminance
    t_lib = time.perf_counter() - t0
    print(f"database: {len(db)} materials at {db.path}; template library built in {t_lib:.2f} s")
    rows = []
    with threadpool_limits(limits=1):
        METHODS["proposed1"].select(TableMeasurer(query), context("proposed1"))  # warm the pattern cache
        for method in ("proposed1", "proposed2", "slices", "lincomb", "linbasis"):
            times, cpu = [], []
            for _ in range(args.repeat):
                lincomb_module._SEARCHES.clear()  # a fresh search, linbasis's basis made again
                linbasis_module._CACHE.clear()
                t0, c0 = time.perf_counter(), time.process_time()
                METHODS[method].select(TableMeasurer(query), context(method))
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            rows.append((method, min(times), min(cpu), os.getloadavg()[0]))
        smaller = max([c for c in PAPER_COUNTS if c < args.count], default=None)
        resumed = []
        if smaller is not None:
            for method in ("lincomb", "linbasis"):
                lincomb_module._SEARCHES.clear()
                linbasis_module._CACHE.clear()
                METHODS[method].select(TableMeasurer(query), context(method, smaller))
                t0, c0 = time.perf_counter(), time.process_time()
                METHODS[method].select(TableMeasurer(query), context(method))
                wall, cpu_s = time.perf_counter() - t0, time.process_time() - c0
                resumed.append((method, wall, cpu_s, os.getloadavg()[0]))
    print(f"selection time at {args.count} samples, query {args.query}, one BLAS thread "
          f"(shared 2-core machine, load average in brackets):")
    print(f"{'method':<10} {'seconds':>8} {'CPU s':>7} {'[load]':>7} {'target':>7} {'before':>15} "
          f"{'paper':>8}")
    for method, secs, cpu_s, load in rows:
        ok = "ok" if secs < TARGET[method] else "MISSED"
        print(f"{method:<10} {secs:>8.3f} {cpu_s:>7.3f} {f'[{load:.1f}]':>7} {TARGET[method]:>7g} "
              f"{BEFORE[method]:>15} {PAPER[method]:>8}  {ok}")
    for method, secs, cpu_s, load in resumed:
        print(f"{method + '*':<10} {secs:>8.3f} {cpu_s:>7.3f} {f'[{load:.1f}]':>7}  (* resumed from this "
              f"process's search for {smaller})")
    print("(seconds: wall clock, the figure compared; CPU s: this process's CPU time, less sensitive "
          "to load)")

    if args.check:
        reference = _reference_module()
        names = list(db.names)[:: args.check]
        same = 0
        t_ref = t_new = 0.0
        for name in names:
            table = db[name]
            out = []
            with threadpool_limits(limits=1):
                for steps in (reference.reference_proposed2_steps, proposed2_steps):
                    measurer = TableMeasurer(table)
                    t0 = time.process_time()
                    result = run_steps(steps(library, 2007, exclude=name), measurer)
                    out.append((np.concatenate(measurer.asked), result.info["history"],
                                time.process_time() - t0))
            agree = np.array_equal(out[0][0], out[1][0]) and out[0][1] == out[1][1]
            same += agree
            t_ref, t_new = t_ref + out[0][2], t_new + out[1][2]
            if not agree:
                print(f"  {name}: DIFFERENT")
        print(f"proposed2 at 2007 vs its first implementation: {same}/{len(names)} materials identical "
              f"(CPU {t_ref:.1f} s before, {t_new:.1f} s now; load {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
