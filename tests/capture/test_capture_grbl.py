"""Byte-replay tests of the GRBL driver (no simulator): the exchanges gnea/grbl documents.

Sources: ``doc/markdown/interface.md`` (responses ``ok``/``error:N``; push messages: welcome,
``ALARM:N``, ``[MSG:...]``, ``$N=`` settings, startup-block echoes ``>line:ok``, status reports
with the position second and other fields in any order, WCO), ``commands.md`` (``$H``, ``$#``,
``$G``, real-time ``?``, ``!``, ``~``, ctrl-x), ``settings.md`` ($10, $13, $22, $23, $27, $30-$32),
``laser_mode.md``, and the source: ``gcode.c`` (an A word is error:20 on stock GRBL),
``limits.c`` (machine position after homing), ``system.c`` (startup blocks after $H),
``doc/script/simple_stream.py`` (waits 2 s after opening for the board's reset).
"""

from __future__ import annotations

import numpy as np
import pytest
from replay import expected_protocol

from brdfval.capture.grbl import GrblConnection, GrblMotion, GrblStatus
from brdfval.capture.instrument import ControllerAlarm, ReplyTimeout, UnsupportedController
from brdfval.capture.light import GrblLaserLight
from brdfval.capture.rig import Rig

RIG = Rig.default()  # letters X, Y, Z, A; ranges 360, 85, 360, 85 deg; homed at the lower limits
BANNER = b"\r\nGrbl 1.1h ['$' for help]\r\n"
UNLOCK = b"[MSG:'$H'|'$X' to unlock]\r\n"
SPD = RIG.axes[0].steps_per_degree


def settings(axes: int = 4, **override: float) -> bytes:
    """A ``$$`` printout: the documented defaults (interface.md), axes set up for the rig."""
    s = {
        0: 10,
        1: 25,
        2: 0,
        3: 0,
        4: 0,
        5: 0,
        6: 0,
        10: 1,
        11: 0.010,
        12: 0.002,
        13: 0,
        20: 1,
        21: 0,
        22: 1,
        23: 15,
        24: 25.0,
        25: 500.0,
        26: 250,
        27: 1.0,
        30: 1000,
        31: 0,
        32: 0,
    }
    for i, a in enumerate(RIG.axes[:axes]):
        s[100 + i], s[110 + i], s[120 + i] = a.steps_per_degree, a.max_speed * 60, a.accel
        s[130 + i] = a.max_deg - a.min_deg + 1.0
    s.update({int(k[1:]): v for k, v in override.items()})
    ints = {0, 1, 2, 3, 4, 5, 6, 10, 13, 20, 21, 22, 23, 26, 30, 31, 32}
    lines = [f"${k}={int(v)}" if k in ints else f"${k}={v:.3f}" for k, v in sorted(s.items())]
    return ("\r\n".join(lines) + "\r\nok\r\n").encode()


def status(state: str, mpos, *fields: str, kind: str = "MPos") -> bytes:
    return (
        "<" + "|".join([state, f"{kind}:" + ",".join(f"{v:.3f}" for v in mpos), *fields]) + ">\r\n"
    ).encode()


#: machine position after homing towards the lower limits ($23 bits set): -$13x + $27 (limits.c)
HOMED = [-360.0, -85.0, -360.0, -85.0]
WCO = [HOMED[0] + 180.0, HOMED[1], HOMED[2] + 180.0, HOMED[3]]  # G54 from G10 L20 P1 X-180 Y0 Z-180 A0
PARAMS = (
    "[G54:"
    + ",".join(f"{v:.3f}" for v in WCO)
    + "]\r\n"
    + "".join(f"[G5{i}:0.000,0.000,0.000,0.000]\r\n" for i in range(5, 10))
    + "[G28:0.000,0.000,0.000,0.000]\r\n[G30:0.000,0.000,0.000,0.000]\r\n[G92:0.000,0.000,0.000,0.000]\r\n"
    + "[TLO:0.000]\r\n[PRB:0.000,0.000,0.000,0.000:0]\r\nok\r\n"
).encode()


