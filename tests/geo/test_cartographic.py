"""grow= / smooth= / ranges= in the accessor, and EOO / AOO against independent computations."""

import geopandas as gpd
import numpy as np
import pyproj
import pytest
import shapely
from soid_geo.errors import ExtentError, InvalidParameterError

import soid_geo  # noqa: F401  (registers .soid)
from soid_geo.core.schema import outline_columns
from soid_geo.geo.ranges import AOO_CRS, range_measures
from tests.conftest import REPO

COUNTRIES = REPO / "sample_data" / "country_samples.gpkg"


@pytest.fixture(scope="module")
def countries():
    return gpd.read_file(COUNTRIES)


def test_accessor_grow_smooth_ranges(countries):
    exact = countries.soid.outline(mu="auto", by="name")
    out = countries.soid.outline(mu="auto", by="name", grow=True, smooth=True, ranges=True)
    assert list(out.columns[:-1]) == [n for n, _ in outline_columns("name", ranges=True)]
    assert out.is_valid.all() and (out.geometry.geom_type == "MultiPolygon").all()
    assert (out.n_parts.values == exact.n_parts.values).all()
    assert (out.n_holes.values == exact.n_holes.values).all()
    # Grown: more area than the exact outline, by a few per cent.
    ratio = out.area_m2.values / exact.area_m2.values
    assert ((ratio > 1.01) & (ratio < 1.2)).all(), ratio
    # Every point is still covered by its country's outline.
    for name, geom in zip(out.name, out.geometry):
        pts = countries.geometry[countries.name == name]
        assert shapely.covers(geom, pts.values).all()
    assert (out.eoo_km2 >= out.aoo_km2).all() and (out.aoo_km2 > 0).all()
    assert out.attrs["soid_geo"]["params"]["grow"] is True


def test_explode_and_no_crs():
    q = gpd.read_file(REPO / "sample_data" / "quartic_samples.gpkg", layer="r0_020")
    out = q.soid.outline(mu=1.0, grow=True, explode=True, ranges=True)
    assert len(out) == 2 and out.is_valid.all()
    assert out.eoo_km2.isna().all() and out.aoo_km2.isna().all()  # no CRS: no km^2
    assert abs(out.area.sum() / 4.176 - 1) < 0.03


@pytest.mark.parametrize("kw, msg", [
    (dict(grow="far"), "grow must be"),
    (dict(grow=-1), "grow must be"),
    (dict(smooth=0), "smooth must be"),
    (dict(ranges=True, aoo_cell=0), "aoo_cell must be"),
    (dict(ranges=True, aoo_grid="best"), "aoo_grid must be"),
])
def test_bad_options_say_so(countries, kw, msg):
    with pytest.raises(InvalidParameterError, match=msg):
        countries.soid.outline(mu=1.0, **kw)


def _independent_eoo_km2(lonlat):
    """Convex hull by shapely in a Lambert azimuthal equal-area frame, area by Geod."""
    lon0, lat0 = lonlat.mean(axis=0)
    laea = pyproj.CRS.from_proj4(f"+proj=laea +lat_0={lat0} +lon_0={lon0} +ellps=WGS84")
    fwd = pyproj.Transformer.from_crs("EPSG:4326", laea, always_xy=True)
    x, y = fwd.transform(lonlat[:, 0], lonlat[:, 1])
    hull = shapely.MultiPoint(np.column_stack([x, y])).convex_hull
    hx, hy = np.asarray(hull.exterior.coords).T
    lon, lat = fwd.transform(hx, hy, direction="INVERSE")
    area, _ = pyproj.Geod(ellps="WGS84").polygon_area_perimeter(lon, lat)
    return abs(area) / 1e6


def _brute_force_aoo_cells(lonlat, cell):
    """Occupied cells by a plain Python set, points projected point by point."""
    tr = pyproj.Transformer.from_crs("EPSG:4326", AOO_CRS, always_xy=True)
    cells = set()
    for lon, lat in lonlat:
        x, y = tr.transform(lon, lat)
        cells.add((int(np.floor(x / cell)), int(np.floor(y / cell))))
    return len(cells)


@pytest.mark.parametrize("name", ["Cyprus", "Spain"])
def test_eoo_aoo_match_independent_computation(countries, name):
    pts = countries.geometry[countries.name == name]
    lonlat = shapely.get_coordinates(pts.values)
    for cell in (2000.0, 10000.0):
        m = range_measures(pts, aoo_cell=cell)
        assert m["aoo_cells"] == _brute_force_aoo_cells(lonlat, cell)
        assert m["aoo_km2"] == m["aoo_cells"] * cell**2 / 1e6
    # Hulls in different frames: the same vertices, great-circle vs LAEA edges.
    m = range_measures(pts)  # 2 km cells: AOO well below the hull's area
    assert m["eoo_km2"] > m["aoo_km2"]
    assert m["eoo_km2"] == pytest.approx(_independent_eoo_km2(lonlat), rel=2e-3)


def test_iucn_rules_eoo_at_least_aoo_and_shifted_grid():
    # Three records 1 km apart: hull area ~0.4 km^2 < AOO 12 km^2 -> EOO = AOO.
    ll = np.array([[10.0, 50.0], [10.014, 50.0], [10.0, 50.009]])
    m = range_measures(ll, crs="EPSG:4326")
    assert m["aoo_cells"] <= 3 and m["eoo_km2"] == m["aoo_km2"]
    # The minimum over shifted grids never exceeds the fixed grid's count.
    rng = np.random.default_rng(3)
    ll = np.column_stack([10 + rng.random(300) * 0.3, 50 + rng.random(300) * 0.2])
    fixed = range_measures(ll, crs="EPSG:4326")["aoo_cells"]
    best = range_measures(ll, crs="EPSG:4326", aoo_grid="min")["aoo_cells"]
    assert best <= fixed


def test_eoo_refuses_more_than_a_hemisphere():
    ll = np.array([[0.0, 0.0], [120.0, 0.0], [-120.0, 0.0], [0.0, 80.0]])
    with pytest.raises(ExtentError, match="hemisphere"):
        range_measures(ll, crs="EPSG:4326")
    with pytest.raises(InvalidParameterError, match="CRS"):
        range_measures(ll)


def test_a_group_over_a_hemisphere_is_one_row_not_an_error(countries):
    """by=: the wide group's EOO is NaN (its AOO counted), the other groups' rows stand."""
    wide = gpd.GeoDataFrame(
        {"name": ["wide"] * 4},
        geometry=gpd.points_from_xy([0.0, 120.0, -120.0, 0.0], [0.0, 0.0, 0.0, 80.0]),
        crs=countries.crs)
    layer = gpd.GeoDataFrame(
        gpd.pd.concat([countries[["name", "geometry"]], wide], ignore_index=True),
        crs=countries.crs)
    out = layer.soid.outline(mu="auto", by="name", ranges=True).set_index("name")
    assert out.loc["wide", "status"].startswith("empty:")  # the outline's own reason
    assert np.isnan(out.loc["wide", "eoo_km2"]) and out.loc["wide", "aoo_km2"] == 16.0
    ref = countries.soid.outline(mu="auto", by="name", ranges=True).set_index("name")
    np.testing.assert_allclose(out.loc[ref.index, "eoo_km2"], ref["eoo_km2"])
    # Two records: no hull, so the EOO is the AOO (the IUCN's rule), as in QGIS.
    two = range_measures(np.array([[10.0, 50.0], [10.5, 50.0]]), crs="EPSG:4326")
    assert two["eoo_km2"] == two["aoo_km2"] == 8.0
