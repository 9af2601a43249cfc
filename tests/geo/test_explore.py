"""gdf.soid.explore(): the explorer's state, its widget and what the page is sent.

The browser itself is tested in test_explore_browser.py (real chromium);
here: the same core drives the object, the widget's synced state and the
threshold query the page runs on the shipped arrays.
"""

from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import shapely

import soid_geo
from soid_geo.core.errors import GeometryTypeError, InvalidMuError, InvalidParameterError
from soid_geo.core.events import COUNTS, TopologyEvents, mu_range
from soid_geo.geo.crs import as_crs, working_frame
from soid_geo.geo.explore import Explorer

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def quartic():
    return gpd.read_file(REPO / "sample_data" / "quartic_samples.gpkg", layer="r0_010")


@pytest.fixture(scope="module")
def countries():
    gdf = gpd.read_file(REPO / "sample_data" / "country_samples.gpkg")
    return gdf[gdf["name"].isin(["Cyprus", "Spain"])].reset_index(drop=True)


def core_counts(r):
    irr = r.irregularities
    return dict(zip(COUNTS, (r.n_parts, r.n_holes, irr["n_free"], irr["n_nonman"],
                             irr["n_uncov"])))


def diagram_of(gdf):
    xy = shapely.get_coordinates(gdf.geometry.values)
    return soid_geo.Diagram(working_frame(xy, as_crs(gdf.crs)).transform(xy))


def same_area(a, b):
    assert a.is_valid and b.is_valid
    assert a.symmetric_difference(b).area <= 1e-9 * max(b.area, 1e-12)


def page_query(spec_buffers, mu):
    """What the page's shaders do: kept faces and boundary edges at ``mu`` from the buffers."""
    _, b = spec_buffers
    r = np.searchsorted(b["thresholds"], mu, side="right")  # thresholds <= mu
    kept = b["face_rank"] < r
    tri, across = b["tri"], b["across"].reshape(-1, 3)
    other = np.where(across >= 0, kept[np.maximum(across, 0)], False)
    f, k = np.nonzero(kept[:, None] & ~other)
    edges = np.column_stack([tri[f, k], tri[f, (k + 1) % 3]])
    return kept, edges


def ring_edges(rings):
    out = set()
    for part in rings:
        for ring in part:
            ring = list(ring)
            if ring[0] == ring[-1]:
                ring = ring[:-1]
            out.update(zip(ring, ring[1:] + ring[:1]))
    return out


def test_object_alone_follows_the_core(quartic):
    ex = Explorer(quartic, mu=1.0, widgets=False)
    assert ex.widget is None and ex.n_built == 1
    d = diagram_of(quartic)
    assert ex.critical_mu == d.critical_mu and ex.auto_mu == d.auto_mu()
    for mu in (0.9, 1.0, 1.5):
        ex.mu = mu
        assert ex.counts == core_counts(d.reconstruct(mu))
        same_area(ex.outline.geometry.iloc[0], quartic.soid.outline(mu=mu).geometry.iloc[0])
    ex.mu = "auto"
    assert ex.mu == d.auto_mu()
    with pytest.raises(InvalidMuError):
        ex.mu = -1


