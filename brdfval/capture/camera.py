"""Camera interface: exposure, capture, mean over a region of interest (ROI).

A real camera implements `Camera` (``set_exposure``, ``capture`` returning an image scaled to
``full_scale``, and named ``rois``); `roi_stats` gives what the run records per frame: the mean
over the ROI and the fraction of saturated pixels (Section 3: the representative area of the
rectified specimen image is cropped and spatially averaged). Two simulated cameras ship with
the project: `SimulatedCamera` (in the simulator's process) and `RemoteSimCamera` (talking to
the simulator's camera pty with a small line protocol: ``EXP <seconds>`` -> ``OK``, ``SNAP`` ->
``IMG <h> <w> <base64 float64 RGB>``).
"""

from __future__ import annotations

import base64
import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import serial
from numpy.typing import NDArray

from brdfval.capture.instrument import InstrumentDisconnected, ReplyTimeout, open_port

__all__ = ["ROI", "Camera", "roi_stats", "SimulatedCamera", "RemoteSimCamera", "encode_image", "decode_image"]


@dataclass(frozen=True)
class ROI:
    """A rectangle of pixels ``[y0:y1, x0:x1]``."""

    y0: int
    y1: int
    x0: int
    x1: int

    def of(self, image: NDArray) -> NDArray:
        return image[self.y0 : self.y1, self.x0 : self.x1]


class Camera(Protocol):
    """What a run needs from a camera."""

    full_scale: float
    rois: dict[str, ROI]

    def set_exposure(self, seconds: float) -> None: ...

    def capture(self) -> NDArray: ...


def roi_stats(image: NDArray, roi: ROI, full_scale: float) -> tuple[NDArray, NDArray]:
    """Mean RGB ``(3,)`` over the ROI and the fraction ``(3,)`` of its pixels at or above full scale."""
    px = roi.of(np.asarray(image, dtype=np.float64)).reshape(-1, 3)
    return px.mean(axis=0), (px >= full_scale * (1 - 1e-9)).mean(axis=0)


def encode_image(image: NDArray) -> str:
    img = np.ascontiguousarray(image, dtype="<f8")
    return f"IMG {img.shape[0]} {img.shape[1]} " + base64.b64encode(img.tobytes()).decode("ascii")


def decode_image(line: str) -> NDArray:
    parts = line.split(" ")
    if len(parts) != 4 or parts[0] != "IMG":
        raise ValueError(f"not an image line: {line[:40]!r}")
    h, w = int(parts[1]), int(parts[2])
    return np.frombuffer(base64.b64decode(parts[3]), dtype="<f8").reshape(h, w, 3).copy()


class SimulatedCamera:
    """The simulator's camera used in-process (``sim.render_frame``)."""

    def __init__(self, sim: Any) -> None:
        self.sim = sim
        self.full_scale = sim.full_scale
        self.rois = dict(sim.rois)
        self.exposure = 0.01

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
        from brdfval.capture.simulator import DEFAULT_ROIS

        self.port = open_port(port, timeout=timeout)
        self.timeout = timeout
        self.full_scale = full_scale
        self.rois = dict(rois or DEFAULT_ROIS)
        self.port.reset_input_buffer()

    def _ask(self, text: str) -> str:
        try:
            self.port.write((text + "\n").encode("ascii"))
            deadline = time.monotonic() + self.timeout
            buf = b""
            while not buf.endswith(b"\n") and time.monotonic() < deadline:
                buf += self.port.readline()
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
