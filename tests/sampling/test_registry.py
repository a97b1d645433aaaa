"""The method registry: every method through every driver, and a new method added in one place."""

from __future__ import annotations

import dataclasses
import inspect
import json
from dataclasses import dataclass, field

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.data.database import load_database, material_names
from brdfval.data.formats import read_brdf, read_pattern
from brdfval.data.grid import N_RECIPROCAL_SAMPLES, reciprocal_positions
from brdfval.data.metrics import psnr
from brdfval.errors import BRDFValueError
from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate
from brdfval.reconstruction import reconstruct_pattern
from brdfval.sampling import (
    METHODS,
    MethodContext,
    SamplingMethod,
    live_methods,
    make_parameters,
    sample_source,
    sample_table,
)
from brdfval.sampling.artefacts import module_closure
from brdfval.sampling.measurement import SamplingResult, make_result
from brdfval.sampling.registry import open_resources


@pytest.fixture(scope="module")
def small_db(tmp_path_factory, built_db):
    names = [material_names()[i] for i in (20, 45, 62, 101)]
    return built_db(tmp_path_factory.mktemp("db") / "db", names), names


def _code_of(method: SamplingMethod) -> list:
    """The functions through which the drivers run ``method``."""
    functions = [method.steps if method.steps is not None else method.select, method.reconstruct]
    return [f for f in functions if f is not None]


@pytest.mark.parametrize("name", list(METHODS))
def test_every_method_runs_through_its_entry(small_db, name):
    """Each entry selects exactly ``count`` samples read through the measurer (bounds aside),
    reconstructs a table through its own reconstruction, and names the code it runs."""
    db_path, names = small_db
    method = METHODS[name]
    db = load_database(db_path, build=False)
    query = db[names[1]]
    parameters = {"passes": 0} if "passes" in {f.name for f in dataclasses.fields(method.parameters)} else {}
    result = sample_table(name, query, db, count=300, parameters=parameters)
    # the count, plus what a method measures beyond it by its budget convention (proposed1's
    # paper convention: the 42 matching samples)
    measured = 300 + result.pattern.parameters.get("uncounted", 0)
    assert result.pattern.method == name and result.pattern.count == measured
    assert result.values.shape == (measured, 3)
    np.testing.assert_array_equal(result.values, query.at(result.pattern.positions))
    if method.leave_one_out:
        assert result.pattern.parameters.get("excluded") == [query.name]
        assert result.pattern.source_material != query.name
    params = make_parameters(method, parameters)
    context = MethodContext(count=300, parameters=params, resources=open_resources(method, params, db),
                            query=query.name, exclude=(query.name,) if method.leave_one_out else ())
    table = method.reconstruct(SamplingResult(result.pattern, result.values), context)
    assert np.isfinite(psnr(query, table))
    if method.reconstruct is METHODS["adaptive"].reconstruct:  # splines: exact at the samples
        np.testing.assert_allclose(table.at(result.pattern.positions), result.values, rtol=1e-7, atol=1e-9)
    # the code identity covers the code the drivers run, and the producers of what it reads
    closure = module_closure(method.modules)
    for function in _code_of(method):
        assert inspect.getmodule(function).__name__ in closure, (name, function)
    for artefact in method.artefacts(context):
        assert inspect.getmodule(artefact.producer.compute).__name__ in closure
        assert set(artefact.producer.modules) <= set(closure)


def test_kinds_decide_the_drivers(capsys):
    assert live_methods() == tuple(n for n, m in METHODS.items() if m.kind == "measurement")
    assert {n for n, m in METHODS.items() if not m.ranked} == {"adaptive", "oracle"}
    for command in (["capture", "run"], ["sample"], ["evaluate"]):
        with pytest.raises(SystemExit):
            main([*command, "--help"])
    text = capsys.readouterr().out
    assert "{" + ",".join(live_methods()) + "}" in text  # capture run --live
    assert "{" + ",".join(METHODS) + "}" in text  # sample --method


