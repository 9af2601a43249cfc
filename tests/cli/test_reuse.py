"""`soid outline` triangulates each group once for all its outputs; -progress moves per group."""

import geopandas as gpd
import pytest
from click.testing import CliRunner

from soid_geo.cli import util
from soid_geo.cli.commands import outline as outline_cmd
from soid_geo.cli.commands import spectrum as spectrum_cmd
from soid_geo.cli.main import cli

from .helpers import REPO

COUNTRIES = REPO / "sample_data" / "country_samples.gpkg"


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.mark.parametrize("mu, n_mu", [("1", 1), ("1,auto,1.2", 3)])
def test_all_outputs_from_one_triangulation_per_group(diagram_calls, tmp_path, mu, n_mu):
    out = tmp_path / "out.gpkg"
    r = run("outline", COUNTRIES, out, "--by", "name", "--mu", mu, "--labels", out,
            "--diagram", out, "--irregularities", out)
    assert r.exit_code == 0, r.output
    n_groups = gpd.read_file(COUNTRIES).name.nunique()
    assert diagram_calls["diagram"] == n_groups  # was 4 per group (one per output)
    assert diagram_calls["reconstruct"] == n_groups * n_mu  # each kept for the other outputs
    layers = {name: gpd.read_file(out, layer=name) for name in
              ("out", "out_labels", "out_diagram", "out_irregularities")}
    assert len(layers["out"]) == n_groups * n_mu
    assert len(layers["out_labels"]) == n_mu * len(gpd.read_file(COUNTRIES))
    # the same mu everywhere, per group (the automatic one differs between groups)
    used = layers["out"].groupby(["name", "mu"]).size().index
    for name in ("out_labels", "out_diagram"):
        assert set(layers[name].groupby(["name", "mu"]).size().index) == set(used), name


@pytest.fixture
def ticks(monkeypatch):
    """Every fraction the commands' progress line is advanced to."""
    seen = []

    class Recording(util.Progress):
        def __call__(self, fraction):
            if self.enabled:
                seen.append(float(fraction))
            super().__call__(fraction)

    monkeypatch.setattr(outline_cmd, "Progress", Recording)
    monkeypatch.setattr(spectrum_cmd, "Progress", Recording)
    return seen


def test_progress_advances_per_group(ticks, tmp_path):
    r = run("outline", COUNTRIES, tmp_path / "o.gpkg", "--by", "name", "--mu", "1,auto",
            "--labels", tmp_path / "l.gpkg", "-progress")
    assert r.exit_code == 0, r.output
    assert r.stderr.startswith("0...10...20") and r.stderr.endswith("100 - done.\n")
    assert ticks == sorted(ticks) and ticks[-1] == 1.0
    n_groups = gpd.read_file(COUNTRIES).name.nunique()
    # outline from 0.2 to 0.65, then labels to 0.75: a tick per group and mu
    # (the last one at the end of the span, where the next step starts)
    for lo, hi in ((0.2, 0.65), (0.65, 0.75)):
        inside = {round(t, 9) for t in ticks if lo + 1e-9 < t < hi - 1e-9}
        assert len(inside) == 2 * n_groups - 1, (lo, hi)


def test_spectrum_progress_per_group(ticks):
    r = run("spectrum", COUNTRIES, "--by", "name", "--mus", "1,1.5", "-progress")
    assert r.exit_code == 0, r.output
    n_groups = gpd.read_file(COUNTRIES).name.nunique()
    assert len([t for t in ticks if 0.2 + 1e-9 < t < 0.8 - 1e-9]) == n_groups - 1
    assert "100 - done." in r.stderr


def test_progress_steps_in_the_debug_log(tmp_path):
    r = run("outline", COUNTRIES, tmp_path / "o.gpkg", "--by", "name", "-vv")
    assert r.exit_code == 0, r.output
    assert "soid: outline: group name='Spain', mu=1" in r.stderr
