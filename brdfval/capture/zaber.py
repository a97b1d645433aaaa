"""Zaber ASCII protocol driver (firmware 6.06 and later, firmware 7).

Message format (Zaber ASCII Protocol Manual, "Message Format"): commands ``/<device> <axis> <id>
<command>:<CC>\\n``, replies ``@<device> <axis> <id> <OK|RJ> <BUSY|IDLE> <flag> <data>[:<CC>]\\r\\n``.
The message id (0-99) pairs a reply with its command, so a late or repeated reply is never taken
for another command's. Commands always carry the checksum (manual, "Checksums": the two's
complement of the byte sum of the text after ``/``; zproto ``ascii/checksum.rs``); replies carry
one only when the device's ``comm.checksum`` setting is 1 (off by default), so a reply is accepted
with or without it, verified when present, and required from a device whose ``comm.checksum``
reads 1 (`ZaberConnection.learn_checksums`). Alert (``!``) and info (``#``) lines are not
replies; an info line ``cont`` continues a reply whose data ended in ``\\`` (zproto
``ascii/port/test.rs``, multi-packet replies).

Warning flags (manual, "Warning Flags"; the full list in zaber-motion's ``WarningFlags``): the
reply shows the most severe active flag. Every fault ``F*`` (``FF`` critical system error, ``FN``,
``FZ``, ``FH`` emergency stop, ``FV``, ``FO`` driver disabled, ``FC``, ``FM``, ``FD``, ``FQ`` encoder
error, ``FI``, ``FA``, ``FR``, ``FS`` stalled and stopped, ``FB``, ``FP``, ``FE`` limit error, ``FT``)
stops a run, as zproto's ``check::minimal`` treats them; so do the warnings that mean the position
is in doubt, ``WL`` (unexpected limit trigger), ``WS`` (stalled with recovery) and ``WM``
(displaced when stationary). ``WR``/``WH`` (no reference position / not homed) are expected before
homing and a fault after it. Other warnings and the notices are kept in `ZaberConnection.notices`.
Latched flags stay until ``warnings clear``, which `ZaberMotion` sends before every homing (a
resume), journaling what it cleared.

Units: ``maxspeed`` data = microsteps/s x 1.6384 and ``accel`` data = microsteps/s^2 x 1.6384 /
10000. Zaber's wiki gives both for firmware 6 motorized devices (T-Series/Commands: Set Target
Speed, Cmd 42: speed = data / 1.6384 microsteps/s; Set Acceleration, Cmd 43, "A-Series and X-Series
Motorized Devices, Firmware 6.xx": acceleration = 10000 x data / 1.6384 microsteps/s^2), the
settings the ASCII protocol calls ``maxspeed`` and ``accel``; ZhuangLab/storm-control's
``zaberXY.py`` drives ASCII stages with the same factors. The /10000 reading makes a stage's
default ``accel`` of a few hundred a physical acceleration of the order of a metre per second
squared on a linear stage.

Readback: ``pos`` is the controller's microstep count, which an open-loop stepper keeps however
many steps it lost; an axis the rig marks ``encoder = true`` is read back from ``encoder.pos``
(same units), which measures the position, so `MotionController` can detect and recover lost
steps there. Positions are microsteps counted from where homing leaves the axis
(``Axis.home``). The lamp (device 2) is driven by `brdfval.capture.light.ZaberLamp`.

Sweeps: firmware 7 takes a move's own top speed and acceleration, ``move abs POS SPEED ACCEL``
(the form Zaber's ASCII clients send), so a slice is one constant-speed movement per axis whose
profile the host times its captures by (`ZaberMotion.start_sweep_axis`; Filip & Vavra 2014,
Section 7: slices "can be recorded by continuous azimuthal movements of light and camera"). The
version is asked (``get version``) when a run first wants to sweep; firmware 6, or a device that
does not answer it, measures slices point by point.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import serial
from numpy.typing import NDArray

from brdfval.capture.instrument import (
    CommandRejected,
    ControllerAlarm,
    InstrumentDisconnected,
    InstrumentError,
    ReplyTimeout,
    SerialLine,
    Setting,
    UnsupportedController,
)
from brdfval.capture.motion import MotionController
from brdfval.capture.rig import Axis, Rig

__all__ = [
    "ZaberReply",
    "ZaberConnection",
    "ZaberAxis",
    "ZaberMotion",
    "zaber_checksum",
    "is_fault",
    "RETRYABLE_REASONS",
    "POSITION_WARNINGS",
    "NOT_HOMED",
    "MAXSPEED_SCALE",
    "ACCEL_SCALE",
]

#: Rejection reasons that mean "send it again" (retried for idempotent commands only).
RETRYABLE_REASONS = frozenset({"AGAIN", "STATUSBUSY"})
#: Warnings that put the position in doubt: unexpected limit, stalled with recovery, displaced.
POSITION_WARNINGS = frozenset({"WL", "WS", "WM"})
#: No reference position (firmware 6 and 7) / not homed (firmware 7).
NOT_HOMED = frozenset({"WR", "WH"})
#: ``maxspeed`` data per microstep/s (Set Target Speed, Cmd 42).
MAXSPEED_SCALE = 1.6384
#: ``accel`` data per microstep/s^2 (Set Acceleration, Cmd 43, firmware 6: data x 10000 / 1.6384).
ACCEL_SCALE = 1.6384 / 10000.0


def zaber_checksum(body: str) -> str:
    """Two hex digits: the two's complement of the byte sum of ``body`` (text after ``/`` or ``@``)."""
    return f"{(-sum(body.encode('ascii'))) & 0xFF:02X}"