@pytest.mark.parametrize("name", live_methods())
def test_a_live_source_measures_what_the_offline_selection_measures(small_db, name):
    """The capture's sample source drives the same steps as the offline selection."""
    db_path, names = small_db
    db = load_database(db_path, build=False)
    query = db[names[2]]
    parameters = {"passes": 0} if name == "proposed1" else {}
    source = sample_source(name, 300, db, exclude=query.name, parameters=parameters)
    values, asks = None, 0
    while (positions := source.next_positions(values)) is not None:
        values, asks = query.at(positions), asks + 1
    offline = sample_table(name, query, db, count=300, parameters=parameters)
    np.testing.assert_array_equal(source.result.pattern.positions, offline.pattern.positions)
    assert asks >= 2  # it really measured step by step
    with pytest.raises(BRDFValueError, match="cannot drive a live capture"):
        sample_source("oracle", 300, db)


@pytest.mark.parametrize("method", ["proposed1", "proposed2", "lincomb", "linbasis", "slices"])
def test_sample_command(small_db, tmp_path, method, capsys):
    db, names = small_db
    query = db / f"{names[1]}.bin"
    out = tmp_path / f"{method}.json"
    rc = main(["sample", "--method", method, "--brdf", str(query), "--db", str(db), "--count", "300",
               "--passes", "0", "--out", str(out)])
    assert rc == 0
    pattern = read_pattern(out)
    measured = 300 + pattern.parameters.get("uncounted", 0)
    assert pattern.method == method and pattern.count == measured
    if method == "proposed1":
        # leave-one-out: the query (a database member) is never its own template
        assert pattern.source_material in names and pattern.source_material != names[1]
        assert (db / "templates" / "adaptive").is_dir()
    doc = json.loads(out.read_text())
    assert np.asarray(doc["samples"]).shape == (measured, 4)


def test_reconstruct_command_uses_the_linear_combination_for_lincomb(small_db, tmp_path, capsys):
    db, names = small_db
    query = db / f"{names[1]}.bin"
    pattern_path = tmp_path / "lincomb.json"
    assert main(["sample", "--method", "lincomb", "--brdf", str(query), "--db", str(db), "--count", "300",
                 "--out", str(pattern_path)]) == 0
    out = tmp_path / "recon.bin"
    assert main(["reconstruct", "--brdf", str(query), "--pattern", str(pattern_path), "--db", str(db),
                 "--out", str(out)]) == 0
    reference = read_brdf(query)
    pattern = read_pattern(pattern_path)
    assert pattern.parameters["excluded"] == [names[1]]
    method = METHODS["lincomb"]
    params = make_parameters(method)
    context = MethodContext(count=300, parameters=params,
                            resources=open_resources(method, params, load_database(db, build=False)))
    expected = method.reconstruct(SamplingResult(pattern, reference.at(pattern.positions)), context)
    np.testing.assert_allclose(read_brdf(out).values, expected.values, rtol=1e-12, atol=1e-12)
    # not the thin-plate splines of the other methods (which are far worse here)
    assert psnr(reference, expected) > psnr(reference, reconstruct_pattern(reference, pattern)) + 3


# --- a method added in one place ---------------------------------------------------------------------


@dataclass(frozen=True)
class StrideParameters:
    stride: int = field(default=7, metadata={"help": "every stride-th reciprocal sample"})


def _stride_steps(context: MethodContext):
    """Every ``stride``-th reciprocal sample, measured in two halves (so it really steps)."""
    ids = (np.arange(context.count) * context.parameters.stride) % N_RECIPROCAL_SAMPLES
    first, rest = reciprocal_positions()[ids[:10]], reciprocal_positions()[ids[10:]]
    v_first = yield first
    v_rest = yield rest
    return make_result(np.concatenate([first, rest]), np.concatenate([v_first, v_rest]), method="stride",
                       parameters={"stride": context.parameters.stride})


STRIDE = SamplingMethod(name="stride", kind="measurement", summary="every stride-th sample (a test method)",
                        parameters=StrideParameters, steps=_stride_steps, modules=(__name__,))


@pytest.fixture
def stride_registered(monkeypatch):
    monkeypatch.setitem(METHODS, "stride", STRIDE)
    return STRIDE


