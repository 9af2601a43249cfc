"""The accessor is right anywhere on Earth.

Each site draws the same shapes (a disk with a hole and a separate island:
2 parts, 1 hole) in a local azimuthal equidistant frame centred there,
samples them, reconstructs the sample in that frame with the core directly,
then hands the same points to ``gdf.soid.outline`` in lon/lat (and, where it
matters, in a projected CRS): parts, holes and labels must agree, areas
within 1%, and the lon/lat output must be valid after splitting.
"""

import warnings

import geopandas as gpd
import numpy as np
import pytest
import shapely

import soid_geo  # noqa: F401  (registers .soid)
from soid_geo import Diagram

from .helpers import local_frame, ring_with_hole_and_island, sample, to_crs

MU = 1.3  # away from the thresholds of boundary triangles of the samples
RADIUS = 40_000.0
SPACING = 2_500.0

SITES = {
    # name: (lon0, lat0, hole offset in the local frame)
    "antimeridian": (180.0, -17.0, (0.0, 0.0)),
    "svalbard": (16.0, 78.5, (0.0, 0.0)),
    "near_south_pole": (45.0, -88.0, (0.0, 0.0)),  # pole 222 km away, outside
    "equator": (30.0, 0.0, (0.0, 0.0)),
    "utm_zone_edge": (6.0, 45.0, (0.0, 0.0)),  # UTM 31/32 boundary through the disk
    "north_pole_inside": (0.0, 89.8, (-15_000.0, 15_000.0)),  # pole 22 km from centre
    "south_pole_in_hole": (0.0, -90.0, (0.0, 0.0)),  # annulus around the pole
}


def _reference(xy_local):
    r = Diagram(xy_local).reconstruct(MU)
    return r, r.geometry.area


def _same_partition(a, b):
    """Labels equal up to renumbering of the parts (-1 kept)."""
    a, b = np.asarray(a), np.asarray(b)
    if not np.array_equal(a < 0, b < 0):
        return False
    pairs = np.unique(np.column_stack([a, b]), axis=0)
    return len(np.unique(pairs[:, 0])) == len(pairs) == len(np.unique(pairs[:, 1]))


@pytest.fixture(scope="module", params=sorted(SITES))
def site(request):
    lon0, lat0, hole_at = SITES[request.param]
    shape = ring_with_hole_and_island(RADIUS, hole_at=hole_at)
    local = local_frame(lon0, lat0)
    xy_local = sample(shape, SPACING, seed=7)
    lonlat = to_crs(xy_local, local, "EPSG:4326")
    ref, ref_area = _reference(xy_local)
    gdf = gpd.GeoDataFrame({"id": np.arange(len(lonlat))},
                           geometry=gpd.points_from_xy(*lonlat.T), crs="EPSG:4326")
    return request.param, gdf, xy_local, ref, ref_area


def test_reference_has_the_drawn_topology(site):
    _, _, _, ref, _ = site
    assert (ref.n_parts, ref.n_holes) == (2, 1)


def test_lonlat_outline_matches_local_frame(site):
    name, gdf, _, ref, ref_area = site
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a conformal choice: no warning
        out = gdf.soid.outline(mu=MU)
    row = out.iloc[0]
    assert row.status == "ok"
    assert (row.n_parts, row.n_holes) == (ref.n_parts, ref.n_holes)
    assert row.area_m2 == pytest.approx(ref_area, rel=0.01)
    assert row.perim_m == pytest.approx(ref.geometry.length, rel=0.01)
    assert (row.n_free, row.n_nonman, row.n_uncov) == (
        ref.irregularities["n_free"], ref.irregularities["n_nonman"],
        ref.irregularities["n_uncov"])
    assert _same_partition(gdf.soid.labels(mu=MU).to_numpy(), ref.labels)


