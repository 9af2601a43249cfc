"""The core's numpy threads on the workers fit the cores (SOID_GEO_THREADS for the run)."""

import os

from soid_geo.dask.common import core_threads


def _env():
    return os.environ.get("SOID_GEO_THREADS")


def _cores():
    return len(os.sched_getaffinity(0))


def _set(value):
    if value is None:
        os.environ.pop("SOID_GEO_THREADS", None)
    else:
        os.environ["SOID_GEO_THREADS"] = value


def test_workers_share_their_hosts_cores_for_the_run(client):
    client.run(_set, None)
    workers = client.scheduler_info()["workers"]
    busy = sum(w["nthreads"] for w in workers.values())  # all on this host
    cores = client.run(_cores)
    with core_threads():
        got = client.run(_env)
    assert got == {a: str(max(1, min(4, cores[a] // busy))) for a in workers}
    assert set(client.run(_env).values()) == {None}  # restored


def test_a_users_setting_stands(client):
    client.run(_set, "3")
    try:
        with core_threads():
            assert set(client.run(_env).values()) == {"3"}
        assert set(client.run(_env).values()) == {"3"}
    finally:
        client.run(_set, None)


def test_no_client_no_change():
    before = _env()
    with core_threads() as ct:
        assert ct.client is None or ct.prev is not None
    assert _env() == before
