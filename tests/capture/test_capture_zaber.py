"""Byte-replay tests of the Zaber ASCII driver (no simulator): the exchanges Zaber documents.

Sources for each exchange: Zaber ASCII Protocol Manual (firmware 6), "Message Format" (command
``/d a id cmd``, reply ``@dd a id OK|RJ IDLE|BUSY FL data``), "Checksums" (optional ``:CC``, the
byte sum's two's complement; replies carry it only with ``comm.checksum`` on), "Warning Flags"
(the list in zaber-motion's ``WarningFlags``); replies parsed as zaber.serial's ``AsciiReply``
and zproto's ``Reply`` do (message id echoed; zproto ``ascii/port/test.rs`` for alerts ``!``,
info ``#`` and multi-packet ``cont`` replies); units from Zaber's wiki, Set Target Speed (Cmd
42) and Set Acceleration (Cmd 43, A/X-Series firmware 6.xx).
"""

from __future__ import annotations

import os
import pty
from dataclasses import replace

import numpy as np
import pytest
from replay import expected_protocol

from brdfval.capture.instrument import (
    CommandRejected,
    ControllerAlarm,
    InstrumentDisconnected,
    ReplyTimeout,
    UnsupportedController,
    open_port,
)
from brdfval.capture.light import ZaberLamp
from brdfval.capture.rig import Rig
from brdfval.capture.zaber import ZaberConnection, ZaberMotion, ZaberReply

RIG = Rig.default()
#: the default rig's travels in microsteps (0.000234375 deg per microstep, homed at min_deg)
TRAVEL = {1: 1536000, 2: 362667, 3: 1536000, 4: 362667}


def lrc(text: str) -> str:
    """Two's complement of the byte sum, two hex digits (manual, "Checksums")."""
    return f"{(256 - sum(text.encode()) % 256) % 256:02X}"


class Script:
    """Exchanges in order, message ids counted as the driver counts them (0..99)."""

    def __init__(self, checksums: bool) -> None:
        self.items: list[tuple[bytes | None, bytes]] = []
        self.mid = 0
        self.checksums = checksums

    def reply(
        self, device: int, axis: int, text: str, mid: int | None = None, checksum: bool | None = None
    ) -> bytes:
        body = f"{device:02d} {axis} {self.mid if mid is None else mid:02d} {text}"
        with_cs = self.checksums if checksum is None else checksum
        return f"@{body}{':' + lrc(body) if with_cs else ''}\r\n".encode()

    def x(self, target: str, command: str, reply: str | bytes, **kwargs) -> Script:
        body = f"{target} {self.mid} {command}"
        d, a = (int(v) for v in target.split())
        out = reply if isinstance(reply, bytes) else self.reply(d, a, reply, **kwargs)
        self.items.append((f"/{body}:{lrc(body)}\n".encode(), out))
        self.mid = (self.mid + 1) % 100
        return self

    def connect(
        self, flag: str = "WR", checksum_setting: str = "set comm.checksum 1", configure=False
    ) -> Script:
        """What `ZaberMotion` says at connection: checksums, warnings clear, limits (, speeds)."""
        self.x("1 0", checksum_setting, f"OK IDLE {flag} 0", checksum=False)
        self.x("1 0", "warnings clear", f"OK IDLE {flag} 01 {flag}" if flag != "--" else "OK IDLE -- 00")
        for axis in (1, 2, 3, 4):
            self.x(f"1 {axis}", "get limit.min", f"OK IDLE {flag} 0")
            self.x(f"1 {axis}", "get limit.max", f"OK IDLE {flag} {TRAVEL[axis]}")
            if configure:
                a = RIG.axes[axis - 1]
                speed = int(a.max_speed * a.steps_per_degree * 1.6384)  # rounded down: never faster
                accel = max(1, int(a.accel * a.steps_per_degree * 1.6384 / 10000))
                self.x(f"1 {axis}", f"set maxspeed {speed}", f"OK IDLE {flag} 0")
                self.x(f"1 {axis}", f"set accel {accel}", f"OK IDLE {flag} 0")
        return self

    def home(self) -> Script:
        self.x("1 0", "home", "OK BUSY WR 0")
        self.x("1 0", "get pos", "OK IDLE -- 0 0 0 0")
        return self


def motion(port, checksums=True, rig=RIG, configure=False):
    return ZaberMotion(
        ZaberConnection(port, timeout=0.05, retries=2),
        rig,
        configure=configure,
        checksums=checksums,
        move_time_factor=0.0,
        motion_timeout_s=1.0,
    )


