"""Regime 2: one point set in spatial partitions, on a LocalCluster with processes.

Every test compares with the accessor on the very same points
(``ddf.compute().soid.outline(...)``): same columns, dtypes, counts and
attributes, and regions whose symmetric difference has no area.
"""

import dask.dataframe as dd
import dask_geopandas
import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import shapely
from shapely.geometry import Point

import soid_geo.dask
from soid_geo.dask import layer
from soid_geo.sampling import poisson_disk_in

from .helpers import assert_same_outline, blob_layer


def _shuffled(gdf, seed=1):
    """Rows in random order: input partitions that are not spatial at all."""
    return gdf.sample(frac=1.0, random_state=seed).reset_index(drop=True)


def _compare(ddf, **kw):
    out = soid_geo.dask.outline(ddf, **kw)
    kw.pop("npartitions", None)
    ref = ddf.compute().soid.outline(**kw)
    assert_same_outline(out, ref)
    return out, ref


@pytest.fixture(scope="module")
def blobs():
    return _shuffled(blob_layer(seed=5))


@pytest.mark.parametrize("mu", [1.0, 1.4, 0.6, [0.8, 1.0, 1.2]])
def test_whole_layer_matches_accessor(client, blobs, mu):
    ddf = dask_geopandas.from_geopandas(blobs, npartitions=4)
    out, ref = _compare(ddf, mu=mu, npartitions=6)
    assert (out["n_parts"] >= 3).all()
    assert layer.LAST_REPORT["partitions"] == 6


def test_parts_straddle_many_partitions(client, blobs):
    # 16 spatial partitions of ~50 points: each part (hundreds of points) crosses
    # several partition edges, and every edge face is someone's halo face
    ddf = dask_geopandas.from_geopandas(blobs, npartitions=3)
    out, ref = _compare(ddf, mu=1.0, npartitions=16)
    assert out.n_parts.iloc[0] == 3 and out.n_holes.iloc[0] == 2
    assert layer.LAST_REPORT["halo_points"] > len(blobs) / 2


def _tiny_halo_layer(settings, seed):
    """Uniform points and a Gaussian cluster, on a halo of half a spacing (many repairs)."""
    settings.halo_factor, settings.cell_factor = 0.5, 0.5
    rng = np.random.default_rng(seed)
    xy = np.vstack([rng.uniform(0, 60, (1500, 2)), rng.normal(90, 3, (400, 2))]) + 500.0
    return dask_geopandas.from_geopandas(
        _shuffled(gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T))), npartitions=3)


def test_tiny_halo_forces_repairs(client, settings):
    # a halo of half a spacing certifies almost nothing by itself: the answers of
    # the other partitions and the re-triangulations do the work
    ddf = _tiny_halo_layer(settings, 3)
    for mu in (1.0, 2.5):
        _compare(ddf, mu=mu, npartitions=7)
        assert layer.LAST_REPORT["added_points"] > 100
        assert layer.LAST_REPORT["rounds"] >= 1


def test_rounds_without_a_barrier_are_the_rounds_with_one(client, settings):
    # on a distributed client each partition starts its next round as soon as its
    # last is in; on dask's threaded scheduler every round waits for all: the same
    # queries, answers, repairs and outline (tiny halo: several rounds, hundreds
    # of points fetched)
    import dask

    ddf = _tiny_halo_layer(settings, 4)
    keys = ("rounds", "round_queries", "added_points", "answer_pairs", "repaired_partitions",
            "windows", "window_points", "suspect_faces", "nn_queries")
    out = soid_geo.dask.outline(ddf, mu=1.0, npartitions=7)
    got = {k: layer.LAST_REPORT[k] for k in keys}
    assert layer.LAST_REPORT.get("rounds_without_barrier")
    with dask.config.set(scheduler="threads"):
        ref = soid_geo.dask.outline(ddf, mu=1.0, npartitions=7)
    want = {k: layer.LAST_REPORT[k] for k in keys}
    assert not layer.LAST_REPORT.get("rounds_without_barrier")
    assert got == want
    assert got["rounds"] >= 2 and got["added_points"] > 100
    assert_same_outline(out, ref, exact=True)


