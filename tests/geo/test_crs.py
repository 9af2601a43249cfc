"""Choice of the working CRS and geodesic measures."""

import warnings

import geopandas as gpd
import numpy as np
import pyproj
import pytest

from soid_geo.core.errors import CRSError, ExtentError
from soid_geo.geo.crs import (
    MAX_SHAPE_DISTORTION,
    geodesic_area_perimeter,
    looks_like_lonlat,
    planar_area_perimeter,
    shape_distortion,
    to_lonlat,
    working_frame,
)

from .helpers import SAMPLES

HELSINKI = np.array([[24.90, 60.15], [24.98, 60.17], [24.95, 60.21], [24.93, 60.19]])


def test_lonlat_gets_conformal_stereographic_centred_on_data():
    frame = working_frame(HELSINKI, "EPSG:4326")
    assert frame.kind == "conformal" and frame.is_lonlat
    assert "+proj=sterea" in frame.proj_string
    xy = frame.transform(HELSINKI)
    assert np.abs(xy).max() < 5e3  # centred: a few km from the origin
    # conformal: Tissot indicatrix is a circle over the data
    assert shape_distortion(xy, frame.crs) < 1e-9


def test_antimeridian_centre():
    pts = np.array([[179.5, -17.0], [-179.5, -17.0], [-179.6, -16.5], [179.6, -16.4]])
    frame = working_frame(pts, "EPSG:4326")
    xy = frame.transform(pts)
    assert np.ptp(xy[:, 0]) < 150e3  # one compact cluster, not split by 360 degrees