def is_fault(flag: str) -> bool:
    """A flag that stops a run: any ``F*`` fault or a position warning (see the module notes)."""
    return flag.startswith("F") or flag in POSITION_WARNINGS


@dataclass(frozen=True)
class ZaberReply:
    """One parsed reply line (``checksum`` None when the reply carried none)."""

    device: int
    axis: int
    message_id: int | None
    accepted: bool
    busy: bool
    warning: str
    data: str
    checksum: str | None = None

    @classmethod
    def parse(cls, line: str, require_checksum: bool = False) -> ZaberReply | None:
        """Parse a reply line; None when it is not a well-formed reply, its checksum fails, or
        (``require_checksum``) it carries none."""
        checksum = None
        if len(line) >= 4 and line[-3] == ":":  # ':' is reserved: it only ever starts a checksum
            body, checksum = line[1:-3], line[-2:].upper()
            if zaber_checksum(body) != checksum:
                return None
            line = line[:-3]
        elif require_checksum:
            return None
        tok = line.split(" ")
        if not line.startswith("@") or len(tok) < 5 or not tok[0][1:].isdigit() or not tok[1].isdigit():
            return None
        mid = None
        if tok[2].isdigit():
            mid = int(tok.pop(2))
        if len(tok) < 5 or tok[2] not in ("OK", "RJ") or tok[3] not in ("BUSY", "IDLE") or len(tok[4]) != 2:
            return None
        return cls(
            device=int(tok[0][1:]),
            axis=int(tok[1]),
            message_id=mid,
            accepted=tok[2] == "OK",
            busy=tok[3] == "BUSY",
            warning=tok[4],
            data=" ".join(tok[5:]),
            checksum=checksum,
        )


