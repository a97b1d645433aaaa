"""``brdfval render`` and ``brdfval render compare``: render BRDFs on the comparison scenes.

``render`` writes one rendering (linear EXR and/or sRGB PNG); ``render compare`` writes the grid of
Filip & Vavra 2014, Figures 8 and 9 (reference and candidates in columns, 10x absolute differences
under them) with ``metrics.json`` (`brdfval.rendering.compare`).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from brdfval.cli import add_command
from brdfval.cli._arguments import nonnegative_int
from brdfval.errors import BRDFValueError
from brdfval.rendering.compare import compare_renderings
from brdfval.rendering.render import IMAGE_EXTENSIONS, auto_exposure, render_brdf, resolve_brdf, write_image

__all__ = ["register", "parse_candidate"]


def _exposure(text: str) -> float | None:
    if text == "auto":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"exposure must be 'auto' or a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"exposure must be positive, got {text!r}")
    return value


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def parse_candidate(text: str) -> tuple[str, str]:
    """``NAME=FILE`` -> ``(NAME, FILE)``; a bare ``FILE`` is named after its stem."""
    name, sep, path = text.partition("=")
    if not sep:
        return Path(text).stem, text
    if not name or not path:
        raise argparse.ArgumentTypeError(f"candidate must be NAME=FILE, got {text!r}")
    return name, path


def _label(source: str) -> str:
    return Path(source).stem if os.path.exists(source) else source


_COMMON_DEFAULTS = {"scene": "sphere", "spp": 64, "width": None, "height": None, "seed": 0,
                    "exposure": None, "model": False}


def _add_common(p: argparse.ArgumentParser, inherit: bool = False) -> None:
    """The options of ``render`` and ``render compare``.

    With ``inherit`` (the subcommand) they have no defaults of their own: argparse would otherwise
    write the subcommand's defaults over what was given before the subcommand's name, so that
    ``brdfval render --scene cylinder --spp 8 compare ...`` silently rendered the sphere at 64 spp.
    """
    def default(key: str) -> object:
        return argparse.SUPPRESS if inherit else _COMMON_DEFAULTS[key]

    p.add_argument("--scene", default=default("scene"),
                   help="sphere, sphere_sky, cylinder or the path of an XML scene whose material "
                   "has id=\"material\"" + (" (default: sphere)" if inherit else ""))
    p.add_argument("--spp", type=_positive, default=default("spp"),
                   help="samples per pixel" + (" (default: 64)" if inherit else ""))
    p.add_argument("--width", type=_positive, default=default("width"),
                   help="image width (None: the scene's)")
    p.add_argument("--height", type=_positive, default=default("height"),
                   help="image height (None: the scene's)")
    p.add_argument("--seed", type=nonnegative_int, default=default("seed"),
                   help="sampler seed (the same for every column)" + (" (default: 0)" if inherit else ""))
    p.add_argument("--exposure", type=_exposure, default=default("exposure"), metavar="auto|X",
                   help="display exposure of the PNG (None = auto: from the (reference) rendering)")
    p.add_argument("--model", action="store_true", default=default("model"),
                   help="a built-in material name shows its noise-free model table (default: the "
                   "measured table the built-in database holds)")


def _render(args: argparse.Namespace) -> int:
    if not args.brdf or not args.out:
        raise BRDFValueError("brdfval render needs --brdf and --out (or use 'brdfval render compare')")
    bad = [p for p in args.out if Path(p).suffix.lower() not in IMAGE_EXTENSIONS]
    if bad:  # before rendering, which may take minutes
        raise BRDFValueError(f"cannot write {', '.join(bad)}: image files must end in .exr or .png")
    image = render_brdf(resolve_brdf(args.brdf, model=args.model), args.scene, spp=args.spp,
                        width=args.width, height=args.height, seed=args.seed)
    exposure = args.exposure if args.exposure is not None else auto_exposure(image)
    attributes = {"brdfval_brdf": str(args.brdf), "brdfval_scene": str(args.scene),
                  "brdfval_spp": str(args.spp), "brdfval_seed": str(args.seed)}
    for path in write_image(image, args.out, exposure=exposure, attributes=attributes):
        print(f"wrote {path}")
    h, w, _ = image.shape
    print(f"{w}x{h}, {args.spp} spp, seed {args.seed}, PNG exposure {exposure:.4g}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    if args.brdf:
        raise BRDFValueError("--brdf is an option of 'brdfval render'; 'brdfval render compare' takes "
                             "--reference and --candidate")
    candidates: dict[str, object] = {}
    for name, path in args.candidate:
        if name in candidates:
            raise BRDFValueError(f"candidate name {name!r} is given twice")
        candidates[name] = resolve_brdf(path, model=args.model)
    reference_name = args.reference_name or _label(args.reference)
    if reference_name in candidates:
        reference_name = f"{reference_name} (reference)"
    result = compare_renderings(
        resolve_brdf(args.reference, model=args.model), candidates, scene=args.scene, spp=args.spp,
        out_dir=args.out, width=args.width, height=args.height, seed=args.seed, exposure=args.exposure,
        reference_name=reference_name, progress=not args.quiet,
    )
    files = result["files"]
    print(f"wrote {files['grid_png']}, {files['grid_exr']}, {files['metrics']}")
    if args.json:
        print(json.dumps(result["metrics"], indent=2, default=str))
        return 0
    print(f"{'candidate':<24} {'PSNR [dB]':>10} {'CIEDE2000':>10} {'FLIP':>8}")
    for name, m in result["metrics"].items():
        print(f"{name:<24} {m['psnr_db']:>10.2f} {m['ciede2000']:>10.3f} {m['flip']:>8.4f}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers, "render", "render a BRDF on the sphere or cylinder scene (EXR linear, PNG sRGB)",
        "brdfval render --brdf m003_carpet01.bin --scene cylinder --spp 128 --out c.exr --out c.png",
        description="Render a BRDF (file, or built-in database material) on a comparison scene: "
        "sphere or sphere_sky (paper Figures 8, 9) or cylinder (Figure 3). --out may be given more than "
        "once; .exr keeps linear values, .png is tone-mapped with the sRGB encoding. "
        "See also 'brdfval render compare --help'.",
    )
    p.add_argument("--brdf", help="BRDF file (.bin, .exr, .binary, .bsdf) or database material name")
    p.add_argument("--out", action="append", metavar="IMG", help="image to write (.exr or .png), repeatable")
    _add_common(p)
    p.set_defaults(func=_render)

    sub = p.add_subparsers(dest="render_command", metavar="SUBCOMMAND")
    c = add_command(
        sub, "compare", "render a reference and candidates with 10x difference images and metrics",
        "brdfval render compare --reference m072_fabric107.bin --candidate tps=tps.bin "
        "--candidate slices=slices.bin --scene sphere --spp 64 --out compare/",
        description="Render the reference and each candidate with the same seed; write DIR/grid.png "
        "(labelled), DIR/grid.exr (linear), DIR/metrics.json (image PSNR, mean CIEDE2000 and FLIP "
        "of each candidate against the reference) and DIR/renders/*.exr.",
    )
    c.add_argument("--reference", required=True, help="reference BRDF file or database material name")
    c.add_argument("--candidate", required=True, action="append", type=parse_candidate,
                   metavar="NAME=FILE", help="candidate BRDF, repeatable")
    c.add_argument("--reference-name", default=None, help="label of the reference (default: its file stem)")
    c.add_argument("--out", required=True, metavar="DIR", help="output folder")
    c.add_argument("--json", action="store_true", help="print the metrics as JSON")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_common(c, inherit=True)
    c.set_defaults(func=_compare)
