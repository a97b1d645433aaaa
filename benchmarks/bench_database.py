"""Time to generate the built-in 150-material database, against the 2-minute target of issue 2.

Prints: the full build into a fresh temporary folder with ``--workers`` processes (default 2), a
rerun on the complete folder (nothing to build: the cache check), the median time to synthesise
one material in this process, and the time and memory to load all values at once (target: under
1 GiB).

Example: ``.venv/bin/python benchmarks/bench_database.py --workers 2``
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from brdfval.data.database import build_database, load_database, material_specs, synthesize_material

__all__ = ["main"]

TARGET_S = 120.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2, help="worker processes of the build")
    parser.add_argument("--seed", type=int, default=0, help="database seed")
    parser.add_argument("--repeat", type=int, default=9, help="single-material syntheses timed")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "db"
        start = time.perf_counter()
        build_database(folder, seed=args.seed, workers=args.workers, progress=False)
        full = time.perf_counter() - start
        start = time.perf_counter()
        build_database(folder, seed=args.seed, workers=args.workers, progress=False)
        rerun = time.perf_counter() - start
        start = time.perf_counter()
        db = load_database(folder)
        values = db.values
        load = time.perf_counter() - start
        gib = values.nbytes / 2**30
    material_specs(args.seed)  # specs cached, as in a build
    times = []
    for k in range(1, args.repeat + 1):
        start = time.perf_counter()
        synthesize_material(1 + (k * 37) % 150, seed=args.seed)
        times.append(time.perf_counter() - start)
    verdict = "met" if full < TARGET_S else "MISSED"
    print(f"full build, 150 materials, {args.workers} workers: {full:6.1f} s   "
          f"(target < {TARGET_S:.0f} s: {verdict}, {TARGET_S / full:.1f}x margin)")
    print(f"rerun on the complete folder (cache check):  {rerun:6.2f} s")
    print(f"one material, median of {args.repeat}:                 {1000 * statistics.median(times):6.1f} ms")
    print(f"load all values at once:                    {load:6.2f} s, {gib:.3f} GiB (target < 1 GiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
