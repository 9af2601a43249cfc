"""Bad input gives a QgsProcessingException saying what is wrong, never a traceback."""

import numpy as np
import pytest
from helpers import ORIGIN, features, noisy_ring, recording_feedback


@pytest.fixture()
def expect_error(qgis, run):
    """``expect_error(alg, params, *words)``: the run fails with a message holding the words."""
    from qgis.core import QgsProcessingException

    def check(alg, params, *words):
        before = len(qgis.messages)
        with pytest.raises(QgsProcessingException) as info:
            run(alg, dict(params, OUTPUT="TEMPORARY_OUTPUT"))
        message = str(info.value)
        for word in words:
            assert word in message.lower(), message
        assert "Traceback" not in message
        logged = " ".join(m for _, _, m in qgis.messages[before:])
        assert "Traceback" not in logged, logged
        return message

    return check


ALGS = ["soid:outline", "soid:spectrum"]


@pytest.mark.parametrize("alg", ALGS)
@pytest.mark.parametrize("geometry, wkt, kind", [
    ("Polygon", "Polygon ((0 0, 10 0, 10 10, 0 0))", "polygon"),
    ("LineString", "LineString (0 0, 10 10)", "line"),
])  # fmt: skip
def test_non_point_layer_is_refused_and_the_message_says_points(
    make_layer, expect_error, tmp_path, alg, geometry, wkt, kind
):
    layer = make_layer(None, tmp_path / f"{kind}.gpkg", wkts=[wkt] * 3, geometry=geometry)
    expect_error(alg, {"INPUT": layer.source()}, "point", kind)


@pytest.mark.parametrize("alg", ALGS)
def test_table_without_geometry_is_refused(make_layer, expect_error, alg):
    layer = make_layer(None, wkts=[None] * 3, geometry="None", fields={"v": [1, 2, 3]})
    expect_error(alg, {"INPUT": layer}, "no geometry", "point")


@pytest.mark.parametrize("alg", ALGS)
@pytest.mark.parametrize("ext", ["gpkg", "shp"])
def test_empty_layer_is_refused(make_layer, expect_error, tmp_path, alg, ext):
    layer = make_layer(np.zeros((0, 2)), tmp_path / f"empty.{ext}")
    expect_error(alg, {"INPUT": layer.source()}, "no features", "points")


@pytest.mark.parametrize("alg", ALGS)
def test_empty_selection_is_refused(make_layer, project, expect_error, alg):
    from qgis.core import QgsProcessingFeatureSourceDefinition

    layer = make_layer(noisy_ring() + ORIGIN)
    project.addMapLayer(layer)
    layer.removeSelection()
    src = QgsProcessingFeatureSourceDefinition(layer.id(), selectedFeaturesOnly=True)
    expect_error(alg, {"INPUT": src}, "no features", "selection")


def test_layer_of_null_geometries_is_refused(make_layer, expect_error):
    layer = make_layer(None, wkts=[None, None], geometry="Point")
    expect_error("soid:outline", {"INPUT": layer}, "no points", "empty geometry")


PYTHON_WORDS = ("'auto'", "by=", "crs=", "to_crs", "outlier_factor", "min_hole", "min_part")


def no_python_words(message):
    """A refusal names the dialog's labels, never the Python API's keywords."""
    for word in PYTHON_WORDS:
        assert word not in message, message


def test_mu_parameter_refuses_zero_in_the_dialog(qgis):
    from qgis.core import QgsApplication, QgsProcessingContext

    alg = QgsApplication.processingRegistry().algorithmById("soid:outline")
    mu = alg.parameterDefinition("MU")
    assert mu.minimum() > 0
    assert not mu.checkValueIsAcceptable(0.0) and not mu.checkValueIsAcceptable(-1.0)
    assert mu.checkValueIsAcceptable(0.5)
    ok, message = alg.checkParameterValues({"INPUT": "x", "MU": 0.0,
                                            "AUTO_MU": False}, QgsProcessingContext())
    assert not ok


@pytest.mark.parametrize("mu", [0.0, -1.0])
def test_bad_mu_is_refused(make_layer, expect_error, mu):
    layer = make_layer(noisy_ring() + ORIGIN)
    no_python_words(expect_error("soid:outline", {"INPUT": layer, "MU": mu,
                                                  "AUTO_MU": False}, "mu"))


def test_bad_outlier_factor_is_refused_with_the_dialogs_label(make_layer, expect_error):
    layer = make_layer(noisy_ring() + ORIGIN)
    message = expect_error(
        "soid:outline", {"INPUT": layer, "AUTO_MU": True, "OUTLIER_FACTOR": 0.5},
        "'outlier factor for automatic mu", "0.5", "above 1",
    )  # fmt: skip
    no_python_words(message)


def test_dialog_refuses_a_bad_value_before_running(qgis, make_layer):
    """checkParameterValues is what the dialog (and qgis_process) asks before a run."""
    from qgis.core import QgsApplication, QgsProcessingContext

    layer = make_layer(noisy_ring() + ORIGIN)
    outline = QgsApplication.processingRegistry().algorithmById("soid:outline")
    ok, message = outline.checkParameterValues(
        {"INPUT": layer, "OUTLIER_FACTOR": 0.5, "OUTPUT": "TEMPORARY_OUTPUT"},
        QgsProcessingContext(),
    )  # fmt: skip
    assert not ok and "'Outlier factor for automatic mu" in message
    no_python_words(message)
    spectrum = QgsApplication.processingRegistry().algorithmById("soid:spectrum")
    ok, message = spectrum.checkParameterValues(
        {"INPUT": layer, "MU_MIN": 2.0, "MU_MAX": 1.0, "OUTPUT": "TEMPORARY_OUTPUT"},
        QgsProcessingContext(),
    )  # fmt: skip
    assert not ok and "'Smallest mu" in message and "'Largest mu" in message
    no_python_words(message)


