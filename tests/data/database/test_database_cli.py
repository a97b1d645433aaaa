"""``brdfval db synth/list/summary/mosaics``, ``brdfval show`` and ``brdfval main``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.data.database import synthesize_material
from brdfval.data.formats import write_brdf
from brdfval.imaging import read_png

NAMES = ["m001_paper01", "m076_fabric111"]


@pytest.fixture(scope="module")
def db_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clidb") / "db"
    assert main(["db", "synth", "--out", str(folder), "--names", *NAMES, "--workers", "1", "--quiet"]) == 0
    return folder


def test_synth_reports_the_folder(db_dir, capsys):
    assert main(["db", "synth", "--out", str(db_dir), "--names", *NAMES, "--quiet"]) == 0
    out = capsys.readouterr().out
    assert str(db_dir) in out and "2 materials" in out and "seed 0" in out


def test_synth_refuses_another_seed_with_a_clear_error(db_dir, capsys):
    assert main(["db", "synth", "--out", str(db_dir), "--seed", "5", "--names", *NAMES, "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "build.json" in err and "seed 5" in err


def test_list_json_and_text(db_dir, capsys):
    assert main(["db", "list", "--db", str(db_dir), "--json", "--params"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == NAMES
    assert rows[1]["template_candidate"] and rows[1]["anisotropy"] == "strong" and rows[1]["params"]
    assert main(["db", "list", "--db", str(db_dir)]) == 0
    out = capsys.readouterr().out
    assert "m076_fabric111" in out and "[template]" in out


def test_list_without_a_built_database_lists_the_specs(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("BRDFVAL_DB", str(tmp_path / "none"))
    assert main(["db", "list"]) == 0
    out = capsys.readouterr().out
    assert "not built" in out and len([x for x in out.splitlines() if x.startswith("m")]) == 150


def test_summary_counts_table1_from_the_index(db_dir, capsys):
    assert main(["db", "summary", "--db", str(db_dir)]) == 0
    out = capsys.readouterr().out
    assert "material category" in out and "two colors" in out
    fabric = next(x for x in out.splitlines() if x.startswith("fabric"))
    assert fabric.split()[:3] == ["fabric", "1", "1"]
    assert "incomplete" in out


def test_summary_of_a_damaged_database_names_the_file(tmp_path, capsys):
    (tmp_path / "index.json").write_text("not json")
    assert main(["db", "summary", "--db", str(tmp_path)]) == 1
    assert "index.json: is not valid JSON" in capsys.readouterr().err


def test_show_a_name_and_a_file(tmp_path, capsys):
    out = tmp_path / "f.png"
    argv = ["show", "m076_fabric111", "--out", str(out), "--subspace", "60,60", "--subspace", "5,5"]
    assert main(argv) == 0
    assert main(["show", "m076_fabric111", "--out", str(tmp_path / "g.png"), "--subspace", "4,4", "5,5"]) == 0
    np.testing.assert_array_equal(read_png(tmp_path / "g.png"), read_png(out))
    img = read_png(out)
    assert img.shape[0] == 576 and img.shape[1] > 576 + 192
    assert img[:576, :576].std() > 20  # a picture, not a flat field
    table = synthesize_material("m001_paper01")
    path = write_brdf(table, tmp_path / "paper.bin")
    out2 = tmp_path / "p.png"
    assert main(["show", str(path), "--out", str(out2), "--exposure", "2", "--scale", "1"]) == 0
    img2 = read_png(out2)
    assert img2.shape == (288, 288, 3)
    assert "exposure 2" in capsys.readouterr().out
    # exposure 2, sRGB: a value v displays as encode(2 v)
    expected = np.round(255 * np.clip(2 * table.mosaic[0, 0], 0, 1) ** (1 / 2.4) * 1.055 - 0.055 * 255)
    assert np.abs(img2[0, 0].astype(float) - expected).max() <= 2


def test_show_reads_a_name_from_a_database_and_refuses_unknowns(db_dir, tmp_path, capsys):
    out = tmp_path / "x.png"
    assert main(["show", "m001_paper01", "--db", str(db_dir), "--out", str(out)]) == 0
    assert main(["show", "no_such_thing", "--out", str(out)]) == 1
    assert "not a database material name" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["show", "m001_paper01", "--out", str(out), "--subspace", "9,9"])


def test_mosaics_picture(tmp_path, capsys):
    out = tmp_path / "sheet.png"
    assert main(["db", "mosaics", "--out", str(out), "--names", "m076_fabric111", "m001_paper01"]) == 0
    img = read_png(out)
    assert img.shape[1] > img.shape[0] > 200
    assert "m076_fabric111" in capsys.readouterr().out


def test_commands_have_help_with_an_example(capsys):
    for argv in (
        ["db", "synth"],
        ["db", "import"],
        ["db", "list"],
        ["db", "summary"],
        ["db", "mosaics"],
        ["show"],
        ["main"],
    ):
        with pytest.raises(SystemExit) as stop:
            main([*argv, "--help"])
        assert stop.value.code == 0
        out = capsys.readouterr().out
        assert "example:" in out and "brdfval" in out, argv


def test_entry_point_runs_in_a_subprocess(db_dir):
    result = subprocess.run(
        [sys.executable, "-m", "brdfval", "db", "list", "--db", str(db_dir), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert [r["name"] for r in json.loads(result.stdout)] == NAMES


@pytest.mark.parametrize("command", [["db", "synth", "--names", "m001_paper01", "--quiet"],
                                     ["db", "import", "SRC", "--quiet"]])
def test_a_database_out_that_is_a_file_is_refused_by_name(tmp_path, capsys, command):
    """``--out`` naming a file ended in the bare OS message "Not a directory"."""
    source = tmp_path / "m201_fabric01.bin"
    write_brdf(synthesize_material("m001_paper01"), source)
    notes = tmp_path / "notes.txt"
    notes.write_text("keep me")
    argv = [str(source) if a == "SRC" else a for a in command]
    for out, where in ((notes, notes), (notes / "db", notes)):
        assert main([*argv, "--out", str(out)]) == 1
        err = capsys.readouterr().err
        assert f"{where}: is a file, not a folder" in err, err
        assert notes.read_text() == "keep me"
