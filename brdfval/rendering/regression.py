"""Image-regression testing of Mitsuba renderings: a pytest plugin with a Monte Carlo-aware tolerance.

Installed with brdfval as the pytest plugin ``brdfval_imgregress`` (entry point ``pytest11``), so
any test of a project that has brdfval installed can take the `image_regression` fixture::

    def test_sphere(image_regression):
        scene = mi.load_dict({...})
        image_regression.check_scene(scene, spp=16, renders=8)

The statistical test
--------------------
A rendering is a random estimate of the image; two correct renderings differ by noise. Both the
reference and the candidate are therefore rendered several times with independent seeds, giving
per pixel and channel a mean ``m``, a sample variance ``s^2`` of one rendering, and the number of
renderings ``n``. Each pixel channel is tested for equal means with Welch's unequal-variance
t-test (as in Jung, Hanika & Dachsbacher, "Detecting Bias in Monte Carlo Renderers using Welch's
t-test", JCGT 2020)::

    t = (m_c - m_r) / sqrt(s_c^2 / n_c + s_r^2 / n_r + e^2)

with the Welch-Satterthwaite degrees of freedom, and a two-sided p-value. ``e = atol + rtol * |m|``
is a small numerical floor, so that pixels without noise (background, directly seen emitters) are
compared to float32 precision instead of dividing by zero. A candidate given as a single image
(no variance of its own) is tested as one new draw from the reference's distribution: its
variance is the reference's per-rendering variance scaled by the sample-count ratio.

With ``N`` pixel channels tested at once, the per-test level is Sidak-corrected,
``alpha_N = 1 - (1 - alpha)^(1 / N)``, so that a correct renderer fails a whole image with
probability at most ``alpha`` (default 0.01), as Mitsuba's own render tests do (they use a
z-test against a reference variance from the ``moment`` integrator and also correct by Sidak).
Being per pixel, the test is built for local changes; the smallest uniform change it catches at
given spp and renderings is measured by ``benchmarks/bench_regression_sensitivity.py`` (README,
"Image-regression testing": for example 4 % of an albedo at 16 spp x 16 renderings of 32 x 32).

References
----------
A reference is two OpenEXR files in the reference folder: ``NAME.exr`` (the mean over its
renderings) and ``NAME_var.exr`` (the per-rendering sample variance); header attributes record
the rendering count, samples per pixel, seeds and Mitsuba variant. The reference renderings use
seeds offset by `REFERENCE_SEED_OFFSET`, so a candidate is never compared with its own samples.

Variants
--------
The fixture never changes the Mitsuba variant a test chose: it renders in the active variant
(choosing one through `brdfval.mitsuba_env.import_mitsuba` only when none is set). A test that
needs a particular variant says so, ``check_scene(..., variant="llvm_ad_rgb")``, and fails with
a message naming it when another one is active; a scene object loaded in another variant, or a
reference rendered with another colour representation (RGB, monochrome, spectral), fails with a
message naming both variants.

Options
-------
``--regen-references``
    Render (or take) the references anew and write them, then run the comparison against them
    (regenerate and pass, as pytest-regressions' ``--regen-all``).
``--force-regen-references``
    Write the references anew and fail every test that wrote one (regenerate and fail, as
    pytest-regressions' ``--force-regen``), so a run that regenerated references never passes
    unnoticed.
``--image-regression-output DIR``
    Where failure images go (default: ``image-regression/`` in pytest's base temporary folder).
    Each failing test writes ``NAME_reference``, ``NAME_result`` and ``NAME_difference`` as EXR
    (linear) and PNG (sRGB, the difference scaled 10x, the paper's convention), and
    ``NAME_rejected.png`` marking the pixels that failed; the folder is in the failure message,
    and ``summary.html`` in the output folder shows every failure of the run (reference,
    result, difference and rejected pixels side by side, with the figures of the test), as
    pytest-mpl's HTML summary does. A run without failures replaces a ``summary.html`` an earlier
    run of this plugin left there (recognised by its generator tag) with a page saying so.
``--image-regression-references DIR``
    Reference folder for every test (default: ``references/`` beside each test file).
``--image-regression-significance ALPHA``
    Family-wise significance level per image, strictly between 0 and 1 (default 0.01); any
    other value is a usage error (5 meant as 5 % would otherwise pass every image).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "REFERENCE_SEED_OFFSET",
    "ImageStatistics",
    "RegressionOutcome",
    "ImageRegression",
    "image_statistics",
    "render_statistics",
    "welch_test",
    "sidak_level",
    "check_significance",
    "write_reference",
    "read_reference",
    "write_failure_images",
    "write_html_summary",
    "active_mitsuba",
    "scene_variant",
    "image_regression",
    "pytest_addoption",
    "pytest_terminal_summary",
]

#: Seeds of reference renderings start here; candidate seeds start at the test's ``seed``.
REFERENCE_SEED_OFFSET = 1 << 20
_ATTR = "brdfval_regression"
_MAX_DOF = 1e6
#: Marks the summary pages this plugin writes, so that a later run may replace them (and only them).
_SUMMARY_GENERATOR = "brdfval image regression"


# --- statistics ------------------------------------------------------------------------------
@dataclass
class ImageStatistics:
    """Per-pixel statistics of ``count`` independent renderings of one image.

    Attributes
    ----------
    mean
        ``(h, w, 3)`` mean over the renderings.
    variance
        ``(h, w, 3)`` unbiased sample variance of one rendering (zeros when ``count == 1``).
    count
        Number of renderings.
    spp
        Samples per pixel of each rendering (None when unknown).
    seeds
        Seeds used, where known.
    """

    mean: NDArray
    variance: NDArray
    count: int
    spp: int | None = None
    seeds: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.mean = _as_rgb(self.mean, "mean")
        self.variance = _as_rgb(self.variance, "variance")
        if self.mean.shape != self.variance.shape:
            raise ValueError(f"mean {self.mean.shape} and variance {self.variance.shape} differ in shape")
        if self.count < 1:
            raise ValueError(f"an image statistic needs at least one rendering, got count={self.count}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.mean.shape[:2]


def _as_rgb(image: ArrayLike, what: str) -> NDArray:
    a = np.asarray(image, dtype=np.float64)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3:
        raise ValueError(f"{what} image must be (h, w) or (h, w, channels), got shape {a.shape}")
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    elif a.shape[2] < 3:
        raise ValueError(f"{what} image has {a.shape[2]} channels; need 1 or at least 3")
    return np.ascontiguousarray(a[..., :3])


def image_statistics(images: ArrayLike, spp: int | None = None, seeds: Sequence[int] = ()) -> ImageStatistics:
    """Statistics of a stack of renderings ``(n, h, w, c)`` (or one image ``(h, w, c)``)."""
    a = np.asarray(images, dtype=np.float64)
    if a.ndim == 3 and a.shape[-1] in (1, 3, 4) or a.ndim == 2:
        a = a[None]
    if a.ndim == 3:
        a = a[..., None]
    stack = np.stack([_as_rgb(x, "rendering") for x in a])
    n = stack.shape[0]
    variance = stack.var(axis=0, ddof=1) if n > 1 else np.zeros(stack.shape[1:])
    return ImageStatistics(stack.mean(axis=0), variance, n, spp, [int(s) for s in seeds])


def _load_scene(mi: Any, scene: Any) -> Any:
    if isinstance(scene, dict):
        return mi.load_dict(scene)
    if isinstance(scene, (str, os.PathLike)):
        return mi.load_file(str(scene))
    return scene


def active_mitsuba() -> Any:
    """Mitsuba in the active variant; `brdfval.mitsuba_env.import_mitsuba` only when none is set
    (`brdfval.rendering.scenes.active_mitsuba`)."""
    from brdfval.rendering.scenes import active_mitsuba as active

    return active()


def scene_variant(mi: Any, scene: Any) -> str | None:
    """The variant a loaded ``mi.Scene`` belongs to (None for dictionaries and paths)."""
    if isinstance(scene, (dict, str, os.PathLike)):
        return None
    if isinstance(scene, mi.Scene):
        return mi.variant()
    import sys

    for variant in mi.variants():
        module = sys.modules.get(f"mitsuba.{variant}")
        if module is not None and isinstance(scene, getattr(module, "Scene", ())):
            return variant
    return "unknown"


def render_statistics(
    scene: Any, spp: int = 16, renders: int = 8, seed: int = 0, sensor: int = 0
) -> ImageStatistics:
    """Render ``scene`` ``renders`` times with seeds ``seed, seed + 1, ...``; their statistics.

    ``scene`` is a loaded ``mi.Scene``, a scene dictionary (``mi.load_dict``) or an XML path; it
    is rendered in the active Mitsuba variant (`active_mitsuba`). A scene loaded in another
    variant raises `BRDFValueError` naming both.
    """
    from brdfval.errors import BRDFValueError

    mi = active_mitsuba()
    loaded_in = scene_variant(mi, scene)
    if loaded_in is not None and loaded_in != mi.variant():
        raise BRDFValueError(
            f"the scene was loaded in Mitsuba variant {loaded_in!r} but the active variant is "
            f"{mi.variant()!r}: load it again after mi.set_variant({mi.variant()!r}), or pass its "
            "dictionary or XML path"
        )
    if renders < 1:
        raise ValueError(f"renders must be at least 1, got {renders}")
    scene = _load_scene(mi, scene)
    seeds = [int(seed) + k for k in range(renders)]
    images = [np.asarray(mi.render(scene, spp=int(spp), seed=s, sensor=sensor), dtype=np.float64)
              for s in seeds]
    return image_statistics(np.stack(images), spp=spp, seeds=seeds)


def check_significance(significance: float) -> float:
    """A family-wise level strictly between 0 and 1; `ValueError` naming the value otherwise.

    Outside (0, 1) the Sidak level is NaN, 0 or 1: 5 (meant as 5 %) or 0 would pass every image,
    changed or not, and 1 would fail every image.
    """
    value = float(significance)
    if not 0.0 < value < 1.0:
        raise ValueError(f"image regression significance must be a probability strictly between 0 and 1 "
                         f"(e.g. 0.01 for 1 %), got {significance!r}")
    return value


def sidak_level(significance: float, tests: int) -> float:
    """Per-test level giving family-wise level ``significance`` over ``tests`` independent tests."""
    return float(-np.expm1(np.log1p(-significance) / max(int(tests), 1)))


@dataclass
class RegressionOutcome:
    """Result of `welch_test`: per-channel p-values and the decision."""

    p_values: NDArray
    rejected: NDArray
    alpha: float
    significance: float
    passed: bool
    tests: int

    @property
    def n_rejected(self) -> int:
        return int(self.rejected.sum())

    @property
    def min_p(self) -> float:
        return float(self.p_values.min()) if self.p_values.size else 1.0

    @property
    def worst(self) -> tuple[int, int, int]:
        """``(row, column, channel)`` of the smallest p-value."""
        return tuple(int(x) for x in np.unravel_index(np.argmin(self.p_values), self.p_values.shape))


def welch_test(
    candidate: ImageStatistics,
    reference: ImageStatistics,
    significance: float = 0.01,
    rtol: float = 1e-4,
    atol: float = 1e-6,
    max_rejected_fraction: float = 0.0,
) -> RegressionOutcome:
    """Welch's t-test per pixel channel of ``candidate`` against ``reference``, Sidak-corrected.

    Parameters
    ----------
    candidate, reference
        Image statistics of the same size; the reference needs ``count >= 2``.
    significance
        Family-wise level: the chance that a correct candidate fails the whole image.
    rtol, atol
        Numerical floor ``atol + rtol * |mean|`` added to the standard error (see module notes).
    max_rejected_fraction
        Fraction of pixel channels allowed to reject before the image fails (default none).
    """
    from scipy import stats

    significance = check_significance(significance)
    if candidate.shape != reference.shape:
        raise ValueError(f"candidate is {candidate.shape[1]}x{candidate.shape[0]} pixels, "
                         f"the reference {reference.shape[1]}x{reference.shape[0]}")
    if reference.count < 2:
        raise ValueError("the reference needs at least 2 renderings to estimate its variance")
    m_c, m_r = candidate.mean, reference.mean
    b = reference.variance / reference.count
    dof_r = reference.count - 1
    if candidate.count >= 2:
        a = candidate.variance / candidate.count
        den = a**2 / (candidate.count - 1) + b**2 / dof_r
    else:
        ratio = (reference.spp / candidate.spp) if (reference.spp and candidate.spp) else 1.0
        a = reference.variance * ratio
        den = (a + b) ** 2 / dof_r  # both terms come from the reference's one estimate
    floor = (atol + rtol * np.maximum(np.abs(m_c), np.abs(m_r))) ** 2
    var = a + b + floor
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = np.abs(m_c - m_r) / np.sqrt(var)
        # Welch-Satterthwaite; the numerical floor counts as known exactly (infinite dof)
        dof = np.where(den > 0, var**2 / np.where(den > 0, den, 1.0), _MAX_DOF)
    dof = np.clip(np.nan_to_num(dof, nan=_MAX_DOF), 1.0, _MAX_DOF)
    p = 2.0 * stats.t.sf(t, dof)
    p = np.where(np.isfinite(m_c) & np.isfinite(t), p, 0.0)
    tests = int(p.size)
    alpha = sidak_level(significance, tests)
    rejected = p < alpha
    passed = int(rejected.sum()) <= int(np.floor(max_rejected_fraction * tests))
    return RegressionOutcome(p, rejected, alpha, significance, passed, tests)


# --- reference files -------------------------------------------------------------------------
def _reference_paths(folder: Path, name: str) -> tuple[Path, Path]:
    return folder / f"{name}.exr", folder / f"{name}_var.exr"


def write_reference(stats: ImageStatistics, folder: str | os.PathLike[str], name: str,
                    info: dict[str, Any] | None = None) -> tuple[Path, Path]:
    """Write ``NAME.exr`` (mean) and ``NAME_var.exr`` (variance), float32, atomically."""
    from brdfval.data.formats.utia_exr import write_exr_image

    meta = {"count": stats.count, "spp": stats.spp, "seeds": stats.seeds, **(info or {})}
    attributes = {_ATTR: json.dumps(meta, default=str)}
    mean_path, var_path = _reference_paths(Path(folder), name)
    write_exr_image(stats.mean.astype(np.float32), mean_path,
                    attributes={**attributes, f"{_ATTR}_kind": "mean"})
    write_exr_image(stats.variance.astype(np.float32), var_path,
                    attributes={**attributes, f"{_ATTR}_kind": "variance"})
    return mean_path, var_path


def read_reference(folder: str | os.PathLike[str], name: str) -> ImageStatistics:
    """Read the reference ``NAME`` written by `write_reference`.

    Raises FileNotFoundError when either file is missing, `BRDFFormatError` when damaged.
    """
    return _load_reference(folder, name)[0]


def _load_reference(folder: str | os.PathLike[str], name: str) -> tuple[ImageStatistics, dict[str, Any]]:
    """The reference's statistics and its recorded metadata (variant, renderings, seeds)."""
    from brdfval.data.formats.utia_exr import read_exr_image
    from brdfval.errors import BRDFFormatError

    mean_path, var_path = _reference_paths(Path(folder), name)
    for p in (mean_path, var_path):
        if not p.is_file():
            raise FileNotFoundError(str(p))
    mean, header = read_exr_image(mean_path)
    variance, _ = read_exr_image(var_path)
    try:
        meta = json.loads(header.get(_ATTR, "{}"))
    except (TypeError, json.JSONDecodeError) as exc:
        raise BRDFFormatError(mean_path, f"has a damaged {_ATTR} attribute ({exc})") from exc
    count = int(meta.get("count", 0))
    if count < 2:
        raise BRDFFormatError(mean_path, f"records {count} renderings; a reference needs at least 2")
    if mean.shape != variance.shape:
        raise BRDFFormatError(var_path, f"is {variance.shape[:2]}, its mean image {mean.shape[:2]}")
    stats = ImageStatistics(mean, variance, count, meta.get("spp"), list(meta.get("seeds", [])))
    return stats, meta


