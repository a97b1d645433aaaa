"""Benchmarks of the ``utia`` Mitsuba plugin (issues 3 and 14).

1. Render time of the bundled sphere scene (``scenes/sphere.xml``: uniform environment plus a
   directional light, path tracing) with the plugin showing a tabulated GGX conductor versus
   Mitsuba's built-in ``roughconductor`` with the same parameters, same spp, same run, rounds
   interleaved: alpha 0.3 (the target: at most 1.1x) and the anisotropic alpha 0.3 / 0.6. Then a
   real RGL-EPFL measurement through the plugin versus Mitsuba's C++ ``measured`` BSDF on the
   same file (the plugin must stay ahead). Each figure is the median over rounds of the kernel
   execution time that drjit records (``KernelHistory``: the render itself, without Python
   tracing or the machine's other work between kernels) and, beside it, of the wall time.
2. Variance at equal time of the plugin's table-driven importance sampling versus cosine
   sampling (``sampling="cosine"``) on a glossy anisotropic table (target: at least 4x lower
   under the uniform environment).
3. ``values`` update: time of ``params.update()`` after new table values (the device tables are
   rebuilt with drjit operations), against a render of the scene.
4. ``scalar_rgb`` (``--scalar``): the same comparison in Mitsuba's scalar variant on a small image;
   the plugin's kernels then run in Python per sample.
5. Where the time goes (``--floor``): the sphere scene with the built-in ``diffuse`` (ray tracing,
   emitters and film alone), ``roughconductor``, the plugin with ``sampling="cosine"`` (its two
   table lookups per path vertex without the table-driven sampling) and the plugin as shipped,
   rounds interleaved; then the memory reads of one lookup alone (12 packet gathers of 4 floats,
   16 grid nodes x RGB, from a table of the plugin's size) against the built-in's whole
   ``eval_pdf`` on the same number of lanes.

Example: ``.venv/bin/python benchmarks/bench_plugin.py --res 128 --spp 64 --repeats 7 --floor``
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from brdfval.mitsuba_env import import_mitsuba

__all__ = ["main", "render_seconds", "bench_floor"]

CONDUCTOR = {"type": "roughconductor", "distribution": "ggx", "alpha": 0.3, "material": "Au"}
ANISOTROPIC = {"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.3, "alpha_v": 0.6,
               "material": "Au"}
GLOSSY = {"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.15, "alpha_v": 0.4, "material": "Cu"}
RGL_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "rgl"


def render_seconds(mi, scene, spp: int, seed: int) -> tuple[float, float, np.ndarray]:
    """``(kernel seconds, wall seconds, image)`` of one render (kernels from drjit's history)."""
    import drjit as dr

    dr.sync_thread()
    with dr.scoped_set_flag(dr.JitFlag.KernelHistory):
        start = time.perf_counter()
        image = mi.render(scene, spp=spp, seed=seed)
        dr.eval(image)
        dr.sync_thread()
        wall = time.perf_counter() - start
        history = dr.kernel_history([dr.KernelType.JIT])
    kernel = sum(float(k.get("execution_time", 0.0)) for k in history) / 1e3
    return kernel, wall, np.array(image, dtype=np.float64)


def _compare(mi, scenes: dict, spp: int, repeats: int, desc: str) -> dict[str, tuple[float, float]]:
    """Median (kernel, wall) seconds per scene over interleaved rounds (first render compiles);
    the fastest round's kernel time is printed beside them (the machine's other work only adds)."""
    for scene in scenes.values():
        render_seconds(mi, scene, spp, seed=0)
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in scenes}
    for r in tqdm(range(repeats), desc=desc, unit="round"):
        for name, scene in scenes.items():
            kernel, wall, _ = render_seconds(mi, scene, spp, seed=r + 1)
            times[name].append((kernel, wall))
    for name, ts in times.items():
        print(f"    {name:34s} fastest round {min(t[0] for t in ts) * 1e3:8.1f} ms")
    return {name: (statistics.median(t[0] for t in ts), statistics.median(t[1] for t in ts))
            for name, ts in times.items()}


def _report(medians: dict[str, tuple[float, float]], plugin: str, reference: str, target: str) -> float:
    for name, (kernel, wall) in medians.items():
        print(f"    {name:34s} kernels {kernel * 1e3:8.1f} ms   wall {wall * 1e3:8.1f} ms")
    ratio = medians[plugin][0] / medians[reference][0]
    wall_ratio = medians[plugin][1] / medians[reference][1]
    print(f"    ratio {plugin} / {reference} = {ratio:.2f} (kernels), {wall_ratio:.2f} (wall)  ({target})")
    return ratio


