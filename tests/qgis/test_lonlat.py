"""Lon/lat layers at the antimeridian and around a pole: valid output, right measures."""

import numpy as np
import pytest
from helpers import core, core_area, features, ring_and_disk, vertices


def to_lonlat(xy, lon0, lat0):
    """Points given in metres around (lon0, lat0), in EPSG:4326 (by QGIS)."""
    from qgis.core import (
        QgsCoordinateReferenceSystem,
        QgsCoordinateTransform,
        QgsPointXY,
        QgsProject,
    )

    local = QgsCoordinateReferenceSystem.fromProj(
        f"+proj=sterea +lat_0={lat0} +lon_0={lon0} +k=1 +x_0=0 +y_0=0 +datum=WGS84 +units=m"
    )
    ct = QgsCoordinateTransform(local, QgsCoordinateReferenceSystem("EPSG:4326"),
                                QgsProject.instance())  # fmt: skip
    out = np.array([[p.x(), p.y()] for p in
                    (ct.transform(QgsPointXY(*map(float, q))) for q in xy)])  # fmt: skip
    out[:, 0] = (out[:, 0] + 180.0) % 360.0 - 180.0
    return out


@pytest.fixture(scope="module")
def shape(qgis):
    """The annulus and the disk, 20 km lattice: about 1000 km across."""
    return ring_and_disk(20_000.0)


def test_antimeridian_part_is_split_and_measured_like_at_greenwich(run, make_layer, shape):
    xy, _ = shape
    # the annulus is centred on the meridian, the disk 500 km east of it
    at_zero = to_lonlat(xy, 0.0, 10.0)
    at_180 = at_zero.copy()
    at_180[:, 0] = (at_180[:, 0] + 360.0) % 360.0 - 180.0  # the same shape, turned by 180
    assert at_180[:, 0].min() < -178 and at_180[:, 0].max() > 178
    res0, _ = run("soid:outline", {"INPUT": make_layer(at_zero, crs="EPSG:4326"),
                                   "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    res1, _ = run("soid:outline", {"INPUT": make_layer(at_180, crs="EPSG:4326"),
                                   "OUTPUT": "TEMPORARY_OUTPUT",
                                   "OUTPUT_DIAGRAM": "TEMPORARY_OUTPUT"})  # fmt: skip
    (f0,) = features(res0["OUTPUT"])
    (f1,) = features(res1["OUTPUT"])
    assert (f1["n_parts"], f1["n_holes"], f1["status"]) == (f0["n_parts"], f0["n_holes"], "ok")
    assert (f0["n_parts"], f0["n_holes"]) == (2, 1)
    g0, g1 = f0.geometry(), f1.geometry()
    assert g0.constGet().numGeometries() == 2
    assert g1.constGet().numGeometries() > 2  # a part crossing 180 comes in pieces
    assert g1.isGeosValid()
    box = g1.boundingBox()
    assert box.xMinimum() >= -180.0 and box.xMaximum() <= 180.0
    # vertices: the input points, or new ones on the cut at +-180
    inputs = {tuple(p) for p in at_180}
    new = [v for v in map(tuple, vertices(g1)) if v not in inputs]
    assert new and all(abs(abs(x) - 180.0) < 1e-9 for x, _ in new)
    assert f1["area_m2"] == pytest.approx(f0["area_m2"], rel=1e-6)
    assert f1["perim_m"] == pytest.approx(f0["perim_m"], rel=1e-6)  # the cut is not perimeter
    tri = features(res1["OUTPUT_DIAGRAM"])
    assert all(t.geometry().isGeosValid() for t in tri)
    pieces = [p for t in tri for p in t.geometry().asGeometryCollection()]
    assert len(pieces) > len(tri)  # triangles across 180 are split too
    assert max(p.boundingBox().width() for p in pieces) < 10.0  # no 360-degree sliver


def test_part_around_the_pole_is_closed_along_it(run, make_layer, shape):
    xy, part = shape
    disk = xy[part == 0]  # the annulus, hole off the pole: move it so the pole is covered
    disk = disk + [4 * 20_000.0, 0.0]
    pts = to_lonlat(disk, 0.0, 90.0)
    res, _ = run("soid:outline", {"INPUT": make_layer(pts, crs="EPSG:4326"),
                                  "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    (feat,) = features(res["OUTPUT"])
    assert (feat["n_parts"], feat["n_holes"], feat["status"]) == (1, 1, "ok")
    geom = feat.geometry()
    assert geom.isGeosValid()
    box = geom.boundingBox()
    assert box.yMaximum() == 90.0 and box.xMinimum() == -180.0 and box.xMaximum() == 180.0
    # Area against the core's rings in the polar plane (conformal, scale ~1 near the pole).
    expected = core().Diagram(disk).reconstruct(1.0)
    assert (expected.n_parts, expected.n_holes) == (1, 1)
    assert feat["area_m2"] == pytest.approx(core_area(expected.rings, disk), rel=1e-2)


def test_strays_on_other_continents_are_left_out(run, make_layer):
    # One state plus records on other continents: the state's region, strays -1 and said.
    rng = np.random.default_rng(0)
    lon, lat = rng.uniform(-86.5, -83, 2500), rng.uniform(42, 45.5, 2500)
    keep = (lon + 84.75) ** 2 + (lat - 43.75) ** 2 < 1.6**2
    strays = np.array([[2.35, 48.86], [151.2, -33.87], [139.7, 35.7], [18.4, -33.9], [0.0, 0.0]])
    pts = np.vstack([np.column_stack([lon[keep], lat[keep]]), strays])
    res, fb = run("soid:outline", {"INPUT": make_layer(pts, crs="EPSG:4326"),
                                   "OUTPUT": "TEMPORARY_OUTPUT",
                                   "OUTPUT_LABELS": "TEMPORARY_OUTPUT"})  # fmt: skip
    (feat,) = features(res["OUTPUT"])
    assert (feat["n_parts"], feat["status"]) == (1, "ok")
    assert feat["n_outliers"] >= len(strays)
    box = feat.geometry().boundingBox()
    assert box.xMinimum() >= -86.5 and box.xMaximum() <= -83 and box.yMinimum() >= 42
    assert any("more than a hemisphere" in w for w in fb.warnings)
    labels = sorted(features(res["OUTPUT_LABELS"]), key=lambda f: f.id())
    assert all(f["part_id"] == -1 for f in labels[-len(strays):])


def test_the_range_measures_leave_out_the_same_strays(run, make_layer):
    # EOO / AOO of the records the outline keeps, as in the accessor: the strays
    # would make the hull span the globe (no EOO) and add cells on other continents.
    rng = np.random.default_rng(1)
    lon, lat = rng.uniform(-86.5, -83, 1500), rng.uniform(42, 45.5, 1500)
    state = np.column_stack([lon, lat])
    strays = np.array([[2.35, 48.86], [151.2, -33.87], [139.7, 35.7], [0.0, 0.0]])
    params = {"RANGES": True, "OUTPUT": "TEMPORARY_OUTPUT"}
    res, _ = run("soid:outline", dict(params, INPUT=make_layer(np.vstack([state, strays]),
                                                               crs="EPSG:4326")))
    (feat,) = features(res["OUTPUT"])
    alone, _ = run("soid:outline", dict(params, INPUT=make_layer(state, crs="EPSG:4326")))
    (ref,) = features(alone["OUTPUT"])
    assert feat["n_outliers"] >= len(strays) and ref["n_outliers"] == 0
    assert feat["eoo_km2"] == pytest.approx(ref["eoo_km2"], rel=1e-9)
    assert feat["aoo_km2"] == pytest.approx(ref["aoo_km2"])