def test_reply_parsing_follows_the_message_format():
    assert ZaberReply.parse("@01 0 OK IDLE -- 0") == ZaberReply(1, 0, None, True, False, "--", "0")
    assert ZaberReply.parse("@01 1 07 OK BUSY WR 0").message_id == 7  # two-digit id, as zaber.serial writes
    assert ZaberReply.parse("@01 1 7 OK BUSY WR 0").message_id == 7
    assert ZaberReply.parse("@02 1 12 RJ IDLE -- BADDATA").data == "BADDATA"
    body = "01 0 05 OK IDLE -- 1000 2000"
    assert ZaberReply.parse(f"@{body}:{lrc(body)}").checksum == lrc(body)
    assert ZaberReply.parse(f"@{body}:{lrc(body[:-1])}") is None  # checksum mismatch: garbled
    assert ZaberReply.parse(f"@{body}", require_checksum=True) is None
    assert ZaberReply.parse("@01 0 05 OK IDEL -- 0") is None


def test_default_device_without_checksums_is_accepted():
    """comm.checksum 0 (the default): replies carry no checksum; with checksums=False they are taken
    as they come, after the driver read the setting."""
    s = Script(checksums=False).connect(checksum_setting="get comm.checksum").home()
    s.x("1 1", "move abs 810667", "OK BUSY -- 0")
    s.x("1 2", "move abs 128000", "OK BUSY -- 0")
    s.x("1 0", "get pos", "OK BUSY -- 400000 64000 0 0")
    s.x("1 0", "get pos", "OK IDLE -- 810667 128000 0 0")
    with expected_protocol(s.items) as port:
        m = motion(port, checksums=False)
        m.home()
        got = m.move_to(RIG.quantise([10.0, 30.0, -180.0, 0.0]))
    assert np.allclose(got, [10, 30, -180, 0], atol=RIG.accuracy_deg)
    assert m.readback()["platform"].endswith("open loop")


def test_device_with_checksums_has_them_verified_and_required():
    """checksums=True: the driver switches comm.checksum on; from then on a reply without a (valid)
    checksum is garbled, and an idempotent command is sent again with a new message id."""
    s = Script(checksums=True).connect().home()
    s.x("1 0", "get pos", Script(False).reply(1, 0, "OK IDLE -- 0 0 0 0", mid=s.mid))  # no checksum
    s.x("1 0", "get pos", b"@01 0 " + f"{s.mid:02d}".encode() + b" OK IDLE -- 1 0 0 0:00\r\n")  # bad one
    s.x("1 0", "get pos", "OK IDLE -- 0 0 0 0")
    with expected_protocol(s.items) as port:
        m = motion(port)
        m.home()
        assert np.allclose(m.positions(), RIG.quantise([-180, 0, -180, 0]))
    assert m.conn.retry_count == 2 and 1 in m.conn.require_checksums


def test_speed_and_acceleration_units():
    """maxspeed = microsteps/s x 1.6384, accel = microsteps/s^2 x 1.6384 / 10000, rounded down: the
    platform's 20 deg/s and 20 deg/s^2 at 4266.67 microsteps/deg go out as 139810 and 13 (1000
    times less than the x 0.16384 misreading's 13981, which would ask for 20,000 deg/s^2)."""
    s = Script(checksums=True).connect(configure=True)
    sent = b"".join(w for w, _ in s.items)
    assert b"/1 1 4 set maxspeed 139810:" in sent and b"/1 1 5 set accel 13:" in sent
    assert b"/1 2 9 set accel 2:" in sent  # light elevation: 4 deg/s^2 = 17067 microsteps/s^2
    with expected_protocol(s.items) as port:
        motion(port, configure=True)


def test_limits_are_read_and_a_rig_beyond_them_refused():
    s = Script(checksums=True)
    s.x("1 0", "set comm.checksum 1", "OK IDLE WR 0", checksum=False)
    s.x("1 0", "warnings clear", "OK IDLE WR 01 WR")
    s.x("1 1", "get limit.min", "OK IDLE WR 0")
    s.x("1 1", "get limit.max", "OK IDLE WR 768000")  # a 180-degree stage under a 360-degree axis
    with (
        expected_protocol(s.items) as port,
        pytest.raises(UnsupportedController, match=r"limit.min/limit.max \[0, 768000\]"),
    ):
        motion(port)


