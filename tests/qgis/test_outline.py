"""processing.run("soid:outline", ...) on files written by QGIS, against the core."""

import numpy as np
import pytest
from helpers import (
    ORIGIN,
    SPACING,
    UTM,
    core,
    core_area,
    features,
    is_null,
    noisy_ring,
    recording_feedback,
    ring_and_disk,
    vertices,
)


def schema_names(by=None, planar=False):
    return [n for n, _ in core().schema.outline_columns(by, planar=planar)]


@pytest.fixture(scope="module")
def utm_points():
    xy, part = ring_and_disk(SPACING)
    return xy + ORIGIN, part


@pytest.fixture(scope="module")
def lonlat_points(qgis, utm_points):
    """The UTM points in EPSG:4326, transformed by QGIS."""
    from qgis.core import (
        QgsCoordinateReferenceSystem,
        QgsCoordinateTransform,
        QgsPointXY,
        QgsProject,
    )

    ct = QgsCoordinateTransform(
        QgsCoordinateReferenceSystem(UTM), QgsCoordinateReferenceSystem("EPSG:4326"),
        QgsProject.instance(),
    )  # fmt: skip
    pts = [ct.transform(QgsPointXY(*map(float, p))) for p in utm_points[0]]
    return np.array([[p.x(), p.y()] for p in pts])


@pytest.mark.parametrize("ext", ["gpkg", "shp"])
def test_outline_of_a_file_equals_the_core(run, make_layer, tmp_path, utm_points, ext):
    xy, _ = utm_points
    layer = make_layer(xy, tmp_path / f"points.{ext}")
    out = str(tmp_path / f"outline.{ext}")
    res, fb = run("soid:outline", {"INPUT": layer.source(), "MU": 1.0,
                                   "AUTO_MU": False, "OUTPUT": out})
    (feat,) = features(res["OUTPUT"])
    names = [f.name() for f in feat.fields() if f.name() != "fid"]
    assert names == schema_names() and max(map(len, names)) <= 10
    expected = core().Diagram(xy).reconstruct(1.0)
    assert (expected.n_parts, expected.n_holes) == (2, 1)
    assert (feat["n_parts"], feat["n_holes"]) == (expected.n_parts, expected.n_holes)
    assert feat["n_points"] == len(xy) and feat["n_skipped"] == 0
    assert feat["mu"] == 1.0 and feat["status"] == "ok"
    assert feat["n_uncov"] == expected.irregularities["n_uncov"]
    geom = feat.geometry()
    assert geom.isGeosValid() and geom.constGet().numGeometries() == 2
    assert geom.area() == pytest.approx(core_area(expected.rings, xy), rel=1e-7)
    # Geodesic area on the ellipsoid vs the UTM grid area: within the scale factor.
    assert feat["area_m2"] == pytest.approx(geom.area(), rel=2e-3)
    assert feat["perim_m"] == pytest.approx(geom.length(), rel=2e-3)
    # Every output vertex is an input point, exactly.
    assert {tuple(v) for v in vertices(geom)} <= {tuple(p) for p in xy}
    assert res["MU_USED"] == 1.0 and res["N_PARTS"] == 2 and res["N_HOLES"] == 1
    assert any("2 part(s), 1 hole(s)" in m for m in fb.infos)


def test_memory_output_and_multipoint_input_give_the_same_outline(run, make_layer, utm_points):
    xy, part = utm_points
    wkts = [
        "MultiPoint (" + ", ".join(f"({x!r} {y!r})" for x, y in xy[part == k]) + ")"
        for k in (0, 1)
    ]
    multi = make_layer(None, wkts=wkts, geometry="MultiPoint")
    res, _ = run("soid:outline", {"INPUT": multi, "OUTPUT": "TEMPORARY_OUTPUT"})
    (feat,) = features(res["OUTPUT"])
    expected = core().Diagram(xy[np.argsort(part, kind="stable")]).reconstruct(1.0)
    assert feat["n_points"] == len(xy)
    assert (feat["n_parts"], feat["n_holes"]) == (expected.n_parts, expected.n_holes)
    assert feat.geometry().area() == pytest.approx(core_area(expected.rings, xy[np.argsort(
        part, kind="stable")]), rel=1e-7)


