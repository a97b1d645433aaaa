"""Time of the whole experiment (7 methods, 5 counts, 150 materials), measured and extrapolated.

Target: under 60 minutes on this 2-core machine. A full run takes longer than a session allows on
a shared machine, so this script either times a finished run or extrapolates from a subset run:

    .venv/bin/python benchmarks/bench_experiment.py RESULTS_DIR [--materials 150] [--counts ...]

It reads the per-task wall times (``cache/tasks/*.json``), Algorithm 1's times (the adaptive
pattern files) and the fixed-pattern times of the subset run in RESULTS_DIR, and scales them:
per-material work by the number of materials, database-wide work (the global pattern, the uniform
tuning, lin.comb.'s search and the oracle's candidates) by the database size, missing counts by
the nearest measured count's per-sample cost. The sum of CPU time divided by 2 workers is the
estimate; the measured wall time of the subset run is printed next to it.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

__all__ = ["main"]


def _scale_to(count: int, measured: dict[int, float]) -> float:
    """Per-item seconds at ``count`` from measured counts (nearest count, linear in the count)."""
    if count in measured:
        return measured[count]
    near = min(measured, key=lambda c: abs(c - count))
    return measured[near] * count / near


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results")
    parser.add_argument("--materials", type=int, default=150)
    parser.add_argument("--counts", type=int, nargs="+", default=[297, 466, 911, 1438, 2007])
    parser.add_argument("--methods", nargs="+", default=["adaptive", "uniform", "global", "lincomb", "slices",
                                                         "proposed1", "proposed2"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    out = Path(args.results)
    summary = json.loads((out / "summary.json").read_text())
    n_db = summary["provenance"]["database"]["n_materials"]
    n_q = len(summary["materials"])
    db_scale = args.materials / n_db
    task = defaultdict(lambda: defaultdict(list))
    for f in (out / "cache" / "tasks").glob("*.json"):
        r = json.loads(f.read_text())
        if r.get("status") == "ok" and "wall_seconds" in r:
            task[r["method"]][int(r["count"])].append(float(r["wall_seconds"]))
    adaptive = defaultdict(list)
    for f in (out / "cache" / "adaptive").glob("*/*/*.json"):
        p = json.loads(f.read_text())
        adaptive[int(f.parent.name)].append(float(p["parameters"].get("seconds", np.nan)))
    fixed = {}
    for f in (out / "cache" / "global").glob("*/*.json"):
        fixed[int(f.stem)] = float(json.loads(f.read_text())["parameters"].get("seconds", np.nan))
    total = 0.0
    lines = []
    if adaptive:
        per = {c: float(np.nanmean(v)) for c, v in adaptive.items()}
        cpu = sum(_scale_to(c, per) for c in args.counts) * args.materials
        lines.append(("Algorithm 1 patterns (all materials)", cpu))
        total += cpu
    if fixed and "global" in args.methods:
        cpu = sum(_scale_to(c, fixed) for c in args.counts) * db_scale
        lines.append(("global patterns (database-wide)", cpu))
        total += cpu
    for method in args.methods:
        if method not in task:
            continue
        per = {c: float(np.mean(v)) for c, v in task[method].items()}
        scale = db_scale if method in ("lincomb", "oracle") else 1.0
        cpu = sum(_scale_to(c, per) for c in args.counts) * args.materials * scale
        lines.append((f"{method} tasks", cpu))
        total += cpu
    print(f"subset run: {n_q} queries, {n_db}-material database, counts {summary['counts']}, "
          f"wall {summary.get('run', {}).get('wall_seconds', float('nan')):.0f} s")
    print(f"extrapolated to {args.materials} materials, counts {args.counts}, methods {args.methods}:")
    for name, cpu in lines:
        print(f"  {name:<40} {cpu / 60:9.1f} CPU-min")
    print(f"  {'total / ' + str(args.workers) + ' workers':<40} {total / 60 / args.workers:9.1f} min "
          f"(target 60 min; uniform tuning not included)")


if __name__ == "__main__":
    main()