def bench_render_time(mi, res: int, spp: int, repeats: int) -> dict[str, float]:
    """Plugin vs built-in roughconductor (isotropic and anisotropic) and vs ``measured``."""
    import brdfval_mitsuba as bm

    from brdfval.data.formats.rgl import read_rgl
    from brdfval.rendering.scenes import load_scene
    from brdfval.rendering.tabulate import tabulate_bsdf

    def scene(bsdf):
        return load_scene("sphere", bsdf, width=res, height=res, spp=spp)

    ratios = {}
    print(f"\n[1] sphere scene {res}x{res}, {spp} spp, path tracing, {mi.variant()}, "
          f"median of {repeats} rounds")
    for label, entry in (("alpha 0.3", CONDUCTOR), ("alpha 0.3 / 0.6", ANISOTROPIC)):
        table = tabulate_bsdf(mi.load_dict(entry), name="m950_roughconductor01", progress=False)
        scenes = {"built-in roughconductor": scene(entry),
                  "utia (tabulated)": scene(bm.utia_dict(table, by_key=True))}
        print(f"  GGX Au conductor, {label}")
        medians = _compare(mi, scenes, spp, repeats, f"render time ({label})")
        ratios[label] = _report(medians, "utia (tabulated)", "built-in roughconductor",
                                "target <= 1.1" if label == "alpha 0.3" else "information")
    files = sorted(RGL_DIR.glob("*.bsdf"))
    if files:
        path = files[0]
        table = read_rgl(path, progress=False)
        scenes = {"built-in measured": scene({"type": "measured", "filename": str(path)}),
                  "utia (same file, tabulated)": scene(bm.utia_dict(table, by_key=True))}
        print(f"  RGL-EPFL {path.name}")
        medians = _compare(mi, scenes, spp, repeats, "render time (measured)")
        ratios["measured"] = _report(medians, "utia (same file, tabulated)", "built-in measured",
                                     "must stay below 1")
    else:
        print(f"  (no RGL files at {RGL_DIR}: the comparison with `measured` is skipped)")
    return ratios


def bench_variance(mi, res: int, spp: int, seeds: int) -> dict[str, float]:
    """Equal-time variance ratios cosine / importance sampling, per lighting.

    ``environment``: the sphere scene lit by its uniform environment only (``light=0``,
    ``env=1``), where BSDF sampling (with MIS) carries the glossy reflection: the figure the
    target refers to. ``environment + directional``: the scene as bundled, where the
    directional light is handled by emitter sampling alone and pixel-footprint noise of its
    sharp highlight dominates, so BSDF sampling can change little.
    """
    import brdfval_mitsuba as bm

    from brdfval.rendering.scenes import load_scene
    from brdfval.rendering.tabulate import tabulate_bsdf

    table = tabulate_bsdf(mi.load_dict(GLOSSY), name="m951_glossy01", progress=False)
    print(f"\n[2] glossy anisotropic table (GGX Cu, alpha 0.15 / 0.4, tabulated), {res}x{res}, "
          f"{spp} spp x {seeds} seeds, path tracing with MIS")
    ratios = {}
    for lighting, params in (("environment", {"light": 0.0, "env": 1.0}), ("environment + directional", {})):
        results = {}
        for label, options in (("importance", {}), ("cosine", {"sampling": "cosine"})):
            scene = load_scene("sphere", bm.utia_dict(table, by_key=True, **options), width=res, height=res,
                               spp=spp, **params)
            render_seconds(mi, scene, spp, seed=0)  # compile
            images, seconds = [], []
            for s in tqdm(range(seeds), desc=f"variance ({lighting}, {label})", unit="render"):
                kernel, _, image = render_seconds(mi, scene, spp, seed=100 + s)
                images.append(image)
                seconds.append(kernel)
            stack = np.stack(images)
            variance = float(stack.var(axis=0, ddof=1).mean())  # mean per-pixel variance at `spp`
            results[label] = (variance, statistics.median(seconds) / spp, float(stack.mean()))
        print(f"    lighting: {lighting}")
        for label, (var, tps, mean) in results.items():
            print(f"      {label:10s} variance {var:.4e}  kernel time/spp {tps * 1e3:.2f} ms  "
                  f"mean {mean:.4f}  variance x time {var * tps:.4e}")
        (v_cos, t_cos, _), (v_is, t_is, _) = results["cosine"], results["importance"]
        ratios[lighting] = (v_cos * t_cos) / (v_is * t_is)
        print(f"      equal-time variance ratio cosine / importance = {ratios[lighting]:.1f} "
              f"(equal-spp {v_cos / v_is:.1f})" + ("  (target >= 4)" if lighting == "environment" else ""))
    return ratios


