"""The .soid accessor: options, schema, groups, labels, diagram, input handling."""

import warnings

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import shapely
from shapely.geometry import MultiPoint, Point, Polygon

import soid_geo
from soid_geo import Diagram
from soid_geo.core import schema
from soid_geo.core.errors import (
    ExtentError,
    GeometryTypeError,
    InvalidMuError,
    InvalidParameterError,
)

from .helpers import SAMPLES, hex_sample, local_frame, ring_with_hole_and_island, to_crs

UTM = "EPSG:32635"
ORIGIN = np.array([500000.0, 6650000.0])


def _layer(shape, spacing=1.0, seed=0, scale=1000.0, crs=UTM, **cols):
    xy = hex_sample(shape, spacing, seed=seed) * scale + (ORIGIN if crs else 0.0)
    return gpd.GeoDataFrame(cols or None, geometry=gpd.points_from_xy(*xy.T), crs=crs)


@pytest.fixture(scope="module")
def ring_layer():
    """2 parts, 1 hole at mu 1.3, in UTM metres."""
    return _layer(ring_with_hole_and_island(10.0), spacing=0.6)


@pytest.fixture(scope="module")
def species_layer():
    """Three groups: 'a' a disk, 'b' a square, and null keys on a third blob."""
    a = hex_sample(Point(0, 0).buffer(5), 0.5)
    b = hex_sample(shapely.box(20, 0, 26, 6), 0.5, seed=1)
    c = hex_sample(Point(40, 0).buffer(3), 0.5, seed=2)
    xy = np.vstack([a, b, c]) * 1000.0 + ORIGIN
    sp = ["a"] * len(a) + ["b"] * len(b) + [None] * len(c)
    return gpd.GeoDataFrame({"species": sp}, geometry=gpd.points_from_xy(*xy.T), crs=UTM)


# -- registration and schema --------------------------------------------------

def test_registered_on_geodataframe_and_geoseries(ring_layer):
    assert isinstance(ring_layer.soid, soid_geo.geo.accessor.SoidAccessor)
    a = ring_layer.soid.outline(mu=1.3)
    b = ring_layer.geometry.soid.outline(mu=1.3)
    assert a.geometry.iloc[0].equals(b.geometry.iloc[0])
    with pytest.raises(AttributeError, match="GeoDataFrame"):
        pd.DataFrame({"x": [1]}).soid  # noqa: B018
    with pytest.raises(AttributeError, match="GeoDataFrame"):
        pd.Series([1, 2]).soid  # noqa: B018


def test_outline_schema_and_provenance(ring_layer):
    out = ring_layer.soid.outline(mu=1.3)
    spec = schema.outline_columns()
    assert list(out.columns) == [n for n, _ in spec] + ["geometry"]
    for name, dtype in spec:
        assert str(out[name].dtype) == dtype, name
    assert all(len(c) <= schema.MAX_NAME for c in out.columns)
    assert out.crs == ring_layer.crs
    prov = out.attrs["soid_geo"]
    assert prov["version"] == soid_geo.__version__
    assert prov["function"] == "outline" and prov["params"]["mu"] == 1.3
    assert "mu='auto'" in prov["auto_mu_rule"]
    assert prov["working_crs"] == {"all": UTM}
    items = schema.metadata_items(out.attrs)
    assert all(isinstance(v, str) for v in items.values()) and "soid_params" in items


def test_outline_matches_core(ring_layer):
    row = ring_layer.soid.outline(mu=1.3).iloc[0]
    xy = shapely.get_coordinates(ring_layer.geometry.values)
    r = Diagram(xy).reconstruct(1.3)
    assert (row.n_parts, row.n_holes, row.n_points) == (2, 1, len(xy))
    assert row.geometry.equals(r.geometry)
    assert row.area_m2 == pytest.approx(r.geometry.area, rel=2e-3)  # UTM scale ~0.9996^2
    assert row.status == "ok" and row.n_skipped == 0


def test_cover_every_point_at_critical_mu(ring_layer):
    xy = shapely.get_coordinates(ring_layer.geometry.values)
    crit = Diagram(xy).critical_mu
    for mu in (crit, crit * 1.05, "auto"):
        out = ring_layer.soid.outline(mu=mu)
        geom = out.geometry.iloc[0]
        assert geom.is_valid
        assert shapely.covers(geom, ring_layer.geometry.values).all()
        assert (ring_layer.soid.labels(mu=mu) >= 0).all()
        assert out.n_uncov.iloc[0] == 0