def _exposure(image: NDArray) -> float:
    positive = image[np.isfinite(image) & (image > 0)]
    top = float(np.percentile(positive, 99.5)) if positive.size else 0.0
    return 1.0 / top if top > 0 else 1.0


def write_failure_images(
    folder: str | os.PathLike[str], name: str, reference: NDArray, result: NDArray, rejected: NDArray
) -> list[Path]:
    """Write reference, result and |difference| (EXR and PNG) and a rejected-pixel PNG."""
    from brdfval.data.formats.utia_exr import write_exr_image
    from brdfval.imaging import encode_srgb, write_png

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    difference = np.abs(np.nan_to_num(result, nan=np.inf) - reference)
    exposure = _exposure(reference)
    written = []
    for label, image, scale in (("reference", reference, 1.0), ("result", result, 1.0),
                                ("difference", difference, 10.0)):
        written.append(write_exr_image(image.astype(np.float32), folder / f"{name}_{label}.exr"))
        shown = np.nan_to_num(image, nan=0.0, posinf=1e30)
        png = encode_srgb(shown, exposure=exposure * scale)
        written.append(write_png(png, folder / f"{name}_{label}.png"))
    mark = encode_srgb(np.nan_to_num(result, nan=0.0, posinf=1e30), exposure=exposure) // 3
    bad = rejected.any(axis=2)
    mark[bad] = (255, 0, 0)
    written.append(write_png(mark, folder / f"{name}_rejected.png"))
    return written