@pytest.mark.parametrize(
    "flag, name",
    [
        ("FS", "stalled and stopped"),
        ("FQ", "encoder error"),
        ("FH", "emergency stop"),
        ("FO", "driver disabled"),
        ("FF", "critical system error"),
        ("WS", "stalled with recovery"),
        ("WM", "displaced when stationary"),
        ("WL", "unexpected limit trigger"),
    ],
)
def test_faults_and_position_warnings_stop_the_move(flag, name):
    s = Script(checksums=True).connect().home()
    s.x("1 1", "move abs 810667", "OK BUSY -- 0")
    s.x("1 0", "get pos", f"OK IDLE {flag} 400000 0 0 0")
    s.x("1 0", "stop", f"OK IDLE {flag} 0")
    with expected_protocol(s.items) as port:
        m = motion(port)
        m.home()
        with pytest.raises(ControllerAlarm, match=f"flag {flag}.*{name}"):
            m.move_to(RIG.quantise([10.0, 0, -180, 0]))
        m.stop()


def test_warnings_are_cleared_on_connect_and_rehome_and_notices_kept():
    """Latched flags (here FS from before) are cleared with "warnings clear" and journaled; a
    voltage warning (WV) is a notice, not a fault; a re-home (lost steps) clears again."""
    s = Script(checksums=True)
    s.x("1 0", "set comm.checksum 1", "OK IDLE FS 0", checksum=False)
    s.x("1 0", "warnings clear", "OK IDLE FS 02 FS WR")
    for axis in (1, 2, 3, 4):
        s.x(f"1 {axis}", "get limit.min", "OK IDLE WR 0")
        s.x(f"1 {axis}", "get limit.max", f"OK IDLE WR {TRAVEL[axis]}")
    s.home()
    s.x("1 1", "move abs 810667", "OK BUSY WV 0")
    s.x("1 0", "get pos", "OK IDLE WV 810667 0 0 0")
    with expected_protocol(s.items) as port:
        m = motion(port)
        m.home()
        m.move_to(RIG.quantise([10.0, 0, -180, 0]))
    assert m.cleared == ["FS"] and "cleared warning flags FS" in m.recoveries[0]
    assert any("WV" in n for n in m.conn.notices)


def test_encoder_axes_are_read_back_from_encoder_pos_and_lost_steps_recovered():
    rig = replace(RIG, axes=tuple(replace(a, encoder=True) for a in RIG.axes))
    s = Script(checksums=True).connect()
    s.x("1 0", "home", "OK BUSY WR 0")
    s.x("1 0", "get pos", "OK IDLE -- 0 0 0 0")
    s.x("1 0", "get encoder.pos", "OK IDLE -- 0 0 0 0")
    s.x("1 1", "move abs 810667", "OK BUSY -- 0")
    s.x("1 0", "get pos", "OK IDLE -- 810667 0 0 0")
    s.x("1 0", "get encoder.pos", "OK IDLE -- 809467 0 0 0")  # 1200 microsteps short: slipped
    s.x("1 0", "get pos", "OK IDLE -- 810667 0 0 0")  # read again: the miss is not a corrupted reply
    s.x("1 0", "get encoder.pos", "OK IDLE -- 809467 0 0 0")
    s.x("1 0", "warnings clear", "OK IDLE -- 00")  # recovery: re-home ...
    s.x("1 0", "home", "OK BUSY WR 0")
    s.x("1 0", "get pos", "OK IDLE -- 0 0 0 0")
    s.x("1 0", "get encoder.pos", "OK IDLE -- 0 0 0 0")
    s.x("1 1", "move abs 810667", "OK BUSY -- 0")  # ... and move again
    s.x("1 0", "get pos", "OK IDLE -- 810667 0 0 0")
    s.x("1 0", "get encoder.pos", "OK IDLE -- 810667 0 0 0")
    with expected_protocol(s.items) as port:
        m = motion(port, rig=rig)
        m.home()
        got = m.move_to(rig.quantise([10.0, 0, -180, 0]))
    assert np.allclose(got[0], 10.0, atol=rig.accuracy_deg)
    assert len(m.recoveries) == 1 and "lost steps" in m.recoveries[0]
    assert m.readback()["platform"] == "encoder (encoder.pos)"


