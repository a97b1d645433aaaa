"""What a sampling method is: the one description that every driver of a method reads.

A `SamplingMethod` (one per method module, collected in `brdfval.sampling.registry.METHODS`)
states

* its ``kind`` (`KINDS`): how its pattern comes about, which decides who can drive it;
* a frozen ``parameters`` dataclass: its options with their defaults; these values, the database
  and the code make up its results' cache keys (`brdfval.sampling.artefacts`);
* ``select(measurer, context) -> SamplingResult``: choose the pattern, reading the query only
  through the `Measurer` (methods that decide sample by sample give ``steps(context)``, a step
  generator of `brdfval.sampling.measurement`, from which ``select`` is made and which a live
  capture drives);
* ``reconstruct(result, context) -> BRDFTable``: the table from the pattern and its values
  (thin-plate splines, `reconstruct_splines`, unless the method says otherwise);
* ``artefacts(context)``: the shared patterns it reads (`Artefact`: Algorithm 1 on a database
  material, the uniform tuning, the global pattern), which the experiment computes once, first
  and in parallel, and stores by content;
* ``learns_from_database`` and ``leave_one_out``; ``modules``, the code its results depend on.

The `MethodContext` passed to ``select`` and ``reconstruct`` holds the count, the parameters, the
names to leave out and the shared `resources` (database, aligned template library, artefact
store: `brdfval.sampling.resources.Resources`); only a method of kind ``bound`` gets the query's
full table (``truth``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import N_RECIPROCAL_SAMPLES
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.reconstruction import reconstruct
from brdfval.sampling.measurement import Measurer, SamplingResult, Steps, run_steps

__all__ = [
    "KINDS",
    "SamplingMethod",
    "MethodContext",
    "PatternProducer",
    "Artefact",
    "NoParameters",
    "make_parameters",
    "parameter_fields",
    "reconstruct_splines",
    "check_count",
    "check_counts",
    "check_passes",
]

#: The kinds of method, and what each means for the drivers:
#:
#: ``reference``  the pattern is computed from the query's whole table (Algorithm 1, *adaptive*):
#:                the best a fixed count can do for that material, shown but not ranked;
#: ``fixed``      one pattern per database and count, the same for every query (*uniform*,
#:                *global*); ``brdfval sample`` without ``--brdf`` writes it;
#: ``measurement`` the query is measured step by step and each step decides the next (*slices*,
#:                *lin.comb.*, *linbasis*, *proposed1*, *proposed2*): these can drive a live capture;
#: ``bound``      knows the query's whole table, not a measurement (*oracle*), not ranked.
KINDS = ("reference", "fixed", "measurement", "bound")


@dataclass(frozen=True)
class NoParameters:
    """The parameters of a method that has none."""


@dataclass(frozen=True)
class PatternProducer:
    """A computation of shared patterns that results are keyed on (`brdfval.sampling.artefacts`).

    Attributes
    ----------
    name
        Folder name in the store (``adaptive``, ``uniform``, ``global``).
    modules
        The modules whose code makes the patterns (their identity is part of the key).
    compute
        ``compute(source, counts, parameters, progress=..., threads=...) -> [SamplingPattern]``,
        one pattern per count; ``source`` is the material's table (``per_material``) or the
        database (``None`` where the parameters need none).
    per_material
        One pattern per database material, or one for the whole database.
    batch_counts
        One computation serves every count, so the experiment asks for all counts (of a material)
        at once: the uniform tuning, and Algorithm 1 for the adaptive and global patterns (the
        greedy additions of a smaller count are a prefix of a larger one's, `Algorithm1.run_counts`).
    """

    name: str
    modules: tuple[str, ...]
    compute: Callable[..., list[SamplingPattern]]
    per_material: bool = False
    batch_counts: bool = False


@dataclass(frozen=True)
class Artefact:
    """One shared pattern: a producer's result for a count (and a material), with its parameters."""

    producer: PatternProducer
    count: int
    parameters: tuple[tuple[str, Any], ...] = ()
    material: str | None = None

    @classmethod
    def of(cls, producer: PatternProducer, count: int, parameters: Mapping[str, Any] | Any = (),
           material: str | None = None) -> Artefact:
        """An artefact from a parameters mapping or dataclass (stored as sorted items)."""
        if dataclasses.is_dataclass(parameters):
            parameters = dataclasses.asdict(parameters)
        return cls(producer, int(count), tuple(sorted(dict(parameters).items())), material)


@dataclass
class MethodContext:
    """What a method may use besides the query's measured values.

    Attributes
    ----------
    count
        Number of samples to take.
    parameters
        The method's parameters (an instance of its ``parameters`` dataclass).
    resources
        Database, template library and artefact store (`brdfval.sampling.resources.Resources`).
    query
        Name of the query material (its own artefacts, such as its adaptive pattern, are found by
        it); ``None`` for an unknown specimen.
    exclude
        Database materials never used (leave-one-out: the query).
    truth
        The query's full table: given to methods of kind ``bound`` only.
    name
        Name of a reconstructed table.
    smoothing
        Spline ridge of thin-plate-spline reconstructions (0: exact interpolation).
    progress
        Progress bars for long selections.
    """

    count: int
    parameters: Any
    resources: Any
    query: str | None = None
    exclude: tuple[str, ...] = ()
    truth: BRDFTable | None = None
    name: str | None = None
    smoothing: float = 0.0
    progress: bool = False

    @property
    def excluded(self) -> list[str] | None:
        """``exclude`` as the step generators take it (``None`` when empty)."""
        return list(self.exclude) or None


def check_count(count: Any, minimum: int = 1, what: str = "sample count", why: str = "") -> int:
    """``count`` as an ``int``: an integer (not a bool, a float such as 1438.5 or a string) in
    ``minimum..29161`` (n_s, the distinct reciprocal samples); `BRDFValueError` naming it otherwise.

    Checked where a count enters the library, before any work: a count of 1438.5 would otherwise
    be truncated silently, and an impossible one found only after minutes (a database aligned).
    ``why`` says where ``minimum`` comes from.
    """
    if isinstance(count, bool) or not isinstance(count, numbers.Integral):
        raise BRDFValueError(f"{what} must be an integer, got {count!r}")
    if not minimum <= count <= N_RECIPROCAL_SAMPLES:
        reason = f"{why}, " if why else ""
        raise BRDFValueError(f"{what} must be in {minimum}..{N_RECIPROCAL_SAMPLES} ({reason}at most the "
                             f"{N_RECIPROCAL_SAMPLES} distinct reciprocal samples), got {count}")
    return int(count)


def check_counts(counts: Any, minimum: int = 1, why: str = "") -> list[int]:
    """`check_count` of each of ``counts`` (an iterable of at least one count), as a list."""
    if isinstance(counts, (numbers.Number, str, bytes)) or not isinstance(counts, typing.Iterable):
        raise BRDFValueError(f"sample counts must be a list of integers, got {counts!r}")
    counts = [check_count(c, minimum, why=why) for c in counts]
    if not counts:
        raise BRDFValueError("no sample count given")
    return counts


def check_passes(passes: Any) -> int:
    """Refinement passes of Algorithm 1 (steps 6-7) as an ``int``: an integer >= 0."""
    if isinstance(passes, bool) or not isinstance(passes, numbers.Integral) or passes < 0:
        raise BRDFValueError(f"passes must be an integer >= 0, got {passes!r}")
    return int(passes)


def reconstruct_splines(result: SamplingResult, context: MethodContext) -> BRDFTable:
    """Periodic thin-plate splines through the measured samples (`brdfval.reconstruction`)."""
    return reconstruct(result.pattern.positions, result.values, smoothing=context.smoothing,
                       name=context.name or f"{result.pattern.method}_reconstruction")


def _no_artefacts(context: MethodContext) -> list[Artefact]:
    return []


def _select_by_steps(steps: Callable[[MethodContext], Steps], measurer: Measurer,
                     context: MethodContext) -> SamplingResult:
    return run_steps(steps(context), measurer)


@dataclass(frozen=True)
class SamplingMethod:
    """One sampling method as every driver sees it (see the module docstring).

    ``select`` may be omitted when ``steps`` is given: the step generator is then run against the
    measurer. ``learns_from_database`` is a bool or a function of the parameters (the uniform
    pattern learns only when tuned).
    """

    name: str
    kind: str
    summary: str
    parameters: type = NoParameters
    select: Callable[[Measurer, MethodContext], SamplingResult] | None = None
    reconstruct: Callable[[SamplingResult, MethodContext], BRDFTable] = reconstruct_splines
    steps: Callable[[MethodContext], Steps] | None = None
    artefacts: Callable[[MethodContext], list[Artefact]] = _no_artefacts
    learns_from_database: bool | Callable[[Any], bool] = False
    leave_one_out: bool = False
    modules: tuple[str, ...] = ()
    style: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise BRDFValueError(f"method {self.name!r}: kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if self.select is None:
            if self.steps is None:
                raise BRDFValueError(f"method {self.name!r} needs select or steps")
            object.__setattr__(self, "select", functools.partial(_select_by_steps, self.steps))
        if not dataclasses.is_dataclass(self.parameters):
            raise BRDFValueError(f"method {self.name!r}: parameters must be a dataclass")
        if not self.modules:
            raise BRDFValueError(f"method {self.name!r} names no modules (its code identity)")

    def learns(self, parameters: Any) -> bool:
        """Whether, with these parameters, the method reads the database."""
        if callable(self.learns_from_database):
            return bool(self.learns_from_database(parameters))
        return bool(self.learns_from_database)

    @property
    def ranked(self) -> bool:
        """Whether reports rank it against the others (``reference`` and ``bound`` are shown only)."""
        return self.kind in ("fixed", "measurement")

    @property
    def live(self) -> bool:
        """Whether a live capture can drive it (it decides sample by sample from measurements)."""
        return self.steps is not None and self.kind == "measurement"


def parameter_fields(method: SamplingMethod) -> list[tuple[dataclasses.Field, Any]]:
    """``(field, type)`` of each parameter of ``method`` (types resolved from annotations)."""
    hints = typing.get_type_hints(method.parameters)
    return [(f, hints[f.name]) for f in dataclasses.fields(method.parameters)]


def make_parameters(method: SamplingMethod, values: Mapping[str, Any] | None = None,
                    shared: Mapping[str, Any] | None = None) -> Any:
    """The method's parameters: defaults, then ``shared`` options, then ``values`` (``None``: unset).

    ``shared`` maps option names to values for every field that names that option in its
    metadata (``field(metadata={"shared": "passes"})``: the experiment's ``--passes``).
    """
    names = {f.name for f in dataclasses.fields(method.parameters)}
    chosen: dict[str, Any] = {}
    for f in dataclasses.fields(method.parameters):
        option = f.metadata.get("shared")
        if option and shared and shared.get(option) is not None:
            chosen[f.name] = shared[option]
    values = {k: v for k, v in dict(values or {}).items() if v is not None}
    unknown = sorted(set(values) - names)
    if unknown:
        known = ", ".join(sorted(names)) or "none"
        raise BRDFValueError(f"method {method.name} has no parameter {', '.join(unknown)} "
                             f"(its parameters: {known})")
    chosen.update(values)
    hints = dict((f.name, (f, kind)) for f, kind in parameter_fields(method))
    for name, value in chosen.items():
        _check_parameter(method, *hints[name], value)
    return method.parameters(**chosen)


def _check_parameter(method: SamplingMethod, f: dataclasses.Field, kind: Any, value: Any) -> None:
    """Refuse a parameter value its type does not admit (`BRDFValueError` naming the method and the
    parameter), as the command line's option types do: an int (not a bool) of at least the field's
    ``minimum`` metadata (default 0), a finite float, a bool, a str among the ``choices`` metadata."""
    args = [a for a in typing.get_args(kind) if a is not type(None)]
    if value is None and type(None) in typing.get_args(kind):
        return
    base = args[0] if args else kind
    where = f"method {method.name} parameter {f.name}"
    minimum = f.metadata.get("minimum", 0 if base is int else None)
    if base is bool:
        ok = isinstance(value, (bool, np.bool_))
        wanted = "True or False"
    elif base is int:
        ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, numbers.Integral)
        wanted = f"an integer >= {minimum}"
    elif base is float:
        ok = (not isinstance(value, (bool, np.bool_)) and isinstance(value, numbers.Real)
              and math.isfinite(value))
        wanted = "a finite number" + (f" >= {minimum:g}" if minimum is not None else "")
    else:
        ok = isinstance(value, base) if isinstance(base, type) else True
        wanted = getattr(base, "__name__", str(base))
    if ok and minimum is not None and base in (int, float):
        ok = value >= minimum
    choices = f.metadata.get("choices")
    if ok and choices is not None and value not in choices:
        ok, wanted = False, "one of " + ", ".join(map(str, choices))
    if not ok:
        raise BRDFValueError(f"{where}: expected {wanted}, got {value!r}")
