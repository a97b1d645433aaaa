"""The simulated camera: its line protocol on a pty, and the two clients a run uses.

Wire protocol (one line each way): ``EXP <seconds>`` -> ``OK``; ``SNAP`` -> ``IMG <h> <w> <base64
little-endian float64 RGB>``; ``TIME`` -> ``T <seconds>`` (the simulator's clock); ``WAIT
<seconds>`` -> ``OK`` once the clock has reached that time (a host that waits for a capture on the
fly in a sweep); anything else -> ``ERR unknown command``. Both clients give a run the simulator's
time (`timebase`): the moment a frame starts is then known on the clock the axes move by.
`SimulatedCamera` reads frames from a simulator in the same process; `RemoteSimCamera` talks to
the camera pty (a run in another process). Both implement `brdfval.capture.camera.Camera`.
"""

from __future__ import annotations

import base64
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import serial
from numpy.typing import NDArray

from brdfval.capture.camera import ROI
from brdfval.capture.instrument import InstrumentDisconnected, LineReader, ReplyTimeout, open_port
from brdfval.capture.sim.physics import DEFAULT_ROIS

__all__ = ["CameraServer", "SimulatedCamera", "RemoteSimCamera", "encode_image", "decode_image"]


def encode_image(image: NDArray) -> str:
    img = np.ascontiguousarray(image, dtype="<f8")
    return f"IMG {img.shape[0]} {img.shape[1]} " + base64.b64encode(img.tobytes()).decode("ascii")


def decode_image(line: str) -> NDArray:
    parts = line.split(" ")
    if len(parts) != 4 or parts[0] != "IMG":
        raise ValueError(f"not an image line: {line[:40]!r}")
    h, w = int(parts[1]), int(parts[2])
    return np.frombuffer(base64.b64decode(parts[3]), dtype="<f8").reshape(h, w, 3).copy()


class CameraServer:
    """The camera end of the wire protocol: ``handle(line) -> reply line`` around ``snap(exposure)``."""

    def __init__(self, snap: Callable[[float], NDArray], now: Callable[[], float] | None = None,
                 wait_until: Callable[[float], None] | None = None) -> None:
        self.snap = snap
        self.now, self.wait_until = now, wait_until
        self.exposure = 0.01

    def handle(self, line: str) -> str:
        parts = line.split()
        if parts == ["TIME"] and self.now is not None:
            return f"T {self.now()!r}"
        if parts[:1] == ["WAIT"] and len(parts) == 2 and self.wait_until is not None:
            try:
                self.wait_until(float(parts[1]))
            except ValueError:
                return "ERR bad time"
            return "OK"
        if parts[:1] == ["EXP"] and len(parts) == 2:
            try:
                self.exposure = float(parts[1])
            except ValueError:
                return "ERR bad exposure"
            return "OK"
        if parts == ["SNAP"]:
            return encode_image(self.snap(self.exposure))
        return "ERR unknown command"


class _SimTime:
    """A simulator's clock as a run's time base: ``now()`` and ``wait_until(t)`` (seconds)."""

    def __init__(self, now: Callable[[], float], wait_until: Callable[[float], None]) -> None:
        self.now, self.wait_until = now, wait_until


class SimulatedCamera:
    """A simulator's camera used in-process (``sim.render_frame``)."""

    def __init__(self, sim: Any) -> None:
        self.sim = sim
        self.full_scale = sim.physics.full_scale
        self.rois = dict(sim.physics.rois)
        self.exposure = 0.01
        self.timebase = _SimTime(lambda: sim.clock.now, sim.wait_until)

    def set_exposure(self, seconds: float) -> None:
        self.exposure = float(seconds)

    def capture(self) -> NDArray:
        return self.sim.render_frame(self.exposure)


class RemoteSimCamera:
    """The simulator's camera over its pty (for a run in another process)."""

    def __init__(
        self,
        port: str | serial.SerialBase,
        timeout: float = 2.0,
        full_scale: float = 1.0,
        rois: dict[str, ROI] | None = None,
    ) -> None:
        self.port = open_port(port, timeout=timeout)
        self.timeout = timeout
        self.full_scale = full_scale
        self.rois = dict(rois or DEFAULT_ROIS)
        self.port.reset_input_buffer()
        self._reader = LineReader(self.port)
        self.timebase = _SimTime(self._time, self._wait_until)

    def _time(self) -> float:
        reply = self._ask("TIME")
        if not reply.startswith("T "):
            raise ReplyTimeout(f"camera: unexpected reply {reply[:40]!r} to TIME")
        return float(reply[2:])

    def _wait_until(self, t: float) -> None:
        reply = self._ask(f"WAIT {float(t)!r}")
        if reply != "OK":
            raise ReplyTimeout(f"camera: unexpected reply {reply[:40]!r} to WAIT")

    def _ask(self, text: str) -> str:
        # whole chunks (LineReader): pyserial's readline reads a frame's ~1,100 bytes one read
        # call each, which made a run over the camera pty 40 times slower than in-process
        try:
            self.port.write((text + "\n").encode("ascii"))
            buf = self._reader.readline(time.monotonic() + self.timeout)
        except (serial.SerialException, OSError) as exc:
            raise InstrumentDisconnected(f"camera port {self.port.port!r} went away: {exc}") from exc
        if not buf.endswith(b"\n"):
            raise ReplyTimeout(f"camera: no reply to {text!r} within {self.timeout} s")
        return buf.decode("ascii").strip()

    def set_exposure(self, seconds: float) -> None:
        reply = self._ask(f"EXP {float(seconds):.9g}")
        if reply != "OK":
            raise ReplyTimeout(f"camera: unexpected reply {reply[:40]!r} to EXP")

    def capture(self) -> NDArray:
        return decode_image(self._ask("SNAP"))

    def close(self) -> None:
        self.port.close()
