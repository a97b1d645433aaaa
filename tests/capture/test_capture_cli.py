"""The capture command line: gonio-sim on a pty, capture plan / run / resume."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from brdfval.capture.planner import read_plan
from brdfval.capture.rig import Rig
from brdfval.capture.sim import GonioSimulator, builtin_material
from brdfval.capture.zaber import ZaberConnection, ZaberMotion
from brdfval.cli import build_parser, main
from brdfval.data.formats.pattern import SamplingPattern, write_pattern
from brdfval.data.grid import reciprocal_positions

ROOT = Path(__file__).resolve().parents[2]


def test_help_has_examples(capsys):
    parser = build_parser()
    for argv in (
        ["gonio-sim", "--help"],
        ["capture", "plan", "--help"],
        ["capture", "run", "--help"],
        ["capture", "resume", "--help"],
    ):
        with pytest.raises(SystemExit):
            parser.parse_args(argv)
        assert "example:" in capsys.readouterr().out


def test_gonio_sim_serves_a_real_pty(tmp_path):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "brdfval",
            "gonio-sim",
            "--json",
            "--material",
            "sim_anisotropic",
            "--faults",
            "drop=0.0",
        ],
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        info = json.loads(proc.stdout.readline())
        assert info["port"].startswith("/dev/") and info["url"].startswith("sim://")
        rig = Rig.default()
        motion = ZaberMotion(ZaberConnection(info["port"], timeout=2.0), rig)
        motion.home()
        got = motion.move_to(rig.quantise(np.array([10.0, 30.0, 20.0, 45.0])))
        assert np.allclose(got, [10, 30, 20, 45], atol=rig.accuracy_deg)
        motion.close()
        out, err = proc.communicate("", timeout=30)  # end of input stops it
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "virtual clock" in out


def test_plan_run_resume_commands(tmp_path, capsys):
    rng = np.random.default_rng(2)
    pattern = SamplingPattern(reciprocal_positions()[rng.choice(29161, 25, replace=False)], method="uniform")
    write_pattern(pattern, tmp_path / "pattern.json")
    assert (
        main(
            [
                "capture",
                "plan",
                "--pattern",
                str(tmp_path / "pattern.json"),
                "--out",
                str(tmp_path / "plan.json"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "25 samples" in out and "planned vs" in out
    plan = read_plan(tmp_path / "plan.json")
    assert plan.estimate["planned_s"] < plan.estimate["naive_s"]
    with GonioSimulator(builtin_material("sim_anisotropic"), plan.rig, dialect="grbl") as sim:
        assert (
            main(
                [
                    "capture",
                    "run",
                    "--port",
                    sim.url,
                    "--dialect",
                    "grbl",
                    "--plan",
                    str(tmp_path / "plan.json"),
                    "--out",
                    str(tmp_path / "run"),
                    "--quiet",
                ]
            )
            == 0
        )
        assert "25 samples" in capsys.readouterr().out
        assert main(["capture", "resume", str(tmp_path / "run"), "--quiet"]) == 0  # finished: recomputed only
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["samples"] == 25 and (tmp_path / "run" / "table.bin").exists()
    # errors name the problem and the way on
    assert main(["capture", "resume", str(tmp_path / "nothing"), "--port", "sim://none"]) == 1
    assert "run.json" in capsys.readouterr().err
    assert (
        main(
            [
                "capture",
                "run",
                "--port",
                "/dev/nonexistent-tty",
                "--camera-port",
                "/dev/nonexistent-camera",
                "--plan",
                str(tmp_path / "plan.json"),
                "--out",
                str(tmp_path / "run2"),
            ]
        )
        == 1
    )
    assert "cannot open serial port '/dev/nonexistent-" in capsys.readouterr().err
    argv = ["capture", "run", "--port", "/dev/ttyS99", "--plan", str(tmp_path / "plan.json"), "--out", "x"]
    assert main(argv) == 1
    assert "no camera: give --camera-port" in capsys.readouterr().err
    # a stock 3-axis GRBL is refused with one clear line that names the way on
    with GonioSimulator(builtin_material("sim_anisotropic"), plan.rig, dialect="grbl", grbl_axes=3) as sim:
        argv = [
            "capture",
            "run",
            "--port",
            sim.url,
            "--dialect",
            "grbl",
            "--plan",
            str(tmp_path / "plan.json"),
        ]
        assert main([*argv, "--out", str(tmp_path / "run3")]) == 1
    err = capsys.readouterr().err
    assert "3 axes (XYZ)" in err and "grblHAL" in err and "Traceback" not in err


def test_live_method_from_the_command_line(tmp_path, capsys, toy_live_method):
    rng = np.random.default_rng(3)
    pattern = SamplingPattern(reciprocal_positions()[rng.choice(29161, 2, replace=False)], method="uniform")
    write_pattern(pattern, tmp_path / "pattern.json")
    assert (
        main(
            [
                "capture",
                "plan",
                "--pattern",
                str(tmp_path / "pattern.json"),
                "--out",
                str(tmp_path / "plan.json"),
            ]
        )
        == 0
    )
    with GonioSimulator(builtin_material("sim_anisotropic"), Rig.default()) as sim:
        argv = [
            "capture",
            "run",
            "--port",
            sim.url,
            "--plan",
            str(tmp_path / "plan.json"),
            "--out",
            str(tmp_path / "live"),
            "--quiet",
            "--no-table",
            "--live",
            "toy",
            "--count",
            "120",
        ]
        assert main(argv) == 0
        assert "120 samples" in capsys.readouterr().out
        assert main(["capture", "resume", str(tmp_path / "live"), "--quiet"]) == 0
    meta = json.loads((tmp_path / "live" / "run.json").read_text())
    assert meta["live"]["method"] == "toy" and meta["source"] == "StepSource"
    assert main(argv[:-4] + ["--live", "toy"]) == 1
    assert "--live needs --count" in capsys.readouterr().err


def test_a_refused_or_failed_start_leaves_the_folders_as_they_were(tmp_path, capsys):
    """A start refused before anything is measured adds nothing: a folder of someone else's files
    gets no lock file, and a folder the command made for a controller that is not there (or is
    refused) is removed again. Before, both were left holding a ``.brdfval.lock``."""
    from brdfval.capture.planner import make_plan, write_plan

    rig = Rig.default()
    pattern = SamplingPattern(reciprocal_positions()[[5, 500, 5000]], method="uniform")
    plan = write_plan(make_plan(rig, pattern), tmp_path / "plan.json")
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "notes.txt").write_text("mine\n")
    with GonioSimulator(builtin_material("sim_anisotropic"), rig, dialect="grbl", grbl_axes=3) as sim:
        base = ["capture", "run", "--plan", str(plan), "--quiet", "--dialect", "grbl"]
        assert main([*base, "--port", sim.url, "--out", str(theirs)]) == 1
        assert "holds notes.txt, not a run's" in capsys.readouterr().err
        assert sorted(p.name for p in theirs.iterdir()) == ["notes.txt"]
        assert main([*base, "--port", sim.url, "--out", str(tmp_path / "new" / "run")]) == 1
        assert "3 axes (XYZ)" in capsys.readouterr().err
        assert main([*base, "--port", "/dev/nonexistent-tty", "--camera-port", sim.camera_port,
                     "--out", str(tmp_path / "run2")]) == 1
        assert "cannot open serial port" in capsys.readouterr().err
    assert not (tmp_path / "new").exists() and not (tmp_path / "run2").exists()


def test_resume_on_ports_that_went_away_says_they_came_from_run_json(tmp_path, capsys):
    """A resume takes its ports from run.json; when they are gone (a restarted simulator, a
    re-plugged USB adapter: a new device name) the error says where they came from and to give
    the current ones (it named only the port)."""
    from brdfval.capture.planner import make_plan, write_plan

    plan = make_plan(Rig.default(), SamplingPattern(reciprocal_positions()[[5, 500]], method="uniform"))
    run = tmp_path / "run"
    run.mkdir()
    write_plan(plan, run / "plan.json")
    meta = {"plan_digest": plan.digest(), "source": "plan", "port": "/dev/nonexistent-tty",
            "camera_port": "/dev/nonexistent-camera", "dialect": "zaber", "light_port": None}
    (run / "run.json").write_text(json.dumps(meta))
    (run / "journal.jsonl").write_text('{"type":"segment","segment":0,"t_model":0.0}\n')
    assert main(["capture", "resume", str(run), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "cannot open" in err
    assert "--port /dev/nonexistent-tty and --camera-port /dev/nonexistent-camera" in err
    assert f"come from {run / 'run.json'}: give the ports" in err
    assert (run / "journal.jsonl").read_text() == '{"type":"segment","segment":0,"t_model":0.0}\n'


def test_planning_a_global_pattern_in_the_aligned_frame_warns(tmp_path, capsys):
    """`brdfval sample --method global` writes the database's pattern in its aligned frame; the
    method turns it onto each query from the alignment slice first (global_pattern._select,
    pattern_for_query). Planned as it is, a capture measures it unturned: said, not silent."""
    positions = reciprocal_positions()[[5, 500, 5000]]
    aligned = SamplingPattern(positions, method="global", parameters={"aligned": True})
    write_pattern(aligned, tmp_path / "g.json")
    write_pattern(SamplingPattern(positions, method="uniform"), tmp_path / "u.json")
    for name, warned in (("g.json", True), ("u.json", False)):
        argv = ["capture", "plan", "--pattern", str(tmp_path / name), "--out", str(tmp_path / f"plan_{name}")]
        assert main(argv) == 0
        assert ("aligned frame, not turned onto a specimen" in capsys.readouterr().err) is warned


def test_gonio_sim_material_that_is_neither_a_file_nor_a_builtin_name(tmp_path, capsys):
    """`--material` takes a table file or a built-in name; a missing file was reported as an
    unknown built-in name only."""
    missing = tmp_path / "m003_carpet01.bin"
    assert main(["gonio-sim", "--material", str(missing), "--no-stdin"]) == 1
    assert f"{missing}: no such file (and no material named" in capsys.readouterr().err
    assert main(["gonio-sim", "--material", "m999_nothing", "--no-stdin"]) == 1
    assert "no material named 'm999_nothing' in the built-in database" in capsys.readouterr().err
