"""Motion-controller logic shared by the dialects: homing, limits, waiting, readback, recovery.

A concrete driver (`brdfval.capture.zaber`, `brdfval.capture.grbl`) supplies four primitives;
`MotionController.move_to` adds what a measurement needs (Section 3: positioning accuracy
0.03 deg): refusing absolute moves before homing, software limits in degrees (checked before
anything is sent), waiting for idle with a timeout, readback checked against the target within
the rig's accuracy, and one recovery from lost steps (re-home, move again) before giving up. The
recovery can only fire where the readback measures the position (an encoder); an open-loop
controller reports the steps it sent (`MotionController.readback` says which).

Sweeps (Filip & Vavra 2014, Section 7: slices "can be recorded by continuous azimuthal movements
of light and camera"): a dialect that can run an axis at a speed and acceleration of the host's
choosing, so that the host can time captures on the fly from the motion profile
(`brdfval.capture.rig.profile_fraction`), says so in `MotionController.sweep_support` and
implements `MotionController.start_sweep_axis`; the others measure slices point by point, for the
reason `sweep_support` gives.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from brdfval.capture.instrument import InstrumentError, MotionTimeout, ReadbackError
from brdfval.capture.rig import Rig

__all__ = ["MotionController"]


class MotionController(ABC):
    """A four-axis controller positioning the rig's axes (degrees, in the rig's axis order).

    Parameters
    ----------
    rig
        Axes, limits, accuracy and motion profiles.
    motion_timeout_s
        Wall-clock seconds a move may take beyond its modelled duration before `MotionTimeout`.
    poll_s
        Longest pause between status polls (polling starts at once and backs off to this).
    move_time_factor
        A move may last ``motion_timeout_s + move_time_factor * modelled duration`` of wall-clock
        time (0 for a simulator on a virtual clock).
    """

    def __init__(
        self, rig: Rig, motion_timeout_s: float = 30.0, poll_s: float = 0.05, move_time_factor: float = 2.0
    ) -> None:
        self.rig = rig
        self.move_time_factor = float(move_time_factor)
        self.motion_timeout_s = float(motion_timeout_s)
        self.poll_s = float(poll_s)
        self.homed = False
        self.recoveries: list[str] = []
        self._last: NDArray | None = None
        self._target: NDArray | None = None  # of the move under way, for a timeout's message

    # --- primitives a dialect provides --------------------------------------------------------
    @abstractmethod
    def _start_home(self) -> None:
        """Start homing every axis."""

    @abstractmethod
    def _start_moves(self, axes: list[int], targets_deg: NDArray) -> None:
        """Start absolute moves of the listed axes (indices into the rig's axes)."""

    @abstractmethod
    def _poll(self) -> tuple[bool, NDArray]:
        """One status exchange: (any axis moving, positions of all axes in degrees); raises on alarms."""

    def _read_positions(self) -> NDArray:
        """Current positions of all axes in degrees."""
        return self._poll()[1]

    def readback(self) -> dict[str, str]:
        """How each axis's position is read back (an open-loop count cannot show lost steps)."""
        return {a.name: "controller step count, open loop" for a in self.rig.axes}

    def end_of_run_check(self) -> list[str]:
        """Checks for lost steps a dialect can make at the end of a run; what they found."""
        return []

    # --- sweeps (optional for a dialect) -------------------------------------------------------
    def sweep_support(self) -> str | None:
        """None when this controller can run sweeps (`start_sweep_axis`), else why it cannot."""
        return f"{type(self).__name__} cannot move an axis at a speed and acceleration of the host's choosing"

    def start_sweep_axis(self, k: int, target_deg: float, speed: float, accel: float) -> tuple[float, float]:
        """Start axis ``k`` towards ``target_deg`` at top speed ``speed`` [deg/s] and acceleration
        ``accel`` [deg/s^2] (trapezoidal profile) without waiting; returns the speed and
        acceleration the controller was given (rounded to its units), which the host times its
        captures by. Only where `sweep_support` is None."""
        raise InstrumentError(self.sweep_support() or "sweeps not implemented")

    def finish_sweep(self, target_deg: ArrayLike, expected_s: float) -> NDArray:
        """Wait for the end of a sweep and return the readback; the next `move_to` starts from it.

        A readback off ``target_deg`` by more than the rig's accuracy is recorded in `recoveries`
        (the next `move_to` re-homes when it still is)."""
        target = self.rig.quantise(np.asarray(target_deg, dtype=np.float64).reshape(4))
        self._target = target
        readback = self.wait_idle(self.motion_timeout_s + self.move_time_factor * expected_s)
        err = np.abs(readback - target)
        if np.any(err > self.rig.accuracy_deg):
            worst = int(np.argmax(err))
            self.recoveries.append(
                f"sweep ended with axis {self.rig.axes[worst].name!r} at {readback[worst]:.4f} deg for "
                f"{target[worst]:.4f} deg (off by {err[worst]:.4f} deg)"
            )
        self._last = readback
        return readback

    def stop(self) -> None:  # noqa: B027 - optional for a dialect
        """Stop all motion (best effort)."""

    def close(self) -> None:  # noqa: B027
        """Release the port."""

    # --- public operations --------------------------------------------------------------------
    def wait_idle(self, timeout_s: float) -> NDArray:
        """Poll until no axis moves and return the positions; `MotionTimeout` after ``timeout_s`` s."""
        deadline = time.monotonic() + timeout_s
        pause = 0.0
        while True:
            busy, positions = self._poll()
            if not busy:
                return positions
            if time.monotonic() > deadline:
                self.stop()
                raise MotionTimeout(
                    f"axes still busy {timeout_s:.1f} s after the move started (stalled or blocked axis"
                    f"{self._short_of_target(positions)}); motion stopped"
                )
            if pause:
                time.sleep(pause)
            pause = min(self.poll_s, max(2 * pause, 0.001))

    def _short_of_target(self, positions: NDArray) -> str:
        """``": 'name' at x deg for y"`` for the axes a timed-out move left short of its target."""
        if self._target is None:
            return ""
        off = np.abs(positions - self._target) > self.rig.accuracy_deg
        short = [f"{a.name!r} at {positions[k]:.3f} deg for {self._target[k]:.3f}"
                 for k, a in enumerate(self.rig.axes) if off[k]]
        return ": " + ", ".join(short) if short else ""

    def home(self) -> None:
        """Home all axes (required before absolute moves) and wait for the end of it."""
        self.homed = False  # until the homing ends: a controller reports "no reference" meanwhile
        self._target = None
        self._start_home()
        self._last = self.wait_idle(
            self.motion_timeout_s + self.move_time_factor * 400.0 / min(a.max_speed for a in self.rig.axes)
        )
        self.homed = True

    def positions(self) -> NDArray:
        """Current axis positions (degrees), read back from the controller."""
        return self._read_positions()

    def move_to(self, target_deg: ArrayLike) -> NDArray:
        """Move to absolute axis positions and return the checked readback.

        Axes already at their target are not commanded. A readback off by more than the rig's
        accuracy is read again (a reply corrupted on the line), and a miss both readings show
        (lost steps) is recovered once by re-homing and moving again; a second miss raises
        `ReadbackError`.
        """
        if not self.homed:
            raise InstrumentError("absolute move requested before homing; call home() first")
        target = np.asarray(target_deg, dtype=np.float64).reshape(4)
        for k, axis in enumerate(self.rig.axes):
            axis.check(target[k])
        for attempt in range(2):
            current = self._last if self._last is not None else self._read_positions()
            moving = [k for k in range(4) if abs(current[k] - target[k]) > 1e-9]
            if moving:
                self._target = self.rig.quantise(target)
                self._start_moves(moving, target[moving])
                expected = float(self.rig.move_time(current, target))
                readback = self.wait_idle(self.motion_timeout_s + self.move_time_factor * expected)
            else:
                readback = self._read_positions()
            err = np.abs(readback - self.rig.quantise(target))
            if np.any(err > self.rig.accuracy_deg):
                # read once more before it counts as a miss: a reply corrupted on the line reads as
                # a wrong position where replies carry no checksum (GRBL's status reports), and a
                # re-home for it costs minutes; steps really lost read the same again
                readback = self._read_positions()
                err = np.abs(readback - self.rig.quantise(target))
            if np.all(err <= self.rig.accuracy_deg):
                self._last = readback
                return readback
            worst = int(np.argmax(err))
            message = (
                f"axis {self.rig.axes[worst].name!r} read back {readback[worst]:.4f} deg for target "
                f"{target[worst]:.4f} deg (off by {err[worst]:.4f} > accuracy {self.rig.accuracy_deg} deg)"
            )
            if attempt == 0:
                self.recoveries.append("lost steps: " + message + "; re-homed and moved again")
                self.home()
                continue
            raise ReadbackError(message + " after re-homing")
        raise AssertionError("unreachable")