def test_group_field_gives_one_feature_per_group_and_degenerate_groups_a_status(
    run, make_layer, tmp_path, utm_points
):
    xy, part = utm_points
    line = ORIGIN + np.column_stack([np.arange(5.0), np.arange(5.0)]) * 100 + [0, -5000]
    two = ORIGIN + np.array([[0.0, -8000], [100, -8000]])
    pts = np.vstack([xy, line, two])
    grp = ["ring" if k == 0 else "disk" for k in part] + ["line"] * 5 + ["two"] * 2
    layer = make_layer(pts, tmp_path / "groups.gpkg", fields={"site": grp})
    res, fb = run("soid:outline", {"INPUT": layer.source(), "GROUP_FIELD": "site",
                                   "OUTPUT": str(tmp_path / "out.gpkg")})  # fmt: skip
    feats = {f["site"]: f for f in features(res["OUTPUT"])}
    assert [f.name() for f in feats["ring"].fields() if f.name() != "fid"] == schema_names(
        ["site"]
    )
    assert list(feats) == sorted(feats)  # groups in key order
    for key, k in (("ring", 0), ("disk", 1)):
        exp = core().Diagram(xy[part == k]).reconstruct(1.0)
        f = feats[key]
        assert (f["n_parts"], f["n_holes"], f["status"]) == (exp.n_parts, exp.n_holes, "ok")
        assert f["n_points"] == int((part == k).sum())
        assert f.geometry().area() == pytest.approx(core_area(exp.rings, xy[part == k]))
    assert feats["ring"]["n_holes"] == 1 and feats["disk"]["n_holes"] == 0
    for key, words in (("line", "line"), ("two", "3 distinct")):
        f = feats[key]
        assert f["status"].startswith("empty: ") and words in f["status"]
        assert f.geometry().isEmpty() or f.geometry().isNull()
        assert f["n_parts"] == 0 and f["n_points"] == (5 if key == "line" else 2)
    assert res["N_PARTS"] == 2 and res["N_HOLES"] == 1
    # one warning per bad group, and one summing them up with the way to stop instead
    assert len(fb.warnings) == 3 and fb.warnings[-1].startswith("2 of 4 outline row(s)")


def test_null_group_key_and_features_without_geometry(run, make_layer, utm_points):
    xy, part = utm_points
    keys = ["a" if k == 0 else None for k in part]
    wkts = [f"Point ({x!r} {y!r})" for x, y in xy] + [None, None]
    layer = make_layer(None, wkts=wkts, fields={"k": keys + ["a", None]})
    res, fb = run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "k",
                                   "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    feats = features(res["OUTPUT"])
    assert [f["k"] for f in feats] == ["a", None]  # NULL is a group of its own, last
    assert [f["n_skipped"] for f in feats] == [1, 1]
    assert [f["n_parts"] for f in feats] == [1, 1]
    assert any("2 feature(s) without geometry" in w for w in fb.warnings)


def test_selected_features_only(run, make_layer, project, utm_points):
    from qgis.core import QgsProcessingFeatureSourceDefinition

    xy, part = utm_points
    layer = make_layer(xy, fields={"part": [int(k) for k in part]})
    project.addMapLayer(layer)
    layer.selectByExpression('"part" = 1')
    assert layer.selectedFeatureCount() == int((part == 1).sum())
    src = QgsProcessingFeatureSourceDefinition(layer.id(), selectedFeaturesOnly=True)
    res, _ = run("soid:outline", {"INPUT": src, "OUTPUT": "TEMPORARY_OUTPUT"})
    (feat,) = features(res["OUTPUT"])
    assert feat["n_points"] == int((part == 1).sum())
    assert (feat["n_parts"], feat["n_holes"]) == (1, 0)
    exp = core().Diagram(xy[part == 1]).reconstruct(1.0)
    assert feat.geometry().area() == pytest.approx(core_area(exp.rings, xy[part == 1]))
    # Without the flag the whole layer is used.
    res, _ = run("soid:outline", {"INPUT": layer.id(), "OUTPUT": "TEMPORARY_OUTPUT"})
    assert features(res["OUTPUT"])[0]["n_parts"] == 2


