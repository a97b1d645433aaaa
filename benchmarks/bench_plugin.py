"""Benchmarks of the ``utia`` Mitsuba plugin (issue 3).

1. Render time of the bundled sphere scene (``scenes/sphere.xml``: uniform environment plus a
   directional light, path tracing) with the plugin showing a tabulated anisotropic GGX
   conductor versus Mitsuba's built-in ``roughconductor`` with the same parameters, same spp,
   same run. Target: the plugin within 2x of the built-in (ratio printed).
2. Variance at equal time of the plugin's table-driven importance sampling versus cosine
   sampling (``sampling="cosine"``) on a glossy anisotropic table: per-pixel variance over
   independent seeds times the render time per sample, under the scene's uniform environment
   alone (the target: at least 4x lower) and, for information, with its directional light.

Run: ``.venv/bin/python benchmarks/bench_plugin.py [--res 128] [--spp 64] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from tqdm import tqdm

from brdfval.mitsuba_env import import_mitsuba

__all__ = ["main"]

GLOSSY = {"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.15, "alpha_v": 0.4, "material": "Cu"}
ROUGH = {"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.3, "alpha_v": 0.6, "material": "Au"}


def _render_seconds(mi, scene, spp: int, seed: int) -> tuple[float, np.ndarray]:
    import drjit as dr

    start = time.perf_counter()
    image = mi.render(scene, spp=spp, seed=seed)
    dr.eval(image)
    dr.sync_thread()
    return time.perf_counter() - start, np.array(image, dtype=np.float64)


def bench_render_time(mi, res: int, spp: int, repeats: int) -> float:
    """Warm render times (median of ``repeats``) of plugin and built-in; returns the ratio."""
    import brdfval_mitsuba as bm

    from brdfval.rendering.scenes import load_scene
    from brdfval.rendering.tabulate import tabulate_bsdf

    table = tabulate_bsdf(mi.load_dict(ROUGH), name="m950_roughconductor01")
    scenes = {
        "built-in roughconductor": load_scene("sphere", ROUGH, width=res, height=res, spp=spp),
        "utia plugin (tabulated)": load_scene("sphere", bm.utia_dict(table), width=res, height=res, spp=spp),
    }
    times: dict[str, list[float]] = {name: [] for name in scenes}
    cold: dict[str, float] = {}
    for name, scene in scenes.items():
        cold[name] = _render_seconds(mi, scene, spp, seed=0)[0]
    for r in tqdm(range(repeats), desc="render time", unit="round"):
        for name, scene in scenes.items():
            times[name].append(_render_seconds(mi, scene, spp, seed=r + 1)[0])
    print(f"\n[1] sphere scene {res}x{res}, {spp} spp, path tracing, {mi.variant()}")
    for name in scenes:
        print(f"    {name:26s} warm median {statistics.median(times[name]):.3f} s "
              f"(first render incl. compile {cold[name]:.3f} s)")
    ratio = statistics.median(times["utia plugin (tabulated)"]) / statistics.median(
        times["built-in roughconductor"])
    print(f"    ratio plugin / built-in = {ratio:.2f}  (target <= 2)")
    return ratio


def bench_variance(mi, res: int, spp: int, seeds: int) -> dict[str, float]:
    """Equal-time variance ratios cosine / importance sampling, per lighting; returns them.

    ``environment``: the sphere scene lit by its uniform environment only (``light=0``,
    ``env=1``), where BSDF sampling (with MIS) carries the glossy reflection: the figure the
    target refers to. ``environment + directional``: the scene as bundled, where the
    directional light is handled by emitter sampling alone and pixel-footprint noise of its
    sharp highlight dominates, so BSDF sampling can change little.
    """
    import brdfval_mitsuba as bm

    from brdfval.rendering.scenes import load_scene
    from brdfval.rendering.tabulate import tabulate_bsdf

    table = tabulate_bsdf(mi.load_dict(GLOSSY), name="m951_glossy01")
    print(f"\n[2] glossy anisotropic table (GGX Cu, alpha 0.15 / 0.4, tabulated), {res}x{res}, "
          f"{spp} spp x {seeds} seeds, path tracing with MIS")
    ratios = {}
    for lighting, params in (("environment", {"light": 0.0, "env": 1.0}), ("environment + directional", {})):
        results = {}
        for label, options in (("importance", {}), ("cosine", {"sampling": "cosine"})):
            scene = load_scene("sphere", bm.utia_dict(table, **options), width=res, height=res, spp=spp,
                               **params)
            _render_seconds(mi, scene, spp, seed=0)  # compile
            images, seconds = [], []
            for s in tqdm(range(seeds), desc=f"variance ({lighting}, {label})", unit="render"):
                t, image = _render_seconds(mi, scene, spp, seed=100 + s)
                images.append(image)
                seconds.append(t)
            stack = np.stack(images)
            variance = float(stack.var(axis=0, ddof=1).mean())  # mean per-pixel variance at `spp`
            results[label] = (variance, statistics.median(seconds) / spp, float(stack.mean()))
        print(f"    lighting: {lighting}")
        for label, (var, tps, mean) in results.items():
            print(f"      {label:10s} variance {var:.4e}  time/spp {tps * 1e3:.2f} ms  mean {mean:.4f}  "
                  f"variance x time {var * tps:.4e}")
        (v_cos, t_cos, _), (v_is, t_is, _) = results["cosine"], results["importance"]
        ratios[lighting] = (v_cos * t_cos) / (v_is * t_is)
        print(f"      equal-time variance ratio cosine / importance = {ratios[lighting]:.1f} "
              f"(equal-spp {v_cos / v_is:.1f})" + ("  (target >= 4)" if lighting == "environment" else ""))
    return ratios


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--res", type=int, default=128, help="image width and height (default 128)")
    parser.add_argument("--spp", type=int, default=64, help="samples per pixel (default 64)")
    parser.add_argument("--repeats", type=int, default=3, help="timed renders per BSDF (default 3)")
    parser.add_argument("--seeds", type=int, default=8,
                        help="independent renders for the variance (default 8)")
    args = parser.parse_args(argv)
    mi = import_mitsuba()
    import brdfval_mitsuba  # noqa: F401

    bench_render_time(mi, args.res, args.spp, args.repeats)
    bench_variance(mi, args.res, max(args.spp // 4, 4), args.seeds)


if __name__ == "__main__":
    main()
