"""`capture run` and `capture resume`: measure a plan (or a live method) into a resumable RUN_DIR.

A run (Section 3 of the paper: HDR captures, calibration, foreshortening compensation,
reciprocity) goes:

1. home the axes; dark frames (light off) and a white reference for every HDR bracket;
2. for each sample: move (readback checked), capture every bracket, append the frames to the
   journal (flushed and fsynced before the next move);
3. white reference and dark frames again; convert (`brdfval.capture.calibration`), enforce
   reciprocity and build the full table (`brdfval.capture.assemble`).

Samples come from a `SampleSource`: `FixedPattern` replays a plan's optimised order; a live method
(for example `brdfval.sampling.measurement.StepSource` around *proposed2*) is asked for its next
grid positions from the values measured so far, and each batch is ordered by the planner from
the current axis position. `resume_capture` reopens the journal, re-homes, takes fresh references
and continues with the samples not yet journaled (a live method is replayed with the values it
was given); the result is computed from the journal alone, so a resumed run gives the same table
as an uninterrupted one when the instrument reads the same.

Slices as sweeps (issue 12). A plan of a method that sweeps slices (*slices*, *proposed1*: the
plan's ``sweeps``) is measured as the method measures: every node of every slice, then the plan's
other samples. The choice rests on Filip & Vavra 2014, Section 7: the slices "can be recorded by
continuous azimuthal movements of light and camera". Where the controller can run an axis at a
speed and acceleration the host chooses (`MotionController.sweep_support`: Zaber firmware 7), each
slice is entered at the node and in the direction done soonest (`brdfval.capture.sweeps.next_sweep`),
the axes move there point to point, and from there one constant-speed movement per axis runs
through its nodes (cut where an axis wraps or a node is nudged, `sweep_segments`), the camera
capturing each node on the fly: the host computes from the trapezoidal profile it commanded when
each node passes, starts the node's HDR brackets so that their window is centred on it, and
journals the node like a point sample with the axis positions computed at the window's middle
(``readback``, ``actual``) and ``sweep``: the slice, the node, ``smear_deg`` (the largest axis
travel during one exposure) and ``window_deg`` (during all of the node's brackets). The end of
each movement is read back and checked. Elsewhere (GRBL, Zaber firmware 6, ``sweeps=False``) the
same nodes are measured point by point in the planner's order; the journal's ``sweeps`` record and
the summary say which and why. Nodes not in the plan (a slices pattern holds the knots of its
slices only) are journaled with ``extra``: the table and values are the plan's samples', as the
offline reconstruction of the pattern uses, and the extra nodes go to ``samples.npz``
(``swept_directions``, ``swept_values``). A resumed run measures the nodes not yet journaled, each
once: the rest of an interrupted sweep as a shorter sweep. Captures on the fly need the camera's
clock to be the one the axes move by: a simulator's camera gives its virtual clock
(``timebase``), anything else the host's (``time.monotonic``).

A run folder has one writer: `run_capture` and `resume_capture` hold its lock
(`brdfval.data.formats._lock`) for the whole run, and a second writer is refused with the
holder's pid. A sample journaled twice all the same (a journal of two writers made before the
lock) counts once (`brdfval.capture.journal.unique_samples`).
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from brdfval.capture.assemble import table_from_bonn, table_from_grid_samples
from brdfval.capture.calibration import UNITS, Calibration
from brdfval.capture.camera import Camera, roi_stats
from brdfval.capture.instrument import InstrumentError
from brdfval.capture.journal import JOURNAL_NAME, Journal, JournalWriteError, unique_samples
from brdfval.capture.light import GrblLaserLight, Light, ZaberLamp
from brdfval.capture.motion import MotionController
from brdfval.capture.planner import (
    CapturePlan,
    grid_directions,
    order_moves,
    read_plan,
    sample_key,
    write_plan,
)
from brdfval.capture.rig import Rig, profile_fraction, travel_time
from brdfval.capture.sweeps import SweepNodes, next_sweep, sweep_nodes, sweep_segments
from brdfval.data.formats import write_brdf
from brdfval.data.formats._atomic import write_bytes_atomic, write_text_atomic
from brdfval.data.formats._lock import LOCK_NAME, folder_lock
from brdfval.data.formats._sniff import ZIP_FILE
from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFFormatError, BRDFPathError, BRDFValError, BRDFValueError

__all__ = [
    "SampleSource",
    "FixedPattern",
    "Instrument",
    "connect",
    "check_run_folder",
    "run_capture",
    "resume_capture",
    "results_from_journal",
    "RunResult",
]


class SampleSource(Protocol):
    """Where the next samples come from.

    ``next_positions(measured)`` gets the BRDF values ``(n, 3)`` of the positions it returned
    last (``None`` on the first call) and returns the next ``(n, 4)`` grid positions, or ``None``
    when done (the interface of `brdfval.sampling.measurement.StepSource`).
    """

    def next_positions(self, measured: NDArray | None) -> NDArray | None: ...


class FixedPattern:
    """A plan's samples, all at once in the plan's (optimised) order."""

    def __init__(self, plan: CapturePlan) -> None:
        self.plan = plan
        self._given = False

    def next_positions(self, measured: NDArray | None = None) -> NDArray | None:
        if self._given:
            return None
        self._given = True
        return self.plan.grid


class RealTime:
    """The host's clock as a run's time base (a camera without its own): monotonic seconds."""

    @staticmethod
    def now() -> float:
        return time.monotonic()

    @staticmethod
    def wait_until(t: float) -> None:
        delay = t - time.monotonic()
        if delay > 0:
            time.sleep(delay)


@dataclass
class Instrument:
    """The connected rig: motion controller, light, camera; ``clock`` (a simulator's virtual clock,
    seconds) goes into the summary when given."""

    motion: MotionController
    light: Light
    camera: Camera
    clock: Callable[[], float] | None = None
    description: dict[str, Any] = field(default_factory=dict)

    def close(self) -> None:
        self.motion.close()
        for part in (self.light, self.camera):
            conn = getattr(part, "conn", None)
            if conn is not None and conn is not getattr(self.motion, "conn", None):
                conn.close()
        close = getattr(self.camera, "close", None)
        if close:
            close()

    def __enter__(self) -> Instrument:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def connect(
    port: str,
    rig: Rig,
    dialect: str = "zaber",
    camera: Camera | None = None,
    light_port: str | None = None,
    timeout: float = 0.5,
    retries: int = 3,
    motion_timeout_s: float = 30.0,
    move_time_factor: float = 2.0,
    reset_wait_s: float = 2.0,
    clock: Callable[[], float] | None = None,
    description: dict[str, Any] | None = None,
) -> Instrument:
    """Connect to a rig: motion (and by default the light) on ``port``, and the given ``camera``.

    ``port`` may be a device path or any pyserial URL. ``reset_wait_s``: GRBL only, how long to
    wait for the welcome message of a board that resets when its port opens
    (`brdfval.capture.grbl.GrblConnection`). ``description`` is added to the run's ``run.json``.
    A port is closed again when the controller is refused.
    """
    from brdfval.capture.grbl import GrblConnection, GrblMotion
    from brdfval.capture.zaber import ZaberConnection, ZaberMotion

    if camera is None:
        raise BRDFValueError("no camera: a run needs a camera (for the simulator: its camera port)")
    if dialect not in ("zaber", "grbl"):
        raise BRDFValueError(f"dialect {dialect!r}: expected 'zaber' or 'grbl'")
    opened: list[Any] = []
    try:
        if dialect == "zaber":
            conn: Any = ZaberConnection(port, timeout=timeout, retries=retries)
            opened.append(conn)
            motion: MotionController = ZaberMotion(
                conn, rig, motion_timeout_s=motion_timeout_s, move_time_factor=move_time_factor
            )
            light_conn = conn
            if light_port is not None:
                light_conn = ZaberConnection(light_port, timeout=timeout, retries=retries)
                opened.append(light_conn)
            light: Light = ZaberLamp(light_conn)
        else:
            conn = GrblConnection(port, timeout=timeout, retries=retries, reset_wait_s=reset_wait_s)
            opened.append(conn)
            grbl = GrblMotion(conn, rig, motion_timeout_s=motion_timeout_s, move_time_factor=move_time_factor)
            motion = grbl
            light_conn = conn
            if light_port is not None:
                light_conn = GrblConnection(
                    light_port, timeout=timeout, retries=retries, reset_wait_s=reset_wait_s
                )
                opened.append(light_conn)
            light = GrblLaserLight(light_conn, s_max=grbl.s_max, s_min=grbl.s_min)
    except BaseException:
        for c in opened:
            c.close()
        raise
    info: dict[str, Any] = {"port": port, "dialect": dialect, "light_port": light_port}
    controller = getattr(motion, "description", None)
    if controller:
        info["controller"] = controller
    info.update(description or {})
    return Instrument(motion, light, camera, clock, info)


@dataclass
class RunResult:
    """What a finished run produced (``table`` None when the run was made with ``assemble=False``)."""

    table: BRDFTable | None
    directions: NDArray
    values: NDArray
    summary: dict[str, Any]
    run_dir: Path


class _Runner:
    """One segment of a run (a start or a resume) on a connected instrument."""

    def __init__(
        self,
        plan: CapturePlan,
        instrument: Instrument,
        journal: Journal,
        progress: bool,
        white_reflectance: float = 0.99,
    ) -> None:
        self.white_reflectance = float(white_reflectance)
        self.plan, self.inst, self.journal, self.progress = plan, instrument, journal, progress
        self.rig = plan.rig
        self.done = {r["key"]: r for r in journal.samples()}
        self.segment = len(journal.of_type("segment"))
        self.t_model = max((r.get("t_model", 0.0) for r in journal.records), default=0.0)
        self.pos = np.array([a.min_deg for a in self.rig.axes])
        self.seq = len(journal.of_type("sample"))
        self.calibration: Calibration | None = None
        self.sweeps = True
        self.timebase: Any = getattr(instrument.camera, "timebase", None) or RealTime()

    # --- instrument steps ------------------------------------------------------------------
    def _move(self, target: NDArray) -> NDArray:
        self.t_model += float(self.rig.move_time(self.pos, target))
        readback = self.inst.motion.move_to(target)
        self.pos = np.asarray(target, dtype=np.float64)
        for message in self.inst.motion.recoveries:
            self.journal.append({"type": "recovery", "message": message, "t_model": self.t_model})
        self.inst.motion.recoveries.clear()
        return readback

    #: Frames averaged per bracket in the dark and white references: their noise is common to every
    #: sample (a bias, not noise), so they are measured longer than a sample.
    reference_frames = 16

    def _timed_frames(self) -> tuple[list, list, list[tuple[float, float]]]:
        """`_frames` of a sample on the fly: also each bracket's start on the time base and exposure."""
        cam = self.inst.camera
        n = len(self.plan.brackets)
        means, sats, times = [None] * n, [None] * n, []
        order = list(range(n))[:: -1 if self.seq % 2 else 1]
        for b in order:
            intensity, exposure = self.plan.brackets[b]
            self.inst.light.set_intensity(intensity)
            cam.set_exposure(exposure)
            times.append((self.timebase.now(), float(exposure)))
            mean, sat = roi_stats(cam.capture(), cam.rois["sample"], cam.full_scale)
            means[b], sats[b] = [float(x) for x in mean], [float(x) for x in sat]
        return means, sats, times

    def _frames(self, roi: str, lit: bool = True, repeats: int = 1) -> tuple[list, list]:
        cam = self.inst.camera
        means, sats = [None] * len(self.plan.brackets), [None] * len(self.plan.brackets)
        order = list(range(len(self.plan.brackets)))
        if self.seq % 2:  # alternate the bracket order: one light change per sample, not two
            order.reverse()
        for b in order:
            intensity, exposure = self.plan.brackets[b]
            if lit:
                self.inst.light.set_intensity(intensity)
            cam.set_exposure(exposure)
            stats = [roi_stats(cam.capture(), cam.rois[roi], cam.full_scale) for _ in range(repeats)]
            means[b] = [float(x) for x in np.mean([m for m, _ in stats], axis=0)]
            sats[b] = [float(x) for x in np.max([s for _, s in stats], axis=0)]
            self.t_model += repeats * (exposure + self.rig.readout_s)
        return means, sats

    def references(self, stage: str) -> None:
        """Dark frames (light off) and the white reference, both at the white geometry, journaled.

        A white standard that reads no brighter than the dark frames stops the run: the light did
        not come on (a GRBL output held off by laser mode, a lamp not connected).
        """
        light = self.inst.light
        target, _ = self.rig.axis_positions([self.plan.white_geometry])
        readback = self._move(self.rig.quantise(target[0]))
        light.off()
        means, sats = self._frames("sample", lit=False, repeats=self.reference_frames)
        dark = np.asarray(means)
        self.journal.append(
            {
                "type": "dark",
                "stage": stage,
                "segment": self.segment,
                "t_model": self.t_model,
                "frames": means,
                "saturated": sats,
            }
        )
        light.on()
        means, sats = self._frames("white", repeats=self.reference_frames)
        lift = float(np.max(np.asarray(means) - dark))
        if lift < 0.01 * self.inst.camera.full_scale:
            raise InstrumentError(
                f"the white standard reads no more light than the dark frames (at most {lift:.4f} of full "
                "scale above them in every bracket): the light did not switch on"
            )
        self.journal.append(
            {
                "type": "white",
                "stage": stage,
                "segment": self.segment,
                "t_model": self.t_model,
                "direction": [float(x) for x in self.rig.directions(readback)[0]],
                "frames": means,
                "saturated": sats,
            }
        )
        self.calibration = None

    def _calibration(self) -> Calibration:
        if self.calibration is None:
            self.calibration = Calibration(
                self.journal.of_type("dark"),
                self.journal.of_type("white"),
                self.plan.brackets,
                self.white_reflectance,
            )
        return self.calibration

    def capture(
        self,
        direction: NDArray,
        grid: NDArray,
        target: NDArray,
        nudged: bool,
        feed: bool,
        fields: dict[str, Any] | None = None,
        on_the_fly: tuple[NDArray, list, list] | None = None,
    ) -> NDArray | None:
        """Measure one sample and journal it: moved to and read back, or (``on_the_fly``: the
        axis positions computed at its capture, its frames) captured during a sweep."""
        if on_the_fly is None:
            readback = self._move(target)
            means, sats = self._frames("sample")
        else:
            readback, means, sats = on_the_fly
        actual = self.rig.directions(readback)[0]
        rec = {
            "type": "sample",
            "seq": self.seq,
            "segment": self.segment,
            "key": sample_key(direction),
            "direction": [float(x) for x in direction],
            "grid": [int(x) for x in grid],
            "target": [float(x) for x in target],
            "readback": [float(x) for x in readback],
            "actual": [float(x) for x in actual],
            "nudged": bool(nudged),
            "t_model": self.t_model,
            "frames": means,
            "saturated": sats,
            **(fields or {}),
        }
        value = None
        if feed:
            value, _ = self._calibration().brdf([means], [sats], [actual], [self.t_model])
            value = value[0]
            rec["fed"] = [float(x) for x in value]
        self.journal.append(rec)
        self.done[rec["key"]] = rec
        self.seq += 1
        return value

    # --- the loop ----------------------------------------------------------------------------
    def run(self, source: SampleSource) -> None:
        inst = self.inst
        self.journal.append(
            {
                "type": "segment",
                "segment": self.segment,
                "t_model": self.t_model,
                "resumed_with": len(self.done),
                "t_wall": time.time(),
            }
        )
        inst.motion.home()
        self.pos = np.array([a.min_deg for a in self.rig.axes])
        self.t_model += 5.0
        self.references("start")
        if isinstance(source, FixedPattern) and self.plan.sweeps:
            self._run_sweep_plan()
        elif isinstance(source, FixedPattern):
            self._run_plan()
        else:
            self._run_live(source)
        self.references("end")
        inst.light.off()
        for message in inst.motion.end_of_run_check():
            self.journal.append({"type": "check", "message": message, "t_model": self.t_model})
        self.journal.append({"type": "end", "t_model": self.t_model, "t_wall": time.time()})

    def _bar(self, total: int | None, initial: int):
        return tqdm(
            total=total,
            initial=initial,
            unit="sample",
            desc="capture",
            disable=not self.progress,
            dynamic_ncols=True,
            smoothing=0.05,
        )

    def _run_plan(self) -> None:
        plan = self.plan
        keys = plan.sample_keys()
        todo = [i for i, k in enumerate(keys) if k not in self.done]
        step = (
            plan.rig.move_time(np.concatenate([[plan.axes[0]], plan.axes[:-1]]), plan.axes) + plan.capture_s
        )
        left = np.cumsum(step[::-1])[::-1]
        with self._bar(plan.count, plan.count - len(todo)) as bar:
            for i in todo:
                self.capture(plan.directions[i], plan.grid[i], plan.axes[i], bool(plan.nudged[i]), feed=False)
                bar.update(1)
                bar.set_postfix_str(f"instrument time left ~{left[i] / 3600:.2f} h", refresh=False)

    # --- slices as sweeps (module docstring) ---------------------------------------------------
    def _run_sweep_plan(self) -> None:
        plan, rig = self.plan, self.rig
        nodes = sweep_nodes(rig, plan.sweeps)
        node_keys = [[sample_key(d) for d in n.directions] for n in nodes]
        plan_keys = set(plan.sample_keys())
        reason = self.inst.motion.sweep_support() if self.sweeps else "sweeps switched off for this run"
        self.journal.append({"type": "sweeps", "segment": self.segment, "t_model": self.t_model,
                             "mode": "point by point" if reason else "sweeps", "reason": reason,
                             "sweeps": len(nodes)})
        every = {k for keys in node_keys for k in keys} | plan_keys
        with self._bar(len(every), len(every & set(self.done))) as bar:
            if reason is None:
                todo = [i for i, keys in enumerate(node_keys) if any(k not in self.done for k in keys)]
                while todo:
                    pick, order = next_sweep(rig, [nodes[i].axes for i in todo], self.pos, plan.capture_s)
                    s = todo.pop(pick)
                    self._sweep(s, nodes[s], node_keys[s], order, plan_keys, bar)
            # the rest point by point in the planner's order: every node not swept, the plan's others
            rest: dict[str, tuple[NDArray, NDArray, NDArray, bool, bool]] = {}
            for n, keys in zip(nodes, node_keys, strict=True):
                for j, k in enumerate(keys):
                    if k not in self.done and k not in rest:
                        rest[k] = (n.directions[j], n.grid[j], n.axes[j], bool(n.nudged[j]),
                                   k not in plan_keys)
            for k, d, g, a, u in zip(plan.sample_keys(), plan.directions, plan.grid, plan.axes, plan.nudged,
                                     strict=True):
                if k not in self.done and k not in rest:
                    rest[k] = (d, g, a, bool(u), False)
            items = list(rest.values())
            if items:
                for o in order_moves(rig, np.array([it[2] for it in items]), self.pos):
                    d, g, a, u, extra = items[o]
                    self.capture(d, g, a, u, feed=False, fields={"extra": True} if extra else None)
                    bar.update(1)

    def _sweep(self, index: int, nodes: SweepNodes, keys: list[str], order: NDArray, plan_keys: set[str],
               bar: Any) -> None:
        """One slice: from its first node not yet measured to its last, in ``order``, as
        constant-speed movements (`sweep_segments`)."""
        left = [i for i, j in enumerate(order) if keys[j] not in self.done]
        if not left:
            return
        for run in sweep_segments(nodes.axes, nodes.nudged, order[left[0]: left[-1] + 1]):
            self._sweep_run(index, nodes, keys, run, plan_keys, bar)

    def _sweep_run(self, index: int, nodes: SweepNodes, keys: list[str], run: NDArray, plan_keys: set[str],
                   bar: Any) -> None:
        rig, motion = self.rig, self.inst.motion

        def fields(j: int, **more: Any) -> dict[str, Any]:
            out: dict[str, Any] = {"sweep": {"index": index, "node": int(j), **more}}
            if keys[j] not in plan_keys:
                out["extra"] = True
            return out

        first = int(run[0])
        todo = [int(j) for j in run[1:] if keys[j] not in self.done]
        if keys[first] not in self.done:  # the movement starts from rest at the first node
            self.capture(nodes.directions[first], nodes.grid[first], nodes.axes[first],
                         bool(nodes.nudged[first]), feed=False,
                         fields=fields(first, smear_deg=0.0, window_deg=0.0))
            bar.update(1)
        elif todo:
            self._move(nodes.axes[first])
        if not todo:
            return
        start, end = nodes.axes[first], nodes.axes[int(run[-1])]
        steps = len(run) - 1
        window = self.plan.capture_s + 0.01 * len(self.plan.brackets)  # brackets and their commands
        dt = max(float(np.max(np.abs(nodes.axes[int(run[1])] - start) / rig.speeds)), window)
        distance = np.abs(end - start)
        moving = [k for k in range(4) if distance[k] > 1e-9]
        speed = distance / (steps * dt)
        ramp = max(speed[k] / rig.accels[k] for k in moving)  # the same ramp time on every axis: in step
        profile: dict[int, tuple[float, float, float]] = {}
        for k in moving:
            t0 = self.timebase.now()
            v, a = motion.start_sweep_axis(k, float(end[k]), float(speed[k]), float(speed[k] / ramp))
            profile[k] = (t0, v, a)

        def where(t: float) -> NDArray:
            p = start.copy()
            for k, (t0, v, a) in profile.items():
                p[k] = start[k] + np.sign(end[k] - start[k]) * distance[k] * profile_fraction(
                    distance[k], v, a, max(t - t0, 0.0))
            return p

        lead = max(moving, key=lambda k: distance[k])
        t0, v, a = profile[lead]
        duration = float(travel_time(distance[lead], v, a))
        clock = np.linspace(0.0, duration, 4097)
        covered = profile_fraction(distance[lead], v, a, clock)
        passes = t0 + np.interp(np.arange(1, steps + 1) / steps, covered, clock)  # when each node passes
        model0 = self.t_model
        for i, j in enumerate(run[1:]):
            j = int(j)
            if keys[j] in self.done:
                continue  # measured before an interruption, or on another slice: passed, not captured
            begin = float(passes[i]) - window / 2
            if self.timebase.now() < begin:
                self.timebase.wait_until(begin)
            means, sats, times = self._timed_frames()
            t_begin, t_end = times[0][0], max(t + e for t, e in times) + rig.readout_s
            middle = where(0.5 * (t_begin + t_end))
            smear = max(float(np.max(np.abs(where(t + e) - where(t)))) for t, e in times)
            spread = float(np.max(np.abs(where(t_end) - where(t_begin))))
            self.t_model = model0 + (t_end - t0)
            self.capture(nodes.directions[j], nodes.grid[j], nodes.axes[j], bool(nodes.nudged[j]), feed=False,
                         fields=fields(j, smear_deg=round(smear, 6), window_deg=round(spread, 6),
                                       speed_deg_s=[round(profile[k][1], 6) if k in profile else 0.0
                                                    for k in range(4)]),
                         on_the_fly=(middle, means, sats))
            bar.update(1)
        motion.finish_sweep(end, duration)
        self.t_model = max(self.t_model, model0 + duration + rig.settle_s)
        self.pos = np.asarray(end, dtype=np.float64)
        for message in motion.recoveries:
            self.journal.append({"type": "recovery", "message": message, "t_model": self.t_model})
        motion.recoveries.clear()

    def _run_live(self, source: SampleSource) -> None:
        measured: NDArray | None = None
        with self._bar(None, len(self.done)) as bar:
            while True:
                positions = source.next_positions(measured)
                if positions is None:
                    return
                grid = np.asarray(positions, dtype=np.int64).reshape(-1, 4)
                dirs = grid_directions(grid)
                keys = [sample_key(d) for d in dirs]
                values = np.zeros((len(grid), 3))
                missing = [j for j, k in enumerate(keys) if k not in self.done]
                seen: set[str] = set()
                for j, k in enumerate(keys):
                    if k in self.done and j not in missing:
                        values[j] = self.done[k].get("fed", [0.0, 0.0, 0.0])
                if missing:
                    sub = [j for j in missing if not (keys[j] in seen or seen.add(keys[j]))]
                    axes, nudged = self.rig.axis_positions(dirs[sub])
                    axes = self.rig.quantise(axes)
                    order = order_moves(self.rig, axes, self.pos)
                    for o in order:
                        j = sub[o]
                        values[j] = self.capture(dirs[j], grid[j], axes[o], bool(nudged[o]), feed=True)
                        bar.update(1)
                    for j in missing:
                        values[j] = self.done[keys[j]]["fed"]
                measured = values


