"""``brdfval main``: the training database is taken from the built-in one, not measured again."""

from __future__ import annotations

import json

import pytest

from brdfval.cli.main_job import plan_main_job, seed_from_built
from brdfval.data.database import load_database, material_names
from brdfval.databases import build, build_database
from brdfval.errors import BRDFValueError

NAMES = [material_names()[i] for i in (2, 20, 45)]


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    return build_database(tmp_path_factory.mktemp("main-source") / "db", names=NAMES, workers=1,
                          progress=False)


def _no_measuring(*args, **kwargs):
    raise AssertionError("a material was measured although the built-in database holds it")


def test_subset_database_is_copied_from_the_built_in_one(source, tmp_path, monkeypatch):
    target = tmp_path / "main-db"
    assert seed_from_built(target, source, NAMES[:2]) == 2
    monkeypatch.setattr(build, "_build_one", _no_measuring)
    build_database(target, names=NAMES[:2], workers=1, progress=False)
    copy, original = load_database(target, build=False), load_database(source, build=False)
    assert list(copy.names) == NAMES[:2]
    for name in NAMES[:2]:
        assert (copy[name].values == original[name].values).all()
    assert seed_from_built(target, source, NAMES[:2]) == 0  # nothing left to copy


def test_a_material_the_source_lacks_is_measured(source, tmp_path):
    target = tmp_path / "main-db"
    wanted = [NAMES[0], material_names()[60]]
    assert seed_from_built(target, source, wanted) == 1
    build_database(target, names=wanted, workers=1, progress=False)
    assert list(load_database(target, build=False).names) == sorted(wanted)


def test_nothing_is_copied_across_identities(source, tmp_path):
    other_seed = tmp_path / "seed5"
    assert seed_from_built(other_seed, source, NAMES, seed=5) == 0
    assert not other_seed.exists()
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert seed_from_built(foreign, source, NAMES) == 0
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    other = tmp_path / "other"
    other.mkdir()
    manifest = json.loads((source / "build.json").read_text())
    (other / "build.json").write_text(json.dumps({**manifest, "seed": 7}))
    assert seed_from_built(other, source, NAMES) == 0


def test_plan_of_the_default_job_has_a_training_subset(tmp_path):
    plan = plan_main_job(tmp_path)
    assert len(plan.queries) == 12 and len(plan.database) == 72 and set(plan.queries) <= set(plan.database)


class _Captured(BRDFValueError):
    """What the stand-in experiment raises once it has seen its configuration."""


def test_cache_option_reaches_the_experiment(source, tmp_path, monkeypatch):
    """``brdfval main --cache DIR`` and ``brdfval evaluate --cache DIR`` run the experiment on DIR."""
    import dataclasses

    from brdfval.cli import evaluate as evaluate_cli
    from brdfval.cli import main as cli_main
    from brdfval.cli import main_job

    seen = []

    def capture(config, progress=True):
        seen.append(config.cache)
        raise _Captured

    monkeypatch.setattr(main_job, "run_evaluate", capture)
    monkeypatch.setattr(evaluate_cli, "run_evaluate", capture)
    # the built database as the training one (nothing to build), its materials the queries
    plan = dataclasses.replace(plan_main_job(tmp_path), queries=tuple(NAMES), database=tuple(NAMES),
                               db_dir=source, cache_dir=tmp_path / "shared")
    with pytest.raises(_Captured):
        main_job.run_main_job(plan, workers=1, progress=False, source=source)
    with pytest.raises(_Captured):
        main_job.run_main_job(dataclasses.replace(plan, cache_dir=None), workers=1, progress=False,
                              source=source)
    assert cli_main(["evaluate", "--db", str(source), "--out", str(tmp_path / "out"), "--cache",
                     str(tmp_path / "c2"), "--quiet"]) != 0  # the stand-in's error, after the config
    assert seen == [str(tmp_path / "shared"), None, str(tmp_path / "c2")]


def test_a_report_folder_it_cannot_replace_is_refused_before_the_experiment(source, tmp_path, monkeypatch):
    """Found by the audit of 2026-12-24: the main job refused a foreign reports/main/ only after its
    minutes of experiment."""
    import dataclasses

    from brdfval.cli import main_job
    from brdfval.errors import BRDFPathError

    def no_experiment(*args, **kwargs):
        raise AssertionError("the experiment ran although its report could not be written")

    monkeypatch.setattr(main_job, "run_evaluate", no_experiment)
    monkeypatch.setattr(main_job, "build_database", no_experiment)
    plan = dataclasses.replace(plan_main_job(tmp_path), queries=tuple(NAMES), database=tuple(NAMES),
                               db_dir=source)
    plan.report_dir.mkdir(parents=True)
    (plan.report_dir / "notes.txt").write_text("mine")
    with pytest.raises(BRDFPathError, match="reports/main: is not a brdfval report folder") as info:
        main_job.run_main_job(plan, workers=1, progress=False, source=source)
    assert "move this folder away" in str(info.value)
    assert (plan.report_dir / "notes.txt").read_text() == "mine"
    assert not plan.results_dir.exists()