def write_html_summary(path: str | os.PathLike[str], failures: Sequence[dict[str, Any]]) -> Path:
    """Write an HTML page showing each failed image comparison (written atomically).

    Each entry of ``failures`` has ``test``, ``name``, ``folder`` (of its images), ``message``
    and ``figures`` (label -> value); the page shows the reference, result, difference (x10) and
    rejected-pixel PNGs that `write_failure_images` wrote, side by side.
    """
    import html

    from brdfval.data.formats._atomic import write_text_atomic

    path = Path(path)
    rows = []
    for entry in failures:
        folder = Path(entry["folder"])
        cells = []
        for label in ("reference", "result", "difference", "rejected"):
            image = folder / f"{entry['name']}_{label}.png"
            try:
                source = os.path.relpath(image, path.parent)
            except ValueError:  # another drive (Windows)
                source = str(image)
            cells.append(f'<figure><img src="{html.escape(source)}" alt="{label}"><figcaption>{label}'
                         "</figcaption></figure>")
        figures = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(str(v))}</td></tr>"
                          for k, v in entry.get("figures", {}).items())
        rows.append(
            f"<section><h2>{html.escape(entry['test'])} &mdash; {html.escape(entry['name'])}</h2>"
            f"<p>{html.escape(entry['message'])}</p><table>{figures}</table>"
            f"<div class=\"images\">{''.join(cells)}</div></section>"
        )
    page = (
        f"<!DOCTYPE html><html><head><meta charset=\"utf-8\"><meta name=\"generator\" "
        f"content=\"{_SUMMARY_GENERATOR}\"><title>image regression failures</title>"
        "<style>body{font-family:sans-serif;margin:1em}figure{display:inline-block;margin:0 1em 1em 0}"
        "img{width:256px;image-rendering:pixelated;border:1px solid #888}"
        "th{text-align:left;padding-right:1em}"
        "section{border-top:1px solid #ccc;padding-top:.5em}</style></head><body>"
        f"<h1>Image regression: {len(failures)} failed comparison{'s' if len(failures) != 1 else ''}</h1>"
        + ("<p>Every image comparison of the last run passed.</p>" if not failures else "")
        + "<p>Difference images are |result - reference| scaled 10x; rejected pixels are red.</p>"
        + "".join(rows) + "</body></html>\n"
    )
    return write_text_atomic(path, page)


