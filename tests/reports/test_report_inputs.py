"""Damaged results folders: one error naming the file and the fault, never an internal error or a
silently read number (found by the audit of 2026-12-24: a truncated ``results.csv`` row was an
internal ``TypeError`` or, cut inside its last field, read as a result with status ``ok``)."""

from __future__ import annotations

import json

import pytest

from brdfval.cli import main
from brdfval.errors import BRDFFormatError
from brdfval.reports import load_results


def test_a_results_csv_cut_inside_a_row_is_refused(results_copy):
    path = results_copy / "results.csv"
    text = path.read_text()
    cut = text.rstrip("\n").rfind(",ok,")  # inside the last row's psnr or seconds
    path.write_text(text[: cut - 3])
    with pytest.raises(BRDFFormatError, match="truncated") as info:
        load_results(results_copy)
    assert str(path) in str(info.value)


def test_a_short_row_is_refused_naming_its_line(results_copy):
    path = results_copy / "results.csv"
    lines = path.read_text().splitlines()
    lines[2] = ",".join(lines[2].split(",")[:3])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(BRDFFormatError, match="line 3 has 3 fields where the header has 8"):
        load_results(results_copy)


@pytest.mark.parametrize("damage, text", [
    (lambda s: [1, 2], "a JSON list, not an object"),
    (lambda s: {**s, "counts": ["x"]}, "'counts' holds 'x'"),
    (lambda s: {**s, "methods": "adaptive"}, "'methods' is not a list"),
    (lambda s: {**s, "mean_psnr": {"adaptive": {"150": "high"}}}, "'mean_psnr' of adaptive at 150"),
])
def test_a_malformed_summary_is_one_error_on_the_command_line(results_copy, tmp_path, capsys, damage, text):
    path = results_copy / "summary.json"
    path.write_text(json.dumps(damage(json.loads(path.read_text()))))
    assert main(["report", "--results", str(results_copy), "--out", str(tmp_path / "r"), "--no-render"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error" not in err[0] and text in err[0] and str(path) in err[0]
    assert not (tmp_path / "r").exists()


def test_figures_come_in_increasing_count_with_a_true_caption(results_copy, small_db, tmp_path):
    from brdfval.data.database import load_database
    from brdfval.reports import build_report
    from brdfval.reports.browser import check_page

    index = build_report(results_copy, tmp_path / "r", db=load_database(small_db, build=False), render=False,
                         progress=False)
    page = check_page(index)
    figures = [img["src"] for img in page.images if img["src"].startswith("assets/fig")]
    assert figures == ["assets/fig6_150.png", "assets/fig6_297.png", "assets/fig7.png"]
    assert "marker shapes" not in page.text and "coloured squares along the bottom" in page.text


def test_figure_6_of_297_comes_before_that_of_1438(tmp_path):
    from brdfval.reports.report import _run_figures

    (tmp_path / "figures").mkdir()
    for stem in ("fig7", "fig6_1438", "fig6_297", "fig6_2007", "fig6_466"):
        (tmp_path / "figures" / f"{stem}.png").write_bytes(b"png")
    assert [p.stem for p in _run_figures(tmp_path)] == ["fig6_297", "fig6_466", "fig6_1438", "fig6_2007",
                                                        "fig7"]


def test_a_misspelt_scene_is_refused_before_any_rendering(results_copy, tmp_path, monkeypatch, capsys):
    def no_reconstruction(*args, **kwargs):
        raise AssertionError("a reconstruction was made before the scene was checked")

    monkeypatch.setattr("brdfval.reports.report.reconstruct_result", no_reconstruction)
    assert main(["report", "--results", str(results_copy), "--out", str(tmp_path / "r"), "--scenes",
                 "sphere", "spehre"]) == 1
    err = capsys.readouterr().err
    assert "scene 'spehre' is neither a bundled scene" in err and "internal" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_a_database_other_than_the_runs_is_refused(results_copy, small_db, built_db, tmp_path, capsys):
    """Found by the audit of 2026-12-24: ``--db`` of another database (or the built-in one taken when
    the run's had moved) gave references, mosaics and renderings of other tables than the PSNRs'."""
    import shutil

    other = built_db(tmp_path / "other", ["m009_fabric01", "m121_wood01"])
    assert main(["report", "--results", str(results_copy), "--db", str(other), "--out", str(tmp_path / "r"),
                 "--no-render"]) == 1
    err = capsys.readouterr().err
    assert f"the database at {other} is not the one the run was scored on" in err and str(small_db) in err
    assert not (tmp_path / "r").exists()
    same = shutil.copytree(small_db, tmp_path / "copy")  # the same database elsewhere is the run's
    assert main(["report", "--results", str(results_copy), "--db", str(same), "--out", str(tmp_path / "r"),
                 "--no-render"]) == 0
