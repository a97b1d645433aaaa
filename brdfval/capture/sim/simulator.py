"""`GonioSimulator`: a simulated gonioreflectometer on real ptys (Zaber ASCII or GRBL 1.1 motion,
lamp, camera), composed of the package's parts.

The motion controller (`brdfval.capture.sim.zaber` or `brdfval.capture.sim.grbl`) answers on one
pty (the lamp on the same line: Zaber device 2, or GRBL's spindle output), the camera
(`brdfval.capture.sim.camera`) on another; both are served from threads
(`brdfval.capture.sim.transport`). Every exchange advances the virtual clock by its serial
transfer time at the baud rate plus a controller latency, and exposures by their duration plus
readout (`brdfval.capture.sim.kinematics`), so a nine-hour plan runs in seconds and `clock`
reports its true duration. What the camera sees comes from `brdfval.capture.sim.physics`; faults
from `brdfval.capture.sim.faults`.
"""

from __future__ import annotations

import sys
import threading
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np
import serial
from numpy.typing import NDArray

from brdfval.capture.rig import Rig
from brdfval.capture.sim.camera import CameraServer
from brdfval.capture.sim.faults import FaultInjector, Faults
from brdfval.capture.sim.grbl import STOCK_BANNER, GrblEmulator
from brdfval.capture.sim.kinematics import AxesModel, VirtualClock
from brdfval.capture.sim.materials import builtin_material
from brdfval.capture.sim.physics import CameraPhysics
from brdfval.capture.sim.transport import PtyLine
from brdfval.capture.sim.zaber import ZaberEmulator
from brdfval.data.table import BRDFTable
from brdfval.databases.instrument import InstrumentSettings
from brdfval.databases.measure import DEFAULT_SETTINGS
from brdfval.errors import BRDFValueError

if TYPE_CHECKING:  # pragma: no cover
    from brdfval.capture.run import Instrument

__all__ = ["GonioSimulator", "registry", "URL_HANDLERS"]

#: Running simulators by name, for ``sim://NAME`` URLs.
registry: weakref.WeakValueDictionary[str, GonioSimulator] = weakref.WeakValueDictionary()
#: Largest axis travel between the positions a moving exposure is integrated over, degrees.
SMEAR_STEP_DEG = 0.1
#: At most this many positions per exposure.
MAX_SMEAR_POSITIONS = 33
#: The package holding the ``sim://`` pyserial URL handler (`brdfval.capture.sim.protocol_sim`).
URL_HANDLERS = "brdfval.capture.sim"