# --- the fixture -----------------------------------------------------------------------------
def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "image"


def _colour_of(variant: str) -> str:
    for colour in ("spectral", "mono", "rgb"):
        if colour in variant.split("_"):
            return colour
    return variant


class ImageRegression:
    """What the `image_regression` fixture gives a test.

    Attributes
    ----------
    reference_dir
        Folder of the reference EXR files (default ``references/`` beside the test file).
    output_dir
        Folder for this test's failure images.
    regen
        ``None``, ``"pass"`` (``--regen-references``) or ``"fail"`` (``--force-regen-references``).
    significance
        Family-wise level of `welch_test`.
    """

    def __init__(self, reference_dir: Path, output_dir: Path, regen: str | None | bool, significance: float,
                 default_name: str, config: Any = None, test_id: str = "") -> None:
        self.reference_dir = Path(reference_dir)
        self.output_dir = Path(output_dir)
        self.regen = "pass" if regen is True else (regen or None)
        self.significance = significance
        self.default_name = default_name
        self.test_id = test_id or default_name
        self._config = config
        self._used: set[str] = set()

    def _name(self, name: str | None) -> str:
        n = _safe(name or self.default_name)
        if n in self._used:
            raise ValueError(f"image regression name {n!r} used twice in one test; pass name=...")
        self._used.add(n)
        return n

    def _record(self, key: str, entry: Any) -> None:
        if self._config is not None and _SUMMARY_KEY is not None:
            self._config.stash.setdefault(_SUMMARY_KEY, {}).setdefault(key, []).append(entry)

    @staticmethod
    def _fail(message: str) -> None:
        import pytest

        pytest.fail(message, pytrace=False)

    def check_scene(
        self,
        scene: Any,
        name: str | None = None,
        spp: int = 16,
        renders: int = 8,
        seed: int = 0,
        reference_renders: int | None = None,
        sensor: int = 0,
        reference_scene: Any = None,
        variant: str | None = None,
        **test_options: Any,
    ) -> RegressionOutcome:
        """Render ``scene`` ``renders`` times and compare with the stored reference ``name``.

        Renders in the active Mitsuba variant; ``variant`` names the one the test needs (the
        test fails, naming it, when another is active: the fixture never switches variants).
        Under ``--regen-references`` / ``--force-regen-references`` the reference is first
        rendered with ``reference_renders`` (default ``2 * renders``) renderings at seeds from
        `REFERENCE_SEED_OFFSET` and written, from ``reference_scene`` where given (for example
        the same scene with a built-in BSDF that the candidate must reproduce), else from
        ``scene``. ``test_options`` go to `welch_test` (``rtol``, ``atol``,
        ``max_rejected_fraction``). Fails the test (``pytest.fail``) with the folder of the
        failure images; returns the `RegressionOutcome` when it passes.
        """
        from brdfval.errors import BRDFValueError

        mi = active_mitsuba()
        name = self._name(name)
        active = mi.variant()
        if variant is not None and variant != active:
            self._fail(f"image {name!r} needs Mitsuba variant {variant!r}, but {active!r} is active: "
                       f"call mi.set_variant({variant!r}) (or brdfval.mitsuba_env.import_mitsuba"
                       f"({variant!r})) before the test; the image_regression fixture never switches "
                       "variants")
        try:
            if self.regen:
                source = scene if reference_scene is None else reference_scene
                ref = render_statistics(source, spp=spp, renders=reference_renders or 2 * renders,
                                        seed=REFERENCE_SEED_OFFSET + seed, sensor=sensor)
                origin = "separate" if reference_scene is not None else "same"
                self._write(ref, name, {"mitsuba": f"{mi.__version__} {active}", "variant": active,
                                        "reference_scene": origin})
            candidate = render_statistics(scene, spp=spp, renders=renders, seed=seed, sensor=sensor)
        except BRDFValueError as exc:
            self._fail(f"image {name!r}: {exc}")
        return self._compare(candidate, name, variant=active, **test_options)

    def check_images(self, images: ArrayLike, name: str | None = None, spp: int | None = None,
                     **test_options: Any) -> RegressionOutcome:
        """Compare already rendered images with the reference ``name``.

        ``images`` is one rendering ``(h, w, c)`` or a stack of independent renderings
        ``(n, h, w, c)``. A single rendering is tested as one draw from the reference's
        distribution (give ``spp`` when it differs from the reference's). Under
        ``--regen-references`` the stack (at least 2 renderings) becomes the reference.
        """
        stats = image_statistics(images, spp=spp)
        name = self._name(name)
        if self.regen:
            if stats.count < 2:
                self._fail(f"regenerating reference {name!r} needs at least 2 independent renderings "
                           f"(a stack (n, h, w, c)); got one image")
            self._write(stats, name, {})
        return self._compare(stats, name, **test_options)

    def _write(self, stats: ImageStatistics, name: str, info: dict[str, Any]) -> None:
        # two tests regenerating the same reference name in one folder would overwrite each other
        # silently, and one of them would then be compared with the other's scene
        target = str((self.reference_dir / f"{name}.exr").resolve())
        writers = self._config.stash.setdefault(_WRITERS_KEY, {}) if (
            self._config is not None and _WRITERS_KEY is not None) else {}
        earlier = writers.get(target)
        if earlier is not None and earlier != self.test_id:
            self._fail(f"reference {name!r} ({target}) was already written in this run by {earlier}; "
                       f"give one of the two tests another name=...")
        writers[target] = self.test_id
        mean_path, _ = write_reference(stats, self.reference_dir, name, info)
        self._record("regenerated", f"{mean_path} ({stats.count} renderings, spp {stats.spp})")

    def _read(self, name: str) -> tuple[ImageStatistics, dict[str, Any]]:
        mean_path, var_path = _reference_paths(self.reference_dir, name)
        missing = [p.name for p in (mean_path, var_path) if not p.is_file()]
        if missing:
            self._fail(f"no reference image for {name!r}: {' and '.join(missing)} missing in "
                       f"{self.reference_dir}; run pytest with --regen-references to create it")
        from brdfval.errors import BRDFFormatError

        try:
            return _load_reference(self.reference_dir, name)
        except BRDFFormatError as exc:
            error = str(exc)
        self._fail(f"reference {name!r} cannot be read: {error}; regenerate it with --regen-references")
        raise AssertionError("unreachable")  # pytest.fail raised

    def _compare(self, candidate: ImageStatistics, name: str, variant: str | None = None,
                 **test_options: Any) -> RegressionOutcome:
        reference, info = self._read(name)
        made_in = str(info.get("variant") or str(info.get("mitsuba", "")).split(" ")[-1])
        if variant and made_in and _colour_of(made_in) != _colour_of(variant):
            self._fail(f"reference {name!r} was rendered in Mitsuba variant {made_in!r}, this test renders "
                       f"in {variant!r} ({_colour_of(made_in)} and {_colour_of(variant)} colour differ): set "
                       f"mi.set_variant({made_in!r}) before the test, or regenerate the reference")
        if reference.shape != candidate.shape:
            self._fail(f"image {name!r} is {candidate.shape[1]}x{candidate.shape[0]} pixels, its reference "
                       f"{reference.shape[1]}x{reference.shape[0]}; regenerate with --regen-references")
        test_options.setdefault("significance", self.significance)
        outcome = welch_test(candidate, reference, **test_options)
        if not outcome.passed:
            folder = self.output_dir
            write_failure_images(folder, name, reference.mean, candidate.mean, outcome.rejected)
            row, col, ch = outcome.worst
            message = (
                f"image {name!r} differs from its reference beyond Monte Carlo noise: "
                f"{outcome.n_rejected} of {outcome.tests} pixel channels rejected at the Sidak-corrected "
                f"level {outcome.alpha:.3g} (family-wise {outcome.significance}); smallest p-value "
                f"{outcome.min_p:.3g} at row {row}, column {col}, channel {'RGB'[ch]}: result "
                f"{candidate.mean[row, col, ch]:.6g}, reference {reference.mean[row, col, ch]:.6g}."
            )
            self._record("failed", {
                "test": self.test_id, "name": name, "folder": str(folder), "message": message,
                "figures": {"rejected pixel channels": f"{outcome.n_rejected} of {outcome.tests}",
                            "smallest p-value": f"{outcome.min_p:.3g}",
                            "worst pixel (row, column, channel)": f"{row}, {col}, {'RGB'[ch]}",
                            "renderings (result, reference)": f"{candidate.count}, {reference.count}",
                            "spp (result, reference)": f"{candidate.spp}, {reference.spp}"},
            })
            self._fail(f"{message}\nReference, result and difference images (EXR and PNG) written to: "
                       f"{folder}")
        if self.regen == "fail":
            self._fail(f"reference {name!r} written anew (--force-regen-references); the test fails so "
                       "that regenerated references are reviewed: run again without the option")
        return outcome


