"""The simulated goniometer's virtual clock and axis motion.

Time is virtual: every serial exchange and exposure advances `VirtualClock`, moves follow each
axis's trapezoidal profile (`brdfval.capture.rig.travel_time`), and a status poll that finds the
axes busy fast-forwards the clock to the end of the motion (the client is taken to have waited).
`AxesModel` keeps two positions per axis: where the axis physically is (what the camera sees,
and what an encoder reads) and what the controller has counted (the steps it sent). They differ
by the steps a slipping move lost, until the next homing re-references the axis.

Each axis moves on its own: a move started on one axis leaves the others' motions as they are
(a controller runs its axes independently), and keeps the speed and acceleration it started
with (the controller's settings then, or the ones a Zaber firmware 7 ``move abs POS SPEED
ACCEL`` names), so the constant-speed moves of a sweep run in step and a host can compute from
the profile where the axes are at any time (`brdfval.capture.run`, sweeps).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from brdfval.capture.rig import Rig, profile_fraction, travel_time

__all__ = ["VirtualClock", "AxesModel", "profile_fraction"]


class VirtualClock:
    """The simulator's clock (seconds since it started)."""

    def __init__(self) -> None:
        self.now = 0.0

    def advance(self, seconds: float) -> None:
        self.now += max(0.0, float(seconds))


class AxesModel:
    """Four axes on the virtual clock: profiles, settling, stalls, homing and lost steps.

    Parameters
    ----------
    rig
        Axes, limits and settling time; the top speeds and accelerations start at the rig's and
        follow what the controller is told (`speed`, `accel`, degrees per second and per second
        squared).
    clock
        The virtual clock.
    """

    def __init__(self, rig: Rig, clock: VirtualClock) -> None:
        self.rig, self.clock = rig, clock
        n = len(rig.axes)
        self.min_deg = np.array([a.min_deg for a in rig.axes])
        self.range_deg = np.array([a.max_deg - a.min_deg for a in rig.axes])
        self.speed = rig.speeds.copy()
        self.accel = rig.accels.copy()
        self.start_deg = self.min_deg.copy()  # physical motion from ...
        self.target_deg = self.min_deg.copy()  # ... to
        self.t0 = np.zeros(n)
        self.move_speed = self.speed.copy()  # the profile of each axis's current move
        self.move_accel = self.accel.copy()
        self.stalled = np.zeros(n, dtype=bool)
        self.homed = np.zeros(n, dtype=bool)
        self.lost_deg = np.zeros(n)  # physical minus counted position: steps lost since homing

    # --- positions ------------------------------------------------------------------------------
    def positions_deg(self, t: float | None = None) -> NDArray:
        """Where the axes physically are (degrees) at virtual time ``t`` (default: now)."""
        t = self.clock.now if t is None else t
        if not self.stalled.any() and t >= self.end_time():
            return self.target_deg.copy()
        d = np.abs(self.target_deg - self.start_deg)
        f = profile_fraction(d, self.move_speed, self.move_accel, np.maximum(t - self.t0, 0.0))
        f = np.where(self.stalled, np.minimum(f, 0.5), f)
        return self.start_deg + f * (self.target_deg - self.start_deg)

    def counted_deg(self, t: float | None = None) -> NDArray:
        """Where the controller believes the axes are: its step count (open loop)."""
        return self.positions_deg(t) - self.lost_deg

    # --- timing ---------------------------------------------------------------------------------
    def end_time(self) -> float:
        """End of the current motion: each moving axis's profile plus the rig's settling time."""
        d = np.abs(self.target_deg - self.start_deg)
        t = travel_time(d, self.move_speed, self.move_accel)
        return float(np.max(self.t0 + np.where(d > 0, t + self.rig.settle_s, 0.0)))

    def busy(self) -> bool:
        return bool(self.stalled.any()) or self.clock.now < self.end_time() - 1e-12

    def wait_for_poll(self) -> None:
        """A status poll while busy: the client waited; advance to the end of motion (or 50 ms)."""
        if self.stalled.any():
            self.clock.advance(0.05)
        elif self.busy():
            self.clock.now = self.end_time()

    # --- motion -----------------------------------------------------------------------------------
    def start_move(
        self,
        k: int,
        counted_target_deg: float,
        slip_deg: float = 0.0,
        stall: bool = False,
        speed: float | None = None,
        accel: float | None = None,
    ) -> None:
        """Start axis ``k`` towards a counted target; ``slip_deg`` is lost on the way, ``stall``
        blocks the axis half-way; ``speed`` and ``accel`` (deg/s, deg/s^2) for this move only
        (default: the axis's settings). The other axes' motions go on as they were."""
        now = self.clock.now
        pos = self.positions_deg(now)
        self.start_deg[k] = pos[k]
        self.t0[k] = now
        self.move_speed[k] = self.speed[k] if speed is None else float(speed)
        self.move_accel[k] = self.accel[k] if accel is None else float(accel)
        physical = counted_target_deg + self.lost_deg[k] + slip_deg
        lo, hi = self.min_deg[k], self.min_deg[k] + self.range_deg[k]
        self.target_deg[k] = float(np.clip(physical, lo, hi))
        self.lost_deg[k] = self.target_deg[k] - counted_target_deg
        if stall:
            self.stalled[k] = True

    def home(self, home_deg: NDArray | None = None, extra_s: float = 0.5) -> None:
        """Home every axis: travel to the home positions (default the lower limits) and re-reference."""
        home = self.min_deg if home_deg is None else np.asarray(home_deg, dtype=np.float64)
        pos = self.positions_deg()
        self.stalled[:] = False
        dist = np.abs(pos - home)
        self.clock.advance(float(np.max(travel_time(dist, self.speed, self.accel))) + extra_s)
        self.start_deg = home.copy()
        self.target_deg = home.copy()
        self.t0[:] = self.clock.now
        self.move_speed, self.move_accel = self.speed.copy(), self.accel.copy()
        self.lost_deg[:] = 0.0
        self.homed[:] = True

    def halt(self) -> None:
        """Stop where the axes are."""
        pos = self.positions_deg()
        self.start_deg = pos.copy()
        self.target_deg = pos.copy()
        self.stalled[:] = False