def test_the_page_query_is_the_reconstruction(quartic):
    ex = Explorer(quartic, mu=1.0, widgets=False)
    d = ex.groups[0].diagram
    payload = ex.payload()
    spec, b = payload
    assert b["xy"].dtype == np.float32 and b["face_rank"].dtype == np.uint32
    assert len(b["tri"]) == 3 * len(d.face_mu) == len(b["across"])
    b = dict(b, tri=b["tri"].reshape(-1, 3))
    payload = (spec, b)
    spectrum = np.unique(d.spectrum())
    # exactly at thresholds (where the jump buttons land), between and outside them
    mus = [spectrum[100], spectrum[len(spectrum) // 2], 0.9, 1.0, d.critical_mu, 1e-3, 1e3]
    for mu in mus:
        rec = d.reconstruct(mu)
        kept, edges = page_query(payload, mu)
        want = {tuple(sorted(t)) for t in rec.kept_triangles.tolist()}
        assert {tuple(sorted(t)) for t in b["tri"][kept].tolist()} == want, mu
        assert set(map(tuple, edges.tolist())) == ring_edges(rec.rings), mu
    # the drawn points are the layer's, in float32 around the origin
    xy = shapely.get_coordinates(quartic.geometry.values)
    np.testing.assert_allclose(b["xy"] + np.array(spec["origin"]), xy, atol=1e-5)


def test_lonlat_is_drawn_in_web_mercator():
    from pyproj import Transformer

    gdf = gpd.read_file(REPO / "sample_data" / "helsinki_buildings.gpkg")
    ex = Explorer(gdf, widgets=False)
    spec, b = ex.payload()
    assert spec["kind"] == "mercator" and "{z}" in spec["basemap"]
    xy = shapely.get_coordinates(gdf.geometry.values)
    x, y = Transformer.from_crs(4326, 3857, always_xy=True).transform(xy[:, 0], xy[:, 1])
    np.testing.assert_allclose(b["xy"] + spec["origin"], np.column_stack([x, y]), atol=0.05)
    # the shape is the one in metres (lon/lat degrees would stretch it 1:cos(lat) wide)
    w, h = spec["bounds"][2] - spec["bounds"][0], spec["bounds"][3] - spec["bounds"][1]
    assert w / h == pytest.approx((x.max() - x.min()) / (y.max() - y.min()))
    # projected: its own CRS, no basemap, unless one is asked for
    utm = gdf.to_crs(32635)
    spec, b = Explorer(utm, widgets=False).payload()
    assert spec["kind"] == "planar" and spec["basemap"] is None and "32635" in spec["crs_label"]
    spec, _ = Explorer(utm, widgets=False, basemap=None).payload()
    assert spec["basemap"] is None
    with pytest.raises(InvalidParameterError, match="tile URL template"):
        Explorer(utm, widgets=False, basemap="osm")


def test_the_range_is_the_core_rule(countries):
    ex = countries.soid.explore(mu=1.0, by="name", widgets=False)
    crit = [g.diagram.critical_mu for g in ex.groups]
    auto = [g.auto_mu for g in ex.groups]
    assert ex.mu_range() == mu_range(crit, auto)
    ex.mu = 30.0  # typed in, beyond the range: the range grows to hold it, by the same rule
    assert ex.mu_range() == mu_range(crit, auto + [30.0]) and ex.mu_range()[1] >= 30.0


def test_widget_state_drives_the_core(quartic):
    pytest.importorskip("anywidget")
    ex = quartic.soid.explore(mu=1.0)
    w = ex.widget
    # the diagram's arrays are not in the synced state (a view asks for them:
    # test_explore_browser's notebooks), so the model initialises at once
    assert not {"xy", "tri", "face_rank", "across", "thresholds"} & set(w.get_state())
    d = diagram_of(quartic)
    diagram = ex.groups[0].diagram
    w.mu = 0.9  # what a slider move in the browser does to the synced state
    assert ex.mu == 0.9 and w.counts == dict(core_counts(d.reconstruct(0.9)), mu=0.9)
    ev = TopologyEvents(d)
    ex._on_widget_msg(w, {"jump": "next"}, [])  # the "next change" button's message
    nxt = ev.next_change(0.9)
    assert ex.mu == w.mu == nxt and w.counts["n_holes"] == d.reconstruct(nxt).n_holes
    ex._on_widget_msg(w, {"jump": "prev"}, [])
    assert w.mu == ev.prev_change(nxt)
    # a jump or a typed mu beyond the range: the range grows to hold it
    w.mu = 40.0
    lo, hi = w.mu_range
    assert lo <= 40.0 <= hi and (lo, hi) == ex.mu_range()
    ex._spectrum_thread.join(60)
    assert w.spectrum["range"] == list(ex.mu_range())
    assert ex.n_built == 1 and ex.groups[0].diagram is diagram  # never rebuilt
    spec = ex.spectrum(w.spectrum["mu"][:5])
    assert [int(v) for v in spec["n_holes"]] == w.spectrum["n_holes"][:5]


def test_jumps_land_on_topology_changes(quartic):
    ex = Explorer(quartic, mu=0.9, widgets=False)
    d = diagram_of(quartic)
    ev = TopologyEvents(d)
    before = ex.counts
    nxt = ex.next_change()
    assert nxt == ev.next_change(0.9) and ex.counts != before
    assert ex.counts == core_counts(d.reconstruct(nxt))
    spec = np.unique(d.spectrum())
    between = spec[(spec > 0.9) & (spec < nxt)]
    if len(between):
        p = d.profile(between)
        assert all((p[k] == before[k]).all() for k in COUNTS)
    ex.prev_change()
    assert ex.mu == ev.prev_change(nxt) and ex.counts != core_counts(d.reconstruct(nxt))
    ex.mu = 1e3  # the whole triangulation: nothing changes above
    assert ex.next_change() is None and ex.mu == 1e3
    lo, hi = ex.mu_range()
    assert lo <= 1e3 <= hi


def test_groups_are_outlined_apart_and_summed(countries):
    ex = countries.soid.explore(mu=1.0, by="name", widgets=False)
    assert ex.n_built == 2 and [g.key for g in ex.groups] == ["Cyprus", "Spain"]
    ref = countries.soid.outline(mu=1.0, by="name")
    assert ex.outline["name"].tolist() == ref["name"].tolist()
    for got, want in zip(ex.outline.geometry, ref.geometry):
        same_area(got, want)
    assert ex.counts["n_parts"] == int(ref.n_parts.sum())
    assert ex.counts["n_holes"] == int(ref.n_holes.sum())
    nxt = ex.next_change()
    changes = [g.events.next_change(1.0) for g in ex.groups]
    assert changes[0] is None and nxt == changes[1]
    mus = [0.8, 1.0, 1.3]
    s = ex.spectrum(mus)
    profiles = [g.diagram.profile(mus) for g in ex.groups]
    for k in COUNTS:
        assert s[k].tolist() == (profiles[0][k] + profiles[1][k]).tolist()
    # each group has its own zoom box, inside the whole layer's
    spec, b = ex.payload()
    assert [g["label"] for g in spec["groups"]] == ["name='Cyprus'", "name='Spain'"]
    whole = shapely.box(*spec["bounds"])
    boxes = [shapely.box(*g["bounds"]) for g in spec["groups"]]
    assert all(whole.buffer(1).contains(bx) for bx in boxes) and not boxes[0].intersects(boxes[1])


def test_lonlat_across_the_antimeridian():
    lon = np.linspace(179.05, 180.95, 20)
    lon, lat = np.meshgrid(np.where(lon > 180, lon - 360, lon), np.linspace(-17.5, -16.5, 11))
    fiji = gpd.GeoDataFrame(geometry=gpd.points_from_xy(lon.ravel(), lat.ravel()), crs=4326)
    ex = fiji.soid.explore(mu=1.0, widgets=False)
    g = ex.outline.geometry.iloc[0]
    assert g.is_valid and len(g.geoms) == 2 and g.bounds == (-180.0, -17.5, 180.0, -16.5)
    same_area(g, fiji.soid.outline(mu=1.0).geometry.iloc[0])
    # drawn in one piece across 180 (not split to the two ends of the world)
    spec, _ = ex.payload()
    assert spec["bounds"][2] - spec["bounds"][0] < 300_000


def test_save_writes_one_page(quartic, tmp_path):
    ex = Explorer(quartic, mu=0.9, widgets=False)
    path = ex.save(tmp_path / "outline.html")
    text = path.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>") and "<script src" not in text
    code = text[:text.index('id="soid-data">')] + text[text.index("</script>"):]
    assert "http://" not in code and "https://" not in code  # nothing to fetch (planar: no tiles)
    assert list(tmp_path.iterdir()) == [path]  # no temporary left
    with pytest.raises(InvalidParameterError, match="no folder"):
        ex.save(tmp_path / "missing" / "x.html")


def test_bad_input():
    lines = gpd.GeoSeries([shapely.LineString([(0, 0), (1, 1)])])
    with pytest.raises(GeometryTypeError):
        lines.soid.explore(widgets=False)
    pts = gpd.GeoDataFrame({"k": [1, 1, 1]}, geometry=gpd.points_from_xy([0, 1, 2], [0, 1, 0]))
    with pytest.raises(InvalidParameterError, match="not in the layer"):
        pts.soid.explore(by="nope", widgets=False)
    with pytest.raises(soid_geo.core.errors.DegenerateInputError):
        pts.iloc[:2].soid.explore(widgets=False)