def test_planar_layer_gets_planar_measures():
    gdf = _layer(shapely.box(0, 0, 10, 10), spacing=1.0, crs=None)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # pixel-like units: no lon/lat warning
        out = gdf.soid.outline(mu=1.0)
    assert [n for n, _ in schema.outline_columns(planar=True)] == list(out.columns[:-1])
    row = out.iloc[0]
    assert np.isnan(row.area_m2) and np.isnan(row.perim_m)
    assert row.area == pytest.approx(row.geometry.area)
    assert row.perim == pytest.approx(row.geometry.length)
    assert out.crs is None


# -- mu lists, groups, explode -------------------------------------------------

def test_mu_list_one_row_per_mu(ring_layer):
    out = ring_layer.soid.outline(mu=[0.4, 1.3, "auto"])
    assert len(out) == 3
    assert out.mu.iloc[:2].tolist() == [0.4, 1.3]
    assert out.mu.iloc[2] >= 1.0  # the automatic mu, recorded as a number
    assert out.status.iloc[0].startswith("empty: no face kept at mu=0.4")
    assert out.geometry.iloc[0].is_empty and out.n_parts.iloc[0] == 0
    single = ring_layer.soid.outline(mu=1.3)
    assert out.geometry.iloc[1].equals(single.geometry.iloc[0])
    with pytest.raises(InvalidMuError):
        ring_layer.soid.outline(mu=[])
    with pytest.raises(InvalidMuError):
        ring_layer.soid.outline(mu=-1)
    with pytest.raises(InvalidMuError):
        ring_layer.soid.labels(mu=[1.0, 1.1])


def test_groups_with_null_key(species_layer):
    out = species_layer.soid.outline(mu=1.3, by="species")
    assert list(out.columns[:2]) == ["species", "mu"]
    assert len(out) == 3
    assert out.species.iloc[:2].tolist() == ["a", "b"] and pd.isna(out.species.iloc[2])
    counts = species_layer.species.value_counts(dropna=False)
    assert out.n_points.tolist() == [counts["a"], counts["b"], counts[np.nan]]
    assert (out.n_parts == 1).all() and (out.status == "ok").all()
    # each group its own diagram: the same as outlining the group alone
    alone = species_layer[species_layer.species == "b"].soid.outline(mu=1.3)
    assert out.geometry.iloc[1].equals(alone.geometry.iloc[0])
    assert set(out.attrs["soid_geo"]["working_crs"]) == {
        "species='a'", "species='b'", "species=null"}


def test_groups_auto_mu_per_group_and_mu_list(species_layer):
    out = species_layer.soid.outline(mu=["auto", 1.3], by="species")
    assert len(out) == 6
    assert out.species.tolist()[:2] == ["a", "a"]
    per_group = [species_layer[species_layer.species == s].soid.outline(mu="auto").mu.iloc[0]
                 for s in ("a", "b")]
    assert out.mu.iloc[[0, 2]].tolist() == per_group


def test_group_by_array_on_geoseries(species_layer):
    out = species_layer.geometry.soid.outline(mu=1.3, by=species_layer.species.fillna("z"))
    assert out.species.tolist() == ["a", "b", "z"]
    with pytest.raises(InvalidParameterError, match="column names"):
        species_layer.geometry.soid.outline(by="species")
    with pytest.raises(InvalidParameterError, match="not in the layer"):
        species_layer.soid.outline(by="genus")


def test_explode_parts_match_labels(ring_layer):
    whole = ring_layer.soid.outline(mu=1.3).iloc[0]
    parts = ring_layer.soid.outline(mu=1.3, explode=True)
    assert list(parts.columns[:2]) == ["part_id", "mu"]
    assert parts.part_id.tolist() == [0, 1]
    assert (parts.n_parts == 1).all() and parts.n_holes.sum() == whole.n_holes
    assert parts.area_m2.sum() == pytest.approx(whole.area_m2)
    assert (parts.geometry.geom_type == "Polygon").all()
    labels = ring_layer.soid.labels(mu=1.3)
    for pid, geom in zip(parts.part_id, parts.geometry):
        assert shapely.covers(geom, ring_layer.geometry[labels == pid].values).all()
        assert not shapely.covers(geom, ring_layer.geometry[labels != pid].values).any()
    assert parts.n_points.tolist() == np.bincount(labels).tolist()
    with pytest.raises(InvalidParameterError):
        ring_layer.soid.outline(explode="yes")


