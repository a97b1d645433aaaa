"""GRBL 1.1 driver: the gnea/grbl 1.1 serial interface, on a controller with at least four axes.

Every decision below rests on GRBL's own documents (``doc/markdown`` of gnea/grbl v1.1h) and
source:

* Responses and push messages (``interface.md``, "Grbl Response Messages", "Grbl Push Messages",
  "Message Summary"): every line sent gets exactly one ``ok`` or ``error:N``; everything else
  (empty lines, the welcome ``Grbl 1.1h ['$' for help]``, ``ALARM:N``, ``[MSG:...]``, ``[GC:...]``,
  ``$N=...`` settings, startup-block echoes ``>line:ok``, status reports ``<...>``) is a push
  message and never counts as a response. A response that went missing or arrived garbled is
  never answered by blindly resending (a second ``ok`` would be taken for the next line's): the
  driver first resynchronises with ``$G`` (its ``[GC:...]`` push and ``ok`` mark a clean
  stream), then resends an idempotent line; a line that moves (``$H``) is never resent.
* Opening the port resets an Arduino-based controller (its DTR line); GRBL's own streaming
  script waits 2 s before talking (``doc/script/simple_stream.py``). `GrblConnection` waits up to
  ``reset_wait_s`` for the welcome message and sends a soft reset (ctrl-x) only when none came.
  A soft reset while idle keeps the position; one during a motion throws ``ALARM:3``
  (``commands.md``, "ASCII Realtime Command Descriptions"; ``grbl/motion_control.c``
  ``mc_reset``).
* Axes (``grbl/nuts_bolts.h`` ``N_AXIS 3``; ``grbl/gcode.c``: an ``A`` word is
  ``STATUS_GCODE_UNSUPPORTED_COMMAND``, ``error:20``): stock GRBL drives X, Y and Z. The number
  of axes is read from the first status report (one position value per axis) and a controller
  with fewer than the rig's four, or without the rig's letters, is refused, naming the forks
  that keep this protocol with more axes.
* Status reports (``interface.md``, "Real-time Status Reports"): the state (``Idle``, ``Run``,
  ``Hold:0|1``, ``Jog``, ``Alarm``, ``Door:N``, ``Check``, ``Home``, ``Sleep``) and the position come
  first; the position is ``MPos`` or ``WPos`` by ``$10`` bit 0 (``settings.md``); the other fields
  may or may not appear and in any order. ``WPos = MPos - WCO``; ``WCO`` comes now and then, and
  ``$#`` gives it at any time (``G54`` + ``G92`` + the tool length offset on Z).
* Settings read with ``$$`` at connection (``settings.md``), twice at least: the replies carry no
  checksum, so only two identical printouts whose every ``$`` line parses are taken (a corrupted
  digit would otherwise pass for a wrong travel or steps per unit). ``$13=1`` (inches) and ``$32=1`` (laser
  mode: ``G0`` never switches the spindle/laser output on, ``laser_mode.md``, so a light on ``M3 S``
  stays dark) are refused, as is ``$22=0`` (no homing: no absolute positions); ``$10x`` must match
  the rig's steps per degree; with ``configure=True`` ``$11x``/``$12x`` are set from the rig's top
  speeds (deg/min) and accelerations when they differ (each write is an EEPROM write).
* Homing (``commands.md`` ``$H``; ``grbl/system.c``): ``$H`` answers ``ok`` only when the cycle and
  then the startup blocks (echoed ``>line:ok``) are done, and status queries are ignored while it
  runs, so the driver waits for that ``ok`` and never polls or resends meanwhile. After it the
  machine position is ``-$27`` (or ``-$13x + $27`` for an axis homed the other way, ``$23``;
  ``grbl/limits.c``): machine space is negative. The driver therefore works in work coordinates:
  after every homing it selects ``G21 G90 G54`` and sets ``G10 L20 P1`` so that each axis reads
  the rig's home angle (``Axis.home``), and moves with ``G90 G0``.
* Feed hold (``commands.md``): ``!`` leaves the controller in ``Hold`` until ``~`` or a reset;
  `GrblMotion.stop` holds, waits for ``Hold:0`` (stopped, position kept) and resets to flush the
  planner, and a ``Hold`` or ``Door`` state met while waiting for a move raises instead of waiting
  forever.
* The positions GRBL reports are its step counts (it has no encoder input): readback cannot show
  lost steps. `GrblMotion.end_of_run_check` reads the limit pins (``Pn:``) at the home angles,
  which catches a loss of at least the pull-off ``$27`` towards a switch, and the run's summary
  says the readback is open loop.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import serial
from numpy.typing import NDArray

from brdfval.capture.instrument import (
    CommandRejected,
    ControllerAlarm,
    InstrumentDisconnected,
    ReplyTimeout,
    SerialLine,
    UnsupportedController,
)
from brdfval.capture.motion import MotionController
from brdfval.capture.rig import Rig

__all__ = [
    "GrblStatus",
    "GrblConnection",
    "GrblMotion",
    "GRBL_ERRORS",
    "GRBL_ALARMS",
    "AXIS_LETTERS",
    "MORE_AXES",
    "is_banner",
]

#: Axis letters in the order GRBL reports them.
AXIS_LETTERS = "XYZABC"
#: GRBL 1.1-protocol firmwares with more than three axes, named when a controller has too few.
MORE_AXES = "grblHAL, FluidNC (Grbl_Esp32) or grbl-Mega-5X"
#: GRBL 1.1 error codes (``interface.md``, "Grbl Response Messages").
GRBL_ERRORS = {
    1: "G-code words consist of a letter and a value; letter was not found",
    2: "numeric value format is not valid or missing an expected value",
    3: "'$' system command was not recognized or supported",
    5: "homing cycle is not enabled via settings",
    8: "'$' command cannot be used unless Grbl is IDLE",
    9: "G-code locked out during alarm or jog state (home first)",
    15: "jog target exceeds machine travel",
    20: "unsupported or invalid g-code command found in block (stock GRBL has no A axis)",
    22: "feed rate has not yet been set or is undefined",
    28: "a G-code command is missing some required P or L value words",
    33: "motion command target is invalid",
}
#: GRBL 1.1 alarm codes (``interface.md``, "Alarm Message").
GRBL_ALARMS = {
    1: "hard limit triggered; position lost, re-homing required",
    2: "soft limit: motion target exceeds machine travel",
    3: "reset while in motion; position lost, re-homing required",
    4: "probe fail: probe not in the expected initial state",
    5: "probe fail: no contact within the programmed travel",
    6: "homing fail: reset during the homing cycle",
    7: "homing fail: safety door opened during homing",
    8: "homing fail: pull-off did not clear the limit switch",
    9: "homing fail: could not find the limit switch",
}

_BANNER = re.compile(r"^Grbl(?:HAL)?\s+(\S+)\s*\[.*\]$", re.IGNORECASE)
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)"
#: The documented status fields' values (interface.md, "Real-time Status Reports": ``Bf:15,128``,
#: ``Ln:99999``, ``F:500``, ``FS:500,8000``, ``Pn:XYZPDHRS``, ``Ov:100,100,100``, ``A:SFM``; the
#: document's earlier revisions show ``Ov:100,100``); the report carries no checksum, so a value of
#: another form is a report corrupted on the line. The counts allow a value more (a fork's), and
#: fields of other names (a fork's own) are kept unchecked.
_FIELD_FORMS = {
    "F": re.compile(_NUMBER),
    "FS": re.compile(rf"{_NUMBER}(?:,{_NUMBER}){{1,2}}"),
    "Bf": re.compile(r"\d+,\d+"),
    "Ln": re.compile(r"\d+"),
    "Ov": re.compile(r"\d+(?:,\d+){1,3}"),
    "Pn": re.compile(r"[A-Z]+"),
    "A": re.compile(r"[A-Z]+"),
    "WCO": re.compile(rf"{_NUMBER}(?:,{_NUMBER})*"),
}
_POSITION = re.compile(rf"{_NUMBER}(?:,{_NUMBER})*")
_STATES = ("Idle", "Run", "Hold", "Jog", "Alarm", "Door", "Check", "Home", "Sleep")
_STATE = re.compile(r"^(" + "|".join(_STATES) + r")(?::(\d))?$")
_FIELD = re.compile(r"^([A-Za-z]+):(.*)$")


def is_banner(line: str) -> re.Match[str] | None:
    """The welcome message (``Grbl 1.1h ['$' for help]``, ``GrblHAL 1.1f [...]``), matched."""
    return _BANNER.match(line)


def _floats(text: str) -> tuple[float, ...] | None:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        return None
    return values if values and all(math.isfinite(v) for v in values) else None


@dataclass(frozen=True)
class GrblStatus:
    """A parsed status report: state (and sub-state), position kind and values, other fields."""

    state: str
    substate: int | None
    kind: str
    position: tuple[float, ...]
    fields: dict[str, str] = field(default_factory=dict)

    @property
    def wco(self) -> tuple[float, ...] | None:
        return _floats(self.fields["WCO"]) if "WCO" in self.fields else None

    @property
    def pins(self) -> str:
        return self.fields.get("Pn", "")

    @classmethod
    def parse(cls, line: str) -> GrblStatus | None:
        """Parse ``<State|MPos:x,y,z,...|...>``; None when malformed (a garbled report)."""
        if not (line.startswith("<") and line.endswith(">")):
            return None
        parts = line[1:-1].split("|")
        m = _STATE.match(parts[0])
        if not m or len(parts) < 2:
            return None
        pos = _FIELD.match(parts[1])
        if not pos or pos.group(1) not in ("MPos", "WPos") or not _POSITION.fullmatch(pos.group(2)):
            return None
        values = _floats(pos.group(2))
        if values is None:
            return None
        fields = {}
        for part in parts[2:]:
            f = _FIELD.match(part)
            if not f or f.group(1) in fields:
                return None
            form = _FIELD_FORMS.get(f.group(1))
            if form is not None and not form.fullmatch(f.group(2)):
                return None
            fields[f.group(1)] = f.group(2)
        if "WCO" in fields and len(_floats(fields["WCO"]) or ()) != len(values):
            return None
        sub = int(m.group(2)) if m.group(2) is not None else None
        return cls(m.group(1), sub, pos.group(1), values, fields)


def _is_push(line: str) -> bool:
    return line.startswith(("<", "[", ">", "$")) or bool(is_banner(line))


class GrblConnection(SerialLine):
    """A GRBL 1.1 line on a pyserial port or URL (see the module notes).

    Parameters are those of `brdfval.capture.instrument.SerialLine`, and ``reset_wait_s``: how
    long to wait for the welcome message an auto-resetting board prints after the port opened
    before sending a soft reset (0: reset at once).
    """

    def __init__(
        self,
        port: str | serial.SerialBase,
        timeout: float = 0.5,
        retries: int = 3,
        log: Callable[[str, bytes], None] | None = None,
        baudrate: int = 115200,
        reset_wait_s: float = 2.0,
    ) -> None:
        super().__init__(port, timeout=timeout, retries=retries, log=log, baudrate=baudrate)
        self.banner = ""
        self.version = ""
        self.messages: list[str] = []
        self.alarm: int | None = None
        self.resets = 0
        #: values per position, from the first status report (`GrblMotion`); a report with
        #: another count was corrupted on the line (a digit turned into a comma) and is asked again
        self.axes: int | None = None
        line = self._await_banner(time.monotonic() + reset_wait_s) if reset_wait_s > 0 else None
        if line is None:
            self.soft_reset()

    def _readline(self, deadline: float) -> str | None:
        """The next line, stripped ("" for an empty line), or None when none was complete by ``deadline``."""
        raw = self._read_line_bytes(deadline)
        return raw.decode("ascii", errors="replace").strip() if raw.endswith(b"\n") else None

    def _await_banner(self, deadline: float) -> str | None:
        """Read until the welcome message (returned) and the push messages right after it."""
        while time.monotonic() < deadline:
            line = self._readline(deadline)
            if line is None:
                continue
            if line.startswith("ALARM:") and line[6:].isdigit():
                self.alarm = int(line[6:])
                continue
            m = is_banner(line)
            if not m:
                if line:
                    self.messages.append(line)
                continue
            self.banner, self.version = line, m.group(1)
            # [MSG:'$H'|'$X' to unlock] or the startup blocks follow at once (interface.md)
            while (extra := self._readline(time.monotonic() + min(0.25, self.timeout))) is not None:
                if extra:
                    self.messages.append(extra)
            return line
        return None

    def soft_reset(self) -> str:
        """Send ctrl-x and wait for the welcome message (returned)."""
        try:
            self.port.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise InstrumentDisconnected(f"serial port {self.port.port!r} failed: {exc}") from exc
        for _ in range(1 + self.retries):
            self._write(b"\x18")
            self.resets += 1
            line = self._await_banner(time.monotonic() + self.timeout)
            if line is not None:
                return line
        raise ReplyTimeout(
            f"no GRBL welcome message after a soft reset on {self.port.port!r} within {self.timeout} s: "
            + self._identify_hint()
        )

    def _identify_hint(self) -> str:
        """What the lines received say about a port that never printed GRBL's welcome message."""
        port = self.port.port
        if not self.messages:
            return (f"nothing answered: is {port!r} a GRBL controller's port (a Zaber controller: dialect "
                    f"'zaber', --dialect zaber), is it on and at {self.port.baudrate} baud?")
        first = self.messages[0]
        if any(line.startswith(("@", "!", "#")) for line in self.messages):
            return (f"{port!r} answers as a Zaber ASCII device ({first!r}): use dialect 'zaber' "
                    "(--dialect zaber)")
        return (f"what answers on {port!r} ({first!r}) is not GRBL: is it the motion controller's port "
                "(not the camera's)?")

    def _response(self, line: str, wait: float, messages: list[str]) -> str | None:
        """Read until the response to ``line``: ``"ok"``, or None (nothing, or a garbled line)."""
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            reply = self._readline(deadline)
            if reply is None:
                return None
            if reply == "":
                continue  # an empty line is a push message, never a response
            if reply == "ok":
                return reply
            if reply.startswith("error:") and reply[6:].isdigit():
                code = int(reply[6:])
                raise CommandRejected(
                    f"GRBL rejected {line!r}: error:{code} "
                    f"({GRBL_ERRORS.get(code, 'see the GRBL 1.1 error codes')})"
                )
            if reply.startswith("ALARM:") and reply[6:].isdigit():
                code = int(reply[6:])
                self.alarm = code
                raise ControllerAlarm(
                    f"GRBL alarm after {line!r}: ALARM:{code} "
                    f"({GRBL_ALARMS.get(code, 'see the GRBL 1.1 alarm codes')})"
                )
            if is_banner(reply):
                raise ControllerAlarm(f"GRBL reset itself ({reply!r}) while {line!r} was pending; re-home")
            if _is_push(reply):
                messages.append(reply)
                continue
            return None  # garbled: perhaps our response, perhaps not
        return None

    def _resync(self) -> bool:
        """Bring the stream back in step: ``$G`` and read up to its ``[GC:...]`` and ``ok``."""
        try:
            self.reader.clear()
        except InstrumentDisconnected:
            raise
        self._write(b"$G\n")
        deadline = time.monotonic() + self.timeout
        seen = False
        while time.monotonic() < deadline:
            reply = self._readline(deadline)
            if reply is None:
                return False
            if reply.startswith("[GC:"):
                seen = True
            elif reply == "ok" and seen:
                return True
        return False

    def send(self, line: str, idempotent: bool = True, timeout: float | None = None) -> list[str]:
        """Send one G-code or ``$`` line; return the push messages that came before its ``ok``.

        Raises `CommandRejected` on ``error:N``, `ControllerAlarm` on ``ALARM:N`` (or an unexpected
        reset) and `ReplyTimeout` when no ``ok`` comes (an idempotent line is resent after a
        resynchronisation, at most ``retries`` times; any other line never).
        """
        attempts = 1 + (self.retries if idempotent else 0)
        wait = self.timeout if timeout is None else timeout
        messages: list[str] = []
        for attempt in range(attempts):
            self._write((line + "\n").encode("ascii"))
            if self._response(line, wait, messages) == "ok":
                self.messages.extend(messages)
                return messages
            if attempt + 1 < attempts:
                self.retry_count += 1
                self._resync()
        kind = "idempotent, resynchronised and resent" if idempotent else "not idempotent, not resent"
        raise ReplyTimeout(f"GRBL: no 'ok' to {line!r} within {wait} s ({attempts} attempt(s), {kind})")

    def status(self) -> GrblStatus:
        """Real-time ``?`` status report (idempotent: asked again on a missing or garbled report)."""
        problem = "no status report"
        for attempt in range(1 + self.retries):
            self._write(b"?")
            deadline = time.monotonic() + self.timeout
            while time.monotonic() < deadline:
                reply = self._readline(deadline)
                if reply is None:
                    break
                if reply == "":
                    continue
                if reply.startswith("ALARM:") and reply[6:].isdigit():
                    code = int(reply[6:])
                    self.alarm = code
                    raise ControllerAlarm(f"GRBL alarm: ALARM:{code} ({GRBL_ALARMS.get(code, '?')})")
                parsed = GrblStatus.parse(reply)
                if parsed is not None and self.axes not in (None, len(parsed.position)):
                    problem = (f"garbled status report {reply!r} ({len(parsed.position)} values for "
                               f"{self.axes} axes)")
                    continue
                if parsed is not None:
                    return parsed
                if _is_push(reply) and not reply.startswith("<"):
                    self.messages.append(reply)
                    continue
                problem = f"garbled status report {reply!r}"
            if attempt < self.retries:
                self.retry_count += 1
        raise ReplyTimeout(f"GRBL: {problem} to '?' within {self.timeout} s ({1 + self.retries} attempts)")

    def read_settings(self) -> dict[int, float]:
        """``$$``: every ``$n=value`` setting, from two printouts that agree.

        GRBL's replies carry no checksum, so a corrupted digit reads as a plausible wrong
        setting (a travel, a steps-per-unit) and a corrupted line as a missing one. A printout
        counts only when every ``$`` line in it parses and the next printout is identical; at
        most ``2 + retries`` printouts are read. Raises `ReplyTimeout` naming the last problem.
        """
        previous: dict[int, float] | None = None
        problem = ""
        reads = 2 + self.retries
        for attempt in range(reads):
            current: dict[int, float] | None = {}
            for msg in self.send("$$"):
                m = re.fullmatch(r"\$(\d+)=([-+]?(?:\d+\.?\d*|\.\d+))", msg)
                if m and int(m.group(1)) not in current:
                    current[int(m.group(1))] = float(m.group(2))
                elif msg.startswith("$"):
                    problem = f"an unreadable setting line {msg!r}"
                    current = None
                    break
            if current is not None and previous is not None:
                if current == previous:
                    return current
                keys = current.keys() | previous.keys()
                changed = sorted(k for k in keys if current.get(k) != previous.get(k))
                problem = "two printouts that differ in " + ", ".join(f"${k}" for k in changed[:5])
            previous = current
            if attempt > 0 and attempt + 1 < reads:
                self.retry_count += 1
        raise ReplyTimeout(f"GRBL: no two agreeing '$$' printouts in {reads} reads: {problem}")

    def read_parameters(self) -> dict[str, tuple[float, ...]]:
        """``$#``: the coordinate systems, ``G92`` and ``TLO`` (``[G54:x,y,z]`` lines)."""
        out = {}
        for msg in self.send("$#"):
            m = re.fullmatch(r"\[([A-Z0-9]+):([-\d.,]+)(?::\d)?\]", msg)
            if m and (values := _floats(m.group(2))) is not None:
                out[m.group(1)] = values
        return out

    def feed_hold(self) -> None:
        self._write(b"!")

    def cycle_start(self) -> None:
        self._write(b"~")


