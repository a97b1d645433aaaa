"""``compare_renderings`` and ``brdfval render compare``: real renders of in-memory tables, grid files,
10x differences and metrics, and one seed shared by every column."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.data.formats import write_brdf
from brdfval.data.formats.utia_exr import read_exr_image
from brdfval.data.table import BRDFTable
from brdfval.errors import BRDFValueError
from brdfval.imaging import read_png
from brdfval.rendering.compare import assemble_grid, compare_renderings

W, H, SPP = 40, 32, 8


def _table() -> BRDFTable:
    def fn(ti, pi, tv, pv):
        wi = np.stack([np.sin(ti) * np.cos(pi), np.sin(ti) * np.sin(pi), np.cos(ti)], -1)
        wv = np.stack([np.sin(tv) * np.cos(pv), np.sin(tv) * np.sin(pv), np.cos(tv)], -1)
        h = wi + wv
        h /= np.linalg.norm(h, axis=-1, keepdims=True)
        lobe = 3.0 * np.exp(-((h[..., 0] / 0.15) ** 2) - (h[..., 1] / 0.45) ** 2)
        return np.stack([0.1 + lobe, 0.07 + lobe, 0.05 + 0.8 * lobe], -1)

    return BRDFTable.from_function(fn, name="m902_aniso02")


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    table = _table()
    out = tmp_path_factory.mktemp("compare")
    candidates = {"same": table, "copy": table.replace(), "tinted": table.replace(table.values * np.array(
        [1.08, 1.0, 0.95]).reshape(3, 1, 1, 1, 1)), "rotated": table.rotated(6)}
    result = compare_renderings(table, candidates, scene="sphere", spp=SPP, out_dir=out, width=W, height=H,
                                seed=7, progress=False)
    return result, out


def test_files_written_and_readable(compared):
    result, out = compared
    for name in ("grid.png", "grid.exr", "metrics.json", "renders/reference.exr", "renders/rotated.exr"):
        assert (out / name).is_file(), name
    grid, header = read_exr_image(out / "grid.exr")
    gap = 2
    assert grid.shape == (2 * H + gap, 5 * W + 4 * gap, 3)
    assert json.loads(header["brdfval_columns"]) == ["reference", "same", "copy", "tinted", "rotated"]
    np.testing.assert_array_equal(grid, result["grid"])
    png = read_png(out / "grid.png")
    assert png.shape[1] == grid.shape[1] and png.shape[0] > grid.shape[0]  # label bands added
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["spp"] == SPP and metrics["seed"] == 7 and metrics["difference_scale"] == 10.0
    assert set(metrics["metrics"]) == {"same", "copy", "tinted", "rotated"}
    assert metrics["files"]["grid_png"].endswith("grid.png")


def test_identical_candidate_gives_zero_difference(compared):
    result, out = compared
    m = result["metrics"]["same"]
    assert m["identical"] and m["psnr_db"] == math.inf and m["ciede2000"] == 0.0 and m["flip"] == 0.0
    grid = result["grid"]
    assert grid[H + 2:, W + 2:2 * W + 2].max() == 0.0  # the difference cell under "same"
    saved = json.loads((out / "metrics.json").read_text())["metrics"]["same"]
    assert saved["psnr_db"] is None and saved["identical"] is True


def test_same_seed_in_every_column(compared):
    """The same table under two names renders to identical pixels: one seed for every column."""
    result, _ = compared
    images = result["images"]
    np.testing.assert_array_equal(images["same"], images["copy"])
    np.testing.assert_array_equal(images["same"], images["reference"])
    assert images["reference"].max() > 0


def test_perturbed_candidates_score_worse(compared):
    result, _ = compared
    m = result["metrics"]
    for name in ("tinted", "rotated"):
        assert not m[name]["identical"]
        assert m[name]["psnr_db"] < 60 and m[name]["ciede2000"] > 0 and m[name]["flip"] > 0
    # a 45-degree rotation of an anisotropic lobe is a larger error than a slight tint
    assert m["rotated"]["psnr_db"] < m["tinted"]["psnr_db"]
    assert m["rotated"]["flip"] > m["tinted"]["flip"]
    # the tint is a colour error that CIEDE2000 sees
    assert m["tinted"]["ciede2000"] > 0.3


def test_difference_row_is_ten_times_the_absolute_difference(compared):
    result, _ = compared
    images, grid = result["images"], result["grid"]
    x = 4 * (W + 2)
    expected = 10.0 * np.abs(images["rotated"].astype(np.float64) - images["reference"])
    np.testing.assert_allclose(grid[H + 2:, x:x + W], expected, rtol=1e-6)
    np.testing.assert_array_equal(grid[:H, x:x + W], images["rotated"])


def test_assemble_grid_checks_shapes():
    with pytest.raises(BRDFValueError, match="differ in shape"):
        assemble_grid([np.zeros((4, 4, 3)), np.zeros((4, 5, 3))])
    with pytest.raises(BRDFValueError, match="at least one"):
        compare_renderings(_table(), {}, progress=False)
    with pytest.raises(BRDFValueError, match="reference's name"):
        compare_renderings(_table(), {"reference": _table()}, progress=False)


def test_compare_cli(tmp_path, capsys):
    table = _table()
    ref = write_brdf(table, tmp_path / "ref.bin")
    cand = write_brdf(table.rotated(3), tmp_path / "cand.exr")
    out = tmp_path / "grid"
    code = main(["render", "compare", "--reference", str(ref), "--candidate", f"rot={cand}",
                 "--candidate", f"again={ref}", "--scene", "cylinder", "--spp", "4", "--width", "32",
                 "--height", "20", "--out", str(out), "--quiet"])
    assert code == 0
    text = capsys.readouterr().out
    assert "rot" in text and "again" in text and "inf" in text
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["reference"] == "ref" and metrics["scene"] == "cylinder"
    assert metrics["metrics"]["again"]["identical"] and metrics["metrics"]["again"]["flip"] == 0.0
    assert metrics["metrics"]["rot"]["psnr_db"] < 60
    assert read_png(out / "grid.png").shape[1] == 3 * 32 + 2 * 2
    assert main(["render", "compare", "--reference", str(ref), "--candidate", f"a={ref}",
                 "--candidate", f"a={cand}", "--out", str(out), "--quiet"]) == 1
    assert "'a' is given twice" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["render", "compare", "--reference", str(ref), "--candidate", "bad=", "--out", str(out)])