def test_disks_scanned_whole_answer_as_the_kd_tree_does(settings, monkeypatch):
    # a far centre's disk (a near-flat face along a straight edge of the layer) is
    # answered by one pass over the points (local._scan_disks) once its nearest
    # points are many: here every disk from the start, on a tiny halo (hundreds of
    # disks asked), and the outline is still the accessor's
    import dask

    from soid_geo.dask import local

    ddf = _tiny_halo_layer(settings, 4)
    scanned, real = [], local._scan_disks
    monkeypatch.setattr(local, "_SCAN", 1)
    monkeypatch.setattr(local, "_scan_disks",
                        lambda *a: (scanned.append(len(a[3])), real(*a))[1])
    with dask.config.set(scheduler="threads"):
        out = soid_geo.dask.outline(ddf, mu=1.0, npartitions=7)
    assert sum(scanned) > 100 and layer.LAST_REPORT["added_points"] > 100
    assert_same_outline(out, ddf.compute().soid.outline(mu=1.0))


def test_empty_partitions(client, settings):
    # two clusters far apart: one empty input partition, and spatial divisions
    # with a Hilbert range between the clusters that holds no point
    a = poisson_disk_in(Point(500, 0).buffer(10), 1.0, seed=1)
    b = poisson_disk_in(Point(600, 80).buffer(8), 1.0, seed=2)
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*np.vstack([a, b]).T))
    bounds = gdf.total_bounds
    hd = np.sort(gdf.geometry.hilbert_distance(total_bounds=bounds, level=16).to_numpy())
    gap = np.argmax(np.diff(hd))
    lo, hi = hd[gap] + 1, hd[gap + 1] - 1
    assert lo < hi
    mid = [hd[len(hd) // 4], lo, hi] if gap > len(hd) // 4 else [lo, hi, hd[3 * len(hd) // 4]]
    settings.divisions = [int(hd[0])] + [int(v) for v in mid] + [int(hd[-1])]
    base = dask_geopandas.from_geopandas(_shuffled(gdf), npartitions=2)
    empty = dask_geopandas.from_geopandas(gdf.iloc[:0], npartitions=1)
    ddf = dd.concat([base, empty])
    out, _ = _compare(ddf, mu=1.0)
    assert out.n_parts.iloc[0] == 2


def test_projected_layer_geodesic_measures(client):
    gdf = _shuffled(blob_layer(seed=2, crs="EPSG:32633", offset=(500000.0, 4000000.0),
                               scale=50.0))
    ddf = dask_geopandas.from_geopandas(gdf, npartitions=4)
    out, _ = _compare(ddf, mu=[1.0, "auto"], npartitions=5)
    assert out.area_m2.notna().all()


def test_lonlat_layer_across_the_antimeridian(client):
    # degrees near 180 E / 180 W: the conformal frame centred by the spherical
    # mean of all partitions, the output split at the antimeridian
    gdf = blob_layer(seed=4, offset=(0.0, 0.0))
    x, y = gdf.geometry.x.to_numpy(), gdf.geometry.y.to_numpy()
    lon = (x - 20.0) * 0.01 + 180.0
    lon = np.where(lon > 180.0, lon - 360.0, lon)
    ll = gpd.GeoDataFrame(geometry=gpd.points_from_xy(lon, -16.0 + y * 0.01), crs="EPSG:4326")
    ddf = dask_geopandas.from_geopandas(_shuffled(ll), npartitions=3)
    out, ref = _compare(ddf, mu=1.0, npartitions=5)
    assert out.attrs["soid_geo"]["working_crs"]["all"].startswith("+proj=sterea")


def test_lonlat_strays_on_other_continents_are_left_out_as_by_the_accessor(client, caplog):
    # blobs near Ohio plus records in Paris, Sydney and Cape Town: all points
    # spread over a hemisphere, the others do not; the accessor finds the strays
    # on the sphere and leaves out those beyond the hemisphere (not an error)
    gdf = blob_layer(seed=6, offset=(0.0, 0.0))
    x, y = gdf.geometry.x.to_numpy(), gdf.geometry.y.to_numpy()
    lon = np.append(-84.0 + 0.01 * x, [2.35, 151.2, 18.4])
    lat = np.append(40.0 + 0.01 * y, [48.9, -33.9, -33.9])
    ll = gpd.GeoDataFrame(geometry=gpd.points_from_xy(lon, lat), crs="EPSG:4326")
    ddf = dask_geopandas.from_geopandas(_shuffled(ll), npartitions=3)
    with caplog.at_level("WARNING", logger="soid_geo"):
        out, ref = _compare(ddf, mu=1.0, npartitions=4)
    assert out.n_points.iloc[0] == len(ll) and out.status.iloc[0] == ref.status.iloc[0]
    assert "hemisphere" in caplog.text  # the accessor's note on the points left out


def test_auto_with_outliers_and_duplicates(client):
    gdf = blob_layer(seed=6)
    xy = np.column_stack([gdf.geometry.x, gdf.geometry.y])
    # isolated points: a lone one and a far pair (each other's neighbours)
    far = xy.mean(axis=0) + np.array([[60.0, 40.0], [-60.0, -45.0], [61.5, 40.5]])
    dup = xy[::37]  # exact duplicates, spread over partitions by the shuffle
    allxy = np.vstack([xy, far, dup])
    g = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*allxy.T))
    ddf = dask_geopandas.from_geopandas(_shuffled(g, 4), npartitions=4)
    out, ref = _compare(ddf, mu="auto", npartitions=6)
    # mu="auto" on one layer runs the accessor's robust choice on the client
    assert layer.LAST_REPORT == {"on_client": True, "n_points": len(allxy)}
    # how many of the far points are outliers is the core's rule (1 since its
    # 'settled' rule for well-spread layers); here: some are, as the accessor says
    assert int(out["n_outliers"].iloc[0]) >= 1
    _compare(ddf, mu="auto", outlier_factor=None, npartitions=6)


