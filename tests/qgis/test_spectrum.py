"""processing.run("soid:spectrum", ...) against the core's profile."""

import numpy as np
import pytest
from helpers import ORIGIN, SPACING, core, features, noisy_ring, ring_and_disk

COUNTS = ("n_parts", "n_holes", "n_free", "n_nonman", "n_uncov")


def names(by=None):
    return [n for n, _ in core().schema.spectrum_columns(by)]


@pytest.mark.parametrize("ext", ["gpkg", "shp"])
def test_spectrum_table_equals_the_core_profile(run, make_layer, tmp_path, ext):
    xy = noisy_ring() + ORIGIN
    layer = make_layer(xy, tmp_path / f"points.{ext}")
    out = str(tmp_path / "spectrum.gpkg") if ext == "gpkg" else "TEMPORARY_OUTPUT"
    res, fb = run("soid:spectrum", {"INPUT": layer.source(), "OUTPUT": out})
    rows = features(res["OUTPUT"])
    assert [f.name() for f in rows[0].fields() if f.name() != "fid"] == names()
    d = core().Diagram(xy)
    prof = d.profile()
    assert len(rows) == len(prof["mu"]) == res["N_ROWS"]
    assert [r["mu"] for r in rows] == pytest.approx(prof["mu"].tolist())
    for k in COUNTS:
        assert [r[k] for r in rows] == prof[k].tolist(), k
    assert res["CRITICAL_MU"] == pytest.approx(d.critical_mu)
    # auto_mu is what mu="auto" chooses (the outline's mu), paper_mu the paper's rule
    auto = d.reconstruct("auto")
    assert res["AUTO_MU"] == pytest.approx(auto.mu)
    assert res["PAPER_MU"] == pytest.approx(d.auto_mu())
    assert [r["crit_mu"] for r in rows] == pytest.approx([d.critical_mu] * len(rows))
    assert [r["auto_mu"] for r in rows] == pytest.approx([auto.mu] * len(rows))
    assert {(r["auto_rule"], r["auto_scale"]) for r in rows} == {(auto.mu_rule, auto.scale)}
    assert [r["paper_mu"] for r in rows] == pytest.approx([d.auto_mu()] * len(rows))
    # the critical and the paper's mu are rows of the table
    mus = np.array([r["mu"] for r in rows])
    assert np.isclose(mus, d.critical_mu).any() and np.isclose(mus, d.auto_mu()).any()
    # at the automatic mu the noisy annulus is regular
    at_auto = rows[int(np.argmin(np.abs(mus - d.auto_mu())))]
    assert (at_auto["n_free"], at_auto["n_nonman"], at_auto["n_uncov"]) == (0, 0, 0)
    assert rows[0]["n_uncov"] > 0  # at half the critical mu points are left out
    assert any("critical mu" in m for m in fb.infos)


def test_spectrum_range_and_steps(run, make_layer):
    xy = noisy_ring() + ORIGIN
    res, _ = run("soid:spectrum", {"INPUT": make_layer(xy), "MU_MIN": 0.8, "MU_MAX": 2.5,
                                   "STEPS": 12, "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    mus = sorted(r["mu"] for r in features(res["OUTPUT"]))
    d = core().Diagram(xy)
    extra = {round(d.critical_mu, 12), round(d.auto_mu(), 12)} - set(
        np.round(np.geomspace(0.8, 2.5, 12), 12))
    assert len(mus) == 12 + len(extra)
    assert mus[0] == pytest.approx(min(0.8, d.critical_mu, d.auto_mu()))
    assert max(mus) == pytest.approx(max(2.5, d.critical_mu, d.auto_mu()))


def test_spectrum_per_group_leaves_degenerate_groups_out(run, make_layer, tmp_path):
    xy, part = ring_and_disk(SPACING)
    xy = xy + ORIGIN
    two = ORIGIN + np.array([[0.0, -8000], [100, -8000]])
    groups = ["a" if k == 0 else "b" for k in part] + ["c", "c"]
    layer = make_layer(np.vstack([xy, two]), tmp_path / "g.gpkg", fields={"site": groups})
    res, fb = run("soid:spectrum", {"INPUT": layer.source(), "GROUP_FIELD": "site",
                                    "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
    rows = features(res["OUTPUT"])
    assert [f.name() for f in rows[0].fields()] == names(["site"])
    assert {r["site"] for r in rows} == {"a", "b"}
    crit = {k: core().Diagram(xy[part == i]).critical_mu for i, k in enumerate("ab")}
    for r in rows:
        assert r["crit_mu"] == pytest.approx(crit[r["site"]])
    assert res["CRITICAL_MU"] == pytest.approx(max(crit.values()))
    assert any("site='c'" in w and "3 distinct" in w for w in fb.warnings)


def test_spectrum_rejects_a_bad_range(run, make_layer):
    from qgis.core import QgsProcessingException

    layer = make_layer(noisy_ring() + ORIGIN)
    with pytest.raises(QgsProcessingException, match="Smallest mu"):
        run("soid:spectrum", {"INPUT": layer, "MU_MIN": 2.0, "MU_MAX": 1.0,
                              "OUTPUT": "TEMPORARY_OUTPUT"})  # fmt: skip
