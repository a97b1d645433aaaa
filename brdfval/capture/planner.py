"""`capture plan`: the order of the axis moves that minimises the measurement time.

A plan lists the samples to capture (nominal directions, their grid positions where they are
grid nodes), the axis positions that reach them (`brdfval.capture.rig.Rig.axis_positions`), the
HDR brackets, and an order. The cost of going from one sample to the next is the time of the
simultaneous axis move (each axis's trapezoidal profile, the slowest axis deciding, plus
settling). The order is a nearest-neighbour tour from the home position (candidates from a
k-d tree in time-scaled coordinates), improved by 2-opt on k-nearest-neighbour candidate lists
with vectorised gain evaluation, applying every non-overlapping improving reversal per round.
The estimated duration (moves plus captures) is reported against the naive order (the
pattern's own order). Section 3 of the paper quotes about nine hours for 6,561 directions.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from brdfval.capture.rig import Rig
from brdfval.data.formats._atomic import write_text_atomic
from brdfval.data.formats.pattern import SamplingPattern
from brdfval.data.grid import N_PHI, N_THETA, PHI_STEP_DEG, THETA_STEP_DEG, reciprocal_positions
from brdfval.errors import BRDFFormatError, BRDFValueError
from brdfval.preprocessing.raw import raw_directions

__all__ = [
    "CapturePlan",
    "DEFAULT_BRACKETS",
    "bonn_directions",
    "grid_directions",
    "order_moves",
    "tour_time",
    "make_plan",
    "read_plan",
    "write_plan",
    "PLAN_FORMAT",
    "WHITE_GEOMETRY",
    "sample_key",
]

PLAN_FORMAT = "brdfval-capture-plan"
PLAN_VERSION = 1
#: HDR brackets ``(light intensity, exposure seconds)``: five combinations (Section 3).
DEFAULT_BRACKETS: tuple[tuple[float, float], ...] = (
    (1.0, 0.256),
    (1.0, 0.064),
    (1.0, 0.016),
    (1.0, 0.004),
    (0.25, 0.004),
)
#: Geometry of the white-reference captures (theta_i, phi_i, theta_v, phi_v), degrees.
WHITE_GEOMETRY = (30.0, 180.0, 0.0, 0.0)


def grid_directions(positions: ArrayLike) -> NDArray:
    """Directions ``(n, 4)`` in degrees of grid positions ``(ti, pi, tv, pv)``."""
    p = np.asarray(positions, dtype=np.int64).reshape(-1, 4)
    return p * np.array([THETA_STEP_DEG, PHI_STEP_DEG, THETA_STEP_DEG, PHI_STEP_DEG])


def bonn_directions() -> NDArray:
    """The 81 x 81 = 6,561 raw measurement pairs (SPEC "Raw measurements"), ``(6561, 4)`` degrees.

    Per hemisphere the 81 directions of `brdfval.preprocessing.raw.raw_directions` (elevations
    0..75 with 1, 6, 12, 18, 20, 24 azimuths, evenly spaced from 0). Illumination varies fastest
    (the naive order).
    """
    dirs = np.stack(raw_directions(), axis=1)
    iv, ii = np.meshgrid(np.arange(len(dirs)), np.arange(len(dirs)), indexing="ij")
    return np.concatenate([dirs[ii.ravel()], dirs[iv.ravel()]], axis=1)


def tour_time(rig: Rig, positions: NDArray, order: NDArray, start: NDArray | None = None) -> float:
    """Total move time visiting ``positions[order]`` from ``start`` (default: home, the lower limits)."""
    start = np.array([a.min_deg for a in rig.axes]) if start is None else np.asarray(start, dtype=float)
    path = np.concatenate([start[None], positions[order]])
    return float(rig.move_time(path[:-1], path[1:]).sum())


def _nearest_neighbour(rig: Rig, pos: NDArray, start: NDArray) -> NDArray:
    n = len(pos)
    scaled = pos / rig.speeds  # Chebyshev distance ~ move time at top speed
    tree = cKDTree(scaled)
    visited = np.zeros(n, dtype=bool)
    order = np.empty(n, dtype=np.int64)
    cur = start
    k0 = min(16, n)
    for step in range(n):
        k = k0
        while True:
            _, idx = tree.query(cur / rig.speeds, k=k, p=np.inf)
            idx = np.atleast_1d(idx)
            cand = idx[~visited[idx]]
            if len(cand) or k >= n:
                break
            k = min(4 * k, n)
        if not len(cand):  # every tree candidate visited: full scan of the rest
            cand = np.flatnonzero(~visited)
        costs = rig.move_time(cur, pos[cand])
        best = int(cand[int(np.argmin(costs))])
        order[step] = best
        visited[best] = True
        cur = pos[best]
    return order


def _two_opt(
    rig: Rig,
    pos: NDArray,
    order: NDArray,
    start: NDArray,
    k: int = 8,
    rounds: int = 400,
    max_seconds: float = 30.0,
) -> NDArray:
    """2-opt on an open path with a fixed start node, neighbour-list candidates, vectorised gains."""
    pts = np.concatenate([start[None], pos])  # node 0 = start
    tour = np.concatenate([[0], order + 1])
    n = len(tour)
    if n < 4:
        return order
    _, nbr = cKDTree(pts / rig.speeds).query(pts / rig.speeds, k=min(k + 1, n), p=np.inf)
    nbr = nbr[:, 1:]
    deadline = time.monotonic() + max_seconds
    for _ in range(rounds):
        if time.monotonic() > deadline:
            break
        where = np.empty(n, dtype=np.int64)
        where[tour] = np.arange(n)
        a = np.repeat(np.arange(n), nbr.shape[1])  # node ids
        b = nbr.ravel()
        i, j = where[a], where[b]
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        ok = (hi - lo >= 2) & (i < j)
        lo, hi = lo[ok], hi[ok]
        # reverse tour[lo+1 .. hi]: edges (lo, lo+1), (hi, hi+1) -> (lo, hi), (lo+1, hi+1)
        edge = np.append(rig.move_time(pts[tour[:-1]], pts[tour[1:]]), 0.0)  # edge[i]: tour[i] -> tour[i+1]
        t_lo, t_lo1, t_hi = tour[lo], tour[lo + 1], tour[hi]
        has_next = hi + 1 < n
        t_hi1 = tour[np.minimum(hi + 1, n - 1)]
        old = edge[lo] + edge[hi]
        new = rig.move_time(np.concatenate([pts[t_lo], pts[t_lo1]]), np.concatenate([pts[t_hi], pts[t_hi1]]))
        new = new[: len(lo)] + np.where(has_next, new[len(lo) :], 0.0)
        gain = old - new
        good = gain > 1e-9
        if not good.any():
            break
        lo, hi, gain = lo[good], hi[good], gain[good]
        top = min(len(gain), 256)
        best = np.argpartition(-gain, top - 1)[:top]
        by_gain = best[np.argsort(-gain[best], kind="stable")]
        taken = np.zeros(n + 1, dtype=bool)
        applied = 0
        for m in by_gain:  # non-overlapping reversals, best first
            s, e = int(lo[m]), int(hi[m])
            if taken[s : e + 2].any():
                continue
            taken[s : e + 2] = True
            tour[s + 1 : e + 1] = tour[s + 1 : e + 1][::-1].copy()
            applied += 1
        if not applied:
            break
    return tour[1:] - 1


def order_moves(
    rig: Rig, positions: ArrayLike, start: ArrayLike | None = None, improve: bool = True
) -> NDArray:
    """Visiting order of axis positions ``(n, 4)`` minimising the total move time (NN + 2-opt)."""
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 4)
    if len(pos) == 0:
        return np.zeros(0, dtype=np.int64)
    start = np.array([a.min_deg for a in rig.axes]) if start is None else np.asarray(start, dtype=float)
    order = _nearest_neighbour(rig, pos, start)
    if improve:
        order = _two_opt(rig, pos, order, start)
    return order


@dataclass
class CapturePlan:
    """What a run captures and in which order.

    Attributes
    ----------
    directions
        ``(n, 4)`` nominal ``(theta_i, phi_i, theta_v, phi_v)`` in degrees, in capture order.
    grid
        ``(n, 4)`` grid positions of those directions (-1 rows where a direction is no grid node).
    axes
        ``(n, 4)`` axis targets (degrees); ``nudged`` marks forbidden-zone pairs.
    brackets
        HDR brackets ``(intensity, exposure)``.
    kind
        ``"pattern"``, ``"full"`` (all 29,161 reciprocal grid samples) or ``"bonn"`` (81 x 81).
    sweeps
        The slices the pattern's method sweeps (``parameters["sweeps"]`` rows ``[ti, tv, kind,
        offset]``, `brdfval.sampling.slices.slice_sweeps`), empty for other patterns; a run
        measures every node of them as continuous movements where the rig allows it
        (`brdfval.capture.run`). Written to the plan file only when there are any, so a plan
        without keeps its digest.
    """

    directions: NDArray
    grid: NDArray
    axes: NDArray
    nudged: NDArray
    rig: Rig
    brackets: tuple[tuple[float, float], ...] = DEFAULT_BRACKETS
    kind: str = "pattern"
    method: str = "unknown"
    source_material: str | None = None
    white_geometry: tuple[float, ...] = WHITE_GEOMETRY
    estimate: dict[str, float] = field(default_factory=dict)
    sweeps: list[list[Any]] = field(default_factory=list)

    @property
    def count(self) -> int:
        return int(len(self.directions))

    @property
    def capture_s(self) -> float:
        """Time of one sample's HDR captures (exposures plus readouts)."""
        return float(sum(e + self.rig.readout_s for _, e in self.brackets))

    @property
    def on_grid(self) -> bool:
        return bool(np.all(self.grid >= 0))

    def digest(self) -> str:
        """SHA-256 of the plan's samples and settings (a resumed run checks it)."""
        doc = self.to_json()
        doc.pop("estimate", None)
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()

    def sample_keys(self) -> list[str]:
        return [sample_key(d) for d in self.directions]

    def to_json(self) -> dict[str, Any]:
        extra = {"sweeps": [list(x) for x in self.sweeps]} if self.sweeps else {}
        return {
            **extra,
            "format": PLAN_FORMAT,
            "version": PLAN_VERSION,
            "kind": self.kind,
            "method": self.method,
            "source_material": self.source_material,
            "count": self.count,
            "rig": self.rig.to_dict(),
            "brackets": [list(b) for b in self.brackets],
            "white_geometry": list(self.white_geometry),
            "estimate": self.estimate,
            "samples": [
                {
                    "direction": [round(float(x), 6) for x in d],
                    "grid": [int(x) for x in g],
                    "axes": [round(float(x), 6) for x in a],
                    "nudged": bool(u),
                }
                for d, g, a, u in zip(self.directions, self.grid, self.axes, self.nudged, strict=True)
            ],
        }


