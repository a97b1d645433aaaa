"""The detailed sections made on worker processes give the report made in one process (issue 16)."""

from __future__ import annotations

import json

import pytest

from brdfval.data.database import load_database
from brdfval.reports import build_report


def _files(folder):
    """Every asset's bytes; of a rendering's metrics.json its metrics (the files it names are in the
    report's staging folder, whose name is random)."""
    files = {}
    for p in sorted((folder / "assets").rglob("*")):
        if p.is_file():
            files[p.relative_to(folder).as_posix()] = (json.loads(p.read_text())["metrics"]
                                                       if p.name == "metrics.json" else p.read_bytes())
    return files


def test_sections_on_two_processes_equal_one_process(complete_results, small_db, tmp_path):
    db = load_database(small_db, build=False)
    kw = dict(db=db, spp=2, resolution=16, scenes=("sphere",), progress=False)
    one = build_report(complete_results, tmp_path / "one", workers=1, **kw).parent
    two = build_report(complete_results, tmp_path / "two", workers=2, **kw).parent
    a, b = _files(one), _files(two)
    assert set(a) == set(b) and any(name.endswith("grid.png") for name in a)
    assert [n for n in a if a[n] != b[n]] == []  # pattern images, mosaics, renderings, metrics
    strip = lambda html: "\n".join(line for line in html.splitlines() if "20" not in line or ":" not in line)  # noqa: E731
    assert strip((one / "index.html").read_text()) == strip((two / "index.html").read_text())



@pytest.fixture(scope="module")
def glossy_results(tmp_path_factory, built_db):
    """A run on a database holding m139_plastic03, whose table's directional albedo exceeds 1 (a
    lobe narrower than the grid; benchmarks/RESULTS.md): rendering it warns."""
    from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate

    root = tmp_path_factory.mktemp("glossy")
    db = built_db(root / "db", ["m139_plastic03", "m009_fabric01"])
    run_evaluate(EvaluateConfig(db=str(db), out=str(root / "run"), methods=["uniform"], counts=[150],
                                workers=1), progress=False)
    return root / "run", db


def test_warnings_of_worker_processes_are_issued_in_the_callers(glossy_results, tmp_path):
    """A worker's warnings (a table gaining energy) are issued in the calling process, as with one
    process: they printed in the worker in Python's multi-line form, out of the command line's
    one-line ``warning:`` and out of reach of the caller's warning filters."""
    import warnings

    results, db_path = glossy_results
    kw = dict(db=load_database(db_path, build=False), spp=2, resolution=16, scenes=("sphere",),
              progress=False)
    caught = {}
    for workers in (1, 2):
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            build_report(results, tmp_path / f"w{workers}", workers=workers, **kw)
        caught[workers] = {(w.category.__name__, str(w.message)) for w in record}
    energy = [text for name, text in caught[1] if name == "UTIAEnergyWarning"]
    assert any("m139_plastic03" in text for text in energy), caught[1]
    assert caught[2] == caught[1]
