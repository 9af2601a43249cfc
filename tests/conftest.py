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

try:  # hypothesis is a test dependency; the QGIS harness has its own conftest
    from hypothesis import settings as _hypothesis_settings

    # CI (SOID_REQUIRE_ALL=1) runs the property tests on a fixed set of examples, so a
    # landing is judged on the code, not on the draw; a developer's run explores new
    # examples each time (the property tests found two core bugs that way).
    _hypothesis_settings.register_profile("ci", derandomize=True, print_blob=True)
    if REQUIRE_ALL:
        _hypothesis_settings.load_profile("ci")
except ImportError:  # pragma: no cover
    pass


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


@pytest.fixture
def diagram_calls(monkeypatch):
    """Count the Diagrams the accessor builds and the reconstructions asked of them.

    Yields a dict ``{"diagram": int, "reconstruct": int}`` updated as the
    accessor (and so the CLI over it) works.  The accessor's cache is
    emptied before and after, so every count starts from a cold cache.
    """
    # imported here: the core tests must not import the accessor (geopandas)
    import soid_geo
    from soid_geo.geo import accessor

    counts = {"diagram": 0, "reconstruct": 0}

    class Counting(soid_geo.Diagram):
        def __init__(self, *args, **kwargs):
            counts["diagram"] += 1
            super().__init__(*args, **kwargs)

        def reconstruct(self, *args, **kwargs):
            counts["reconstruct"] += 1
            return super().reconstruct(*args, **kwargs)

    monkeypatch.setattr(accessor, "Diagram", Counting)
    accessor.clear_cache()
    yield counts
    accessor.clear_cache()