def connect_script(axes: int = 4, alarm: bool = True, **override: float) -> list:
    """$$ twice (two agreeing printouts) and the first status report; the connection opens on the
    auto-reset's welcome message."""
    printout = settings(axes, **override)
    first = status("Alarm" if alarm else "Idle", [0.0] * axes)
    return [(b"$$\n", printout), (b"$$\n", printout), (b"?", first)]


def home_script(startup: bytes = b"") -> list:
    return [
        (b"$H\n", startup + b"ok\r\n"),
        (b"G21 G90 G54\n", b"ok\r\n"),
        (b"G10 L20 P1 X-180.0000 Y0.0000 Z-180.0000 A0.0000\n", b"ok\r\n"),
        (b"$#\n", PARAMS),
        (b"?", status("Idle", HOMED, "FS:0,0", "WCO:" + ",".join(f"{v:.3f}" for v in WCO))),
    ]


def grbl(port, reset_wait_s=0.2):
    conn = GrblConnection(port, timeout=0.05, retries=2, reset_wait_s=reset_wait_s)
    return GrblMotion(conn, RIG, move_time_factor=0.0, motion_timeout_s=0.5)


def test_status_reports_follow_the_documented_format():
    st = GrblStatus.parse("<Idle|MPos:0.000,-10.000,5.000|FS:0,0|WCO:0.000,1.551,5.664>")
    assert (st.state, st.kind, st.position, st.wco) == (
        "Idle",
        "MPos",
        (0.0, -10.0, 5.0),
        (0.0, 1.551, 5.664),
    )
    st = GrblStatus.parse("<Hold:1|WPos:-2.500,0.000,11.000,3.000|Pn:XZ|Ov:100,100,100|A:S|FS:12,1000>")
    assert (st.state, st.substate, st.kind, st.pins) == ("Hold", 1, "WPos", "XZ")
    assert GrblStatus.parse("<Idle|MPos:1.0,2.#,3,4>") is None
    assert GrblStatus.parse("<Idle|FS:0,0|MPos:1,2,3>") is None  # the position is always the second field



def test_status_fields_of_their_documented_form_pass_and_corrupted_ones_do_not():
    """interface.md, "Real-time Status Reports": ``F:500``, ``FS:500,8000``, ``Bf:15,128``,
    ``Ln:99999``, ``Pn:XYZADHRS`` letters, ``Ov:`` percentages (two in the document's earlier
    revisions, three in 1.1h), ``A:SFM``, fields in any order; a fork's own fields pass unchecked.
    A report with a field of another form, a WCO of another length or a field twice was corrupted
    on the line."""
    good = [
        "<Idle|MPos:0.000,0.000,0.000|FS:0,0|Ov:100,100>",
        "<Idle|MPos:0.000,0.000,0.000|F:500|Ov:100,100,100|A:SFM|Bf:15,128|Ln:99999|Pn:XZ>",
        "<Run|WPos:1.000,2.000,3.000,4.000|FS:500,8000|SD:1.2|WCO:1.000,2.000,3.000,4.000>",
    ]
    bad = [
        "<Idle|MPos:0.000,0.000,0.000|FS:&,0>",
        "<Idle|MPos:0.000,0.000,0.000|Ov:1#0,100,100>",
        "<Idle|MPos:0.000,0.000,0.000|Pn:X3>",
        "<Idle|MPos:1.000,2.000,3.000|WCO:1.000,2.000,3.000,4.000>",
        "<Idle|MPos:1.000,2.000,3.000|FS:0,0|FS:0,0>",
        "<Idle|MPos:1.000,,3.000>",
    ]
    assert all(GrblStatus.parse(x) is not None for x in good)
    assert all(GrblStatus.parse(x) is None for x in bad)


def _corrupt(printout: bytes, old: bytes, new: bytes) -> bytes:
    assert printout.count(old) == 1
    return printout.replace(old, new)


def test_settings_are_taken_from_two_agreeing_printouts():
    """A printout with an unreadable line, then one whose $130 lost a digit to noise: neither
    counts until two identical, fully readable printouts came (the third and fourth)."""
    good = settings()
    travel = f"$130={RIG.axes[0].max_deg - RIG.axes[0].min_deg + 1.0:.3f}".encode()
    exchanges = [
        (b"$$\n", _corrupt(good, b"$22=1", b"$2#=1")),
        (b"$$\n", _corrupt(good, travel, b"$130=61.000")),
        (b"$$\n", good),
        (b"$$\n", good),
        (b"?", status("Alarm", [0.0] * 4)),
    ]
    with expected_protocol(exchanges, on_open=BANNER + UNLOCK) as port:
        m = grbl(port)
    assert m.settings[130] == RIG.axes[0].max_deg - RIG.axes[0].min_deg + 1.0 and m.settings[22] == 1
    assert m.conn.retry_count == 2


