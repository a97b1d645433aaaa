"""A cache folder shared by experiments on different databases (`brdfval.sampling.artefacts`).

What depends on one material only (its adaptive patterns, Algorithm 1 of Section 6; the tasks of
methods that learn nothing from the database) is keyed by that material's table, what depends on
the database (the template methods' tasks) by the database. Database B holds three of database A's
four materials, copied as the main job copies them (`brdfval.cli.main_job.seed_from_built`);
database C is B with one table changed. Computations are counted (`RunStats.shared_executed`,
the Algorithm 1 runs, and the tasks executed and cached), not timed.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from brdfval.cli.main_job import seed_from_built
from brdfval.data.database import load_database, material_names
from brdfval.data.formats.pattern import read_pattern, write_pattern
from brdfval.databases import build_database
from brdfval.experiments import evaluate
from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate
from brdfval.sampling import artefacts
from brdfval.sampling.adaptive import ADAPTIVE_PATTERN, AdaptiveParameters
from brdfval.sampling.artefacts import ArtefactStore, content_key, database_digest, table_digest
from brdfval.sampling.method import Artefact

A_NAMES = [material_names()[i] for i in (9, 20, 45, 62)]
B_NAMES = A_NAMES[1:]
CHANGED = B_NAMES[1]
METHODS = ["adaptive", "slices", "proposed1"]  # proposed1 reads every database material's pattern


@pytest.fixture(scope="module")
def dbs(tmp_path_factory, built_db) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("shared-cache")
    a = built_db(root / "a", A_NAMES)
    assert seed_from_built(root / "b", a, B_NAMES) == len(B_NAMES)  # copied, not measured again
    b = build_database(root / "b", names=B_NAMES, workers=1, progress=False)
    c = root / "c"
    shutil.copytree(b, c)
    # one table changed as a rebuild or re-import changes it: its file and its checksum in the index
    path = c / f"{CHANGED}.bin"
    values = np.frombuffer(path.read_bytes(), dtype="<f8") * 0.75
    path.write_bytes(values.astype("<f8").tobytes())
    index = json.loads((c / "index.json").read_text(encoding="utf-8"))
    for entry in index["materials"]:
        if entry["name"] == CHANGED:
            entry["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    (c / "index.json").write_text(json.dumps(index, indent=1), encoding="utf-8")
    return {"a": a, "b": b, "c": c}


def _run(db: Path, out: Path, cache: Path | None, materials):
    config = EvaluateConfig(db=str(db), out=str(out), methods=METHODS, counts=[297],
                            materials=list(materials), passes=0, workers=1,
                            cache=None if cache is None else str(cache))
    return run_evaluate(config, progress=False)


def _records(cache: Path, db: Path, out: Path, materials) -> dict[tuple, dict]:
    """This run's task records by (method, material): read through its plan's keys."""
    config = EvaluateConfig(db=str(db), out=str(out), methods=METHODS, counts=[297],
                            materials=list(materials), passes=0, workers=1, cache=str(cache))
    _, tasks, _ = evaluate._plan(config, out)
    return {(t["method"], t["material"]): json.loads(Path(t["record_path"]).read_text(encoding="utf-8"))
            for t in tasks}


def _adaptive_files(cache: Path) -> set[Path]:
    return {p for p in (cache / "adaptive").rglob("*.json") if p.name != "key.json"}


@pytest.fixture(scope="module")
def runs(dbs, tmp_path_factory):
    """A, then B and C on A's cache; B again on a cache of its own (cold)."""
    root = tmp_path_factory.mktemp("runs")
    shared = root / "shared-cache"
    stats = {"a": _run(dbs["a"], root / "out-a", shared, A_NAMES)}
    files = {"a": _adaptive_files(shared)}
    stats["b"] = _run(dbs["b"], root / "out-b", shared, B_NAMES)
    files["b"] = _adaptive_files(shared)
    stats["c"] = _run(dbs["c"], root / "out-c", shared, B_NAMES)
    files["c"] = _adaptive_files(shared)
    stats["cold"] = _run(dbs["b"], root / "out-cold", None, B_NAMES)
    return {"root": root, "shared": shared, "stats": stats, "files": files}


def test_a_subset_database_reuses_the_per_material_artefacts(runs):
    a, b = runs["stats"]["a"], runs["stats"]["b"]
    assert (a.failed, b.failed) == (0, 0)
    assert a.shared_executed == len(A_NAMES) and a.executed == len(METHODS) * len(A_NAMES)
    # every Algorithm 1 run of B's materials is found in A's cache: none is run again
    assert b.shared_executed == 0 and b.shared_cached == len(B_NAMES)
    assert runs["files"]["b"] == runs["files"]["a"]
    # adaptive and slices learn nothing from the database: their tasks are A's; proposed1 learns
    # from the database, which is another one, and runs again (on A's stored patterns)
    assert b.cached == 2 * len(B_NAMES) and b.executed == len(B_NAMES)


