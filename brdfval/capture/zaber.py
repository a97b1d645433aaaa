"""Zaber ASCII protocol driver (the default dialect).

Commands are ``/<device> <axis> <id> <command>:<checksum>\\n``; replies are
``@<device:02d> <axis> <id> <OK|RJ> <BUSY|IDLE> <warning> <data>:<checksum>\\r\\n``. The message id
(0-99) pairs a reply with its command, so a late or duplicated reply is never taken for another
command's; the checksum (two's-complement byte sum of everything after ``/`` or ``@``, two hex
digits) catches garbled lines. Positions are in microsteps (``Axis.steps_per_degree``), counted
from the home sensor at the axis's lower limit. Used with the Zaber-style lamp controller in
`brdfval.capture.light`.
"""

from __future__ import annotations

import re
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
    ReplyTimeout,
    SerialLine,
    Setting,
)
from brdfval.capture.motion import MotionController
from brdfval.capture.rig import Rig

__all__ = [
    "ZaberReply",
    "ZaberConnection",
    "ZaberAxis",
    "ZaberMotion",
    "zaber_checksum",
    "RETRYABLE_REASONS",
    "FAULT_WARNINGS",
    "MAXSPEED_SCALE",
    "ACCEL_SCALE",
]

#: Rejection reasons that mean "send it again" (retried for idempotent commands only).
RETRYABLE_REASONS = frozenset({"AGAIN", "STATUSBUSY"})
#: Warning flags that are faults: stalled, encoder error, unexpected limit.
FAULT_WARNINGS = frozenset({"FS", "FQ", "FE", "WL"})
#: Zaber data units: maxspeed = microsteps/s * 1.6384, accel = microsteps/s^2 * 1.6384 / 10.
MAXSPEED_SCALE = 1.6384
ACCEL_SCALE = 0.16384

_REPLY = re.compile(r"^@(\d{2}) (\d+) (?:(\d+) )?(OK|RJ) (BUSY|IDLE) (\S\S)(?: (.*?))?(?::([0-9A-F]{2}))?$")


def zaber_checksum(body: str) -> str:
    """Two hex digits: the two's complement of the byte sum of ``body`` (text after ``/`` or ``@``)."""
    return f"{(-sum(body.encode('ascii'))) & 0xFF:02X}"


@dataclass(frozen=True)
class ZaberReply:
    """One parsed reply line."""

    device: int
    axis: int
    message_id: int | None
    accepted: bool
    busy: bool
    warning: str
    data: str

    @classmethod
    def parse(cls, line: str, require_checksum: bool = False) -> ZaberReply | None:
        """Parse a reply line; None when it is not a well-formed reply or its checksum fails (or is
        missing, with ``require_checksum``: a garbled ``:`` must not pass as a reply without one)."""
        m = _REPLY.match(line)
        if not m or (require_checksum and m.group(8) is None):
            return None
        if m.group(8) is not None and zaber_checksum(line[1 : line.rindex(":")]) != m.group(8):
            return None
        return cls(
            device=int(m.group(1)),
            axis=int(m.group(2)),
            message_id=None if m.group(3) is None else int(m.group(3)),
            accepted=m.group(4) == "OK",
            busy=m.group(5) == "BUSY",
            warning=m.group(6),
            data=m.group(7) or "",
        )


class ZaberConnection(SerialLine):
    """A Zaber ASCII line on a pyserial port or URL, with message ids, checksums and retries.

    Parameters are those of `brdfval.capture.instrument.SerialLine`; ``retries`` also covers
    ``AGAIN`` replies.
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
        try:
            self.port.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise InstrumentDisconnected(f"serial port {self.port.port!r} failed: {exc}") from exc

    def _readline(self, deadline: float) -> bytes:
        return self._read_line_bytes(deadline)

    def command(self, device: int, axis: int, text: str, idempotent: bool = True) -> ZaberReply:
        """Send one command and return its accepted reply.

        Raises
        ------
        CommandRejected
            ``RJ`` reply (after retries when the reason is ``AGAIN`` and the command idempotent).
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
                raw = self._readline(deadline)
                if not raw:
                    break
                line = raw.decode("ascii", errors="replace").strip()
                if line.startswith(("#", "!")):  # info continuation and alert messages
                    continue
                parsed = ZaberReply.parse(line, require_checksum=True)
                if parsed is None:
                    problem = f"garbled reply {line!r}"
                    continue
                if parsed.message_id != mid or parsed.device != device:
                    continue  # a late reply to an earlier command
                reply = parsed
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
            if reply.warning in FAULT_WARNINGS:
                raise ControllerAlarm(
                    f"Zaber device {device} axis {axis} reports fault flag {reply.warning} after {text!r}"
                )
            return reply
        kind = "idempotent, retried" if idempotent else "not idempotent, not retried"
        raise ReplyTimeout(
            f"Zaber device {device} axis {axis}: {problem} to {text!r} within {self.timeout} s "
            f"({attempts} attempt(s), {kind})"
        )


