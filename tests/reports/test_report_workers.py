"""The detailed sections made on worker processes give the report made in one process (issue 16)."""

from __future__ import annotations

import json
import warnings

import pytest

from brdfval.data.database import load_database
from brdfval.reports import build_report

METHODS = ["adaptive", "uniform", "lincomb", "proposed1"]  # those of the report tests' run


def _files(folder):
    """Every asset's bytes; of a rendering's metrics.json its metrics (the files it names are in the
    report's staging folder, whose name is random)."""
    files = {}
    for p in sorted((folder / "assets").rglob("*")):
        if p.is_file():
            files[p.relative_to(folder).as_posix()] = (json.loads(p.read_text())["metrics"]
                                                       if p.name == "metrics.json" else p.read_bytes())
    return files


@pytest.fixture(scope="module")
def reports(tmp_path_factory, built_db):
    """A run of the report tests' methods on a database holding m139_plastic03, whose table's
    directional albedo exceeds 1 (a lobe narrower than the grid; benchmarks/RESULTS.md): rendering
    it warns. Its report made in one process and on two, each with the warnings it issued."""
    from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate

    root = tmp_path_factory.mktemp("glossy")
    db = built_db(root / "db", ["m139_plastic03", "m009_fabric01"])
    run_evaluate(EvaluateConfig(db=str(db), out=str(root / "run"), methods=METHODS, counts=[150],
                                workers=1), progress=False)
    kw = dict(db=load_database(db, build=False), spp=2, resolution=16, scenes=("sphere",), progress=False)
    made = {}
    for workers in (1, 2):
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            index = build_report(root / "run", root / f"w{workers}", workers=workers, **kw)
        made[workers] = index.parent, {(w.category.__name__, str(w.message)) for w in record}
    return made


def test_sections_on_two_processes_equal_one_process(reports):
    (one, _), (two, _) = reports[1], reports[2]
    a, b = _files(one), _files(two)
    assert set(a) == set(b) and any(name.endswith("grid.png") for name in a)
    for method in METHODS:
        assert f"assets/pattern_m139_plastic03_{method}.png" in a
    assert [n for n in a if a[n] != b[n]] == []  # pattern images, mosaics, renderings, metrics
    strip = lambda html: "\n".join(line for line in html.splitlines() if "20" not in line or ":" not in line)  # noqa: E731
    assert strip((one / "index.html").read_text()) == strip((two / "index.html").read_text())


def test_warnings_of_worker_processes_are_issued_in_the_callers(reports):
    """A worker's warnings (a table gaining energy) are issued in the calling process, as with one
    process: they printed in the worker in Python's multi-line form, out of the command line's
    one-line ``warning:`` and out of reach of the caller's warning filters."""
    caught = {workers: warned for workers, (_, warned) in reports.items()}
    energy = [text for name, text in caught[1] if name == "UTIAEnergyWarning"]
    assert any("m139_plastic03" in text for text in energy), caught[1]
    assert caught[2] == caught[1]