def test_explode_keeps_empty_group_row():
    gdf = gpd.GeoDataFrame({"g": ["a"] * 2 + ["b"] * 16},
                           geometry=gpd.points_from_xy(
                               [0, 1] + list(np.repeat(np.arange(4.0), 4) + 10),
                               [0, 1] + list(np.tile(np.arange(4.0), 4))), crs=None)
    out = gdf.soid.outline(mu=1.0, by="g", explode=True)
    assert out.g.tolist() == ["a", "b"]
    assert out.part_id.tolist() == [-1, 0]
    assert out.status.iloc[0].startswith("empty: need at least 3")
    assert out.geometry.iloc[0].is_empty


# -- labels, diagram, irregularities, spectrum --------------------------------

def test_labels_points_and_multipoints():
    sq = [(0, 0), (1, 0), (0, 1), (1, 1)]
    far = [(10 + x, y) for x, y in sq]
    gdf = gpd.GeoDataFrame(
        {"name": ["p", "m", "n", "q"]},
        geometry=[Point(0, 0), MultiPoint(sq[1:] + far[:2]), None, MultiPoint(far[2:])],
        index=pd.Index([10, 20, 30, 40], name="fid"))
    lab = gdf.soid.labels(mu=1.0)
    assert lab.index.names == ["fid", "point"]
    assert lab.index.tolist() == [(10, 0), (20, 0), (20, 1), (20, 2), (20, 3), (20, 4),
                                  (40, 0), (40, 1)]
    assert lab.tolist() == [0, 0, 0, 0, 1, 1, 1, 1]
    # Point-only layer: aligned with the index, -1 for the null row
    pts = gpd.GeoDataFrame(geometry=[Point(p) for p in sq] + [None], index=list("abcde"))
    lab = pts.soid.labels(mu=1.0)
    assert lab.index.tolist() == list("abcde") and lab.tolist() == [0, 0, 0, 0, -1]


def test_labels_touching_parts_get_lower_id():
    # a bowtie on the unit triangular lattice: two opposite triangles around v;
    # at mu 0.6 exactly the unit triangles with all corners present are kept
    ij = np.array([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]], dtype=float)
    xy = np.column_stack([ij[:, 0] + 0.5 * ij[:, 1], ij[:, 1] * np.sqrt(3) / 2]) * 1000.0
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T), crs=None)
    parts = gdf.soid.outline(mu=0.6, explode=True)
    assert len(parts) == 2 and parts.geometry.is_valid.all()
    pinch = shapely.intersection(*parts.geometry.values)
    assert pinch.equals(Point(0, 0))
    lab = gdf.soid.labels(mu=0.6)
    assert lab.iloc[0] == 0
    assert sorted(lab.iloc[1:].tolist()) == [0, 0, 1, 1]


def test_diagram_triangles(ring_layer):
    tri = ring_layer.soid.diagram(mu=1.3)
    assert [c for c in tri.columns if c != "geometry"] == [n for n, _ in schema.diagram_columns()]
    assert (tri.geometry.geom_type == "Polygon").all()
    assert (tri.face_mu <= 1.3).all() and tri.face_mu.notna().all()
    outline = ring_layer.soid.outline(mu=1.3).geometry.iloc[0]
    assert tri.area.sum() == pytest.approx(outline.area, rel=1e-9)
    assert sorted(tri.part_id.unique()) == [0, 1]
    for pid, poly in enumerate(ring_layer.soid.outline(mu=1.3, explode=True).geometry):
        assert tri[tri.part_id == pid].area.sum() == pytest.approx(poly.area, rel=1e-9)


