"""``soid outline ... --scheduler ADDRESS`` and ``--workers N``: the outline on dask."""

import geopandas as gpd
import pytest
from click.testing import CliRunner

from soid_geo.cli.main import cli

from .helpers import assert_same_region, blob_layer


@pytest.fixture(scope="module")
def layer_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli") / "points"
    folder.mkdir()
    gdf = blob_layer(seed=31, crs="EPSG:32633", offset=(500000.0, 4000000.0), scale=20.0)
    gdf.iloc[::2].to_parquet(folder / "a.parquet")
    gdf.iloc[1::2].to_parquet(folder / "b.parquet")
    gpkg = folder.parent / "points.gpkg"
    gdf.to_file(gpkg, layer="pts")
    return folder, gpkg, gdf


def _check(out_path, gdf, **kw):
    got = gpd.read_file(out_path)
    ref = gdf.soid.outline(**kw)
    assert len(got) == len(ref)
    cols = ["n_points", "n_parts", "n_holes", "n_free", "n_nonman", "n_uncov", "status"]
    assert got[cols].astype(str).values.tolist() == ref[cols].astype(str).values.tolist()
    for a, b in zip(got.geometry, ref.geometry):
        assert_same_region(a, b, rel=1e-9)


def test_scheduler_address_and_parquet_folder(client, layer_files, tmp_path):
    folder, _, gdf = layer_files
    out = tmp_path / "o.gpkg"
    res = CliRunner().invoke(cli, ["outline", str(folder), str(out), "--mu", "1,auto",
                                   "--scheduler", client.scheduler.address])
    assert res.exit_code == 0, res.output
    _check(out, gdf, mu=[1.0, "auto"])


def test_scheduler_with_a_gdal_input(client, layer_files, tmp_path):
    _, gpkg, gdf = layer_files
    out = tmp_path / "o.gpkg"
    res = CliRunner().invoke(cli, ["outline", str(gpkg), str(out), "--mu", "1",
                                   "--by", "part", "--scheduler", client.scheduler.address])
    assert res.exit_code == 0, res.output
    got = gpd.read_file(out)
    ref = gdf.soid.outline(mu=1.0, by="part")
    assert got["part"].fillna("").tolist() == ref["part"].fillna("").tolist()
    assert got["n_points"].tolist() == ref["n_points"].tolist()


def test_local_workers(layer_files, tmp_path):
    folder, _, gdf = layer_files
    out = tmp_path / "o.gpkg"
    res = CliRunner().invoke(cli, ["outline", str(folder), str(out), "--mu", "1",
                                   "--workers", "1"])
    assert res.exit_code == 0, res.output
    _check(out, gdf, mu=1.0)


def test_dask_flags_errors(layer_files, tmp_path):
    folder, _, _ = layer_files
    run = CliRunner().invoke
    res = run(cli, ["outline", str(folder), str(tmp_path / "o.gpkg"), "--workers", "2",
                    "--scheduler", "tcp://127.0.0.1:1"])
    assert res.exit_code == 2 and "exclude each other" in res.output
    res = run(cli, ["outline", str(folder), str(tmp_path / "o.gpkg"), "--workers", "2",
                    "--labels", str(tmp_path / "l.gpkg")])
    assert res.exit_code == 2 and "--labels need the whole diagram" in res.output
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        res = run(cli, ["outline", str(folder), str(tmp_path / "o.gpkg"),
                        "--scheduler", "tcp://127.0.0.1:1"])
    assert res.exit_code == 1 and "cannot reach a dask scheduler" in res.output
    assert "Traceback" not in res.output
    assert not (tmp_path / "o.gpkg").exists()


def test_spill_out_of_core(client, layer_files, tmp_path):
    folder, _, gdf = layer_files
    out, spill = tmp_path / "o.gpkg", tmp_path / "spill"
    res = CliRunner().invoke(cli, ["outline", str(folder), str(out), "--mu", "1",
                                   "--scheduler", client.scheduler.address,
                                   "--spill", str(spill)])
    assert res.exit_code == 0, res.output
    _check(out, gdf, mu=1.0)
    assert spill.is_dir() and list(spill.iterdir()) == []  # the run's files are gone


def test_spill_errors(layer_files, tmp_path):
    folder, _, _ = layer_files
    run = CliRunner().invoke
    res = run(cli, ["outline", str(folder), str(tmp_path / "o.gpkg"), "--spill",
                    str(tmp_path)])
    assert res.exit_code == 2 and "--spill needs --scheduler or --workers" in res.output
    (tmp_path / "f").write_text("x")
    res = run(cli, ["outline", str(folder), str(tmp_path / "o.gpkg"), "--workers", "1",
                    "--spill", str(tmp_path / "f")])
    assert res.exit_code == 2, res.output
    assert "--spill '" in res.output and "is not a directory" in res.output
    assert "Traceback" not in res.output and not (tmp_path / "o.gpkg").exists()