def test_rejections_retries_late_replies_alerts_and_continuations():
    s = Script(checksums=True).connect().home()
    s.x("1 1", "move abs 810667", "RJ IDLE -- AGAIN")  # "try again": retried (idempotent)
    s.x("1 1", "move abs 810667", "OK BUSY -- 0")
    late = s.reply(1, 0, "OK IDLE -- 0 0 0 0", mid=5)  # a reply to an old id is skipped
    info = b"#01 0 " + f"{s.mid:02d}".encode() + b" some info\r\n"
    s.x("1 0", "get pos", late + info + s.reply(1, 0, "OK IDLE -- 810667 0 0 0"))
    s.x("1 2", "move abs 99999999", "RJ IDLE -- BADDATA")
    with expected_protocol(s.items) as port:
        m = motion(port)
        m.home()
        m.move_to(RIG.quantise([10.0, 0, -180, 0]))
        with pytest.raises(CommandRejected, match="rejected 'move abs 99999999': BADDATA"):
            m.conn.command(1, 2, "move abs 99999999")
    assert m.conn.retry_count == 1
    # an alert carrying a fault stops the exchange; a reply split with a trailing backslash is joined
    s = Script(checksums=False)
    s.x("1 0", "get pos", b"!01 1 IDLE FS\r\n" + s.reply(1, 0, "OK IDLE -- 0"))
    s.x("1 0", "get pos", s.reply(1, 0, "OK IDLE -- 1 2\\") + b"#01 0 cont 3 4\r\n")
    with expected_protocol(s.items) as port:
        conn = ZaberConnection(port, timeout=0.05)
        with pytest.raises(ControllerAlarm, match="alert.*FS"):
            conn.command(1, 0, "get pos")
        assert conn.command(1, 0, "get pos").data == "1 2 3 4"


def test_missing_replies_are_retried_only_for_idempotent_commands():
    s = Script(checksums=False)
    s.x("1 0", "get pos", b"")
    s.x("1 0", "get pos", b"")
    s.x("1 0", "home", b"")
    with expected_protocol(s.items) as port:
        conn = ZaberConnection(port, timeout=0.02, retries=1)
        with pytest.raises(ReplyTimeout, match=r"no reply to 'get pos' within 0.02 s \(2 attempt"):
            conn.command(1, 0, "get pos")
        with pytest.raises(ReplyTimeout, match="not idempotent, not retried"):
            conn.command(1, 0, "home", idempotent=False)


def test_lamp_on_device_two():
    s = Script(checksums=True)
    s.x("2 0", "set comm.checksum 1", "OK IDLE -- 0", checksum=False)
    s.x("2 1", "lamp on", "OK IDLE -- 0")
    s.x("2 1", "set lamp.current 0.2500", "OK IDLE -- 0")
    s.x("2 1", "lamp off", "OK IDLE -- 0")
    with expected_protocol(s.items) as port:
        lamp = ZaberLamp(ZaberConnection(port, timeout=0.05))
        lamp.on()
        lamp.set_intensity(0.25)
        lamp.on()  # already on: nothing sent
        lamp.off()


def test_ports_are_opened_exclusively():
    """pyserial exclusive=True: a second connection to the same device is refused."""
    master, slave = pty.openpty()
    path = os.ttyname(slave)
    try:
        first = open_port(path)
        with pytest.raises(InstrumentDisconnected, match="in use by another connection"):
            open_port(path)
        first.close()
        open_port(path).close()  # free again once closed
    finally:
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize(
    "answer, words",
    [
        (b"error:9\r\n", r"on 'replay'.*'error:9'.*answers as a GRBL controller.*--dialect grbl"),
        (b"", r"nothing answered on 'replay': is it the motion controller's port"),
        (b"ERR unknown command\r\n", r"'ERR unknown command'\) is not a Zaber ASCII device"),
    ],
    ids=["grbl", "silent", "other"],
)
def test_a_port_without_a_zaber_device_is_named_with_what_answered(answer, words):
    """The first exchange of a connection names the port and what came back: a GRBL controller
    answers a line it cannot parse with ``error:N`` (gnea/grbl ``doc/markdown/interface.md``,
    "Grbl Response Messages"; ``error:9`` while locked in the alarm state of a power-up), never
    with a Zaber reply ``@dd a id OK|RJ ...`` (ASCII Protocol Manual, "Message Format"). Before,
    the error read "Zaber device 1 axis 0: garbled reply 'error:9'", naming neither the port nor
    the dialect the controller speaks."""
    s = Script(checksums=False)
    for _ in range(3):
        s.x("1 0", "set comm.checksum 1", answer)
    with expected_protocol(s.items) as port, pytest.raises(ReplyTimeout, match=words):
        motion(port)
