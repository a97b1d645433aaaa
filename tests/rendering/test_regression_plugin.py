"""The image-regression pytest plugin: real Mitsuba renders, real EXR references, run through pytester."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfval.data.formats.utia_exr import read_exr_image
from brdfval.mitsuba_env import import_mitsuba
from brdfval.rendering.regression import (
    REFERENCE_SEED_OFFSET,
    ImageStatistics,
    image_statistics,
    read_reference,
    sidak_level,
    welch_test,
    write_reference,
)

pytest_plugins = ["pytester"]

# pytester's in-process runs drop modules first imported inside them; drjit's native extension
# cannot be imported twice in one process, so Mitsuba is imported here, outside those runs.
import_mitsuba()

USER_TEST = '''
from brdfval.mitsuba_env import import_mitsuba

mi = import_mitsuba()


def sphere_scene(albedo):
    T = mi.ScalarTransform4f
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": 35,
                   "to_world": T().look_at(origin=[0, 1, 4], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 32, "height": 32},
                   "sampler": {"type": "independent"}},
        "sphere": {"type": "sphere",
                   "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": albedo}}},
        "floor": {"type": "rectangle", "bsdf": {"type": "diffuse"},
                  "to_world": T().translate([0, -1, 0]).rotate([1, 0, 0], -90).scale(3)},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 0.5}},
        "sun": {"type": "directional", "direction": [0.5, -1, -0.5], "irradiance": 2.0},
    }


def test_sphere(image_regression):
    image_regression.check_scene(sphere_scene(ALBEDO), name="sphere", spp=16, renders=8)
'''


def user_file(pytester, albedo):
    return pytester.makepyfile(test_user=USER_TEST.replace("ALBEDO", repr(albedo)))


def test_regen_writes_references_then_a_new_seed_passes(pytester):
    user_file(pytester, 0.5)
    result = pytester.runpytest("--regen-references")
    result.assert_outcomes(passed=1)
    result.stdout.fnmatch_lines(["*image regression: references written*",
                                 "*sphere.exr (16 renderings, spp 16)*"])
    mean, header = read_exr_image(pytester.path / "references" / "sphere.exr")
    variance, _ = read_exr_image(pytester.path / "references" / "sphere_var.exr")
    assert mean.shape == variance.shape == (32, 32, 3)
    meta = json.loads(header["brdfval_regression"])
    assert meta["count"] == 16 and meta["spp"] == 16 and min(meta["seeds"]) >= REFERENCE_SEED_OFFSET
    assert "llvm" in meta["mitsuba"] or "scalar" in meta["mitsuba"] or "cuda" in meta["mitsuba"]
    assert 0.05 < mean.mean() < 5 and variance.max() > 0 and np.all(variance >= 0)
    # candidate seeds 0..7, never the reference's own samples: passes without regenerating
    written = (pytester.path / "references" / "sphere.exr").read_bytes()
    result = pytester.runpytest()
    result.assert_outcomes(passed=1)
    assert "references written" not in result.stdout.str()
    assert (pytester.path / "references" / "sphere.exr").read_bytes() == written


def test_changed_scene_fails_and_writes_the_three_images(pytester, tmp_path):
    user_file(pytester, 0.5)
    pytester.runpytest("--regen-references").assert_outcomes(passed=1)
    before = (pytester.path / "references" / "sphere.exr").read_bytes()
    user_file(pytester, 0.6)
    out = tmp_path / "failures"
    result = pytester.runpytest(f"--image-regression-output={out}")
    result.assert_outcomes(failed=1)
    text = result.stdout.str()
    assert "differs from its reference beyond Monte Carlo noise" in text
    folder = out / "test_user.py_test_sphere"
    assert str(folder) in text.replace("\n", "")
    names = {p.name for p in folder.iterdir()}
    for label in ("reference", "result", "difference"):
        assert {f"sphere_{label}.exr", f"sphere_{label}.png"} <= names
    assert "sphere_rejected.png" in names
    ref, _ = read_exr_image(folder / "sphere_reference.exr")
    res, _ = read_exr_image(folder / "sphere_result.exr")
    diff, _ = read_exr_image(folder / "sphere_difference.exr")
    np.testing.assert_allclose(diff, np.abs(res - ref), atol=1e-6)
    assert res.mean() > ref.mean()  # the brighter sphere
    # a failure never touches the reference
    assert (pytester.path / "references" / "sphere.exr").read_bytes() == before


def test_missing_reference_fails_with_a_hint(pytester):
    user_file(pytester, 0.5)
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*no reference image*sphere.exr*--regen-references*"])


IMAGES_TEST = '''
import json
from pathlib import Path

import numpy as np

PARAMS = json.loads(Path(__file__).with_name("params.json").read_text())


def renders(n, seed):
    rng = np.random.default_rng(seed)
    return 0.5 + PARAMS["shift"] + 0.05 * rng.standard_normal((n, 16, 16, 3))


def test_stack(image_regression):
    image_regression.check_images(renders(6, PARAMS["seed"]), name="stack")


def test_single(image_regression):
    images = renders(8, PARAMS["seed"]) if PARAMS["regen"] else renders(1, PARAMS["seed"])[0]
    image_regression.check_images(images, name="single")
'''


def test_already_rendered_images(pytester):
    pytester.makepyfile(test_images=IMAGES_TEST)
    params = pytester.path / "params.json"
    params.write_text(json.dumps({"shift": 0.0, "seed": 1, "regen": True}))
    pytester.runpytest("--regen-references").assert_outcomes(passed=2)
    params.write_text(json.dumps({"shift": 0.0, "seed": 2, "regen": False}))
    pytester.runpytest().assert_outcomes(passed=2)
    params.write_text(json.dumps({"shift": 0.2, "seed": 3, "regen": False}))
    pytester.runpytest().assert_outcomes(failed=2)
    # a single image cannot become a reference: it has no variance
    params.write_text(json.dumps({"shift": 0.0, "seed": 4, "regen": False}))
    result = pytester.runpytest("--regen-references", "-k", "single")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*needs at least 2 independent renderings*"])


def synthetic(mean, sigma, n, rng):
    return image_statistics(mean + sigma * rng.standard_normal((n, *mean.shape)))


def test_welch_test_holds_its_significance_level():
    """Correct candidates fail about `significance` of the time; real differences are caught."""
    rng = np.random.default_rng(11)
    mean = rng.uniform(0.1, 2.0, (24, 24, 3))
    sigma = 0.3 * mean
    trials, failures = 300, 0
    for _ in range(trials):
        ref, cand = synthetic(mean, sigma, 12, rng), synthetic(mean, sigma, 6, rng)
        failures += not welch_test(cand, ref, significance=0.05).passed
    assert failures <= 30  # expected 15 (5 % of 300); 30 is far in the tail
    singles = sum(not welch_test(image_statistics(mean + sigma * rng.standard_normal(mean.shape)),
                                 synthetic(mean, sigma, 12, rng), significance=0.05).passed
                  for _ in range(trials))
    assert singles <= 30
    ref, cand = synthetic(mean, sigma, 12, rng), synthetic(mean, sigma, 6, rng)
    shifted = ImageStatistics(cand.mean.copy(), cand.variance, cand.count)
    shifted.mean[10, 10, 1] += 8.0 * sigma[10, 10, 1]
    outcome = welch_test(shifted, ref)
    assert not outcome.passed and outcome.worst == (10, 10, 1) and outcome.n_rejected == 1
    assert sidak_level(0.01, 1) == pytest.approx(0.01)
    assert sidak_level(0.01, 1728) == pytest.approx(1 - 0.99 ** (1 / 1728))


def test_noise_free_pixels_are_compared_to_float_precision():
    flat = np.full((4, 4, 3), 0.25)
    ref = ImageStatistics(flat, np.zeros_like(flat), 4)
    assert welch_test(ImageStatistics(flat * (1 + 1e-6), np.zeros_like(flat), 4), ref).passed
    changed = flat.copy()
    changed[2, 3, 0] = 0.2501
    outcome = welch_test(ImageStatistics(changed, np.zeros_like(flat), 4), ref)
    assert not outcome.passed and outcome.worst == (2, 3, 0)
    nan = flat.copy()
    nan[0, 0, 2] = np.nan
    assert not welch_test(ImageStatistics(nan, np.zeros_like(flat), 4), ref).passed


def test_reference_files_round_trip(tmp_path):
    rng = np.random.default_rng(2)
    stats = image_statistics(rng.random((5, 8, 6, 3)), spp=32, seeds=[1, 2, 3, 4, 5])
    write_reference(stats, tmp_path, "thing")
    back = read_reference(tmp_path, "thing")
    assert back.count == 5 and back.spp == 32 and back.seeds == [1, 2, 3, 4, 5]
    np.testing.assert_allclose(back.mean, stats.mean, rtol=1e-6)
    np.testing.assert_allclose(back.variance, stats.variance, rtol=1e-6)
    with pytest.raises(FileNotFoundError):
        read_reference(tmp_path, "other")


SPHERE_XML = """<scene version="3.0.0">
  <integrator type="path"/>
  <sensor type="perspective">
    <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
    <sampler type="independent"/>
  </sensor>
  <shape type="sphere"><bsdf type="diffuse"/></shape>
  <emitter type="constant"/>
