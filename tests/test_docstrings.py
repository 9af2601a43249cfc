"""Every docstring example of the package runs as written (numpydoc ``Examples``).

The examples are the first code a user copies; a stale one is a bug, and so is
one that warns. Each module's examples run from the repository root (some read
``sample_data/``).
"""

import doctest
import importlib
import pkgutil
import warnings
from pathlib import Path

import pytest

import soid_geo

REPO = Path(__file__).resolve().parents[1]
MODULES = sorted(m.name for m in pkgutil.walk_packages(soid_geo.__path__, "soid_geo.")
                 if not m.name.endswith("__main__"))


@pytest.mark.parametrize("name", MODULES)
def test_examples_run_as_written(monkeypatch, name):
    monkeypatch.chdir(REPO)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    module = importlib.import_module(name)
    with warnings.catch_warnings():
        # an example that warns (lon/lat guessed, a non-conformal CRS) shows a
        # user something the docs do not say: a failure too
        warnings.simplefilter("error")
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS |
                                 doctest.NORMALIZE_WHITESPACE, report=True)
    assert result.failed == 0, f"{result.failed} example(s) of {name} fail (see above)"


def test_the_public_api_has_examples():
    # the count guards against a walk that silently finds nothing
    total = 0
    for name in MODULES:
        finder = doctest.DocTestFinder()
        total += sum(len(t.examples) for t in finder.find(importlib.import_module(name)))
    assert len(MODULES) > 40 and total > 300