class ZaberConnection(SerialLine):
    """A Zaber ASCII line on a pyserial port or URL, with message ids, checksums and retries.

    Parameters are those of `brdfval.capture.instrument.SerialLine`; ``retries`` also covers
    ``AGAIN`` replies. ``require_checksums`` lists devices whose replies must carry a checksum
    (`learn_checksums` fills it from the devices' own setting).
    """

    def __init__(
        self,
        port: str | serial.SerialBase,
        timeout: float = 0.5,
        retries: int = 3,
        log: Callable[[str, bytes], None] | None = None,
        baudrate: int = 115200,
    ) -> None:
        super().__init__(port, timeout=timeout, retries=retries, log=log, baudrate=baudrate)
        self._next_id = 0
        self.require_checksums: set[int] = set()
        self.notices: list[str] = []
        self.alerts: list[str] = []
        #: the first lines received that were not Zaber replies, alerts or info (`identify_hint`)
        self.received: list[str] = []
        try:
            self.port.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise InstrumentDisconnected(f"serial port {self.port.port!r} failed: {exc}") from exc

    def _readline(self, deadline: float) -> str:
        return self._read_line_bytes(deadline).decode("ascii", errors="replace").strip()

    def use_checksums(self, device: int, enable: bool = True) -> bool:
        """Settle whether ``device``'s replies carry checksums; returns whether they now do.

        ``enable=True`` switches the device's ``comm.checksum`` setting on (``set comm.checksum 1``),
        after which a reply without a valid checksum counts as garbled; a device that refuses the
        setting stays as it is (noted). ``enable=False`` leaves the setting and reads it (``get``).
        """
        text = "set comm.checksum 1" if enable else "get comm.checksum"
        try:
            reply = self.command(device, 0, text, check_flags=False)
            on = enable or reply.data.strip() == "1"
        except CommandRejected as exc:  # a firmware without the setting never sends checksums
            self.notices.append(f"device {device}: replies carry no checksums ({exc})")
            on = False
        (self.require_checksums.add if on else self.require_checksums.discard)(device)
        return on

    def _continuation(self, reply: ZaberReply, deadline: float) -> ZaberReply:
        data = reply.data
        while data.endswith("\\") and time.monotonic() < deadline:
            line = self._readline(deadline)
            tok = line.split(" ")
            if len(tok) >= 3 and tok[0] == f"#{reply.device:02d}" and "cont" in tok[2:4]:
                data = data[:-1].rstrip() + " " + " ".join(tok[tok.index("cont", 2) + 1 :])
        if data.endswith("\\"):
            raise ReplyTimeout(f"Zaber device {reply.device}: reply {reply.data!r} was never completed")
        return ZaberReply(
            reply.device,
            reply.axis,
            reply.message_id,
            reply.accepted,
            reply.busy,
            reply.warning,
            data,
            reply.checksum,
        )

    def command(
        self,
        device: int,
        axis: int,
        text: str,
        idempotent: bool = True,
        check_flags: bool = True,
        parse: Callable[[str], object] | None = None,
    ) -> ZaberReply:
        """Send one command and return its accepted reply.

        ``check_flags=False`` returns the reply whatever its warning flag (``warnings clear``);
        ``parse`` is tried on the reply's data, and a reply it fails on (``ValueError``,
        ``KeyError``) counts as garbled, which catches corruption a reply without checksum carries.

        Raises
        ------
        CommandRejected
            ``RJ`` reply (after retries when the reason is ``AGAIN`` and the command idempotent).
        ControllerAlarm
            The reply (or an alert) carries a fault or position warning (`is_fault`).
        ReplyTimeout
            No valid reply after ``retries`` extra attempts (one attempt for a non-idempotent one).
        InstrumentDisconnected
            The port failed.
        """
        attempts = 1 + (self.retries if idempotent else 0)
        problem = "no reply"
        for attempt in range(attempts):
            mid = self._next_id
            self._next_id = (self._next_id + 1) % 100
            body = f"{device} {axis} {mid} {text}".rstrip()
            self._write(f"/{body}:{zaber_checksum(body)}\n".encode("ascii"))
            deadline = time.monotonic() + self.timeout
            reply = None
            while time.monotonic() < deadline:
                line = self._readline(deadline)
                if not line:
                    break
                if line.startswith("!"):  # an alert: a device's status changed
                    self.alerts.append(line)
                    tok = line.split(" ")
                    if check_flags and len(tok) >= 4 and is_fault(tok[3]):
                        raise ControllerAlarm(f"Zaber alert {line!r}: fault flag {tok[3]}")
                    continue
                if line.startswith("#"):  # info lines (help, continuations of other replies)
                    continue
                parsed = ZaberReply.parse(line, require_checksum=device in self.require_checksums)
                if parsed is None:
                    problem = f"garbled reply {line!r}"
                    if len(self.received) < 8:
                        self.received.append(line)
                    continue
                if parsed.message_id != mid or parsed.device != device:
                    continue  # a late reply to an earlier command
                reply = self._continuation(parsed, deadline + self.timeout)
                if parse is not None and reply.accepted:
                    try:
                        parse(reply.data)
                    except (ValueError, KeyError):
                        problem, reply = f"garbled reply {line!r}", None
                        continue
                break
            if reply is None:
                if attempt + 1 < attempts:
                    self.retry_count += 1
                continue
            if not reply.accepted:
                if reply.data in RETRYABLE_REASONS and attempt + 1 < attempts:
                    self.retry_count += 1
                    problem = f"rejected ({reply.data})"
                    continue
                raise CommandRejected(
                    f"Zaber device {device} axis {axis} rejected {text!r}: {reply.data or 'no reason'}"
                    f" (warning flag {reply.warning})"
                )
            if check_flags and is_fault(reply.warning):
                raise ControllerAlarm(
                    f"Zaber device {device} axis {axis} reports flag {reply.warning} after {text!r} "
                    f"({_FLAG_NAMES.get(reply.warning, 'see Warning Flags in the protocol manual')})"
                )
            if reply.warning != "--" and reply.warning not in NOT_HOMED and not is_fault(reply.warning):
                note = f"device {device} axis {axis}: {reply.warning} after {text!r}"
                if note not in self.notices:
                    self.notices.append(note)
            return reply
        kind = "idempotent, retried" if idempotent else "not idempotent, not retried"
        raise ReplyTimeout(
            f"Zaber device {device} axis {axis} on {self.port.port!r}: {problem} to {text!r} within "
            f"{self.timeout} s ({attempts} attempt(s), {kind})"
        )

    def identify_hint(self, device: int) -> str:
        """What the lines received so far say about the port, for a connection nothing answered.

        A GRBL controller answers a Zaber command with ``error:N`` (or ``ok``); a port where
        nothing answers is the wrong port, a device switched off, another baud rate, or one
        speaking Zaber's Binary protocol.
        """
        port = self.port.port
        if not self.received:
            return (f"nothing answered on {port!r}: is it the motion controller's port, is the controller "
                    f"on, at {self.port.baudrate} baud and in the ASCII protocol, with device number "
                    f"{device}?")
        first = self.received[0]
        if any(line.startswith("@") for line in self.received):
            return (f"replies on {port!r} look like a Zaber device's but do not parse ({first!r}): check the "
                    f"cable and that the controller runs at {self.port.baudrate} baud")
        if any(line == "ok" or line.startswith(("error:", "ALARM:", "Grbl", "<Idle", "<Alarm", "[MSG:"))
               for line in self.received):
            return f"{port!r} answers as a GRBL controller ({first!r}): use dialect 'grbl' (--dialect grbl)"
        return (f"what answers on {port!r} ({first!r}) is not a Zaber ASCII device: is it the motion "
                "controller's port (not the camera's)?")