def _white_reflectance(run_dir: Path) -> float:
    meta = json.loads((run_dir / "run.json").read_text())
    return float(meta.get("white_reflectance", 0.99))


def _check_plan_samples(run_dir: Path, plan: CapturePlan, records: list[dict[str, Any]]) -> None:
    """Refuse a journal holding samples its run's plan does not have (a journal of another run).

    A run of a plan (``run.json`` ``source`` "plan") journals only the plan's samples and, marked
    ``extra``, the other nodes of its swept slices; a sample of neither came from another run's
    journal (copied or restored by hand) and would enter the table as if measured here. A live
    method's samples are its own choice, so its runs are not checked.

    Raises
    ------
    BRDFFormatError
        Naming the journal, the first such record's line and how many there are.
    """
    try:
        source = json.loads((run_dir / "run.json").read_text()).get("source")
    except (OSError, ValueError, AttributeError):
        source = None
    if source != "plan":
        return
    keys = set(plan.sample_keys())
    foreign = [(n, r["key"]) for n, r in enumerate(records, start=1)
               if r["type"] == "sample" and not r.get("extra") and r["key"] not in keys]
    if foreign:
        line, key = foreign[0]
        raise BRDFFormatError(
            run_dir / JOURNAL_NAME,
            f"line {line} is a sample at {key} (theta_i, phi_i, theta_v, phi_v) that "
            f"{run_dir / 'plan.json'} does not hold ({len(foreign)} such sample records): a journal of "
            "another run? Nothing was measured or changed; put this run's own journal back",
        )