def sample_key(direction: ArrayLike) -> str:
    """Identity of a sample: its nominal direction at 0.001 degree."""
    return ",".join(f"{float(x):.3f}" for x in np.asarray(direction, dtype=float))


def make_plan(
    rig: Rig,
    pattern: SamplingPattern | None = None,
    kind: str = "pattern",
    brackets: tuple[tuple[float, float], ...] = DEFAULT_BRACKETS,
    optimise: bool = True,
) -> CapturePlan:
    """Plan a capture of a pattern's positions, the full grid (``kind="full"``) or the 81 x 81 set.

    The estimate records ``planned_s``, ``naive_s`` (the pattern's order), their move-only parts
    and the capture time per sample; for a pattern whose method sweeps slices (``parameters
    ["sweeps"]``), also the sweeps' time against the same samples point by point
    (`brdfval.capture.sweeps.sweep_estimate`).
    """
    if kind == "pattern":
        if pattern is None:
            raise BRDFValueError("a pattern plan needs a sampling pattern")
        if pattern.count == 0:
            raise BRDFValueError(f"sampling pattern ({pattern.method}) has no samples: nothing to plan")
        grid = np.asarray(pattern.positions, dtype=np.int64)
        dirs = grid_directions(grid)
        method, source = pattern.method, pattern.source_material
    elif kind == "full":
        grid = reciprocal_positions()
        dirs = grid_directions(grid)
        method, source = "full", None
    elif kind == "bonn":
        dirs = bonn_directions()
        steps = dirs / np.array([THETA_STEP_DEG, PHI_STEP_DEG, THETA_STEP_DEG, PHI_STEP_DEG])
        node = np.all(np.abs(steps - np.rint(steps)) < 1e-9, axis=1)
        grid = np.where(node[:, None], np.rint(steps).astype(np.int64) % [6, 48, 6, 48], -1)
        method, source = "bonn81", None
    else:
        raise BRDFValueError(f"plan kind {kind!r}: expected 'pattern', 'full' or 'bonn'")
    axes, nudged = rig.axis_positions(dirs)
    axes = rig.quantise(axes)
    start = np.array([a.min_deg for a in rig.axes])
    naive_moves = tour_time(rig, axes, np.arange(len(axes)), start)
    order = order_moves(rig, axes, start) if optimise else np.arange(len(axes))
    planned_moves = tour_time(rig, axes, order, start)
    plan = CapturePlan(
        dirs[order], grid[order], axes[order], nudged[order], rig, tuple(brackets), kind, method, source
    )
    captures = plan.count * plan.capture_s
    plan.estimate = {
        "planned_s": planned_moves + captures,
        "naive_s": naive_moves + captures,
        "planned_moves_s": planned_moves,
        "naive_moves_s": naive_moves,
        "capture_per_sample_s": plan.capture_s,
        "nudged": int(nudged.sum()),
    }
    if pattern is not None and kind == "pattern":  # a method's slices as continuous sweeps
        from brdfval.capture.sweeps import sweep_estimate

        specs = (pattern.parameters or {}).get("sweeps") or []
        plan.sweeps = [[int(a), int(b), str(k), int(o)] for a, b, k, o in specs]

        plan.estimate.update(sweep_estimate(rig, pattern, plan.capture_s, max(e for _, e in plan.brackets)))
    return plan


