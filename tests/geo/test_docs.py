"""docs/usage.md runs as written; the figure script works.

The docstring examples of every module: tests/test_docstrings.py.
"""

import doctest
import os
import runpy
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def test_usage_md_examples(monkeypatch):
    monkeypatch.chdir(REPO)
    result = doctest.testfile(
        str(REPO / "docs" / "usage.md"), module_relative=False,
        optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 20
    assert result.failed == 0


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_figure_script(tmp_path):
    os.environ.setdefault("MPLBACKEND", "Agg")
    script = runpy.run_path(str(REPO / "docs" / "usage_figures.py"))
    path = script["main"](tmp_path)
    assert path.exists() and path.stat().st_size > 10_000