def results_from_journal(
    run_dir: str | Path, plan: CapturePlan | None = None, assemble: bool = True
) -> tuple[BRDFTable | None, NDArray, NDArray, dict]:
    """The table, directions and BRDF values computed from a run's journal alone.

    ``assemble=False`` skips building the table (``None``), which for sparse plans means a
    reconstruction. The samples are the plan's (or a live method's); the other nodes of swept
    slices (``extra`` records, module docstring) are counted in ``swept_extra_samples``.

    Raises
    ------
    BRDFFormatError
        Naming the journal, when it holds no sample record: nothing was measured yet (a run
        stopped before its first sample, or a journal cut short), so there is no result to give,
        not even an empty one (an empty table would read as a measured material). The message
        says how to continue (`brdfval capture resume`).
    """
    table, directions, values, info, _ = _results(run_dir, plan, assemble)
    return table, directions, values, info


def _results(
    run_dir: str | Path, plan: CapturePlan | None, assemble: bool
) -> tuple[BRDFTable | None, NDArray, NDArray, dict, tuple[NDArray, NDArray]]:
    """`results_from_journal`, and the directions and values of the extra swept nodes."""
    run_dir = Path(run_dir)
    plan = plan or read_plan(run_dir / "plan.json")
    journal = Journal(run_dir / JOURNAL_NAME)
    try:
        records = journal.records
    finally:
        journal.close()
    _check_plan_samples(run_dir, plan, records)
    samples, duplicates = unique_samples(records)
    if not samples:
        raise BRDFFormatError(
            run_dir / JOURNAL_NAME,
            f"holds no sample records ({len(records)} other records): nothing was measured yet, so "
            f"there is no result; continue the run with `brdfval capture resume {run_dir}`",
        )
    samples.sort(key=lambda r: r["seq"])
    if duplicates:
        import warnings

        warnings.warn(f"{run_dir / JOURNAL_NAME}: {duplicates} sample records repeat a sample already "
                      "journaled (two writers?); each sample is counted once", RuntimeWarning, stacklevel=2)
    calib = Calibration(
        [r for r in records if r["type"] == "dark"],
        [r for r in records if r["type"] == "white"],
        plan.brackets,
        _white_reflectance(run_dir),
    )
    every, clipped = calib.brdf(
        [r["frames"] for r in samples],
        [r["saturated"] for r in samples],
        [r["actual"] for r in samples],
        [r["t_model"] for r in samples],
    )
    extra = np.array([bool(r.get("extra")) for r in samples], dtype=bool)
    swept = [r for r in samples if isinstance(r.get("sweep"), dict)]
    extras = (np.array([r["direction"] for r in samples if r.get("extra")], dtype=np.float64).reshape(-1, 4),
              every[extra].reshape(-1, 3))
    samples = [r for r in samples if not r.get("extra")]
    values, clipped = every[~extra], clipped[~extra]
    directions = np.array([r["direction"] for r in samples], dtype=np.float64).reshape(-1, 4)
    grid = np.array([r["grid"] for r in samples], dtype=np.int64).reshape(-1, 4)
    name = f"captured_{plan.source_material or plan.method}"
    table = None
    if assemble and plan.kind == "bonn":
        table = table_from_bonn(directions, values, name=name)
    elif assemble:
        table = table_from_grid_samples(grid, values, name=name)
    if table is not None:
        table.metadata.update(units=UNITS, samples=len(samples), method=plan.method)
    info = {
        "samples": len(samples),
        "saturated_samples": int(clipped.any(axis=1).sum()),
        "nudged_samples": int(sum(r["nudged"] for r in samples)),
        "segments": sum(r["type"] == "segment" for r in records),
        "recoveries": [r["message"] for r in records if r["type"] == "recovery"],
        "checks": [r["message"] for r in records if r["type"] == "check"],
        "instrument_time_s": max((r.get("t_model", 0.0) for r in records), default=0.0),
        "white_references": len(calib.t),
        "duplicate_samples_ignored": duplicates,
        "units": UNITS,
    }
    modes = [r for r in records if r["type"] == "sweeps"]
    if modes:
        info["sweeps"] = {
            "mode": modes[-1].get("mode"),
            "reason": modes[-1].get("reason"),
            "slices": modes[-1].get("sweeps"),
            "nodes_on_the_fly": sum(1 for r in swept if r["sweep"].get("speed_deg_s") is not None),
            "largest_smear_deg": max((float(r["sweep"].get("smear_deg", 0.0)) for r in swept), default=0.0),
        }
        info["swept_extra_samples"] = int(extra.sum())
    return table, directions, values, info, extras