#: Names of the flags that stop a run (zaber-motion ``WarningFlags``).
_FLAG_NAMES = {
    "FF": "critical system error",
    "FN": "peripheral not supported",
    "FZ": "peripheral inactive",
    "FH": "hardware emergency stop, driver disabled",
    "FV": "overvoltage or undervoltage, driver disabled",
    "FO": "driver disabled on startup or by command",
    "FC": "current inrush error",
    "FM": "motor temperature error",
    "FD": "driver disabled",
    "FQ": "encoder error",
    "FI": "index error",
    "FA": "analog encoder sync error",
    "FR": "overdrive limit exceeded",
    "FS": "stalled and stopped",
    "FB": "stream bounds error",
    "FP": "interpolated path deviation",
    "FE": "limit error",
    "FT": "excessive twist",
    "WL": "unexpected limit trigger",
    "WS": "stalled with recovery",
    "WM": "displaced when stationary",
}


class ZaberAxis:
    """One axis's settings, declared as properties (units: Zaber data units)."""

    max_speed = Setting(
        "maxspeed",
        lambda s: float(s.split()[0]),
        lambda v: str(max(1, math.floor(v + 1e-9))),
        "Top speed (microsteps/s x 1.6384; rounded down, never above the rig's).",
    )
    accel = Setting(
        "accel",
        lambda s: float(s.split()[0]),
        lambda v: str(max(1, math.floor(v + 1e-9))),
        "Acceleration (microsteps/s^2 x 1.6384 / 10000; rounded down, never above the rig's).",
    )
    position = Setting("pos", lambda s: int(s.split()[0]), read_only=True, doc="Step count in microsteps.")
    encoder_position = Setting(
        "encoder.pos", lambda s: int(s.split()[0]), read_only=True, doc="Encoder reading in microsteps."
    )
    limit_min = Setting("limit.min", lambda s: int(s.split()[0]), read_only=True, doc="Lower travel limit.")
    limit_max = Setting("limit.max", lambda s: int(s.split()[0]), read_only=True, doc="Upper travel limit.")

    def __init__(self, conn: ZaberConnection, device: int, axis: int) -> None:
        self.conn, self.device, self.axis = conn, device, axis

    def _get_setting(self, name: str) -> str:
        return self.conn.command(
            self.device, self.axis, f"get {name}", parse=lambda d: float(d.split()[0])
        ).data

    def _set_setting(self, name: str, text: str) -> None:
        self.conn.command(self.device, self.axis, f"set {name} {text}")


