"""``brdfval db import``: every format, its bad inputs, resuming, and an imported database at work."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.cli.main_job import is_foreign, plan_main_job
from brdfval.data.database import load_database, synthesize_material
from brdfval.data.formats import read_brdf, write_brdf
from brdfval.data.formats.merl import merl_sample_angles, write_merl
from brdfval.databases import import_collection, measure_material
from brdfval.errors import BRDFFormatError, BRDFValueError
from brdfval.preprocessing.raw import write_raw
from brdfval.sampling.templates import TemplateLibrary

RGL_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "rgl"  # as tests/conftest.py


def _merl_values() -> np.ndarray:
    """An isotropic glossy RGB BRDF on the MERL half/difference grid."""
    th, td, _pd = merl_sample_angles()
    lobe = 0.05 + 2.0 * np.exp(-((th / 0.2) ** 2))[:, None, None] * (1 + 0.2 * np.cos(td))[None, :, None]
    lobe = np.broadcast_to(lobe, (th.size, td.size, 180))
    return np.stack([0.9 * lobe, 0.6 * lobe, 0.4 * lobe])


@pytest.fixture(scope="module")
def sources(tmp_path_factory, built_db):
    """One file of every importable kind (UTIA tables from a measured database), and the RGL folder."""
    if not RGL_DIR.is_dir() or not list(RGL_DIR.glob("*.bsdf")):
        pytest.skip(f"real measured BRDFs not present at {RGL_DIR}")
    rgl_dir = RGL_DIR
    root = tmp_path_factory.mktemp("sources")
    db = load_database(built_db(root / "built", ["m019_fabric18", "m076_fabric111"]))
    files = root / "files"
    files.mkdir()
    write_brdf(db["m019_fabric18"].replace(name="m201_fabric01"), files / "m201_fabric01.bin")
    write_brdf(db["m076_fabric111"].rotated(5).replace(name="m202_fabric02"), files / "m202_fabric02.exr")
    write_merl(_merl_values(), files / "glossy_red.binary")
    raw = measure_material("m001_paper01")
    write_raw(raw, files / "paper_raw.npz")
    write_raw(raw, files / "paper_raw_csv.csv")
    run = files / "run_0007"  # the layout `brdfval capture run` leaves behind
    run.mkdir()
    (run / "run.json").write_text(
        json.dumps({"plan_digest": "0" * 64, "assemble": True, "material": "m203_leather01"})
    )
    table = synthesize_material("m105_leather01").values.copy()
    table[0, 0, 0, 0, 0] = -1e-4  # real measurements hold small negative values
    write_brdf(synthesize_material("m105_leather01").replace(table), run / "table.bin")
    (files / "notes.txt").write_text("not a BRDF")
    categories = root / "cats.csv"
    categories.write_text(
        "name,category,anisotropy,highlights,two_colors\n"
        "acrylic_felt_green_rgb,fabric,none,0,no\npaper_white_rgb,paper,none,0,no\n"
        "glossy_red,plastic,,,\n"
    )
    return {"rgl": rgl_dir, "files": files, "categories": categories, "built": db}


@pytest.fixture(scope="module")
def imported(tmp_path_factory, sources):
    out = tmp_path_factory.mktemp("imported") / "db"
    # the raw measurement comes as .npz and as .csv: one measurement, said once
    with pytest.warns(UserWarning, match="one measurement under several names .paper_raw = paper_raw_csv"):
        import_collection(
            [sources["rgl"], sources["files"]], out, categories=sources["categories"], progress=False
        )
    return out


def test_every_format_becomes_a_material(imported, sources):
    db = load_database(imported)
    index = json.loads((imported / "index.json").read_text())
    kinds = {m["name"]: m["source_format"] for m in index["materials"]}
    assert kinds == {
        "acrylic_felt_green_rgb": "rgl",
        "colodur_napoli_4f_rgb": "rgl",
        "paper_white_rgb": "rgl",
        "m201_fabric01": "utia-bin",
        "m202_fabric02": "utia-exr",
        "glossy_red": "merl",
        "paper_raw": "raw-npz",
        "paper_raw_csv": "raw-csv",
        "m203_leather01": "capture-run",
    }
    meta = db.metadata
    assert meta["m201_fabric01"]["category"] == "fabric"  # from the name
    assert meta["m203_leather01"]["category"] == "leather"
    assert meta["acrylic_felt_green_rgb"]["category"] == "fabric"  # from the CSV
    assert (
        meta["acrylic_felt_green_rgb"]["highlights"] == 0 and meta["paper_white_rgb"]["two_colors"] is False
    )
    assert meta["glossy_red"]["category"] == "plastic" and meta["glossy_red"]["anisotropy"] == "unknown"
    assert meta["colodur_napoli_4f_rgb"]["category"] == "unknown"
    assert index["skipped"] == [str(sources["rgl"] / "PROVENANCE.md"), str(sources["files"] / "notes.txt")]
    for name, m in meta.items():
        assert len(m["sha256"]) == 64 and len(m["source_sha256"]) == 64, name
        assert 0.0 <= m["measured_anisotropy_index"] < 1.0 and m["max_albedo"] > 0, name
    # lossless for .bin, float32 for .exr; the rotation estimate against the template
    np.testing.assert_array_equal(db["m201_fabric01"].values, sources["built"]["m019_fabric18"].values)
    np.testing.assert_allclose(
        db["m202_fabric02"].values, sources["built"]["m076_fabric111"].rotated(5).values, rtol=1e-6
    )
    template_shift = json.loads((sources["built"].path / "index.json").read_text())["materials"][1]
    assert template_shift["name"] == "m076_fabric111"
    true_steps = (template_shift["rotation_deg"] / 7.5 + 5) % 24
    assert (
        min(
            abs(meta["m202_fabric02"]["alignment_shift_steps"] - true_steps),
            24 - abs(meta["m202_fabric02"]["alignment_shift_steps"] - true_steps),
        )
        <= 1
    )
    assert meta["m203_leather01"]["clamped_negatives"] == 1 and db["m203_leather01"].values.min() == 0.0
    assert meta["paper_raw"]["resampled"].startswith("raw 81x81")
    np.testing.assert_allclose(db["paper_raw"].values, db["paper_raw_csv"].values, rtol=1e-12)
    assert meta["acrylic_felt_green_rgb"]["measured_anisotropy_index"] < 0.01  # real, isotropic
    assert meta["m202_fabric02"]["measured_anisotropy_index"] > 0.15


def test_rerunning_resumes_without_rewriting(imported, sources, tmp_path):
    copy = tmp_path / "db"
    shutil.copytree(imported, copy)
    stamps = {p.name: p.stat().st_mtime_ns for p in copy.glob("*.bin")}
    os.remove(copy / "index.json")
    (copy / "paper_raw.bin").unlink()
    import_collection(
        [sources["rgl"], sources["files"]], copy, categories=sources["categories"], progress=False
    )
    for name, stamp in stamps.items():
        if name != "paper_raw.bin":
            assert (copy / name).stat().st_mtime_ns == stamp, name
    assert load_database(copy).names == load_database(imported).names
    with pytest.raises(BRDFFormatError, match="sources"):
        import_collection([sources["rgl"]], copy, progress=False)


def test_bad_inputs_get_one_clear_error(sources, tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    table = sources["built"]["m019_fabric18"]
    write_brdf(table, one / "same.bin")
    write_brdf(table, two / "same.exr")
    out = tmp_path / "out"
    with pytest.raises(BRDFValueError, match=rf"'same'.*{one / 'same.bin'}.*{two / 'same.exr'}"):
        import_collection([one, two], out, progress=False)
    assert not out.exists()  # refused before anything was written
    short = tmp_path / "short" / "m300_fabric01.bin"
    short.parent.mkdir()
    short.write_bytes(b"\0" * 1000)
    with pytest.raises(BRDFFormatError, match=r"m300_fabric01\.bin: truncated"):
        import_collection([short.parent], tmp_path / "out2", progress=False)
    misnamed = tmp_path / "misnamed.bin"
    misnamed.write_bytes((sources["rgl"] / "paper_white_rgb.bsdf").read_bytes())
    with pytest.raises(BRDFFormatError, match=r"misnamed\.bin: is a RGL-EPFL tensor"):
        import_collection([misnamed], tmp_path / "out3", progress=False)
    nothing = tmp_path / "nothing"
    nothing.mkdir()
    (nothing / "readme.md").write_text("x")
    with pytest.raises(BRDFFormatError, match="holds nothing importable"):
        import_collection([nothing], tmp_path / "out4", progress=False)
    with pytest.raises(BRDFFormatError, match="does not exist"):
        import_collection([tmp_path / "missing.bin"], tmp_path / "out5", progress=False)
    with pytest.raises(BRDFFormatError, match="not importable"):
        import_collection([nothing / "readme.md"], tmp_path / "out6", progress=False)
    with pytest.raises(BRDFValueError, match="template 'nope'"):
        import_collection([one], tmp_path / "out7", template="nope", progress=False)
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("name,class\nsame,fabric\n")
    with pytest.raises(BRDFFormatError, match=r"bad\.csv: columns must be name,category"):
        import_collection([one], tmp_path / "out8", categories=bad_csv, progress=False)
    bad_csv.write_text("name,category,highlights\nsame,fabric,three\n")
    with pytest.raises(BRDFFormatError, match="line 2: highlights 'three'"):
        import_collection([one], tmp_path / "out9", categories=bad_csv, progress=False)
    with pytest.raises(BRDFFormatError, match="kind 'built-in'"):  # never into the built-in database
        import_collection([one], sources["built"].path, progress=False)


def test_cli_import_and_its_errors(sources, tmp_path, capsys):
    out = tmp_path / "cli"
    assert (
        main(
            [
                "db",
                "import",
                str(sources["files"] / "m201_fabric01.bin"),
                str(sources["rgl"]),
                "--out",
                str(out),
                "--template",
                "m201_fabric01",
                "--quiet",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "imported 4 materials" in text and "skipped 1 file" in text
    db = load_database(out)
    assert db.template == "m201_fabric01" and db.metadata["m201_fabric01"]["alignment_shift_steps"] == 0
    library = TemplateLibrary.from_database(db)  # the template methods align to the same template
    np.testing.assert_array_equal(library.template.values, db["m201_fabric01"].values)
    assert library.shifts[library.index("m201_fabric01")] == 0
    assert main(["db", "summary", "--db", str(out)]) == 0
    summary = capsys.readouterr().out
    assert "imported:" in summary and "leave-one-out" in summary and "unknown" in summary
    assert main(["db", "list", "--db", str(out)]) == 0
    assert "paper_white_rgb" in capsys.readouterr().out
    assert main(["db", "import", str(tmp_path / "none.bin"), "--out", str(tmp_path / "x")]) == 1
    err = capsys.readouterr().err
    assert "none.bin: does not exist" in err and "Traceback" not in err
    assert main(["show", "paper_white_rgb", "--db", str(out), "--out", str(tmp_path / "p.png")]) == 0


def test_evaluate_and_report_on_an_imported_database(imported, tmp_path):
    """The real RGL measurements and exported UTIA tables, through evaluate and a rendered report
    opened in headless Chromium."""
    from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate
    from brdfval.reports import build_report
    from brdfval.reports.browser import check_page

    names = [
        "acrylic_felt_green_rgb",
        "colodur_napoli_4f_rgb",
        "paper_white_rgb",
        "m201_fabric01",
        "m202_fabric02",
    ]
    small = tmp_path / "small"
    import_collection([load_database(imported).metadata[n]["source"] for n in names], small, progress=False)
    results = tmp_path / "results"
    run_evaluate(
        EvaluateConfig(
            db=str(small),
            out=str(results),
            methods=["adaptive", "lincomb", "proposed1"],
            counts=[297],
            materials=["paper_white_rgb", "m202_fabric02"],
            workers=1,
        ),
        progress=False,
    )
    summary = json.loads((results / "summary.json").read_text())
    assert summary["complete"] is True
    index = build_report(
        results,
        tmp_path / "report",
        db=load_database(small),
        scenes=("sphere",),
        spp=2,
        resolution=24,
        progress=False,
    )
    page = check_page(index)
    assert page.console_errors == [] and page.failed_requests == [] and not page.broken_images
    srcs = {img["src"] for img in page.images}
    assert {"assets/render_paper_white_rgb_sphere/grid.png", "assets/mosaic_m202_fabric02.png"} <= srcs
    html = index.read_text()
    assert "paper_white_rgb" in html and "m202_fabric02" in html
    assert read_brdf(small / "paper_white_rgb.bin").values.max() > 0


def test_sample_and_the_main_job_plan_take_an_imported_database(imported, tmp_path, capsys):
    out = tmp_path / "uniform.json"
    assert (
        main(["sample", "--method", "uniform", "--count", "297", "--db", str(imported), "--out", str(out)])
        == 0
    )
    assert json.loads(out.read_text())["count"] == 297
    assert is_foreign(imported) and not is_foreign(tmp_path)
    plan = plan_main_job(tmp_path, db=imported)
    assert plan.db_dir == imported and plan.database is None
    assert set(plan.queries) <= set(load_database(imported).names) and len(plan.queries) == 9


def test_db_list_json_of_an_imported_database_keeps_what_the_text_shows(imported, capsys):
    """The JSON rows of an imported database held ``rotation_deg: null`` and ``style: null``
    while the text list showed each material's rotation estimate and source format."""
    assert main(["db", "list", "--db", str(imported)]) == 0
    text = capsys.readouterr().out
    assert main(["db", "list", "--db", str(imported), "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    entries = {m["name"]: m for m in json.loads((imported / "index.json").read_text())["materials"]}
    for name, row in rows.items():
        assert row["rotation_estimate_deg"] == entries[name]["rotation_estimate_deg"]
        assert row["source_format"] == entries[name]["source_format"]
        line = next(ln for ln in text.splitlines() if ln.startswith(name + " "))
        assert f"{row['rotation_estimate_deg']:.2f}" in line and row["source_format"] in line
    assert rows["glossy_red"]["source_format"] == "merl"


def test_a_bad_source_stops_the_import_saying_how_to_resume(sources, tmp_path):
    """What was imported before a bad file is kept, and the error says how to use it: the folder
    is made from exactly these sources, so the file must be repaired in place (leaving it out is
    refused as another set of sources)."""
    folder = tmp_path / "collection"
    folder.mkdir()
    good = sources["built"]["m019_fabric18"]
    write_brdf(good, folder / "a_good.bin")
    bad = folder / "b_bad.bin"
    bad.write_bytes(b"\1" * 1000)
    out = tmp_path / "db"
    with pytest.raises(BRDFFormatError, match=r"b_bad\.bin: truncated.*1 material\(s\) already imported "
                                              r"into .*db are kept.*repair or replace this file"):
        import_collection([folder], out, progress=False)
    assert (out / "a_good.bin").is_file() and not (out / "index.json").exists()
    before = (out / "a_good.bin").stat().st_mtime_ns
    write_brdf(good.scaled(0.5), bad)  # repaired in place: the rerun resumes
    import_collection([folder], out, progress=False)
    assert load_database(out).names == ["a_good", "b_bad"]
    assert (out / "a_good.bin").stat().st_mtime_ns == before  # kept, not imported again


def test_a_categories_file_saved_by_a_spreadsheet_is_read(tmp_path):
    """Excel's "CSV UTF-8" starts with a byte-order mark (and ends lines with CRLF): it was refused
    as "columns must be name,category..., got name,category" (the mark is invisible)."""
    from brdfval.databases.importer import read_categories

    path = tmp_path / "classes.csv"
    path.write_bytes("\ufeffname,category,anisotropy\r\nm003_carpet01,carpet,weak\r\n".encode("utf-8"))
    assert read_categories(path) == {"m003_carpet01": {"category": "carpet", "anisotropy": "weak"}}


def test_db_verify_checks_checksums_and_names_copies(imported, tmp_path, capsys):
    """``db verify``: every table against index.json's checksum; one changed bit is named; the
    import's two files of one raw measurement are reported as copies."""
    assert main(["db", "verify", "--db", str(imported)]) == 0
    out = capsys.readouterr().out
    assert f"{imported}: {len(load_database(imported))} tables match the checksums" in out
    assert "paper_raw has the values of paper_raw_csv" in out
    damaged = Path(shutil.copytree(imported, tmp_path / "damaged"))
    target = damaged / "paper_white_rgb.bin"
    data = bytearray(target.read_bytes())
    data[1000] ^= 1  # the lowest bit of a mantissa: still a finite value
    target.write_bytes(bytes(data))
    assert main(["db", "verify", "--db", str(damaged)]) == 1
    err = capsys.readouterr().err
    assert str(target) in err and "content differs from the checksum" in err