</scene>
"""


def test_render_statistics_from_xml_and_dict(tmp_path):
    from brdfval.rendering.regression import render_statistics

    mi = import_mitsuba()
    path = tmp_path / "sphere.xml"
    path.write_text(SPHERE_XML)
    from_xml = render_statistics(str(path), spp=4, renders=3, seed=5)
    scene = mi.load_file(str(path))
    from_scene = render_statistics(scene, spp=4, renders=3, seed=5)
    assert from_xml.shape == (12, 16) and from_xml.count == 3 and from_xml.seeds == [5, 6, 7]
    # same seeds, same image (up to the order of the film's parallel float additions)
    np.testing.assert_allclose(from_xml.mean, from_scene.mean, rtol=1e-5, atol=1e-7)
    assert from_xml.variance.max() > 0  # the sphere's silhouette pixels are noisy


VARIANT_TEST = '''
import mitsuba as mi

mi.set_variant("scalar_rgb")


def tiny_scene():
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4], target=[0, 0, 0],
                                                              up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 8, "height": 8},
                   "sampler": {"type": "independent"}},
        "sphere": {"type": "sphere", "bsdf": {"type": "diffuse"}},
        "sky": {"type": "constant"},
    }


def test_keeps_the_variant(image_regression):
    image_regression.check_scene(tiny_scene(), name="tiny", spp=4, renders=4)
    assert mi.variant() == "scalar_rgb"


def test_needs_another_variant(image_regression):
    image_regression.check_scene(tiny_scene(), name="tiny_llvm", spp=4, renders=4, variant="llvm_ad_rgb")


def test_scene_loaded_in_another_variant(image_regression):
    mi.set_variant("llvm_ad_rgb")
    scene = mi.load_dict(tiny_scene())
    mi.set_variant("scalar_rgb")
    image_regression.check_scene(scene, name="tiny_other", spp=4, renders=4)
'''


def test_fixture_keeps_the_tests_variant(pytester):
    """A scalar_rgb test stays in scalar_rgb (rendered and compared there); a test that needs
    another variant, or passes a scene loaded in another one, fails naming both variants."""
    pytester.makepyfile(test_variant=VARIANT_TEST)
    result = pytester.runpytest_subprocess("--regen-references", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=1, failed=2)
    text = result.stdout.str()
    assert "needs Mitsuba variant 'llvm_ad_rgb', but 'scalar_rgb' is active" in text
    assert "loaded in Mitsuba variant 'llvm_ad_rgb' but the active variant is 'scalar_rgb'" in text
    assert "AssertionError" not in text
    meta = json.loads(read_exr_image(pytester.path / "references" / "tiny.exr")[1]["brdfval_regression"])
    assert meta["variant"] == "scalar_rgb"
    # compared again without regenerating: still in scalar_rgb, still passing
    again = pytester.runpytest_subprocess("-k", "keeps", "-p", "no:cacheprovider")
    again.assert_outcomes(passed=1)


def test_force_regen_writes_and_fails_then_passes(pytester):
    user_file(pytester, 0.5)
    result = pytester.runpytest("--force-regen-references")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*reference 'sphere' written anew (--force-regen-references)*"])
    assert (pytester.path / "references" / "sphere.exr").is_file()
    pytester.runpytest().assert_outcomes(passed=1)


def test_reference_of_another_colour_representation_fails(pytester):
    user_file(pytester, 0.5)
    pytester.runpytest("--regen-references").assert_outcomes(passed=1)
    reference = read_reference(pytester.path / "references", "sphere")
    write_reference(reference, pytester.path / "references", "sphere", {"variant": "llvm_ad_spectral"})
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*reference 'sphere' was rendered in Mitsuba variant 'llvm_ad_spectral'*"])


def test_missing_variance_file_is_a_clean_failure(pytester):
    user_file(pytester, 0.5)
    pytester.runpytest("--regen-references").assert_outcomes(passed=1)
    (pytester.path / "references" / "sphere_var.exr").unlink()
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    text = result.stdout.str()
    assert "no reference image for 'sphere': sphere_var.exr missing" in text
    assert "FileNotFoundError" not in text and "During handling" not in text


def test_html_summary_of_failures_opens_in_chromium(pytester, tmp_path):
    from brdfval.reports.browser import check_page

    user_file(pytester, 0.5)
    pytester.runpytest("--regen-references").assert_outcomes(passed=1)
    user_file(pytester, 0.6)
    out = tmp_path / "failures"
    result = pytester.runpytest(f"--image-regression-output={out}")
    result.assert_outcomes(failed=1)
    page_path = out / "summary.html"
    result.stdout.fnmatch_lines(["*HTML summary of the failures:*summary.html*"])
    page = check_page(page_path)
    assert page.console_errors == [] and page.failed_requests == [] and not page.broken_images
    sources = sorted(img["src"] for img in page.images)
    assert [s.rsplit("_", 1)[-1] for s in sources] == ["difference.png", "reference.png", "rejected.png",
                                                       "result.png"]
    assert all(img["naturalWidth"] == 32 for img in page.images)
    assert "test_user.py::test_sphere" in page.text and "rejected pixel channels" in page.text


@pytest.mark.parametrize("level", ["5", "0", "1", "-0.01", "nan", "abc"])
def test_significance_outside_0_1_is_a_usage_error(pytester, level):
    """Outside (0, 1) the Sidak level is NaN, 0 or 1: ``5`` (meant as 5 %) or ``0`` used to pass a
    changed image; it is refused before any test runs."""
    user_file(pytester, 0.5)
    pytester.runpytest("--regen-references").assert_outcomes(passed=1)
    user_file(pytester, 0.6)
    result = pytester.runpytest(f"--image-regression-significance={level}")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*argument --image-regression-significance:*"])
    assert "passed" not in result.stdout.str()


def test_welch_test_refuses_a_significance_outside_0_1():
    stats = ImageStatistics(np.ones((2, 2, 3)), np.full((2, 2, 3), 0.1), 4, 16, [])
    for level in (5.0, 0.0, 1.0, float("nan")):
        with pytest.raises(ValueError, match="strictly between 0 and 1"):
            welch_test(stats, stats, significance=level)


def test_a_passing_run_replaces_the_stale_summary_page_it_wrote(pytester, tmp_path):
    """After a failing run, a passing run with the same output folder must not leave the old
    summary.html claiming failures; a summary.html the plugin did not write is left alone."""
    user_file(pytester, 0.5)
    pytester.runpytest("--regen-references").assert_outcomes(passed=1)
    out = tmp_path / "failures"
    user_file(pytester, 0.6)
    pytester.runpytest(f"--image-regression-output={out}").assert_outcomes(failed=1)
    assert "1 failed comparison" in (out / "summary.html").read_text()
    user_file(pytester, 0.5)
    result = pytester.runpytest(f"--image-regression-output={out}")
    result.assert_outcomes(passed=1)
    result.stdout.fnmatch_lines(["*no failed comparisons*summary.html now says so*"])
    page = (out / "summary.html").read_text()
    assert "0 failed comparisons" in page and "test_user.py::test_sphere" not in page
    (out / "summary.html").write_text("a page of the user's own")
    pytester.runpytest(f"--image-regression-output={out}").assert_outcomes(passed=1)
    assert (out / "summary.html").read_text() == "a page of the user's own"


def test_two_tests_regenerating_one_reference_name_fail_naming_both(pytester):
    """Two tests that give the same ``name=`` overwrote each other's reference under
    ``--regen-references`` and passed; the next plain run then compared one of them with the
    other's scene. The second writer fails naming the first."""
    pytester.makepyfile(test_user=USER_TEST.replace("ALBEDO", "0.5") + '''

def test_other_sphere(image_regression):
    image_regression.check_scene(sphere_scene(0.7), name="sphere", spp=16, renders=8)
''')
    result = pytester.runpytest("--regen-references")
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*reference 'sphere' (*sphere.exr) was already written in this run by "
                                 "test_user.py::test_sphere*"])
    # the first test's reference is the one kept: it passes, alone, without regenerating
    pytester.runpytest("-k", "test_sphere").assert_outcomes(passed=1)