class ZaberAxis:
    """One axis's settings, declared as properties (units: Zaber data units)."""

    max_speed = Setting(
        "maxspeed",
        lambda s: float(s.split()[0]),
        lambda v: str(int(round(v))),
        "Top speed (microsteps/s * 1.6384).",
    )
    accel = Setting(
        "accel",
        lambda s: float(s.split()[0]),
        lambda v: str(int(round(v))),
        "Acceleration (microsteps/s^2 * 0.16384).",
    )
    position = Setting("pos", lambda s: int(s.split()[0]), read_only=True, doc="Position in microsteps.")
    limit_max = Setting(
        "limit.max", lambda s: int(s.split()[0]), lambda v: str(int(v)), "Upper travel limit in microsteps."
    )

    def __init__(self, conn: ZaberConnection, device: int, axis: int) -> None:
        self.conn, self.device, self.axis = conn, device, axis

    def _get_setting(self, name: str) -> str:
        return self.conn.command(self.device, self.axis, f"get {name}").data

    def _set_setting(self, name: str, text: str) -> None:
        self.conn.command(self.device, self.axis, f"set {name} {text}")


class ZaberMotion(MotionController):
    """The rig's four axes on one Zaber controller (``device``), axis numbers from ``Axis.address``.

    ``configure=True`` writes each axis's top speed, acceleration and upper limit from the rig.
    """

    def __init__(
        self,
        conn: ZaberConnection,
        rig: Rig,
        device: int = 1,
        configure: bool = True,
        **kwargs: float,
    ) -> None:
        super().__init__(rig, **kwargs)
        self.conn = conn
        self.device = device
        self.axes = [ZaberAxis(conn, device, a.address) for a in rig.axes]
        self._spd = np.array([a.steps_per_degree for a in rig.axes])
        self._min = np.array([a.min_deg for a in rig.axes])
        if configure:
            for zaxis, a in zip(self.axes, rig.axes, strict=True):
                zaxis.max_speed = a.max_speed * a.steps_per_degree * MAXSPEED_SCALE
                zaxis.accel = a.accel * a.steps_per_degree * ACCEL_SCALE
                zaxis.limit_max = round((a.max_deg - a.min_deg) * a.steps_per_degree)

    def steps(self, k: int, deg: float) -> int:
        return int(round((deg - self._min[k]) * self._spd[k]))

    def _start_home(self) -> None:
        self.conn.command(self.device, 0, "home")

    def _start_moves(self, axes: list[int], targets_deg: NDArray) -> None:
        for k, t in zip(axes, targets_deg, strict=True):
            self.conn.command(self.device, self.rig.axes[k].address, f"move abs {self.steps(k, float(t))}")

    def _poll(self) -> tuple[bool, NDArray]:
        reply = self.conn.command(self.device, 0, "get pos")  # status flags and all positions in one reply
        try:
            by_address = {i + 1: int(v) for i, v in enumerate(reply.data.split())}
            steps = np.array([by_address[a.address] for a in self.rig.axes], dtype=np.float64)
        except (KeyError, ValueError) as exc:
            raise ReplyTimeout(
                f"Zaber device {self.device}: position reply {reply.data!r} lacks an axis"
            ) from exc
        return reply.busy, steps / self._spd + self._min

    def stop(self) -> None:
        try:
            self.conn.command(self.device, 0, "stop")
        except Exception:  # noqa: BLE001 - best effort on the way out of a fault
            pass

    def close(self) -> None:
        self.conn.close()