def test_geographic_layer_matches_the_projected_one(
    run, make_layer, tmp_path, utm_points, lonlat_points
):
    utm = make_layer(utm_points[0], tmp_path / "utm.gpkg")
    geo = make_layer(lonlat_points, tmp_path / "lonlat.gpkg", crs="EPSG:4326")
    res_u, _ = run("soid:outline", {"INPUT": utm.source(), "OUTPUT": "TEMPORARY_OUTPUT"})
    res_g, fb = run("soid:outline", {"INPUT": geo.source(), "OUTPUT": str(tmp_path / "o.gpkg")})
    (fu,) = features(res_u["OUTPUT"])
    (fg,) = features(res_g["OUTPUT"])
    assert (fg["n_parts"], fg["n_holes"]) == (fu["n_parts"], fu["n_holes"]) == (2, 1)
    assert fg["area_m2"] == pytest.approx(fu["area_m2"], rel=1e-4)
    assert fg["perim_m"] == pytest.approx(fu["perim_m"], rel=1e-4)
    # The output is in lon/lat and its vertices are the input coordinates, bit for bit.
    geom = fg.geometry()
    assert geom.isGeosValid()
    assert {tuple(v) for v in vertices(geom)} <= {tuple(p) for p in lonlat_points}
    assert any("stereographic" in m for m in fb.infos)
    # Same as the core on the points projected the way the plugin documents it.
    from qgis.core import (
        QgsCoordinateReferenceSystem,
        QgsCoordinateTransform,
        QgsPointXY,
        QgsProject,
    )

    proj = core().conformal_proj_string(lonlat_points[:, 0], lonlat_points[:, 1])
    ct = QgsCoordinateTransform(QgsCoordinateReferenceSystem("EPSG:4326"),
                                QgsCoordinateReferenceSystem.fromProj(proj),
                                QgsProject.instance())  # fmt: skip
    moved = (ct.transform(QgsPointXY(*map(float, p))) for p in lonlat_points)
    plane = np.array([[q.x(), q.y()] for q in moved])
    exp = core().Diagram(plane).reconstruct(1.0)
    assert (exp.n_parts, exp.n_holes) == (fg["n_parts"], fg["n_holes"])
    assert fg["n_free"] == exp.irregularities["n_free"]


def test_layer_without_crs_gets_planar_measures(run, make_layer, utm_points):
    xy, _ = utm_points
    layer = make_layer(xy - ORIGIN, crs=None)
    assert not layer.crs().isValid()
    res, _ = run("soid:outline", {"INPUT": layer, "OUTPUT": "TEMPORARY_OUTPUT"})
    (feat,) = features(res["OUTPUT"])
    assert [f.name() for f in feat.fields()] == schema_names(planar=True)
    exp = core().Diagram(xy - ORIGIN).reconstruct(1.0)
    assert feat["area"] == pytest.approx(core_area(exp.rings, xy - ORIGIN), rel=1e-12)
    assert feat["perim"] == pytest.approx(feat.geometry().length(), rel=1e-7)
    assert is_null(feat["area_m2"]) and is_null(feat["perim_m"])