class GrblMotion(MotionController):
    """The rig's four axes on a GRBL 1.1-protocol controller (one ``G90 G0`` line moves them together).

    Connection checks and set-up are described in the module notes; `description` records
    what was found (firmware, axes, the settings that matter).
    """

    def __init__(self, conn: GrblConnection, rig: Rig, configure: bool = True, **kwargs: float) -> None:
        super().__init__(rig, **kwargs)
        self.conn = conn
        self._letters = [a.letter for a in rig.axes]
        self.settings = conn.read_settings()
        first = conn.status()
        self.n_axes = len(first.position)
        conn.axes = self.n_axes
        letters = AXIS_LETTERS[: self.n_axes]
        missing = [c for c in self._letters if c not in letters]
        if self.n_axes < len(rig.axes) or missing:
            raise UnsupportedController(
                f"GRBL reports {self.n_axes} axes ({letters}) in its status report {first.kind}:"
                f"{','.join(f'{v:g}' for v in first.position)}; the rig needs axes {''.join(self._letters)}. "
                f"Stock GRBL 1.1 drives X, Y and Z only (an A word is error:20); use a build of the GRBL 1.1 "
                f"protocol with more axes ({MORE_AXES}) or give the rig's axes letters it has"
            )
        self._index = [letters.index(c) for c in self._letters]
        s = self.settings
        problems = []
        if s.get(13, 0):
            problems.append("$13=1 reports positions in inches: set $13=0")
        if not s.get(22, 0):
            problems.append(
                "$22=0: homing is disabled, so no absolute position exists: enable homing ($22=1)"
            )
        if s.get(32, 0):
            problems.append(
                "$32=1 (laser mode): G0 moves never switch the spindle/laser output on, so the light stays "
                "dark: set $32=0"
            )
        for k, a in enumerate(rig.axes):
            i = self._index[k]
            steps = s.get(100 + i)
            if steps is not None and abs(steps - a.steps_per_degree) > 1e-3 * a.steps_per_degree:
                problems.append(
                    f"${100 + i}={steps:g} steps per unit for axis {a.letter}, the rig file says "
                    f"{a.steps_per_degree:g} steps per degree for {a.name!r}"
                )
        if problems:
            raise UnsupportedController("GRBL settings cannot drive the rig: " + "; ".join(problems))
        if s.get(20, 0):  # soft limits: the rig's range must lie in the machine travel after homing
            pulloff = s.get(27, 0.0)
            for k, a in enumerate(rig.axes):
                i = self._index[k]
                if 130 + i not in s:
                    raise UnsupportedController(
                        f"GRBL reports soft limits ($20=1) but no ${130 + i} (the maximum travel of axis "
                        f"{a.letter}, {a.name!r}) in its '$$' printout: the rig's range cannot be checked"
                    )
                travel = s[130 + i] - pulloff
                lo, hi = (
                    (a.home, a.home + travel) if int(s.get(23, 0)) >> i & 1 else (a.home - travel, a.home)
                )
                if a.min_deg < lo - 1e-9 or a.max_deg > hi + 1e-9:
                    raise UnsupportedController(
                        f"axis {a.name!r} ({a.letter}): the rig's range [{a.min_deg}, {a.max_deg}] deg is "
                        f"outside the machine travel [{lo:g}, {hi:g}] deg the soft limits allow from the "
                        "home "
                        f"angle {a.home:g} (${130 + i}={s[130 + i]:g}, $27={pulloff:g}, "
                        f"$23={int(s.get(23, 0))})"
                    )
        if configure:
            for k, a in enumerate(rig.axes):
                i = self._index[k]
                for key, value in ((110 + i, a.max_speed * 60.0), (120 + i, a.accel)):
                    if abs(s.get(key, 0.0) - value) > 1e-3 * value:
                        conn.send(f"${key}={value:.3f}")
                        s[key] = round(value, 3)
        self.s_max, self.s_min = s.get(30, 1000.0), s.get(31, 0.0)
        self.wco = np.zeros(self.n_axes)
        self._stopping = False
        self._modal_pending = True
        self.last_status: GrblStatus | None = None
        self.description = {
            "firmware": conn.banner,
            "version": conn.version,
            "axes": letters,
            "settings": {
                f"${key}": s[key] for key in sorted(s) if key in (10, 13, 20, 22, 23, 27, 30, 31, 32)
            },
        }

    def sweep_support(self) -> str | None:
        # G1 moves all axes along one line at a feed rate, but GRBL plans each block's speed and
        # acceleration itself (junction deviation, per-axis limits), so the host has no profile
        # to time captures on the fly by; the status report's position at 5-10 Hz is too coarse.
        return ("GRBL: the planner sets each move's speed profile itself, so captures on the fly cannot "
                "be timed by it")

    def readback(self) -> dict[str, str]:
        return {a.name: "controller step count (GRBL status report), open loop" for a in self.rig.axes}

    def _words(self, axes: list[int], targets_deg: NDArray) -> str:
        return " ".join(f"{self._letters[k]}{float(t):.4f}" for k, t in zip(axes, targets_deg, strict=True))

    def _start_home(self) -> None:
        self.conn.send("$H", idempotent=False, timeout=self.motion_timeout_s + self.move_time_factor * 400.0)
        homes = np.array([a.home for a in self.rig.axes])
        self.conn.send("G21 G90 G54")  # units of the rig (degrees as GRBL's mm), absolute, G54
        self.conn.send("G10 L20 P1 " + self._words(list(range(len(homes))), homes))
        self._modal_pending = False
        self._update_wco()

    def _update_wco(self) -> None:
        params = self.conn.read_parameters()
        wco = np.zeros(self.n_axes)
        for name in ("G54", "G92"):
            if name in params:
                wco[: len(params[name])] += params[name][: self.n_axes]
        if "TLO" in params and self.n_axes > 2:
            wco[2] += params["TLO"][0]  # the tool length offset acts on Z
        self.wco = wco

    def _start_moves(self, axes: list[int], targets_deg: NDArray) -> None:
        if self._modal_pending:  # after a reset the parser is back at its defaults and startup blocks ran
            self.conn.send("G21 G90 G54")
            self._update_wco()
            self._modal_pending = False
        self.conn.send(f"G90 G0 {self._words(axes, targets_deg)}")

    def _poll(self) -> tuple[bool, NDArray]:
        st = self.last_status = self.conn.status()
        if st.wco is not None:
            self.wco = np.array(st.wco[: self.n_axes])
        if st.state == "Alarm" and self.homed:
            raise ControllerAlarm("GRBL is in the Alarm state (position lost or limit hit); re-home")
        if st.state == "Hold" and not self._stopping:
            raise ControllerAlarm(
                f"GRBL is in feed hold (Hold:{st.substate}): motion suspended; '~' resumes it, "
                "a reset flushes it"
            )
        if st.state in ("Door", "Sleep"):
            raise ControllerAlarm(
                f"GRBL state {st.state}:{st.substate}: safety door open or asleep; motion stopped"
            )
        if st.state == "Check":
            raise UnsupportedController("GRBL is in check mode ($C): nothing moves; leave it with $C")
        values = np.array(st.position[: self.n_axes])
        work = values if st.kind == "WPos" else values - self.wco
        positions = np.array([work[i] for i in self._index], dtype=np.float64)
        return st.state in ("Run", "Jog", "Home", "Hold"), positions

    def stop(self) -> None:
        """Feed hold, wait until stopped (``Hold:0``), then reset to flush the planner."""
        self._stopping = True
        try:
            self.conn.feed_hold()
            deadline = time.monotonic() + max(2.0, self.motion_timeout_s)
            while time.monotonic() < deadline:
                st = self.conn.status()
                if (st.state == "Hold" and st.substate == 0) or st.state in ("Idle", "Alarm"):
                    break
            self.conn.alarm = None
            self.conn.soft_reset()  # in Hold:0 the position is kept (commands.md, ctrl-x)
            if self.conn.alarm == 3:
                self.homed = False
            self._modal_pending = True
        except Exception:  # noqa: BLE001 - best effort on the way out of a fault
            pass
        finally:
            self._stopping = False

    def end_of_run_check(self) -> list[str]:
        """At the home angles, a limit pin reading triggered means steps were lost towards it
        (at least the pull-off ``$27``); returns what was found."""
        homes = np.array([a.home for a in self.rig.axes])
        self.move_to(self.rig.quantise(homes))  # its readback is a status report: the pins are in it
        pins = self.last_status.pins if self.last_status is not None else ""
        found = [a for a in self.rig.axes if a.letter in pins]
        return [
            f"limit switch of axis {a.name!r} ({a.letter}) reads triggered at its home angle {a.home:g} deg: "
            f"steps were lost towards it (at least the pull-off $27={self.settings.get(27, 0.0):g})"
            for a in found
        ]

    def close(self) -> None:
        self.conn.close()
