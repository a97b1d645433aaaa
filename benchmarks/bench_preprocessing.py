"""Preprocessing on the built-in database: resampling from raw 81x81 data and anisotropy alignment.

Resampling (Filip & Vavra 2014, Sections 3 and 5): every material's model is evaluated at the
6,561 raw direction pairs (`raw_from_material`), resampled to the 6x48x6x48 grid with and without
the highlight-aware step, and compared with the true table (`synthesize_material`, noise 0) by the
PSNR of `brdfval.experiments.metrics.psnr`. A linear-domain thin-plate spline (the plain RBF
choice) is run too, as the figure the default kernel is compared against. Groups: anisotropy class
(strong / weak), and the isotropic materials split into specular (a GGX lobe with roughness <= 0.3)
and diffuse/rough ones; and the Table-1 categories.

Alignment (Section 5, s-hat; Section 7, 48-sample slice): every anisotropic material as
synthesised (its true rotation, noise 0 and 2 %) is aligned to the default template; the share
whose shift is within one 7.5-degree step of the true rotation modulo 180 degrees is reported for
full tables (several subspace choices) and for the 48-sample slice.

Example: ``.venv/bin/python benchmarks/bench_preprocessing.py --workers 2``
(``--limit 3`` takes the first 3 materials of each group for a quick run).
"""

from __future__ import annotations

import argparse
import collections
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from tqdm import tqdm

from brdfval.data.database import material_specs, synthesize_spec
from brdfval.experiments.metrics import psnr
from brdfval.preprocessing.alignment import (
    FULL_TABLE_SUBSPACES,
    default_template,
    estimate_shift,
    estimate_shift_from_slice,
    shift_distance,
    slice_values,
)
from brdfval.preprocessing.raw import raw_from_material
from brdfval.preprocessing.resample import RBFSettings, resample

__all__ = ["main", "resampling_group"]

VARIANTS = {
    "default": (RBFSettings(), False),
    "default+HL": (RBFSettings(), True),
    "tps-linear": (RBFSettings("thin_plate_spline", log=False), False),
    "tps-linear+HL": (RBFSettings("thin_plate_spline", log=False), True),
}


def resampling_group(spec) -> str:
    """Group of a material for the resampling table."""
    if spec.anisotropy != "none":
        return f"{spec.anisotropy} anisotropic"
    lobes = spec.params.get("specular") or []
    if lobes and min(min(lobe["alpha"]) for lobe in lobes) <= 0.3:
        return "isotropic specular"
    return "isotropic diffuse/rough"


def _resample_one(spec, noise: float = 0.0) -> dict:
    truth = synthesize_spec(spec)
    raw = raw_from_material(spec.index, seed=spec.seed, noise=noise, noise_seed=spec.index)
    row = {"name": spec.name, "category": spec.category, "group": resampling_group(spec)}
    for key, (settings, highlights) in VARIANTS.items():
        start = time.perf_counter()
        table = resample(raw, highlights=highlights, settings=settings)
        row[key] = psnr(truth, table)
        row[key + " s"] = time.perf_counter() - start
    return row


def _table(rows: list[dict], by: str, keys: list[str]) -> str:
    groups = collections.defaultdict(list)
    for r in rows:
        groups[r[by]].append(r)
    lines = [f"| {by} | n | " + " | ".join(keys) + " | HL gain (default) | HL helps in |",
             "|---|---|" + "---|" * (len(keys) + 2)]
    for name in sorted(groups):
        g = groups[name]
        means = [np.mean([r[k] for r in g]) for k in keys]
        gain = np.array([r["default+HL"] - r["default"] for r in g])
        lines.append(f"| {name} | {len(g)} | " + " | ".join(f"{m:.2f}" for m in means)
                     + f" | {gain.mean():+.2f} dB | {int((gain > 0.01).sum())} / {int((gain < -0.01).sum())} "
                     f"/ {int((np.abs(gain) <= 0.01).sum())} |")
    return "\n".join(lines)


def bench_resampling(specs, workers: int, noise: float = 0.0) -> None:
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        rows = list(tqdm(pool.map(_resample_one, specs, [noise] * len(specs)), total=len(specs),
                         desc="resample", unit="material"))
    keys = list(VARIANTS)
    print(f"\n### Resampling: mean PSNR [dB] vs the true table ({len(rows)} materials, raw noise {noise:g}, "
          f"{time.perf_counter() - start:.0f} s wall, {workers} workers)\n")
    print(_table(rows, "group", keys))
    print()
    print(_table(rows, "category", keys))
    worst = sorted(rows, key=lambda r: r["default+HL"] - r["default"])[:5]
    print("\nlargest losses from the highlight step (default kernel): "
          + ", ".join(f"{r['name']} {r['default+HL'] - r['default']:+.2f} dB" for r in worst))
    times = {k: np.median([r[k + " s"] for r in rows]) for k in keys}
    print("median resampling time per table: " + ", ".join(f"{k} {v:.2f} s" for k, v in times.items()))


