"""GeoParquet paths: coordinates read from the buffers, on the cluster and in-process.

The in-process runs (dask's synchronous scheduler) execute the worker code in
the test process itself, so coverage measures ``soid_geo/dask/local.py`` and
the rest of the worker side, which the LocalCluster tests run in other
processes.
"""

import dask
import geopandas as gpd
import numpy as np
import pyarrow.parquet as pq
import pytest
import shapely

import soid_geo.dask
from soid_geo.dask import layer
from soid_geo.dask.parquet import ParquetPoints, read_chunk

from .helpers import assert_same_outline, blob_layer


def _write_folder(gdf, folder, parts=3, row_group_size=None, **kw):
    folder.mkdir(parents=True, exist_ok=True)
    for i, chunk in enumerate(np.array_split(np.arange(len(gdf)), parts)):
        gdf.iloc[chunk].to_parquet(folder / f"part.{i}.parquet", row_group_size=row_group_size,
                                   **kw)
    return folder


def _reference(folder, **kw):
    return gpd.read_parquet(folder).soid.outline(**kw)


@pytest.fixture(scope="module")
def blobs_utm():
    return blob_layer(seed=21, crs="EPSG:32633", offset=(500000.0, 4000000.0), scale=20.0)


def test_folder_on_the_cluster_matches_accessor(client, tmp_path, blobs_utm):
    folder = _write_folder(blobs_utm.sample(frac=1.0, random_state=3), tmp_path / "pts",
                           row_group_size=100)
    src = ParquetPoints.open(folder)
    assert src.crs.to_epsg() == 32633 and src.n_rows == len(blobs_utm)
    assert len(src.chunks) == 3  # small row groups of one file are read together
    out = soid_geo.dask.outline(str(folder), mu=[1.0, "auto"], npartitions=5)
    assert_same_outline(out, _reference(folder, mu=[1.0, "auto"]))
    files = sorted(str(p) for p in folder.glob("*.parquet"))
    out = soid_geo.dask.outline(files[:2], mu=1.0, npartitions=3)
    ref = gpd.GeoDataFrame(
        gpd.pd.concat([gpd.read_parquet(f) for f in files[:2]], ignore_index=True)
    ).soid.outline(mu=1.0)
    assert_same_outline(out, ref)


def test_wkb_points_decoded_without_shapely(tmp_path, blobs_utm):
    folder = _write_folder(blobs_utm, tmp_path / "w", parts=1)
    src = ParquetPoints.open(folder)
    frame, stats = read_chunk(src, 0)
    xy = shapely.get_coordinates(blobs_utm.geometry.values)
    assert np.array_equal(frame[["sx", "sy"]].to_numpy(), xy)  # bit for bit
    assert stats["n"] == len(xy) and stats["n_skipped"] == 0 and not stats["has_z"]
    assert (frame["gid"].to_numpy() == np.arange(len(xy))).all()


def test_geoarrow_encoding(tmp_path, blobs_utm):
    folder = tmp_path / "ga"
    folder.mkdir()
    blobs_utm.to_parquet(folder / "a.parquet", geometry_encoding="geoarrow")
    src = ParquetPoints.open(folder)
    assert src.encoding == "point"
    frame, _ = read_chunk(src, 0)
    assert np.array_equal(frame[["sx", "sy"]].to_numpy(),
                          shapely.get_coordinates(blobs_utm.geometry.values))
    with dask.config.set(scheduler="synchronous"):
        out = soid_geo.dask.outline(folder, mu=1.0, npartitions=3)
    assert_same_outline(out, _reference(folder, mu=1.0))


