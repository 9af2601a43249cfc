"""Lon/lat layers with strays on other continents (issue #12): the region, strays left out.

A collection's occurrence export is mostly one state plus a few records far
away (other continents, (0, 0)).  The strays are found on the sphere before
the conformal projection is chosen, so the projection is centred on the
state; strays beyond its hemisphere are left out of the diagram, the others
are gross outliers of ``mu="auto"``: all labelled -1 and reported.
"""

import logging

import geopandas as gpd
import numpy as np
import pytest
import shapely
from click.testing import CliRunner

from soid_geo.cli.main import cli
from soid_geo.core.errors import ExtentError
from soid_geo.geo import io

STRAYS = np.array([[2.35, 48.86], [151.2, -33.87], [139.7, 35.7], [18.4, -33.9], [0.0, 0.0],
                   [84.7, 43.7]])  # Paris, Sydney, Tokyo, Cape Town, (0, 0), Xinjiang
BEYOND = 4  # of them farther than 90 degrees from the state


def _state(n=2500, seed=0):
    """Uniform points in a disk of 1.6 degrees around (-84.75, 43.75), then the strays."""
    rng = np.random.default_rng(seed)
    lon, lat = rng.uniform(-86.5, -83, n), rng.uniform(42, 45.5, n)
    keep = (lon + 84.75) ** 2 + (lat - 43.75) ** 2 < 1.6**2
    ll = np.vstack([np.column_stack([lon[keep], lat[keep]]), STRAYS])
    return gpd.GeoDataFrame({"id": np.arange(len(ll))}, geometry=gpd.points_from_xy(*ll.T),
                            crs="EPSG:4326")


def _lat0(proj):
    return float(proj.split("+lat_0=")[1].split()[0]), float(proj.split("+lon_0=")[1].split()[0])


def test_auto_gives_the_state_and_leaves_the_strays_out(caplog):
    gdf = _state()
    n_state = len(gdf) - len(STRAYS)
    with caplog.at_level(logging.WARNING, logger="soid_geo"):
        out = gdf.soid.outline()
    (row,) = out.itertuples()
    assert (row.n_parts, row.status) == (1, "ok")
    assert row.n_outliers >= len(STRAYS)
    assert row.covered == pytest.approx(n_state / len(gdf), abs=0.01)
    # the region is the state's: within its bounding box, not across the globe
    x0, y0, x1, y1 = row.geometry.bounds
    assert -86.5 <= x0 and x1 <= -83 and 42 <= y0 and y1 <= 45.5 and row.geometry.is_valid
    state = shapely.Point(-84.75, 43.75).buffer(1.6)
    assert row.geometry.intersection(state).area / state.area > 0.9
    # the projection is centred on the state, not pulled towards the strays
    lat0, lon0 = _lat0(out.attrs["soid_geo"]["working_crs"]["all"])
    assert abs(lat0 - 43.75) < 0.1 and abs(lon0 + 84.75) < 0.1
    # every stray -1, every state point in the region; the reason is said once
    lab = gdf.soid.labels()
    assert (lab.iloc[-len(STRAYS):] == -1).all() and (lab.iloc[:n_state] >= 0).mean() > 0.99
    said = [r.getMessage() for r in caplog.records if "hemisphere" in r.getMessage()]
    assert len(said) == 1 and said[0].startswith(f"{BEYOND} of {len(gdf)} point(s)")
    irr = gdf.soid.irregularities()
    assert (irr.kind == "outlier").sum() >= len(STRAYS)


def test_numeric_mu_leaves_the_far_strays_out_too():
    gdf = _state(seed=1)
    out = gdf.soid.outline(mu=8.0)
    lab = gdf.soid.labels(mu=8.0)
    assert out.n_parts.iloc[0] >= 1 and out.geometry.is_valid.all()
    assert out.n_outliers.iloc[0] >= BEYOND
    assert (lab.iloc[-len(STRAYS):] == -1).sum() >= BEYOND


def test_a_layer_spread_over_the_globe_still_asks_to_split():
    rng = np.random.default_rng(2)
    ll = np.column_stack([rng.uniform(-180, 180, 400), rng.uniform(-60, 60, 400)])
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*ll.T), crs="EPSG:4326")
    with pytest.raises(ExtentError, match="hemisphere"):
        gdf.soid.outline()


def test_cli_outlines_a_file_with_strays(tmp_path):
    src = tmp_path / "occurrences.gpkg"
    _state(seed=3).to_file(src, layer="occ", engine="pyogrio")
    before = src.read_bytes()
    dst = tmp_path / "range.gpkg"
    r = CliRunner().invoke(cli, ["outline", str(src), str(dst)], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    assert "more than a hemisphere" in r.stderr and "Traceback" not in r.output
    out = io.read_layer(dst, check=False)
    assert len(out) == 1 and out.status.iloc[0] == "ok" and out.n_parts.iloc[0] == 1
    assert out.n_outliers.iloc[0] >= len(STRAYS) and out.geometry.is_valid.all()
    assert out.geometry.iloc[0].bounds[0] >= -86.5 and out.geometry.iloc[0].bounds[2] <= -83
    assert src.read_bytes() == before  # input untouched


def test_the_range_measures_leave_out_the_same_strays():
    # EOO / AOO of the records the outline keeps: the strays on other continents
    # would make the hull span the globe (a null EOO) and add cells far away.
    from soid_geo.geo.ranges import range_measures

    gdf = _state()
    n_state = len(gdf) - len(STRAYS)
    (row,) = gdf.soid.outline(ranges=True).itertuples()
    state = range_measures(gdf.iloc[:n_state])
    eoo, aoo = state["eoo_km2"], state["aoo_km2"]
    assert row.n_outliers >= len(STRAYS)
    assert row.eoo_km2 == pytest.approx(eoo, rel=1e-9) and row.aoo_km2 == pytest.approx(aoo)
    # a numeric mu leaves no outlier out but the records beyond the hemisphere
    (row1,) = gdf.soid.outline(mu=3.0, ranges=True).itertuples()
    assert row1.n_outliers == BEYOND and np.isfinite(row1.eoo_km2)
    assert row1.eoo_km2 > eoo