def test_projected_conformal_used_as_is_without_warning():
    utm = np.array([[500000.0, 6650000.0], [510000.0, 6660000.0], [505000.0, 6670000.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frame = working_frame(utm, "EPSG:32635")
    assert frame.kind == "projected"
    np.testing.assert_array_equal(frame.transform(utm), utm)


def test_non_conformal_projected_crs_warns():
    # plate carree over Scandinavia stretches shapes by a factor of about 2
    xy = pyproj.Transformer.from_crs(4326, 4087, always_xy=True).transform(
        HELSINKI[:, 0], HELSINKI[:, 1])
    xy = np.column_stack(xy)
    assert shape_distortion(xy, "EPSG:4087") > MAX_SHAPE_DISTORTION
    with pytest.warns(UserWarning, match="not conformal"):
        working_frame(xy, "EPSG:4087")


def test_equal_area_small_extent_does_not_warn():
    xy = pyproj.Transformer.from_crs(4326, 3035, always_xy=True).transform(
        [9.9, 10.1, 10.0], [52.0, 52.0, 52.1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert working_frame(np.column_stack(xy), "EPSG:3035").kind == "projected"


def test_no_crs_is_planar_and_warns_only_on_lonlat_looking_data():
    with pytest.warns(UserWarning, match=r"set_crs\('EPSG:4326'\)"):
        frame = working_frame(HELSINKI, None)
    assert frame.kind == "planar" and frame.crs is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        working_frame(np.array([[1200.5, 900.0], [13.0, 44.0], [14.0, 40.0]]), None)
        working_frame(np.mgrid[0:5, 0:5].reshape(2, -1).T.astype(float), None)
    assert looks_like_lonlat(HELSINKI)
    assert not looks_like_lonlat(np.zeros((0, 2)))


@pytest.mark.parametrize("name, lon, lat, span", [
    ("Helsinki", 24.94, 60.17, 0.05),
    ("London, on the prime meridian", -0.12, 51.5, 0.1),
    ("Kampala, on the equator", 32.58, 0.31, 0.1),
    ("Accra, near (0, 0)", -0.2, 5.6, 0.1),
    ("a single building, 10 m", 2.35, 48.86, 1e-4),
    ("across 180, as 0..360", 179.9, -16.8, 0.3),
])
def test_real_lonlat_without_crs_is_caught(name, lon, lat, span):
    rng = np.random.default_rng(0)
    xy = np.column_stack([lon + rng.uniform(0, span, 200), lat + rng.uniform(0, span, 200)])
    xy[:, 0] %= 360  # longitudes written 0..360 are lon/lat too
    assert looks_like_lonlat(xy), name
    with pytest.warns(UserWarning, match="look like longitudes and latitudes"):
        working_frame(xy, None)


@pytest.mark.parametrize("name, xy", [
    ("the quartic sample's [-1.6, 2.4] square", None),
    ("unit square", np.random.default_rng(1).uniform(0, 1, (200, 2))),
    ("[-3, 3] square", np.random.default_rng(2).uniform(-3, 3, (200, 2))),
    ("integer pixel grid", np.mgrid[0:50, 0:50].reshape(2, -1).T.astype(float)),
    ("map units beyond 360", np.random.default_rng(3).uniform(0, 1000, (200, 2))),
])
def test_planar_data_without_crs_is_left_alone(name, xy):
    if xy is None:
        for layer in ("r0_005", "r0_010", "r0_020"):
            gdf = gpd.read_file(SAMPLES / "quartic_samples.gpkg", layer=layer)
            assert not looks_like_lonlat(gdf.get_coordinates().to_numpy()), layer
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                assert gdf.soid.outline(mu=1.0).n_parts.iloc[0] == 2
        return
    assert not looks_like_lonlat(xy), name
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert working_frame(xy, None).kind == "planar"


def test_override():
    frame = working_frame(HELSINKI, "EPSG:4326", crs="EPSG:3067")
    assert frame.kind == "override"
    xy = frame.transform(HELSINKI)
    assert 3e5 < xy[0, 0] < 4e5 and 6.6e6 < xy[0, 1] < 6.8e6
    with pytest.raises(CRSError, match="not a projected CRS"):
        working_frame(HELSINKI, "EPSG:4326", crs="EPSG:4258")
    with pytest.raises(CRSError, match="set_crs"):
        working_frame(HELSINKI, None, crs="EPSG:3067")
    with pytest.raises(CRSError, match="unknown CRS"):
        working_frame(HELSINKI, "EPSG:4326", crs="EPSG:999999")


def test_hemisphere_spread_refused_with_hint():
    pts = np.array([[0.0, 0.0], [100.0, 0.0], [-100.0, 0.0], [0.0, 10.0]])
    with pytest.raises(ExtentError, match="by="):
        working_frame(pts, "EPSG:4326")


def test_geocentric_refused():
    with pytest.raises(CRSError, match="neither geographic nor projected"):
        working_frame(np.array([[1.0, 2.0]]), "EPSG:4978")


def test_to_lonlat_from_projected_and_non_wgs84_datum():
    ll = to_lonlat([[500000.0, 0.0]], "EPSG:32633")
    np.testing.assert_allclose(ll, [[15.0, 0.0]], atol=1e-9)
    np.testing.assert_array_equal(to_lonlat(HELSINKI, "EPSG:4269"), HELSINKI)


def test_geodesic_area_matches_pyproj_and_ignores_projection():
    geod = pyproj.Geod(ellps="WGS84")
    ring = np.array([[24.0, 60.0], [25.0, 60.0], [25.0, 60.5], [24.0, 60.5]])
    hole = np.array([[24.4, 60.2], [24.4, 60.3], [24.6, 60.3], [24.6, 60.2]])  # clockwise
    xy = np.vstack([ring, hole])
    parts = [[np.arange(4), np.arange(4, 8)]]
    a, p = geodesic_area_perimeter(parts, xy, "EPSG:4326")
    a0, p0 = geod.polygon_area_perimeter(ring[:, 0], ring[:, 1])
    a1, p1 = geod.polygon_area_perimeter(hole[:, 0], hole[:, 1])
    assert a[0] == pytest.approx(a0 + a1) and a1 < 0
    assert p[0] == pytest.approx(p0 + p1)
    # the same vertices in UTM: geodesic measures agree (edges are short)
    utm = np.column_stack(
        pyproj.Transformer.from_crs(4326, 32635, always_xy=True).transform(xy[:, 0], xy[:, 1]))
    au, pu = geodesic_area_perimeter(parts, utm, "EPSG:32635")
    assert au[0] == pytest.approx(a[0], rel=1e-4) and pu[0] == pytest.approx(p[0], rel=1e-4)


def test_geodesic_area_of_ring_around_pole_is_the_cap():
    lon = np.linspace(-180, 180, 360, endpoint=False)
    xy = np.column_stack([lon, np.full_like(lon, 85.0)])
    a, _ = geodesic_area_perimeter([[np.arange(360)]], xy, "EPSG:4326")
    r = 6371008.8
    assert a[0] == pytest.approx(2 * np.pi * r**2 * (1 - np.sin(np.radians(85.0))), rel=0.01)


def test_planar_area_perimeter_large_coordinates():
    sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]) + 1e7
    hole = np.array([[0.5, 0.5], [0.5, 1.0], [1.0, 1.0], [1.0, 0.5]]) + 1e7
    a, p = planar_area_perimeter([[np.arange(4), np.arange(4, 8)]], np.vstack([sq, hole]))
    assert a[0] == pytest.approx(4.0 - 0.25) and p[0] == pytest.approx(8.0 + 2.0)
    assert planar_area_perimeter([], sq)[0].shape == (0,)


def test_ring_measures_are_pyprojs_bit_for_bit_and_leave_the_points():
    # The fast path calls pyproj's kernel on slices of one gathered array:
    # the same numbers as the public method, ring by ring, input untouched.
    import pyproj

    from soid_geo.geo.crs import ring_measures

    rng = np.random.default_rng(4)
    ll = np.column_stack([rng.uniform(24, 26, 3000), rng.uniform(60, 61, 3000)])
    before = ll.copy()
    rings = [rng.choice(3000, k, replace=False) for k in rng.integers(3, 12, 500)]
    geod = pyproj.Geod(ellps="WGS84")
    area, perim = ring_measures(rings, ll, geod)
    want = np.array([geod.polygon_area_perimeter(ll[r, 0], ll[r, 1]) for r in rings])
    assert np.array_equal(area, want[:, 0]) and np.array_equal(perim, want[:, 1])
    assert np.array_equal(ll, before)
    assert ring_measures([], ll, geod)[0].shape == (0,)