def bench_update(mi, res: int, spp: int, repeats: int) -> float:
    """Seconds of a ``values`` update (device rebuild) against one render of the scene."""
    import brdfval_mitsuba as bm
    import drjit as dr

    from brdfval.rendering.scenes import load_scene
    from brdfval.rendering.tabulate import tabulate_bsdf

    first = tabulate_bsdf(mi.load_dict(CONDUCTOR), progress=False)
    second = tabulate_bsdf(mi.load_dict(ANISOTROPIC), progress=False)
    scene = load_scene("sphere", bm.utia_dict(first, by_key=True), width=res, height=res, spp=spp)
    params = mi.traverse(scene)
    key = next(k for k in params.keys() if k.endswith("bsdf.values"))
    tensors = [mi.TensorXf(np.asarray(t.values, dtype=np.float32)) for t in (first, second)]
    render_seconds(mi, scene, spp, seed=0)  # compile
    render_wall = render_seconds(mi, scene, spp, seed=1)[1]
    seconds = []
    for r in range(repeats + 1):
        params[key] = tensors[r % 2]
        dr.sync_thread()
        start = time.perf_counter()
        params.update()
        dr.sync_thread()
        seconds.append(time.perf_counter() - start)
    update = statistics.median(seconds[1:])
    print(f"\n[3] values update (tables rebuilt on the device): median {update * 1e3:.1f} ms "
          f"(a {res}x{res} {spp} spp render: {render_wall * 1e3:.1f} ms wall)")
    return update


def bench_scalar(res: int, spp: int) -> float:
    """The plugin against the built-in in ``scalar_rgb`` (a tiny image: Python per sample)."""
    import mitsuba as mi

    previous = mi.variant()
    mi.set_variant("scalar_rgb")
    try:
        import brdfval_mitsuba as bm

        bm.register()
        from brdfval.rendering.scenes import load_scene
        from brdfval.rendering.tabulate import tabulate_bsdf

        table = tabulate_bsdf(mi.load_dict(CONDUCTOR), progress=False)
        seconds = {}
        for name, bsdf, rounds in (("built-in roughconductor", CONDUCTOR, 5),
                                   ("utia (tabulated)", bm.utia_dict(table), 2)):
            scene = load_scene("sphere", bsdf, width=res, height=res, spp=spp)
            times = []
            for r in range(rounds):  # the fastest round: the machine's other work only adds time
                start = time.perf_counter()
                mi.render(scene, spp=spp, seed=1 + r)
                times.append(time.perf_counter() - start)
            seconds[name] = min(times)
    finally:
        mi.set_variant(previous)
    ratio = seconds["utia (tabulated)"] / seconds["built-in roughconductor"]
    print(f"\n[4] scalar_rgb, sphere scene {res}x{res}, {spp} spp")
    for name, s in seconds.items():
        print(f"    {name:26s} {s:.3f} s (fastest round)")
    print(f"    ratio utia / built-in = {ratio:.0f}  (information: say so at load and in the README)")
    return ratio


def _kernel_ms(fn) -> float:
    """Fastest of 7 of the kernel time of ``fn()`` (after one compiling call)."""
    import drjit as dr

    best = float("inf")
    for attempt in range(8):
        dr.sync_thread()
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory):
            dr.eval(fn())
            dr.sync_thread()
            history = dr.kernel_history([dr.KernelType.JIT])
        if attempt:
            best = min(best, sum(float(k.get("execution_time", 0.0)) for k in history))
    return best


