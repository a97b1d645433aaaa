"""Time of the MERL and RGL-EPFL readers (tabulation onto the UTIA grid) against reading a UTIA .bin.

Prints the median of ``--repeat`` runs for: a UTIA ``.bin`` read (the baseline: no tabulation), a
MERL ``.binary`` read with trilinear and nearest lookup (a synthetic file written first, 35 MB),
and an RGL-EPFL ``.bsdf`` read through Mitsuba's ``measured`` BSDF (the real files in
``../shared/data/rgl/`` when present; one vectorised eval over the 82,944 node pairs).

Example: ``.venv/bin/python benchmarks/bench_readers.py --repeat 5``
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from brdfval.data.formats import read_brdf, write_brdf
from brdfval.data.formats.merl import MERL_SHAPE, merl_sample_angles, read_merl, write_merl
from brdfval.data.formats.rgl import read_rgl
from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.table import BRDFTable
from brdfval.mitsuba_env import import_mitsuba

__all__ = ["main"]

RGL_FILE = Path(__file__).resolve().parents[2] / "shared" / "data" / "rgl" / "paper_white_rgb.bsdf"


def _median_time(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="runs per figure (median reported)")
    args = parser.parse_args(argv)
    mi = import_mitsuba()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rng = np.random.default_rng(0)
        bin_path = write_brdf(BRDFTable(rng.random(TABLE_SHAPE)), tmp / "t.bin")
        th, td, _ = merl_sample_angles()
        lobe = 0.1 + np.exp(-((th[:, None, None] / 0.2) ** 2)) * np.cos(td[None, :, None]) ** 2
        merl_path = write_merl(np.broadcast_to(lobe[None], MERL_SHAPE), tmp / "t.binary")
        rows = [("UTIA .bin read (baseline)", _median_time(lambda: read_brdf(bin_path), args.repeat))]
        rows.append(("MERL .binary, linear", _median_time(lambda: read_merl(merl_path), args.repeat)))
        rows.append(("MERL .binary, nearest",
                     _median_time(lambda: read_merl(merl_path, lookup="nearest"), args.repeat)))
        if RGL_FILE.is_file():
            read_rgl(RGL_FILE)  # first call compiles the kernel
            rows.append((f"RGL .bsdf ({mi.variant()}, warm)",
                         _median_time(lambda: read_rgl(RGL_FILE), args.repeat)))
        else:
            print(f"(skipped RGL: {RGL_FILE} absent)")
    base = rows[0][1]
    for label, seconds in rows:
        print(f"{label:<34} {seconds * 1000:8.1f} ms   {seconds / base:6.1f}x the .bin read")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