# --- pytest hooks ----------------------------------------------------------------------------
try:  # the stash key exists on pytest >= 7; the module must import without pytest, too
    import pytest as _pytest

    _SUMMARY_KEY = _pytest.StashKey[dict]()
    _WRITERS_KEY = _pytest.StashKey[dict]()
except Exception:  # pragma: no cover
    _pytest = None
    _SUMMARY_KEY = None  # type: ignore[assignment]
    _WRITERS_KEY = None  # type: ignore[assignment]


def _significance_option(text: str) -> float:
    """``--image-regression-significance``: a usage error before any test runs when out of (0, 1)."""
    import argparse

    try:
        return check_significance(float(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc) if "probability" in str(exc) else
                                         f"expected a number in (0, 1), got {text!r}") from None


def pytest_addoption(parser: Any) -> None:
    """Add the plugin's command-line options (see the module notes)."""
    group = parser.getgroup("image regression", "image-regression testing of renderings (brdfval)")
    group.addoption("--regen-references", action="store_true", default=False,
                    help="render and write the reference images anew, then compare against them (pass)")
    group.addoption("--force-regen-references", action="store_true", default=False,
                    help="render and write the reference images anew and fail every test that wrote one "
                         "(so that regenerated references are reviewed)")
    group.addoption("--image-regression-output", metavar="DIR", default=None,
                    help="folder for reference/result/difference images of failing image comparisons "
                         "(default: image-regression/ in pytest's base temporary folder)")
    group.addoption("--image-regression-references", metavar="DIR", default=None,
                    help="folder of reference images for all tests "
                         "(default: references/ beside each test file)")
    group.addoption("--image-regression-significance", metavar="ALPHA", type=_significance_option,
                    default=0.01, help="family-wise significance level of the per-pixel Welch t-test, "
                    "in (0, 1)")


