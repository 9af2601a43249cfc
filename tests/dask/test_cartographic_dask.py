"""grow / smooth / EOO and AOO (#18) on dask: the accessor's rows where dask runs the accessor.

With ``by=`` every group is outlined by the accessor on a worker, and with
``mu="auto"`` one layer is outlined on the client: both give exactly the
accessor's rows, grown, smoothed and measured.  The distributed path of a
numeric mu on one layer refuses them in one line, before any work.
"""

import dask_geopandas
import pytest
from click.testing import CliRunner

import soid_geo.dask
from soid_geo.cli.main import cli
from soid_geo.core.errors import InvalidParameterError

from .helpers import assert_same_outline, blob_layer

CARTO = dict(grow=True, smooth=True, ranges=True, aoo_cell=5000.0)


@pytest.fixture(scope="module")
def layer():
    gdf = blob_layer(seed=5, crs="EPSG:32633", offset=(500000.0, 4000000.0), scale=200.0)
    return gdf.sample(frac=1.0, random_state=2).reset_index(drop=True)


@pytest.mark.parametrize("kw", [CARTO, dict(grow="0.5x", smooth=2.0, mu=1.0),
                                dict(ranges=True, aoo_grid="min", explode=True, mu=1.0)])
def test_groups_are_the_accessors_rows(client, layer, kw):
    ddf = dask_geopandas.from_geopandas(layer, npartitions=3)
    out = soid_geo.dask.outline(ddf, by="part", **kw)
    ref = ddf.compute().soid.outline(by="part", **kw)
    assert_same_outline(out, ref, exact=True)  # columns, values, geometries, provenance
    if kw.get("ranges"):
        assert {"eoo_km2", "aoo_km2"} <= set(out.columns)
        assert (out["eoo_km2"].dropna() >= out["aoo_km2"].dropna()).all()


def test_one_layer_at_auto_mu_is_the_accessors_row(client, layer):
    ddf = dask_geopandas.from_geopandas(layer, npartitions=3)
    out = soid_geo.dask.outline(ddf, mu="auto", **CARTO)
    ref = ddf.compute().soid.outline(mu="auto", **CARTO)
    assert_same_outline(out, ref, exact=True)
    exact = ddf.compute().soid.outline(mu="auto")
    assert out["area_m2"].iloc[0] > exact["area_m2"].iloc[0]  # grown


@pytest.mark.parametrize("mu", [1.0, [1.0, 1.3]])
def test_ranges_on_the_distributed_path(client, layer, settings, mu):
    """A numeric mu on one layer: each chunk's hull and cells give the accessor's EOO / AOO."""
    settings.points_per_partition = 300  # several spatial partitions
    ddf = dask_geopandas.from_geopandas(layer, npartitions=4)
    kw = dict(mu=mu, ranges=True, aoo_cell=500.0, aoo_grid="min")
    out = soid_geo.dask.outline(ddf, **kw)
    ref = ddf.compute().soid.outline(**kw)
    assert list(out.columns) == list(ref.columns)
    for col in ("eoo_km2", "aoo_km2"):
        assert out[col].tolist() == pytest.approx(ref[col].tolist(), rel=1e-12)
    assert out.attrs["soid_geo"]["params"] == ref.attrs["soid_geo"]["params"]
    assert (out["eoo_km2"] > out["aoo_km2"]).all()


@pytest.mark.parametrize("kw, words", [
    (dict(mu=1.0, grow=True), "grow= with a numeric mu on one layer"),
    (dict(mu=[1.0, "auto"], ranges=True, explode=True), "ranges= with a numeric mu"),
    (dict(mu=1.0, smooth=True, ranges=True), "smooth= with a numeric mu"),
    (dict(ranges=True, aoo_cell=0), "aoo_cell must be a cell size > 0"),
    (dict(smooth=-1), "smooth must be"),
])
def test_refusals_in_one_line(client, layer, kw, words):
    ddf = dask_geopandas.from_geopandas(layer, npartitions=2)
    with pytest.raises(InvalidParameterError, match=words):
        soid_geo.dask.outline(ddf, **kw)


def test_cli_on_a_cluster(client, layer, tmp_path):
    import geopandas as gpd

    src = tmp_path / "points.gpkg"
    layer.to_file(src, layer="pts")
    out = tmp_path / "o.gpkg"
    res = CliRunner().invoke(cli, ["outline", str(src), str(out), "--by", "part", "--mu", "1",
                                   "--grow", "--ranges", "--scheduler",
                                   client.scheduler.address])
    assert res.exit_code == 0, res.output
    got = gpd.read_file(out)
    ref = layer.soid.outline(by="part", mu=1.0, grow=True, ranges=True)
    assert got["aoo_km2"].tolist() == pytest.approx(ref["aoo_km2"].tolist())
    assert got["area_m2"].tolist() == pytest.approx(ref["area_m2"].tolist())
    res = CliRunner().invoke(cli, ["outline", str(src), str(tmp_path / "p.gpkg"), "--mu", "1",
                                   "--smooth", "--scheduler", client.scheduler.address])
    assert res.exit_code == 2 and "--smooth: not supported" in res.output
    assert "Traceback" not in res.output