def test_diagram_of_auto_with_outliers_has_every_threshold_and_part():
    # mu="auto" may use a triangulation or thresholds of its own (the
    # outlier-free one, or the k-th-neighbour scale on the Helsinki buildings)
    gdf = gpd.read_file(SAMPLES / "helsinki_buildings.gpkg")
    tri = gdf.soid.diagram(mu="auto")
    mu = gdf.soid.outline(mu="auto").mu.iloc[0]
    assert len(tri) and tri.face_mu.notna().all()
    assert (tri.mu == mu).all() and (tri.face_mu <= mu).all()
    # with no hole closed, each part is exactly the union of its triangles
    tri = gdf.soid.diagram(mu="auto", min_hole=0)
    parts = gdf.soid.outline(mu="auto", min_hole=0, explode=True)
    assert sorted(tri.part_id.unique()) == parts.part_id.tolist()
    for pid, poly in zip(parts.part_id, parts.geometry):
        assert tri[tri.part_id == pid].area.sum() == pytest.approx(poly.area, rel=1e-9)


def test_diagram_part_ids_follow_closed_holes_and_dropped_parts(ring_layer):
    # an island in the hole of a ring: closing the hole merges it into the ring
    shape = shapely.union(Point(0, 0).buffer(10, 64).difference(Point(0, 0).buffer(5, 64)),
                          Point(0, 0).buffer(2, 64))
    gdf = _layer(shape, spacing=0.6)
    open_hole = gdf.soid.diagram(mu=1.3)
    assert sorted(open_hole.part_id.unique()) == [0, 1]
    closed = gdf.soid.diagram(mu=1.3, min_hole=1e6)
    assert closed.part_id.unique().tolist() == [0] and len(closed) == len(open_hole)
    assert gdf.soid.outline(mu=1.3, min_hole=1e6).n_parts.iloc[0] == 1
    assert (gdf.soid.labels(mu=1.3, min_hole=1e6) == 0).all()
    # dropping the small island of ring_layer: its triangles go, ids as outline's
    alone = ring_layer.soid.diagram(mu=1.3, min_part=100)
    parts = ring_layer.soid.outline(mu=1.3, min_part=100, explode=True)
    assert len(parts) == 1 and alone.part_id.unique().tolist() == [0]
    assert alone.area.sum() == pytest.approx(parts.geometry.iloc[0].area, rel=1e-9)


def test_labels_report_the_mu_used_per_group():
    countries = gpd.read_file(SAMPLES / "country_samples.gpkg")
    out = countries.soid.outline(mu="auto", by="name").set_index("name").mu
    assert out.nunique() > 1  # the groups' automatic mu differ
    lab = countries.soid.labels(mu="auto", by="name", as_frame=True)
    assert list(lab.columns) == ["part_id", "mu"] and lab.index.equals(countries.index)
    assert (lab.mu.to_numpy() == out.loc[countries.name].to_numpy()).all()
    assert lab.attrs["soid_geo"]["mu_used"] == {f"name={k!r}": v for k, v in out.items()}
    series = countries.soid.labels(mu="auto", by="name")
    assert (series == lab.part_id).all() and series.attrs == lab.attrs
    # a group without diagram: no mu; a null row: no mu either
    gdf = gpd.GeoDataFrame({"g": ["a"] * 16 + ["b"] * 2 + ["a"]}, geometry=list(
        shapely.points(np.mgrid[0:4, 0:4].reshape(2, -1).T)) + [Point(9, 9), Point(8, 9), None])
    lab = gdf.soid.labels(mu=1.0, by="g", as_frame=True)
    assert lab.mu.iloc[:16].eq(1.0).all() and lab.mu.iloc[16:].isna().all()
    assert lab.part_id.iloc[16:].eq(-1).all()
    assert lab.attrs["soid_geo"]["mu_used"] == {"g='a'": 1.0, "g='b'": None}


@pytest.mark.filterwarnings("ignore:the layer has no CRS")
def test_irregularities_kinds_and_rows():
    # a lattice plus a short spur of two points: free edges and an uncovered tip
    xy = np.vstack([np.mgrid[0:4, 0:4].reshape(2, -1).T, [[5.0, 1.5], [7.5, 1.5]]])
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T), index=np.arange(100, 118))
    irr = gdf.soid.irregularities(mu=1.0)
    assert [c for c in irr.columns if c != "geometry"] == [
        n for n, _ in schema.irregularity_columns()]
    r = Diagram(xy).reconstruct(1.0)
    kinds = irr.kind.value_counts().to_dict()
    assert kinds.get("free_edge", 0) == r.irregularities["n_free"] > 0
    assert kinds.get("uncovered", 0) == r.irregularities["n_uncov"] > 0
    assert (irr.geometry[irr.kind == "free_edge"].geom_type == "LineString").all()
    unc = irr[irr.kind == "uncovered"]
    assert set(unc.row) == set(gdf.index[r.irregularities["uncovered_points"]])
    assert all(g.equals(gdf.geometry[row]) for g, row in zip(unc.geometry, unc.row))


