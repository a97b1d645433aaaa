"""A simulated gonioreflectometer on real ptys: Zaber ASCII or GRBL 1.1 motion, lamp, camera.

`GonioSimulator` opens a pty pair for the motion controller (the lamp answers on the same line:
Zaber device 2, or GRBL's ``M3``/``M5``) and one for the camera, and serves them from a thread.
Time is virtual: every exchange advances the clock by its serial transfer time at the baud rate
plus a controller latency, moves follow each axis's trapezoidal profile (top speed and
acceleration set over the protocol), exposures take their duration plus readout, and a status
poll that finds the axes busy fast-forwards the clock to the end of the motion (the client is
taken to have waited). A nine-hour plan thus runs in seconds and `clock` reports its true
duration.

The camera sees a chosen material (a UTIA table, Section 3) through the rig's kinematics: the
sample ROI encloses the specimen, so its mean is ``gain * intensity * drift(t) * cos(theta_i) /
d_light^2 * BRDF * cos(theta_v) * exposure`` (irradiance and view foreshortening), plus a dark
level, dark current, shot and read noise, clipping at full scale, and a slow linear light drift;
a white Lambertian tile (reflectance 0.99) beside the specimen fills the second ROI. Noise is
seeded by the axis steps, exposure and light state, so a sample measured twice (for example
after a resume) reads the same. Faults (`Faults`) can be injected at random or at given
command counts: timeouts (a stalled axis), dropped or garbled replies, rejections, lost steps,
and a disconnect.
"""

from __future__ import annotations

import contextlib
import os
import pty
import select
import sys
import threading
import tty
import weakref
import zlib
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from brdfval.capture.camera import ROI, encode_image
from brdfval.capture.rig import Rig, separation_deg, travel_time
from brdfval.capture.zaber import ACCEL_SCALE, MAXSPEED_SCALE, zaber_checksum
from brdfval.data.lookup import evaluate
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError

__all__ = [
    "GonioSimulator",
    "Faults",
    "VirtualClock",
    "DEFAULT_ROIS",
    "builtin_material",
    "registry",
    "WHITE_REFLECTANCE",
    "FAULT_KINDS",
]

#: Reflectance of the simulated white standard (Lambertian: BRDF = 0.99 / pi per steradian).
WHITE_REFLECTANCE = 0.99
_NPIX = 32
DEFAULT_ROIS = {"sample": ROI(0, 1, 0, _NPIX), "white": ROI(1, 2, 0, _NPIX)}
FAULT_KINDS = ("timeout", "drop", "garble", "reject", "lost_steps", "disconnect")

#: Running simulators by name, for ``sim://NAME`` URLs.
registry: weakref.WeakValueDictionary[str, GonioSimulator] = weakref.WeakValueDictionary()


def builtin_material(name: str = "m009_fabric01", seed: int = 0) -> BRDFTable:
    """A built-in material: from `brdfval.data.database` when present, else an analytic stand-in.

    The stand-in (``sim_anisotropic``) is a Lambertian base plus an anisotropic Ward lobe, for
    running the simulator before the database exists.
    """
    try:
        from brdfval.data.database import synthesize_material  # type: ignore[import-not-found]
    except ImportError:
        synthesize_material = None
    if synthesize_material is not None and name != "sim_anisotropic":
        return synthesize_material(name, seed)

    def fn(ti, pi, tv, pv):
        wi = np.stack([np.sin(ti) * np.cos(pi), np.sin(ti) * np.sin(pi), np.cos(ti)])
        wv = np.stack([np.sin(tv) * np.cos(pv), np.sin(tv) * np.sin(pv), np.cos(tv)])
        h = wi + wv
        h = h / np.linalg.norm(h, axis=0)
        ax, ay = 0.25, 0.6
        e = -((h[0] / ax) ** 2 + (h[1] / ay) ** 2) / h[2] ** 2
        spec = np.exp(e) / (4 * np.pi * ax * ay * np.sqrt(np.maximum(np.cos(ti) * np.cos(tv), 0.05)))
        return np.stack([0.12 + 0.3 * spec, 0.08 + 0.35 * spec, 0.05 + 0.4 * spec], axis=-1)

    return BRDFTable.from_function(fn, name="sim_anisotropic", category="others").reciprocal()


