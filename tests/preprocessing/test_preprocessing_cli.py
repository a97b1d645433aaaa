"""``brdfval raw synth/info``, ``brdfval resample`` and ``brdfval align`` run end to end."""

from __future__ import annotations

import re

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.data.database import material_spec, synthesize_material
from brdfval.data.formats import read_brdf, write_brdf
from brdfval.experiments.metrics import psnr
from brdfval.preprocessing.alignment import shift_distance
from brdfval.preprocessing.raw import read_raw


def test_raw_synth_resample_align(tmp_path, capsys):
    raw_path = tmp_path / "fabric42.npz"
    assert main(["raw", "synth", "m033_fabric42", "--out", str(raw_path), "--noise", "0.01",
                 "--noise-seed", "2"]) == 0
    raw = read_raw(raw_path)
    assert raw.name == "m033_fabric42" and raw.metadata["noise_relative"] == 0.01
    assert main(["raw", "info", str(raw_path)]) == 0
    assert "m033_fabric42" in capsys.readouterr().out

    table_path = tmp_path / "fabric42.bin"
    assert main(["resample", str(raw_path), "--out", str(table_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "resampled to 6x48x6x48" in out and "highlight nodes" in out
    table = read_brdf(table_path)
    truth = synthesize_material("m033_fabric42")
    plain_path = tmp_path / "plain.bin"
    assert main(["resample", str(raw_path), "--out", str(plain_path), "--quiet", "--no-highlights"]) == 0
    assert "0 highlight nodes" in capsys.readouterr().out
    assert psnr(truth, table) > psnr(truth, read_brdf(plain_path)) > 15

    aligned_path = tmp_path / "aligned.bin"
    assert main(["align", str(table_path), "--out", str(aligned_path)]) == 0
    said = capsys.readouterr().out
    # audit 2026-12-24: it said 'relative to m076_fabric111', the name of a database table turned
    # by 98.8 degrees that `--template m076_fabric111.bin` aligns to with another shift
    assert "relative to the default template (m076_fabric111's model, unrotated)" in said
    shift = int(re.search(r"shift (\d+) steps", said).group(1))
    rotation = material_spec("m033_fabric42").rotation_deg / 7.5  # a two-highlight weave: warp or weft
    assert min(shift_distance(shift, rotation), shift_distance(shift, rotation + 12)) <= 1
    np.testing.assert_allclose(read_brdf(aligned_path).values, table.rotated(-shift).values)

    turned_path = tmp_path / "turned.bin"
    write_brdf(table.rotated(5), turned_path)
    assert main(["align", str(turned_path), "--template", str(table_path)]) == 0
    assert "shift 5 steps (37.5 deg, full table)" in capsys.readouterr().out
    assert main(["align", str(table_path), "--slice"]) == 0
    assert "48-sample slice" in capsys.readouterr().out


def test_raw_synth_from_a_table_and_errors(tmp_path, capsys, random_table):
    table_path = tmp_path / "t.bin"
    write_brdf(random_table, table_path)
    assert main(["raw", "synth", "--table", str(table_path), "--out", str(tmp_path / "t.csv")]) == 0
    assert read_raw(tmp_path / "t.csv").name == "t"  # the table read from t.bin
    (tmp_path / "bad.npz").write_text("not an archive")
    assert main(["resample", str(tmp_path / "bad.npz"), "--out", str(tmp_path / "x.bin")]) == 1
    err = capsys.readouterr().err
    assert "bad.npz" in err and "not a numpy .npz archive" in err


def test_help_has_examples(capsys):
    from brdfval.cli import build_parser

    parser = build_parser()
    for argv in (["raw", "--help"], ["raw", "synth", "--help"], ["raw", "info", "--help"],
                 ["resample", "--help"], ["align", "--help"]):
        with pytest.raises(SystemExit):
            parser.parse_args(argv)
        assert "example:\n  brdfval " in capsys.readouterr().out


def test_an_unknown_kernel_is_a_usage_error_not_a_bug(tmp_path, capsys, random_table):
    """``--kernel foo`` ended in scipy's ValueError, printed as brdfval's "internal error" (70)."""
    from brdfval.errors import BRDFValueError
    from brdfval.preprocessing.resample import RBF_KERNELS, RBFSettings

    raw_path = tmp_path / "t.npz"
    write_brdf(random_table, tmp_path / "t.bin")
    assert main(["raw", "synth", "--table", str(tmp_path / "t.bin"), "--out", str(raw_path)]) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        main(["resample", str(raw_path), "--out", str(tmp_path / "x.bin"), "--kernel", "foo"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "--kernel" in err and "'foo'" in err and "cubic" in err
    assert not (tmp_path / "x.bin").exists()
    with pytest.raises(BRDFValueError, match="kernel 'foo'"):
        RBFSettings(kernel="foo")
    assert "cubic" in RBF_KERNELS and "gaussian" in RBF_KERNELS


@pytest.mark.parametrize("extra", [["--rotation", "45"], ["--seed", "3"], ["m033_fabric42"]])
def test_raw_synth_of_a_table_refuses_the_material_options(tmp_path, capsys, random_table, extra):
    """``raw synth --table t.bin --rotation 45`` wrote an unrotated measurement without a word:
    the material, its seed and its rotation belong to database materials only."""
    write_brdf(random_table, tmp_path / "t.bin")
    out = tmp_path / "t.npz"
    assert main(["raw", "synth", *extra, "--table", str(tmp_path / "t.bin"), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "--table" in err and (extra[0] if extra[0].startswith("--") else "m033_fabric42") in err
    assert not out.exists()
    assert main(["raw", "synth", "--table", str(tmp_path / "t.bin"), "--out", str(out)]) == 0


@pytest.mark.parametrize("command, out", [
    ("raw synth", "x.txt"), ("raw synth --table", "x.txt"), ("raw synth", "notes.csv"),
    ("resample", "x.txt"), ("resample", "notes.bin"), ("align", "x.png"), ("align", "notes.bin"),
])
def test_an_out_it_cannot_write_is_refused_before_the_work(tmp_path, capsys, monkeypatch, random_table,
                                                             command, out):
    """Found by the audit of 2026-12-24: ``raw synth --out x.txt`` measured the material first and
    refused the extension after; ``resample`` and ``align`` likewise resampled or searched the
    shift before refusing an ``--out`` they cannot write (another extension, someone's notes)."""
    import brdfval.cli.preprocess as cli

    write_brdf(random_table, tmp_path / "t.bin")
    assert main(["raw", "synth", "--table", str(tmp_path / "t.bin"), "--out", str(tmp_path / "t.npz")]) == 0
    (tmp_path / "notes.csv").write_text("name,category\n")
    (tmp_path / "notes.bin").write_text("my notes")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    capsys.readouterr()

    def no_work(*args, **kwargs):
        raise AssertionError("the work was done before --out was checked")

    for name in ("raw_from_material", "raw_from_table", "read_raw", "resample", "align", "read_brdf",
                 "default_template"):
        monkeypatch.setattr(cli, name, no_work)
    words = command.split()
    given = {"raw": [], "resample": [str(tmp_path / "t.npz")], "align": [str(tmp_path / "t.bin")]}[words[0]]
    if words[-1] == "--table":
        given = [str(tmp_path / "t.bin")]
    assert main([*words, *given, "--out", str(tmp_path / out)]) == 1
    err = capsys.readouterr().err
    assert str(tmp_path / out) in err and len(err.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