def test_lonlat_output_is_valid_after_splitting(site):
    name, gdf, _, _, _ = site
    geom = gdf.soid.outline(mu=MU).geometry.iloc[0]
    assert geom.geom_type == "MultiPolygon"
    assert shapely.is_valid(geom), shapely.is_valid_reason(geom)
    xmin, ymin, xmax, ymax = geom.bounds
    assert xmin >= -180 and xmax <= 180 and ymin >= -90 and ymax <= 90
    # every input point is a vertex or inside: output vertices are the input points
    assert shapely.covers(geom, gdf.geometry.values).all()
    verts = shapely.get_coordinates(geom)
    inputs = shapely.get_coordinates(gdf.geometry.values)
    on_cut = np.isclose(np.abs(verts[:, 0]), 180.0) | np.isclose(np.abs(verts[:, 1]), 90.0)
    new = ~(verts[:, None, :] == inputs[None, :, :]).all(axis=2).any(axis=1)
    assert not (new & ~on_cut).any(), "vertices must be input points or on the cut"
    if name == "antimeridian":
        assert xmin == -180.0 and xmax == 180.0  # split there
        assert len(geom.geoms) > 2
    elif name.endswith("pole_inside"):
        assert ymax == 90.0 and (xmin, xmax) == (-180.0, 180.0)  # closed along the pole
        assert geom.contains(shapely.Point(0.0, 89.99))
    elif name == "south_pole_in_hole":
        assert not geom.contains(shapely.Point(0.0, -89.99))  # the pole is in the hole
        assert (xmin, xmax) == (-180.0, 180.0)
    else:
        assert new.sum() == 0 and xmax - xmin < 180  # no split, vertices exactly inputs


def test_explode_and_labels_agree_in_lonlat(site):
    name, gdf, _, ref, ref_area = site
    parts = gdf.soid.outline(mu=MU, explode=True)
    assert len(parts) == ref.n_parts
    assert parts.area_m2.sum() == pytest.approx(ref_area, rel=0.01)
    assert parts.n_holes.sum() == ref.n_holes
    labels = gdf.soid.labels(mu=MU)
    for pid, geom in zip(parts.part_id, parts.geometry):
        assert geom.is_valid
        pts = gdf.geometry[labels == pid].values
        assert shapely.covers(geom, pts).all()
    assert parts.n_points.sum() == (labels >= 0).sum()


@pytest.mark.parametrize("crs", ["EPSG:32631", "EPSG:32632"])
def test_utm_across_zone_edge_matches_local_frame(crs):
    """The same points given in UTM (zone 31 or 32, half of them outside it)."""
    lon0, lat0, hole_at = SITES["utm_zone_edge"]
    shape = ring_with_hole_and_island(RADIUS, hole_at=hole_at)
    local = local_frame(lon0, lat0)
    xy_local = sample(shape, SPACING, seed=7)
    ref, ref_area = _reference(xy_local)
    utm = to_crs(xy_local, local, crs)
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*utm.T), crs=crs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # transverse Mercator is conformal
        out = gdf.soid.outline(mu=MU)
    row = out.iloc[0]
    assert (row.n_parts, row.n_holes) == (2, 1)
    assert row.area_m2 == pytest.approx(ref_area, rel=0.01)
    assert out.geometry.iloc[0].is_valid
    assert out.attrs["soid_geo"]["working_crs"]["all"] == crs
    # and with crs= the other zone: same topology
    other = "EPSG:32632" if crs == "EPSG:32631" else "EPSG:32631"
    row2 = gdf.soid.outline(mu=MU, crs=other).iloc[0]
    assert (row2.n_parts, row2.n_holes) == (2, 1)
    assert row2.area_m2 == pytest.approx(row.area_m2, rel=1e-9)  # same rings, same measure


def test_polar_stereographic_input_around_the_pole():
    """A pole-containing region given in a polar CRS needs no closing at all."""
    lon0, lat0, hole_at = SITES["north_pole_inside"]
    shape = ring_with_hole_and_island(RADIUS, hole_at=hole_at)
    xy_local = sample(shape, SPACING, seed=7)
    ref, ref_area = _reference(xy_local)
    polar = to_crs(xy_local, local_frame(lon0, lat0), "EPSG:3413")
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*polar.T), crs="EPSG:3413")
    row = gdf.soid.outline(mu=MU).iloc[0]
    assert (row.n_parts, row.n_holes) == (2, 1)
    assert row.area_m2 == pytest.approx(ref_area, rel=0.01)
