"""Every command failure is one line naming the file or value, and nothing is written (issue 15).

The probes of the adversarial pass, each class with its example: values a format cannot hold,
outputs in odd places, damaged inputs, non-finite arguments, images named for another format.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from brdfval.cli import EXIT_INTERNAL, main
from brdfval.data.formats import read_brdf, write_brdf
from brdfval.data.grid import TABLE_SHAPE
from brdfval.data.table import BRDFTable


def _error(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Warning" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


@pytest.fixture
def table_file(tmp_path, random_table):
    return write_brdf(random_table, tmp_path / "good.bin")


def _huge(tmp_path, value, where=(1, 2, 30, 3, 40)):
    v = np.full(TABLE_SHAPE, 0.5)
    v[where] = value
    return write_brdf(BRDFTable(v, name="huge"), tmp_path / f"huge_{value:g}.bin")


@pytest.mark.parametrize("value, half", [(1e39, False), (7e4, True), (-1e300, False)])
def test_convert_refuses_values_the_format_cannot_hold_before_writing(tmp_path, capsys, table_file,
                                                                      value, half):
    out = tmp_path / "out.exr"
    main(["convert", str(table_file), str(out)])
    before = out.read_bytes()
    capsys.readouterr()
    argv = ["convert", str(_huge(tmp_path, value)), str(out)] + (["--half"] if half else [])
    assert main(argv) == 1
    line = _error(capsys)
    assert str(out) in line and f"{value:.6g}" in line
    assert "row 126, column 184, channel G" in line  # [c=1][ti=2][pi=30][tv=3][pv=40]
    assert "theta_i index 2, phi_i 30, theta_v 3, phi_v 40" in line
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no partial file
    read_brdf(out)  # the good file is still good


def test_half_keeps_what_half_can_hold(tmp_path, capsys):
    out = tmp_path / "ok.exr"
    assert main(["convert", str(_huge(tmp_path, 6.5e4)), str(out), "--half"]) == 0
    assert read_brdf(out).values.max() == pytest.approx(6.5e4, rel=1e-3)


def test_outputs_in_odd_places_are_one_line(tmp_path, capsys, table_file):
    folder = tmp_path / "folder.exr"
    folder.mkdir()
    assert main(["convert", str(table_file), str(folder)]) == 1
    assert f"{folder}: is a folder" in _error(capsys)
    assert main(["convert", str(table_file), str(table_file / "x.exr")]) == 1
    assert f"{table_file}: is a file, not a folder" in _error(capsys)
    text = tmp_path / "notes.exr"
    text.write_text("my notes")
    assert main(["convert", str(table_file), str(text)]) == 1
    assert "exists and is not an OpenEXR file" in _error(capsys)
    assert text.read_text() == "my notes"
    assert main(["info", str(folder)]) == 1
    assert "is a folder" in _error(capsys)


def test_raw_info_of_an_npz_with_string_values(tmp_path, capsys):
    from brdfval.preprocessing.raw import raw_from_material, write_raw

    good = write_raw(raw_from_material("m076_fabric111"), tmp_path / "good.npz")
    with np.load(good) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["rgb"] = arrays["rgb"].astype(str)
    bad = tmp_path / "strings.npz"
    np.savez(bad, **arrays)
    assert main(["raw", "info", str(bad)]) == 1
    line = _error(capsys)
    assert str(bad) in line and "'rgb'" in line and "not numbers" in line


def test_negative_raw_values_are_counted_and_reported(tmp_path, capsys):
    from brdfval.preprocessing.raw import raw_from_material, write_raw

    raw = raw_from_material("m076_fabric111")
    raw.rgb[3, 4, 1] = -0.01
    raw.rgb[10, 20] = -0.02
    path = write_raw(raw, tmp_path / "negative.npz")
    assert main(["raw", "info", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["negatives"] == 4
    assert main(["resample", str(path), "--out", str(tmp_path / "t.exr"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "4 negative raw values floored" in out
    assert read_brdf(tmp_path / "t.exr").metadata["resample_raw_negatives"] == 4


@pytest.mark.parametrize("argv, option", [
    (["reconstruct", "--brdf", "a.bin", "--pattern", "p.json", "--out", "o.bin", "--smoothing", "nan"],
     "--smoothing"),
    (["reconstruct", "--brdf", "a.bin", "--pattern", "p.json", "--out", "o.bin", "--smoothing", "-1"],
     "--smoothing"),
    (["gonio-sim", "--faults", "drop=2"], "--faults"),
    (["gonio-sim", "--faults", "drop=nan"], "--faults"),
    (["gonio-sim", "--faults", "explode=0.1"], "--faults"),
    (["sample", "--method", "uniform", "--count", "0", "--out", "x.json"], "--count"),
    (["evaluate", "--out", "x", "--workers", "0"], "--workers"),
    (["raw", "synth", "--out", "x.npz", "--noise", "inf"], "--noise"),
    (["raw", "synth", "--out", "x.npz", "--seed", "-3"], "--seed"),
    (["show", "m001_paper01", "--out", "x.png", "--exposure", "0"], "--exposure"),
    (["capture", "run", "--port", "p", "--plan", "p", "--out", "o", "--white-reflectance", "1.5"],
     "--white-reflectance"),
    # method parameters of the registry: integers >= 0 (or their field's minimum), floats finite
    (["evaluate", "--out", "x", "--proposed2-batch", "0"], "--proposed2-batch"),
    (["evaluate", "--out", "x", "--oracle-candidates", "0"], "--oracle-candidates"),
    (["sample", "--method", "adaptive", "--out", "x.json", "--adaptive-passes", "-1"], "--adaptive-passes"),
    (["sample", "--method", "global", "--out", "x.json", "--global-compress", "nan"], "--global-compress"),
])
def test_numeric_arguments_are_validated_by_argparse(capsys, argv, option):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and f"argument {option}" in err.splitlines()[-1]


def test_psnr_of_huge_tables_is_a_finite_number_without_warnings(tmp_path, capsys):
    a = write_brdf(BRDFTable(np.full(TABLE_SHAPE, 1e300)), tmp_path / "a.bin")
    b = write_brdf(BRDFTable(np.full(TABLE_SHAPE, -1e300)), tmp_path / "b.bin")
    assert main(["psnr", str(a), str(b), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and float(captured.out) == pytest.approx(-6000 - 10 * np.log10(4), abs=1e-3)


def test_show_writes_the_format_its_name_says(tmp_path, capsys, table_file):
    assert main(["show", str(table_file), "--out", str(tmp_path / "x.jpg")]) == 0
    assert (tmp_path / "x.jpg").read_bytes()[:3] == b"\xff\xd8\xff"
    assert main(["show", str(table_file), "--out", str(tmp_path / "x.png")]) == 0
    assert (tmp_path / "x.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    assert main(["show", str(table_file), "--out", str(tmp_path / "x.gif")]) == 1
    assert "x.gif" in _error(capsys) and not (tmp_path / "x.gif").exists()


def test_a_bug_is_one_internal_error_line(monkeypatch, capsys, table_file):
    import brdfval.cli.files as files

    def broken(path, clamp=False):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(files, "describe", broken)
    assert main(["info", str(table_file)]) == EXIT_INTERNAL
    line = _error(capsys)
    assert "internal error: ZeroDivisionError" in line and "BRDFVAL_TRACEBACK" in line
    monkeypatch.setenv("BRDFVAL_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        main(["info", str(table_file)])


def test_a_closed_output_pipe_stops_quietly_and_a_broken_pipe_elsewhere_is_an_error(table_file, monkeypatch,
                                                                                    capsys):
    """``brdfval info x.bin | head`` whose reader has gone ends with status 141 and nothing on
    stderr (it was 'error: Broken pipe', status 1); a BrokenPipeError from anything but the
    standard output (a serial port, say) stays a one-line error."""
    import subprocess
    import sys

    from brdfval.cli import EXIT_ERROR, EXIT_STDOUT_CLOSED

    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the command writes a byte
    proc = subprocess.run([sys.executable, "-m", "brdfval", "info", str(table_file)], stdout=write_end,
                          stderr=subprocess.PIPE, text=True, timeout=300)
    os.close(write_end)
    assert proc.returncode == EXIT_STDOUT_CLOSED, proc.stderr
    assert proc.stderr.strip() == "", proc.stderr

    import brdfval.cli.files as files_cli

    def broken(_args):
        raise BrokenPipeError(32, "Broken pipe", "/dev/ttyUSB0")

    monkeypatch.setattr(files_cli, "_info", broken, raising=True)
    assert main(["info", str(table_file)]) == EXIT_ERROR
    assert "Broken pipe" in _error(capsys)
