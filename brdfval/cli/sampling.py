"""``brdfval sample | reconstruct | psnr | show-pattern``: sparse sampling and reconstruction.

Every method of the registry (`brdfval.sampling.METHODS`) is offered by ``sample`` and rebuilt by
``reconstruct`` (the pattern file names its method); each method parameter is an option
``--<method>-<parameter>`` (`add_method_options`), shared with ``brdfval evaluate``.
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from pathlib import Path
from typing import Any

from brdfval.cli import add_command
from brdfval.cli._arguments import nonnegative_float, nonnegative_int, number_at_least, positive_int
from brdfval.data.database import load_database
from brdfval.data.formats import (
    SamplingPattern,
    check_brdf_target,
    read_brdf,
    read_pattern,
    write_brdf,
    write_pattern,
)
from brdfval.data.formats.pattern import check_pattern_target
from brdfval.data.grid import N_RECIPROCAL_SAMPLES
from brdfval.data.metrics import CHANNEL_HANDLING, psnr
from brdfval.databases import default_database
from brdfval.errors import BRDFValueError
from brdfval.imaging import check_image_target, write_image
from brdfval.reports.images import pattern_image
from brdfval.sampling import DEFAULT_PASSES, METHODS, PAPER_COUNTS, get_method, make_parameters
from brdfval.sampling.measurement import SamplingResult, TableMeasurer
from brdfval.sampling.method import (
    MethodContext,
    NoParameters,
    SamplingMethod,
    parameter_fields,
    reconstruct_splines,
)
from brdfval.sampling.registry import left_out_materials, open_resources
from brdfval.sampling.resources import Resources

__all__ = ["register", "pattern_paths", "load_db", "add_method_options", "method_options", "sample_count",
           "written"]


def sample_count(text: str) -> int:
    """A sample count: an integer in 1..n_s (29,161 distinct reciprocal samples, nothing more to choose)."""
    value = positive_int(text)
    if value > N_RECIPROCAL_SAMPLES:
        raise argparse.ArgumentTypeError(f"expected a sample count of at most {N_RECIPROCAL_SAMPLES} (the "
                                         f"distinct reciprocal samples), got {text!r}")
    return value


def pattern_paths(out: str, counts: list[int]) -> list[Path]:
    """Output file per count: ``--out`` itself for one count; else ``{count}`` filled in, or
    ``NAME_<count>.json`` beside ``--out``.

    Only ``{count}`` is a placeholder: other braces are part of the name. A count given twice is
    refused (`BRDFValueError`): its file would be computed and written twice.
    """
    repeated = sorted({c for c in counts if counts.count(c) > 1})
    if repeated:
        raise BRDFValueError(f"--count {', '.join(map(str, repeated))} given more than once")
    if len(counts) == 1 and "{count}" not in out:
        return [Path(out)]
    if "{count}" in out:
        return [Path(out.replace("{count}", str(c))) for c in counts]
    p = Path(out)
    return [p.with_name(f"{p.stem}_{c}{p.suffix or '.json'}") for c in counts]


def load_db(path: str | None):
    """The database at ``path``, or the built-in one (built on first use)."""
    if path is None:
        return default_database()
    return load_database(path)


# --- method parameters as options -----------------------------------------------------------------


def _option(method: str, name: str) -> str:
    return f"--{method}-{name}".replace("_", "-")


def _dest(method: str, name: str) -> str:
    return f"param__{method}__{name}"


def _parameter_type(kind: type, f: dataclasses.Field) -> Any:
    """The argparse type of a method parameter: numbers checked where parsed (an integer >= 0, or
    >= the field's ``minimum`` metadata; a float finite), anything else as its own type."""
    if kind is int:
        return number_at_least(int, f.metadata.get("minimum", 0))
    if kind is float:
        return number_at_least(float, f.metadata.get("minimum"))
    return kind


def add_method_options(parser: argparse.ArgumentParser) -> None:
    """One option ``--<method>-<parameter>`` per parameter of every registered method."""
    group = parser.add_argument_group("method parameters (default: each method's own)")
    for name, method in METHODS.items():
        for f, kind in parameter_fields(method):
            args = typing.get_args(kind)
            base = next((a for a in args if a is not type(None)), kind) if args else kind
            default = f.default if f.default is not dataclasses.MISSING else None
            text = f"{name}: {f.metadata.get('help', f.name)} (default: {default})"
            if base is bool:
                group.add_argument(_option(name, f.name), dest=_dest(name, f.name), default=None,
                                   action=argparse.BooleanOptionalAction, help=text)
            else:
                choices = f.metadata.get("choices")
                metavar = "{" + ",".join(choices) + "}" if choices else base.__name__.upper()
                group.add_argument(_option(name, f.name), dest=_dest(name, f.name), default=None,
                                   type=_parameter_type(base, f), choices=choices, metavar=metavar,
                                   help=text)


def method_options(args: argparse.Namespace, method: str) -> dict[str, Any]:
    """The parameters of ``method`` given as options (unset ones left out)."""
    out = {}
    for f, _ in parameter_fields(get_method(method)):
        value = getattr(args, _dest(method, f.name), None)
        if value is not None:
            out[f.name] = value
    return out


# --- commands ----------------------------------------------------------------------------------------


def _sample_parameters(method: SamplingMethod, args: argparse.Namespace) -> Any:
    values: dict[str, Any] = {}
    names = {f.name for f, _ in parameter_fields(method)}
    # an option the method has no use for was ignored without a word (uniform --brdf: a user
    # believed the pattern was fitted to the material)
    unused = [option for option, given, used in (
        ("--untuned", args.untuned, "tuned" in names), ("--no-align", args.no_align, "align" in names),
        ("--brdf", args.brdf is not None, method.kind != "fixed")) if given and not used]
    if unused:
        raise BRDFValueError(f"{', '.join(unused)}: not used by --method {method.name} (leave "
                             f"{'it' if len(unused) == 1 else 'them'} out)")
    if "passes" in names:
        values["passes"] = args.passes
    if args.no_align and "align" in names:
        values["align"] = False
    if args.untuned and "tuned" in names:
        values["tuned"] = False
    values.update(method_options(args, method.name))
    return make_parameters(method, values)


def _sample(args: argparse.Namespace) -> int:
    method = get_method(args.method)
    parameters = _sample_parameters(method, args)
    counts = list(args.count)
    paths = pattern_paths(args.out, counts)
    for path in paths:  # a wrong extension, a folder or a foreign file: refused before minutes of work
        check_pattern_target(path)
    query = read_brdf(args.brdf, clamp_negatives=args.clamp) if args.brdf else None
    if query is None and method.kind != "fixed":
        raise BRDFValueError(f"--method {method.name} needs --brdf FILE (the material to sample)")
    resources = open_resources(method, parameters, args.db, tables={query.name: query} if query else None,
                               threads=args.workers)
    contexts = [MethodContext(count=int(c), parameters=parameters, resources=resources, progress=True)
                for c in counts]
    if method.kind == "fixed":  # the database's own pattern of each count (its aligned frame)
        patterns = resources.patterns([a for ctx in contexts for a in method.artefacts(ctx)], progress=True)
    else:
        left_out = left_out_materials(method, resources, query)
        copies = [name for name in left_out if name != query.name]
        if copies:
            print(f"left out of the database as the query itself (same values): {', '.join(copies)}")
        patterns = []
        for ctx in contexts:
            ctx.query = query.name
            ctx.exclude = left_out
            ctx.truth = query if method.kind == "bound" else None
            patterns.append(method.select(TableMeasurer(query), ctx).pattern)
    for pattern, path in zip(patterns, paths, strict=True):
        write_pattern(pattern, path)
        print(f"wrote {path} ({written(pattern)})")
    return 0


def written(pattern: SamplingPattern) -> str:
    """What ``sample`` says of a pattern it wrote: method and samples, and, when the count asked for
    leaves some out (proposed1's 42 matching samples, Section 7), how many."""
    uncounted = int(pattern.parameters.get("uncounted", 0) or 0)
    note = (f": {pattern.count - uncounted} counted, {uncounted} matching samples on top (Section 7; "
            f"--{pattern.method}-budget strict counts them)" if uncounted else "")
    return f"{pattern.method}, {pattern.count} samples{note}"


def _reconstruct(args: argparse.Namespace) -> int:
    check_brdf_target(args.out)  # before the database is opened and the table reconstructed
    table = read_brdf(args.brdf, clamp_negatives=args.clamp)
    pattern = read_pattern(args.pattern)
    method = METHODS.get(pattern.method)  # None: a pattern of another tool, reconstructed by splines
    parameters = make_parameters(method) if method else NoParameters()
    resources = open_resources(method, parameters, args.db) if method else Resources()
    context = MethodContext(count=pattern.count, parameters=parameters, resources=resources,
                            smoothing=args.smoothing, name=f"{table.name}_reconstructed")
    reconstruct = method.reconstruct if method else reconstruct_splines
    out = reconstruct(SamplingResult(pattern, table.at(pattern.positions)), context)
    out.metadata.update({"source": table.name, "pattern_method": pattern.method})
    write_brdf(out, args.out)
    print(f"wrote {args.out} from {pattern.count} samples; PSNR {psnr(table, out):.2f} dB against "
          f"{args.brdf}")
    return 0


def _psnr(args: argparse.Namespace) -> int:
    value = psnr(read_brdf(args.reference), read_brdf(args.other))
    if args.quiet:
        print(f"{value:.4f}")
    else:
        print(f"PSNR {value:.4f} dB over the 29161 reciprocal samples ({CHANNEL_HANDLING})")
    return 0


def _show(args: argparse.Namespace) -> int:
    check_image_target(args.out)
    pattern = read_pattern(args.pattern)
    table = read_brdf(args.brdf) if args.brdf else None
    write_image(pattern_image(pattern, table, scale=args.scale), args.out)
    print(f"wrote {args.out} ({pattern.count} samples of {pattern.method})")
    return 0


def _method_list() -> str:
    return "\n".join(f"  {name:<10} {m.kind:<12} {m.summary}" for name, m in METHODS.items())


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers, "sample", "compute sparse sampling patterns (every registered method)",
        "brdfval sample --method adaptive --count 1438 --brdf m072_fabric107.bin --out adaptive.json",
        description="Compute sampling patterns (Filip & Vavra 2014, Sections 6-8). Every method but the "
        "fixed ones (uniform, global: the database's own pattern, written in its aligned frame) needs "
        "--brdf, the material to sample; methods that learn from a database use --db or the built-in "
        "one. With several counts, --out may contain {count}; otherwise NAME_<count>.json files are "
        "written.\n\nmethods (kind, what):\n" + _method_list(),
    )
    p.add_argument("--method", choices=tuple(METHODS), required=True)
    p.add_argument("--count", type=sample_count, nargs="+", default=list(PAPER_COUNTS),
                   help="sample count(s)")
    p.add_argument("--brdf", help="the material to sample (.bin, .exr, ...)")
    p.add_argument("--db", help="database folder (default: the built-in database)")
    p.add_argument("--out", required=True, help="pattern file, *.json (may contain {count})")
    p.add_argument("--passes", type=nonnegative_int, default=DEFAULT_PASSES,
                   help="refinement passes of Algorithm 1 (steps 6-7) of the chosen method")
    p.add_argument("--workers", type=positive_int, default=2, help="threads for global")
    p.add_argument("--no-align", action="store_true", help="global: do not align the database first")
    p.add_argument("--untuned", action="store_true", help="uniform: equal density, no database")
    p.add_argument("--clamp", action="store_true", help="clamp negative values of --brdf to 0")
    add_method_options(p)
    p.set_defaults(func=_sample)

    p = add_command(
        subparsers, "reconstruct", "reconstruct a BRDF from its values at a pattern's positions",
        "brdfval reconstruct --brdf m072_fabric107.bin --pattern adaptive.json --out recon.bin",
        description="Read the reference BRDF at the pattern's positions and reconstruct the full table "
        "the way the pattern's method does: periodic thin-plate splines (Sections 5-6), or for a "
        "lin.comb. pattern the linear combination of the database's tables (--db); prints the PSNR "
        "against the reference.",
    )
    p.add_argument("--brdf", required=True, help="reference BRDF file")
    p.add_argument("--pattern", required=True, help="sampling pattern JSON")
    p.add_argument("--db", default=None, help="database of a lin.comb. pattern (default: the built-in one)")
    p.add_argument("--out", required=True, help="reconstructed BRDF (.bin or .exr)")
    p.add_argument("--smoothing", type=nonnegative_float, default=0.0, help="spline ridge (0: exact)")
    p.add_argument("--clamp", action="store_true", help="clamp negative values of --brdf to 0")
    p.set_defaults(func=_reconstruct)

    p = add_command(
        subparsers, "psnr", "PSNR of one BRDF against a reference (paper's formula)",
        "brdfval psnr m072_fabric107.bin recon.bin",
    )
    p.add_argument("reference", help="reference BRDF file")
    p.add_argument("other", help="BRDF file to compare")
    p.add_argument("--quiet", action="store_true", help="print the number only")
    p.set_defaults(func=_psnr)

    p = add_command(
        subparsers, "show-pattern", "draw a sampling pattern over the 288x288 mosaic",
        "brdfval show-pattern adaptive.json --out adaptive.png --brdf m072_fabric107.bin",
    )
    p.add_argument("pattern", help="sampling pattern JSON")
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument("--brdf", help="draw over this BRDF's mosaic")
    p.add_argument("--scale", type=positive_int, default=2, help="pixels per table entry")
    p.set_defaults(func=_show)
