"""``benchmarks/bench_plugin_gpu.py`` on its CPU path (issue 14, item 6).

No CUDA device is available to these tests: the script's comparison runs with ``llvm_ad_rgb`` as
both candidate and reference (independent seeds, a tiny image), and the default run must stop
with exit code 2 and say that nothing was measured. The GPU run itself is recorded in
``benchmarks/RESULTS.md`` only when a machine with a CUDA device ran it.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_plugin_gpu.py"
RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "RESULTS.md"


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=600,
                          cwd=cwd, env=dict(os.environ, BRDFVAL_NO_CUDA="1"))


def test_cpu_path_agrees_and_writes_its_block(tmp_path, mi):
    results = tmp_path / "RESULTS.md"
    results.write_text(RESULTS.read_text())
    args = ("--candidate", "llvm_ad_rgb", "--scenes", "sphere", "--res", "16", "--spp", "4", "--renders", "3",
            "--write-results", str(results))
    run = _run(*args, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    rows = [line for line in run.stdout.splitlines() if line.startswith("| sphere |")]
    assert len(rows) == 3  # the tabulated conductor, the RGL measurement, the built-in baseline
    assert all("| yes |" in row for row in rows)
    text = results.read_text()
    assert text.count("<!-- bench_plugin_gpu:start -->") == 1
    plugin_section = text.split("## Mitsuba plugin", 1)[1].split("\n## ", 1)[0]
    assert "bench_plugin_gpu.py --res 16 --spp 4 --renders 3" in plugin_section
    # a second run replaces the block instead of adding one (in this process: a second interpreter
    # would only import and compile again); the script sets llvm_ad_rgb, the session's is restored
    spec = importlib.util.spec_from_file_location("bench_plugin_gpu", SCRIPT)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    variant = mi.variant()
    try:
        assert script.main(list(args)) == 0
    finally:
        mi.set_variant(variant)
    again = results.read_text()
    assert again.count("<!-- bench_plugin_gpu:start -->") == 1
    def outside(t: str) -> str:
        """The file without the block, whitespace normalised."""
        t = re.sub(r"<!-- bench_plugin_gpu:start -->.*?<!-- bench_plugin_gpu:end -->", "", t, flags=re.S)
        return " ".join(t.split())

    # nothing but the block changed
    assert outside(again) == outside(text) == outside(RESULTS.read_text())


def test_without_cuda_nothing_is_measured(tmp_path):
    run = _run("--res", "16", cwd=tmp_path)
    assert run.returncode == 2
    assert "no CUDA device" in run.stderr and "nothing was measured" in run.stderr
