"""Reports opened in real headless Chromium (Debian's chromium through Playwright)."""

from __future__ import annotations

import csv
import json
import math
import shutil

import numpy as np
import pytest

from brdfval.errors import BRDFFormatError
from brdfval.experiments.significance import NO_INTERVAL
from brdfval.imaging import read_png
from brdfval.reports import build_report, load_results
from brdfval.reports.browser import check_page


@pytest.fixture(scope="module")
def rendered_report(tmp_path_factory, complete_results, small_db):
    from brdfval.data.database import load_database

    out = tmp_path_factory.mktemp("reports") / "small"
    index = build_report(complete_results, out, db=load_database(small_db, build=False), spp=4,
                         resolution=40, pdf=True, progress=False)
    return index


@pytest.fixture(scope="module")
def rendered_page(rendered_report, tmp_path_factory):
    """What Chromium saw of the rendered report, with a full-page screenshot; the tests read it."""
    shot = tmp_path_factory.mktemp("screenshot") / "report.png"
    return check_page(rendered_report, screenshot=shot, full_page=True), shot


def _summary(results_dir):
    return json.loads((results_dir / "summary.json").read_text())


def test_report_loads_cleanly_with_every_image(rendered_page):
    page, shot = rendered_page
    assert page.console_errors == []
    assert page.failed_requests == []
    assert page.status == "complete"
    srcs = {img["src"] for img in page.images}
    assert not page.broken_images, page.broken_images
    # figures, one mosaic and one pattern per method for each query, two rendering grids each
    assert any(s.startswith("assets/fig6") for s in srcs) and any(s.startswith("assets/fig7") for s in srcs)
    for material in ("m009_fabric01", "m121_wood01"):
        assert f"assets/mosaic_{material}.png" in srcs
        for method in ("adaptive", "uniform", "lincomb", "proposed1"):
            assert f"assets/pattern_{material}_{method}.png" in srcs
        for scene in ("sphere", "cylinder"):
            assert f"assets/render_{material}_{scene}/grid.png" in srcs
    screenshot = read_png(shot)
    assert screenshot.shape[0] > 900 and screenshot.std() > 10  # a real, non-blank page


def test_tables_hold_the_numbers_of_summary_json(rendered_page, complete_results):
    summary = _summary(complete_results)
    page, _ = rendered_page
    for table_id, key in (("summary-psnr", "mean_psnr"), ("summary-is", "instability"),
                          ("summary-seconds", "mean_seconds")):
        rows = page.tables[table_id]
        counts = rows[0][1:]
        assert counts == [str(c) for c in summary["counts"]]
        shown = {row[0]: row[1:] for row in rows[1:]}
        assert sorted(shown) == sorted(summary["methods"])
        for method, cells in shown.items():
            for count, cell in zip(counts, cells, strict=True):
                expected = summary[key][method].get(count)
                if expected is None or not math.isfinite(expected):
                    continue
                assert float(cell) == pytest.approx(expected, rel=1e-12), (table_id, method, count)
    # the category table is counted from the database index: five materials, three fabric... in total
    categories = {row[0]: row[1] for row in page.tables["category-table"][1:]}
    assert categories["total"] == "5" and categories["fabric"] == "2"
    assert "brdfval_version" in " ".join(r[0] for r in page.tables["provenance-table"]) or \
        "report_brdfval_version" in " ".join(r[0] for r in page.tables["provenance-table"])


def test_best_method_per_column_is_marked(rendered_report, complete_results):
    summary = _summary(complete_results)
    html = rendered_report.read_text()
    for count in summary["counts"]:
        ranked = {m: v[str(count)] for m, v in summary["mean_psnr"].items()
                  if m not in ("adaptive", "oracle") and v.get(str(count)) is not None}
        best = max(ranked, key=ranked.get)
        marker = f'class="best" data-count="{count}" data-value="{float(ranked[best])!r}"'
        assert marker in html


def test_which_differences_are_real(rendered_report, rendered_page, complete_results):
    """The report shows evaluate's paired statistics: which method per category and count (with
    its interval and the methods it does not beat), every pair's test, and marks only the
    differences that hold."""
    summary = _summary(complete_results)
    stats = summary["statistics"]
    page, _ = rendered_page
    rows = page.tables["recommendations"]
    assert rows[0][1:] == [f"{c} samples" for c in summary["counts"]]
    shown = {row[0]: row[1:] for row in rows[1:]}
    assert set(shown) == {r["scope"] for r in stats["recommendations"]} >= {"all materials", "fabric", "wood"}
    for r in stats["recommendations"]:
        cell = shown[r["scope"]][summary["counts"].index(r["count"])]
        bounds = (r["ci_low"], r["ci_high"])
        interval = (NO_INTERVAL if bounds == (None, None) else
                    "[{}, {}]".format(*("—" if x is None else f"{x:.2f}" for x in bounds)))
        assert cell.startswith(f"{r['method']} {r['mean_psnr']:.2f} dB {interval}")
        assert all(m in cell for m in r["tied"])
    for count in summary["counts"]:
        table = page.tables[f"comparisons-{count}"]
        pairs = [p for p in stats["comparisons"] if p["count"] == count]
        assert len(table) - 1 == len(pairs) == 3  # three ranked methods
        for row, p in zip(table[1:], pairs, strict=True):
            assert row[:2] == [p["method_a"], p["method_b"]]
            assert float(row[3]) == pytest.approx(p["mean_difference"], abs=5e-3)
            assert row[-1] == ("yes" if p["holds"] else "no")
        # bold in the summary: the best over all materials and every method it does not beat
        rec = next(r for r in stats["recommendations"]
                   if r["scope"] == "all materials" and r["count"] == count)
        html = rendered_report.read_text()
        for method in (rec["method"], *rec["tied"]):
            value = summary["mean_psnr"][method][str(count)]
            assert f'class="best" data-count="{count}" data-value="{float(value)!r}"' in html


