"""``brdfval render``: real renders written as EXR (read back) and PNG; errors named."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.data.database import synthesize_material
from brdfval.data.formats import write_brdf
from brdfval.data.formats.utia_exr import read_exr_image
from brdfval.data.table import BRDFTable
from brdfval.databases import measured_material
from brdfval.errors import BRDFValueError
from brdfval.imaging import read_png
from brdfval.rendering.render import auto_exposure, render_brdf, resolve_brdf, write_image


def _table() -> BRDFTable:
    def fn(ti, pi, tv, pv):
        cos_h = np.cos(ti) * np.cos(tv) + np.sin(ti) * np.sin(tv) * np.cos(pi - pv - np.pi)
        lobe = 2.0 * np.exp(-8.0 * (1.0 - cos_h))
        return np.stack([0.2 + lobe, 0.1 + lobe, 0.05 + lobe], -1)

    return BRDFTable.from_function(fn, name="m901_gloss01")


@pytest.fixture(scope="module")
def brdf_file(tmp_path_factory):
    return write_brdf(_table(), tmp_path_factory.mktemp("brdf") / "m901_gloss01.bin")


def test_render_writes_exr_and_png(brdf_file, tmp_path, capsys):
    exr, png = tmp_path / "out" / "s.exr", tmp_path / "s.png"
    code = main(["render", "--brdf", str(brdf_file), "--scene", "cylinder", "--spp", "8",
                 "--width", "40", "--height", "24", "--seed", "5", "--out", str(exr), "--out", str(png)])
    assert code == 0
    out = capsys.readouterr().out
    assert f"wrote {exr}" in out and f"wrote {png}" in out
    image, header = read_exr_image(exr)
    assert image.shape == (24, 40, 3) and image.dtype == np.float32
    assert header["brdfval_spp"] == "8" and header["brdfval_scene"] == "cylinder"
    # the file holds the linear rendering of the same BRDF, scene and seed
    direct = render_brdf(brdf_file, "cylinder", spp=8, width=40, height=24, seed=5)
    np.testing.assert_array_equal(image, direct)
    assert image.max() > 0
    pixels = read_png(png)
    assert pixels.shape == (24, 40, 3) and pixels.max() > 100
    # the PNG is the sRGB encoding of the EXR after the automatic exposure
    from brdfval.imaging import encode_srgb

    np.testing.assert_array_equal(pixels, encode_srgb(direct, auto_exposure(direct)))


def test_render_fixed_exposure_png_only(brdf_file, tmp_path):
    png = tmp_path / "dark.png"
    assert main(["render", "--brdf", str(brdf_file), "--spp", "4", "--width", "16", "--height", "16",
                 "--exposure", "1e-6", "--out", str(png)]) == 0
    assert read_png(png).max() <= 1  # almost black at a tiny exposure
    assert not (tmp_path / "dark.exr").exists()


def test_render_errors_name_the_fault(brdf_file, tmp_path, capsys):
    assert main(["render", "--brdf", str(tmp_path / "missing.bin"), "--spp", "1",
                 "--out", str(tmp_path / "x.exr")]) == 1
    assert "missing.bin" in capsys.readouterr().err
    assert main(["render", "--brdf", str(brdf_file), "--spp", "1", "--width", "8", "--height", "8",
                 "--out", str(tmp_path / "x.tiff")]) == 1
    assert "x.tiff" in capsys.readouterr().err
    assert main(["render", "--brdf", str(brdf_file), "--scene", "teapot", "--out",
                 str(tmp_path / "x.exr")]) == 1
    assert "teapot" in capsys.readouterr().err
    assert main(["render", "--brdf", str(brdf_file)]) == 1
    assert "--out" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["render", "--brdf", str(brdf_file), "--spp", "0", "--out", str(tmp_path / "x.exr")])


def test_render_help_has_an_example(capsys):
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    text = capsys.readouterr().out
    assert "example:" in text and "brdfval render --brdf" in text and "compare" in text


def test_write_image_refuses_unknown_extension(tmp_path):
    with pytest.raises(BRDFValueError, match=r"\.exr or \.png"):
        write_image(np.zeros((2, 2, 3)), tmp_path / "a.jpg")


def test_render_a_database_material_by_name(tmp_path, capsys):
    png = tmp_path / "db.png"
    assert main(["render", "--brdf", "m076_fabric111", "--spp", "2", "--width", "16", "--height", "16",
                 "--out", str(png)]) == 0
    assert read_png(png).max() > 50
    assert main(["render", "--brdf", "m999_nothing99", "--out", str(png)]) == 1
    assert "neither an existing file nor a built-in database material" in capsys.readouterr().err


def test_a_material_name_is_the_database_table_unless_the_model_is_asked(tmp_path):
    """The reference of a comparison is the table the methods were scored against: the database's
    (measured) table; ``--model`` shows the noise-free model table instead."""
    measured = resolve_brdf("m001_paper01")
    np.testing.assert_array_equal(measured.values, measured_material("m001_paper01").values)
    model = resolve_brdf("m001_paper01", model=True)
    np.testing.assert_array_equal(model.values, synthesize_material("m001_paper01").values)
    assert not np.allclose(measured.values, model.values, rtol=1e-4)
    out = {kind: tmp_path / f"{kind}.exr" for kind in ("measured", "model")}
    for kind, path in out.items():
        assert main(["render", "--brdf", "m001_paper01", "--spp", "2", "--width", "16", "--height", "16",
                     "--out", str(path)] + (["--model"] if kind == "model" else [])) == 0
    assert not np.array_equal(read_exr_image(out["measured"])[0], read_exr_image(out["model"])[0])


def test_options_before_compare_are_used_not_overwritten(brdf_file, tmp_path, capsys):
    """``brdfval render --scene cylinder --spp 2 ... compare ...`` used to render the sphere at 64
    spp and 256 x 256 silently: argparse wrote the subcommand's defaults over the options given
    before its name. Given before or after ``compare``, an option is used."""
    import json

    for before, after in ((["--scene", "cylinder", "--spp", "2", "--width", "12", "--height", "8"], []),
                          ([], ["--scene", "cylinder", "--spp", "2", "--width", "12", "--height", "8"]),
                          (["--spp", "3", "--scene", "sphere"], ["--scene", "cylinder", "--spp", "2",
                                                                 "--width", "12", "--height", "8"])):
        out = tmp_path / f"grid{len(before)}_{len(after)}"
        assert main(["render", *before, "compare", "--reference", str(brdf_file), "--candidate",
                     f"same={brdf_file}", "--out", str(out), "--quiet", *after]) == 0
        metrics = json.loads((out / "metrics.json").read_text())
        used = (metrics["scene"], metrics["spp"], metrics["width"], metrics["height"])
        assert used == ("cylinder", 2, 12, 8), (before, after)
    capsys.readouterr()
    assert main(["render", "--brdf", str(brdf_file), "compare", "--reference", str(brdf_file),
                 "--candidate", f"a={brdf_file}", "--out", str(tmp_path / "g"), "--quiet"]) == 1
    assert "--brdf is an option of 'brdfval render'" in capsys.readouterr().err


def test_unknown_image_extension_is_refused_before_rendering(brdf_file, tmp_path, capsys, monkeypatch):
    import brdfval.cli.render as render_cli

    def must_not_render(*args, **kwargs):
        raise AssertionError("rendered before checking the output names")

    monkeypatch.setattr(render_cli, "render_brdf", must_not_render)
    assert main(["render", "--brdf", str(brdf_file), "--out", str(tmp_path / "ok.png"),
                 "--out", str(tmp_path / "x.jpg")]) == 1
    assert "cannot write" in capsys.readouterr().err and not (tmp_path / "ok.png").exists()