def test_auto_mu_equals_the_core(run, make_layer, tmp_path):
    xy = noisy_ring() + ORIGIN
    layer = make_layer(xy, tmp_path / "blob.shp")
    res, _ = run("soid:outline", {"INPUT": layer.source(), "AUTO_MU": True,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    (feat,) = features(res["OUTPUT"])
    exp = core().Diagram(xy).reconstruct("auto")
    assert exp.mu > 1.2  # irregular at mu = 1
    assert res["MU_USED"] == pytest.approx(exp.mu) and feat["mu"] == pytest.approx(exp.mu)
    assert (feat["n_parts"], feat["n_holes"]) == (exp.n_parts, exp.n_holes)
    assert feat["n_uncov"] == exp.irregularities["n_uncov"]
    assert feat.geometry().area() == pytest.approx(core_area(exp.rings, xy), rel=1e-7)


def test_hole_and_part_filters_reach_the_core(run, make_layer):
    xy = noisy_ring() + ORIGIN
    layer = make_layer(xy)
    plain = core().Diagram(xy).reconstruct(1.0)
    assert plain.n_holes > 2  # false holes at mu = 1
    res, _ = run("soid:outline", {"INPUT": layer, "MU": 1.0,
                                  "AUTO_MU": False, "MIN_HOLE": 8.0, "MIN_PART": 5.0,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    (feat,) = features(res["OUTPUT"])
    exp = core().Diagram(xy).reconstruct(1.0, min_hole=8.0, min_part=5.0)
    assert (feat["n_parts"], feat["n_holes"]) == (exp.n_parts, exp.n_holes)
    assert feat["n_holes"] < plain.n_holes


def test_optional_outputs_match_the_core(run, make_layer, tmp_path):
    xy = noisy_ring() + ORIGIN
    layer = make_layer(xy, tmp_path / "blob.gpkg", fields={"tag": list(range(len(xy)))})
    res, _ = run("soid:outline", {
        "INPUT": layer.source(), "MU": 1.0, "AUTO_MU": False, "OUTPUT": "TEMPORARY_OUTPUT",
        "OUTPUT_LABELS": str(tmp_path / "labels.gpkg"),
        "OUTPUT_DIAGRAM": str(tmp_path / "diagram.shp"),
        "OUTPUT_IRREGULARITIES": "TEMPORARY_OUTPUT",
    })  # fmt: skip
    exp = core().Diagram(xy).reconstruct(1.0)
    labels = features(res["OUTPUT_LABELS"])
    assert len(labels) == len(xy)
    got = {f["tag"]: f["part_id"] for f in labels}  # source attributes are kept
    assert [got[i] for i in range(len(xy))] == exp.labels.tolist()
    tri = features(res["OUTPUT_DIAGRAM"])
    assert len(tri) == len(exp.kept_triangles)
    assert sum(f.geometry().area() for f in tri) == pytest.approx(
        sum(core_area([[t]], xy) for t in exp.kept_triangles), rel=1e-7
    )
    assert all(f["face_mu"] <= 1.0 and f["mu"] == 1.0 for f in tri)
    assert {f["part_id"] for f in tri} == set(range(exp.n_parts))
    irr = features(res["OUTPUT_IRREGULARITIES"])
    names = [f.name() for f in irr[0].fields()]
    assert names == [n for n, _ in core().schema.irregularity_columns()]
    kinds = [f["kind"] for f in irr]
    ir = exp.irregularities
    assert kinds.count("free_edge") == ir["n_free"] > 0
    assert kinds.count("nonmanifold") == ir["n_nonman"]
    assert kinds.count("uncovered") == ir["n_uncov"]
    # row is the source feature id: its point is the uncovered input point.
    src = {f.id(): f.geometry().asPoint() for f in layer.getFeatures()}
    for f in irr:
        if f["kind"] == "uncovered":
            assert f.geometry().asPoint() == src[f["row"]] and f["point"] == 0


@pytest.mark.parametrize("ext", ["gpkg", "shp"])
def test_provenance_in_the_output_metadata(run, make_layer, tmp_path, utm_points, ext):
    from qgis.core import QgsVectorLayer

    layer = make_layer(utm_points[0])
    res, fb = run("soid:outline", {"INPUT": layer, "AUTO_MU": True,
                                   "OUTPUT": str(tmp_path / f"prov.{ext}")})  # fmt: skip
    assert not fb.warnings
    reopened = QgsVectorLayer(res["OUTPUT"], "o", "ogr")
    if ext == "shp":  # kept next to the file, in prov.qmd, loaded on request
        assert (tmp_path / "prov.qmd").is_file()
        reopened.loadDefaultMetadata()
    abstract = reopened.metadata().abstract()
    assert "soid_version:" in abstract and "soid_auto_mu_rule:" in abstract
    assert '"mu": "auto"' in abstract


def test_cancelling_stops_between_groups(run, make_layer, utm_points):
    xy, _ = utm_points
    pts = np.vstack([xy + [0, 5000 * k] for k in range(4)])
    layer = make_layer(pts, fields={"g": list(np.repeat([0, 1, 2, 3], len(xy)))})
    fb = recording_feedback()
    fb.progressChanged.connect(lambda p: fb.cancel() if p > 25 else None)
    try:
        res, _ = run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "g",
                                      "OUTPUT": "TEMPORARY_OUTPUT"}, feedback=fb)  # fmt: skip
    except Exception:  # Processing may call a cancelled run a failure
        res = {}
    assert fb.isCanceled()
    done = [m for m in fb.infos if m.startswith("g=") and "part(s)" in m]
    assert 1 <= len(done) < 4  # stopped between groups
    assert "OUTPUT" not in res  # and left no output (tests/qgis/test_cancel.py)


def test_mu_used_is_the_largest_over_groups(run, make_layer, utm_points):
    xy = noisy_ring() + ORIGIN
    pts = np.vstack([xy, utm_points[0] + [0, 5000]])
    layer = make_layer(pts, fields={"g": [0] * len(xy) + [1] * len(utm_points[0])})
    res, _ = run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "g", "AUTO_MU": True,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    mus = [f["mu"] for f in features(res["OUTPUT"])]
    assert len(set(mus)) == 2 and res["MU_USED"] == max(mus)


def test_progress_is_reported_up_to_100(run, make_layer, utm_points):
    xy, part = utm_points
    layer = make_layer(xy, fields={"g": [int(k) for k in part]})
    fb = recording_feedback()
    seen = []
    fb.progressChanged.connect(seen.append)
    run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "g", "OUTPUT": "TEMPORARY_OUTPUT"},
        feedback=fb)  # fmt: skip
    assert seen and seen[-1] == pytest.approx(100.0)
    assert seen == sorted(seen) and len(set(seen)) >= 3


