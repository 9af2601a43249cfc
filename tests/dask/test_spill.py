"""Out of core (``spill_dir=``): partitions, shuffle and patches through files, in waves.

The same comparisons as ``test_layer.py`` (the accessor's region on the same
points), with waves of two partitions so that states of different waves never
live together, and checks that the files were used and are gone after.
"""

import dask
import dask_geopandas
import geopandas as gpd
import numpy as np
import pytest

import soid_geo.dask
from soid_geo.core.errors import InvalidParameterError
from soid_geo.dask import layer

from .helpers import assert_same_outline, blob_layer


@pytest.fixture
def waves(settings):
    settings.wave_partitions = 2
    yield settings
    settings.wave_partitions = None


@pytest.fixture(scope="module")
def blobs():
    return blob_layer(seed=7).sample(frac=1.0, random_state=2).reset_index(drop=True)


def _spilled(tmp_path, source, **kw):
    root = tmp_path / "spill"
    out = soid_geo.dask.outline(source, spill_dir=root, **kw)
    rep = dict(layer.LAST_REPORT)
    assert root.is_dir() and list(root.iterdir()) == []  # the run's files are gone
    return out, rep


@pytest.mark.parametrize("mu, snap", [(1.0, 0.0), ([0.6, 1.2], 0.0), (1.4, 1.02)])
def test_spilled_waves_match_accessor(client, tmp_path, blobs, waves, mu, snap):
    ddf = dask_geopandas.from_geopandas(blobs, npartitions=3)
    out, rep = _spilled(tmp_path, ddf, mu=mu, snap=snap, npartitions=7)
    assert_same_outline(out, blobs.soid.outline(mu=mu, snap=snap))
    assert rep["waves"] == 4 and rep["partitions"] == 7
    # every partition and patch went to a file (a few hundred bytes a point)
    assert rep["stored_bytes"] > 50 * len(blobs)


@pytest.mark.parametrize("by_x", [False, True])
def test_spilled_parquet_in_process(tmp_path, blobs, waves, settings, by_x):
    # the shuffle through files (chunks sorted to .npy, read back by slices), on
    # dask's synchronous scheduler so that coverage sees store.py run; files in
    # strips along x have no rows in most partitions (their slices are skipped)
    folder = tmp_path / "pts"
    folder.mkdir()
    rows = np.argsort(blobs.geometry.x.to_numpy()) if by_x else np.arange(len(blobs))
    for i, idx in enumerate(np.array_split(rows, 3)):
        blobs.iloc[idx].to_parquet(folder / f"part.{i}.parquet")
    settings.halo_factor, settings.cell_factor = 0.5, 0.5  # repairs across waves
    with dask.config.set(scheduler="synchronous"):
        out, rep = _spilled(tmp_path, str(folder), mu=1.0, npartitions=5)
    assert_same_outline(out, gpd.read_parquet(folder).soid.outline(mu=1.0))
    assert rep["waves"] == 3 and rep["added_points"] > 0
    # the answering indexes a wave's neighbours share are built once, not per wave
    assert 0 < rep["index_builds"] < rep["wave_answerers"], rep


def test_spill_dir_errors(tmp_path, blobs):
    ddf = dask_geopandas.from_geopandas(blobs, npartitions=2)
    (tmp_path / "file").write_text("x")
    with pytest.raises(InvalidParameterError, match=r"^spill_dir '.*file' is not a directory"):
        soid_geo.dask.outline(ddf, mu=1.0, spill_dir=str(tmp_path / "file"))