def test_closed_holes_islands_and_uncovered_points(client):
    # a big hole holding an island and a few stray points: closing the hole
    # (min_hole large) drops the island and covers the strays
    outer = Point(0, 0).buffer(20, 64).difference(Point(0, 0).buffer(10, 64))
    island = Point(0, 0).buffer(3, 32)
    xy = poisson_disk_in(shapely.union(outer, island), 1.0, seed=7)
    # close pairs of strays: a small radius keeps their long edges out at mu = 1
    strays = np.array([[6.5, 0.0], [-6.0, 4.0], [0.0, -7.0]])
    strays = np.vstack([strays, strays + 0.3])
    both = np.vstack([xy, strays]) + [500.0, 0.0]
    g = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*both.T))
    ddf = dask_geopandas.from_geopandas(_shuffled(g), npartitions=3)
    open_, _ = _compare(ddf, mu=1.0, npartitions=5)
    assert open_.n_parts.iloc[0] == 2 and open_.n_uncov.iloc[0] == 6
    closed, _ = _compare(ddf, mu=1.0, min_hole=1e4, npartitions=5)
    assert closed.n_parts.iloc[0] == 1 and closed.n_holes.iloc[0] == 0
    assert closed.n_uncov.iloc[0] == 0
    dropped, _ = _compare(ddf, mu=1.0, min_part=200.0, npartitions=5)
    assert dropped.n_parts.iloc[0] == 1


def test_snap_merges_across_partitions(client):
    gdf = blob_layer(seed=8)
    xy = np.column_stack([gdf.geometry.x, gdf.geometry.y])
    rng = np.random.default_rng(0)
    near = xy[::11] + rng.normal(0, 0.01, (len(xy[::11]), 2))  # within snap of a point
    g = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*np.vstack([xy, near]).T))
    ddf = dask_geopandas.from_geopandas(_shuffled(g, 2), npartitions=4)
    out, _ = _compare(ddf, mu=1.0, snap=0.05, npartitions=6)
    assert out.n_uncov.iloc[0] == 0
    bad, _ = _compare(ddf, mu=1.0, npartitions=6)  # without snap: near-duplicates stay out
    assert bad.n_uncov.iloc[0] > 0