def _write_samples(path: Path, directions: NDArray, values: NDArray,
                   extras: tuple[NDArray, NDArray] | None = None) -> None:
    """``samples.npz`` written atomically (`brdfval.data.formats._atomic`): a run killed while
    writing it leaves the previous file or none, never a torn archive. ``extras``: the swept
    nodes outside the plan (``swept_directions``, ``swept_values``), when there are any."""
    buf = io.BytesIO()
    more = {}
    if extras is not None and len(extras[0]):
        more = {"swept_directions": extras[0], "swept_values": extras[1]}
    np.savez(buf, directions=directions, values=values, **more)
    write_bytes_atomic(path, buf.getvalue(), ZIP_FILE)


def _finish(run_dir: Path, plan: CapturePlan, instrument: Instrument, wall: float) -> RunResult:
    meta = json.loads((run_dir / "run.json").read_text())
    table, directions, values, info, extras = _results(run_dir, plan, assemble=meta.get("assemble", True))
    if table is not None:
        write_brdf(table, run_dir / "table.bin")
    _write_samples(run_dir / "samples.npz", directions, values, extras)
    info.update(wall_s=wall, planned_s=plan.estimate.get("planned_s"))
    readback = instrument.motion.readback()
    info["readback"] = readback
    info["open_loop_axes"] = [name for name, how in readback.items() if "open loop" in how]
    if info["open_loop_axes"]:
        info["readback_note"] = (
            "the readback of " + ", ".join(info["open_loop_axes"]) + " is the controller's own step count "
            "(open loop): steps lost on the way are not seen by it, so the lost-step recovery cannot fire "
            "for these axes; only an encoder (Zaber encoder.pos) measures the position"
        )
    if instrument.clock is not None:
        info["simulator_clock_s"] = instrument.clock()
    write_text_atomic(run_dir / "summary.json", json.dumps(info, indent=2) + "\n")
    return RunResult(table, directions, values, info, run_dir)


