"""``brdfval evaluate`` says what failed where the user looks, and refuses impossible counts at once.

Found by the audit of 2026-12-24: ``--counts 5`` ran, every task failed, and the only lines
printed were an empty table and a matplotlib warning; the reason (Algorithm 1 needs at least 21
samples) was in ``summary.json`` alone. ``--counts 40000`` ran every task into the same failure.
"""

from __future__ import annotations

import pytest

from brdfval.cli import main
from brdfval.data.database import material_names

NAMES = [material_names()[i] for i in (2, 20)]


@pytest.fixture(scope="module")
def db(tmp_path_factory, built_db):
    return built_db(tmp_path_factory.mktemp("cli-evaluate") / "db", NAMES)


def test_a_count_above_the_distinct_samples_is_refused_before_anything(db, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(["evaluate", "--db", str(db), "--methods", "adaptive", "--counts", "297", "40000",
              "--out", str(out), "--quiet"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --counts: expected a sample count of at most 29161" in err and "'40000'" in err
    assert not out.exists()


def test_failed_tasks_are_printed_with_their_reason(db, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["evaluate", "--db", str(db), "--methods", "adaptive", "uniform", "--counts", "5",
                 "--out", str(out), "--workers", "1", "--quiet"]) == 1
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert not any("warning" in ln for ln in lines), err  # no figure legend without lines
    adaptive = [ln for ln in lines if ln.startswith("brdfval evaluate: failed: adaptive 5 ")]
    assert len(adaptive) == 1 and "and 1 more" in adaptive[0] and "got 5" in adaptive[0], err
    uniform = [ln for ln in lines if ln.startswith("brdfval evaluate: failed: uniform 5 ")]
    assert len(uniform) == 1 and "got 5" in uniform[0], err
