"""Zaber ASCII protocol (firmware 6 and 7), the device side: a motion controller and a lamp on one line.

Written from Zaber's own descriptions, independently of the driver in `brdfval.capture.zaber`:

* Message format (ASCII Protocol Manual, "Message Format"; the replies `zaber.serial`'s
  ``AsciiReply`` and `zproto` parse): commands ``/[device] [axis] [id] command[:CC]``, replies
  ``@dd a [id] OK|RJ IDLE|BUSY FL data[:CC]``; the message id is echoed (two digits, as
  `zaber.serial` writes it); device and axis default to 0 (every device, every axis).
* Checksums (manual, "Checksums"; zproto ``ascii/checksum.rs``): a command's ``:CC`` is checked
  (a command that fails it is dropped); a reply carries one only while the device's
  ``comm.checksum`` setting is 1, which is off by default.
* Warning flags (manual, "Warning Flags"; zaber-motion's ``WarningFlags``): the reply shows the
  most severe active flag, faults ``F*`` before warnings ``W*`` before notices ``N*``; ``WR``
  while an axis has no reference position (not homed); latched flags (``FS``, ``WL``, ``WS``, ...)
  stay until ``warnings clear``; ``warnings`` answers ``NN FL FL ...``.
* Units (Binary Protocol Manual, Set Acceleration (Cmd 43) and Set Target Speed (Cmd 42), firmware
  6 motorized devices, the same settings ASCII calls ``accel`` and ``maxspeed``): speed data =
  microsteps/s x 1.6384, acceleration data = microsteps/s^2 x 1.6384 / 10000.
* ``pos`` is the controller's microstep count; ``encoder.pos`` (stages with an encoder) what the
  encoder measures, so only it shows steps a stepper lost.
* ``move abs POS [SPEED ACCEL]``: firmware 7 takes the move's own top speed and acceleration
  (data units as ``maxspeed`` and ``accel``) for that move only, as Zaber's ASCII clients send it
  (``move abs {pos} {vel} {acc}``); firmware 6 knows the one argument only (``BADDATA``). The
  firmware version answers ``get version`` (``firmware=``, 7.38 by default).
* Device 2 is an LED controller in the manner of Zaber's X-LCA: ``lamp on``, ``lamp off``,
  ``lamp.current`` in amperes up to ``lamp.current.max``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from brdfval.capture.sim.simulator import GonioSimulator

__all__ = ["ZaberEmulator", "SPEED_DATA_PER_USTEP_S", "ACCEL_DATA_PER_USTEP_S2", "lrc"]

#: ``maxspeed`` data per microstep/s (Cmd 42: actual speed = data / 1.6384 microsteps/s).
SPEED_DATA_PER_USTEP_S = 1.6384
#: ``accel`` data per microstep/s^2 (Cmd 43, firmware 6: actual = 10000 x data / 1.6384 microsteps/s^2).
ACCEL_DATA_PER_USTEP_S2 = 1.6384 / 10000.0


def lrc(text: str) -> str:
    """Longitudinal redundancy check: the byte sum's two's complement, two hex digits."""
    return f"{(256 - sum(text.encode('ascii')) % 256) % 256:02X}"


def _severity(flag: str) -> int:
    return {"F": 0, "W": 1, "N": 2}.get(flag[:1], 3)


class ZaberEmulator:
    """Device 1: the rig's four axes (axis numbers from ``Axis.address``); device 2: the lamp."""

    realtime: frozenset[bytes] = frozenset()

    def __init__(self, sim: GonioSimulator, lamp_max_current: float = 1.0, firmware: float = 7.38) -> None:
        self.sim = sim
        self.firmware = float(firmware)
        rig = sim.rig
        self.spd = np.array([a.steps_per_degree for a in rig.axes])
        self.home_deg = np.array([a.home for a in rig.axes])  # microstep 0: where homing leaves an axis
        self.travel = np.array([round((a.max_deg - a.home) * a.steps_per_degree) for a in rig.axes])
        self.travel_min = np.array([round((a.min_deg - a.home) * a.steps_per_degree) for a in rig.axes])
        self.encoder = np.array([a.encoder for a in rig.axes])
        self.slot = {a.address: k for k, a in enumerate(rig.axes)}  # axis number -> rig axis
        self.checksum = {1: 0, 2: 0}  # comm.checksum per device (off by default)
        self.latched: dict[tuple[int, int], set[str]] = {}
        self.lamp_on = False
        self.lamp_current = 0.0
        self.lamp_max = float(lamp_max_current)
        self._settings: dict[str, tuple[Callable[[int], str], Callable[[int, float], str | None] | None]] = {
            "pos": (self._get_pos, None),
            "encoder.pos": (self._get_encoder, None),
            "maxspeed": (self._get_speed, self._set_speed),
            "accel": (self._get_accel, self._set_accel),
            "limit.min": (lambda k: str(int(self.travel_min[k])), None),
            "limit.max": (lambda k: str(int(self.travel[k])), self._set_limit_max),
        }
        self._commands: dict[tuple[str, ...], Callable[[int, list[str]], tuple[bool, str]]] = {
            ("home",): self._home,
            ("stop",): self._stop,
            ("move", "abs"): self._move_abs,
            ("get",): self._get,
            ("set",): self._set,
            ("warnings",): self._warnings,
        }

    # --- the light a frame sees ------------------------------------------------------------------
    def light_level(self) -> float:
        return self.lamp_current / self.lamp_max if self.lamp_on else 0.0

    # --- framing --------------------------------------------------------------------------------
    def on_realtime(self, byte: bytes) -> bytes | None:  # pragma: no cover - Zaber has none
        return None

    def on_line(self, line: str) -> bytes | None:
        if not line.startswith("/"):
            return None
        body = line[1:]
        if len(body) >= 3 and body[-3] == ":":
            body, cs = body[:-3], body[-2:]
            if lrc(body) != cs.upper():
                return None  # a corrupted command is dropped; the host times out and retries
        tok = body.split()
        device = axis = 0
        mid: int | None = None
        if tok and tok[0].isdigit():
            device = int(tok.pop(0))
            if tok and tok[0].isdigit():
                axis = int(tok.pop(0))
                if tok and tok[0].isdigit():
                    mid = int(tok.pop(0))
        if device not in (0, 1, 2):
            return None
        if device == 0:  # every device answers, in address order
            return b"".join(r for d in (1, 2) if (r := self._device(d, axis, mid, tok)) is not None)
        return self._device(device, axis, mid, tok)

    def _device(self, device: int, axis: int, mid: int | None, tok: list[str]) -> bytes | None:
        if device == 2:
            ok, data = self._lamp(axis, tok)
        elif axis != 0 and axis not in self.slot:
            ok, data = False, "BADAXIS"
        else:
            ok, data = self._dispatch(axis, tok)
        return self._reply(device, axis, mid, ok, data)

    def _dispatch(self, axis: int, tok: list[str]) -> tuple[bool, str]:
        if not tok:
            return self._status(axis, [])
        for n in (2, 1):
            handler = self._commands.get(tuple(tok[:n])) if len(tok) >= n else None
            if handler is not None:
                return handler(axis, tok[n:])
        return False, "BADCOMMAND"

    def _axes(self, axis: int) -> list[int]:
        return list(range(len(self.spd))) if axis == 0 else [self.slot[axis]]

    def _flags(self, device: int, axis: int) -> list[str]:
        flags = set()
        for (d, a), latched in self.latched.items():
            if d == device and (axis == 0 or a == axis):
                flags |= latched
        if device == 1 and not all(self.sim.axes.homed[k] for k in self._axes(axis)):
            flags.add("WR")
        return sorted(flags, key=lambda f: (_severity(f), f))

    def _reply(self, device: int, axis: int, mid: int | None, ok: bool, data: str) -> bytes:
        busy = device == 1 and self.sim.axes.busy()
        flags = self._flags(device, axis)
        head = f"{device:02d} {axis}" + (f" {mid:02d}" if mid is not None else "")
        text = (
            f"{head} {'OK' if ok else 'RJ'} {'BUSY' if busy else 'IDLE'} {flags[0] if flags else '--'} {data}"
        )
        tail = f":{lrc(text)}" if self.checksum.get(device) else ""
        return f"@{text}{tail}\r\n".encode("ascii")

    # --- motion commands --------------------------------------------------------------------------
    def _status(self, axis: int, args: list[str]) -> tuple[bool, str]:
        self.sim.axes.wait_for_poll()
        return True, "0"

    def _home(self, axis: int, args: list[str]) -> tuple[bool, str]:
        self.sim.axes.home(self.home_deg)
        return True, "0"

    def _stop(self, axis: int, args: list[str]) -> tuple[bool, str]:
        self.sim.axes.halt()
        return True, "0"

    def _move_abs(self, axis: int, args: list[str]) -> tuple[bool, str]:
        if axis == 0:
            return False, "BADAXIS"
        k = self.slot[axis]
        if not self.sim.axes.homed[k]:
            return False, "BADCOMMAND"
        if len(args) not in ((1, 3) if self.firmware >= 7 else (1,)):
            return False, "BADDATA"
        try:
            steps, *profile = (int(a) for a in args)
        except ValueError:
            return False, "BADDATA"
        if not self.travel_min[k] <= steps <= self.travel[k] or any(x <= 0 for x in profile):
            return False, "BADDATA"
        if self.sim.faults.fires("reject"):
            return False, "AGAIN"
        speed = accel = None
        if profile:
            speed = profile[0] / SPEED_DATA_PER_USTEP_S / self.spd[k]
            accel = profile[1] / ACCEL_DATA_PER_USTEP_S2 / self.spd[k]
        slip = self.sim.faults.slip_steps() / self.spd[k] if self.sim.faults.fires("lost_steps") else 0.0
        self.sim.axes.start_move(
            k, self.home_deg[k] + steps / self.spd[k], slip_deg=slip, stall=self.sim.faults.fires("timeout"),
            speed=speed, accel=accel,
        )
        return True, "0"

    def _warnings(self, axis: int, args: list[str]) -> tuple[bool, str]:
        if args not in ([], ["clear"]):
            return False, "BADDATA"
        flags = self._flags(1, axis)
        if args == ["clear"]:
            for key in list(self.latched):
                if key[0] == 1 and (axis == 0 or key[1] == axis):
                    self.latched.pop(key)
        return True, " ".join([f"{len(flags):02d}", *flags])

    # --- settings -----------------------------------------------------------------------------------
    def _get(self, axis: int, args: list[str]) -> tuple[bool, str]:
        if len(args) != 1:
            return False, "BADDATA"
        name = args[0]
        if name == "comm.checksum":
            return True, str(self.checksum[1])
        if name == "system.axiscount":
            return True, str(len(self.spd))
        if name == "version":
            return True, f"{self.firmware:.2f}"
        entry = self._settings.get(name)
        if entry is None:
            return False, "BADCOMMAND"
        if name in ("pos", "encoder.pos"):
            self.sim.axes.wait_for_poll()
        values = [entry[0](k) for k in self._axes(axis)]
        if name == "encoder.pos" and "NA" in values and axis != 0:
            return False, "BADCOMMAND"
        return True, " ".join(values)

    def _set(self, axis: int, args: list[str]) -> tuple[bool, str]:
        if len(args) != 2:
            return False, "BADDATA"
        name, text = args
        try:
            value = float(text)
        except ValueError:
            return False, "BADDATA"
        if name == "comm.checksum":
            if value not in (0, 1):
                return False, "BADDATA"
            self.checksum[1] = int(value)
            return True, "0"
        entry = self._settings.get(name)
        if entry is None:
            return False, "BADCOMMAND"
        if entry[1] is None:
            return False, "BADCOMMAND"
        for k in self._axes(axis):
            problem = entry[1](k, value)
            if problem:
                return False, problem
        return True, "0"

    def _counted_steps(self, k: int) -> int:
        return int(np.rint((self.sim.axes.counted_deg()[k] - self.home_deg[k]) * self.spd[k]))

    def _get_pos(self, k: int) -> str:
        return str(self._counted_steps(k))

    def _get_encoder(self, k: int) -> str:
        if not self.encoder[k]:
            return "NA"
        return str(int(np.rint((self.sim.axes.positions_deg()[k] - self.home_deg[k]) * self.spd[k])))

    def _set_limit_max(self, k: int, value: float) -> str | None:
        if value <= 0 or value != int(value):
            return "BADDATA"
        self.travel[k] = int(value)
        return None

    def _get_speed(self, k: int) -> str:
        return str(int(round(self.sim.axes.speed[k] * self.spd[k] * SPEED_DATA_PER_USTEP_S)))

    def _set_speed(self, k: int, value: float) -> str | None:
        if value <= 0 or value != int(value):
            return "BADDATA"
        self.sim.axes.speed[k] = value / SPEED_DATA_PER_USTEP_S / self.spd[k]
        return None

    def _get_accel(self, k: int) -> str:
        return str(int(round(self.sim.axes.accel[k] * self.spd[k] * ACCEL_DATA_PER_USTEP_S2)))

    def _set_accel(self, k: int, value: float) -> str | None:
        if value <= 0 or value != int(value):
            return "BADDATA"
        self.sim.axes.accel[k] = value / ACCEL_DATA_PER_USTEP_S2 / self.spd[k]
        return None

    # --- the lamp (device 2) -------------------------------------------------------------------------
    def _lamp(self, axis: int, tok: list[str]) -> tuple[bool, str]:
        if tok == []:
            return True, "0"
        if tok == ["lamp", "on"]:
            self.lamp_on = True
            return True, "0"
        if tok == ["lamp", "off"]:
            self.lamp_on = False
            return True, "0"
        if tok[:1] == ["get"] and len(tok) == 2:
            values = {"lamp.current": self.lamp_current, "lamp.current.max": self.lamp_max}
            if tok[1] == "comm.checksum":
                return True, str(self.checksum[2])
            if tok[1] not in values:
                return False, "BADCOMMAND"
            return True, f"{values[tok[1]]:.4f}"
        if tok[:2] == ["set", "lamp.current"] and len(tok) == 3:
            try:
                value = float(tok[2])
            except ValueError:
                return False, "BADDATA"
            if not 0.0 <= value <= self.lamp_max:
                return False, "BADDATA"
            self.lamp_current = value
            return True, "0"
        if tok[:2] == ["set", "comm.checksum"] and len(tok) == 3 and tok[2] in ("0", "1"):
            self.checksum[2] = int(tok[2])
            return True, "0"
        return False, "BADCOMMAND"

    def latch(self, axis_number: int, flag: str) -> None:
        """Raise a warning flag on an axis until ``warnings clear`` (fault injection, tests)."""
        self.latched.setdefault((1, axis_number), set()).add(flag)