def _execute(
    plan: CapturePlan,
    instrument: Instrument,
    run_dir: Path,
    source: SampleSource | None,
    progress: bool,
    white_reflectance: float,
    durable: bool = True,
    sweeps: bool = True,
) -> RunResult:
    journal = Journal(run_dir / JOURNAL_NAME, durable=durable)
    t0 = time.monotonic()
    try:
        runner = _Runner(plan, instrument, journal, progress, white_reflectance)
        runner.sweeps = bool(sweeps)
        try:
            runner.run(source or FixedPattern(plan))
        except (InstrumentError, BRDFValError, KeyboardInterrupt) as exc:
            message = str(exc) or type(exc).__name__
            with contextlib.suppress(JournalWriteError):  # a disk that refused a record refuses this
                journal.append(
                    {
                        "type": "error",
                        "error": type(exc).__name__,
                        "message": message,
                        "t_model": runner.t_model,
                        "t_wall": time.time(),
                    }
                )
            if isinstance(exc, JournalWriteError):
                raise JournalWriteError(exc.path, f"{exc.problem}: make room (or make it writable) "
                                                  f"and continue with `brdfval capture resume {run_dir}`"
                                        ) from exc
            if isinstance(exc, InstrumentError):
                raise type(exc)(
                    f"{message}; the journal in {run_dir} is intact: continue with "
                    f"`brdfval capture resume {run_dir}`"
                ) from exc
            raise
    finally:
        journal.close()
    return _finish(run_dir, plan, instrument, time.monotonic() - t0)


