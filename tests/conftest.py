"""Shared test fixtures.

Tests that need the public datasets in ``../shared`` skip cleanly where they
are absent; with ``SOID_REQUIRE_ALL=1`` (set by ``.ci/run``) every skip is a
failure instead, so CI never passes by skipping.
"""

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
REQUIRE_ALL = os.environ.get("SOID_REQUIRE_ALL") == "1"


def shared_dir():
    """Folder of the public test data, or None."""
    for cand in (os.environ.get("SOID_SHARED_DIR"), REPO.parent / "shared", "/work/shared"):
        if cand and (Path(cand) / "datasets").is_dir():
            return Path(cand)
    return None


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if REQUIRE_ALL and report.skipped and not hasattr(report, "wasxfail"):
        report.outcome = "failed"
        report.longrepr = (
            f"skipped under SOID_REQUIRE_ALL=1 (CI never passes by skipping): {report.longrepr}"
        )


@pytest.fixture(scope="session")
def dotpatterns():
    """Loader of ``../shared/datasets/dotpatterns/<name>.txt`` as an (n, 2) array."""
    base = shared_dir()
    if base is None:
        pytest.skip("../shared/datasets not found (set SOID_SHARED_DIR)")
    folder = base / "datasets" / "dotpatterns"

    def load(name):
        return np.loadtxt(folder / f"{name}.txt")

    return load
