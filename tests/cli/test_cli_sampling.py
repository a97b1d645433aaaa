"""``brdfval sample | reconstruct | psnr | show-pattern`` end to end on real files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.cli.sampling import pattern_paths
from brdfval.data.database import synthesize_material
from brdfval.data.formats import read_brdf, read_pattern, write_brdf
from brdfval.data.grid import reciprocal_positions
from brdfval.experiments.metrics import psnr
from brdfval.imaging import read_png


@pytest.fixture()
def brdf_file(tmp_path):
    path = tmp_path / "m020_fabric20.bin"
    write_brdf(synthesize_material("m020_fabric20"), path)
    return path


def test_sample_reconstruct_psnr_show(tmp_path, brdf_file, capsys):
    out = tmp_path / "adaptive_{count}.json"
    assert main(["sample", "--method", "adaptive", "--count", "60", "120", "--passes", "1",
                 "--brdf", str(brdf_file), "--out", str(out)]) == 0
    p60, p120 = (read_pattern(tmp_path / f"adaptive_{c}.json") for c in (60, 120))
    assert (p60.count, p120.count) == (60, 120) and p120.method == "adaptive"

    recon = tmp_path / "recon.exr"
    assert main(["reconstruct", "--brdf", str(brdf_file), "--pattern", str(tmp_path / "adaptive_120.json"),
                 "--out", str(recon)]) == 0
    table, rebuilt = read_brdf(brdf_file), read_brdf(recon)
    np.testing.assert_allclose(rebuilt.at(p120.positions), table.at(p120.positions), rtol=1e-3)  # half EXR
    capsys.readouterr()
    assert main(["psnr", str(brdf_file), str(recon), "--quiet"]) == 0
    assert float(capsys.readouterr().out) == pytest.approx(psnr(table, rebuilt), abs=1e-3)

    png = tmp_path / "p.png"
    assert main(["show-pattern", str(tmp_path / "adaptive_120.json"), "--out", str(png),
                 "--brdf", str(brdf_file)]) == 0
    img = read_png(png)
    assert img.shape == (576, 576, 3)
    red = np.all(img == [255, 40, 40], axis=2)
    assert 120 * 4 - 12 <= red.sum() <= 120 * 4  # each sample 2x2 pixels, a few under the grid lines


def test_uniform_untuned_and_errors(tmp_path, brdf_file, capsys):
    out = tmp_path / "u.json"
    assert main(["sample", "--method", "uniform", "--untuned", "--count", "297", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["method"] == "uniform" and doc["count"] == 297
    assert main(["sample", "--method", "adaptive", "--count", "100", "--out", str(out)]) == 1
    assert "needs --brdf" in capsys.readouterr().err
    assert main(["reconstruct", "--brdf", str(brdf_file), "--pattern", str(tmp_path / "missing.json"),
                 "--out", str(tmp_path / "r.bin")]) == 1
    assert "missing.json" in capsys.readouterr().err


def test_default_counts_are_the_papers(capsys):
    with pytest.raises(SystemExit):
        main(["sample", "--help"])
    text = capsys.readouterr().out
    assert "[297, 466, 911, 1438, 2007]" in text and "example:" in text
    assert [p.name for p in pattern_paths("x.json", [297, 466])] == ["x_297.json", "x_466.json"]


@pytest.mark.parametrize("blocker", ["folder", "foreign file"])
def test_an_out_in_the_way_is_refused_before_any_sampling(tmp_path, brdf_file, capsys, monkeypatch, blocker):
    """Found by the audit of 2026-12-24: ``sample --out FOLDER`` was refused only once the pattern
    was computed (minutes for global), and a file that is not a pattern likewise."""
    from brdfval.sampling import adaptive

    def no_sampling(*args, **kwargs):
        raise AssertionError("the pattern was computed before --out was checked")

    monkeypatch.setattr(adaptive.Algorithm1, "run", no_sampling, raising=False)
    monkeypatch.setattr(adaptive.Algorithm1, "run_counts", no_sampling, raising=False)
    monkeypatch.setattr(adaptive, "adaptive_patterns", no_sampling)
    out = tmp_path / "p_{count}.json"
    target = tmp_path / "p_120.json"
    if blocker == "folder":
        target.mkdir()
    else:
        target.write_text("my notes")
    assert main(["sample", "--method", "adaptive", "--count", "60", "120", "--brdf", str(brdf_file),
                 "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert str(target) in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p_60.json").exists()


@pytest.mark.parametrize("out", ["p_{count}.bin", "p_{count}.txt", "p_{count}"])
def test_an_out_that_is_not_json_is_refused_before_any_sampling(tmp_path, brdf_file, capsys, monkeypatch,
                                                                out):
    """Found by the audit of 2026-12-24: ``sample --out p.bin`` wrote the JSON pattern under a
    table's extension (and ``p.txt`` as text), after computing it."""
    from brdfval.sampling import adaptive

    def no_sampling(*args, **kwargs):
        raise AssertionError("the pattern was computed before --out was checked")

    monkeypatch.setattr(adaptive, "adaptive_patterns", no_sampling)
    assert main(["sample", "--method", "adaptive", "--count", "60", "--brdf", str(brdf_file),
                 "--out", str(tmp_path / out)]) == 1
    err = capsys.readouterr().err
    assert "p_60" in err and "*.json" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [brdf_file.name]