def test_input_handling_matches(client):
    gdf = blob_layer(seed=9)
    xy = np.column_stack([gdf.geometry.x, gdf.geometry.y])
    geoms = list(shapely.points(xy[:-40]))
    geoms += [shapely.multipoints(xy[-40:-20]), shapely.multipoints(xy[-20:])]
    geoms += [None, shapely.Point(), shapely.Point(1e9, np.nan)]
    g = gpd.GeoDataFrame({"v": np.arange(len(geoms))}, geometry=gpd.GeoSeries(geoms))
    ddf = dask_geopandas.from_geopandas(g, npartitions=3)
    out, _ = _compare(ddf, mu=1.0, npartitions=4)
    assert out.n_skipped.iloc[0] == 3  # null, empty, and the one with a NaN
    empty, _ = _compare(ddf, mu=0.3, npartitions=4)
    assert empty.status.iloc[0].startswith("empty: no face kept")


def test_degenerate_layers_fall_back_to_the_accessor(client):
    line = gpd.GeoDataFrame(geometry=gpd.points_from_xy(np.arange(50.0), 2 * np.arange(50.0)))
    out, _ = _compare(dask_geopandas.from_geopandas(line, npartitions=3), mu=1.0)
    assert out.status.iloc[0].startswith("empty: all points lie on one line")
    two = gpd.GeoDataFrame(geometry=gpd.points_from_xy([0.0, 1.0, 1.0], [0.0, 1.0, 1.0]))
    out, _ = _compare(dask_geopandas.from_geopandas(two, npartitions=2), mu=1.0)
    assert out.status.iloc[0].startswith("empty: need at least 3")


def test_errors_match_accessor(client):
    pts = gpd.GeoDataFrame(geometry=[shapely.box(0, 0, 1, 1)] + list(
        shapely.points(np.random.default_rng(0).uniform(0, 1, (20, 2)))))
    ddf = dask_geopandas.from_geopandas(pts, npartitions=2)
    from soid_geo.core.errors import GeometryTypeError

    with pytest.raises(GeometryTypeError):
        soid_geo.dask.outline(ddf, mu=1.0)
    assert pd is not None


def test_explode_counts_points_per_part(client):
    outer = Point(500, 0).buffer(20, 64).difference(Point(500, 0).buffer(10, 64))
    island = Point(500, 0).buffer(3, 32)
    xy = poisson_disk_in(shapely.union(outer, island), 1.0, seed=11)
    g = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T))
    ddf = dask_geopandas.from_geopandas(_shuffled(g), npartitions=3)
    out, _ = _compare(ddf, mu=[1.0, 0.3], explode=True, npartitions=5)
    assert out.part_id.tolist() == [0, 1, -1]
    assert out.n_points.iloc[:2].sum() == len(xy)
    closed, _ = _compare(ddf, mu=1.0, min_hole=1e4, explode=True, npartitions=5)
    assert len(closed) == 1 and closed.n_points.iloc[0] == len(xy)


@pytest.fixture
def core_tie_rule(monkeypatch):
    """The client's core with the tie rule the partitions use (proposed for the core).

    Exactly cocircular cells have no unique Delaunay cut; the partitions cut each
    the same way (the fan from its first point, soid_geo.dask.ties).  Giving the
    client's core the same rule makes the single-machine reference comparable.
    Workers are other processes: this patch does not reach them.
    """
    import soid_geo.core.complex as cc
    import soid_geo.core.diagram as cd
    from soid_geo.core.triangulation import triangulate
    from soid_geo.dask.ties import canonical_ties

    def with_rule(xy, backend="auto", **kw):
        t, nb, name = triangulate(xy, backend, **kw)
        t, nb, _ = canonical_ties(xy, t, nb, np.arange(len(xy)))
        return t, nb, name

    monkeypatch.setattr(cc, "triangulate", with_rule)
    # the rule ranks points by input order: keep the core's vertices in that order
    monkeypatch.setattr(cd, "spatial_order", lambda pts: np.arange(len(pts)))


