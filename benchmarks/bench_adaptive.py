"""Benchmark: Algorithm 1 (adaptive) speed on one core, and PSNR versus refinement passes.

Prints, for a fixed subset of the built-in database at 1438 samples, the wall time of
`adaptive_pattern` on one core (BLAS limited to one thread) next to the paper's 70 minutes per BRDF
(Filip & Vavra 2014, Section 8, Intel Xeon E5-2643), and the mean PSNR after step 5 and after each
refinement pass (steps 6-7), which is what `DEFAULT_PASSES` is chosen from. Usage::

    .venv/bin/python benchmarks/bench_adaptive.py [--count 1438] [--passes 6]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from brdfval.data.database import synthesize_material  # noqa: E402
from brdfval.reconstruction.subspaces import sample_values  # noqa: E402
from brdfval.reconstruction.tps import node_kernel  # noqa: E402
from brdfval.sampling import DEFAULT_PASSES, Algorithm1, adaptive_pattern  # noqa: E402

PAPER_SECONDS = 70 * 60.0
#: The fixed evaluation subset: every 15th material of the built-in database (all classes).
SUBSET = tuple(range(1, 151, 15))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--count", type=int, default=1438)
    ap.add_argument("--passes", type=int, default=6, help="passes for the PSNR-vs-passes curve (0: skip)")
    args = ap.parse_args()
    tables = [synthesize_material(i) for i in SUBSET]
    for kind in ("line", "diagonal", "full"):
        node_kernel(kind)  # built once per process (cached), not part of a run
    adaptive_pattern(tables[0], 100, passes=1)  # warm-up: imports, FFT plans

    times, cpu = [], []
    for t in tables:
        t0, c0 = time.perf_counter(), time.process_time()
        adaptive_pattern(t, args.count, passes=DEFAULT_PASSES)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        print(f"  {t.name:<18} wall {times[-1]:6.2f} s  CPU {cpu[-1]:5.2f} s", flush=True)
    print(f"adaptive, {args.count} samples, {DEFAULT_PASSES} passes (default), one thread, "
          f"{len(tables)} materials; load average {os.getloadavg()[0]:.1f}:")
    print(f"  wall time per BRDF: median {np.median(times):.2f} s, max {np.max(times):.2f} s")
    print(f"  CPU time per BRDF:  median {np.median(cpu):.2f} s, max {np.max(cpu):.2f} s   "
          f"paper: {PAPER_SECONDS / 60:.0f} min   speed-up x{PAPER_SECONDS / np.median(cpu):.0f} (CPU)")
    if args.passes <= 0:
        return

    curve = np.zeros((len(tables), args.passes + 1))
    pass_times = []
    for k, t in enumerate(tables):
        algo = Algorithm1(sample_values(t.values))
        t0 = time.perf_counter()
        algo.step1()
        algo.grow(args.count)
        grow = time.perf_counter() - t0
        curve[k, 0] = algo.psnr
        best = algo.psnr
        for p in range(args.passes):
            t0 = time.perf_counter()
            algo.refine_pass()
            pass_times.append(time.perf_counter() - t0)
            best = max(best, algo.psnr)
            curve[k, p + 1] = best
        print(f"  {t.name:<18} steps 1-5 {grow:5.2f} s; PSNR by pass (best so far): "
              + " ".join(f"{x:6.2f}" for x in curve[k]))
    mean = curve.mean(axis=0)
    print(f"  mean pass time {np.mean(pass_times):.2f} s")
    print("  mean PSNR vs passes: " + ", ".join(f"{p}: {x:.2f}" for p, x in enumerate(mean)))
    print("  gain of each pass:   " + ", ".join(f"{p + 1}: {x:+.2f}" for p, x in enumerate(np.diff(mean))))


if __name__ == "__main__":
    main()