def write_plan(plan: CapturePlan, path: str | os.PathLike[str]) -> Path:
    """Write a plan as JSON, atomically (one sample per line)."""
    doc = plan.to_json()
    samples = doc.pop("samples")
    head = json.dumps(doc, indent=1)[:-2]
    body = ",\n".join("  " + json.dumps(s) for s in samples)
    return write_text_atomic(path, head + ',\n "samples": [\n' + body + "\n ]\n}\n")


def read_plan(path: str | os.PathLike[str]) -> CapturePlan:
    """Read a plan file (errors name the file and the fault)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BRDFFormatError(path, f"cannot be read ({exc.strerror or exc})") from exc
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise BRDFFormatError(path, f"is not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != PLAN_FORMAT:
        raise BRDFFormatError(path, f'is not a capture plan (no "format": "{PLAN_FORMAT}")')
    if doc.get("version") != PLAN_VERSION:
        raise BRDFFormatError(
            path, f"has plan version {doc.get('version')!r}; this reader knows {PLAN_VERSION}"
        )
    try:
        s = doc["samples"]
        rig = Rig.from_dict(doc["rig"])
        plan = CapturePlan(
            np.array([x["direction"] for x in s], dtype=float).reshape(-1, 4),
            np.array([x["grid"] for x in s], dtype=np.int64).reshape(-1, 4),
            np.array([x["axes"] for x in s], dtype=float).reshape(-1, 4),
            np.array([x["nudged"] for x in s], dtype=bool),
            rig,
            tuple(tuple(float(v) for v in b) for b in doc["brackets"]),
            doc["kind"],
            doc.get("method", "?"),
            doc.get("source_material"),
            tuple(doc["white_geometry"]),
            dict(doc.get("estimate") or {}),
        )
    except (KeyError, TypeError, ValueError, OverflowError, BRDFValueError) as exc:
        raise BRDFFormatError(path, f"is not a valid capture plan ({exc})") from exc
    if doc.get("count") != plan.count:
        raise BRDFFormatError(path, f"says count {doc.get('count')} but lists {plan.count} samples")
    problem = _grid_problem(plan.grid)
    if problem:
        raise BRDFFormatError(path, problem)
    if "sweeps" in doc:
        plan.sweeps = _read_sweeps(path, doc["sweeps"])
    return plan


_SWEEP_KINDS = ("axial", "diagonal", "line", "point")


def _read_sweeps(path: Path, rows: Any) -> list[list[Any]]:
    """A plan's ``sweeps`` rows checked: ``[ti, tv, kind, offset]``, elevations and offset on the grid."""
    if not isinstance(rows, list):
        raise BRDFFormatError(path, f"has sweeps {type(rows).__name__}, not a list of slices")
    out = []
    for n, row in enumerate(rows):
        ok = (isinstance(row, list) and len(row) == 4 and row[2] in _SWEEP_KINDS
              and all(isinstance(x, int) and not isinstance(x, bool) for x in (row[0], row[1], row[3])))
        if ok:
            ok = 0 <= row[0] < N_THETA and 0 <= row[1] < N_THETA and 0 <= row[3] < N_PHI
        if not ok:
            raise BRDFFormatError(path, f"sweep {n} is {row!r}, not [theta_i index, theta_v index, kind "
                                        f"({', '.join(_SWEEP_KINDS)}), azimuth offset] on the grid")
        out.append(list(row))
    return out