class GonioSimulator:
    """A simulated goniometer serving ``dialect`` (``"zaber"`` or ``"grbl"``) on a pty.

    Parameters
    ----------
    material
        The specimen (a `BRDFTable`, values taken as BRDF in 1/sr).
    rig
        Axes and arm lengths (the controller's speeds start at the rig's and follow settings).
    dialect
        Motion protocol.
    faults
        Faults to inject.
    seed
        Noise seed.
    drift_per_hour, settings, noise, light_fluctuation, texture_contrast
        Camera and light physics (`brdfval.capture.sim.physics.CameraPhysics`: the virtual
        gonioreflectometer's of `brdfval.databases.instrument`, ``settings``).
    read_noise, full_well, dark_level, dark_current
        Overrides of the camera's values, in electrons (per second for the dark current).
    baudrate, latency_s
        Serial speed and controller latency charged to the virtual clock for every exchange.
    name
        Name for the ``sim://NAME`` URL (default: derived from the pty).
    grbl_axes, grbl_banner, grbl_settings, grbl_startup
        The GRBL build: 4 axes (a 4-axis build of the GRBL 1.1 protocol) or 3 (stock GRBL 1.1h),
        its welcome message, ``$`` setting overrides and the two startup blocks.
    zaber_firmware
        The Zaber firmware version (7 and later take a move's own speed and acceleration, which a
        sweep needs; 6 does not, and a run then measures its slices point by point).
    """

    def __init__(
        self,
        material: BRDFTable | None = None,
        rig: Rig | None = None,
        dialect: str = "zaber",
        faults: Faults | None = None,
        seed: int = 0,
        drift_per_hour: float = 0.01,
        settings: InstrumentSettings = DEFAULT_SETTINGS,
        noise: bool = True,
        light_fluctuation: float | None = None,
        texture_contrast: float | None = None,
        read_noise: float | None = None,
        full_well: float | None = None,
        dark_level: float | None = None,
        dark_current: float | None = None,
        baudrate: int = 115200,
        latency_s: float = 0.002,
        name: str | None = None,
        grbl_axes: int = 4,
        grbl_banner: str = STOCK_BANNER,
        grbl_settings: dict[int, float] | None = None,
        grbl_startup: tuple[str, str] = ("", ""),
        zaber_firmware: float = 7.38,
    ) -> None:
        if dialect not in ("zaber", "grbl"):
            raise BRDFValueError(f"simulator dialect {dialect!r}: expected 'zaber' or 'grbl'")
        self.material = material if material is not None else builtin_material()
        self.rig = rig or Rig.default()
        self.dialect = dialect
        self.seed = int(seed)
        self.baudrate, self.latency_s = int(baudrate), float(latency_s)
        self.clock = VirtualClock()
        self.axes = AxesModel(self.rig, self.clock)
        self.physics = CameraPhysics(
            self.material,
            self.rig,
            seed=seed,
            drift_per_hour=drift_per_hour,
            settings=settings,
            noise=noise,
            light_fluctuation=light_fluctuation,
            texture_contrast=texture_contrast,
            read_noise=read_noise,
            full_well=full_well,
            dark_level=dark_level,
            dark_current=dark_current,
        )
        self.faults = FaultInjector(faults or Faults())
        self.lock = threading.RLock()
        self.emulator: ZaberEmulator | GrblEmulator = (
            ZaberEmulator(self, firmware=zaber_firmware)
            if dialect == "zaber"
            else GrblEmulator(
                self, axes=grbl_axes, banner=grbl_banner, settings=grbl_settings, startup=grbl_startup
            )
        )
        self.connected = True
        #: ``[]`` to record every frame's ``(start, exposure, axes at start, axes at end)`` (tests)
        self.frame_log: list[tuple[float, float, NDArray, NDArray]] | None = None
        self._line: PtyLine | None = None
        self._camera_line: PtyLine | None = None
        self._buf = b""
        self._name = name
        self.port = ""
        self.camera_port = ""

    # --- lifecycle ---------------------------------------------------------------------------------
    def start(self) -> GonioSimulator:
        """Open the pty pairs and start serving; returns self."""
        self._line, self._camera_line = PtyLine(), PtyLine()
        self.port, self.camera_port = self._line.path, self._camera_line.path
        self.name = self._name or self.port.rsplit("/", 1)[-1]
        registry[self.name] = self
        if URL_HANDLERS not in serial.protocol_handler_packages:
            serial.protocol_handler_packages.append(URL_HANDLERS)
        # An in-process client and this server hand the GIL back and forth on every exchange; a
        # short switch interval keeps each exchange near the pty's own latency. Restored by stop().
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, 1e-4))
        camera = CameraServer(self.render_frame, lambda: self.clock.now, self.wait_until)
        camera_buf = [b""]

        def on_camera(data: bytes) -> None:
            camera_buf[0] += data
            while b"\n" in camera_buf[0]:
                raw, camera_buf[0] = camera_buf[0].split(b"\n", 1)
                reply = camera.handle(raw.decode("ascii", errors="replace"))
                self._camera_line.write((reply + "\n").encode("ascii"))

        self._line.serve(self._receive, f"gonio-sim-{self.name}")
        self._camera_line.serve(on_camera, f"gonio-sim-{self.name}-camera")
        return self

    @property
    def url(self) -> str:
        """pyserial URL of the motion port for in-process clients (``sim://NAME``)."""
        return f"sim://{self.name}"

    def stop(self) -> None:
        """Stop serving and close the ptys."""
        for line in (self._line, self._camera_line):
            if line is not None:
                line.close()
        if hasattr(self, "_switch"):
            sys.setswitchinterval(self._switch)
        registry.pop(getattr(self, "name", ""), None)

    def __enter__(self) -> GonioSimulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def disconnect(self) -> None:
        """Drop the motion line (as a pulled cable): the client's next read or write fails."""
        self.connected = False
        if self._line is not None:
            self._line.disconnect()

    def instrument(self, **kwargs: Any) -> Instrument:
        """A run's `brdfval.capture.run.Instrument` on this simulator: its drivers on the motion
        pty, its camera in-process, its clock in the summary (``kwargs`` go to ``connect``)."""
        from brdfval.capture.run import connect
        from brdfval.capture.sim.camera import SimulatedCamera

        kwargs.setdefault("reset_wait_s", 0.0)  # this line has no auto-reset: GRBL is reset at once
        return connect(
            self.url,
            self.rig,
            dialect=self.dialect,
            camera=SimulatedCamera(self),
            clock=lambda: self.clock.now,
            **kwargs,
        )

    # --- counters ----------------------------------------------------------------------------------
    @property
    def commands(self) -> int:
        """Lines received on the motion port."""
        return self.faults.commands

    @property
    def counts(self) -> dict[str, int]:
        """Faults injected, by kind."""
        return self.faults.counts

    # --- serving -----------------------------------------------------------------------------------
    def _receive(self, data: bytes) -> None:
        rt = self.emulator.realtime
        if rt:
            kept = bytearray()
            for b in data:
                byte = bytes([b])
                if byte in rt:
                    with self.lock:
                        reply = self.emulator.on_realtime(byte)
                    self._reply(reply, 1)
                else:
                    kept.append(b)
            data = bytes(kept)
        self._buf += data
        while b"\n" in self._buf and self.connected:
            raw, self._buf = self._buf.split(b"\n", 1)
            line = raw.decode("ascii", errors="replace").strip("\r ")
            if not line and self.dialect == "zaber":
                continue
            with self.lock:
                self.faults.commands += 1
                if self.faults.fires("disconnect"):
                    self.disconnect()
                    return
                reply = self.emulator.on_line(line)
            self._reply(reply, len(raw) + 1)

    def _reply(self, reply: bytes | None, in_bytes: int) -> None:
        with self.lock:
            self.clock.advance(self.latency_s + 10.0 * (in_bytes + len(reply or b"")) / self.baudrate)
            if not reply or self.faults.fires("drop"):
                return
            if self.faults.fires("garble"):
                reply = self.faults.garble(reply)
        if self._line is not None:
            self._line.write(reply)

    # --- camera ------------------------------------------------------------------------------------
    def render_frame(self, exposure: float) -> NDArray:
        """A ``(2, 32, 3)`` frame: row 0 the specimen ROI, row 1 the white tile (full scale 1.0).

        The frame integrates the exposure: while axes move (a sweep) it sees the specimen at
        every position passed during it (`SMEAR_STEP_DEG` apart, `CameraPhysics.frame`), the
        smear a capture on the fly has.
        """
        with self.lock:
            t = self.clock.now
            level = self.emulator.light_level()
            pos = self._exposure_positions(t, exposure)
            if self.frame_log is not None:
                self.frame_log.append((t, float(exposure), self.axes.positions_deg(t),
                                       self.axes.positions_deg(t + exposure)))
            self.clock.advance(exposure + self.rig.readout_s)
            return self.physics.frame(pos, level, exposure, t)

    def _exposure_positions(self, t: float, exposure: float) -> NDArray:
        """Axis positions ``(m, 4)`` at the midpoints of ``m`` equal parts of an exposure from
        ``t``; one row when nothing moves during it."""
        first = self.axes.positions_deg(t)
        travel = float(np.max(np.abs(self.axes.positions_deg(t + exposure) - first)))
        if travel < 1e-9:
            return first[None]
        m = int(min(MAX_SMEAR_POSITIONS, 1 + np.ceil(travel / SMEAR_STEP_DEG)))
        return np.stack([self.axes.positions_deg(t + exposure * (j + 0.5) / m) for j in range(m)])

    def wait_until(self, t: float) -> None:
        """Let virtual time pass until ``t`` (a host that waits; nothing happens meanwhile but
        the axes' motions)."""
        with self.lock:
            self.clock.now = max(self.clock.now, float(t))

    def positions_deg(self) -> NDArray:
        """Where the axes physically are now (degrees)."""
        with self.lock:
            return self.axes.positions_deg()
