"""The detailed sections made on worker processes give the report made in one process (issue 16)."""

from __future__ import annotations

import json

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