#: What `run_capture` may find in its folder: its lock, and the files of a start that failed early.
_RUN_START_FILES = {LOCK_NAME, "plan.json", "run.json"}


def _check_live_reach(rig: Rig, source: SampleSource | None) -> None:
    """Refuse a live run on a rig that cannot reach every grid direction: a live method may ask
    for any, and a sample out of reach stopped the run at that sample, again at every resume."""
    if source is None or isinstance(source, FixedPattern):
        return
    every = np.stack([g.ravel() for g in np.indices(TABLE_SHAPE[1:])], axis=1)
    try:
        rig.axis_positions(grid_directions(every))
    except BRDFValueError as exc:
        raise BRDFValueError(f"a live method may ask for any grid direction, and rig {rig.name!r} cannot "
                             f"reach them all ({exc}): widen its limits or measure a fixed plan") from exc


def check_run_folder(run_dir: str | Path) -> None:
    """Refuse a ``run_dir`` a new run cannot start in (nothing is created or changed).

    A new run starts in a missing or empty folder, or one holding only what a start that failed
    early left (`_RUN_START_FILES`). `run_capture` checks under the folder's lock; a caller may
    check before taking the lock, so that a refused folder is not given a lock file.

    Raises
    ------
    BRDFValueError
        The folder holds a run journal (continue it with `resume_capture`).
    BRDFPathError
        ``run_dir`` is a file, or holds files not a run's.
    """
    run_dir = Path(run_dir)
    if run_dir.exists() and not run_dir.is_dir():
        raise BRDFPathError(run_dir, "is a file, not a folder: a capture starts in a new or empty folder")
    if not run_dir.exists():
        return
    if (run_dir / JOURNAL_NAME).exists():
        raise BRDFValueError(f"{run_dir} already holds a run journal; use resume_capture / "
                             "`capture resume`")
    foreign = sorted(p.name for p in run_dir.iterdir() if p.name not in _RUN_START_FILES)
    if foreign:
        raise BRDFPathError(run_dir, f"holds {foreign[0]}{' and more' if len(foreign) > 1 else ''}, "
                                     "not a run's: a capture starts in a new or empty folder")