def test_unknown_group_field_is_refused(make_layer, expect_error):
    layer = make_layer(noisy_ring() + ORIGIN)
    expect_error("soid:outline", {"INPUT": layer, "GROUP_FIELD": "nope"}, "nope")


def test_degenerate_layer_without_groups_still_gives_a_feature(run, make_layer):
    layer = make_layer(ORIGIN + np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))
    res, fb = run("soid:outline", {"INPUT": layer, "OUTPUT": "TEMPORARY_OUTPUT"})
    (feat,) = features(res["OUTPUT"])
    assert feat["status"].startswith("empty: all points lie on one line")
    assert feat.geometry().isEmpty() and feat["n_parts"] == 0 and feat["n_points"] == 3
    assert res["MU_USED"] is None and res["N_PARTS"] == 0
    assert fb.warnings


def test_lonlat_beyond_a_hemisphere_empties_the_group_only(run, make_layer):
    lon = np.linspace(-180, 179, 40)
    world = np.column_stack([np.tile(lon, 3), np.repeat([-30.0, 0.0, 30.0], 40)])
    local = np.array([[24.9, 60.1], [25.0, 60.1], [24.95, 60.2], [25.0, 60.25]])
    pts = np.vstack([world, local])
    layer = make_layer(pts, crs="EPSG:4326", fields={"g": ["world"] * 120 + ["local"] * 4})
    res, _ = run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "g", "AUTO_MU": False,
                                  "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    feats = {f["g"]: f for f in features(res["OUTPUT"])}
    assert feats["local"]["status"] == "few_points" and feats["local"]["n_parts"] == 1
    status = feats["world"]["status"]
    assert status.startswith("empty:") and "hemisphere" in status
    # in QGIS's words: the dialog's group field, or the Reproject layer algorithm
    assert "'Group field'" in status and "'Reproject layer'" in status
    no_python_words(status)


def test_unexpected_errors_are_reported_without_traceback(qgis, run):
    """The base class's guard: a bug in an algorithm still reaches the user as one message."""
    from qgis.core import QgsProcessingException
    from soid_qgis.common import SoidAlgorithm

    class Failing(SoidAlgorithm):
        def name(self):
            return "failing"

        def displayName(self):
            return "failing"

        def initAlgorithm(self, config=None):
            self.add_input_parameters()

        def process(self, parameters, context, feedback):
            return {"x": 1 / 0}

    before = len(qgis.messages)
    fb = recording_feedback()
    with pytest.raises(QgsProcessingException) as info:
        run(Failing(), {"INPUT": "memory:"}, feedback=fb)
    message = str(info.value)
    assert "unexpectedly" in message and "ZeroDivisionError" in message
    assert "in process" in message  # where it happened, for the bug report
    logged = [m for _, _, m in qgis.messages[before:]] + fb.infos + fb.debug + fb.errors
    assert not any("Traceback" in m for m in [message] + logged)


def _world_and_local(make_layer, path=None):
    lon = np.linspace(-180, 179, 40)
    world = np.column_stack([np.tile(lon, 3), np.repeat([-30.0, 0.0, 30.0], 40)])
    local = np.array([[24.9, 60.1], [25.0, 60.1], [24.95, 60.2], [25.0, 60.25]])
    return make_layer(np.vstack([world, local]), path, crs="EPSG:4326",
                      fields={"g": ["world"] * 120 + ["local"] * 4})


def test_failing_groups_are_summed_up_in_one_warning(run, make_layer):
    layer = _world_and_local(make_layer)
    res, fb = run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "g",
                                   "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    assert len(features(res["OUTPUT"])) == 2
    summary = [w for w in fb.warnings if "outline row(s) have an empty geometry" in w]
    assert len(summary) == 1, fb.warnings
    # the other shells' summary, with the advice in the dialog's words
    assert summary[0].startswith("1 of 2 ") and "tick 'Stop on a group that fails'" in summary[0]
    no_python_words(summary[0])


def test_stop_on_a_group_that_fails_writes_nothing(run, make_layer, tmp_path):
    from qgis.core import QgsProcessingException

    layer = _world_and_local(make_layer)
    out = tmp_path / "outline.gpkg"
    fb = recording_feedback()
    with pytest.raises(QgsProcessingException) as info:
        run("soid:outline", {"INPUT": layer, "GROUP_FIELD": "g", "STOP_ON_GROUP_ERROR": True,
                             "OUTPUT": str(out)}, feedback=fb)  # fmt: skip
    message = str(info.value)
    assert message.startswith("g='world': empty:") and "hemisphere" in message, message
    assert "Traceback" not in message
    assert not out.exists() and not list(tmp_path.glob("outline.gpkg*"))
    assert any("Stopped on a group that fails: no output written" in w for w in fb.warnings)
