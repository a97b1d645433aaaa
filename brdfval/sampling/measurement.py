"""Measuring a query material only where a sampling method asks (Sections 7 and 8).

The methods of Filip & Vavra 2014 that adapt to the material (*proposed1*, *proposed2*, *slices*)
decide where to sample next from what they have measured so far. They are written here as
*step generators*: a generator that yields an ``(n, 4)`` array of grid positions ``(ti, pi, tv,
pv)`` to measure, receives their ``(n, 3)`` RGB values through ``send``, and finally returns a
`SamplingResult`. The same generator is driven

- offline, by `run_steps` with a `Measurer` (for example `TableMeasurer`, which reads a stored
  table at exactly the asked positions and records every read, as an instrument would), and
- live, sample by sample, by `StepSource` (the capture runner's
  ``next_positions(measured) -> positions | None`` interface).

Rotations of the specimen about its normal are diagonal circular shifts of every azimuthal
subspace (Section 5); `rotate_positions` maps sample positions between frames consistently with
`brdfval.data.table.BRDFTable.rotated`: ``table.rotated(s).at(rotate_positions(p, s)) ==
table.at(p)``.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import N_PHI, canonical_positions, reciprocal_sample_id
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError

__all__ = [
    "Measurer",
    "TableMeasurer",
    "SamplingResult",
    "Steps",
    "run_steps",
    "StepSource",
    "rotate_positions",
    "unique_positions",
    "make_result",
]


@runtime_checkable
class Measurer(Protocol):
    """Anything that measures RGB values ``(n, 3)`` at grid positions ``(n, 4)``."""

    def measure(self, positions: NDArray) -> NDArray: ...


class TableMeasurer:
    """A `Measurer` reading a stored table at exactly the asked positions.

    Every read is recorded in `asked` (canonical positions, in order), so tests can check that a
    method never looked at the query anywhere else. Reading the same reciprocal sample twice is
    allowed and counted in `reads`.
    """

    def __init__(self, table: BRDFTable) -> None:
        self._table = table
        self.asked: list[NDArray] = []
        self.reads = 0

    @property
    def name(self) -> str:
        return self._table.name

    def measure(self, positions: NDArray) -> NDArray:
        p = canonical_positions(positions)
        self.asked.append(p)
        self.reads += len(p)
        return self._table.at(p)

    @property
    def asked_ids(self) -> NDArray:
        """Distinct reciprocal-sample ids read so far."""
        if not self.asked:
            return np.zeros(0, dtype=np.int64)
        return np.unique(reciprocal_sample_id(np.concatenate(self.asked)))


@dataclass
class SamplingResult:
    """What a sampling method returns: its pattern and the values measured at it.

    Parameters
    ----------
    pattern
        The positions measured, with method, source material and the parameters the method's
        reconstruction needs (for example the estimated alignment shift).
    values
        RGB values ``(pattern.count, 3)`` in the pattern's (canonical, sorted) order.
    info
        Diagnostics that do not belong in the pattern file (the history of template choices, ...).
    """

    pattern: SamplingPattern
    values: NDArray
    info: dict[str, Any] = field(default_factory=dict)


#: A sampling method as a coroutine: yields positions, receives their values, returns the result.
Steps = Generator[NDArray, NDArray, SamplingResult]


def run_steps(steps: Steps, measurer: Measurer) -> SamplingResult:
    """Drive a step generator with a measurer until it returns its `SamplingResult`."""
    try:
        positions = next(steps)
        while True:
            values = np.asarray(measurer.measure(positions), dtype=np.float64).reshape(-1, 3)
            if len(values) != len(np.asarray(positions).reshape(-1, 4)):
                raise BRDFValueError(
                    f"measurer returned {len(values)} values for {len(positions)} positions"
                )
            positions = steps.send(values)
    except StopIteration as stop:
        return stop.value


class StepSource:
    """Adapter from a step generator to the capture runner's sample source.

    ``next_positions(measured)`` takes the values of the positions it returned last time (``None``
    on the first call) and returns the next ``(n, 4)`` positions, or ``None`` when the method has
    finished; `result` then holds the `SamplingResult`. This lets *proposed2* decide each next
    sample from the values measured so far during a live capture.
    """

    def __init__(self, steps: Steps) -> None:
        self._steps = steps
        self._started = False
        self._pending: NDArray | None = None
        self.result: SamplingResult | None = None

    def next_positions(self, measured: ArrayLike | None = None) -> NDArray | None:
        if self.result is not None:
            return None
        try:
            if not self._started:
                self._started = True
                self._pending = next(self._steps)
            else:
                if measured is None:
                    raise BRDFValueError("next_positions needs the values of the positions it gave")
                values = np.asarray(measured, dtype=np.float64).reshape(-1, 3)
                if self._pending is not None and len(values) != len(self._pending):
                    raise BRDFValueError(
                        f"expected values for {len(self._pending)} positions, got {len(values)}"
                    )
                self._pending = self._steps.send(values)
        except StopIteration as stop:
            self.result = stop.value
            self._pending = None
            return None
        return np.asarray(self._pending, dtype=np.int64).reshape(-1, 4)


def rotate_positions(positions: ArrayLike, steps: int) -> NDArray:
    """Positions rotated with the specimen by ``steps`` azimuth steps (7.5 degrees each).

    ``table.rotated(steps).at(rotate_positions(p, steps))`` equals ``table.at(p)``; the result is
    canonical (elevation-0 azimuths stay 0).
    """
    p = np.array(positions, dtype=np.int64).reshape(-1, 4)
    p[:, 1] = (p[:, 1] + int(steps)) % N_PHI
    p[:, 3] = (p[:, 3] + int(steps)) % N_PHI
    return canonical_positions(p)


def unique_positions(positions: ArrayLike) -> NDArray:
    """Canonical positions with reciprocal duplicates removed, first occurrence kept, order kept."""
    p = canonical_positions(positions)
    _, first = np.unique(reciprocal_sample_id(p), return_index=True)
    return p[np.sort(first)]


def make_result(
    positions: ArrayLike,
    values: ArrayLike,
    method: str,
    source_material: str | None = None,
    parameters: dict[str, Any] | None = None,
    info: dict[str, Any] | None = None,
) -> SamplingResult:
    """A `SamplingResult` from measured positions and values in any order.

    The pattern sorts its positions canonically; the values are put in the same order. A sample
    measured twice (or with its reciprocal twin) is an error, as a method should never do that.
    """
    p = canonical_positions(positions)
    v = np.asarray(values, dtype=np.float64).reshape(-1, 3)
    if len(p) != len(v):
        raise BRDFValueError(f"{len(p)} positions but {len(v)} values")
    order = np.argsort(reciprocal_sample_id(p), kind="stable")
    pattern = SamplingPattern(p[order], method=method, source_material=source_material,
                              parameters=dict(parameters or {}))
    return SamplingResult(pattern=pattern, values=v[order], info=dict(info or {}))