def test_irregular_edge_across_antimeridian_is_split():
    # edge thresholds: AC 0.5, AB 0.67 (across 180), BC 0.75: at mu 0.7 two
    # free edges and no face
    lonlat = np.array([[179.99, 0.0], [-179.99, 0.0], [179.99, 0.01]])
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*lonlat.T), crs="EPSG:4326")
    irr = gdf.soid.irregularities(mu=0.7)
    lines = irr.geometry[irr.kind == "free_edge"]
    assert len(lines) and all(g.is_valid for g in lines)
    assert (lines.geom_type == "MultiLineString").any()
    assert lines.bounds.maxx.max() <= 180 and lines.bounds.minx.min() >= -180
    tri = gdf.soid.diagram(mu=2.0)
    assert len(tri) == 1 and tri.geometry.iloc[0].geom_type == "MultiPolygon"
    assert tri.geometry.iloc[0].is_valid


def test_spectrum(species_layer):
    s = species_layer.soid.spectrum(by="species")
    assert list(s.columns) == [n for n, _ in schema.spectrum_columns("species")]
    assert s.species.nunique(dropna=False) == 3
    a = s[s.species == "a"]
    d = Diagram(shapely.get_coordinates(
        species_layer.geometry[species_layer.species == "a"].values))
    assert a.crit_mu.iloc[0] == pytest.approx(d.critical_mu)
    auto = d.reconstruct("auto")  # auto_mu: what mu="auto" chooses; paper_mu: the paper's rule
    assert a.auto_mu.iloc[0] == pytest.approx(auto.mu)
    assert (a.auto_rule.iloc[0], a.auto_scale.iloc[0]) == (auto.mu_rule, auto.scale)
    assert a.paper_mu.iloc[0] == pytest.approx(d.auto_mu())
    assert (np.diff(a.mu) > 0).all()
    at = species_layer.soid.spectrum([1.3])
    assert at.n_parts.tolist() == [3]


# -- input handling ----------------------------------------------------------

def test_z_dropped_with_a_note():
    xyz = np.column_stack([np.mgrid[0:5, 0:5].reshape(2, -1).T, np.arange(25.0)])
    gdf = gpd.GeoDataFrame(geometry=shapely.points(xyz))
    out = gdf.soid.outline(mu=1.0)
    assert not shapely.has_z(out.geometry.values).any()
    assert out.area.iloc[0] == 16.0
    assert any("Z coordinates dropped" in n for n in out.attrs["soid_geo"]["notes"])


def test_null_and_empty_skipped_and_counted():
    geoms = [Point(x, y) for x, y in np.mgrid[0:5, 0:5].reshape(2, -1).T]
    geoms += [None, Point(), MultiPoint()]
    gdf = gpd.GeoDataFrame({"g": ["a"] * 25 + ["a", "b", "a"]}, geometry=geoms)
    out = gdf.soid.outline(mu=1.0, by="g")
    assert out.g.tolist() == ["a", "b"]
    assert out.n_skipped.tolist() == [2, 1] and out.n_points.tolist() == [25, 0]
    assert out.status.iloc[1] == "empty: no points (every geometry of the group is null or empty)"
    assert out.geometry.iloc[1].is_empty and out.geometry.iloc[0].area == 16.0
    assert any("3 row(s)" in n for n in out.attrs["soid_geo"]["notes"])


@pytest.mark.parametrize("bad, name", [
    (Polygon([(0, 0), (1, 0), (1, 1)]), "Polygon"),
    (shapely.LineString([(0, 0), (1, 1)]), "LineString"),
    (shapely.GeometryCollection([Point(0, 0)]), "GeometryCollection"),
])
def test_wrong_geometry_type_named(bad, name):
    gdf = gpd.GeoDataFrame(geometry=[Point(0, 0), Point(1, 0), bad, Point(0, 1)])
    with pytest.raises(GeometryTypeError, match=rf"1 {name} geometry \(first at row 2\)"):
        gdf.soid.outline()
    assert issubclass(GeometryTypeError, TypeError)