@dataclass
class Faults:
    """Faults to inject: probabilities per command (``drop``, ``garble``, ``reject``, ``lost_steps``,
    ``timeout``, ``disconnect``) and one-shot faults (``at``), each armed at a motion-port command
    count and fired once at the first command from there on that it applies to.

    ``parse("drop=0.01,lost_steps@40,disconnect@500")`` builds one from the CLI form.
    """

    rates: dict[str, float] = field(default_factory=dict)
    at: dict[str, set[int]] = field(default_factory=dict)
    seed: int = 0

    @classmethod
    def parse(cls, text: str | None, seed: int = 0) -> Faults:
        rates: dict[str, float] = {}
        at: dict[str, set[int]] = {}
        for item in filter(None, (s.strip() for s in (text or "").split(","))):
            kind, sep, value = item.partition("@") if "@" in item else item.partition("=")
            if kind not in FAULT_KINDS or not sep:
                raise BRDFValueError(
                    f"fault {item!r}: expected KIND=RATE or KIND@COMMAND, KIND in {', '.join(FAULT_KINDS)}"
                )
            try:
                if sep == "@":
                    at.setdefault(kind, set()).add(int(value))
                else:
                    rates[kind] = float(value)
            except ValueError as exc:
                raise BRDFValueError(f"fault {item!r}: {value!r} is not a number") from exc
        return cls(rates, at, seed)


class VirtualClock:
    """The simulator's clock (seconds since it started)."""

    def __init__(self) -> None:
        self.now = 0.0

    def advance(self, seconds: float) -> None:
        self.now += max(0.0, float(seconds))