def test_a_registered_method_runs_through_sample_evaluate_and_report(stride_registered, small_db, tmp_path,
                                                                      capsys):
    from brdfval.reports import build_report

    db, names = small_db
    out = tmp_path / "stride.json"
    assert main(["sample", "--method", "stride", "--brdf", str(db / f"{names[0]}.bin"), "--count", "200",
                 "--stride-stride", "11", "--out", str(out)]) == 0
    pattern = read_pattern(out)
    assert pattern.method == "stride" and pattern.count == 200 and pattern.parameters["stride"] == 11
    assert "stride" in live_methods()

    run = tmp_path / "run"
    stats = run_evaluate(EvaluateConfig(db=str(db), out=str(run), methods=["adaptive", "stride"],
                                        counts=[120],
                                        materials=names[:2], passes=0, workers=1,
                                        parameters={"stride": {"stride": 5}}), progress=False)
    assert stats.executed == 4 and stats.failed == 0
    summary = json.loads((run / "summary.json").read_text())
    assert summary["complete"] and np.isfinite(summary["mean_psnr"]["stride"]["120"])
    assert summary["instability"]["stride"]["120"] is not None
    assert summary["parameters"]["method_parameters"]["stride"] == {"stride": 5}
    used = read_pattern(run / "patterns" / "stride" / "120" / f"{names[0]}.json")
    assert used.count == 120 and used.parameters["stride"] == 5
    index = build_report(run, tmp_path / "report", db=load_database(db, build=False), render=False,
                         progress=False)
    html = index.read_text()
    assert "stride" in html and f"pattern_{names[0]}_stride.png" in html


def test_without_a_database_folder_the_built_in_one_is_opened_by_default_database(monkeypatch):
    """``db=None`` is the built-in database through `brdfval.databases.default_database` (which
    builds it when missing; the data layer's reader never builds), opened on first use only."""
    from brdfval.sampling import registry

    built_in, opened = object(), []
    monkeypatch.setattr(registry, "default_database", lambda: opened.append(1) or built_in)
    entry = METHODS["lincomb"]
    resources = open_resources(entry, make_parameters(entry), None)
    assert opened == [] and resources.has_database
    assert resources.database is built_in and opened == [1]


def test_a_copy_of_a_database_material_under_another_name_is_left_out(small_db, tmp_path, capsys):
    """Leave-one-out is by values too: ``query.bin`` of a database material (or its half EXR) was
    not left out and became its own template. A distinct measurement (1 % noise) is not left out."""
    from brdfval.data.formats import write_brdf
    from brdfval.data.table import BRDFTable
    from brdfval.sampling.registry import left_out_materials

    db_path, names = small_db
    db = load_database(db_path, build=False)
    original = db[names[1]]
    half = BRDFTable(original.values.astype(np.float16).astype(np.float64), name="query")
    params = make_parameters(METHODS["proposed1"], {"passes": 0})
    resources = open_resources(METHODS["proposed1"], params, db)
    assert left_out_materials(METHODS["proposed1"], resources, half) == (names[1],)
    noise = np.random.default_rng(0).standard_normal(original.values.shape)
    noisy = BRDFTable(original.values * (1 + 0.01 * noise), name="query")
    assert left_out_materials(METHODS["proposed1"], resources, noisy) == ()
    assert left_out_materials(METHODS["uniform"], resources, half) == ()  # learns nothing from the database

    result = sample_table("proposed1", half, db, count=300, parameters={"passes": 0})
    assert result.pattern.parameters.get("excluded") == [names[1]]
    assert result.pattern.source_material != names[1]

    copy = write_brdf(BRDFTable(original.values, name="query"), tmp_path / "query.exr")
    assert main(["sample", "--method", "proposed1", "--brdf", str(copy), "--db", str(db_path),
                 "--count", "300", "--passes", "0", "--out", str(tmp_path / "p.json")]) == 0
    said = f"left out of the database as the query itself (same values): {names[1]}"
    assert said in capsys.readouterr().out
    assert read_pattern(tmp_path / "p.json").source_material != names[1]