@pytest.mark.parametrize("xy, reason", [
    ([[0, 0], [1, 1]], "at least 3 distinct points"),
    ([[0, 0], [1, 1], [2, 2], [3, 3]], "one line"),
    ([[0, 0], [0, 0], [0, 0], [1, 1]], "at least 3 distinct points"),
])
def test_degenerate_group_gives_empty_geometry_and_status(xy, reason):
    good = np.mgrid[0:4, 0:4].reshape(2, -1).T + 10.0
    xy = np.vstack([good, xy]).astype(float)
    g = ["ok"] * len(good) + ["bad"] * (len(xy) - len(good))
    gdf = gpd.GeoDataFrame({"g": g}, geometry=gpd.points_from_xy(*xy.T))
    out = gdf.soid.outline(mu=1.0, by="g").set_index("g")
    assert out.loc["ok", "status"] == "ok" and out.loc["ok", "geometry"].area == 9.0
    assert out.loc["bad", "status"].startswith("empty: ") and reason in out.loc["bad", "status"]
    assert out.loc["bad", "geometry"].is_empty and out.loc["bad", "n_parts"] == 0
    lab = gdf.soid.labels(mu=1.0, by="g")
    assert (lab[gdf.g == "bad"] == -1).all()


def test_lonlat_looking_data_without_crs_warns():
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(
        24.9 + np.repeat(np.arange(5), 5) * 0.01, 60.1 + np.tile(np.arange(5), 5) * 0.01))
    with pytest.warns(UserWarning, match=r"gdf\.set_crs\('EPSG:4326'\)"):
        out = gdf.soid.outline(mu=1.0)
    assert out.n_parts.iloc[0] == 1


def test_hemisphere_spread_refused_but_by_works():
    lon = np.array([0, 0.1, 0, 0.1, 120, 120.1, 120, 120.1, -120, -120.1, -120, -120.1])
    lat = np.array([0, 0, 0.1, 0.1] * 3)
    gdf = gpd.GeoDataFrame({"c": np.repeat([0, 1, 2], 4)},
                           geometry=gpd.points_from_xy(lon, lat), crs="EPSG:4326")
    with pytest.raises(ExtentError, match="by="):
        gdf.soid.outline(mu=1.0)
    out = gdf.soid.outline(mu=1.0, by="c")
    # four points a group: an outline, honestly marked as a guess
    assert (out.status == "few_points").all() and (out.n_parts == 1).all()
    assert len(set(out.attrs["soid_geo"]["working_crs"].values())) == 3  # one centre each


def test_snap_is_in_metres_for_lonlat():
    base = np.mgrid[0:6, 0:6].reshape(2, -1).T * 1000.0
    local = local_frame(25.0, 60.0)
    xy = np.vstack([base, base[14:15] + [0.3, 0.2]])  # a near-duplicate 36 cm away
    lonlat = to_crs(xy, local, "EPSG:4326")
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*lonlat.T), crs="EPSG:4326")
    plain = gdf.iloc[:-1].soid.outline(mu=1.0).iloc[0]
    # 0.5 m merges the pair and nothing else (0.5 degrees would merge everything)
    snapped = gdf.soid.outline(mu=1.0, snap=0.5).iloc[0]
    assert snapped.status == "ok" and snapped.n_points == 37
    assert snapped.geometry.equals(plain.geometry)
    assert snapped.area_m2 == pytest.approx(25e6, rel=0.01)


@pytest.mark.shared
def test_dotpattern_auto_on_planar_layer(dotpatterns):
    xy = dotpatterns("ALIEN")
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T))
    out = gdf.soid.outline(mu="auto")
    r = Diagram(xy).reconstruct("auto")
    row = out.iloc[0]
    assert (row.n_parts, row.n_holes, row.mu) == (r.n_parts, r.n_holes, r.mu)
    assert row.n_parts == 4
    assert row.geometry.is_valid and row.area == pytest.approx(r.geometry.area)
