"""``soid outline --grow --smooth --ranges`` (#18), and dask's clear refusal."""

import geopandas as gpd
import numpy as np
import pytest
from click.testing import CliRunner
from soid_geo.errors import InvalidParameterError

from soid_geo.cli.main import cli
from tests.conftest import REPO

QUARTIC = str(REPO / "sample_data" / "quartic_samples.gpkg")
COUNTRIES = str(REPO / "sample_data" / "country_samples.gpkg")


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_grow_smooth_flags(tmp_path):
    exact, grown = tmp_path / "exact.gpkg", tmp_path / "grown.gpkg"
    assert run("outline", QUARTIC, exact, "-q", "--layer", "r0_010").exit_code == 0
    res = run("outline", QUARTIC, grown, "-q", "--layer", "r0_010", "--grow", "--smooth")
    assert res.exit_code == 0, res.output
    a, b = gpd.read_file(exact), gpd.read_file(grown)
    assert b.is_valid.all() and b.n_parts.tolist() == a.n_parts.tolist() == [2]
    assert abs(b.area.iloc[0] / 4.176 - 1) < 0.03 < abs(a.area.iloc[0] / 4.176 - 1)
    n_exact = len(a.geometry.get_coordinates())
    assert len(b.geometry.get_coordinates()) <= n_exact / 2 + 4
    # Values: a distance, a multiple of the spacing, a smoothing width.
    res = run("outline", QUARTIC, tmp_path / "g2.gpkg", "-q", "--layer", "r0_010",
              "--grow", "0.5x", "--smooth", "2")
    assert res.exit_code == 0, res.output


def test_ranges_flag(tmp_path):
    out = tmp_path / "ranges.gpkg"
    res = run("outline", COUNTRIES, out, "-q", "--by", "name", "--ranges", "--aoo-cell", "10000")
    assert res.exit_code == 0, res.output
    g = gpd.read_file(out)
    assert (g.aoo_km2 % 100 == 0).all() and (g.eoo_km2 >= g.aoo_km2).all()


@pytest.mark.parametrize("args, words", [
    (("--grow", "far"), "Invalid value for '--grow'"),
    (("--smooth", "0"), "Invalid value for '--smooth'"),
    (("--aoo-grid", "best"), "Invalid value for '--aoo-grid'"),
])
def test_bad_values_one_line(tmp_path, args, words):
    res = CliRunner().invoke(cli, ["outline", QUARTIC, str(tmp_path / "x.gpkg"), *args])
    assert res.exit_code == 2 and words in res.output and "Traceback" not in res.output


def test_dask_says_not_yet_with_a_numeric_mu_on_one_layer():
    """Its distributed path has no grow / smooth / per-part ranges yet (tests/dask: the rest)."""
    dask_geopandas = pytest.importorskip("dask_geopandas")
    xy = np.mgrid[0:5, 0:5].reshape(2, -1).T.astype(float)
    ddf = dask_geopandas.from_geopandas(
        gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T)), npartitions=2)
    from soid_geo.dask import outline

    for kw in (dict(grow=True), dict(smooth=True), dict(ranges=True, explode=True)):
        with pytest.raises(InvalidParameterError, match="not supported by soid_geo.dask"):
            outline(ddf, mu=1.0, **kw)
