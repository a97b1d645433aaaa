"""Benchmark: the *global* pattern (Algorithm 1 over the database) at 1438 samples.

Prints the wall time next to the paper's 140 minutes (Filip & Vavra 2014, Section 8: single core,
Intel Xeon E5-2643), the peak resident memory, and the PSNR history. With ``--counts``, also the
time of those counts computed in one run (`global_patterns`, what the experiment's store asks
for since issue #16: the database aligned, stacked and compressed once, the samples added once)
and, with ``--separate``, the sum of one run per count, whether their patterns are identical,
and the load average. Usage::

    .venv/bin/python benchmarks/bench_global.py [--count 1438] [--materials 150] [--workers 2]
        [--counts 297 466 911 1438 2007 [--separate]]
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np

from brdfval.databases import default_database
from brdfval.sampling import DEFAULT_PASSES, global_pattern
from brdfval.sampling.global_pattern import global_patterns

PAPER_MINUTES = 140.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--count", type=int, default=1438)
    ap.add_argument("--materials", type=int, default=150)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--passes", type=int, default=DEFAULT_PASSES)
    ap.add_argument("--compress", type=float, default=1e-9)
    ap.add_argument("--counts", type=int, nargs="*", default=[], help="also time these counts in one run")
    ap.add_argument("--separate", action="store_true", help="and one run per count (identity check)")
    args = ap.parse_args()
    db = default_database()  # built into its cache folder when missing
    if args.materials < len(db):
        db = db.subset(db.names[: args.materials])
    t0 = time.perf_counter()
    pattern = global_pattern(db, args.count, passes=args.passes, workers=args.workers,
                             compress=args.compress if args.compress > 0 else None, progress=False)
    dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"global: {len(db)} materials, {pattern.count} samples, {args.passes} passes, "
          f"{args.workers} workers, compress {args.compress:g}")
    print(f"  time {dt:.1f} s ({dt / 60:.2f} min)   paper: {PAPER_MINUTES:.0f} min   "
          f"speed-up x{PAPER_MINUTES * 60 / dt:.0f}")
    print(f"  peak resident memory {peak:.0f} MiB")
    print(f"  PSNR history (database mean-SSE PSNR): {pattern.parameters['psnr_history']}")
    print(f"  load average {os.getloadavg()[0]:.1f}")
    if not args.counts:
        return
    compress = args.compress if args.compress > 0 else None
    t0 = time.perf_counter()
    together = global_patterns(db, args.counts, passes=args.passes, workers=args.workers, compress=compress)
    dt_together = time.perf_counter() - t0
    print(f"  counts {' '.join(map(str, args.counts))} in one run: {dt_together:.1f} s "
          f"(shares: {', '.join(str(p.parameters['seconds']) for p in together)})")
    if args.separate:
        t0 = time.perf_counter()
        alone = [global_pattern(db, c, passes=args.passes, workers=args.workers, compress=compress)
                 for c in args.counts]
        dt_alone = time.perf_counter() - t0
        same = all(np.array_equal(a.sample_ids, b.sample_ids) for a, b in zip(alone, together, strict=True))
        print(f"  one run per count: {dt_alone:.1f} s in all (x{dt_alone / dt_together:.2f} of one run); "
              f"identical patterns: {same}")
    print(f"  load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
