"""processing.run("soid:outline", ...) on real files written by QGIS."""

import numpy as np
import pytest
from helpers import ORIGIN, SPACING, UTM, core, core_area, features, ring_and_disk, vertices

SCHEMA = ["n_points", "mu", "n_parts", "n_holes", "area_m2", "perim_m",
          "n_free", "n_nonman", "n_uncov", "status"]  # fmt: skip


@pytest.fixture(scope="module")
def utm_points():
    xy, part = ring_and_disk(SPACING)
    return xy + ORIGIN, part


@pytest.mark.parametrize("ext", ["gpkg", "shp"])
def test_outline_of_a_file_equals_the_core(run, make_layer, tmp_path, utm_points, ext):
    xy, _ = utm_points
    layer = make_layer(xy, tmp_path / f"points.{ext}")
    out = str(tmp_path / f"outline.{ext}")
    res, fb = run("soid:outline", {"INPUT": layer.source(), "MU": 1.0, "OUTPUT": out})
    (feat,) = features(res["OUTPUT"])
    assert [f.name() for f in feat.fields()][-len(SCHEMA):] == SCHEMA
    expected = core().Diagram(xy).reconstruct(1.0)
    assert (expected.n_parts, expected.n_holes) == (2, 1)
    assert feat["n_parts"] == expected.n_parts and feat["n_holes"] == expected.n_holes
    assert feat["n_points"] == len(xy) and feat["mu"] == 1.0 and feat["status"] == "ok"
    geom = feat.geometry()
    assert geom.isGeosValid() and geom.constGet().numGeometries() == 2
    assert geom.area() == pytest.approx(core_area(expected.rings, xy), rel=1e-9)
    # Geodesic area on the ellipsoid vs the UTM grid area: within the scale factor.
    assert feat["area_m2"] == pytest.approx(geom.area(), rel=2e-3)
    assert feat["perim_m"] == pytest.approx(geom.length(), rel=2e-3)
    # Every output vertex is an input point, exactly.
    inputs = {tuple(p) for p in xy}
    assert {tuple(v) for v in vertices(geom)} <= inputs
    assert res["MU_USED"] == 1.0 and res["N_PARTS"] == 2 and res["N_HOLES"] == 1
    assert any("2 part(s), 1 hole(s)" in m for m in fb.infos)
