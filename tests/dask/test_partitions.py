"""How many spatial partitions a whole-layer run makes when not told."""

import dask_geopandas
import pytest

import soid_geo  # noqa: F401  (the accessor)
import soid_geo.dask
from soid_geo.dask import layer
from soid_geo.dask.layer import MIN_PARTITION_POINTS, partition_count

from .helpers import assert_same_outline, blob_layer


@pytest.mark.parametrize("threads", [1, 2, 3, 8, 64])
@pytest.mark.parametrize("n", [3_000, 120_000, 2_000_753, 9_998_812, 102_657_830])
def test_partition_count_fills_the_threads_evenly(n, threads, settings):
    n_in = max(1, n // 1_000_000)
    aim = max(n_in, -(-n // layer.partition_points()))
    got = partition_count(n, n_in, threads)
    assert got >= 1
    if threads == 1:
        assert got == aim
    elif aim >= threads:  # a multiple of the threads, at most the memory aim
        assert got % threads == 0 and aim - threads < got <= aim
    else:  # a small layer spread over the threads, not below the fewest points
        assert aim <= got <= threads
        assert got == aim or n // got >= MIN_PARTITION_POINTS
    # out of core the memory aim alone (the waves bound the memory), smaller partitions
    spill_aim = max(n_in, -(-n // layer.partition_points(spill=True)))
    assert partition_count(n, n_in, threads, spill=True) == spill_aim >= aim


def test_a_run_on_two_workers_makes_an_even_count_and_the_accessors_region(client, settings):
    gdf = blob_layer(seed=1)
    settings.points_per_partition = -(-len(gdf) // 5)  # 5 partitions by the aim alone
    aim = -(-len(gdf) // settings.points_per_partition)
    assert aim % 2 == 1, aim  # the rule must change it here
    ddf = dask_geopandas.from_geopandas(gdf, npartitions=3)
    out = soid_geo.dask.outline(ddf, mu=1.0)
    assert layer.LAST_REPORT["partitions"] == aim - 1
    assert_same_outline(out, gdf.soid.outline(mu=1.0))
    # an explicit count is kept
    soid_geo.dask.outline(ddf, mu=1.0, npartitions=aim)
    assert layer.LAST_REPORT["partitions"] == aim
