"""A real, small experiment (built-in materials, real evaluate run) shared by the report tests.

The report tests open the reports in headless Chromium: without one they fail, as they must in
CI; ``BRDFVAL_SKIP_BROWSER_TESTS=1`` skips them on purpose, saying so.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from brdfval.errors import BRDFValError
from brdfval.reports.browser import chromium_path

#: Set to 1 to skip the report tests on a machine without Chromium (they fail otherwise).
SKIP_BROWSER_TESTS = "BRDFVAL_SKIP_BROWSER_TESTS"

DB_NAMES = ["m009_fabric01", "m010_fabric03", "m121_wood01", "m137_plastic01", "m003_carpet01"]
QUERIES = ["m009_fabric01", "m121_wood01"]
METHODS = ["adaptive", "uniform", "lincomb", "proposed1"]
COUNTS = [150, 297]


def require_chromium(locate: Callable[[], str] = chromium_path) -> str:
    """Chromium's path; a test failure naming the fix when there is none, a skip only on request."""
    try:
        return locate()
    except BRDFValError as exc:
        if os.environ.get(SKIP_BROWSER_TESTS) == "1":
            pytest.skip(f"{SKIP_BROWSER_TESTS}=1: report tests skipped ({exc})")
        pytest.fail(f"the report tests need headless Chromium and none is installed ({exc}); install it "
                    f"(`bash tools/setup.sh` as root installs Debian's chromium) or set "
                    f"{SKIP_BROWSER_TESTS}=1 to skip them on purpose", pytrace=False)


@pytest.fixture(scope="session", autouse=True)
def chromium() -> str:
    """Every report test needs Chromium (see the module docstring)."""
    return require_chromium()


@pytest.fixture
def chromium_requirement() -> tuple[Callable[..., str], str]:
    """`require_chromium` and the opt-out variable, for the tests of that rule."""
    return require_chromium, SKIP_BROWSER_TESTS


@pytest.fixture(scope="session")
def small_db(tmp_path_factory, built_db) -> Path:
    return built_db(tmp_path_factory.mktemp("report_db") / "db", DB_NAMES)


@pytest.fixture(scope="session")
def complete_results(tmp_path_factory, small_db) -> Path:
    from brdfval.experiments.evaluate import EvaluateConfig, run_evaluate

    out = tmp_path_factory.mktemp("report_runs") / "complete"
    run_evaluate(EvaluateConfig(db=str(small_db), out=str(out), methods=METHODS, counts=COUNTS,
                                materials=QUERIES, workers=1), progress=False)
    return out


@pytest.fixture
def results_copy(tmp_path, complete_results) -> Path:
    """A private copy of the complete results, free to be damaged by a test."""
    return Path(shutil.copytree(complete_results, tmp_path / "results"))