def test_settings_that_never_agree_stop_with_the_difference_named():
    good = settings()
    travel = f"$130={RIG.axes[0].max_deg - RIG.axes[0].min_deg + 1.0:.3f}".encode()
    exchanges = [(b"$$\n", _corrupt(good, travel, f"$130={v}.000".encode())) for v in (361, 61, 161, 261)]
    with (
        expected_protocol(exchanges, on_open=BANNER + UNLOCK) as port,
        pytest.raises(ReplyTimeout, match=r"no two agreeing '\$\$' printouts in 4 reads: two printouts that "
                                          r"differ in \$130"),
    ):
        grbl(port)


def test_soft_limits_without_a_travel_setting_are_refused_naming_it():
    good = settings()
    travel = f"$131={RIG.axes[1].max_deg - RIG.axes[1].min_deg + 1.0:.3f}\r\n".encode()
    printout = _corrupt(good, travel, b"")
    exchanges = [(b"$$\n", printout), (b"$$\n", printout), (b"?", status("Alarm", [0.0] * 4))]
    with (
        expected_protocol(exchanges, on_open=BANNER + UNLOCK) as port,
        pytest.raises(UnsupportedController, match=r"soft limits \(\$20=1\) but no \$131 .*axis Y"),
    ):
        grbl(port)


def test_stock_three_axis_grbl_is_refused_naming_the_forks():
    exchanges = connect_script(axes=3)
    with (
        expected_protocol(exchanges, on_open=BANNER + UNLOCK) as port,
        pytest.raises(UnsupportedController, match=r"3 axes \(XYZ\).*error:20.*grblHAL"),
    ):
        grbl(port)


def test_four_axes_homed_with_push_messages_and_startup_blocks_then_work_coordinates():
    """Opening resets the board (the welcome arrives unasked: no ctrl-x); $H is answered after the
    startup blocks' echoes, with empty lines and a feedback message among them; the driver then
    sets work coordinates and moves in them (WPos = MPos - WCO)."""
    startup = b">G54:ok\r\n\r\n>G20:ok\r\n[MSG:Pgm End]\r\n"
    target = RIG.quantise([10.0, 30.0, 20.0, 45.0])
    moved = [WCO[0] + target[0], WCO[1] + target[1], WCO[2] + target[2], WCO[3] + target[3]]
    exchanges = (
        connect_script()
        + home_script(startup)
        + [
            (b"G90 G0 X10.0001 Y30.0000 Z19.9999 A45.0000\n", b"ok\r\n"),
            (b"?", status("Run", HOMED, "FS:1200,0", "Ov:100,100,100")),
            (b"?", status("Idle", moved, "FS:0,0")),
        ]
    )
    with expected_protocol(exchanges, on_open=BANNER + UNLOCK) as port:
        m = grbl(port)
        assert m.conn.banner == "Grbl 1.1h ['$' for help]" and m.conn.resets == 0
        m.home()
        got = m.move_to(target)
    assert np.allclose(got, target, atol=0.001)
    assert ">G54:ok" in m.conn.messages and "[MSG:Pgm End]" in m.conn.messages
    assert m.description["axes"] == "XYZA" and m.readback()["platform"].endswith("open loop")


def test_no_welcome_on_open_means_a_soft_reset():
    exchanges = [(b"\x18", BANNER + UNLOCK)] + connect_script()
    with expected_protocol(exchanges) as port:
        m = grbl(port, reset_wait_s=0.05)
    assert m.conn.resets == 1 and "[MSG:'$H'|'$X' to unlock]" in m.conn.messages


def test_homing_is_never_resent():
    exchanges = connect_script() + [(b"$H\n", b"")]  # no ok in time: a timeout, not a second $H
    with expected_protocol(exchanges, on_open=BANNER) as port:
        m = grbl(port)
        m.motion_timeout_s = 0.05
        with pytest.raises(ReplyTimeout, match=r"'\$H'.*not idempotent, not resent"):
            m.home()


