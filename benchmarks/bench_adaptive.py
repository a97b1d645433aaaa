"""Benchmark: Algorithm 1 (adaptive) speed on one core, all counts in one run, PSNR versus passes.

On a fixed subset of the built-in database's *measured* tables (what the experiment runs on),
with BLAS limited to one thread, it prints:

* the wall and CPU time of `adaptive_pattern` at ``--count`` (1438) samples per BRDF, median and
  max, next to today's figure (`BEFORE_MEDIAN_SECONDS`, measured by the integrator on a quiet
  machine with the code before issue #16) and the paper's 70 minutes per BRDF (Filip & Vavra 2014,
  Section 8, Intel Xeon E5-2643);
* per material, the time of the paper's five counts computed in one run (`adaptive_patterns`, what
  the experiment's store asks for) against the sum of five separate runs;
* the mean PSNR of the patterns at ``--count``; with ``--before DIR`` (a checkout of the previous
  code, e.g. ``git archive bfa675b | tar -x -C DIR``), the same figures measured with that code in a
  subprocess on the same tables, whether the patterns are identical, and the PSNR difference
  (required: within 0.05 dB);
* with ``--passes N > 0``, the mean PSNR after step 5 and after each refinement pass (steps 6-7),
  which is what `DEFAULT_PASSES` is chosen from.

Usage::

    .venv/bin/python benchmarks/bench_adaptive.py [--count 1438] [--passes 0] [--before /tmp/old]

The machine's load average is printed with the timings: on a busy machine they are upper bounds.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

PAPER_SECONDS = 70 * 60.0
#: Today's figure (before issue #16): median wall time per BRDF at 1438 samples, 2 passes, one thread,
#: `--passes 0`, quiet machine (load 0.9), 2026-12-20, on `synthesize_material` tables of this subset.
BEFORE_MEDIAN_SECONDS = 1.24
BEFORE_MAX_SECONDS = 1.60
#: The fixed evaluation subset: every 15th material of the built-in database (all classes).
SUBSET = tuple(range(1, 151, 15))
COUNTS = (297, 466, 911, 1438, 2007)


def _tables():
    from brdfval.databases import default_database

    db = default_database()  # the cached measured database (built when missing)
    return [db[db.names[i - 1]] for i in SUBSET]


def _timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def measure(count: int, counts: tuple[int, ...], together: bool) -> dict:
    """Timings and sample ids of the code importable as ``brdfval`` (this tree or ``--before``)."""
    from brdfval.reconstruction.tps import node_kernel
    from brdfval.sampling import DEFAULT_PASSES, adaptive_pattern

    tables = _tables()
    for kind in ("line", "diagonal", "full"):
        node_kernel(kind)  # built once per process (cached), not part of a run
    adaptive_pattern(tables[0], 100, passes=1)  # warm-up: imports, FFT plans
    out: dict = {"names": [t.name for t in tables], "wall": [], "cpu": [], "ids": [],
                 "separate": [], "together": [], "separate_cpu": [], "together_cpu": []}
    for t in tables:
        pattern, wall, cpu = _timed(lambda t=t: adaptive_pattern(t, count, passes=DEFAULT_PASSES))
        out["wall"].append(wall)
        out["cpu"].append(cpu)
        out["ids"].append(np.asarray(pattern.sample_ids).tolist())
        print(f"    {t.name:<18} {count}: wall {wall:6.2f} s  CPU {cpu:5.2f} s", file=sys.stderr, flush=True)
    if counts:
        for t in tables:
            runs = [_timed(lambda c=c, t=t: adaptive_pattern(t, c)) for c in counts]
            out["separate"].append(sum(r[1] for r in runs))
            out["separate_cpu"].append(sum(r[2] for r in runs))
            one = ""
            if together:
                from brdfval.sampling.adaptive import adaptive_patterns

                _, wall, cpu = _timed(lambda t=t: adaptive_patterns(t, list(counts)))
                out["together"].append(wall)
                out["together_cpu"].append(cpu)
                one = f"  one run: wall {wall:6.2f} s CPU {cpu:6.2f} s"
            print(f"    {t.name:<18} counts {' '.join(map(str, counts))}: separate: wall "
                  f"{out['separate'][-1]:6.2f} s CPU {out['separate_cpu'][-1]:6.2f} s" + one,
                  file=sys.stderr, flush=True)
    return out


def _mean_psnr(tables, id_lists) -> float:
    from brdfval.data.grid import reciprocal_positions
    from brdfval.data.metrics import psnr
    from brdfval.reconstruction import reconstruct_pattern

    return float(np.mean([psnr(t, reconstruct_pattern(t, reciprocal_positions()[np.asarray(ids)]))
                          for t, ids in zip(tables, id_lists, strict=True)]))


def _summary(label: str, res: dict, count: int) -> None:
    wall, cpu = np.asarray(res["wall"]), np.asarray(res["cpu"])
    print(f"  {label}: {count} samples, wall per BRDF median {np.median(wall):.2f} s, "
          f"max {wall.max():.2f} s; CPU median {np.median(cpu):.2f} s, max {cpu.max():.2f} s")
    for clock in ("", "_cpu"):
        if not res["separate" + clock]:
            continue
        sep = np.asarray(res["separate" + clock])
        line = (f"  {label}: counts {'+'.join(map(str, COUNTS))} as five separate runs: "
                f"median {np.median(sep):.2f} s")
        if res["together" + clock]:
            tog = np.asarray(res["together" + clock])
            line += (f"; in one run: median {np.median(tog):.2f} s, max {tog.max():.2f} s "
                     f"(separate / one run: median x{np.median(sep / tog):.2f})")
        print(line + f" per BRDF ({'CPU' if clock else 'wall'})")


def passes_curve(count: int, passes: int) -> None:
    """Mean PSNR after step 5 and after each pass (best so far), per material and on average."""
    from brdfval.reconstruction.subspaces import sample_values
    from brdfval.sampling import Algorithm1

    tables = _tables()
    curve = np.zeros((len(tables), passes + 1))
    pass_times = []
    for k, t in enumerate(tables):
        algo = Algorithm1(sample_values(t.values))
        t0 = time.perf_counter()
        algo.step1()
        algo.grow(count)
        grow = time.perf_counter() - t0
        curve[k, 0] = best = algo.psnr
        for p in range(passes):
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=1438)
    ap.add_argument("--passes", type=int, default=0, help="passes for the PSNR-vs-passes curve (0: skip)")
    ap.add_argument("--before", type=Path, help="checkout of the previous code, measured in a subprocess")
    ap.add_argument("--no-counts", action="store_true", help="skip the five-count comparison")
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)  # subprocess mode: write JSON here
    args = ap.parse_args()
    counts = () if args.no_counts else COUNTS
    if args.worker is not None:  # measure the code on sys.path (the --before checkout)
        args.worker.write_text(json.dumps(measure(args.count, counts, together=False)))
        return

    from brdfval.sampling import DEFAULT_PASSES

    print(f"adaptive (Algorithm 1), {DEFAULT_PASSES} passes (default), one BLAS thread, measured tables of "
          f"{len(SUBSET)} database materials (every 15th)")
    before = None
    if args.before is not None:
        out = Path(f"/tmp/bench_adaptive_before_{os.getpid()}.json")
        env = {**os.environ, "PYTHONPATH": str(args.before.resolve())}
        subprocess.run([sys.executable, str(Path(__file__).resolve()), "--count", str(args.count),
                        "--worker", str(out)] + (["--no-counts"] if args.no_counts else []),
                       env=env, check=True, cwd=str(args.before))
        before = json.loads(out.read_text())
        out.unlink()
        print(f"  before (code at {args.before}) measured; load average {os.getloadavg()[0]:.1f}")
    after = measure(args.count, counts, together=True)
    load = os.getloadavg()[0]
    print(f"results (load average {load:.1f}; on a busy machine the times are upper bounds):")
    if before is not None:
        _summary("before", before, args.count)
    _summary("after ", after, args.count)
    med = float(np.median(after["wall"]))
    print(f"  today's figure (before, quiet machine): median {BEFORE_MEDIAN_SECONDS:.2f} s, max "
          f"{BEFORE_MAX_SECONDS:.2f} s per BRDF at 1438 (synthesized tables)   "
          f"paper: {PAPER_SECONDS / 60:.0f} min"
          f"   speed-up x{PAPER_SECONDS / med:.0f} over the paper (wall)")
    if before is not None:
        ratio_wall = np.median(after["wall"]) / np.median(before["wall"])
        ratio_cpu = np.median(after["cpu"]) / np.median(before["cpu"])
        print(f"  after / before (same machine, same run): median wall x{ratio_wall:.2f}, "
              f"median CPU x{ratio_cpu:.2f}")

    tables = _tables()
    psnr_after = _mean_psnr(tables, after["ids"])
    if before is not None:
        psnr_before = _mean_psnr(tables, before["ids"])
        same = sum(a == b for a, b in zip(after["ids"], before["ids"], strict=True))
        print(f"  mean PSNR at {args.count}: before {psnr_before:.4f} dB, after {psnr_after:.4f} dB, "
              f"difference {psnr_after - psnr_before:+.4f} dB (must be within 0.05); identical patterns: "
              f"{same}/{len(tables)} materials")
    else:
        print(f"  mean PSNR at {args.count}: after {psnr_after:.4f} dB (before: run with --before DIR)")
    if args.passes > 0:
        passes_curve(args.count, args.passes)


if __name__ == "__main__":
    main()