def test_lattice_ties_are_cut_the_same_everywhere(client, core_tie_rule):
    rng = np.random.default_rng(5)
    g = np.mgrid[0:45, 0:45].reshape(2, -1).T.astype(float)
    xy = g[rng.random(len(g)) < 0.6] * 3.0 + 1000.0
    gdf = _shuffled(gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T)))
    ddf = dask_geopandas.from_geopandas(gdf, npartitions=3)
    a, _ = _compare(ddf, mu=[0.8, 1.0, 1.3], npartitions=4)
    b, _ = _compare(ddf, mu=[0.8, 1.0, 1.3], npartitions=9)
    for ga, gb in zip(a.geometry, b.geometry):
        assert shapely.symmetric_difference(ga, gb).area == 0.0


def test_explode_auto_counts_outliers_inside_parts(client):
    gdf = blob_layer(seed=12)
    xy = np.column_stack([gdf.geometry.x, gdf.geometry.y])
    # a few points in a hole's middle and one far away: left out by the outlier policy
    extra = np.array([[503.0, 2.0], [503.3, 2.2], [700.0, 90.0]])
    g = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*np.vstack([xy, extra]).T))
    ddf = dask_geopandas.from_geopandas(_shuffled(g), npartitions=3)
    _compare(ddf, mu="auto", explode=True, npartitions=5)


def test_geoseries_and_crs_override(client):
    gdf = blob_layer(seed=13, offset=(0.0, 0.0))
    x, y = gdf.geometry.x.to_numpy(), gdf.geometry.y.to_numpy()
    ll = gpd.GeoSeries(gpd.points_from_xy(177.0 + x * 0.01, -16.0 + y * 0.01), crs="EPSG:4326")
    ds = dask_geopandas.from_geopandas(ll, npartitions=3)
    out = soid_geo.dask.outline(ds, mu=1.0, crs="EPSG:32760", npartitions=4)
    ref = ds.compute().soid.outline(mu=1.0, crs="EPSG:32760")
    assert_same_outline(out, ref)
    assert out.attrs["soid_geo"]["working_crs"]["all"] == ref.attrs["soid_geo"]["working_crs"][
        "all"]


@pytest.mark.parametrize("lons", [np.linspace(-150.0, 150.0, 60),   # beyond a hemisphere
                                  np.linspace(-180.0, 180.0, 61)[:-1]])  # no centre at all
def test_extent_errors_are_the_accessors_in_every_shell(client, lons):
    from soid_geo.core.errors import ExtentError
    from soid_geo.core.messages import render

    ll = gpd.GeoDataFrame(geometry=gpd.points_from_xy(lons, np.zeros_like(lons)),
                          crs="EPSG:4326")
    with pytest.raises(ExtentError) as ours:
        soid_geo.dask.outline(dask_geopandas.from_geopandas(ll, npartitions=2), mu=1.0)
    with pytest.raises(ExtentError) as theirs:
        ll.soid.outline(mu=1.0)
    for shell in ("python", "cli", "qgis"):
        assert render(ours.value, shell) == render(theirs.value, shell)
    assert "--by FIELD" in render(ours.value, "cli") and "by=" not in render(ours.value, "cli")


def test_numeric_mu_status_is_the_accessors(client, caplog):
    # three far clusters: at a large mu the region is their hull, mostly faces
    # spanning the empty space between them (the core says "near_hull")
    a = poisson_disk_in(Point(0, 0).buffer(10), 1.0, seed=1)
    xy = np.vstack([a + [500, 0], a + [560, 0], a + [530, 50]])
    g = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T))
    ddf = dask_geopandas.from_geopandas(_shuffled(g), npartitions=3)
    with caplog.at_level("WARNING", logger="soid_geo"):
        out, _ = _compare(ddf, mu=[1.0, 30.0], npartitions=4)
    assert out.status.tolist() == ["ok", "near_hull"]
    assert "not sound" in caplog.text and "near_hull" in caplog.text