def test_a_garbled_response_resynchronises_before_resending():
    """A garbled 'ok' cannot be told from a garbled push message: the driver sends $G, reads to its
    [GC:] and ok, and only then resends the (idempotent) line."""
    gc = b"[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]\r\nok\r\n"
    exchanges = [(b"M5\n", b"o#\r\n"), (b"$G\n", gc), (b"M5\n", b"ok\r\n")]
    with expected_protocol(exchanges, on_open=BANNER) as port:
        conn = GrblConnection(port, timeout=0.05, reset_wait_s=0.2)
        conn.send("M5")
    assert conn.retry_count == 1


@pytest.mark.parametrize(
    "override, words",
    [
        ({"$32": 1}, r"\$32=1 \(laser mode\).*light stays dark"),
        ({"$13": 1}, "inches"),
        ({"$22": 0}, "homing is disabled"),
        ({"$100": 250.0}, r"\$100=250 steps"),
    ],
)
def test_settings_that_cannot_drive_the_rig_are_refused(override, words):
    with (
        expected_protocol(connect_script(**override), on_open=BANNER + UNLOCK) as port,
        pytest.raises(UnsupportedController, match=words),
    ):
        grbl(port)


def test_speeds_are_set_from_the_rig_only_when_they_differ():
    exchanges = connect_script(**{"$110": 600.0, "$123": 10.0}) + [
        (b"$110=1200.000\n", b"ok\r\n"),
        (b"$123=3.000\n", b"ok\r\n"),
    ]
    with expected_protocol(exchanges, on_open=BANNER + UNLOCK) as port:
        grbl(port)


def test_alarms_and_rejections():
    soft = b"ALARM:2\r\n[MSG:Reset to continue]\r\n"  # interface.md: only limit alarms add this message
    exchanges = (
        connect_script()
        + home_script()
        + [
            (b"G90 G0 Y80.0000\n", soft),
            (b"G1 Q3\n", b"error:20\r\n"),
            (b"?", status("Alarm", HOMED, "FS:0,0")),
        ]
    )
    with expected_protocol(exchanges, on_open=BANNER) as port:
        m = grbl(port)
        m.home()
        with pytest.raises(ControllerAlarm, match=r"ALARM:2 \(soft limit"):
            m.conn.send("G90 G0 Y80.0000")
        with pytest.raises(Exception, match=r"error:20 \(unsupported"):
            m.conn.send("G1 Q3")
        with pytest.raises(ControllerAlarm, match="Alarm state"):
            m.positions()


def test_feed_hold_is_reported_not_waited_on_and_stop_holds_then_resets():
    exchanges = (
        connect_script()
        + home_script()
        + [
            (b"G90 G0 X10.0001\n", b"ok\r\n"),
            (b"?", status("Hold:0", HOMED, "FS:0,0")),  # a feed hold from elsewhere (a button)
            # stop(): feed hold, wait for Hold:0 (decelerated, position kept), then reset
            (b"!", b""),
            (b"?", status("Hold:1", HOMED, "FS:300,0")),
            (b"?", status("Hold:0", HOMED, "FS:0,0")),
            (b"\x18", BANNER),
        ]
    )
    with expected_protocol(exchanges, on_open=BANNER) as port:
        m = grbl(port)
        m.home()
        with pytest.raises(ControllerAlarm, match=r"feed hold \(Hold:0\)"):
            m.move_to(RIG.quantise([10.0, 0, -180, 0]))
        m.stop()
    assert m.homed  # a reset in Hold:0 keeps the position (commands.md)


def test_work_positions_and_fields_in_any_order():
    """$10=0 reports WPos; the driver takes it as it is."""
    exchanges = [
        (b"$$\n", settings(**{"$10": 0})),
        (b"$$\n", settings(**{"$10": 0})),
        (b"?", status("Alarm", [0] * 4, kind="WPos")),
    ] + home_script()[:-1]
    exchanges += [
        (
            b"?",
            b"<Idle|WPos:-180.000,0.000,-180.000,0.000|WCO:"
            + ",".join(f"{v:.3f}" for v in WCO).encode()
            + b"|FS:0,0>\r\n",
        )
    ]
    with expected_protocol(exchanges, on_open=BANNER) as port:
        m = grbl(port)
        m.home()
    assert np.allclose(m._last, RIG.quantise([-180, 0, -180, 0]), atol=0.001)


