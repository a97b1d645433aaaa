"""GRBL 1.1 driver (the second dialect): G-code lines, ``ok``/``error:N`` replies, ``?`` status.

Every line sent gets ``ok`` or ``error:N``; ``ALARM:N`` announces an alarm state. The real-time
``?`` (no newline) asks for a status report ``<Idle|MPos:x,y,z,a|FS:0,0>``. A soft reset
(``0x18``) prints the ``Grbl 1.1h ['$' for help]`` banner; with homing enabled the controller
then stays in the Alarm state, refusing motion (``error:9``) until ``$H`` homes it. The rig's
rotary axes are driven in degrees (GRBL's "mm"), letters from ``Axis.letter``; the light is
the laser/spindle output (``M3 S<0..1000>``, ``M5``, see `brdfval.capture.light`). The
simulator reports ``MPos`` from the axis encoders, so lost steps show up in the readback.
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
)
from brdfval.capture.motion import MotionController
from brdfval.capture.rig import Rig

__all__ = ["GrblStatus", "GrblConnection", "GrblMotion", "GRBL_ERRORS", "GRBL_ALARMS"]

#: Meaning of the GRBL 1.1 error codes the drivers may meet.
GRBL_ERRORS = {
    1: "G-code words consist of a letter and a value; letter was not found",
    2: "numeric value format is not valid or missing an expected value",
    9: "G-code locked out during alarm or jog state (home first)",
    15: "jog target exceeds machine travel",
    20: "unsupported or invalid g-code command found in block",
    33: "motion command target is invalid",
}
#: Meaning of the GRBL 1.1 alarm codes.
GRBL_ALARMS = {
    1: "hard limit triggered; position lost, re-homing required",
    2: "soft limit: motion target exceeds machine travel",
    3: "reset while in motion; position lost, re-homing required",
    8: "homing fail: pull-off did not clear the limit switch",
    9: "homing fail: could not find the limit switch",
}

_STATUS = re.compile(
    r"^<(Idle|Run|Hold(?::\d)?|Jog|Alarm|Door(?::\d)?|Check|Home|Sleep)\|MPos:([-\d.,]+)(?:\|.*)?>$"
)


@dataclass(frozen=True)
class GrblStatus:
    """A parsed status report."""

    state: str
    mpos: tuple[float, ...]

    @classmethod
    def parse(cls, line: str) -> GrblStatus | None:
        m = _STATUS.match(line)
        if not m:
            return None
        try:
            mpos = tuple(float(x) for x in m.group(2).split(","))
        except ValueError:
            return None
        return cls(state=m.group(1).split(":")[0], mpos=mpos)


class GrblConnection(SerialLine):
    """A GRBL 1.1 line on a pyserial port or URL, with bounded retries of idempotent lines.

    Parameters are those of `brdfval.capture.instrument.SerialLine`; ``reset=True`` sends a soft
    reset and waits for the banner.
    """

    def __init__(
        self,
        port: str | serial.SerialBase,
        timeout: float = 0.5,
        retries: int = 3,
        log: Callable[[str, bytes], None] | None = None,
        baudrate: int = 115200,
        reset: bool = True,
    ) -> None:
        super().__init__(port, timeout=timeout, retries=retries, log=log, baudrate=baudrate)
        self.banner = ""
        self.messages: list[str] = []
        if reset:
            self.soft_reset()

    def _readline(self, deadline: float) -> str:
        return self._read_line_bytes(deadline).decode("ascii", errors="replace").strip()

    def soft_reset(self) -> str:
        """Send Ctrl-X and wait for the ``Grbl ...`` banner (returned)."""
        try:
            self.port.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise InstrumentDisconnected(f"serial port {self.port.port!r} failed: {exc}") from exc
        for _ in range(1 + self.retries):
            self._write(b"\x18")
            deadline = time.monotonic() + self.timeout
            while time.monotonic() < deadline:
                line = self._readline(deadline)
                if line.startswith("Grbl "):
                    self.banner = line
                    # the unlock hint follows the banner at once when homing is required
                    while (extra := self._readline(time.monotonic() + 0.05)).startswith("["):
                        self.messages.append(extra)
                    return line
        raise ReplyTimeout(f"no GRBL banner after a soft reset on {self.port.port!r} within {self.timeout} s")

    def send(self, line: str, idempotent: bool = True, timeout: float | None = None) -> list[str]:
        """Send one G-code or ``$`` line; return the message lines before its ``ok``.

        Raises `CommandRejected` on ``error:N``, `ControllerAlarm` on ``ALARM:N`` and `ReplyTimeout`
        when no ``ok`` comes (retried only for idempotent lines; a garbled reply counts as none).
        """
        attempts = 1 + (self.retries if idempotent else 0)
        wait = self.timeout if timeout is None else timeout
        problem = "no reply"
        for _attempt in range(attempts):
            self._write((line + "\n").encode("ascii"))
            deadline = time.monotonic() + wait
            messages: list[str] = []
            while time.monotonic() < deadline:
                reply = self._readline(deadline)
                if not reply:
                    break
                if reply == "ok":
                    return messages
                if reply.startswith("error:") and reply[6:].isdigit():
                    code = int(reply[6:])
                    raise CommandRejected(
                        f"GRBL rejected {line!r}: error:{code} "
                        f"({GRBL_ERRORS.get(code, 'see the GRBL 1.1 codes')})"
                    )
                if reply.startswith("ALARM:") and reply[6:].isdigit():
                    code = int(reply[6:])
                    raise ControllerAlarm(
                        f"GRBL alarm after {line!r}: ALARM:{code} "
                        f"({GRBL_ALARMS.get(code, 'see the GRBL 1.1 codes')})"
                    )
                if reply.startswith(("[", "<", "Grbl ")):
                    messages.append(reply)
                    continue
                problem = f"garbled reply {reply!r}"
                break
            if _attempt + 1 < attempts:
                self.retry_count += 1
                self.reader.clear()
        kind = "idempotent, retried" if idempotent else "not idempotent, not retried"
        raise ReplyTimeout(f"GRBL: {problem} to {line!r} within {wait} s ({attempts} attempt(s), {kind})")

    def status(self) -> GrblStatus:
        """Real-time ``?`` status report (idempotent: retried on a missing or garbled report)."""
        problem = "no status report"
        for attempt in range(1 + self.retries):
            self._write(b"?")
            deadline = time.monotonic() + self.timeout
            while time.monotonic() < deadline:
                reply = self._readline(deadline)
                if not reply:
                    break
                if reply.startswith("ALARM:") and reply[6:].isdigit():
                    code = int(reply[6:])
                    raise ControllerAlarm(f"GRBL alarm: ALARM:{code} ({GRBL_ALARMS.get(code, '?')})")
                parsed = GrblStatus.parse(reply)
                if parsed is not None:
                    return parsed
                problem = f"garbled status report {reply!r}"
            if attempt < self.retries:
                self.retry_count += 1
        raise ReplyTimeout(f"GRBL: {problem} to '?' within {self.timeout} s ({1 + self.retries} attempts)")


class GrblMotion(MotionController):
    """The rig's four axes on a GRBL controller (one ``G90 G0`` line moves them together)."""

    def __init__(self, conn: GrblConnection, rig: Rig, **kwargs: float) -> None:
        super().__init__(rig, **kwargs)
        self.conn = conn
        self._letters = [a.letter for a in rig.axes]

    def _start_home(self) -> None:
        self.conn.send("$H", timeout=self.motion_timeout_s + self.move_time_factor * 400.0)

    def _start_moves(self, axes: list[int], targets_deg: NDArray) -> None:
        words = " ".join(f"{self._letters[k]}{float(t):.4f}" for k, t in zip(axes, targets_deg, strict=True))
        self.conn.send(f"G90 G0 {words}")

    def _poll(self) -> tuple[bool, NDArray]:
        st = self.conn.status()
        if st.state == "Alarm" and self.homed:
            raise ControllerAlarm("GRBL is in the Alarm state (position lost or limit hit); re-home")
        if len(st.mpos) < 4:
            raise ReplyTimeout(f"GRBL status report has {len(st.mpos)} axes, the rig needs 4")
        order = "XYZABC"
        positions = np.array([st.mpos[order.index(letter)] for letter in self._letters], dtype=np.float64)
        return st.state not in ("Idle", "Alarm"), positions

    def stop(self) -> None:
        try:
            self.conn._write(b"!")  # feed hold
        except Exception:  # noqa: BLE001
            pass

    def close(self) -> None:
        self.conn.close()