def test_nulls_empties_multipoints_follow_the_accessor(tmp_path, blobs_utm):
    # the chunk with odd rows goes through shapely, with the accessor's counts and notes
    xy = shapely.get_coordinates(blobs_utm.geometry.values)
    geoms = list(shapely.points(xy[:-30])) + [shapely.multipoints(xy[-30:]), None,
                                             shapely.Point(), shapely.Point(1e6, np.nan)]
    gdf = gpd.GeoDataFrame(geometry=gpd.GeoSeries(geoms), crs="EPSG:32633")
    folder = _write_folder(gdf, tmp_path / "odd", parts=2)
    with dask.config.set(scheduler="synchronous"):
        out = soid_geo.dask.outline(folder, mu=1.0, npartitions=4)
    ref = _reference(folder, mu=1.0)
    assert_same_outline(out, ref)
    assert out.n_skipped.iloc[0] == 3


def test_in_process_run_with_repairs_and_ties(settings, blobs_utm):
    # dask's synchronous scheduler: the worker code runs here (and is measured by
    # coverage); a tiny halo makes the partitions ask each other and repair
    settings.halo_factor, settings.cell_factor = 0.5, 0.5
    import dask_geopandas

    ddf = dask_geopandas.from_geopandas(blobs_utm.sample(frac=1.0, random_state=1),
                                        npartitions=3)
    with dask.config.set(scheduler="synchronous"):
        for mu in (1.0, [0.7, 1.1]):
            out = soid_geo.dask.outline(ddf, mu=mu, npartitions=7)
            assert_same_outline(out, ddf.compute().soid.outline(mu=mu))
            assert layer.LAST_REPORT["added_points"] > 0 and layer.LAST_REPORT["rounds"] >= 1
    # a lattice: exactly cocircular cells, cut the same way by every partition
    rng = np.random.default_rng(2)
    g = np.mgrid[0:30, 0:30].reshape(2, -1).T.astype(float)
    pts = g[rng.random(len(g)) < 0.7] * 2.0 + 1000.0
    lat = dask_geopandas.from_geopandas(gpd.GeoDataFrame(geometry=gpd.points_from_xy(*pts.T)),
                                        npartitions=2)
    with dask.config.set(scheduler="synchronous"):
        a = soid_geo.dask.outline(lat, mu=[1.0, 1.3], npartitions=3)
        b = soid_geo.dask.outline(lat, mu=[1.0, 1.3], npartitions=8)
    for ga, gb in zip(a.geometry, b.geometry):
        assert shapely.symmetric_difference(ga, gb).area == 0.0


def test_progress_bar(client, tmp_path, blobs_utm, capsys):
    folder = _write_folder(blobs_utm, tmp_path / "p", parts=2)
    soid_geo.dask.outline(folder, mu=1.0, npartitions=3, progress=True)
    out = capsys.readouterr().out
    assert "soid_geo.dask: triangulate 3 partitions" in out and "100%" in out
    with dask.config.set(scheduler="synchronous"):
        soid_geo.dask.outline(folder, mu=1.0, npartitions=3, progress=True)
    assert "Completed" in capsys.readouterr().out  # dask.diagnostics.ProgressBar


def test_bad_paths(tmp_path):
    from soid_geo.core.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="no such GeoParquet"):
        soid_geo.dask.outline(tmp_path / "nope", mu=1.0)
    (tmp_path / "empty").mkdir()
    with pytest.raises(InvalidParameterError, match=r"no \*\.parquet file"):
        soid_geo.dask.outline(tmp_path / "empty", mu=1.0)
    import pandas as pd

    pq.write_table(__import__("pyarrow").Table.from_pandas(pd.DataFrame({"a": [1]})),
                   tmp_path / "plain.parquet")
    with pytest.raises(InvalidParameterError, match="without GeoParquet metadata"):
        soid_geo.dask.outline(tmp_path / "plain.parquet", mu=1.0)


def test_default_mu_is_the_accessors(tmp_path, blobs_utm):
    folder = _write_folder(blobs_utm, tmp_path / "d", parts=2)
    with dask.config.set(scheduler="synchronous"):
        out = soid_geo.dask.outline(folder, npartitions=3)
    assert_same_outline(out, gpd.read_parquet(folder).soid.outline())
