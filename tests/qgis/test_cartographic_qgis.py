"""soid:outline with GROW and SMOOTH (#18): the vendored core grows and smooths, no shapely."""

import pytest
from helpers import ORIGIN, SPACING, UTM, core, features, is_null, ring_and_disk, vertices


@pytest.fixture(scope="module")
def utm_points():
    xy, part = ring_and_disk(SPACING)
    return xy + ORIGIN, part


@pytest.mark.parametrize("grow, smooth", [(True, False), (False, True), (True, True)])
def test_grow_and_smooth_match_the_core(run, make_layer, tmp_path, utm_points, grow, smooth):
    xy, _ = utm_points
    layer = make_layer(xy, tmp_path / "points.gpkg")
    exact, _ = run("soid:outline", {"INPUT": layer.source(), "MU": 1.0, "AUTO_MU": False,
                                     "OUTPUT": "TEMPORARY_OUTPUT"})
    res, _ = run("soid:outline", {"INPUT": layer.source(), "MU": 1.0,
                                  "AUTO_MU": False, "GROW": grow,
                                   "SMOOTH": smooth, "OUTPUT": "TEMPORARY_OUTPUT"})
    (feat,), (ex,) = features(res["OUTPUT"]), features(exact["OUTPUT"])
    geom = feat.geometry()
    assert geom.isGeosValid()
    assert (feat["n_parts"], feat["n_holes"]) == (ex["n_parts"], ex["n_holes"])
    assert geom.constGet().numGeometries() == ex.geometry().constGet().numGeometries()
    rec = core().Diagram(xy).reconstruct(1.0)
    want = rec.cartographic(grow=grow or None, smooth=smooth or None)
    assert geom.area() == pytest.approx(_area(want), rel=1e-7)
    if grow:
        assert geom.area() > ex.geometry().area() and feat["area_m2"] > ex["area_m2"]
    if smooth:
        assert len(vertices(geom)) <= len(vertices(ex.geometry())) / 2 + 8
    assert UTM  # the layer is projected: the working frame is the layer's own


def _area(out):
    """Shoelace area of the core's parts (no shapely in QGIS's Python)."""
    total = 0.0
    for part in out.parts:
        for ring in part:
            x, y = ring[:, 0], ring[:, 1]
            total += 0.5 * float((x * _roll(y) - _roll(x) * y).sum())
    return total


def _roll(a):
    import numpy as np

    return np.roll(a, -1)


# -- the amounts: a distance, local spacings, a smoothing width -----------------------


@pytest.mark.parametrize("params, want", [
    ({"GROW_DISTANCE": 20.0}, {"grow": 20.0}),
    ({"GROW_SPACINGS": 0.5}, {"grow": "0.5x"}),
    ({"SMOOTH_WIDTH": 2.0}, {"smooth": 2.0}),
    ({"GROW_SPACINGS": 0.3, "SMOOTH_WIDTH": 0.5}, {"grow": "0.3x", "smooth": 0.5}),
])
def test_amounts_match_the_core(run, make_layer, utm_points, params, want):
    """Setting an amount is enough (no check box needed); QGIS gives the core's outline."""
    xy, _ = utm_points
    layer = make_layer(xy)
    res, _ = run("soid:outline", dict(params, INPUT=layer, MU=1.0, AUTO_MU=False,
                                      OUTPUT="TEMPORARY_OUTPUT"))
    (feat,) = features(res["OUTPUT"])
    assert feat.geometry().isGeosValid()
    want_out = core().Diagram(xy).reconstruct(1.0).cartographic(**want)
    assert feat.geometry().area() == pytest.approx(_area(want_out), rel=1e-7)
    n_rings = sum(len(part) for part in want_out.parts)  # QGIS repeats each ring's first
    assert len(vertices(feat.geometry())) == want_out.n_vertices + n_rings


def test_a_distance_grows_by_that_distance(run, make_layer, utm_points):
    """Far from the gaps a 5 m grow moves the outline 5 m out: about 5 m x perimeter more."""
    xy, _ = utm_points
    layer = make_layer(xy)
    base = {"INPUT": layer, "MU": 1.0, "AUTO_MU": False, "OUTPUT": "TEMPORARY_OUTPUT"}
    (ex,) = features(run("soid:outline", base)[0]["OUTPUT"])
    (gr,) = features(run("soid:outline", dict(base, GROW_DISTANCE=5.0))[0]["OUTPUT"])
    gained = gr.geometry().area() - ex.geometry().area()
    assert gained == pytest.approx(5.0 * ex.geometry().length(), rel=0.1)