if _pytest is not None:

    @_pytest.fixture
    def image_regression(request: Any, tmp_path_factory: Any) -> ImageRegression:
        """Compare renderings with stored reference EXRs under a Monte Carlo-aware test.

        See `ImageRegression.check_scene` and `ImageRegression.check_images`.
        """
        config = request.config
        refs = config.getoption("--image-regression-references")
        reference_dir = Path(refs) if refs else Path(request.path).parent / "references"
        out = config.getoption("--image-regression-output")
        base = Path(out) if out else tmp_path_factory.getbasetemp() / "image-regression"
        config.stash.setdefault(_SUMMARY_KEY, {})["output"] = base
        regen = ("fail" if config.getoption("--force-regen-references")
                 else "pass" if config.getoption("--regen-references") else None)
        return ImageRegression(
            reference_dir=reference_dir,
            output_dir=base / _safe(request.node.nodeid),
            regen=regen,
            significance=float(config.getoption("--image-regression-significance")),
            default_name=request.node.name,
            config=config,
            test_id=request.node.nodeid,
        )

else:  # pragma: no cover
    image_regression = None  # type: ignore[assignment]


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: Any) -> None:
    """List regenerated references and failed comparisons; write the HTML summary of failures."""
    summary = config.stash.get(_SUMMARY_KEY, {}) if _SUMMARY_KEY is not None else {}
    if summary.get("regenerated"):
        terminalreporter.section("image regression: references written")
        for line in summary["regenerated"]:
            terminalreporter.write_line(line)
    failed = summary.get("failed")
    if not failed and summary.get("output") is not None:
        # a summary.html left by an earlier run would still show its failures as if they were this
        # run's; it is replaced by an empty page, but only when this plugin wrote it (its marker)
        page = Path(summary["output"]) / "summary.html"
        try:
            ours = page.is_file() and f'content="{_SUMMARY_GENERATOR}"' in page.read_text(errors="replace")
        except OSError:
            ours = False
        if ours:
            write_html_summary(page, [])
            terminalreporter.write_line(f"image regression: no failed comparisons; {page} now says so")
    if failed:
        page = write_html_summary(Path(summary["output"]) / "summary.html", failed)
        terminalreporter.section("image regression: failure images")
        for entry in failed:
            terminalreporter.write_line(f"{entry['test']} ({entry['name']}): {entry['folder']}")
        terminalreporter.write_line(f"HTML summary of the failures: {page}")
