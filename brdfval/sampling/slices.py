"""*slices*: swept, adaptively represented BRDF slices (Filip et al., CVPR 2013, as in Filip & Vavra 2014).

What the published text says, and what each choice here rests on. Only the abstracts of Filip et
al. 2013 ("BRDF Slices: Accurate Adaptive Anisotropic Appearance Acquisition"), of Vavra & Filip
2016 ("Minimal Sampling for Effective Acquisition of Anisotropic BRDFs") and of Vavra & Filip
2017 ("Adaptive Measurement of Anisotropic Material Appearance") could be read (the `search`
tool's stored copies give a paper's first page only); with Filip & Vavra 2014 (``shared/paper``)
they give these sentences:

[S1] "The method is based on sampling of BRDF subspaces at fixed elevations by means of several
     adaptively-represented, uniformly distributed, perpendicular slices." (2013, abstract)
[S2] "Results of BRDF slices [FVH*13] (using 6 axial and 6 diagonal adaptively sampled slices
     per BRDF subspace)" (2014, Section 8)
[S3] "BRDF slices [FVH*13] (see Fig. 2-c), that can be recorded by continuous azimuthal
     movements of light and camera" (2014, Section 7); "one-dimensional slices ... which can be
     measured by continuous movements of a light source and a sensor. Such a sampling approach is
     advantageous especially for gonioreflectometer-based measurement devices where the
     mechanical travel of a light source and a sensor creates a significant time constraint."
     (2017, abstract)
[S4] "the initial measurement of 48 samples along the slice perpendicular to the anisotropic
     highlight (see an axial slice in Fig. 2-c)" (2014, Section 7)
[S5] "the interpolation provides a very accurate reconstruction" (2013, abstract); "The method
     does not require any database of already measured materials" (2017, Section 1)
[S6] "An advantage of the method proposed1 over its variant proposed2 and slices is that it does
     not require any on the fly data analysis during the measurement." (2014, Section 8)

Slices [S1, S2, S4]. In every 48x48 azimuthal subspace ``(theta_i, theta_v)`` with both
elevations above 0:

* an *axial* slice is the line ``phi_v - phi_i = d``: what one turn of the specimen records with
  light and camera fixed (its rig motion is the platform alone), parallel to the specular line and
  across the anisotropic highlights, as the alignment slice of [S4] (which is the axial slice
  ``d = 32`` of the 60/60 subspace);
* a *diagonal* slice is the perpendicular line ``phi_i + phi_v = c``, across the specular line
  (the platform and the light arm turn together, the light at twice the rate).

"Uniformly distributed" [S1] with six of each [S2]: ``d`` and ``c`` in steps of 8 (60 degrees),
`AXIAL_OFFSETS`, `DIAGONAL_OFFSETS`, phase 0 (the text is silent on the phase; 0 puts the
back-scattering line ``d = 0`` and the specular line ``d = 24`` among the axial slices). A
subspace with an elevation-0 direction is a 1-D function of one azimuth: one slice (its whole
line); the 0/0 subspace is one point. Slices that are the same samples by reciprocity (in equal-
elevation subspaces ``d`` and ``-d``) are measured once: 176 slices in all (`slice_specs`).

Measurement [S3, S6]. Each slice is *swept*: all of its nodes are measured in one continuous
movement (one step of the step generator per slice; `slice_sweeps` lists them in sweep order for
the capture planner). The analysis is done on the data of the sweeps ("on the fly", [S6]); no
database is used [S5].

Adaptive representation [S1, "adaptively-represented"]. The counted samples are each slice's
representation by a subset of its nodes (knots) that the periodic piecewise-linear interpolant
through them approximates the swept values (`represent_slices`). The text is silent on the
criterion; chosen here: every slice starts from its brightest node; then, over all slices at once,
the node where the current representation deviates most from the sweep (RGB root-mean-square over
the channels, the channel handling of the PSNR) becomes a knot, until ``count`` knots are chosen.
This is one global error threshold lowered until the budget is met, so bright, fast-changing
slices (highlights) get many knots and flat ones few. A node shared by several slices (crossings,
reciprocal twins) is one knot of all of them.

Interpolation that follows the slices [S1, S5] (`slices_reconstruct`, ``interpolation="slices"``):

1. *along each slice*: the periodic piecewise-linear interpolant through its knots (the
   representation itself) gives every node of the slice; a node on several slices gets the mean;
2. *between slices*, per subspace, along the direction in which the data vary least: the mean
   squared step between neighbouring nodes along the axial slices (variation at constant
   ``phi_v - phi_i``) is compared with that along the diagonal slices (variation at constant
   ``phi_i + phi_v``); every other node of even ``phi_i + phi_v`` parity is interpolated
   (periodic, piecewise linear) along the line of the smaller variation through it, between the
   slice nodes on that line (its crossings with the slices of the other family, 30 degrees
   apart). For an isotropic material (a function of ``phi_v - phi_i`` only) this is exact at
   every even-parity node. Nodes of odd parity lie on no slice and their lines meet none (all
   offsets are even, so the 12 slices reach only half of the 48x48 nodes); they get the mean of
   their four grid neighbours.

Step 2 works on the logarithm of the values (``between="log"``, the default; ``"linear"`` on the
values): specular and anisotropic lobes fall off about exponentially away from their lines, so
between two nodes a geometric mean follows them where an arithmetic one overshoots (at the 75/75
specular line of the built-in fabric111 the true value beside the peak is 0.10 of it; the mean
of its neighbours is 0.50, their geometric mean 0.08).

The text is silent on these interpolants; they were measured on the built-in database (v2, 25
materials ``db.names[2::6]``, 2026-12-15, mean PSNR at 466 / 1438 samples): the interpolation
that follows the slices 31.9 / 41.6 dB (log) and 30.9 / 39.9 dB (linear) against 27.1 / 35.5 dB
for the thin-plate spline through the same knots (``interpolation="splines"``, the former
reading); log beat linear on 80 % / 48 % of the materials. The direction criterion chose the
constant-difference lines in every subspace of these materials (forcing the constant-sum lines
instead: 33.0 dB at 1438). With every node of every slice known (8,401 reads, 6,661 distinct
samples, 4.6 times a 1438 budget) the reconstruction is 3.4-71.6 dB: the odd-parity half of the
nodes, which no slice reaches, carries 95 % of the error of the strongly anisotropic materials
(their specular and anisotropic lobes are one node wide at 60-75 degrees).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.data.grid import N_PHI, N_RECIPROCAL_SAMPLES, N_THETA, reciprocal_positions, reciprocal_sample_id
from brdfval.data.table import BRDFTable, luminance
from brdfval.errors import BRDFValueError
from brdfval.reconstruction import assemble_table, reconstruct
from brdfval.reconstruction.subspaces import sample_values, table_sample_ids
from brdfval.sampling.measurement import SamplingResult, Steps, make_result
from brdfval.sampling.method import MethodContext, SamplingMethod

__all__ = [
    "AXIAL_OFFSETS",
    "DIAGONAL_OFFSETS",
    "INTERPOLATIONS",
    "BETWEEN",
    "SliceSpec",
    "slice_specs",
    "slice_ids",
    "slice_sweeps",
    "represent_slices",
    "slices_steps",
    "interpolate_along_slices",
    "slices_reconstruct",
    "SlicesParameters",
    "METHOD",
]

#: Azimuth differences ``phi_v - phi_i`` of the 6 axial slices, in steps of 7.5 degrees.
AXIAL_OFFSETS = (0, 8, 16, 24, 32, 40)
#: Azimuth sums ``phi_i + phi_v`` of the 6 diagonal slices.
DIAGONAL_OFFSETS = (0, 8, 16, 24, 32, 40)
#: Reconstructions: following the slices (the method's), or thin-plate splines through the knots.
INTERPOLATIONS = ("slices", "splines")
#: Domains of the interpolation between slices: the logarithm of the values, or the values.
BETWEEN = ("log", "linear")
#: Values below this fraction of a subspace's largest slice value are raised to it before the log.
_LOG_FLOOR = 1e-6

_RP = reciprocal_positions()
_K = np.arange(N_PHI)


@dataclass(frozen=True)
class SliceSpec:
    """One slice: elevation indices, kind (``axial``, ``diagonal``, ``line``, ``point``), offset.

    ``axial``: ``phi_v - phi_i = offset``; ``diagonal``: ``phi_i + phi_v = offset``; ``line``: the
    48 view azimuths of subspace ``(0, tv)``; ``point``: the 0/0 sample. Offsets in azimuth steps.
    """

    ti: int
    tv: int
    kind: str
    offset: int = 0

    def positions(self) -> NDArray:
        """``(48, 4)`` grid positions in sweep order (``phi_i`` ascending; a point repeats)."""
        t_i, t_v = np.full(N_PHI, self.ti), np.full(N_PHI, self.tv)
        if self.kind == "point":
            return np.zeros((N_PHI, 4), dtype=np.int64)
        if self.kind == "line":
            return np.stack([t_i * 0, _K * 0, t_v, _K], axis=1).astype(np.int64)
        if self.kind == "axial":
            return np.stack([t_i, _K, t_v, (_K + self.offset) % N_PHI], axis=1).astype(np.int64)
        if self.kind == "diagonal":
            return np.stack([t_i, _K, t_v, (self.offset - _K) % N_PHI], axis=1).astype(np.int64)
        raise BRDFValueError(f"unknown slice kind {self.kind!r}")

    def to_list(self) -> list:
        return [self.ti, self.tv, self.kind, self.offset]


@lru_cache(maxsize=8)
def slice_specs(axial: tuple[int, ...] = AXIAL_OFFSETS,
                diagonal: tuple[int, ...] = DIAGONAL_OFFSETS) -> tuple[SliceSpec, ...]:
    """The distinct slices of all 21 subspaces (see the module docstring), in sweep order."""
    specs: list[SliceSpec] = []
    seen: set[tuple[int, ...]] = set()
    for ti in range(N_THETA):
        for tv in range(ti, N_THETA):
            if ti == 0:
                candidates = [SliceSpec(0, tv, "point" if tv == 0 else "line")]
            else:
                candidates = [SliceSpec(ti, tv, "axial", int(d) % N_PHI) for d in axial]
                candidates += [SliceSpec(ti, tv, "diagonal", int(c) % N_PHI) for c in diagonal]
            for spec in candidates:
                key = tuple(np.unique(reciprocal_sample_id(spec.positions())).tolist())
                if key not in seen:
                    seen.add(key)
                    specs.append(spec)
    return tuple(specs)


@lru_cache(maxsize=8)
def slice_ids(axial: tuple[int, ...] = AXIAL_OFFSETS,
              diagonal: tuple[int, ...] = DIAGONAL_OFFSETS) -> NDArray:
    """Reciprocal-sample ids along every distinct slice, ``(n_slices, 48)`` (sweep order)."""
    ids = np.stack([reciprocal_sample_id(s.positions()) for s in slice_specs(axial, diagonal)])
    ids.setflags(write=False)
    return ids


def slice_sweeps(specs: ArrayLike | None = None) -> list[NDArray]:
    """Each slice's grid positions in the order one continuous movement measures them.

    ``specs`` as recorded in a slices pattern (``parameters["sweeps"]``: ``[ti, tv, kind,
    offset]`` rows); ``None``: the default slices. A point is one position.
    """
    rows = slice_specs() if specs is None else _specs_from(specs)
    return [s.positions()[:1] if s.kind == "point" else s.positions() for s in rows]


def _specs_from(rows: ArrayLike) -> list[SliceSpec]:
    """Slices from their ``[ti, tv, kind, offset]`` rows (a pattern's ``parameters["sweeps"]``)."""
    return [SliceSpec(int(a), int(b), str(k), int(o)) for a, b, k, o in rows]


# --- the adaptive representation -------------------------------------------------------------


def _periodic_linear(knots: NDArray, values: NDArray) -> NDArray:
    """Periodic piecewise-linear interpolation of ``values`` (48, C) through the knot indices."""
    k = np.flatnonzero(knots)
    if len(k) == 0:  # nothing known on the slice
        return np.zeros_like(values)
    if len(k) == 1:
        return np.repeat(values[k], N_PHI, axis=0)
    return np.stack([np.interp(_K, k, values[k, c], period=N_PHI) for c in range(values.shape[1])], axis=1)


def _slice_membership(ids: NDArray) -> tuple[NDArray, NDArray]:
    """CSR map from reciprocal id to the slices that hold it: ``(starts (29162,), slices)``."""
    flat_ids = ids.ravel()
    rows = np.repeat(np.arange(ids.shape[0]), ids.shape[1])
    pairs = np.unique(np.stack([flat_ids, rows], axis=1), axis=0)
    starts = np.searchsorted(pairs[:, 0], np.arange(N_RECIPROCAL_SAMPLES + 1))
    return starts, pairs[:, 1]


def represent_slices(ids: ArrayLike, values: ArrayLike, count: int, known: ArrayLike = ()) -> NDArray:
    """Knots of the adaptive representation of swept slices (see the module docstring).

    Parameters
    ----------
    ids
        ``(n_slices, 48)`` reciprocal-sample ids of each slice's nodes.
    values
        ``(29161, C)`` swept values by id (only the slices' ids are read).
    count
        Number of distinct knots (reciprocal samples) to choose.
    known
        Ids that are knots from the start and are not among the ``count`` chosen (samples measured
        and kept anyway, such as proposed1's alignment slice where it crosses its slices).

    Returns
    -------
    ndarray
        ``(count,)`` knot ids in the order chosen (each slice's brightest node first, brightest
        slices first; with fewer samples than slices only the brightest slices get one).
    """
    ids = np.asarray(ids, dtype=np.int64)
    v = np.asarray(values, dtype=np.float64)
    lum = luminance(v[ids], axis=2)  # (S, 48)
    is_knot = np.zeros(N_RECIPROCAL_SAMPLES, dtype=bool)
    is_knot[np.asarray(known, dtype=np.int64)] = True
    peaks = np.argmax(lum, axis=1)
    by_brightness = np.argsort(-lum[np.arange(len(ids)), peaks], kind="stable")
    seeds = [i for i in dict.fromkeys(int(ids[s, peaks[s]]) for s in by_brightness) if not is_knot[i]]
    count = int(count)
    if count < 1:
        raise BRDFValueError(f"slices needs a positive sample count, got {count}")
    seeds = seeds[:count]  # fewer samples than slices: the brightest slices' peaks
    starts, members = _slice_membership(ids)
    is_knot[seeds] = True
    err = np.zeros(ids.shape)

    def refresh(s: int) -> None:
        sv = v[ids[s]]
        rep = _periodic_linear(is_knot[ids[s]], sv)
        err[s] = np.sqrt(np.mean((sv - rep) ** 2, axis=1))
        err[s, is_knot[ids[s]]] = -1.0

    for s in range(len(ids)):
        refresh(s)
    order = seeds
    while len(order) < count:
        s, k = np.unravel_index(int(np.argmax(err)), err.shape)
        if err[s, k] < 0:  # every swept node is a knot
            break
        node = int(ids[s, k])
        is_knot[node] = True
        order.append(node)
        for t in members[starts[node]:starts[node + 1]]:
            refresh(int(t))
    return np.asarray(order, dtype=np.int64)


def slices_steps(count: int, axial: tuple[int, ...] = AXIAL_OFFSETS,
                 diagonal: tuple[int, ...] = DIAGONAL_OFFSETS) -> Steps:
    """The slices method as a step generator: one sweep per step, then the representation.

    Parameters
    ----------
    count
        Number of counted samples: the knots of the slices' adaptive representation.
    axial, diagonal
        Slice offsets (azimuth steps).

    Yields
    ------
    ndarray
        The grid positions of one slice in sweep order (all of them are measured).

    Returns
    -------
    SamplingResult
        Pattern ``method="slices"``: the knots; parameters ``sweeps`` (the slices swept,
        `slice_sweeps` form) and ``swept`` (distinct reciprocal samples swept);
        ``info["swept_ids"]``: every id read.
    """
    specs = slice_specs(tuple(axial), tuple(diagonal))
    ids = slice_ids(tuple(axial), tuple(diagonal))
    values = np.zeros((N_RECIPROCAL_SAMPLES, 3))
    for sweep in slice_sweeps([s.to_list() for s in specs]):
        got = np.asarray((yield sweep), dtype=np.float64).reshape(-1, 3)
        values[reciprocal_sample_id(sweep)] = got
    knots = represent_slices(ids, values, count)
    swept = np.unique(ids)
    return make_result(
        _RP[knots], values[knots], method="slices", source_material=None,
        parameters={"sweeps": [s.to_list() for s in specs], "swept": int(len(swept)),
                    "axial_offsets": list(axial), "diagonal_offsets": list(diagonal)},
        info={"swept_ids": swept},
    )


# --- the interpolation that follows the slices -----------------------------------------------


def interpolate_along_slices(ids: ArrayLike, knot_ids: ArrayLike,
                             knot_values: ArrayLike) -> tuple[NDArray, NDArray]:
    """Step 1 of the reconstruction: each slice's nodes from its knots (periodic, linear).

    Returns ``(values (29161, C), known (29161,) bool)``: the mean over the slices through a node
    (knots exact), ``known`` where a slice passes.
    """
    ids = np.asarray(ids, dtype=np.int64)
    kid = np.asarray(knot_ids, dtype=np.int64)
    kv = np.asarray(knot_values, dtype=np.float64).reshape(len(kid), -1)
    c = kv.shape[1]
    is_knot = np.zeros(N_RECIPROCAL_SAMPLES, dtype=bool)
    is_knot[kid] = True
    exact = np.zeros((N_RECIPROCAL_SAMPLES, c))
    exact[kid] = kv
    acc = np.zeros((N_RECIPROCAL_SAMPLES, c))
    hits = np.zeros(N_RECIPROCAL_SAMPLES)
    for row in ids:
        mask = is_knot[row]
        if not mask.any():
            continue
        est = _periodic_linear(mask, exact[row])
        first = np.unique(row, return_index=True)[1]  # a point slice repeats its one node
        np.add.at(acc, row[first], est[first])
        np.add.at(hits, row[first], 1.0)
    known = hits > 0
    out = np.where(known[:, None], acc / np.maximum(hits, 1.0)[:, None], 0.0)
    out[kid] = kv
    return out, known


def _line_fill(grid: NDArray, known: NDArray, lines: NDArray) -> tuple[NDArray, NDArray]:
    """Periodic linear interpolation along ``lines`` ((L, 48) flat node indices of a 48x48 grid)
    between the known nodes on each; returns (estimates, whether a line had known nodes)."""
    est = np.zeros_like(grid)
    ok = np.zeros(grid.shape[0], dtype=bool)
    for line in lines:
        have = np.flatnonzero(known[line])
        if len(have) == 0:
            continue
        est[line] = _periodic_linear(known[line], grid[line]) if len(have) > 1 else grid[line[have[0]]]
        ok[line] = True
    return est, ok


@lru_cache(maxsize=1)
def _subspace_lines() -> tuple[NDArray, NDArray]:
    """Flat indices ``48 * phi_i + phi_v`` of the constant-difference and constant-sum lines."""
    u = np.arange(N_PHI)[:, None]
    along_u = _K[None, :] * N_PHI + (_K[None, :] + u) % N_PHI   # phi_v - phi_i = u
    along_s = _K[None, :] * N_PHI + (u - _K[None, :]) % N_PHI   # phi_i + phi_v = s
    return along_u, along_s


def _fill_subspace(grid: NDArray, known: NDArray, var_axial: float, var_diagonal: float,
                   between: str = "log") -> NDArray:
    """Step 2 in one full subspace: grid (2304, C) with ``known`` slice nodes, filled elsewhere
    along the lines of least variation (in the logarithm of the values for ``between="log"``)."""
    along_u, along_s = _subspace_lines()
    lines = along_u if var_axial <= var_diagonal else along_s
    if between == "log":
        floor = _LOG_FLOOR * max(float(np.max(grid[known], initial=0.0)), 1e-300)
        work = np.log(np.maximum(grid, floor))
    else:
        work = grid
    est, ok = _line_fill(work, known, lines)
    out = np.where(known[:, None], work, est)
    filled = known | ok
    if not filled.all():  # nodes whose lines meet no slice: mean of the four grid neighbours
        g = out.reshape(N_PHI, N_PHI, -1)
        f = filled.reshape(N_PHI, N_PHI).astype(float)
        total = sum(np.roll(g * f[..., None], sh, axis=ax) for sh in (1, -1) for ax in (0, 1))
        n = sum(np.roll(f, sh, axis=ax) for sh in (1, -1) for ax in (0, 1))
        out = np.where(filled[:, None], out, (total / np.maximum(n, 1.0)[..., None]).reshape(out.shape))
    out = np.exp(out) if between == "log" else out
    return np.where(known[:, None], grid, out), filled | _touched(filled)


def _touched(filled: NDArray) -> NDArray:
    """Nodes with a filled grid neighbour (those the neighbour means reached)."""
    f = filled.reshape(N_PHI, N_PHI)
    return (sum(np.roll(f, sh, axis=ax).astype(int) for sh in (1, -1) for ax in (0, 1)) > 0).ravel()


def _variation(values: NDArray, rows: NDArray) -> float:
    """Mean squared step between neighbouring nodes along the slices ``rows`` (ids, (n, 48))."""
    if len(rows) == 0:
        return np.inf
    v = values[rows]  # (n, 48, C)
    return float(np.mean((np.roll(v, -1, axis=1) - v) ** 2))


def slices_reconstruct(positions: ArrayLike, values: ArrayLike, sweeps: ArrayLike | None = None,
                       interpolation: str = "slices", between: str = "log",
                       name: str = "slices") -> BRDFTable:
    """Reconstruction from the slices' knots (module docstring, steps 1-2).

    Parameters
    ----------
    positions, values
        The knots ``(m, 4)`` and their RGB ``(m, 3)``.
    sweeps
        The slices (``parameters["sweeps"]`` of the pattern); ``None``: the default ones.
    interpolation
        ``"slices"`` (along and between the slices) or ``"splines"`` (thin-plate splines through
        the knots, `brdfval.reconstruction.reconstruct`).
    between
        Domain of step 2: ``"log"`` (the logarithm of the values) or ``"linear"``.
    """
    if interpolation not in INTERPOLATIONS:
        raise BRDFValueError(f"slices interpolation {interpolation!r}: expected one of "
                             f"{', '.join(INTERPOLATIONS)}")
    if between not in BETWEEN:
        raise BRDFValueError(f"slices interpolation between slices {between!r}: expected one of "
                             f"{', '.join(BETWEEN)}")
    if interpolation == "splines":
        return reconstruct(positions, values, name=name)
    specs = slice_specs() if sweeps is None else _specs_from(sweeps)
    ids = np.stack([reciprocal_sample_id(s.positions()) for s in specs])
    kid = reciprocal_sample_id(positions)
    kv = np.asarray(values, dtype=np.float64).reshape(len(kid), -1)
    per_id, known = interpolate_along_slices(ids, kid, kv)
    kinds = np.array([s.kind for s in specs])
    pairs = np.array([(s.ti, s.tv) for s in specs])
    table_ids = table_sample_ids()
    acc = np.zeros_like(per_id)
    hits = np.zeros(N_RECIPROCAL_SAMPLES)
    for ti in range(1, N_THETA):
        for tv in range(ti, N_THETA):
            here = (pairs[:, 0] == ti) & (pairs[:, 1] == tv)
            grid_ids = table_ids[ti, :, tv, :].ravel()
            filled, reached = _fill_subspace(per_id[grid_ids], known[grid_ids],
                                             _variation(per_id, ids[here & (kinds == "axial")]),
                                             _variation(per_id, ids[here & (kinds == "diagonal")]), between)
            np.add.at(acc, grid_ids[reached], filled[reached])  # equal elevations: twins averaged
            np.add.at(hits, grid_ids[reached], 1.0)
    out = np.where(hits[:, None] > 0, acc / np.maximum(hits, 1.0)[:, None], per_id)
    out = np.where(known[:, None], per_id, out)
    missing = ~known & (hits == 0)  # subspaces whose slices hold no knot (fewer samples than slices)
    if missing.any():  # as the splines fill empty subspaces: from the nearest that hold samples
        out[missing] = sample_values(reconstruct(positions, values).values)[missing]
    table = BRDFTable(assemble_table(np.maximum(out, 0.0)), name=name)
    table.metadata.update({"slice_knots": int(len(kid)), "slices": len(specs)})
    return table


# --- the method ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SlicesParameters:
    """Parameters of the slices method."""

    interpolation: str = field(default="slices", metadata={
        "help": "reconstruction: 'slices' (along each slice, then between slices where the data vary "
                "least) or 'splines' (thin-plate splines through the knots)", "choices": INTERPOLATIONS})
    between: str = field(default="log", metadata={
        "help": "domain of the interpolation between slices: 'log' (of the values) or 'linear'",
        "choices": BETWEEN})


def _steps(context: MethodContext) -> Steps:
    return slices_steps(context.count)


def _reconstruct(result: SamplingResult, context: MethodContext) -> BRDFTable:
    """The interpolation that follows the slices the pattern records."""
    return slices_reconstruct(result.pattern.positions, result.values,
                              sweeps=result.pattern.parameters.get("sweeps"),
                              interpolation=context.parameters.interpolation,
                              between=context.parameters.between,
                              name=context.name or "slices_reconstruction")


METHOD = SamplingMethod(
    name="slices",
    kind="measurement",
    summary="6 axial + 6 diagonal swept slices per subspace, adaptively represented (Filip et al. 2013)",
    parameters=SlicesParameters,
    steps=_steps,
    reconstruct=_reconstruct,
    modules=(__name__,),
    style={"color": "black"},
)
