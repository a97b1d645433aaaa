"""The simulator follows the vendors' documents (raw bytes over its pty, no driver involved).

Same sources as the drivers' replay tests (test_capture_zaber.py, test_capture_grbl.py); the
simulator's constants are its own (brdfval.capture.sim.zaber / .grbl), not the drivers'.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
import serial

from brdfval.capture.rig import Rig
from brdfval.capture.sim import GonioSimulator, builtin_material

RIG = Rig.default()
BANNER = b"Grbl 1.1h ['$' for help]\r\n"
UNLOCK = b"[MSG:'$H'|'$X' to unlock]\r\n"


@pytest.fixture(scope="module")
def material():
    return builtin_material("sim_anisotropic")


def lrc(text: str) -> str:
    return f"{(256 - sum(text.encode()) % 256) % 256:02X}"


class Raw:
    """Bytes in, lines out, over the simulator's pty."""

    def __init__(self, path: str) -> None:
        self.port = serial.Serial(path, timeout=0.02)

    def ask(self, data: bytes, lines: int = 1, wait: float = 1.0) -> list[bytes]:
        self.port.write(data)
        out, deadline = [], time.monotonic() + wait
        while len(out) < lines and time.monotonic() < deadline:
            line = self.port.readline()
            if line:
                out.append(line)
        return out

    def silent(self, data: bytes) -> bool:
        return self.ask(data, wait=0.2) == []


def zcmd(body: str) -> bytes:
    return f"/{body}:{lrc(body)}\n".encode()


def test_zaber_replies_ids_checksums_units_and_flags(material):
    rig = replace(RIG, axes=tuple(replace(a, encoder=(k == 0)) for k, a in enumerate(RIG.axes)))
    with GonioSimulator(material, rig) as sim:
        z = Raw(sim.port)
        assert z.ask(b"/1 0 get comm.checksum\n") == [b"@01 0 OK IDLE WR 0\r\n"]  # no id, no checksum
        speed = round(20.0 * rig.axes[0].steps_per_degree * 1.6384)
        assert z.ask(zcmd("1 1 7 get maxspeed")) == [f"@01 1 07 OK IDLE WR {speed}\r\n".encode()]
        accel = round(20.0 * rig.axes[0].steps_per_degree * 1.6384 / 10000)
        assert z.ask(zcmd("1 1 8 get accel")) == [f"@01 1 08 OK IDLE WR {accel}\r\n".encode()]
        assert z.silent(b"/1 0 9 get pos:00\n")  # a command failing its checksum is dropped
        assert z.ask(zcmd("1 2 10 move abs 1000")) == [b"@01 2 10 RJ IDLE WR BADCOMMAND\r\n"]  # not homed
        assert z.ask(zcmd("1 0 11 set comm.checksum 1"))[0].startswith(b"@01 0 11 OK")
        reply = z.ask(zcmd("1 0 12 home"))[0].decode().strip()
        body, cs = reply[1:].rsplit(":", 1)
        assert body == "01 0 12 OK IDLE -- 0" and cs == lrc(body)  # checksums on from now
        sim.emulator.latch(1, "FS")
        assert z.ask(zcmd("1 0 13 warnings"))[0].startswith(b"@01 0 13 OK IDLE FS 01 FS:")
        assert z.ask(zcmd("1 0 14 warnings clear"))[0].startswith(
            b"@01 0 14 OK IDLE -- 01 FS:"
        )  # what it cleared
        assert z.ask(zcmd("1 0 15"))[0].startswith(b"@01 0 15 OK IDLE -- 0:")
        # steps lost on a move: pos (the count) does not show them, encoder.pos (axis 1) does
        sim.faults.faults.at["lost_steps"] = {0}
        z.ask(zcmd("1 1 16 move abs 100000"))
        pos = z.ask(zcmd("1 0 17 get pos"))[0].decode().split(":")[0].split()[-4:]
        enc = z.ask(zcmd("1 1 18 get encoder.pos"))[0].decode().split(":")[0].split()[-1]
        assert pos[0] == "100000" and enc != "100000"
        assert z.ask(zcmd("1 2 19 get encoder.pos"))[0].startswith(b"@01 2 19 RJ IDLE -- BADCOMMAND")


def grbl_sim(material, **kwargs):
    return GonioSimulator(material, RIG, dialect="grbl", **kwargs)