def bench_alignment(specs) -> None:
    template = default_template()
    choices = {"75/75 (paper)": ((5, 5),), "60/60": ((4, 4),),
               "45..75 equal (default)": FULL_TABLE_SUBSPACES,
               "all 15..75 equal": tuple((a, a) for a in range(1, 6)),
               "all 25 pairs": tuple((a, b) for a in range(1, 6) for b in range(1, 6))}
    assert choices["45..75 equal (default)"] == FULL_TABLE_SUBSPACES
    anisotropic = [s for s in specs if s.anisotropy != "none"]
    results = collections.defaultdict(list)
    timings = collections.defaultdict(list)
    for spec in tqdm(anisotropic, desc="align", unit="material"):
        truth = spec.rotation_deg / 7.5
        for noise in (0.0, 0.02):
            table = synthesize_spec(spec, noise=noise)
            for label, subspaces in choices.items():
                t0 = time.perf_counter()
                d = float(shift_distance(estimate_shift(table, template, subspaces), truth))
                timings[label].append(time.perf_counter() - t0)
                results[(label, noise, spec.anisotropy, spec.category)].append(d)
            t0 = time.perf_counter()
            d = float(shift_distance(estimate_shift_from_slice(slice_values(table), template), truth))
            timings["slice"].append(time.perf_counter() - t0)
            results[("48-sample slice", noise, spec.anisotropy, spec.category)].append(d)
    labels = [*choices, "48-sample slice"]
    print(f"\n### Alignment: share within one step (7.5 deg) of the true rotation, modulo 180 deg "
          f"({len(anisotropic)} anisotropic materials)\n")
    cats = sorted({(s.anisotropy, s.category) for s in anisotropic}, key=lambda x: (x[0] != "strong", x[1]))
    counts = collections.Counter((s.anisotropy, s.category) for s in anisotropic)
    print("| estimate | noise | " + " | ".join(f"{a} {c} (n={counts[(a, c)]})" for a, c in cats)
          + " | all strong | all weak |")
    print("|---|---|" + "---|" * (len(cats) + 2))
    for label in labels:
        for noise in (0.0, 0.02):
            cells = []
            for a, c in cats:
                d = np.array(results[(label, noise, a, c)])
                cells.append(f"{np.mean(d <= 1) * 100:.0f}%")
            for a in ("strong", "weak"):
                d = np.concatenate([results[(label, noise, a, c)] for aa, c in cats if aa == a])
                cells.append(f"{np.mean(d <= 1) * 100:.0f}%")
            print(f"| {label} | {noise:g} | " + " | ".join(cells) + " |")
    misses = [(label, a, c, d) for (label, noise, a, c), ds in results.items()
              if noise == 0 and label == "45..75 equal (default)" for d in ds if d > 1]
    off90 = sum(1 for *_x, d in misses if abs(d - 12) <= 1)
    print(f"\nmisses of the default full-table estimate (noise 0): {len(misses)}, of which {off90} are "
          f"90 degrees (12 steps, +-1) off")
    print("median time per estimate: "
          + ", ".join(f"{k} {np.median(v) * 1e3:.1f} ms" for k, v in timings.items()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="database seed")
    parser.add_argument("--limit", type=int, default=0, help="at most this many materials per group (0: all)")
    parser.add_argument("--workers", type=int, default=2, help="processes for the resampling")
    parser.add_argument("--noise", type=float, default=0.0,
                        help="relative Gaussian noise on the raw measurements of the resampling run")
    parser.add_argument("--skip-resampling", action="store_true")
    parser.add_argument("--skip-alignment", action="store_true")
    args = parser.parse_args(argv)
    specs = material_specs(args.seed)
    if args.limit:
        per = collections.defaultdict(list)
        for s in specs:
            per[(resampling_group(s), s.category)].append(s)
        specs = [s for group in per.values() for s in group[: args.limit]]
    if not args.skip_alignment:
        bench_alignment(specs)
    if not args.skip_resampling:
        bench_resampling(specs, args.workers, args.noise)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