def _profile_fraction(d: NDArray, v: NDArray, a: NDArray, t: NDArray) -> NDArray:
    """Fraction of a trapezoidal move of length ``d`` covered after ``t`` seconds."""
    T = travel_time(d, v, a)
    with np.errstate(divide="ignore", invalid="ignore"):
        tri = d < v * v / a
        vp = np.where(tri, np.sqrt(d * a), v)  # peak speed
        ta = vp / a
        s = np.where(
            t <= ta,
            0.5 * a * t * t,
            np.where(t <= T - ta, 0.5 * a * ta * ta + vp * (t - ta), d - 0.5 * a * np.maximum(T - t, 0) ** 2),
        )
        f = np.where(d > 0, np.clip(s / d, 0, 1), 1.0)
    return np.where(t >= T, 1.0, f)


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
    drift_per_hour
        Relative loss of light output per hour (linear in virtual time).
    gain
        Camera counts (fraction of full scale) per second of exposure per unit radiance factor.
    baudrate
        Serial speed used to charge virtual time for every byte.
    name
        Name for the ``sim://NAME`` URL (default: derived from the pty).
    """

    def __init__(
        self,
        material: BRDFTable | None = None,
        rig: Rig | None = None,
        dialect: str = "zaber",
        faults: Faults | None = None,
        seed: int = 0,
        drift_per_hour: float = 0.01,
        gain: float = 140.0,
        read_noise: float = 0.002,
        full_well: float = 20000.0,
        dark_level: float = 0.01,
        dark_current: float = 0.02,
        baudrate: int = 115200,
        latency_s: float = 0.002,
        name: str | None = None,
    ) -> None:
        if dialect not in ("zaber", "grbl"):
            raise BRDFValueError(f"simulator dialect {dialect!r}: expected 'zaber' or 'grbl'")
        self.material = material if material is not None else builtin_material()
        self.rig = rig or Rig.default()
        self.dialect = dialect
        self.faults = faults or Faults()
        self.seed = int(seed)
        self.drift_per_hour = float(drift_per_hour)
        self.gain, self.read_noise, self.full_well = float(gain), float(read_noise), float(full_well)
        self.dark_level, self.dark_current = float(dark_level), float(dark_current)
        self.full_scale = 1.0
        self.rois = dict(DEFAULT_ROIS)
        self.baudrate, self.latency_s = int(baudrate), float(latency_s)
        self.clock = VirtualClock()
        self.lock = threading.RLock()
        self._fault_rng = np.random.default_rng([self.faults.seed, 7])
        n = 4
        self._spd = np.array([a.steps_per_degree for a in self.rig.axes])
        self._min = np.array([a.min_deg for a in self.rig.axes])
        self._range = np.array([a.max_deg - a.min_deg for a in self.rig.axes])
        self.speed = self.rig.speeds.copy()
        self.accel = self.rig.accels.copy()
        self.start_deg = self._min.copy()  # motion from ...
        self.target_deg = self._min.copy()  # ... to
        self.t0 = np.zeros(n)
        self.stalled = np.zeros(n, dtype=bool)
        self.homed = np.zeros(n, dtype=bool)
        self.lamp_on = False
        self.lamp_current = 1.0
        self.spindle = 0
        self.commands = 0
        self.counts = {k: 0 for k in FAULT_KINDS}
        self._fired: set[tuple[str, int]] = set()
        self._last_setting: tuple | None = None
        self._repeat = 0
        self.connected = True
        self._cache: dict[tuple, NDArray] = {}
        self._master: int | None = None
        self._cam_master: int | None = None
        self._threads: list[threading.Thread] = []
        self._stop = threading.Event()
        self.port = ""
        self.camera_port = ""
        self._name = name

    # --- lifecycle ---------------------------------------------------------------------------
    def start(self) -> GonioSimulator:
        """Open the pty pairs and start serving; returns self."""
        self._master, slave = pty.openpty()
        self._cam_master, cam_slave = pty.openpty()
        for fd in (self._master, slave, self._cam_master, cam_slave):
            tty.setraw(fd)
        self.port, self.camera_port = os.ttyname(slave), os.ttyname(cam_slave)
        self._slaves = (slave, cam_slave)  # kept open so a client closing its end is not an EOF here
        self.name = self._name or os.path.basename(self.port)
        registry[self.name] = self
        # An in-process client and this server hand the GIL back and forth on every exchange; a
        # short switch interval keeps each exchange near the pty's own latency. Restored by stop().
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, 1e-4))
        for target, fd in ((self._serve_motion, self._master), (self._serve_camera, self._cam_master)):
            t = threading.Thread(target=target, args=(fd,), daemon=True, name=f"gonio-sim-{self.name}")
            t.start()
            self._threads.append(t)
        return self

    @property
    def url(self) -> str:
        """pyserial URL of the motion port for in-process clients (``sim://NAME``)."""
        return f"sim://{self.name}"

    def stop(self) -> None:
        """Stop serving and close the ptys."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2)
        if hasattr(self, "_switch"):
            sys.setswitchinterval(self._switch)
        for fd in (self._master, self._cam_master, *getattr(self, "_slaves", ())):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._cam_master = None
        self._slaves = ()
        registry.pop(getattr(self, "name", ""), None)

    def __enter__(self) -> GonioSimulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def disconnect(self) -> None:
        """Drop the line (as a pulled cable): the client's next read or write fails."""
        self.connected = False
        for fd in (self._master, *getattr(self, "_slaves", ())[:1]):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = None
        if getattr(self, "_slaves", ()):
            self._slaves = self._slaves[1:]

    # --- serving -------------------------------------------------------------------------------
    def _serve_motion(self, fd: int) -> None:
        buf = b""
        while not self._stop.is_set() and self.connected:
            try:
                ready, _, _ = select.select([fd], [], [], 0.05)
                if not ready:
                    continue
                data = os.read(fd, 4096)
            except OSError:
                return
            if not data:
                return
            if self.dialect == "grbl":
                for rt in (b"?", b"\x18", b"!"):
                    while rt in data:
                        i = data.index(rt)
                        data = data[:i] + data[i + 1 :]
                        self._reply(fd, self._grbl_realtime(rt), len(rt))
            buf += data
            while b"\n" in buf:
                raw, buf = buf.split(b"\n", 1)
                line = raw.decode("ascii", errors="replace").strip("\r ")
                if not line:
                    continue
                with self.lock:
                    self.commands += 1
                    if self._one_shot("disconnect") or self._chance("disconnect"):
                        self.counts["disconnect"] += 1
                        self.disconnect()
                        return
                    reply = self._zaber(line) if self.dialect == "zaber" else self._grbl(line)
                self._reply(fd, reply, len(raw) + 1)

    def _reply(self, fd: int, reply: bytes | None, in_bytes: int) -> None:
        with self.lock:
            self.clock.advance(self.latency_s + 10.0 * (in_bytes + len(reply or b"")) / self.baudrate)
            if reply is None:
                return
            if self._fault("drop"):
                return
            if self._fault("garble"):
                b = bytearray(reply)
                for i in self._fault_rng.integers(0, max(1, len(b) - 2), size=2):
                    b[int(i)] = int(self._fault_rng.integers(33, 127))
                reply = bytes(b)
        with contextlib.suppress(OSError):
            os.write(fd, reply)

    def _serve_camera(self, fd: int) -> None:
        buf = b""
        exposure = 0.01
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([fd], [], [], 0.05)
                if not ready:
                    continue
                data = os.read(fd, 4096)
            except OSError:
                return
            if not data:
                return
            buf += data
            while b"\n" in buf:
                raw, buf = buf.split(b"\n", 1)
                parts = raw.decode("ascii", errors="replace").split()
                if parts[:1] == ["EXP"] and len(parts) == 2:
                    exposure = float(parts[1])
                    out = "OK"
                elif parts == ["SNAP"]:
                    out = encode_image(self.render_frame(exposure))
                else:
                    out = "ERR unknown command"
                with contextlib.suppress(OSError):
                    os.write(fd, (out + "\n").encode("ascii"))

    # --- faults ---------------------------------------------------------------------------------
    def _chance(self, kind: str) -> bool:
        p = self.faults.rates.get(kind, 0.0)
        return p > 0 and bool(self._fault_rng.random() < p)

    def _one_shot(self, kind: str) -> bool:
        """A one-shot fault armed at command count N fires at the first chance from N on, once."""
        due = [n for n in self.faults.at.get(kind, ()) if n <= self.commands and (kind, n) not in self._fired]
        if due:
            self._fired.add((kind, min(due)))
        return bool(due)

    def _fault(self, kind: str) -> bool:
        hit = self._one_shot(kind) or self._chance(kind)
        if hit:
            self.counts[kind] += 1
        return hit

    # --- motion model --------------------------------------------------------------------------
    def positions_deg(self, t: float | None = None) -> NDArray:
        """True axis positions (degrees) at virtual time ``t`` (default: now)."""
        t = self.clock.now if t is None else t
        if not self.stalled.any() and t >= self._end_time():
            return self.target_deg.copy()
        d = np.abs(self.target_deg - self.start_deg)
        f = _profile_fraction(d, self.speed, self.accel, np.maximum(t - self.t0, 0.0))
        f = np.where(self.stalled, np.minimum(f, 0.5), f)
        return self.start_deg + f * (self.target_deg - self.start_deg)

    def _end_time(self) -> float:
        """End of the current motion: each moving axis's profile plus the rig's settling time (the
        axes report busy until they are in position, as closed-loop stages do)."""
        d = np.abs(self.target_deg - self.start_deg)
        t = travel_time(d, self.speed, self.accel)
        return float(np.max(self.t0 + np.where(d > 0, t + self.rig.settle_s, 0.0)))

    def busy(self) -> bool:
        return bool(self.stalled.any()) or self.clock.now < self._end_time() - 1e-12

    def _wait_for_poll(self) -> None:
        """A status poll while busy: the client waited; advance to the end of motion (or 50 ms)."""
        if self.stalled.any():
            self.clock.advance(0.05)
        elif self.busy():
            self.clock.now = self._end_time()

    def _start_move(self, k: int, target_deg: float) -> None:
        now = self.clock.now
        pos = self.positions_deg(now)
        self.start_deg = pos.copy()
        self.start_deg[k] = pos[k]
        self.t0 = np.where(np.arange(4) == k, now, self.t0)
        # keep other axes' motions: re-base them at their current position
        for j in range(4):
            if j != k and abs(self.target_deg[j] - pos[j]) > 0:
                self.t0[j] = now
        tgt = target_deg
        if self._fault("lost_steps"):
            slip = int(self._fault_rng.integers(300, 1200)) * (1 if self._fault_rng.random() < 0.5 else -1)
            tgt = float(np.clip(tgt + slip / self._spd[k], self._min[k], self._min[k] + self._range[k]))
        self.target_deg[k] = tgt
        if self._fault("timeout"):
            self.stalled[k] = True

    def _home(self) -> None:
        pos = self.positions_deg()
        self.stalled[:] = False
        dist = np.abs(pos - self._min)
        self.clock.advance(float(np.max(travel_time(dist, self.speed, self.accel))) + 0.5)
        self.start_deg = self._min.copy()
        self.target_deg = self._min.copy()
        self.t0[:] = self.clock.now
        self.homed[:] = True

    def _halt(self) -> None:
        pos = self.positions_deg()
        self.start_deg = pos.copy()
        self.target_deg = pos.copy()
        self.stalled[:] = False

    # --- Zaber ASCII ----------------------------------------------------------------------------
    def _zaber(self, line: str) -> bytes | None:
        if not line.startswith("/"):
            return None
        body = line[1:]
        if ":" in body:
            body, cs = body.rsplit(":", 1)
            if zaber_checksum(body) != cs.upper():
                return None  # a corrupted command is ignored; the client times out and retries
        tok = body.split()
        device = int(tok[0]) if tok and tok[0].isdigit() else 0
        axis = int(tok[1]) if len(tok) > 1 and tok[1].isdigit() else 0
        rest = tok[2:] if len(tok) > 1 and tok[1].isdigit() else tok[1:]
        mid = None
        if rest and rest[0].isdigit():
            mid, rest = rest[0], rest[1:]

        def reply(ok: bool, data: str = "0", warn: str | None = None) -> bytes:
            busy = self.busy() if device == 1 else False
            if warn is None:
                homed = self.homed.all() if axis == 0 else self.homed[axis - 1] if device == 1 else True
                warn = "--" if homed else "WR"
            head = f"{device:02d} {axis}" + (f" {mid}" if mid is not None else "")
            text = f"{head} {'OK' if ok else 'RJ'} {'BUSY' if busy else 'IDLE'} {warn} {data}"
            return f"@{text}:{zaber_checksum(text)}\r\n".encode("ascii")

        if device == 2:
            return self._zaber_lamp(rest, reply)
        if device != 1 or axis > 4:
            return None
        cmd = " ".join(rest)
        if cmd == "":
            self._wait_for_poll()
            return reply(True)
        if cmd == "home":
            self._home()
            return reply(True)
        if cmd == "stop":
            self._halt()
            return reply(True)
        if cmd == "get pos":
            self._wait_for_poll()
            steps = np.rint((self.positions_deg() - self._min) * self._spd).astype(np.int64)
            return reply(
                True, " ".join(str(int(s)) for s in (steps if axis == 0 else steps[axis - 1 : axis]))
            )
        if rest[:2] == ["move", "abs"] and len(rest) == 3 and axis >= 1:
            if not self.homed[axis - 1]:
                return reply(False, "BADCOMMAND")
            try:
                steps = int(rest[2])
            except ValueError:
                return reply(False, "BADDATA")
            if not 0 <= steps <= round(self._range[axis - 1] * self._spd[axis - 1]):
                return reply(False, "BADDATA")
            if self._fault("reject"):
                return reply(False, "AGAIN")
            self._start_move(axis - 1, self._min[axis - 1] + steps / self._spd[axis - 1])
            return reply(True)
        if rest[:1] in (["get"], ["set"]) and len(rest) >= 2 and axis >= 1:
            k = axis - 1
            name = rest[1]
            scale = {"maxspeed": MAXSPEED_SCALE, "accel": ACCEL_SCALE}.get(name)
            if rest[0] == "get":
                if name == "limit.max":
                    return reply(True, str(int(round(self._range[k] * self._spd[k]))))
                if scale is None:
                    return reply(False, "BADCOMMAND")
                value = (self.speed if name == "maxspeed" else self.accel)[k] * self._spd[k] * scale
                return reply(True, str(int(round(value))))
            try:
                value = float(rest[2])
            except (IndexError, ValueError):
                return reply(False, "BADDATA")
            if name == "limit.max":
                return reply(True)
            if scale is None or value <= 0:
                return reply(False, "BADDATA")
            (self.speed if name == "maxspeed" else self.accel)[k] = value / (self._spd[k] * scale)
            return reply(True)
        return reply(False, "BADCOMMAND")

    def _zaber_lamp(self, rest: list[str], reply) -> bytes:
        cmd = " ".join(rest)
        if cmd == "lamp on":
            self.lamp_on = True
        elif cmd == "lamp off":
            self.lamp_on = False
        elif rest[:2] == ["set", "lamp.current"] and len(rest) == 3:
            try:
                value = float(rest[2])
            except ValueError:
                return reply(False, "BADDATA", "--")
            if not 0.0 <= value <= 1.0:
                return reply(False, "BADDATA", "--")
            self.lamp_current = value
        elif rest[:2] == ["get", "lamp.current"]:
            return reply(True, f"{self.lamp_current:.4f}", "--")
        elif cmd != "":
            return reply(False, "BADCOMMAND", "--")
        return reply(True, "0", "--")

    # --- GRBL 1.1 -------------------------------------------------------------------------------
    def _grbl_state(self) -> str:
        if not self.homed.all():
            return "Alarm"
        return "Run" if self.busy() else "Idle"

    def _grbl_realtime(self, rt: bytes) -> bytes:
        with self.lock:
            if rt == b"?":
                self._wait_for_poll()
                mpos = ",".join(f"{x:.3f}" for x in self.positions_deg())
                return f"<{self._grbl_state()}|MPos:{mpos}|FS:0,{self.spindle}>\r\n".encode("ascii")
            if rt == b"!":
                self._halt()
                return b""
            self._halt()
            self.homed[:] = False
            self.lamp_on = False
            return b"\r\nGrbl 1.1h ['$' for help]\r\n[MSG:'$H'|'$X' to unlock]\r\n"

    def _grbl(self, line: str) -> bytes:
        up = line.upper().replace(" ", "")
        if up == "$H":
            self._home()
            return b"ok\r\n"
        if up == "$X":
            self.homed[:] = True
            return b"[MSG:Caution: Unlocked]\r\nok\r\n"
        if up.startswith("M3"):
            try:
                self.spindle = int(float(up[3:])) if up[2:3] == "S" else self.spindle
            except ValueError:
                return b"error:2\r\n"
            self.lamp_on, self.lamp_current = True, min(self.spindle, 1000) / 1000.0
            return b"ok\r\n"
        if up == "M5":
            self.lamp_on = False
            return b"ok\r\n"
        if up.startswith("G90G0"):
            if not self.homed.all():
                return b"error:9\r\n"
            words = {}
            rest = up[5:]
            import re

            for letter, num in re.findall(r"([XYZA])([-+]?\d*\.?\d+)", rest):
                words[letter] = float(num)
            if not words or re.sub(r"[XYZA][-+]?\d*\.?\d+", "", rest):
                return b"error:20\r\n"
            letters = [a.letter for a in self.rig.axes]
            for letter, value in words.items():
                k = letters.index(letter)
                if not self._min[k] - 1e-9 <= value <= self._min[k] + self._range[k] + 1e-9:
                    self._halt()
                    self.homed[:] = False
                    return b"ALARM:2\r\n"
            if self._fault("reject"):
                return b"error:33\r\n"
            for letter, value in words.items():
                k = letters.index(letter)
                self._start_move(k, float(np.rint(value * self._spd[k]) / self._spd[k]))
            return b"ok\r\n"
        return b"error:20\r\n"

    # --- camera ---------------------------------------------------------------------------------
    def render_frame(self, exposure: float) -> NDArray:
        """A ``(2, 32, 3)`` frame: row 0 the specimen ROI, row 1 the white tile (full scale 1.0)."""
        with self.lock:
            t = self.clock.now
            pos = self.positions_deg(t)
            steps = tuple(int(s) for s in np.rint((pos - self._min) * self._spd))
            lit = self.lamp_on
            level = self.lamp_current if lit else 0.0
            self.clock.advance(exposure + self.rig.readout_s)
        key = steps
        if key not in self._cache:
            d = self.rig.directions(pos[None])[0]
            ti, pi, tv, pv = np.radians(d)
            brdf = evaluate(self.material, ti, pi, tv, pv).reshape(3)
            sep = float(separation_deg(d[0], pos[2], d[2]))
            shadow = 0.1 if sep < self.rig.min_separation_deg - 0.01 else 1.0
            geometry = np.cos(ti) * max(np.cos(tv), 0.0) / self.rig.light_distance_m**2
            self._cache[key] = np.stack(
                [brdf * geometry * shadow, np.full(3, WHITE_REFLECTANCE / np.pi * geometry)]
            )
        radiance = self._cache[key]
        drift = 1.0 - self.drift_per_hour * t / 3600.0
        signal = self.gain * level * drift * exposure * radiance  # (2, 3)
        # consecutive frames of one setting (an averaged reference) get fresh noise; the k-th frame
        # of a setting always reads the same, so a resumed run sees what an uninterrupted one saw
        setting = (steps, round(level, 6), round(exposure, 9))
        self._repeat = self._repeat + 1 if setting == self._last_setting else 0
        self._last_setting = setting
        seed = zlib.crc32(repr((*setting, self._repeat)).encode())
        rng = np.random.default_rng([self.seed, seed])
        mean = self.dark_level + self.dark_current * exposure + signal
        sigma = np.sqrt(self.read_noise**2 + np.maximum(signal, 0) / self.full_well)
        img = mean[:, None, :] + sigma[:, None, :] * rng.standard_normal((2, _NPIX, 3))
        return np.clip(img, 0.0, self.full_scale)
