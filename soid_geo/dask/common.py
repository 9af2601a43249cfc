"""Pieces both scale-out regimes share: checks, partitions, warnings, provenance."""

import re
import warnings

import geopandas as gpd
import numpy as np
import pandas as pd

from ..core.errors import InvalidParameterError

__all__ = [
    "frame_info",
    "as_geoframe",
    "capture",
    "rewarn",
    "merge_notes",
]


def frame_info(ddf):
    """``(geometry column name, crs, is_series)`` of a dask-geopandas collection.

    Raises :class:`~soid_geo.core.errors.InvalidParameterError` for anything else,
    saying how to build one.
    """
    try:
        import dask_geopandas
    except ImportError as err:  # pragma: no cover - the dask extra is missing
        raise InvalidParameterError(
            "soid_geo.dask needs dask-geopandas: pip install 'soid_geo[dask]'"
        ) from err
    if isinstance(ddf, dask_geopandas.GeoDataFrame):
        meta = ddf._meta
        name = meta._geometry_column_name
        if name not in meta.columns:
            raise InvalidParameterError(
                "the dask GeoDataFrame has no active geometry column: set one with "
                "ddf.set_geometry('column')"
            )
        return name, ddf.crs, False
    if isinstance(ddf, dask_geopandas.GeoSeries):
        return ddf.name, ddf.crs, True
    raise InvalidParameterError(
        f"soid_geo.dask.outline takes a dask_geopandas GeoDataFrame or GeoSeries, got "
        f"{type(ddf).__name__}; build one with dask_geopandas.from_geopandas(gdf, "
        "npartitions=...) or dask_geopandas.read_parquet(path)"
    )


def as_geoframe(part, geometry, crs):
    """A partition as a GeoDataFrame (dask's shuffles may hand back plain frames)."""
    if isinstance(part, gpd.GeoSeries):
        return gpd.GeoDataFrame(geometry=part)
    if isinstance(part, gpd.GeoDataFrame) and part._geometry_column_name == geometry:
        return part
    return gpd.GeoDataFrame(part, geometry=geometry, crs=crs)


