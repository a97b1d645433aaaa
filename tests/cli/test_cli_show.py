"""``brdfval show --subspace``: an elevation that is neither an index nor a grid angle is named as such."""

from __future__ import annotations

import argparse

import pytest

from brdfval.cli.show import parse_subspace


def test_subspaces_by_index_or_degrees():
    assert parse_subspace("4,4") == (4, 4) and parse_subspace("60,75") == (4, 5)
    assert parse_subspace("0,15") == (0, 1)


@pytest.mark.parametrize("text, message", [
    ("6,6", "elevation 6 is neither an index 0..5 nor one of 0, 15, ..., 75 degrees"),  # said: not a degree
    ("61,60", "elevation 61 is neither an index 0..5 nor one of 0, 15, ..., 75 degrees"),
    ("1.5,2", "elevation index 1.5 is not in 0..5"),
    ("4", "is not TI,TV"),
    ("30,nan", "'30,nan': elevations must be finite numbers"),  # audit 2026-12-24: 'invalid value'
    ("inf,4", "elevations must be finite numbers"),
])
def test_bad_subspaces_name_the_value(text, message):
    with pytest.raises(argparse.ArgumentTypeError, match=message.replace(".", r"\.")):
        parse_subspace(text)


@pytest.mark.parametrize("out", ["x.txt", "x.bin", "notes.png"])
def test_an_out_it_cannot_write_is_refused_before_the_table_is_made(tmp_path, capsys, monkeypatch, out):
    """Found by the audit of 2026-12-24: ``show m076_fabric111 --out x.txt`` measured and
    resampled the material first, then refused the extension (a foreign .png likewise)."""
    import brdfval.cli.show as cli
    from brdfval.cli import main

    def no_work(*args, **kwargs):
        raise AssertionError("the table was made before --out was checked")

    monkeypatch.setattr(cli, "load_table", no_work)
    (tmp_path / "notes.png").write_text("my notes")
    assert main(["show", "m076_fabric111", "--out", str(tmp_path / out)]) == 1
    err = capsys.readouterr().err
    assert str(tmp_path / out) in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.png"]