class ZaberMotion(MotionController):
    """The rig's four axes on one Zaber controller (``device``), axis numbers from ``Axis.address``.

    At connection: reply checksums are switched on (``checksums=True``, `ZaberConnection.use_checksums`;
    ``False`` keeps the device's setting and accepts replies without), the latched warnings are
    cleared (and kept in `cleared`), each axis's travel limits are read and the rig's range checked
    against them (they are not changed), and with ``configure=True`` the top speed and
    acceleration are written from the rig.
    """

    def __init__(
        self,
        conn: ZaberConnection,
        rig: Rig,
        device: int = 1,
        configure: bool = True,
        checksums: bool = True,
        **kwargs: float,
    ) -> None:
        super().__init__(rig, **kwargs)
        self.conn = conn
        self.device = device
        self.axes = [ZaberAxis(conn, device, a.address) for a in rig.axes]
        self._spd = np.array([a.steps_per_degree for a in rig.axes])
        self._home = np.array([a.home for a in rig.axes])
        self._encoder = np.array([a.encoder for a in rig.axes])
        self.cleared: list[str] = []
        self._homings = 0
        try:
            conn.use_checksums(device, checksums)
        except ReplyTimeout as exc:  # the first exchange: is a Zaber device on this port at all?
            raise ReplyTimeout(f"{exc}: {conn.identify_hint(device)}") from exc
        self._clear_warnings()
        for zaxis, a in zip(self.axes, rig.axes, strict=True):
            lo, hi = zaxis.limit_min, zaxis.limit_max
            need_lo, need_hi = self.steps_index(a, a.min_deg), self.steps_index(a, a.max_deg)
            if need_lo < lo or need_hi > hi:
                raise UnsupportedController(
                    f"Zaber device {device} axis {a.address} ({a.name!r}): the rig's range "
                    f"[{a.min_deg}, {a.max_deg}] deg is microsteps [{need_lo}, {need_hi}] from home, outside "
                    f"the device's limit.min/limit.max [{lo}, {hi}]: correct the rig file (steps_per_degree, "
                    "min_deg, max_deg, home_deg)"
                )
            if configure:
                zaxis.max_speed = a.max_speed * a.steps_per_degree * MAXSPEED_SCALE
                zaxis.accel = a.accel * a.steps_per_degree * ACCEL_SCALE

    @staticmethod
    def steps_index(axis: Axis, deg: float) -> int:
        return int(round((deg - axis.home) * axis.steps_per_degree))

    def steps(self, k: int, deg: float) -> int:
        return int(round((deg - self._home[k]) * self._spd[k]))

    def readback(self) -> dict[str, str]:
        return {
            a.name: "encoder (encoder.pos)" if a.encoder else "controller step count (pos), open loop"
            for a in self.rig.axes
        }

    def _clear_warnings(self) -> None:
        reply = self.conn.command(self.device, 0, "warnings clear", check_flags=False)
        flags = [f for f in reply.data.split()[1:] if len(f) == 2 and f not in NOT_HOMED]
        if flags:
            self.cleared.append(" ".join(flags))
            self.recoveries.append(f"Zaber device {self.device}: cleared warning flags {' '.join(flags)}")

    def _start_home(self) -> None:
        if self._homings:  # a re-home (lost steps): clear what latched since the connection did
            self._clear_warnings()
        self._homings += 1
        self.conn.command(self.device, 0, "home")

    def _start_moves(self, axes: list[int], targets_deg: NDArray) -> None:
        for k, t in zip(axes, targets_deg, strict=True):
            self.conn.command(self.device, self.rig.axes[k].address, f"move abs {self.steps(k, float(t))}")

    def _values(self, text: str) -> tuple[ZaberReply, dict[int, int]]:
        """One value per axis (``get pos`` on axis 0), by axis number; an axis the rig uses that is
        missing or not a number makes the reply garbled."""
        addresses = [a.address for a in self.rig.axes]
        if text.endswith("encoder.pos"):
            addresses = [a.address for a in self.rig.axes if a.encoder]

        def values(data: str) -> dict[int, int]:
            tokens = dict(enumerate(data.split(), start=1))
            return {n: int(tokens[n]) for n in addresses}

        reply = self.conn.command(self.device, 0, text, parse=values)
        return reply, values(reply.data)

    def _poll(self) -> tuple[bool, NDArray]:
        reply, by_address = self._values("get pos")  # status flags and all step counts in one reply
        if self.homed and reply.warning in NOT_HOMED:
            raise ControllerAlarm(
                f"Zaber device {self.device} lost its reference position (flag {reply.warning}); re-home"
            )
        steps = np.array([by_address[a.address] for a in self.rig.axes], dtype=np.float64)
        if self._encoder.any():
            _, enc = self._values("get encoder.pos")
            for k, a in enumerate(self.rig.axes):
                if a.encoder:
                    steps[k] = enc[a.address]
        return reply.busy, steps / self._spd + self._home

    def sweep_support(self) -> str | None:
        if not hasattr(self, "_sweep_reason"):
            try:
                reply = self.conn.command(self.device, 0, "get version", parse=lambda d: float(d.split()[0]))
                version: float | None = float(reply.data.split()[0])
            except CommandRejected:
                version = None
            self._sweep_reason = None if version is not None and version >= 7 else (
                f"Zaber device {self.device} "
                + ("reports no firmware version" if version is None else f"has firmware {version:g}")
                + ": move abs with its own speed and acceleration needs firmware 7"
            )
        return self._sweep_reason

    def start_sweep_axis(self, k: int, target_deg: float, speed: float, accel: float) -> tuple[float, float]:
        if not self.homed:
            raise InstrumentError("absolute move requested before homing; call home() first")
        axis = self.rig.axes[k]
        axis.check(target_deg)
        spd = axis.steps_per_degree
        # rounded down, as the settings are: never faster than asked
        v = max(1, math.floor(speed * spd * MAXSPEED_SCALE + 1e-9))
        a = max(1, math.floor(accel * spd * ACCEL_SCALE + 1e-9))
        self.conn.command(self.device, axis.address, f"move abs {self.steps(k, float(target_deg))} {v} {a}")
        return v / MAXSPEED_SCALE / spd, a / ACCEL_SCALE / spd

    def stop(self) -> None:
        try:
            self.conn.command(self.device, 0, "stop", check_flags=False)
        except Exception:  # noqa: BLE001 - best effort on the way out of a fault
            pass

    def close(self) -> None:
        self.conn.close()