# -- EOO and AOO as output fields ------------------------------------------------------


@pytest.fixture(scope="module")
def lonlat_records():
    """Two clusters of records in southern Finland, lon/lat: 60 x 30 km apart."""
    import numpy as np

    rng = np.random.default_rng(5)
    a = rng.normal([24.9, 60.2], [0.08, 0.04], (150, 2))
    b = rng.normal([25.9, 60.5], [0.05, 0.03], (100, 2))
    return np.vstack([a, b])


def _brute_force_aoo(xy, cell, crs="EPSG:4326"):
    """Cells holding a record: each point through its own transform, into a Python set."""
    import math

    from qgis.core import (
        QgsCoordinateReferenceSystem,
        QgsCoordinateTransform,
        QgsPointXY,
        QgsProject,
    )

    tr = QgsCoordinateTransform(QgsCoordinateReferenceSystem(crs),
                                QgsCoordinateReferenceSystem("ESRI:54034"),
                                QgsProject.instance())
    cells = set()
    for x, y in xy:
        p = tr.transform(QgsPointXY(float(x), float(y)))
        cells.add((math.floor(p.x() / cell), math.floor(p.y() / cell)))
    return len(cells)


def _hull_area_km2(xy):
    """Convex hull in a Lambert azimuthal equal-area frame on the records, km^2."""
    from qgis.core import (
        QgsCoordinateReferenceSystem,
        QgsCoordinateTransform,
        QgsGeometry,
        QgsPointXY,
        QgsProject,
    )

    lon0, lat0 = xy.mean(axis=0)
    laea = QgsCoordinateReferenceSystem.fromProj(
        f"+proj=laea +lon_0={lon0} +lat_0={lat0} +ellps=WGS84 +units=m")
    tr = QgsCoordinateTransform(QgsCoordinateReferenceSystem("EPSG:4326"), laea,
                                QgsProject.instance())
    pts = QgsGeometry.fromMultiPointXY([QgsPointXY(*map(float, p)) for p in xy])
    pts.transform(tr)
    return pts.convexHull().area() / 1e6


def test_eoo_and_aoo_fields_against_independent_counts(run, make_layer, lonlat_records):
    layer = make_layer(lonlat_records, crs="EPSG:4326")
    res, _ = run("soid:outline", {"INPUT": layer, "RANGES": True, "AOO_CELL": 2000.0,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})
    (feat,) = features(res["OUTPUT"])
    cells = _brute_force_aoo(lonlat_records, 2000.0)
    assert feat["aoo_km2"] == pytest.approx(cells * 4.0)
    assert feat["eoo_km2"] == pytest.approx(_hull_area_km2(lonlat_records), rel=2e-3)
    assert feat["eoo_km2"] > 2 * feat["aoo_km2"]  # a hull over the gap: not raised to the AOO
    # Another cell size, and the minimum over shifted grids never above the fixed one.
    res, _ = run("soid:outline", {"INPUT": layer, "RANGES": True, "AOO_CELL": 10000.0,
                                  "AOO_GRID": 1, "OUTPUT": "TEMPORARY_OUTPUT"})
    (shifted,) = features(res["OUTPUT"])
    assert shifted["aoo_km2"] <= _brute_force_aoo(lonlat_records, 10000.0) * 100.0
    assert shifted["aoo_km2"] % 100.0 == pytest.approx(0.0)


def test_ranges_in_a_projected_layer_and_per_group(run, make_layer, lonlat_records):
    """A UTM layer with two groups: each row has its own group's EOO and AOO."""
    import numpy as np
    from qgis.core import (
        QgsCoordinateReferenceSystem,
        QgsCoordinateTransform,
        QgsPointXY,
        QgsProject,
    )

    tr = QgsCoordinateTransform(QgsCoordinateReferenceSystem("EPSG:4326"),
                                QgsCoordinateReferenceSystem(UTM), QgsProject.instance())
    utm = np.array([[p.x(), p.y()] for p in
                    (tr.transform(QgsPointXY(*map(float, q))) for q in lonlat_records)])
    group = ["west"] * 150 + ["east"] * 100
    layer = make_layer(utm, fields={"site": group})
    res, _ = run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "site", "RANGES": True,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})
    rows = {f["site"]: f for f in features(res["OUTPUT"])}
    for name, sl in (("west", slice(0, 150)), ("east", slice(150, 250))):
        assert rows[name]["aoo_km2"] == pytest.approx(
            _brute_force_aoo(lonlat_records[sl], 2000.0) * 4.0)
        assert rows[name]["eoo_km2"] == pytest.approx(_hull_area_km2(lonlat_records[sl]),
                                                      rel=2e-3)


