"""Slices measured as sweeps: the time of continuous movements against point-by-point moves.

A BRDF slice "can be recorded by continuous azimuthal movements of light and camera" (Filip &
Vavra 2014, Section 7; Vavra & Filip 2017: "advantageous especially for gonioreflectometer-based
measurement devices where the mechanical travel of a light source and a sensor creates a
significant time constraint"). The *slices* method and *proposed1* record the slices they sweep
in their pattern (``parameters["sweeps"]``, `brdfval.sampling.slices.slice_sweeps`). With the
rig's kinematics (`brdfval.capture.rig`: ``platform = -phi_v``, ``light_azimuth = phi_i -
phi_v``) an axial slice (``phi_v - phi_i`` constant) is a turn of the platform alone, and a
diagonal slice (``phi_i + phi_v`` constant) turns the platform and the light arm together, the
light at twice the rate.

Timing model of one sweep (`sweep_time`): a point-to-point move (with settling) to its first
node, then one continuous movement through its nodes in order, each node's HDR brackets captured
on the fly: a step between neighbouring nodes lasts as long as the slowest axis needs at top
speed, and at least the capture time of one node (the motion is slowed to it); no acceleration,
braking or settling between nodes. Where an axis must wrap (the light azimuth at +-180 degrees)
the sweep is cut and that step is a point-to-point move. The motion during an exposure smears
the direction by ``speed * exposure`` (reported as ``sweep_smear_deg``, the largest over the
sweeps for the longest exposure); the model does not limit it.

`sweep_estimate` compares, for a pattern with sweeps, the sweeps (each entered at the node and
in the direction that is done soonest, greedily) plus the pattern's other samples point by
point, with every one of those samples measured point by point in the planner's order
(`brdfval.capture.planner.order_moves`). A sweep measures every node of its slice, reciprocal
twins of an equal-elevation subspace and crossings with other slices again included.

What a run sweeps (`brdfval.capture.run`): `sweep_nodes` (a plan's slices, their nodes and axis
positions), `next_sweep` (the same greedy choice of slice, entry node and direction) and
`sweep_segments` (a slice cut into the constant-speed movements that measure it: at an axis
wrap, a change of step, a nudged node). A run times each node's brackets around the moment the
node passes, so a node's capture spans up to one node spacing of travel when the capture is
what limits the step (``window_deg`` in the journal); the timing model above counts that as no
cost.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.capture.rig import Rig
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import PHI_STEP_DEG, THETA_STEP_DEG, reciprocal_sample_id
from brdfval.sampling.slices import slice_sweeps

__all__ = ["pattern_sweeps", "sweep_time", "sweep_estimate", "SweepNodes", "sweep_nodes", "next_sweep",
           "sweep_segments"]

_STEP = np.array([THETA_STEP_DEG, PHI_STEP_DEG, THETA_STEP_DEG, PHI_STEP_DEG])


def pattern_sweeps(pattern: SamplingPattern) -> list[NDArray]:
    """The sweeps a pattern records (grid positions in sweep order); ``[]`` without any."""
    specs = (pattern.parameters or {}).get("sweeps")
    return slice_sweeps(specs) if specs else []


def _axes(rig: Rig, positions: ArrayLike) -> NDArray:
    return rig.quantise(rig.axis_positions(np.asarray(positions, dtype=np.float64) * _STEP)[0])


def sweep_time(rig: Rig, axes: NDArray, capture_s: float) -> tuple[NDArray, NDArray]:
    """Seconds of sweeps through axis positions ``(..., n, 4)`` in order, from the first node, and
    the largest axis speed [deg/s] on each (see the module docstring); vectorised over ``...``."""
    axes = np.asarray(axes, dtype=np.float64)
    if axes.shape[-2] < 2:
        return np.full(axes.shape[:-2], float(capture_s)), np.zeros(axes.shape[:-2])
    step = np.abs(np.diff(axes, axis=-2))  # (..., n - 1, 4)
    wraps = np.any(step[..., [0, 2]] > 180.0, axis=-1)
    cruise = np.max(step / rig.speeds, axis=-1)
    seconds = np.where(wraps, rig.move_time(axes[..., :-1, :], axes[..., 1:, :]) + capture_s,
                       np.maximum(cruise, capture_s))
    speed = np.where(wraps[..., None], 0.0, step / np.maximum(seconds, 1e-12)[..., None]).max(axis=(-1, -2))
    return capture_s + seconds.sum(axis=-1), speed


def _variants(n: int) -> NDArray:
    """Node orders of a closed slice: every start, both directions, ``(2 n, n)``."""
    k = np.arange(n)
    forward = (k[None, :] + k[:, None]) % n
    return np.concatenate([forward, forward[:, ::-1]])


def _sweeps_then_points(rig: Rig, sweeps: list[NDArray], points: NDArray, capture_s: float,
                        longest_exposure_s: float) -> tuple[float, float, NDArray]:
    """Seconds of ``sweeps`` (each entered where and run the way that is done soonest, greedily)
    then ``points`` (grid positions) point by point in the planner's order; the largest smear;
    the seconds of each sweep itself."""
    from brdfval.capture.planner import order_moves, tour_time

    home = np.array([a.min_deg for a in rig.axes])
    own, first, last, speed = [], [], [], []
    for positions in sweeps:
        axes = _axes(rig, positions)
        ordered = axes[_variants(len(axes))] if len(axes) > 1 else axes[None]
        t, v = sweep_time(rig, ordered, capture_s)
        own.append(t)
        first.append(ordered[:, 0])
        last.append(ordered[:, -1])
        speed.append(v)
    todo = list(range(len(sweeps)))
    position, total, smear = home, 0.0, 0.0
    seconds = np.zeros(len(sweeps))
    while todo:
        costs = [rig.move_time(position, first[s]) + own[s] for s in todo]
        pick = int(np.argmin([c.min() for c in costs]))
        s, v = todo.pop(pick), int(np.argmin(costs[pick]))
        total += float(costs[pick][v])
        seconds[s] = float(own[s][v])
        position, smear = last[s][v], max(smear, float(speed[s][v]) * longest_exposure_s)
    if len(points):
        axes = _axes(rig, points)
        total += tour_time(rig, axes, order_moves(rig, axes, position), position) + len(axes) * capture_s
    return total, smear, seconds


def _distinct(positions: NDArray) -> NDArray:
    _, first = np.unique(reciprocal_sample_id(positions), return_index=True)
    return positions[np.sort(first)]


def sweep_estimate(rig: Rig, pattern: SamplingPattern, capture_s: float,
                   longest_exposure_s: float) -> dict[str, Any]:
    """Measurement time of a pattern's sweeps against the same samples point by point.

    A slice is closed (periodic), so a sweep may start at any of its nodes and run either way:
    the sweeps are taken greedily, each time the one (and the start and direction) that is done
    soonest from where the axes are, the move there included.

    Returns ``{}`` for a pattern without sweeps, else ``sweeps`` (how many), ``swept_samples``
    (distinct reciprocal samples on them), ``sweep_s`` (every slice swept, the pattern's samples
    off the sweeps point by point), ``sweep_points_s`` (all those samples point by point, the
    planner's order), ``sweep_saving`` (``1 - sweep_s / sweep_points_s``), ``sweep_smear_deg``,
    ``sweep_axial_s`` and ``sweep_diagonal_s`` (the sweeps' own time by kind), and
    ``sweep_axial_only_s``: the axial and line slices swept, the diagonal ones' samples point by
    point with the rest (the diagonal sweeps turn the light arm at twice the platform's rate).
    """
    specs = (pattern.parameters or {}).get("sweeps") or []
    sweeps = pattern_sweeps(pattern)
    if not sweeps:
        return {}
    kinds = [str(spec[2]) for spec in specs]
    swept = np.unique(np.concatenate([reciprocal_sample_id(s) for s in sweeps]))
    off = np.asarray(pattern.positions)[~np.isin(pattern.sample_ids, swept)]
    total, smear, own = _sweeps_then_points(rig, sweeps, off, capture_s, longest_exposure_s)
    everything = _distinct(np.concatenate([*sweeps, off]))
    by_points, _, _ = _sweeps_then_points(rig, [], everything, capture_s, longest_exposure_s)
    axial = [s for s, k in zip(sweeps, kinds, strict=True) if k != "diagonal"]
    on_axial = np.concatenate([reciprocal_sample_id(s) for s in axial] or [np.zeros(0, np.int64)])
    rest = everything[~np.isin(reciprocal_sample_id(everything), on_axial)]
    axial_only, _, _ = _sweeps_then_points(rig, axial, rest, capture_s, longest_exposure_s)
    return {"sweeps": len(sweeps), "swept_samples": int(len(swept)), "sweep_s": total,
            "sweep_points_s": by_points, "sweep_saving": 1.0 - total / by_points,
            "sweep_smear_deg": smear,
            "sweep_axial_s": float(sum(t for t, k in zip(own, kinds, strict=True) if k != "diagonal")),
            "sweep_diagonal_s": float(sum(t for t, k in zip(own, kinds, strict=True) if k == "diagonal")),
            "sweep_axial_only_s": axial_only, "sweep_axial_only_saving": 1.0 - axial_only / by_points}


# --- what a run sweeps (`brdfval.capture.run`) ------------------------------------------------


@dataclass(frozen=True)
class SweepNodes:
    """The nodes of one sweep in slice order: grid positions, nominal directions (degrees), the
    quantised axis positions that reach them and which of them are nudged out of the forbidden
    zone (`brdfval.capture.rig.Rig.axis_positions`)."""

    grid: NDArray
    directions: NDArray
    axes: NDArray
    nudged: NDArray


def sweep_nodes(rig: Rig, specs: list[list[Any]]) -> list[SweepNodes]:
    """The nodes of every slice of ``specs`` (``parameters["sweeps"]`` rows)."""
    out = []
    for grid in slice_sweeps(specs) if specs else []:
        directions = np.asarray(grid, dtype=np.float64) * _STEP
        axes, nudged = rig.axis_positions(directions)
        out.append(SweepNodes(np.asarray(grid, dtype=np.int64), directions, rig.quantise(axes), nudged))
    return out


def next_sweep(rig: Rig, candidates: list[NDArray], position: NDArray,
               capture_s: float) -> tuple[int, NDArray]:
    """Which of the sweeps (their axis positions ``(n, 4)``) to run next from ``position``, and its
    node order: the one, the start and the direction done soonest, the move there included (the
    greedy choice of `sweep_estimate`)."""
    best: tuple[float, int, NDArray] | None = None
    for i, axes in enumerate(candidates):
        orders = _variants(len(axes)) if len(axes) > 1 else np.zeros((1, 1), dtype=np.int64)
        ordered = axes[orders]
        t, _ = sweep_time(rig, ordered, capture_s)
        cost = rig.move_time(position, ordered[:, 0]) + t
        v = int(np.argmin(cost))
        if best is None or cost[v] < best[0]:
            best = (float(cost[v]), i, orders[v])
    assert best is not None
    return best[1], best[2]


def sweep_segments(axes: NDArray, nudged: NDArray, order: NDArray,
                   tolerance_deg: float = 1e-3) -> list[NDArray]:
    """``order`` (node indices) cut into the runs one constant-speed movement measures.

    A run's nodes are equally spaced on a straight line of the axes (the same step between each
    pair, within ``tolerance_deg``: quantisation); it is cut where an axis wraps (more than 180
    degrees in a step), where the step changes, and around a nudged node (measured point by point
    off the line). A run of one node is a point measurement.
    """
    order = np.asarray(order, dtype=np.int64)
    runs: list[list[int]] = [[int(order[0])]]
    for prev, cur in zip(order[:-1], order[1:], strict=True):
        step = axes[cur] - axes[prev]
        run = runs[-1]
        ok = not (nudged[cur] or nudged[prev]) and bool(np.all(np.abs(step[[0, 2]]) <= 180.0))
        ok = ok and bool(np.any(np.abs(step) > tolerance_deg))
        if ok and len(run) >= 2:
            ok = bool(np.all(np.abs(step - (axes[run[-1]] - axes[run[-2]])) <= tolerance_deg))
        if ok:
            run.append(int(cur))
        else:
            runs.append([int(cur)])
    return [np.array(r, dtype=np.int64) for r in runs]