def capture(func, *args, **kwargs):
    """Run ``func``, returning ``(result, warnings)``.

    Warnings raised on a worker are lost unless they travel back with the result.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = func(*args, **kwargs)
    return out, [(w.category, str(w.message)) for w in caught]


def rewarn(records, stacklevel=3):
    """Issue each distinct captured warning once on the driver."""
    seen = set()
    for category, message in records:
        if (category, message) in seen:
            continue
        seen.add((category, message))
        warnings.warn(message, category, stacklevel=stacklevel)


_COUNTED = re.compile(r"^(\d+) (.*)$")


def merge_notes(note_lists):
    """Notes of several partitions as one layer's: counts of the same note summed.

    Examples
    --------
    >>> merge_notes([["2 row(s) skipped", "Z dropped"], ["3 row(s) skipped"]])
    ['Z dropped', '5 row(s) skipped']
    """
    counts, plain = {}, []
    for notes in note_lists:
        for note in notes:
            m = _COUNTED.match(note)
            if m:
                counts[m.group(2)] = counts.get(m.group(2), 0) + int(m.group(1))
            elif note not in plain:
                plain.append(note)
    return plain + [f"{n} {text}" for text, n in counts.items()]


def outline_params(mu, by, min_hole, min_part, snap, crs, explode, outlier_factor):
    """The parameter record of ``outline`` (the accessor's, same keys)."""
    return {"mu": mu if not isinstance(mu, (np.ndarray, pd.Series)) else list(mu), "by": by,
            "min_hole": min_hole, "min_part": min_part, "snap": snap, "crs": crs,
            "explode": explode,
            "outlier_factor": outlier_factor}



#: glibc's mallopt parameter number of M_MMAP_THRESHOLD.
_M_MMAP_THRESHOLD = -3
#: Allocations below this come from the heap during a run (see :class:`tuned_workers`).
_RUN_MMAP_THRESHOLD = 1 << 26


def _glibc():
    import ctypes
    import ctypes.util
    import platform

    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:  # pragma: no cover - no libc to load
        return None


def _tune_worker(per_host, dask_worker=None):
    """On a worker: its share of the cores, and heap allocations; what to restore."""
    import os

    w = dask_worker  # client.run passes the worker itself
    undo = {"threads": False, "mmap": False}
    prev = os.environ.get("SOID_GEO_THREADS")
    if prev is None or not prev.strip():  # else the user's choice stands
        try:
            cores = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):  # pragma: no cover - not Linux
            cores = os.cpu_count() or 1
        busy = per_host.get(w.address, w.state.nthreads)
        os.environ["SOID_GEO_THREADS"] = str(max(1, min(4, cores // max(1, busy))))
        undo["threads"] = True
    # dask's nannies set MALLOC_TRIM_THRESHOLD_, which turns glibc's dynamic mmap
    # threshold off: every array over 128 KiB is then a fresh mmap, page-faulted in
    # on first touch and unmapped when freed.  The partition tasks make many such
    # temporaries: measured 2x the CPU (9 of 25 s in the kernel at 1M points) and
    # 3x the wall time.  For the run, arrays below 64 MiB come from the heap.
    libc = _glibc()
    if (libc is not None and "MALLOC_TRIM_THRESHOLD_" in os.environ
            and "MALLOC_MMAP_THRESHOLD_" not in os.environ):
        undo["mmap"] = bool(libc.mallopt(_M_MMAP_THRESHOLD, _RUN_MMAP_THRESHOLD))
    return undo


def _untune_worker(undo, dask_worker=None):
    import os

    mine = undo.get(dask_worker.address, {})
    if mine.get("threads"):
        os.environ.pop("SOID_GEO_THREADS", None)
    if mine.get("mmap"):
        libc = _glibc()
        libc.mallopt(_M_MMAP_THRESHOLD, 128 * 1024)  # glibc's fixed default, as before
        libc.malloc_trim(0)  # and the run's free heap memory back to the system


def _trim_worker(dask_worker=None):
    libc = _glibc()
    if libc is not None:
        libc.malloc_trim(0)


def trim_workers():
    """Give the workers' free heap memory back to the system (glibc ``malloc_trim``).

    Out of core, between waves and before the mu step: with the run's heap
    allocations (:class:`tuned_workers`) a wave's freed states stay in the
    workers' heaps, in pieces, and dask counts them as unmanaged memory (the
    first 100M run's workers were paused at 80 % of their limit by it).
    """
    try:
        import distributed

        client = distributed.get_client()
    except (ImportError, ValueError):  # dask's local schedulers: this process
        _trim_worker()
        return
    client.run(_trim_worker)


class tuned_workers:
    """Context: the workers of the active client set up for the run, then restored.

    * **Threads.**  A worker runs ``nthreads`` tasks at once; the core's large
      passes (:func:`soid_geo.core.arrays.run_blocks`, the triangulation's
      blocks, the kd-tree queries) start up to 4 threads each unless
      ``SOID_GEO_THREADS`` says otherwise: two single-threaded workers on two
      cores would run four threads.  Each worker gets ``SOID_GEO_THREADS =
      cores // (task threads of all workers on its host)`` (at least 1),
      unless it is set there already.
    * **Allocations.**  Where dask's nanny set ``MALLOC_TRIM_THRESHOLD_``
      (its default, on glibc), arrays under 64 MiB come from the heap during
      the run instead of a fresh ``mmap`` each (see ``docs/scale.md``); on exit
      the threshold is put back and the free heap memory returned
      (``malloc_trim``).

    Does nothing without a ``distributed`` client.
    """

    def __enter__(self):
        self.client = self.undo = None
        try:
            from distributed import default_client

            self.client = default_client()
        except (ImportError, ValueError):  # no distributed, or no client: local schedulers
            return self
        workers = self.client.scheduler_info()["workers"]
        on_host = {}
        for info in workers.values():
            on_host[info["host"]] = on_host.get(info["host"], 0) + info["nthreads"]
        per_host = {a: on_host[info["host"]] for a, info in workers.items()}
        self.undo = self.client.run(_tune_worker, per_host)
        return self

    def __exit__(self, *exc):
        if self.client is not None and self.undo is not None:
            try:
                self.client.run(_untune_worker, self.undo)
            except Exception:  # noqa: BLE001 - a worker gone by now has nothing to restore
                pass
        return False
