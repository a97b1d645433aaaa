"""Editing a method's code invalidates exactly the stored results that depend on it.

The sources are edited in memory (`brdfval.sampling.artefacts` reads them through `_read_source`):
an edit appends a statement to one module, as a change of its code would.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from brdfval.data.database import material_names
from brdfval.experiments import evaluate
from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate
from brdfval.sampling import METHODS, artefacts

DB_NAMES = [material_names()[i] for i in (9, 20, 45, 62)]
QUERY = DB_NAMES[1]
ALL = set(METHODS)


@pytest.fixture(scope="module")
def db(tmp_path_factory, built_db) -> Path:
    return built_db(tmp_path_factory.mktemp("identity") / "db", DB_NAMES)


@pytest.fixture
def edit(monkeypatch):
    """``edit(module, change)``: read ``module``'s source as changed by ``change(source)``."""
    original = artefacts._read_source
    edits: dict[Path, object] = {}

    def read(path: Path) -> str:
        source = original(path)
        change = edits.get(Path(path).resolve())
        return change(source) if change else source

    def apply(module: str, change=lambda source: source + "\n_EDITED_FOR_A_TEST = 1\n") -> None:
        edits[artefacts._module_file(module).resolve()] = change
        artefacts.clear_identity_cache()

    monkeypatch.setattr(artefacts, "_read_source", read)
    artefacts.clear_identity_cache()
    yield apply
    artefacts.clear_identity_cache()


def _plan(db: Path, out: Path, methods=tuple(METHODS)) -> tuple[dict[str, str], dict[str, set[str]]]:
    """Task key per method (one query, one count) and shared-computation labels per producer."""
    config = EvaluateConfig(db=str(db), out=str(out), methods=list(methods), counts=[297], materials=[QUERY],
                            passes=0, workers=1)
    shared, tasks, _ = evaluate._plan(config, out)
    jobs: dict[str, set[str]] = {}
    for job in shared:
        jobs.setdefault(job["kind"], set()).add(job["key"])
    return {t["method"]: t["key"] for t in tasks}, jobs


@pytest.fixture(scope="module")
def unedited(db, tmp_path_factory) -> tuple[Path, tuple[dict[str, str], dict[str, set[str]]]]:
    """A results folder and the plan of every method in it before any edit (read by the tests)."""
    artefacts.clear_identity_cache()
    out = tmp_path_factory.mktemp("unedited")
    return out, _plan(db, out)


@pytest.mark.parametrize(
    ("module", "tasks", "shared"),
    [
        ("brdfval.sampling.proposed2", {"proposed2"}, set()),
        ("brdfval.sampling.slices", {"slices", "proposed1", "oracle"}, set()),  # proposed1's slices
        ("brdfval.sampling.lincomb", {"lincomb", "linbasis"}, set()),  # linbasis's D-optimal choice
        ("brdfval.sampling.uniform", {"uniform"}, {"uniform"}),
        ("brdfval.sampling.adaptive", {"adaptive", "global", "proposed1", "oracle"}, {"adaptive", "global"}),
        ("brdfval.sampling.templates", {"lincomb", "linbasis", "proposed1", "proposed2", "oracle"}, set()),
        ("brdfval.sampling.matching", {"proposed1", "proposed2", "oracle"}, set()),
        ("brdfval.reconstruction.tps", ALL, {"adaptive", "uniform", "global"}),
        ("brdfval.data.metrics", ALL, set()),  # the score of every task (and the oracle's choice)
        ("brdfval.experiments.evaluate", set(), set()),  # the harness: no result depends on it
        ("brdfval.reports.report", set(), set()),
    ],
)
def test_an_edit_invalidates_exactly_what_depends_on_it(db, unedited, edit, module, tasks, shared):
    out, (before_tasks, before_shared) = unedited
    edit(module)
    after_tasks, after_shared = _plan(db, out)
    assert {m for m in before_tasks if before_tasks[m] != after_tasks[m]} == tasks
    assert {k for k in before_shared if before_shared[k] != after_shared[k]} == shared


def test_docstrings_and_comments_do_not_count(db, tmp_path, edit):
    before = _plan(db, tmp_path)
    edit("brdfval.sampling.proposed2",
         lambda source: source.replace('"""', '"""Edited. ', 1).replace("\n", "  # a comment\n", 3))
    assert _plan(db, tmp_path) == before


def test_rerun_after_an_edit_runs_only_the_edited_methods_tasks(db, tmp_path, edit):
    out = tmp_path / "run"
    config = EvaluateConfig(db=str(db), out=str(out), methods=["adaptive", "slices", "proposed1"],
                            counts=[297], materials=[QUERY], passes=0, workers=1)
    first = run_evaluate(config, progress=False)
    assert first.executed == 3 and first.failed == 0
    stored = sorted((out / "cache" / "adaptive").rglob("*.json"))
    edit("brdfval.sampling.slices")
    second = run_evaluate(config, progress=False)
    assert second.executed == 2 and second.cached == 1  # slices, and proposed1 (its matching slices)
    assert sorted((out / "cache" / "adaptive").rglob("*.json")) == stored  # its patterns reused
    edit("brdfval.sampling.adaptive")
    third = run_evaluate(config, progress=False)
    assert third.executed == 2 and third.cached == 1  # adaptive and proposed1, on new patterns
    folders = sorted(p.name for p in (out / "cache" / "adaptive").iterdir())
    assert len(folders) == 2  # the old patterns stay where they were, the new ones beside them
