"""Comparison reports for material scientists: one self-contained HTML folder per experiment.

The report answers, for the materials and sample budgets of one ``brdfval evaluate`` run: which
sampling method reconstructs best (mean PSNR, Section 8 and Figure 7a), how stable it is
(instability IS, Figure 7b), and what the difference looks like (sphere and cylinder renderings
with 10x difference images, Figures 3, 8 and 9). It is written into a staging folder beside the
target and swapped in at the end, so a reader never sees a half-written report or assets of an
earlier run mixed with this one.

A report folder carries `REPORT_MARKER`, a manifest naming it a brdfval report, the run it came
from and every file written. ``--out`` replaces only a folder that carries one and holds nothing
else (or an empty folder, or a report of an earlier brdfval, recognised by its ``report.json``
and its files); anything else is refused with one error, as is an ``--out`` equal to, inside or
containing ``--results``. Stale staging folders of killed runs (``.NAME.new-PID-*``, marked) and
old reports set aside by a killed swap (``.NAME.old-PID-*``, carrying the marker) are removed.
New folders get the mode ``mkdir`` gives (the umask), not a temporary folder's 0700.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import importlib.metadata
import json
import math
import os
import platform
import secrets
import shutil
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from importlib import resources
from pathlib import Path
from typing import Any

from brdfval import __version__
from brdfval.data.database import load_database
from brdfval.data.formats import read_pattern
from brdfval.data.formats._owned import (
    STAGING_MARKER,
    clean_stale_staging,
    folder_files,
    make_staging_folder,
    pid_alive,
    read_marker,
    refuse_overlap,
    write_marker,
)
from brdfval.data.grid import N_RECIPROCAL_SAMPLES
from brdfval.data.metrics import CHANNEL_HANDLING
from brdfval.databases import default_database
from brdfval.errors import BRDFPathError, BRDFValueError
from brdfval.experiments.evaluate import RESULTS_FORMAT, RESULTS_MARKER, paired_statistics, reconstruct_result
from brdfval.experiments.significance import ALL, NO_INTERVAL
from brdfval.imaging import write_png
from brdfval.rendering import compare as rendering_compare
from brdfval.rendering.scenes import scene_path
from brdfval.reports.images import mosaic_image, pattern_image
from brdfval.reports.results import ExperimentResults, load_results
from brdfval.sampling import METHODS
from brdfval.sampling.artefacts import database_digest

__all__ = ["build_report", "is_ranked", "choose_detail_count", "replace_folder", "REPORT_MARKER",
           "report_folder_problem"]

#: The manifest that makes a folder a brdfval report (see the module notes).
REPORT_MARKER = ".brdfval-report.json"
REPORT_FORMAT = "brdfval-report"
_PURPOSE = "brdfval report"
# A report written before the marker existed: these top-level entries, assets of these kinds.
_LEGACY_ENTRIES = {"index.html", "report.json", "report.pdf", "assets"}
_LEGACY_SUFFIXES = {".png", ".svg", ".css", ".exr", ".json"}


def is_ranked(method: str) -> bool:
    """Whether the tables rank ``method``: not the references and bounds of the registry (adaptive,
    the per-material optimum approximation; the oracle bound), which are shown only."""
    entry = METHODS.get(method)
    return entry is None or entry.ranked


def _fmt(value: float | None, digits: int = 2) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:.{digits}f}"


def _table_rows(
    values: dict[str, dict[str, float]],
    methods: Sequence[str],
    counts: Sequence[int],
    best: str | None,
    digits: int = 2,
    top_groups: dict[int, set[str]] | None = None,
) -> list[dict[str, Any]]:
    """Rows of a method-by-count table; ``best`` is ``"max"``, ``"min"`` or None.

    ``top_groups`` (count -> methods) replaces the single best per column by the methods marked
    at that count: the highest mean and those not significantly below it (`_top_groups`).
    """
    rows = []
    best_per_count: dict[int, float] = {}
    if best and not top_groups:
        for c in counts:
            column = [
                values.get(m, {}).get(str(c))
                for m in methods
                if is_ranked(m) and values.get(m, {}).get(str(c)) is not None
            ]
            column = [v for v in column if math.isfinite(v)]
            if column:
                best_per_count[c] = max(column) if best == "max" else min(column)
    for m in methods:
        cells = []
        for c in counts:
            v = values.get(m, {}).get(str(c))
            if top_groups:
                is_best = v is not None and m in top_groups.get(int(c), set())
            else:
                is_best = (
                    v is not None and is_ranked(m) and c in best_per_count
                    and math.isfinite(v) and v == best_per_count[c]
                )
            cells.append({"count": c, "raw": "" if v is None else repr(float(v)),
                          "text": _fmt(v, digits), "best": is_best})
        rows.append({"method": m, "cells": cells})
    return rows


def _statistics(results: ExperimentResults) -> dict[str, Any]:
    """The run's paired statistics (``summary.json``'s, or computed from its rows for runs made
    before evaluate wrote them)."""
    recorded = results.summary.get("statistics")
    if recorded:
        return recorded
    rows = [{"material": r.material, "category": r.category, "method": r.method, "count": r.count,
             "psnr": r.psnr, "status": r.status} for r in results.rows]
    return paired_statistics(rows, results.methods, results.counts)[0]


def _top_groups(statistics: dict[str, Any]) -> dict[int, set[str]]:
    """Per count, the best method over all materials and the methods it does not beat."""
    return {int(r["count"]): {r["method"], *r["tied"]}
            for r in statistics.get("recommendations", []) if r["scope"] == ALL}


def _interval(low: float | None, high: float | None, digits: int = 2) -> str:
    """``[low, high]``; `NO_INTERVAL` where the statistics gave none (fewer materials than the
    signed-rank test can decide on, `brdfval.experiments.significance.smallest_decisive_n`)."""
    if low is None and high is None:
        return NO_INTERVAL
    return f"[{_fmt(low, digits)}, {_fmt(high, digits)}]"


def _recommendation_rows(statistics: dict[str, Any], counts: Sequence[int]) -> list[dict[str, Any]]:
    """Rows of the which-method table: one per scope, one cell per count."""
    by_scope: dict[str, dict[int, dict[str, Any]]] = {}
    for r in statistics.get("recommendations", []):
        by_scope.setdefault(r["scope"], {})[int(r["count"])] = r
    rows = []
    for scope in sorted(by_scope, key=lambda s: (s != ALL, s)):
        cells = []
        for c in counts:
            r = by_scope[scope].get(int(c))
            if r is None:
                cells.append({"count": c, "method": "", "text": "—", "tied": "", "margin": ""})
                continue
            margin = ""
            if r["runner_up"] is not None:
                margin = (f"{_fmt(r['margin'])} dB {_interval(r['margin_ci_low'], r['margin_ci_high'])} "
                          f"over {r['runner_up']}")
            cells.append({"count": c, "method": r["method"], "n": r["n"],
                          "text": f"{_fmt(r['mean_psnr'])} dB {_interval(r['ci_low'], r['ci_high'])}",
                          "tied": ", ".join(r["tied"]), "margin": margin,
                          "holds": not r["tied"] and r["runner_up"] is not None})
        rows.append({"scope": scope, "cells": cells})
    return rows


def _comparison_rows(statistics: dict[str, Any], counts: Sequence[int]) -> list[dict[str, Any]]:
    """Per count, every pair over all materials (method_a the higher mean)."""
    out = []
    for c in counts:
        pairs = [p for p in statistics.get("comparisons", []) if int(p["count"]) == int(c)]
        out.append({"count": c, "pairs": [{
            "a": p["method_a"], "b": p["method_b"], "n": p["n"], "diff": _fmt(p["mean_difference"]),
            "raw": "" if p["mean_difference"] is None else repr(float(p["mean_difference"])),
            "ci": _interval(p["ci_low"], p["ci_high"]), "win": _fmt(p["win_rate"], 2),
            "p": _fmt(p["p_value"], 4), "p_adj": _fmt(p["p_adjusted"], 4), "holds": bool(p["holds"]),
        } for p in pairs]})
    return out


def _summary_values(results: ExperimentResults, key: str) -> dict[str, dict[str, float]]:
    raw = results.summary.get(key) or {}
    return {m: {str(c): float(v) for c, v in per.items() if v is not None} for m, per in raw.items()}


def choose_detail_count(counts: Sequence[int], preferred: int = 1438) -> int:
    """The count shown per material: ``preferred`` when run, else the nearest run count."""
    return min(counts, key=lambda c: (abs(c - preferred), -c))


def _category_table(metadata: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    rows: dict[str, dict[str, Any]] = {}
    for meta in metadata.values():
        cat = str(meta.get("category", "unknown"))
        row = rows.setdefault(cat, {"category": cat, "total": 0, "strong": 0, "weak": 0, "one": 0,
                                    "two": 0, "two_colors": 0})
        row["total"] += 1
        anisotropy = meta.get("anisotropy")
        row["strong"] += anisotropy == "strong"
        row["weak"] += anisotropy == "weak"
        highlights = int(meta.get("highlights") or 0)
        row["one"] += highlights == 1
        row["two"] += highlights == 2
        row["two_colors"] += bool(meta.get("two_colors"))
    ordered = sorted(rows.values(), key=lambda r: (-r["total"], r["category"]))
    if ordered:
        total = {"category": "total"}
        for key in ("total", "strong", "weak", "one", "two", "two_colors"):
            total[key] = sum(r[key] for r in ordered)
        ordered.append(total)
    return ordered


def _legacy_report_problem(folder: Path, files: set[str]) -> str | None:
    try:
        doc = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        doc = None
    if not (isinstance(doc, dict) and isinstance(doc.get("provenance"), dict)
            and "report_brdfval_version" in doc["provenance"]):
        return f"is not a brdfval report folder (no {REPORT_MARKER})"
    for name in sorted(files):
        top = name.split("/", 1)[0]
        if top not in _LEGACY_ENTRIES or (top == "assets" and Path(name).suffix not in _LEGACY_SUFFIXES):
            return f"holds {name}, which a brdfval report does not write"
    return None


def report_folder_problem(folder: str | os.PathLike[str]) -> str | None:
    """Why ``folder`` may not be replaced by a report, or None when it may.

    It may when it does not exist, is empty, or is a brdfval report (its `REPORT_MARKER` lists
    every file in it; or, written before the marker, its ``report.json`` and files are a report's).
    """
    folder = Path(folder)
    if not os.path.lexists(folder):
        return None
    if folder.is_symlink() or not folder.is_dir():
        return "is not a folder"
    files = folder_files(folder, ignore=(REPORT_MARKER, STAGING_MARKER))
    marker = read_marker(folder / REPORT_MARKER, REPORT_FORMAT)
    if marker is None:
        if not files:
            return None
        return _legacy_report_problem(folder, files)
    listed = set(marker.get("files") or [])
    extra = sorted(files - listed)
    if extra:
        more = f" and {len(extra) - 1} more" if len(extra) > 1 else ""
        return f"holds {extra[0]}{more}, which its report did not write"
    return None


def _refuse_unless_report(target: Path) -> None:
    problem = report_folder_problem(target)
    if problem:
        raise BRDFPathError(
            target, f"{problem}: brdfval report replaces only a report folder it wrote; choose a new "
                    "--out or move this folder away yourself")


def _clean_stale(target: Path) -> None:
    """Remove what killed report runs left beside ``target`` (see the module notes)."""
    clean_stale_staging(target, _PURPOSE)
    prefix = f".{target.name}.old-"
    for entry in target.parent.iterdir() if target.parent.is_dir() else ():
        pid_text = entry.name[len(prefix):].split("-", 1)[0]
        if (entry.name.startswith(prefix) and pid_text.isdigit() and not pid_alive(int(pid_text))
                and not entry.is_symlink() and entry.is_dir()
                and read_marker(entry / REPORT_MARKER, REPORT_FORMAT) is not None
                and report_folder_problem(entry) is None):
            shutil.rmtree(entry)


def replace_folder(new: Path, target: Path) -> None:
    """Put folder ``new`` in place of report folder ``target``: two renames, the old one deleted after.

    ``target`` must be absent, empty or a report folder (`report_folder_problem`), checked again
    here, just before the swap. Between the renames ``target`` is briefly absent, never
    half-written or mixed.
    """
    _refuse_unless_report(target)
    old = None
    if os.path.lexists(target):
        old = target.with_name(f".{target.name}.old-{os.getpid()}-{secrets.token_hex(4)}")
        os.replace(target, old)
    os.replace(new, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _versions() -> dict[str, str]:
    out = {}
    for name in ("mitsuba", "drjit", "numpy", "scipy", "colour-science", "flip-evaluator"):
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            out[name] = importlib.metadata.version(name)
    return out


def _provenance(results: ExperimentResults, parameters: dict[str, Any]) -> dict[str, Any]:
    run = dict(results.summary.get("provenance") or {})
    return {
        **{f"run_{k}": v for k, v in run.items()},
        "run_parameters": results.summary.get("parameters", {}),
        "results_folder": str(results.path.resolve()),
        "report_date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "report_brdfval_version": __version__,
        "report_machine": f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores, "
                          f"{platform.system()} {platform.release()})",
        "report_python": platform.python_version(),
        "report_versions": _versions(),
        "report_parameters": parameters,
    }


def _flatten(prefix: str, value: Any) -> list[tuple[str, str]]:
    if isinstance(value, dict):
        rows = []
        for k, v in value.items():
            rows += _flatten(f"{prefix}.{k}" if prefix else str(k), v)
        return rows
    if isinstance(value, list | tuple):
        return [(prefix, ", ".join(str(v) for v in value))]
    return [(prefix, str(value))]


def _material_section(
    name: str,
    results: ExperimentResults,
    db: Any,
    assets: Path,
    count: int,
    scenes: Sequence[str],
    render: bool,
    spp: int,
    resolution: int,
) -> dict[str, Any]:
    section: dict[str, Any] = {"name": name, "category": results.categories().get(name, "?"),
                               "patterns": [], "renderings": [], "notes": []}
    section["psnr"] = [(m, _fmt(results.psnr(name, m, count))) for m in results.methods]
    reference = db[name]
    mosaic = mosaic_image(reference)
    write_png(mosaic, assets / f"mosaic_{name}.png")
    section["mosaic"] = f"assets/mosaic_{name}.png"
    candidates = {}
    for method in results.methods:
        pattern_path = results.path / "patterns" / method / str(count) / f"{name}.json"
        if pattern_path.is_file():
            pattern = read_pattern(pattern_path)
            write_png(pattern_image(pattern, mosaic, dim=0.45), assets / f"pattern_{name}_{method}.png")
            section["patterns"].append({"method": method, "count": pattern.count,
                                        "src": f"assets/pattern_{name}_{method}.png"})
        else:
            section["notes"].append(f"No {method} pattern at {count} samples in the results folder.")
            continue
        if render:
            try:
                candidates[method] = reconstruct_result(results.path, method, count, name, db)
            except Exception as exc:  # shown in the report, not hidden
                section["notes"].append(f"{method}: reconstruction failed ({exc}).")
    if render and candidates:
        for scene in scenes:
            out_dir = assets / f"render_{name}_{scene}"
            outcome = rendering_compare.compare_renderings(
                reference, candidates, scene=scene, spp=spp, out_dir=out_dir, width=resolution,
                height=resolution, progress=False)
            grid_png = Path(outcome["files"]["grid_png"])
            section["renderings"].append({
                "scene": scene,
                "src": grid_png.relative_to(assets.parent).as_posix(),
                "metrics": _metrics_rows(outcome),
            })
    return section


@functools.lru_cache(maxsize=2)
def _worker_inputs(results_dir: str, db_path: str) -> tuple[ExperimentResults, Any]:
    return load_results(results_dir), load_database(db_path, build=False)


def _section_in_worker(name: str, results_dir: str, db_path: str,
                       *args: Any) -> tuple[dict[str, Any], list[tuple[type[Warning], str]]]:
    """`_material_section` in a worker process: the run and the database opened there (once).

    Its warnings come back with the section, to be issued in the caller's process: a worker's own
    would print there in Python's multi-line form, past the command line's one-line ``warning:``.
    """
    import warnings

    results, db = _worker_inputs(results_dir, db_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        section = _material_section(name, results, db, *args)
    return section, [(w.category, str(w.message)) for w in caught]


def _sections(chosen: Sequence[str], results: ExperimentResults, db: Any, assets: Path, args: tuple,
              workers: int, progress: bool) -> list[dict[str, Any]]:
    """The detailed sections in the order of ``chosen``; on ``workers`` processes when the database
    is a folder they can open (each material's files are its own, so they never collide)."""
    from tqdm import tqdm

    db_path = getattr(db, "path", None)
    bar = tqdm(total=len(chosen), desc="report materials", unit="material", disable=not progress)
    try:
        if workers <= 1 or len(chosen) < 2 or db_path is None or not Path(db_path).is_dir():
            sections = []
            for name in chosen:
                sections.append(_material_section(name, results, db, assets, *args))
                bar.update(1)
            return sections
        import multiprocessing
        import warnings

        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(workers, len(chosen)), mp_context=context) as pool:
            futures = [pool.submit(_section_in_worker, name, str(results.path), str(db_path), assets, *args)
                       for name in chosen]
            for future in futures:
                future.add_done_callback(lambda _: bar.update(1))
            sections = []
            for future in futures:
                section, caught = future.result()
                for category, message in caught:
                    warnings.warn(message, category, stacklevel=1)
                sections.append(section)
            return sections
    finally:
        bar.close()


def _metrics_rows(outcome: dict[str, Any]) -> list[dict[str, str]]:
    return [
        {"name": name, "psnr": _fmt(m.get("psnr_db")), "ciede2000": _fmt(m.get("ciede2000"), 3),
         "flip": _fmt(m.get("flip"), 4)}
        for name, m in outcome["metrics"].items()
    ]


def build_report(
    results_dir: str | os.PathLike[str],
    out: str | os.PathLike[str],
    db: Any = None,
    materials: Sequence[str] | None = None,
    max_materials: int = 12,
    count: int | None = None,
    scenes: Sequence[str] = ("sphere", "cylinder"),
    render: bool = True,
    spp: int = 64,
    resolution: int = 128,
    pdf: bool = False,
    title: str = "brdfval comparison report",
    progress: bool = True,
    workers: int = 1,
) -> Path:
    """Write the HTML report of an experiment folder into ``out`` (replacing it atomically).

    Parameters
    ----------
    results_dir
        Folder written by ``brdfval evaluate``.
    out
        Report folder to (re)create: ``index.html``, ``assets/``, ``report.json``, optionally
        ``report.pdf``.
    db
        The database the run used (for reference tables and the category table); by default the
        built-in database recorded in the run's provenance, or the default one.
    materials, max_materials
        Materials given a detailed section (default: the run's first ``max_materials``, chosen to
        cover as many categories as possible).
    count
        Sample count of the detailed sections (default: 1438 or the nearest count run).
    scenes, render, spp, resolution
        Comparison renderings (Mitsuba) of each detailed material.
    pdf
        Also print ``report.pdf`` with headless Chromium.
    workers
        Processes making the detailed sections (reconstructions, pattern images, renderings), one
        material each at a time; 1: in this process. The report is the same either way.

    Returns
    -------
    Path
        The report's ``index.html``.
    """
    from jinja2 import Environment, FileSystemLoader, select_autoescape

    target = Path(out)
    refuse_overlap(target, Path(results_dir), "--out", "--results")
    _refuse_unless_report(target)
    results = load_results(results_dir)
    recorded = (results.summary.get("provenance") or {}).get("database") or {}
    if db is None:
        db_path = recorded.get("path")
        db = load_database(db_path) if db_path and Path(db_path).is_dir() else default_database()
    _refuse_other_database(db, recorded)
    counts = results.counts
    detail_count = count if count is not None else choose_detail_count(counts)
    if detail_count not in counts:
        raise BRDFValueError(f"count {detail_count} was not run; the run has counts {counts}")
    if render:  # a misspelt scene is refused before any reconstruction is made or rendered
        for scene in scenes:
            scene_path(scene)
    chosen = list(materials) if materials else _spread_over_categories(results, max_materials)
    unknown = [m for m in chosen if m not in results.materials or m not in db]
    if unknown:
        raise BRDFValueError(
            f"material(s) {', '.join(unknown[:5])} are not in the run at {results.path} (it has "
            f"{', '.join(results.materials[:8])}{', ...' if len(results.materials) > 8 else ''})")

    staging = make_staging_folder(target, _PURPOSE)
    _clean_stale(target)
    try:
        assets = staging / "assets"
        assets.mkdir()
        templates = resources.files("brdfval.reports.templates")
        (assets / "report.css").write_text(templates.joinpath("report.css").read_text())
        figures = []
        for fig in _run_figures(results.path):
            shutil.copy2(fig, assets / fig.name)
            svg = fig.with_suffix(".svg")
            if svg.is_file():
                shutil.copy2(svg, assets / svg.name)
            figures.append({"src": f"assets/{fig.name}", "caption": _figure_caption(fig.stem)})
        sections = _sections(chosen, results, db, assets, (detail_count, scenes, render, spp, resolution),
                             int(workers), progress)
        parameters = {"materials": chosen, "count": detail_count, "scenes": list(scenes),
                      "render": render, "spp": spp, "resolution": resolution}
        provenance = _provenance(results, parameters)
        status = "complete" if results.complete else ("failed" if results.failed else "partial")
        statistics = _statistics(results)
        env = Environment(loader=FileSystemLoader(str(templates)), autoescape=select_autoescape())
        html = env.get_template("report.html.j2").render(
            title=title,
            run_id=results.run_id,
            status=status,
            failed=results.failed,
            missing=results.missing,
            summary_complete=bool(results.summary.get("complete")),
            n_rows=len(results.rows),
            n_expected=len(results.materials) * len(results.methods) * len(counts),
            counts=counts,
            n_s=f"{N_RECIPROCAL_SAMPLES:,}",
            channel_handling=CHANNEL_HANDLING,
            psnr_table=_table_rows(_summary_values(results, "mean_psnr"), results.methods, counts, "max",
                                   top_groups=_top_groups(statistics)),
            statistics=statistics,
            recommendation_rows=_recommendation_rows(statistics, counts),
            comparison_rows=_comparison_rows(statistics, counts),
            is_table=_table_rows(_summary_values(results, "instability"), results.methods, counts, "min"),
            seconds_table=_table_rows(_summary_values(results, "mean_seconds"), results.methods, counts,
                                      None, digits=3),
            figures=figures,
            database={"description": _describe_db(db)},
            category_table=_category_table(dict(db.metadata)),
            materials=sections,
            detail_count=detail_count,
            provenance=provenance,
            provenance_rows=_flatten("", provenance),
        )
        (staging / "index.html").write_text(html, encoding="utf-8")
        (staging / "report.json").write_text(json.dumps({
            "run_id": results.run_id, "status": status, "summary": results.summary,
            "provenance": provenance}, indent=2, default=str))
        if pdf:
            from brdfval.reports.browser import print_pdf

            print_pdf(staging / "index.html", staging / "report.pdf")
        write_marker(staging / REPORT_MARKER, REPORT_FORMAT, run_id=results.run_id,
                     results=str(results.path.resolve()), brdfval_version=__version__,
                     created=provenance["report_date"],
                     files=sorted(folder_files(staging, ignore=(REPORT_MARKER, STAGING_MARKER))))
        replace_folder(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    (target / STAGING_MARKER).unlink(missing_ok=True)
    return target / "index.html"


def _refuse_other_database(db: Any, recorded: dict[str, Any]) -> None:
    """Refuse a database folder that is not the one the run was scored on (its ``index.json``
    differs from the digest the run recorded): its tables would be the references, mosaics and
    renderings of PSNR values computed against other tables."""
    path, want = getattr(db, "path", None), recorded.get("index_sha256")
    if path is None or not want or not Path(path).is_dir():
        return
    have = database_digest(path)
    if have != want:
        raise BRDFValueError(
            f"the database at {path} is not the one the run was scored on (its index.json has SHA-256 "
            f"{have[:16]}..., the run recorded {str(want)[:16]}... for {recorded.get('path', '?')}): give "
            "--db the run's database")


def _run_figures(results_dir: Path) -> list[Path]:
    """The PNG figures of the run: those its results marker lists (all in ``figures/`` without one)."""
    marker = read_marker(results_dir / RESULTS_MARKER, RESULTS_FORMAT)
    if marker is None:
        return sorted((results_dir / "figures").glob("*.png"), key=_figure_order)
    listed = [f for f in marker.get("files") or [] if isinstance(f, str)]
    return sorted((results_dir / f for f in listed
                   if f.startswith("figures/") and f.endswith(".png") and (results_dir / f).is_file()),
                  key=_figure_order)


def _figure_order(path: Path) -> tuple:
    """Figure 6 by increasing count (``fig6_297`` before ``fig6_1438``, which a name sort inverts),
    then Figure 7, then anything else by name."""
    stem = path.stem
    count = stem.removeprefix("fig6_")
    if stem.startswith("fig6_") and count.isdigit():
        return (0, int(count), stem)
    return (1 if stem == "fig7" else 2, 0, stem)


def _describe_db(db: Any) -> str:
    path = getattr(db, "path", None)
    return f"{len(db)} materials at {path}" if path else f"{len(db)} materials"


def _figure_caption(stem: str) -> str:
    if stem.startswith("fig6"):
        count = stem.split("_")[-1]
        return (f"Figure 6 analogue: PSNR of every material at {count} samples, materials sorted by the "
                "PSNR of adaptive sampling; the coloured squares along the bottom show each material's "
                "category.")
    if stem.startswith("fig7"):
        return "Figure 7 analogue: (a) mean PSNR and (b) instability IS versus sample count."
    return stem.replace("_", " ")


def _spread_over_categories(results: ExperimentResults, limit: int) -> list[str]:
    """Up to ``limit`` materials of the run, taken round-robin over categories."""
    by_cat: dict[str, list[str]] = {}
    cats = results.categories()
    for m in results.materials:
        by_cat.setdefault(cats.get(m, "?"), []).append(m)
    chosen: list[str] = []
    queues = [list(v) for _, v in sorted(by_cat.items())]
    while len(chosen) < limit and any(queues):
        for q in queues:
            if q and len(chosen) < limit:
                chosen.append(q.pop(0))
    return chosen


