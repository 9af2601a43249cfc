"""Workers set up for a run: the core's threads fit the cores, big arrays from the heap."""

import ctypes
import os
import platform

import pytest

from soid_geo.dask.common import tuned_workers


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
    with tuned_workers():
        got = client.run(_env)
    assert got == {a: str(max(1, min(4, cores[a] // busy))) for a in workers}
    assert set(client.run(_env).values()) == {None}  # restored


def test_a_users_setting_stands(client):
    client.run(_set, "3")
    try:
        with tuned_workers():
            assert set(client.run(_env).values()) == {"3"}
        assert set(client.run(_env).values()) == {"3"}
    finally:
        client.run(_set, None)


def test_no_client_no_change():
    before = _env()
    with tuned_workers() as ct:
        assert ct.client is None or ct.undo is not None
    assert _env() == before


class _MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]


def _mmapped_growth():
    """Bytes of mmapped blocks an 8 MiB array adds (0 when it comes from the heap)."""
    import numpy as np

    libc = ctypes.CDLL("libc.so.6")
    libc.mallinfo2.restype = _MallInfo2
    before = libc.mallinfo2().hblkhd
    a = np.ones(1 << 20)  # 8 MiB, held while measuring
    grown = libc.mallinfo2().hblkhd - before
    del a
    return grown


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's allocator only")
def test_big_arrays_come_from_the_heap_during_a_run(client):
    # dask's nanny sets MALLOC_TRIM_THRESHOLD_: arrays over 128 KiB are mmapped
    # one by one (page faults each time) unless the run raises the threshold
    assert all(client.run(lambda: "MALLOC_TRIM_THRESHOLD_" in os.environ).values())
    assert min(client.run(_mmapped_growth).values()) >= 8 << 20
    with tuned_workers():
        assert max(client.run(_mmapped_growth).values()) < 8 << 20
    assert min(client.run(_mmapped_growth).values()) >= 8 << 20  # restored