def run_capture(
    plan: CapturePlan,
    instrument: Instrument,
    run_dir: str | Path,
    source: SampleSource | None = None,
    progress: bool = False,
    white_reflectance: float = 0.99,
    plan_path: str | Path | None = None,
    durable: bool = True,
    assemble: bool = True,
    extra: dict[str, Any] | None = None,
    sweeps: bool = True,
) -> RunResult:
    """Run a capture into a new ``run_dir`` (see the module docstring).

    ``durable=False`` skips the per-record fsync (for tests that do not kill the process);
    ``assemble=False`` leaves out the final table (`RunResult.table` is None); ``sweeps=False``
    measures the slices of a plan that has them point by point (a resume keeps the choice).

    Raises an `InstrumentError` subclass on a fault that retries did not cure; the journal is then
    complete up to the last sample and `resume_capture` continues the run.
    """
    run_dir = Path(run_dir)
    if (source is None or isinstance(source, FixedPattern)) and plan.count == 0:
        raise BRDFValueError(f"the plan for {run_dir} has no samples: nothing to capture")
    _check_live_reach(plan.rig, source)
    with folder_lock(run_dir, "brdfval capture run"):
        check_run_folder(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        if plan_path is not None:
            shutil.copyfile(plan_path, run_dir / "plan.json")
        else:
            write_plan(plan, run_dir / "plan.json")
        meta = {
            "plan_digest": plan.digest(),
            "assemble": bool(assemble),
            "white_reflectance": white_reflectance,
            "source": "plan" if source is None or isinstance(source, FixedPattern)
            else type(source).__name__,
            "sweeps": bool(sweeps),
            **instrument.description,
            **(extra or {}),
        }
        write_text_atomic(run_dir / "run.json", json.dumps(meta, indent=2) + "\n")
        return _execute(plan, instrument, run_dir, source, progress, white_reflectance, durable, sweeps)


def resume_capture(
    run_dir: str | Path, instrument: Instrument, source: SampleSource | None = None, progress: bool = False
) -> RunResult:
    """Continue an interrupted run: nothing journaled is measured again, nothing planned is skipped.

    A finished run is not measured again; its result is recomputed from the journal.
    """
    run_dir = Path(run_dir)
    if not (run_dir / JOURNAL_NAME).exists():
        raise BRDFValueError(f"{run_dir} holds no run journal ({JOURNAL_NAME}) to resume")
    with folder_lock(run_dir, "brdfval capture resume"):
        return _resume_locked(run_dir, instrument, source, progress)


def _resume_locked(
    run_dir: Path, instrument: Instrument, source: SampleSource | None, progress: bool
) -> RunResult:
    plan = read_plan(run_dir / "plan.json")
    meta = json.loads((run_dir / "run.json").read_text())
    if meta.get("plan_digest") != plan.digest():
        raise BRDFValueError(f"{run_dir / 'plan.json'} changed since the run started (digest mismatch)")
    journal = Journal(run_dir / JOURNAL_NAME)
    finished = any(r["type"] == "end" for r in journal.records)
    journal.close()
    _check_plan_samples(run_dir, plan, journal.records)  # before anything moves
    _check_live_reach(plan.rig, source)
    if (source is None or isinstance(source, FixedPattern)) and plan.count == 0:
        raise BRDFValueError(f"{run_dir / 'plan.json'} has no samples: nothing to capture")
    if finished:
        return _finish(run_dir, plan, instrument, 0.0)
    return _execute(plan, instrument, run_dir, source, progress, float(meta.get("white_reflectance", 0.99)),
                    sweeps=bool(meta.get("sweeps", True)))