def test_bridges_cut_are_said_as_the_core_says(run, make_layer, tmp_path):
    # Two strips of uniform random points 3 spacings apart: mu="auto" cuts the
    # bridge the chosen mu makes across the gap; the feature's n_bridges is
    # the core's count (one schema), and a numeric mu cuts none.
    rng = np.random.default_rng(0)  # as tests/core/test_auto_parts.py's _strips(3.0, 0)
    off = 10 + 3 * np.sqrt(2 * 40 * 10 / 1600)
    a = rng.uniform([0, 0], [40, 10], (800, 2))
    b = rng.uniform([0, off], [40, off + 10], (800, 2))
    xy = np.concatenate([a, b]) * 100.0 + ORIGIN
    exp = core().Diagram(xy).reconstruct("auto")
    assert exp.n_bridges >= 1 and exp.n_parts == 2
    layer = make_layer(xy, tmp_path / "strips.gpkg")
    res, _ = run("soid:outline", {"INPUT": layer.source(), "AUTO_MU": True,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    (feat,) = features(res["OUTPUT"])
    assert feat["n_bridges"] == exp.n_bridges and feat["n_parts"] == 2
    assert "n_bridges" in schema_names()
    res, _ = run("soid:outline", {"INPUT": layer.source(), "AUTO_MU": False, "MU": 1.0,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    (feat,) = features(res["OUTPUT"])
    assert feat["n_bridges"] == 0
