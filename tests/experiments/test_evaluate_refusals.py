"""A refused evaluate run creates nothing; an interrupted one leaves a folder that describes itself.

Found by the audit of the material scientist's path (2026-12-24): a run refused for an unknown
material, a missing database or a ``--cache`` that is a file had already created ``--out`` with
its lock and marker; a run stopped with Ctrl-C left the earlier run's ``summary.json`` beside
patterns it had begun to replace, and a report of the folder mixed the two runs.
"""

from __future__ import annotations

import json

import pytest

from brdfval.data.database import material_names
from brdfval.errors import BRDFFormatError, BRDFPathError, BRDFValueError
from brdfval.experiments import evaluate as evaluate_module
from brdfval.experiments.evaluate import RESULTS_MARKER, EvaluateConfig, run_evaluate
from brdfval.reports.results import load_results

DB_NAMES = [material_names()[i] for i in (2, 20, 45)]
QUERIES = DB_NAMES


@pytest.fixture(scope="module")
def db(tmp_path_factory, built_db):
    return built_db(tmp_path_factory.mktemp("refusals") / "db", DB_NAMES)


def _config(database, out, **kw):
    config = dict(db=str(database), out=str(out), methods=["adaptive", "proposed1"], counts=[150],
                  materials=QUERIES, workers=1)
    config.update(kw)
    return EvaluateConfig(**config)


@pytest.mark.parametrize("change, error, text", [
    ({"materials": ["m999_nothere01"]}, BRDFValueError, "m999_nothere01"),
    ({"counts": [150, 40000]}, BRDFValueError, "40000"),
    ({"counts": [0]}, BRDFValueError, "count 0"),
    ({"methods": ["adaptive", "bogus"]}, BRDFValueError, "bogus"),
    ({"db": "/nonexistent/brdfval-db"}, BRDFFormatError, "/nonexistent/brdfval-db"),
])
def test_a_refused_run_creates_no_folder(db, tmp_path, change, error, text):
    out = tmp_path / "new" / "out"
    with pytest.raises(error, match=text):
        run_evaluate(_config(db, out, **change), progress=False)
    assert not (tmp_path / "new").exists()


def test_a_cache_that_is_a_file_is_refused_before_anything_is_written(db, tmp_path):
    cache = tmp_path / "cache"
    cache.write_text("my notes")
    with pytest.raises(BRDFPathError, match="is not a folder"):
        run_evaluate(_config(db, tmp_path / "out", cache=str(cache)), progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache"]
    assert cache.read_text() == "my notes"


def test_an_interrupted_run_writes_itself_as_partial_and_never_mixes_with_the_earlier(db, tmp_path,
                                                                                     monkeypatch):
    out = tmp_path / "out"
    run_evaluate(_config(db, out), progress=False)
    earlier = json.loads((out / "summary.json").read_text())
    real = evaluate_module._select_and_score
    calls = []

    def stopped_after_two(payload):  # Ctrl-C while the third task of the new run is chosen
        calls.append(payload["material"])
        if len(calls) > 2:
            raise KeyboardInterrupt
        return real(payload)

    monkeypatch.setattr(evaluate_module, "_select_and_score", stopped_after_two)
    with pytest.raises(KeyboardInterrupt):
        run_evaluate(_config(db, out, parameters={"proposed1": {"budget": "strict"}}), progress=False)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run_id"] != earlier["run_id"]
    assert summary["complete"] is False and summary["run"]["interrupted"] is True
    assert summary["parameters"]["method_parameters"]["proposed1"]["budget"] == "strict"
    # adaptive's tasks do not read proposed1's budget: cached; two proposed1 tasks ran, one is missing
    assert summary["missing"] == [{"material": QUERIES[-1], "method": "proposed1", "count": 150}]
    marker = json.loads((out / RESULTS_MARKER).read_text())
    assert marker["run_id"] == summary["run_id"]
    # every pattern left is one the interrupted run wrote: none of the earlier run's
    for name in marker["files"]:
        if name.startswith("patterns/proposed1/"):
            assert json.loads((out / name).read_text())["parameters"]["budget"] == "strict"
    results = load_results(out)
    assert not results.complete and len(results.rows) == 2 * len(QUERIES) - 1
    monkeypatch.setattr(evaluate_module, "_select_and_score", real)
    stats = run_evaluate(_config(db, out, parameters={"proposed1": {"budget": "strict"}}), progress=False)
    assert (stats.executed, stats.cached) == (1, 2 * len(QUERIES) - 1)  # resumed: nothing redone
    assert json.loads((out / "summary.json").read_text())["complete"] is True


def test_a_report_refuses_a_folder_whose_run_has_not_finished(db, tmp_path):
    out = tmp_path / "out"
    run_evaluate(_config(db, out), progress=False)
    load_results(out)
    marker = json.loads((out / RESULTS_MARKER).read_text())
    del marker["run_id"]  # what a run that started and was killed leaves (written at its start)
    (out / RESULTS_MARKER).write_text(json.dumps(marker))
    with pytest.raises(BRDFFormatError, match="has not finished"):
        load_results(out)


def test_a_damaged_shared_pattern_is_named_once_before_any_work(db, tmp_path):
    out = tmp_path / "out"
    run_evaluate(_config(db, out), progress=False)
    before = (out / "results.csv").read_text()
    damaged = sorted((out / "cache" / "adaptive").rglob(f"{DB_NAMES[1]}.*.json"))[0]
    damaged.write_text(damaged.read_text()[:60])  # a disk that filled, a copy cut short
    for record in (out / "cache" / "tasks").glob("*.json"):
        record.unlink()  # the tasks must run again and read it
    with pytest.raises(BRDFFormatError, match="damaged entry of the pattern cache; remove the file") as info:
        run_evaluate(_config(db, out), progress=False)
    assert info.value.path == str(damaged)
    assert (out / "results.csv").read_text() == before  # nothing lost, nothing replaced
    damaged.unlink()
    run_evaluate(_config(db, out), progress=False)
    rows = lambda text: sorted(line.split(",")[:5] for line in text.splitlines())  # noqa: E731
    assert rows((out / "results.csv").read_text()) == rows(before)