def test_ranges_without_crs_are_null_and_without_the_option_absent(run, make_layer,
                                                                   utm_points):
    xy, _ = utm_points
    res, _ = run("soid:outline", {"INPUT": make_layer(xy, crs=None), "RANGES": True,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})
    (feat,) = features(res["OUTPUT"])
    assert is_null(feat["eoo_km2"]) and is_null(feat["aoo_km2"])
    res, _ = run("soid:outline", {"INPUT": make_layer(xy), "OUTPUT": "TEMPORARY_OUTPUT"})
    (feat,) = features(res["OUTPUT"])
    assert "eoo_km2" not in feat.fields().names()


@pytest.mark.parametrize("params, words", [
    ({"GROW_DISTANCE": 10.0, "GROW_SPACINGS": 0.5}, ("grow by a distance", "exclude")),
    ({"SMOOTH_WIDTH": 0.0}, ("smoothing width", "above 0")),
    ({"RANGES": True, "AOO_CELL": 0.0}, ("aoo grid cell size", "above 0")),
])
def test_bad_amounts_are_one_line_errors(qgis, run, make_layer, utm_points, params, words):
    from qgis.core import QgsProcessingException

    xy, _ = utm_points
    with pytest.raises(QgsProcessingException) as info:
        run("soid:outline", dict(params, INPUT=make_layer(xy), OUTPUT="TEMPORARY_OUTPUT"))
    message = str(info.value)  # processing.run puts "Unable to execute algorithm" first
    assert "Traceback" not in message
    message = message.strip().splitlines()[-1]
    for word in words:
        assert word in message.lower(), message


def test_ranges_of_groups_that_cannot_be_outlined(run, make_layer, lonlat_records):
    """As the accessor: two records have EOO = AOO; records over a hemisphere a null EOO."""
    import numpy as np

    wide = np.array([[0.0, 0.0], [120.0, 0.0], [-120.0, 0.0], [0.0, 80.0]])
    two = np.array([[10.0, 50.0], [10.5, 50.0]])
    xy = np.vstack([lonlat_records, wide, two])
    group = ["ok"] * len(lonlat_records) + ["wide"] * 4 + ["two"] * 2
    layer = make_layer(xy, crs="EPSG:4326", fields={"g": group})
    res, _ = run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "g", "RANGES": True,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})
    rows = {f["g"]: f for f in features(res["OUTPUT"])}
    assert rows["two"]["status"].startswith("empty:")
    assert rows["two"]["eoo_km2"] == rows["two"]["aoo_km2"] == pytest.approx(8.0)
    assert is_null(rows["wide"]["eoo_km2"]) and rows["wide"]["aoo_km2"] == pytest.approx(16.0)
    assert rows["ok"]["eoo_km2"] == pytest.approx(_hull_area_km2(lonlat_records), rel=2e-3)


def test_a_distance_is_metres_on_a_lonlat_layer(run, make_layer, utm_points):
    """Lon/lat: the working frame is a stereographic projection in metres, so 5 means 5 m."""
    import numpy as np
    from qgis.core import (
        QgsCoordinateReferenceSystem,
        QgsCoordinateTransform,
        QgsPointXY,
        QgsProject,
    )

    xy, _ = utm_points
    tr = QgsCoordinateTransform(QgsCoordinateReferenceSystem(UTM),
                                QgsCoordinateReferenceSystem("EPSG:4326"), QgsProject.instance())
    ll = np.array([[p.x(), p.y()] for p in
                   (tr.transform(QgsPointXY(*map(float, q))) for q in xy)])
    layer = make_layer(ll, crs="EPSG:4326")
    base = {"INPUT": layer, "MU": 1.0, "AUTO_MU": False, "OUTPUT": "TEMPORARY_OUTPUT"}
    (ex,) = features(run("soid:outline", base)[0]["OUTPUT"])
    (gr,) = features(run("soid:outline", dict(base, GROW_DISTANCE=5.0))[0]["OUTPUT"])
    assert gr.geometry().isGeosValid()
    gained = gr["area_m2"] - ex["area_m2"]
    assert gained == pytest.approx(5.0 * ex["perim_m"], rel=0.1)