def test_runs_without_recorded_statistics_get_them_computed(tmp_path, results_copy, small_db):
    from brdfval.data.database import load_database

    summary = _summary(results_copy)
    recorded = summary.pop("statistics")
    (results_copy / "summary.json").write_text(json.dumps(summary))
    index = build_report(results_copy, tmp_path / "report", db=load_database(small_db, build=False),
                         render=False, progress=False)
    shown = json.loads(index.with_name("report.json").read_text())
    page = check_page(index)
    assert len(page.tables["recommendations"]) - 1 == len({r["scope"] for r in recorded["recommendations"]})
    assert "statistics" not in shown["summary"]  # computed for the page, the run's files untouched


def test_pdf_on_request(rendered_report):
    pdf = rendered_report.with_name("report.pdf")
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF") and len(data) > 20_000


def test_partial_run_says_so_visibly(tmp_path, small_db):
    from brdfval.data.database import load_database
    from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate

    out = tmp_path / "partial"
    run_evaluate(EvaluateConfig(db=str(small_db), out=str(out), methods=["adaptive", "uniform"],
                                counts=[150], materials=["m009_fabric01", "m121_wood01"], workers=1),
                 progress=False, max_tasks=2)
    assert _summary(out)["complete"] is False
    index = build_report(out, tmp_path / "report", db=load_database(small_db, build=False), render=False,
                         progress=False)
    page = check_page(index)
    assert page.status == "partial"
    assert "PARTIAL RUN" in page.text and "missing" in page.text
    assert page.console_errors == [] and not page.broken_images


def test_failed_results_are_flagged(tmp_path, results_copy, small_db):
    from brdfval.data.database import load_database

    csv_path = results_copy / "results.csv"
    rows = list(csv.DictReader(csv_path.open()))
    rows[0]["status"], rows[0]["psnr"], rows[0]["error"] = "failed", "nan", "RuntimeError: boom"
    with csv_path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    index = build_report(results_copy, tmp_path / "report", db=load_database(small_db, build=False),
                         render=False, progress=False)
    page = check_page(index)
    assert page.status == "failed" and "FAILED RESULTS: 1" in page.text


def test_results_of_different_runs_are_refused(results_copy):
    csv_path = results_copy / "results.csv"
    with csv_path.open("a") as fh:
        fh.write("m999_other01,others,slices,150,30.0,0.1,ok,\n")
    with pytest.raises(BRDFFormatError, match="different runs"):
        load_results(results_copy)


def test_regeneration_replaces_the_folder_and_a_failed_build_keeps_the_old(
        tmp_path, results_copy, small_db, monkeypatch):
    from brdfval.data.database import load_database

    db = load_database(small_db, build=False)
    out = tmp_path / "report"
    materials = load_results(results_copy).materials
    build_report(results_copy, out, db=db, materials=materials, render=False, progress=False)
    stale = out / "assets" / f"mosaic_{materials[1]}.png"
    assert stale.is_file()
    build_report(results_copy, out, db=db, materials=materials[:1], render=False, progress=False)
    assert not stale.exists()  # written by the older report, listed in its manifest: gone
    first = (out / "index.html").read_text()

    def broken(*args, **kwargs):
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr("brdfval.rendering.compare.compare_renderings", broken)
    with pytest.raises(RuntimeError, match="renderer crashed"):
        build_report(results_copy, out, db=db, render=True, progress=False)
    assert (out / "index.html").read_text().split("Generated")[0] == first.split("Generated")[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report", "results"]


def test_report_cli(tmp_path, results_copy, small_db):
    from brdfval.cli import main

    shutil.rmtree(results_copy / "figures")
    assert main(["report", "--results", str(results_copy), "--db", str(small_db), "--out",
                 str(tmp_path / "r"), "--no-render"]) == 0
    page = check_page(tmp_path / "r" / "index.html")
    assert "holds no figures" in page.text
    assert np.all([img["naturalWidth"] > 0 for img in page.images])
