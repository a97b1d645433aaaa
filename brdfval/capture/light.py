"""Light-source drivers: on/off and intensity, on the motion controller's port or another one.

``ZaberLamp`` is a Zaber-style LED controller on the ASCII daisy chain (``lamp on``, ``lamp off``,
``set lamp.current``); ``GrblLaserLight`` uses a GRBL controller's laser/spindle PWM output
(``M3 S<0..1000>`` on, ``M5`` off). Intensity is a fraction of full power in [0, 1]; the
run's white reference calibrates the absolute scale (Section 3: HDR from combinations of light
intensity and exposure).
"""

from __future__ import annotations

from typing import Protocol

from brdfval.capture.grbl import GrblConnection
from brdfval.capture.instrument import Setting
from brdfval.capture.zaber import ZaberConnection
from brdfval.errors import BRDFValueError

__all__ = ["Light", "ZaberLamp", "GrblLaserLight"]


class Light(Protocol):
    """What a run needs from a light source."""

    def on(self) -> None: ...

    def off(self) -> None: ...

    def set_intensity(self, fraction: float) -> None: ...


def _check(fraction: float) -> float:
    f = float(fraction)
    if not 0.0 <= f <= 1.0:
        raise BRDFValueError(f"light intensity {fraction} is outside [0, 1]")
    return f


class ZaberLamp:
    """Zaber-style LED controller: intensity = ``lamp.current`` / ``max_current``."""

    current = Setting(
        "lamp.current",
        lambda s: float(s.split()[0]),
        lambda v: f"{float(v):.4f}",
        "LED drive current in amperes.",
    )

    def __init__(
        self, conn: ZaberConnection, device: int = 2, axis: int = 1, max_current: float = 1.0
    ) -> None:
        self.conn, self.device, self.axis, self.max_current = conn, device, axis, float(max_current)
        self._intensity: float | None = None
        self._lit: bool | None = None

    def _get_setting(self, name: str) -> str:
        return self.conn.command(self.device, self.axis, f"get {name}").data

    def _set_setting(self, name: str, text: str) -> None:
        self.conn.command(self.device, self.axis, f"set {name} {text}")

    def on(self) -> None:
        if self._lit is not True:
            self.conn.command(self.device, self.axis, "lamp on")
            self._lit = True

    def off(self) -> None:
        if self._lit is not False:
            self.conn.command(self.device, self.axis, "lamp off")
            self._lit = False

    def set_intensity(self, fraction: float) -> None:
        f = _check(fraction)
        if self._intensity != f:
            self.current = f * self.max_current
            self._intensity = f


class GrblLaserLight:
    """Light on a GRBL laser/spindle output: ``M3 S<int(1000 * intensity)>`` / ``M5``."""

    def __init__(self, conn: GrblConnection, s_max: int = 1000) -> None:
        self.conn, self.s_max = conn, int(s_max)
        self._intensity = 1.0
        self._lit: bool | None = None
        self._sent: tuple[bool, float] | None = None

    def _apply(self) -> None:
        state = (bool(self._lit), self._intensity)
        if state == self._sent:
            return
        if self._lit:
            self.conn.send(f"M3 S{int(round(self._intensity * self.s_max))}")
        else:
            self.conn.send("M5")
        self._sent = state

    def on(self) -> None:
        self._lit = True
        self._apply()

    def off(self) -> None:
        self._lit = False
        self._apply()

    def set_intensity(self, fraction: float) -> None:
        self._intensity = _check(fraction)
        if self._lit:
            self._apply()
