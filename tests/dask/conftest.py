"""A real ``distributed.LocalCluster`` with worker processes, shared by the dask tests.

Two single-threaded worker processes: partitions really travel between
processes (pickling, shuffles, broadcasts), as on a cluster.  Started once per
session; the tests stay small (a few thousand points).
"""

import pytest

distributed = pytest.importorskip("distributed")
pytest.importorskip("dask_geopandas")


@pytest.fixture(scope="session")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", memory_limit="3GiB")
    with cluster, distributed.Client(cluster) as c:
        yield c


@pytest.fixture
def settings():
    """``soid_geo.dask.layer.Settings``, its knobs restored after the test."""
    from soid_geo.dask import layer

    saved = {k: getattr(layer.Settings, k) for k in
             ("cell_factor", "halo_factor", "points_per_partition", "divisions", "progress")}
    yield layer.Settings
    for k, v in saved.items():
        setattr(layer.Settings, k, v)