def test_grbl_reset_alarm_lock_homing_startup_blocks_and_machine_space(material):
    with grbl_sim(material, grbl_startup=("G54", "G20")) as sim:
        g = Raw(sim.port)
        assert g.ask(b"\x18", 3) == [
            b"\r\n",
            b"Grbl 1.1h ['$' for help]\r\n",
            b"[MSG:'$H'|'$X' to unlock]\r\n",
        ]
        assert g.ask(b"G0 X1\n") == [b"error:9\r\n"]  # locked until homed
        assert g.ask(b"$H\n", 3) == [b">G54:ok\r\n", b">G20:ok\r\n", b"ok\r\n"]  # startup blocks after $H
        # machine position after homing towards the lower limits: -$13x + $27 (= -(range + 1) + 1)
        assert g.ask(b"?") == [
            b"<Idle|MPos:-360.000,-85.000,-360.000,-85.000|FS:0,0|WCO:0.000,0.000,0.000,0.000>\r\n"
        ]
        assert g.ask(b"?")[0].endswith(b"|FS:0,0|Ov:100,100,100>\r\n")  # overrides one report later
        assert g.ask(b"G21 G90 G54\n") == [b"ok\r\n"]
        assert g.ask(b"G10 L20 P1 X-180 Y0 Z-180 A0\n") == [b"ok\r\n"]
        assert g.ask(b"?")[0].endswith(b"|WCO:-180.000,-85.000,-180.000,-85.000>\r\n")  # an offset changed
        assert g.ask(b"G90 G0 Y10 A20\n") == [b"ok\r\n"]
        assert g.ask(b"?")[0].startswith(b"<Idle|MPos:-360.000,-75.000,-360.000,-65.000|")
        assert np.allclose(sim.positions_deg(), [-180, 10, -180, 20])
        # a reset while idle keeps the position and raises no alarm; startup blocks run again
        assert g.ask(b"\x18", 4) == [b"\r\n", b"Grbl 1.1h ['$' for help]\r\n", b">G54:ok\r\n", b">G20:ok\r\n"]
        assert g.ask(b"?")[0].startswith(b"<Idle|MPos:-360.000,-75.000,-360.000,-65.000|")
        # soft limits ($20=1): a target outside machine space is ALARM:2, then only a reset is obeyed
        assert g.ask(b"G21 G90 G0 Y90\n", 2) == [b"ALARM:2\r\n", b"[MSG:Reset to continue]\r\n"]
        assert g.silent(b"G0 Y1\n")
        assert g.ask(b"\x18", 3)[2] == b"[MSG:'$H'|'$X' to unlock]\r\n"


def test_grbl_stock_three_axes_feed_hold_reset_in_motion_and_laser_mode(material):
    with grbl_sim(material, grbl_axes=3) as sim:
        g = Raw(sim.port)
        g.ask(b"\x18", 3)
        g.ask(b"$H\n")
        assert g.ask(b"G0 A10\n") == [b"error:20\r\n"]  # stock GRBL has no A axis
        assert g.ask(b"?")[0].startswith(b"<Idle|MPos:-360.000,-85.000,-360.000|")  # three values
        assert b"$103" not in b"".join(g.ask(b"$$\n", 40, wait=0.5))
    with grbl_sim(material, drift_per_hour=0.0) as sim:
        g = Raw(sim.port)
        g.ask(b"\x18", 3)
        g.ask(b"$H\n")
        g.ask(b"G0 X-300\n")
        g.port.write(b"!")
        assert g.ask(b"?")[0].startswith(b"<Hold:0|")  # held: stays so until ~ or a reset
        assert g.ask(b"?")[0].startswith(b"<Hold:0|")
        g.port.write(b"~")
        assert g.ask(b"?")[0].startswith(b"<Idle|MPos:-300.000,")  # resumed to the target
        g.ask(b"G0 X-100\n")
        sim.clock.now -= 1.0  # catch the move in flight
        # a reset in motion loses the position (mc_reset): ALARM:3, and the lock after the welcome
        assert g.ask(b"\x18", 4) == [b"ALARM:3\r\n", b"\r\n", BANNER, UNLOCK]
        # laser mode: M3 S is dark in G0, lit in G1
        g.ask(b"$H\n")
        assert g.ask(b"$32=1\n") == [b"ok\r\n"]
        g.ask(b"G0 M3 S1000\n")
        assert sim.emulator.light_level() == 0.0
        g.ask(b"G1 F100\n")
        assert sim.emulator.light_level() == 1.0


def test_the_camera_pty_client_reads_a_frame_in_chunks():
    """`RemoteSimCamera` (the camera of `capture run --camera-port`) reads a frame's reply of about
    1,100 bytes in a few chunks; with pyserial's readline it made one read call per byte, which
    made a run over the ptys 40 times slower than in-process (the README's 81 x 81 run took 14
    minutes)."""
    from brdfval.capture.sim import RemoteSimCamera

    with GonioSimulator(builtin_material("sim_anisotropic"), Rig.default()) as sim:
        camera = RemoteSimCamera(sim.camera_port)
        reads = []
        read = camera.port.read
        camera.port.read = lambda size=1: reads.append(size) or read(size)
        try:
            camera.set_exposure(0.004)
            reads.clear()
            frame = camera.capture()
        finally:
            camera.close()
    assert frame.shape[0] == 2 and frame.size >= 192
    assert len(reads) < 40, f"{len(reads)} read calls for one frame"