def bench_floor(mi, res: int, spp: int, repeats: int, lanes: int = 1 << 20) -> dict[str, float]:
    """Render time of the scene's parts, and one lookup's memory reads against the built-in's eval."""
    import brdfval_mitsuba as bm
    import drjit as dr
    from brdfval_mitsuba.utia_tables import N_CELLS, N_NODES, backend

    from brdfval.rendering.scenes import load_scene
    from brdfval.rendering.tabulate import tabulate_bsdf

    table = tabulate_bsdf(mi.load_dict(CONDUCTOR), name="m950_roughconductor01", progress=False)

    def scene(bsdf):
        return load_scene("sphere", bsdf, width=res, height=res, spp=spp)

    print(f"\n[5] where the time goes: sphere scene {res}x{res}, {spp} spp, {mi.variant()}")
    scenes = {"built-in diffuse": scene({"type": "diffuse"}),
              "built-in roughconductor": scene(CONDUCTOR),
              "utia, sampling=cosine": scene(bm.utia_dict(table, by_key=True, sampling="cosine")),
              "utia (table sampling)": scene(bm.utia_dict(table, by_key=True))}
    medians = _compare(mi, scenes, spp, repeats, "render time (parts)")
    reference = medians["built-in roughconductor"][0]
    ratios = {}
    for name, (kernel, _) in medians.items():
        ratios[name] = kernel / reference
        print(f"    {name:34s} kernels {kernel * 1e3:8.1f} ms   {ratios[name]:.2f}x roughconductor")

    rng = np.random.default_rng(0)
    quads = N_NODES * N_CELLS * 3  # the RGB packets' 4-float quads
    packets = mi.Float(rng.random(4 * quads, dtype=np.float32))
    vector4 = backend(mi, dr).Vector4  # the plugin's own packet type
    coherent = dr.arange(mi.UInt32, lanes) // 64
    scattered = mi.UInt32(rng.integers(0, quads // 12, lanes, dtype=np.uint32))

    def lookup_reads(first):
        total = mi.Float(0.0)
        for k in range(12):  # 4 incident nodes x 3 channel quads (4 view corners each)
            q = dr.gather(vector4, packets, (first * 12 + k * 7) % quads)
            total += q.x + q.y + q.z + q.w
        return total

    wi = mi.warp.square_to_cosine_hemisphere(mi.Point2f(rng.random(lanes, dtype=np.float32),
                                                        rng.random(lanes, dtype=np.float32)))
    wo = mi.warp.square_to_cosine_hemisphere(mi.Point2f(rng.random(lanes, dtype=np.float32),
                                                        rng.random(lanes, dtype=np.float32)))
    si = dr.zeros(mi.SurfaceInteraction3f, lanes)
    si.wi = wi
    dr.eval(si, wo, coherent, scattered, packets)
    builtin = mi.load_dict(CONDUCTOR)
    ctx = mi.BSDFContext()
    eval_pdf = _kernel_ms(lambda: builtin.eval_pdf(ctx, si, wo))
    reads = {"coherent": _kernel_ms(lambda: lookup_reads(coherent)),
             "scattered": _kernel_ms(lambda: lookup_reads(scattered))}
    print(f"    one lookup's reads (48 floats per lane, {lanes} lanes): coherent {reads['coherent']:.2f} ms, "
          f"scattered {reads['scattered']:.2f} ms; built-in roughconductor eval_pdf {eval_pdf:.2f} ms "
          f"(ratio {reads['coherent'] / eval_pdf:.2f} / {reads['scattered'] / eval_pdf:.2f})")
    ratios["reads/eval_pdf"] = reads["coherent"] / eval_pdf
    return ratios


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--res", type=int, default=128, help="image width and height (default 128)")
    parser.add_argument("--spp", type=int, default=64, help="samples per pixel (default 64)")
    parser.add_argument("--repeats", type=int, default=7, help="timed rounds per comparison (default 7)")
    parser.add_argument("--seeds", type=int, default=8,
                        help="independent renders for the variance (default 8)")
    parser.add_argument("--scalar", action="store_true", help="also time scalar_rgb on a 64x64, 4 spp image")
    parser.add_argument("--skip-variance", action="store_true", help="only the timings")
    parser.add_argument("--floor", action="store_true",
                        help="also time the scene's parts and one lookup's memory reads (section 5)")
    args = parser.parse_args(argv)
    mi = import_mitsuba()
    import warnings

    import brdfval_mitsuba as bm

    warnings.simplefilter("ignore", bm.UTIAEnergyWarning)
    bench_render_time(mi, args.res, args.spp, args.repeats)
    if not args.skip_variance:
        bench_variance(mi, args.res, max(args.spp // 4, 4), args.seeds)
    bench_update(mi, args.res, args.spp, args.repeats)
    if args.floor:
        bench_floor(mi, args.res, args.spp, args.repeats)
    if args.scalar:
        bench_scalar(64, 4)


if __name__ == "__main__":
    main()
