"""The accessor's outline built from the core's flat ring arrays: the same as from ring lists.

The reference here is built independently of the flat path: one shapely
Polygon per part from ``r.rings`` (per-part lists), pyproj's public
``Geod.polygon_area_perimeter`` per ring, and a per-ring ``np.roll``
shoelace, summed over a part's rings in order (so equal to the last digit).
"""

import geopandas as gpd
import numpy as np
import pytest
import shapely
from pyproj import CRS, Transformer

from soid_geo.core.geometry import RingArrays
from soid_geo.geo import antimeridian, frames
from soid_geo.geo.crs import to_lonlat

N = 3000


def _layers():
    rng = np.random.default_rng(7)
    xy = rng.random((N, 2)) * 20000 + [500000, 5000000]
    xy = xy[np.hypot(*(xy - [510000, 5010000]).T) > 3000]  # a hole
    lon, lat = Transformer.from_crs(32633, 4326, always_xy=True).transform(*xy.T)
    return {
        "projected": gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T), crs=32633),
        "lonlat": gpd.GeoDataFrame(geometry=gpd.points_from_xy(lon, lat), crs=4326),
        "antimeridian": gpd.GeoDataFrame(
            geometry=gpd.points_from_xy((lon + 164.88 + 180.0) % 360.0 - 180.0, lat), crs=4326),
        "no crs": gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T)),
    }


LAYERS = _layers()


def grp_xy(gdf):
    return gdf.soid.prepare()._inp.groups[0].xy


def _reference(gdf, mu):
    """Geometry and columns of one group's outline, from the ring lists."""
    layer = gdf.soid.prepare()
    out = layer.outline(mu=mu, explode=True)
    grp = layer._inp.groups[0]
    r = grp.reconstruct(mu, 0.0, 0.0)
    xy = grp.xy
    polys = [shapely.Polygon(xy[part[0]], [xy[h] for h in part[1:]]) for part in r.rings]
    if gdf.crs is not None:
        ll = to_lonlat(xy, gdf.crs)
        geod = CRS(gdf.crs).get_geod()
        ring = [[geod.polygon_area_perimeter(*ll[h].T) for h in part] for part in r.rings]
        area = [sum(a for a, _ in part) for part in ring]
        perim = [sum(p for _, p in part) for part in ring]
    else:
        idx = np.concatenate([h for part in r.rings for h in part])
        exp = int(np.frexp(float(np.abs(xy[idx]).max()))[1])
        z = np.ldexp(xy, -exp)
        c = z[idx].mean(axis=0)
        area, perim = [], []
        for part in r.rings:  # the planar rule (power-of-two scaling, centred) ring by ring
            a_sum = p_sum = 0.0
            for h in part:
                p, q = z[h] - c, z[np.roll(h, -1)] - c
                a_sum += np.ldexp(0.5 * np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]), 2 * exp)
                p_sum += np.ldexp(np.sum(np.hypot(*(q - p).T)), exp)
            area.append(a_sum)
            perim.append(p_sum)
    return out, r, polys, np.array(area), np.array(perim)


@pytest.mark.parametrize("name", list(LAYERS))
def test_outline_from_flat_rings_equals_ring_lists(name):
    gdf = LAYERS[name]
    mu = 1.3
    out, r, polys, area, perim = _reference(gdf, mu)
    assert r.n_parts > 10 and r.n_holes > 0  # parts and holes to get wrong
    assert len(out) == r.n_parts
    assert out.n_holes.tolist() == [len(part) - 1 for part in r.rings]
    geoms = out.geometry.values
    if name == "antimeridian":  # parts cut at 180 degrees, as the ring lists' path cuts them
        assert (geoms.geom_type == "MultiPolygon").any()
        polys = [antimeridian.lonlat_polygon(grp_xy(gdf)[part[0]],
                                             [grp_xy(gdf)[h] for h in part[1:]])
                 for part in r.rings]
    # the same polygons: rings and vertices in the same order, start vertex kept
    assert shapely.equals_exact(geoms, np.array(polys, dtype=object), tolerance=0).all()
    assert shapely.is_valid(geoms).all()
    if gdf.crs is not None:  # to the last digit
        assert out.area_m2.to_numpy().tolist() == area.tolist()
        assert out.perim_m.to_numpy().tolist() == perim.tolist()
    else:  # np.sum's pairwise order, not the rule's: small parts far from the centre
        # lose digits to cancellation (1e-11 relative here)
        np.testing.assert_allclose(out.area.to_numpy(), area, rtol=1e-9)
        np.testing.assert_allclose(out.perim.to_numpy(), perim, rtol=1e-12)
    # one row: the parts' union as one MultiPolygon, the sums of the parts
    one = gdf.soid.outline(mu=mu)
    assert len(one) == 1 and one.n_parts[0] == r.n_parts and one.n_holes[0] == r.n_holes
    assert shapely.equals_exact(one.geometry.values[0],
                                shapely.multipolygons(shapely.get_parts(geoms)), tolerance=0)
    assert one.geometry.values[0].is_valid


def test_flat_rings_round_trip():
    layer = LAYERS["projected"].soid.prepare()
    layer.outline(mu=1.3)
    rec = layer._inp.groups[0].reconstruct(1.3, 0.0, 0.0)
    f = RingArrays.of(rec)
    assert [[h.tolist() for h in part] for part in f.lists()] == \
        [[h.tolist() for h in part] for part in rec.rings]
    g = RingArrays.of(rec.rings)
    assert np.array_equal(g.vertices, f.vertices) and np.array_equal(g.part, f.part)
    assert np.array_equal(g.length, f.length) and g.n_parts == f.n_parts
    assert RingArrays.of([]).n_parts == 0
    assert frames.part_polygons(grp_xy(LAYERS["projected"]), [], False) == []


def test_geodesic_measures_in_threads_are_the_same(monkeypatch):
    from soid_geo.geo import crs as crs_mod

    gdf = LAYERS["lonlat"]
    layer = gdf.soid.prepare()
    layer.outline(mu=1.3)
    grp = layer._inp.groups[0]
    f = RingArrays.of(grp.reconstruct(1.3, 0.0, 0.0))
    one = crs_mod.flat_geodesic_area_perimeter(f.vertices, f.length, f.part, f.n_parts,
                                               grp.xy, gdf.crs)
    monkeypatch.setattr(crs_mod, "_PARALLEL_MIN_VERTICES", 0)
    monkeypatch.setenv("SOID_GEO_THREADS", "3")  # blocks of rings in 3 threads
    threaded = crs_mod.flat_geodesic_area_perimeter(f.vertices, f.length, f.part, f.n_parts,
                                                    grp.xy, gdf.crs)
    assert one[0].tolist() == threaded[0].tolist() and one[1].tolist() == threaded[1].tolist()
    assert np.all(one[0] > 0)