def _grid_problem(grid: NDArray) -> str | None:
    """What is wrong with a plan's grid positions ``(n, 4)``, or None.

    A row is ``(theta_i, phi_i, theta_v, phi_v)`` indices of the UTIA grid, elevations in
    ``[0, N_THETA)`` and azimuths in ``[0, N_PHI)``, or all ``-1`` (a direction that is no grid
    node, as in the 81 x 81 plans); a row out of range would be assembled into the wrong cell
    of the table (numpy indexing wraps negative indices) or crash the assembly.
    """
    if not len(grid):
        return None
    limits = np.array([N_THETA, N_PHI, N_THETA, N_PHI])
    off_grid = np.all(grid == -1, axis=1)
    bad = ~off_grid[:, None] & ((grid < 0) | (grid >= limits))
    if not bad.any():
        return None
    row, col = np.argwhere(bad)[0]
    names = ("theta_i", "phi_i", "theta_v", "phi_v")
    kind = "elevation" if col in (0, 2) else "azimuth"
    return (f"sample {int(row)} has grid {[int(x) for x in grid[row]]}: its {names[col]} ({kind}) index "
            f"{int(grid[row, col])} is outside [0, {int(limits[col]) - 1}] ({int(bad.any(axis=1).sum())} "
            "sample(s) out of range)")
