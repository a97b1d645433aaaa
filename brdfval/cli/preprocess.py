"""``brdfval raw ...``, ``brdfval resample`` and ``brdfval align``: preprocessing (Sections 3 and 5).

* ``brdfval raw synth`` writes a raw 81 x 81 measurement of a database material or a table file;
  ``brdfval raw info`` describes one.
* ``brdfval resample`` resamples a raw measurement to the uniform grid (``.bin`` / ``.exr``).
* ``brdfval align`` rotates a table onto a template's anisotropy axis and prints the shift.
"""

from __future__ import annotations

import argparse
import json

from brdfval.cli import add_command
from brdfval.cli._arguments import finite_float, nonnegative_float, nonnegative_int
from brdfval.data.database.catalogue import DEFAULT_ALIGNMENT_TEMPLATE
from brdfval.data.formats import check_brdf_target, read_brdf, write_brdf
from brdfval.data.grid import PHI_STEP_DEG
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import (
    align,
    default_template,
    estimate_shift_from_slice,
    slice_values,
)
from brdfval.preprocessing.raw import (
    N_RAW_PAIRS,
    add_noise,
    check_raw_target,
    raw_from_material,
    raw_from_table,
    read_raw,
    write_raw,
)
from brdfval.preprocessing.resample import RBF_KERNELS, RBFSettings, resample

__all__ = ["register"]


def _raw_synth(args: argparse.Namespace) -> int:
    check_raw_target(args.out)  # a wrong extension or a foreign file: refused before the measurement
    if args.table:
        # they choose and turn a database material; a table is sampled as it is
        given = [f"material {args.material!r}" if args.material is not None else "",
                 "--seed" if args.seed is not None else "", "--rotation" if args.rotation is not None else ""]
        if any(given):
            raise BRDFValueError(f"{', '.join(g for g in given if g)}: only for a database material, not "
                                 f"with --table {args.table} (rotate a table with `brdfval align`)")
        raw = raw_from_table(read_brdf(args.table))
        if args.noise > 0:
            raw = add_noise(raw, relative=args.noise, seed=args.noise_seed)
    else:
        material = DEFAULT_ALIGNMENT_TEMPLATE if args.material is None else args.material
        which: int | str = int(material) if material.isdigit() else material
        raw = raw_from_material(which, seed=args.seed or 0, rotation_deg=args.rotation, noise=args.noise,
                                noise_seed=args.noise_seed)
    out = write_raw(raw, args.out)
    print(f"wrote {out}: raw 81x81 measurement of {raw.name} (noise {args.noise})")
    return 0


def _raw_info(args: argparse.Namespace) -> int:
    raw = read_raw(args.file)
    facts = {"file": args.file, "name": raw.name, "pairs": N_RAW_PAIRS, "min": float(raw.rgb.min()),
             "max": float(raw.rgb.max()), "negatives": raw.negative_count,
             "sample_fields": sorted(raw.sample_fields),
             "metadata": raw.metadata}
    if args.json:
        print(json.dumps(facts, indent=2, default=str))
    else:
        for key, value in facts.items():
            print(f"{key + ':':<15}{value}")
    return 0


def _resample(args: argparse.Namespace) -> int:
    check_brdf_target(args.out)  # refused before the resampling, not after it
    raw = read_raw(args.raw)
    settings = RBFSettings(kernel=args.kernel, log=not args.linear, smoothing=args.smoothing)
    table = resample(raw, highlights=not args.no_highlights, settings=settings,
                     reciprocal=not args.no_reciprocal, progress=not args.quiet)
    out = write_brdf(table, args.out)
    m = table.metadata
    negatives = m["resample_raw_negatives"]
    raw_note = (f"{negatives} negative raw values {'floored' if settings.log else 'interpolated'}, "
                if negatives else "")
    print(f"wrote {out}: {raw.name} resampled to 6x48x6x48 ({m['resample_kernel']} kernel, "
          f"{'log' if settings.log else 'linear'} domain, {m['resample_highlight_nodes']} highlight "
          f"nodes, {raw_note}{m['resample_clamped']} negative interpolated values clamped, "
          f"{m['resample_seconds']:.1f} s)")
    return 0