def test_out_braces_other_than_count_and_repeated_counts(tmp_path, brdf_file, capsys):
    """Found by the audit of 2026-12-24: ``--out 'a{count}{x}.json'`` ended in an internal error
    (KeyError from str.format) and ``--count 60 60`` computed and wrote one file twice."""
    assert [p.name for p in pattern_paths("a{count}{x}.json", [60])] == ["a60{x}.json"]
    assert [p.name for p in pattern_paths("a{}.json", [60, 90])] == ["a{}_60.json", "a{}_90.json"]
    assert main(["sample", "--method", "adaptive", "--count", "60", "90", "60", "--brdf", str(brdf_file),
                 "--out", str(tmp_path / "a_{count}.json")]) == 1
    err = capsys.readouterr().err
    assert "--count 60 given more than once" in err and not list(tmp_path.glob("a_*"))


@pytest.mark.parametrize("command", ["reconstruct", "show-pattern"])
def test_reconstruct_and_show_pattern_check_out_before_the_work(tmp_path, brdf_file, capsys, monkeypatch,
                                                                 command):
    """Found by the audit of 2026-12-24: both read the table and the pattern (and reconstruct
    opened the database and reconstructed) before refusing an ``--out`` they cannot write."""
    import brdfval.cli.sampling as cli

    def no_work(*args, **kwargs):
        raise AssertionError("the work was done before --out was checked")

    monkeypatch.setattr(cli, "read_pattern", no_work)
    out = tmp_path / ("r.txt" if command == "reconstruct" else "p.bin")
    pattern = str(tmp_path / "p.json")
    argv = (["reconstruct", "--brdf", str(brdf_file), "--pattern", pattern, "--out", str(out)]
            if command == "reconstruct" else ["show-pattern", pattern, "--out", str(out)])
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert str(out) in err and len(err.strip().splitlines()) == 1 and not out.exists()


@pytest.mark.parametrize("argv, unused", [
    (["--method", "adaptive", "--brdf", "BRDF", "--untuned"], "--untuned"),
    (["--method", "adaptive", "--brdf", "BRDF", "--no-align"], "--no-align"),
    (["--method", "uniform", "--untuned", "--no-align"], "--no-align"),
    (["--method", "uniform", "--untuned", "--brdf", "BRDF"], "--brdf"),
])
def test_an_option_the_method_does_not_use_is_refused(tmp_path, brdf_file, capsys, argv, unused):
    """Found by the audit of 2026-12-24: ``sample --method uniform --brdf query.bin`` wrote the
    database's fixed pattern as if fitted to the query, and ``--untuned`` or ``--no-align`` with a
    method that has no such setting were ignored without a word."""
    argv = [str(brdf_file) if a == "BRDF" else a for a in argv]
    assert main(["sample", *argv, "--count", "60", "--out", str(tmp_path / "p.json")]) == 1
    err = capsys.readouterr().err
    assert f"{unused}: not used by --method {argv[1]}" in err and not (tmp_path / "p.json").exists()


def test_sample_says_which_samples_the_count_leaves_out():
    """Found by the audit of 2026-12-24: ``sample --method proposed1 --count 297 --out p1.json``
    said 'wrote p1.json (proposed1, 339 samples)', the 42 matching samples unexplained."""
    from brdfval.cli.sampling import written
    from brdfval.data.formats import SamplingPattern

    positions = reciprocal_positions()[:339]
    p1 = SamplingPattern(positions, method="proposed1", parameters={"budget": "paper", "uncounted": 42})
    assert written(p1) == ("proposed1, 339 samples: 297 counted, 42 matching samples on top (Section 7; "
                           "--proposed1-budget strict counts them)")
    assert written(SamplingPattern(positions[:297], method="adaptive")) == "adaptive, 297 samples"