def test_reuse_is_bit_identical_to_a_cold_run(runs, dbs):
    """B on A's cache gives exactly what B on an empty cache gives (every task, every pattern)."""
    root = runs["root"]
    cold = runs["stats"]["cold"]
    assert cold.shared_executed == len(B_NAMES) and cold.executed == len(METHODS) * len(B_NAMES)
    warm = _records(runs["shared"], dbs["b"], root / "out-b", B_NAMES)
    fresh = _records(root / "out-cold" / "cache", dbs["b"], root / "out-cold", B_NAMES)
    assert warm.keys() == fresh.keys()
    for key in warm:
        for field in ("psnr", "status", "samples", "template", "category"):
            assert warm[key][field] == fresh[key][field], (key, field)
        method, material = key
        p_warm = read_pattern(root / "out-b" / "patterns" / method / "297" / f"{material}.json")
        p_cold = read_pattern(root / "out-cold" / "patterns" / method / "297" / f"{material}.json")
        assert np.array_equal(p_warm.positions, p_cold.positions), key
    for producer_file in _adaptive_files(root / "out-cold" / "cache"):
        twin = runs["shared"] / producer_file.relative_to(root / "out-cold" / "cache")
        assert twin.is_file(), twin  # the same key and file name in both caches
        assert np.array_equal(read_pattern(twin).positions, read_pattern(producer_file).positions)


def test_a_changed_table_invalidates_only_its_own_artefacts(runs):
    c = runs["stats"]["c"]
    assert c.failed == 0
    assert c.shared_executed == 1 and c.shared_cached == len(B_NAMES) - 1  # Algorithm 1 on CHANGED only
    new = runs["files"]["c"] - runs["files"]["b"]
    assert len(new) == 1 and next(iter(new)).name.startswith(f"{CHANGED}.")
    assert runs["files"]["b"] <= runs["files"]["c"]  # the pattern of the old table stays
    # adaptive and slices of CHANGED run again, of the others not; proposed1 learns from the
    # database (its index changed with the table): all of its tasks run again
    assert c.executed == 2 + len(B_NAMES) and c.cached == 2 * (len(B_NAMES) - 1)


def test_per_material_keys_ignore_the_database_and_follow_the_table(dbs, tmp_path):
    a, c = load_database(dbs["a"]), load_database(dbs["c"])
    store_a = ArtefactStore(tmp_path, database_digest(dbs["a"]), tables=a.__getitem__)
    store_c = ArtefactStore(tmp_path, database_digest(dbs["c"]), tables=c.__getitem__)
    params = AdaptiveParameters(passes=0)
    same, changed = B_NAMES[0], CHANGED
    art = {n: Artefact.of(ADAPTIVE_PATTERN, 297, params, n) for n in (same, changed)}
    assert store_a.path(art[same]) == store_c.path(art[same])
    assert store_a.key(art[same]) == store_c.key(art[same])
    assert store_a.path(art[changed]) != store_c.path(art[changed])
    assert store_a.key(art[changed]) != store_c.key(art[changed])
    assert store_c.material_digest(changed) == table_digest(c[changed])
    # the digest of the values read is the checksum of the file
    assert table_digest(c[changed]) == hashlib.sha256((dbs["c"] / f"{changed}.bin").read_bytes()).hexdigest()


def test_a_store_without_tables_says_which_material_it_cannot_key(tmp_path):
    store = ArtefactStore(tmp_path, None)
    with pytest.raises(Exception, match="m000_x"):
        store.path(Artefact.of(ADAPTIVE_PATTERN, 297, AdaptiveParameters(), "m000_x"))


def test_a_pattern_of_the_old_layout_is_not_read_nor_removed(dbs, tmp_path):
    """A store written before per-material keys (the folder keyed by the database): its patterns
    are computed again beside it, and its files are left alone."""
    db = load_database(dbs["b"])
    name, params = B_NAMES[0], AdaptiveParameters(passes=0)
    art = Artefact.of(ADAPTIVE_PATTERN, 297, params, name)
    digest = database_digest(dbs["b"])
    old_key = content_key({"producer": "adaptive", "parameters": dict(art.parameters), "database": digest,
                           "code": artefacts.code_identity(ADAPTIVE_PATTERN.modules)})
    cache = tmp_path / "out" / "cache"
    old = cache / "adaptive" / old_key[:16] / "297" / f"{name}.json"
    store = ArtefactStore(cache, digest, tables=db.__getitem__)
    assert store.path(art) != old and store.folder(art) != old.parent.parent
    # a wrong pattern in the old place: reading it would give the wrong result
    from brdfval.sampling.uniform import uniform_patterns

    write_pattern(uniform_patterns([297])[0], old)
    before = old.read_bytes()
    stats = _run(dbs["b"], tmp_path / "out", None, [name])
    assert stats.failed == 0 and stats.shared_executed == len(B_NAMES)  # computed anew
    assert old.read_bytes() == before
    assert read_pattern(store.path(art)).method == "adaptive"


def test_adaptive_pattern_store_counts_and_follows_a_replaced_table(dbs, tmp_path):
    """`AdaptivePatternStore` (live capture, reports): a table's pattern is computed once, loaded
    after; another table under the same name is another pattern, the first one kept."""
    from brdfval.data.table import BRDFTable
    from brdfval.sampling.pattern_store import AdaptivePatternStore

    table = load_database(dbs["b"])[B_NAMES[0]]
    store = AdaptivePatternStore(tmp_path, passes=0)
    first = store.get(table, 297)
    assert (store.store.misses, store.store.hits) == (1, 0)
    assert np.array_equal(store.get(table, 297).positions, first.positions)
    assert (store.store.misses, store.store.hits) == (1, 1)
    brighter = BRDFTable(table.values * 1.5, name=table.name)
    store.get(brighter, 297)
    assert (store.store.misses, store.store.hits) == (2, 1)
    assert store.path(table.name, 297).name == f"{table.name}.{table_digest(brighter)[:16]}.json"
    assert len(list((tmp_path / "adaptive").rglob(f"{table.name}.*.json"))) == 2
    with pytest.raises(Exception, match="not given"):
        AdaptivePatternStore(tmp_path, passes=0).has(table.name, 297)