def _align(args: argparse.Namespace) -> int:
    if args.out:
        check_brdf_target(args.out)  # refused before the template is made and the shift searched
    table = read_brdf(args.file)
    template = read_brdf(args.template) if args.template else default_template()
    if args.slice:
        shift = estimate_shift_from_slice(slice_values(table), template)
        aligned = table.rotated(-shift)
    else:
        aligned, shift = align(table, template)
    if args.out:
        write_brdf(aligned, args.out)
    where = f", wrote {args.out}" if args.out else ""
    source = "48-sample slice" if args.slice else "full table"
    # the default is the template's model unrotated, not the database table of that name (turned by
    # its specimen's rotation): naming it alone gave two different shifts "relative to" one name
    against = template.name if args.template else f"the default template ({template.name}'s model, unrotated)"
    print(f"shift {shift} steps ({shift * PHI_STEP_DEG:g} deg, {source}) relative to {against}{where}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "raw", "raw 81x81 gonioreflectometer measurements",
                    "brdfval raw synth m076_fabric111 --out fabric111.raw.npz --noise 0.01")
    sub = p.add_subparsers(dest="raw_command", metavar="RAW_COMMAND", required=True)

    q = add_command(sub, "synth", "write a raw 81x81 measurement of a database material or a table",
                    "brdfval raw synth m076_fabric111 --out fabric111.raw.npz --noise 0.01 --noise-seed 3")
    q.add_argument("material", nargs="?", default=None,
                   help=f"database material: name or 1-based index (default: {DEFAULT_ALIGNMENT_TEMPLATE}; "
                        "not with --table)")
    q.add_argument("--table", help="BRDF table file to sample instead (.bin, .exr, ...)")
    q.add_argument("--out", required=True, help="raw file to write (.npz or .csv)")
    q.add_argument("--seed", type=nonnegative_int, default=None,
                   help="database seed (default: 0; not with --table)")
    q.add_argument("--rotation", type=finite_float, default=None,
                   help="specimen rotation in degrees (default: the material's true rotation; not with "
                        "--table)")
    q.add_argument("--noise", type=nonnegative_float, default=0.0, help="relative Gaussian measurement noise")
    q.add_argument("--noise-seed", type=nonnegative_int, default=None, help="seed of the noise")
    q.set_defaults(func=_raw_synth)

    q = add_command(sub, "info", "describe a raw measurement file",
                    "brdfval raw info fabric111.raw.npz --json")
    q.add_argument("file", help="raw measurement (.npz or .csv)")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_raw_info)

    p = add_command(subparsers, "resample", "resample a raw 81x81 measurement to the 6x48x6x48 grid",
                    "brdfval resample fabric111.raw.npz --out fabric111.bin")
    p.add_argument("raw", help="raw measurement (.npz or .csv)")
    p.add_argument("--out", required=True, help="table to write (.bin or .exr)")
    p.add_argument("--no-highlights", action="store_true",
                   help="skip the highlight-aware step (plain RBF interpolation)")
    p.add_argument("--kernel", default="cubic", choices=RBF_KERNELS, metavar="KERNEL",
                   help=f"scipy RBFInterpolator kernel: {', '.join(RBF_KERNELS)}")
    p.add_argument("--linear", action="store_true", help="interpolate values, not their logarithm")
    p.add_argument("--smoothing", type=nonnegative_float, default=0.0, help="RBF smoothing (0: exact)")
    p.add_argument("--no-reciprocal", action="store_true", help="do not enforce reciprocity first")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_resample)

    p = add_command(subparsers, "align", "rotate a table onto a template's anisotropy axis",
                    "brdfval align m033_fabric42.bin --template m076_fabric111.bin --out aligned.bin")
    p.add_argument("file", help="BRDF table to align (.bin, .exr, ...)")
    p.add_argument("--template", default=None,
                   help="template table (default: the database's alignment template, unrotated)")
    p.add_argument("--out", default=None, help="aligned table to write (.bin or .exr)")
    p.add_argument("--slice", action="store_true",
                   help="estimate the shift from the 48-sample alignment slice only")
    p.set_defaults(func=_align)