def test_light_on_the_spindle_output_scales_with_30_and_refuses_below_31():
    exchanges = [(b"M3 S128\n", b"ok\r\n"), (b"M5\n", b"ok\r\n")]
    with expected_protocol(exchanges, on_open=BANNER) as port:
        light = GrblLaserLight(GrblConnection(port, timeout=0.05, reset_wait_s=0.2), s_max=255, s_min=20)
        light.set_intensity(0.5)
        light.on()
        with pytest.raises(ValueError, match=r"S13, below .* \$31=20"):
            light.set_intensity(0.05)
        light.off()


def test_end_of_run_limit_pin_check():
    exchanges = (
        connect_script()
        + home_script()
        + [
            (b"?", status("Idle", HOMED, "FS:0,0", "Pn:Y")),
        ]
    )
    with expected_protocol(exchanges, on_open=BANNER) as port:
        m = grbl(port)
        m.home()
        found = m.end_of_run_check()
    assert len(found) == 1 and "light_elevation" in found[0] and "lost" in found[0]


@pytest.mark.parametrize(
    "on_open, words",
    [
        (b"", r"on 'replay'.*nothing answered: is 'replay' a GRBL controller's port.*--dialect zaber"),
        (b"!01 1 IDLE --\r\n", r"'replay' answers as a Zaber ASCII device.*'!01 1 IDLE --'.*dialect zaber"),
        (b"ERR unknown command\r\n", r"\('ERR unknown command'\) is not GRBL"),
    ],
    ids=["silent", "zaber", "other"],
)
def test_a_port_without_grbl_is_named_with_what_answered(on_open, words):
    """GRBL prints its welcome message after a soft reset, ctrl-x (``commands.md``, "ASCII
    Realtime Command Descriptions"; ``interface.md``, "Welcome Message"); a Zaber device ignores
    the byte (ASCII Protocol Manual: characters outside the protocol are discarded) and sends
    only its own ``@``/``!``/``#`` lines. The error says what answered and which dialect to use;
    before, it said only that no welcome message came."""
    exchanges = [(b"\x18", b"")] * 3
    with expected_protocol(exchanges, on_open=on_open) as port, pytest.raises(ReplyTimeout, match=words):
        GrblConnection(port, timeout=0.05, retries=2, reset_wait_s=0.05)


def test_a_status_report_corrupted_on_the_line_is_asked_again_not_taken_for_lost_steps():
    """GRBL's status reports carry no checksum (interface.md, "Real-time Status Reports"). A
    report whose position has a value too many (a digit turned into a comma, which read Z as -7
    for -75 and re-homed the rig for 'lost steps'), or whose ``FS:`` is not two numbers, is asked
    again; a well-formed report off the target is read once more before it counts as a miss, so
    one corrupted digit costs one '?' instead of a re-home."""
    target = RIG.quantise([10.0, 0.0, -180.0, 0.0])
    moved = [WCO[0] + target[0], HOMED[1], HOMED[2], HOMED[3]]
    torn = status("Idle", moved, "FS:0,0").replace(b"-360.000", b"-36,.000")
    assert torn.count(b",") == status("Idle", moved, "FS:0,0").count(b",") + 1
    exchanges = (
        connect_script()
        + home_script()
        + [
            (b"G90 G0 X10.0001\n", b"ok\r\n"),
            (b"?", torn),  # five values for four axes
            (b"?", status("Idle", moved, "FS:&,0")),  # a field not of its documented form
            (b"?", status("Idle", [moved[0] + 70.0, *moved[1:]], "FS:0,0")),  # one digit off: 2 -> 9
            (b"?", status("Idle", moved, "FS:0,0")),  # read again: at the target
        ]
    )
    with expected_protocol(exchanges, on_open=BANNER) as port:
        m = grbl(port)
        m.home()
        got = m.move_to(target)
    assert np.allclose(got, target, atol=0.001) and not m.recoveries
    assert m.conn.retry_count == 2
