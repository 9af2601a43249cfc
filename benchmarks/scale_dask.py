"""Scale-out benchmark: soid_geo.dask.outline on GeoParquet against the accessor.

Usage::

    python benchmarks/scale_dask.py make  --n 2e6 1e7 --data /tmp/soid_scale
    python benchmarks/scale_dask.py ratio --n 2e6 1e7 --data /tmp/soid_scale --repeat 2
    python benchmarks/scale_dask.py cpu   --n 2e6 --data /tmp/soid_scale   # CPU s, one process
    python benchmarks/scale_dask.py curve --n 2e6 --partitions 2 4 9 0   # partitions vs time
    python benchmarks/scale_dask.py plot  --plot docs/img/dask_partition_curve.png
    python benchmarks/scale_dask.py tiles --n 1e8 --data /tmp/soid_scale   # out of core
    python benchmarks/scale_dask.py seamless --n 1e8 --data /tmp/soid_scale  # no seams
    python benchmarks/scale_dask.py run   --n 1e8 --data /tmp/soid_scale --workers 2 \
        --memory 2GB --check-up-to 0 --progress
    python benchmarks/scale_dask.py markdown --data /tmp/soid_scale --markdown docs/benchmarks.md

``make`` writes a maximal Poisson-disk sample (soid_geo.sampling) of a 100 km
square with three round holes, in UTM metres, as a GeoParquet dataset of
~1M-row files.  ``tiles`` writes a layer too big to build in memory: copies
of the 1M-point sample side by side (a square of tiles, every other one
mirrored so that neighbours meet as mirror images), file by file, never
more than one tile in memory; their seams shatter the region (1,474 parts
at 20M).  ``seamless`` writes copies of a *periodic* maximal Poisson-disk
tile instead, with three holes cut from the whole layer: one continuous
sample, one part (the fair large layer; ``run --seamless``).

``ratio`` is the issue's measure: the best of ``--repeat`` runs of each, read to
returned frame, on the same folder: the accessor in this process
(``geopandas.read_parquet`` then ``.soid.outline(mu=1.0)``) and
``soid_geo.dask.outline(folder, mu=1.0)`` on a ``distributed.LocalCluster``
of ``--workers`` single-threaded worker processes (started before the clock);
the regions are checked to be the same.  ``run`` times the dask path alone
(for layers the accessor cannot hold), sampling every worker's resident
memory while it runs.  Both record the load average, the per-task compute
times and the bytes the workers moved (dask's task stream), from which
``simulate`` extrapolates 8 and 64 workers.  Each run appends a JSON line to
``<data>/results.jsonl``; ``--markdown`` rewrites the "## Scale-out on dask"
section of the given file from all lines there.

Wall times on a shared machine depend on what else runs: the load average
before each run is recorded with it.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

SECTION = "## Scale-out on dask"
NOTES = ("<!-- notes: kept by --markdown -->", "<!-- /notes -->")


def _region():
    import shapely

    sq = shapely.box(0, 0, 1, 1)
    holes = [shapely.Point(x, y).buffer(r, 32)
             for x, y, r in [(0.3, 0.3, 0.08), (0.7, 0.65, 0.12), (0.25, 0.75, 0.05)]]
    return sq.difference(shapely.union_all(holes))


def make(n, data):
    import dask_geopandas
    import geopandas as gpd
    import shapely

    from soid_geo.sampling import SATURATION_DENSITY, poisson_disk

    out = Path(data) / f"points_{n:.0e}.parquet"
    if out.exists():
        print(f"{out} exists")
        return out
    region = _region()
    r = np.sqrt(SATURATION_DENSITY * region.area / n)
    t = time.perf_counter()
    p = poisson_disk(r, bounds=(0, 0, 1, 1), seed=1)
    p = p[shapely.contains_xy(region, p[:, 0], p[:, 1])]
    p = p * 100_000.0 + [400_000.0, 6_000_000.0]
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*p.T), crs="EPSG:32633")
    del p
    ddf = dask_geopandas.from_geopandas(gdf, npartitions=max(1, len(gdf) // 1_000_000),
                                        sort=False)
    ddf.to_parquet(out)
    print(f"{len(gdf)} points -> {out} in {time.perf_counter() - t:.1f} s")
    return out


def _load():
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # pragma: no cover
        return None


def _cpu():
    """CPU seconds (user + system) of the calling worker process so far."""
    t = os.times()
    return t.user + t.system


def tiles(n, data, base=1_000_000):
    """``n`` points as side-by-side copies of the ``base``-point sample, one file per tile."""
    src = make(base, data)
    out = Path(data) / f"mtiles_{n:.0e}.parquet"
    k = int(round(n / base))
    if out.exists() and len(list(out.glob("*.parquet"))) == k:
        print(f"{out} exists")
        return out
    out.mkdir(parents=True, exist_ok=True)
    xy = _read_xy(src)
    side = int(np.ceil(np.sqrt(k)))
    t = time.perf_counter()
    lo = xy.min(axis=0)
    size = 100_000.0
    for i in range(k):
        cx, cy = i % side, i // side
        # every other tile mirrored, so that tiles meet as mirror images along
        # their seams: the layer stays one sample there, not a seam of gaps
        # (plain copies side by side left slivers between tiles: 1225 parts at 20M)
        local = xy - lo
        local = np.column_stack([size - local[:, 0] if cx % 2 else local[:, 0],
                                 size - local[:, 1] if cy % 2 else local[:, 1]])
        tile = np.ascontiguousarray(local + lo + [cx * size, cy * size])  # (x, y) rows
        _write_points(out / f"part.{i:04d}.parquet", tile)
    print(f"{k * len(xy)} points in {k} tiles -> {out} in {time.perf_counter() - t:.1f} s")
    return out


def periodic_tile(n, seed=1):
    """A maximal Poisson-disk sample of the unit *torus* with about ``n`` points.

    The sampler's maximal sample of the unit square, made periodic: points
    closer than ``r`` to another's periodic image are dropped (the later one of
    each pair), then every empty circle wider than ``r`` whose centre lies in
    the square (the largest ones: Delaunay circumcircles of the sample with
    its images in a band ``3 r`` wide around the square) gets a point at its
    centre, the widest first and no two closer than ``r`` (toroidal distance),
    until none is left.  Then all distances, images included, are at least
    ``r`` and every point of the torus is within ``r`` of a sample: copies of
    the tile side by side are one maximal sample of the plane, with no seam.
    """
    from scipy.spatial import Delaunay, cKDTree

    from soid_geo.sampling import SATURATION_DENSITY, poisson_disk

    r = float(np.sqrt(SATURATION_DENSITY / n))
    p = np.mod(poisson_disk(r, bounds=(0, 0, 1, 1), seed=seed), 1.0)
    shifts = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy], float)

    def torus_pairs(xy, dist):
        pairs = cKDTree(xy, boxsize=1.0).query_pairs(dist, output_type="ndarray")
        d = np.abs(xy[pairs[:, 0]] - xy[pairs[:, 1]])
        d = np.minimum(d, 1.0 - d)
        return pairs[np.hypot(d[:, 0], d[:, 1]) < dist]

    pairs = torus_pairs(p, r)
    p = np.delete(p, np.unique(pairs.max(axis=1)), axis=0)
    for _ in range(50):
        band = [p + sh for sh in shifts]
        band = np.vstack([b[(b > -3 * r).all(axis=1) & (b < 1 + 3 * r).all(axis=1)]
                          for b in band])
        ext = np.vstack([p, band])
        tri = Delaunay(ext).simplices
        a, b, c = ext[tri[:, 0]], ext[tri[:, 1]], ext[tri[:, 2]]
        bx, by, cx, cy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1], c[:, 0] - a[:, 0], c[:, 1] - a[:, 1]
        d = 2.0 * (bx * cy - by * cx)
        ux = (cy * (bx * bx + by * by) - by * (cx * cx + cy * cy)) / d
        uy = (bx * (cx * cx + cy * cy) - cx * (bx * bx + by * by)) / d
        rad = np.hypot(ux, uy)
        cen = np.column_stack([ux, uy]) + a
        gap = np.flatnonzero((rad > r * (1 + 1e-9)) & (cen >= 0).all(axis=1)
                             & (cen < 1).all(axis=1))
        if len(gap) == 0:
            break
        assert rad[gap].max() < 3 * r, "a gap wider than the band"
        cen, rad = cen[gap], rad[gap]
        # the widest gaps first; a candidate within r of a wider one waits a round
        pairs = torus_pairs(cen, r)
        lose = np.where(rad[pairs[:, 0]] >= rad[pairs[:, 1]], pairs[:, 1], pairs[:, 0])
        p = np.vstack([p, np.delete(cen, np.unique(lose), axis=0)])
    else:  # pragma: no cover
        raise RuntimeError("the periodic fill did not settle")
    assert len(torus_pairs(p, r)) == 0
    return p, r


#: Round holes of the seamless layer: centre and radius as shares of its sides
#: (the radius of the shorter), as in the 1M sample's square.
HOLES = [(0.3, 0.3, 0.08), (0.7, 0.65, 0.12), (0.25, 0.75, 0.05)]


def seamless(n, data, base=1_000_000):
    """``n`` points of one maximal Poisson-disk sample, without seams, file by file.

    Copies of a periodic 1M-point tile (:func:`periodic_tile`, 100 km square,
    made once and kept in ``<data>``) on a nearly square grid of ``cols x rows``
    tiles, enough for ``n`` points or a few more, and three round holes cut
    from the whole layer: one region, one part and three holes at every size,
    of the density of the other layers.  Unlike ``tiles`` (whose seams shatter
    the region: 1,474 parts at 20M), the sample is one continuous process
    (periodic, of period 100 km); unlike one ``poisson_disk`` call over the
    whole extent (45 min at 10M), it takes a minute or two.
    """
    # enough tiles for n points once the holes (7 % of a square) are cut
    need = n / (base * (1.0 - np.pi * sum(h[2] ** 2 for h in HOLES)))
    rows = max(1, int(round(np.sqrt(need))))
    cols = max(1, int(np.ceil(need / rows - 1e-9)))
    k = cols * rows
    out = Path(data) / f"seamless_{n:.0e}.parquet"
    if (out / "done").exists():
        print(f"{out} exists")
        return out
    cache = Path(data) / f"periodic_{base:.0e}.npy"
    t = time.perf_counter()
    if cache.exists():
        unit = np.load(cache)
    else:
        unit, _ = periodic_tile(base)
        np.save(cache, unit)
        print(f"periodic tile of {len(unit)} points in {time.perf_counter() - t:.1f} s")
    out.mkdir(parents=True, exist_ok=True)
    size, origin = 100_000.0, np.array([400_000.0, 6_000_000.0])
    width, height = cols * size, rows * size
    total = 0
    for i in range(k):
        cx, cy = i % cols, i // cols
        tile = unit * size + [cx * size, cy * size]
        keep = np.ones(len(tile), dtype=bool)
        for hx, hy, hr in HOLES:
            rad = hr * min(width, height)
            keep &= np.hypot(tile[:, 0] - hx * width, tile[:, 1] - hy * height) > rad
        tile = np.ascontiguousarray(tile[keep] + origin)
        if len(tile) == 0:  # a tile inside a hole (the holes grow with the layer)
            continue
        total += len(tile)
        _write_points(out / f"part.{i:04d}.parquet", tile)
    (out / "done").write_text(f"{total}\n")
    print(f"{total} points in {k} tiles ({cols} x {rows}) -> {out} "
          f"in {time.perf_counter() - t:.1f} s")
    return out


def _write_points(path, xy, crs="EPSG:32633"):
    """2-D points as a GeoParquet file of WKB, written from the coordinates' bytes."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    import pyproj

    wkb = np.empty((len(xy), 21), dtype=np.uint8)  # little-endian 2-D WKB points
    wkb[:, 0] = 1
    wkb[:, 1:5] = np.frombuffer(np.uint32(1).tobytes(), np.uint8)
    wkb[:, 5:] = xy.view(np.uint8).reshape(len(xy), 16)
    offsets = pa.array(np.arange(0, 21 * len(xy) + 1, 21, dtype=np.int32))
    col = pa.BinaryArray.from_buffers(pa.binary(), len(xy),
                                      [None, offsets.buffers()[1], pa.py_buffer(wkb)])
    geo = {"version": "1.0.0", "primary_column": "geometry",
           "columns": {"geometry": {"encoding": "WKB", "geometry_types": ["Point"],
                                    "crs": pyproj.CRS(crs).to_json_dict(),
                                    "bbox": [float(v) for v in (*xy.min(axis=0),
                                                                *xy.max(axis=0))]}}}
    table = pa.table({"geometry": col}).replace_schema_metadata(
        {b"geo": json.dumps(geo).encode()})
    pq.write_table(table, path)


def _read_xy(path):
    from soid_geo.dask.parquet import ParquetPoints, read_chunk

    src = ParquetPoints.open(path)
    return np.vstack([read_chunk(src, i)[0][["sx", "sy"]].to_numpy()
                      for i in range(len(src.chunks))])


def _rss(dask_worker):
    import psutil

    # resident memory, and the bytes of task results the worker holds (what
    # "stays in the cluster" between steps: dask's own sizeof of each result)
    return psutil.Process().memory_info().rss, dask_worker.state.nbytes


class _MemorySampler:
    """Peak resident memory of every worker, sampled twice a second while a run lasts."""

    def __init__(self, client):
        import threading

        self.client, self.peak, self.stop = client, {}, threading.Event()
        self.kept, self.timeline, self.t0 = {}, [], time.perf_counter()
        self.thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self):
        while not self.stop.wait(0.5):
            try:
                got = self.client.run(_rss)
            except Exception:  # noqa: BLE001 - a worker restarting
                continue
            for k, (v, kept) in got.items():
                self.peak[k] = max(self.peak.get(k, 0), v)
                self.kept[k] = max(self.kept.get(k, 0), kept)
            # (seconds, largest resident MB, largest kept MB): when the peaks come
            self.timeline.append((round(time.perf_counter() - self.t0, 1),
                                  round(max(v for v, _ in got.values()) / 1e6),
                                  round(max(c for _, c in got.values()) / 1e6)))

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join()


def _stream_summary(records):
    """Compute seconds per task function, bytes moved and seconds spent moving them.

    From dask's task stream: ``compute`` start/stops per task, ``transfer``
    ones (a worker fetching a result from another: serialisation, the
    socket, deserialisation) and ``deserialize`` ones.
    """
    from dask.utils import key_split  # "local_phase-<uuid>" -> "local_phase"

    by = {}
    moved = 0
    transfer = deser = 0.0
    for r in records:
        name = key_split(r["key"])
        for ss in r.get("startstops", ()):
            if ss["action"] == "compute":
                by.setdefault(name, []).append(round(ss["stop"] - ss["start"], 4))
            elif ss["action"] == "transfer":
                moved += r.get("nbytes", 0) or 0
                transfer += ss["stop"] - ss["start"]
            elif ss["action"] == "deserialize":
                deser += ss["stop"] - ss["start"]
    return {"tasks": by, "bytes_moved": int(moved), "transfer_seconds": round(transfer, 2),
            "deserialize_seconds": round(deser, 2)}


#: Task functions of the whole-layer path, by step (the rows of the breakdown).
STEPS = {
    "read the chunks": ("read_chunk", "extract", "get", "working_bounds", "lonlat_sums",
                        "max_angle"),
    "spatial shuffle (Hilbert sample sort)": ("bucket", "gather", "getitem", "bucket_to",
                                              "gather_from"),
    "partition summaries, occupancy pyramid": ("part_summary", "part_cells",
                                               "build_occupancy", "make_region", "attr"),
    "halo selection": ("select_halo",),
    "local triangulations and certificates": ("local_phase",),
    "repairs (queries, answers, windows)": ("state_info", "PointIndex", "answer_queries",
                                            "repair"),
    "owned stars and thresholds (patches)": ("make_patch",),
    "boundary at mu": ("patch_boundary", "patch_uncovered_in", "patch_critical", "patch_meta",
                       "patch_kept_areas", "patch_area_buckets", "patch_areas_in",
                       "n_owned_vertices"),
    "per-part count pass": ("patch_part_counts",),
}


def _tasks(row):
    """Compute seconds per task function (keys of older rows split here)."""
    from dask.utils import key_split

    by = {}
    for k, v in row["stream"]["tasks"].items():
        by.setdefault(key_split(k), []).extend(v)
    return by


def breakdown(row):
    """Worker compute seconds per step of a run (from its task stream), and the rest."""
    tasks = _tasks(row)
    out = {}
    for step, names in STEPS.items():
        out[step] = round(sum(sum(tasks.pop(n, [])) for n in names), 2)
    out["other tasks"] = round(sum(sum(v) for v in tasks.values()), 2)
    out["moving results between workers"] = row["stream"].get("transfer_seconds", 0.0)
    return out


def _dask_run(client, path, progress=False, spill=None, npartitions=None):
    import distributed

    import soid_geo.dask
    from soid_geo.dask import layer

    cpu0 = client.run(_cpu)
    with distributed.get_task_stream(client=client) as ts, _MemorySampler(client) as mem:
        t = time.perf_counter()
        out = soid_geo.dask.outline(str(path), mu=1.0, progress=progress, spill_dir=spill,
                                    npartitions=npartitions)
        wall = time.perf_counter() - t
    cpu1 = client.run(_cpu)
    rep = dict(layer.LAST_REPORT, worker_kept_mb=sorted(round(v / 1e6) for v in mem.kept.values()),
               memory_timeline=mem.timeline[::4])
    return out, wall, rep, sorted(round(cpu1[k] - cpu0[k], 1) for k in cpu1), ts.data, mem.peak


def _accessor_run(path):
    import geopandas as gpd

    t = time.perf_counter()
    ref = gpd.read_parquet(path).soid.outline(mu=1.0)
    return ref, time.perf_counter() - t


def _cluster(workers, memory):
    import distributed

    cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", memory_limit=memory)
    return cluster, distributed.Client(cluster)


def _row(out, wall, rep, cpu, stream, peak, workers, kind):
    return {"kind": kind, "n": int(out.n_points.iloc[0]), "workers": workers,
            "seconds": round(wall, 2), "us_per_point": round(1e6 * wall / out.n_points.iloc[0], 2),
            "n_parts": int(out.n_parts.iloc[0]), "n_holes": int(out.n_holes.iloc[0]),
            "area_m2": float(out.area_m2.iloc[0]), "report": rep, "worker_cpu": cpu,
            "worker_peak_mb": sorted(round(v / 1e6) for v in peak.values()),
            "stream": _stream_summary(stream), "when": time.strftime("%Y-%m-%d %H:%M"),
            "commit": _commit()}


def _commit():
    """The soid_geo commit measured (short hash; None outside a git checkout)."""
    import subprocess

    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, cwd=Path(__file__).parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def ratio(n, data, workers, repeat, memory):
    """Best of ``repeat`` for the accessor and for dask on ``workers`` workers; the ratio."""
    import shapely

    path = Path(data) / f"points_{n:.0e}.parquet"
    cluster, client = _cluster(workers, memory)
    with cluster, client:
        client.run(lambda: __import__("soid_geo.dask.layer"))  # imports off the clock
        best_d = best_a = None
        loads = []
        for _ in range(repeat):
            loads.append(_load())
            got = _dask_run(client, path)
            if best_d is None or got[1] < best_d[1]:
                best_d = got
            loads.append(_load())
            ref, ta = _accessor_run(path)
            if best_a is None or ta < best_a:
                best_a = ta
    out = best_d[0]
    row = _row(*best_d, workers=workers, kind="ratio")
    row.update(single_machine_seconds=round(best_a, 2), ratio=round(best_d[1] / best_a, 3),
               load_before=loads, repeat=repeat)
    a, b = out.geometry.iloc[0], ref.geometry.iloc[0]
    row["symdiff_rel"] = float(shapely.symmetric_difference(a, b).area / b.area)
    _log(row, data)
    return row


def curve(n, data, workers, repeat, memory, counts):
    """Wall time and workers' CPU against the partition count (best of ``repeat`` each).

    One cluster for all counts; the accessor timed alongside (best of
    ``repeat``), so every row carries its own ratio.  ``0`` in ``counts``
    stands for the default rule (``npartitions=None``).
    """
    import shapely

    path = Path(data) / f"points_{n:.0e}.parquet"
    rows = []
    cluster, client = _cluster(workers, memory)
    with cluster, client:
        client.run(lambda: __import__("soid_geo.dask.layer"))
        best_a, ref = None, None
        for _ in range(repeat):
            ref, ta = _accessor_run(path)
            best_a = ta if best_a is None else min(best_a, ta)
        for count in counts:
            best, loads = None, []
            for _ in range(repeat):
                loads.append(_load())
                got = _dask_run(client, path, npartitions=count or None)
                if best is None or got[1] < best[1]:
                    best = got
            row = _row(*best, workers=workers, kind="curve")
            a, b = best[0].geometry.iloc[0], ref.geometry.iloc[0]
            row.update(asked_partitions=count or None, single_machine_seconds=round(best_a, 2),
                       ratio=round(best[1] / best_a, 3), load_before=loads, repeat=repeat,
                       symdiff_rel=float(shapely.symmetric_difference(a, b).area / b.area))
            _log(row, data)
            rows.append(row)
    return rows


def cpu(n, data):
    """CPU seconds of both paths in this one process, single-threaded: a load-proof measure.

    dask's synchronous scheduler runs every task here, ``SOID_GEO_THREADS=1``
    keeps the core's passes on one thread, and ``time.process_time`` counts
    only this process's CPU: other jobs on the machine slow it, they do not
    add to it.
    """
    import dask
    import geopandas as gpd
    import shapely

    import soid_geo.dask

    os.environ["SOID_GEO_THREADS"] = "1"
    path = Path(data) / f"points_{n:.0e}.parquet"
    with dask.config.set(scheduler="synchronous"):
        t = time.process_time()
        out = soid_geo.dask.outline(str(path), mu=1.0)
        td = time.process_time() - t
    t = time.process_time()
    ref = gpd.read_parquet(path).soid.outline(mu=1.0)
    ta = time.process_time() - t
    row = {"kind": "cpu", "n": int(ref.n_points.iloc[0]), "dask_cpu": round(td, 2),
           "accessor_cpu": round(ta, 2), "ratio": round(td / ta, 3),
           "symdiff_rel": float(shapely.symmetric_difference(
               out.geometry.iloc[0], ref.geometry.iloc[0]).area / ref.geometry.iloc[0].area),
           "load_before": _load(), "when": time.strftime("%Y-%m-%d %H:%M")}
    _log(row, data)
    return row


def run(n, data, workers, memory, progress, layer="points", spill=None):
    path = Path(data) / f"{layer}_{n:.0e}.parquet"
    rows = []
    for w in workers:
        cluster, client = _cluster(w, memory)
        with cluster, client:
            client.run(lambda: __import__("soid_geo.dask.layer"))
            load = _load()
            got = _dask_run(client, path, progress=progress, spill=spill)
        row = _row(*got, workers=w, kind="run")
        row.update(load_before=load, memory_limit=memory, spill=spill is not None,
                   data=path.name.replace(".parquet", ""))
        _log(row, data)
        rows.append(row)
    return rows


def _log(row, data):
    print(json.dumps({k: v for k, v in row.items() if k not in ("report", "stream")}),
          {k: row.get("report", {}).get(k) for k in ("worker_kept_mb", "waves", "stored_bytes")},
          flush=True)
    with open(Path(data) / "results.jsonl", "a") as f:
        f.write(json.dumps(row) + "\n")


def simulate(row, workers, bandwidth=1e9, split=False):
    """Wall time on ``workers`` workers from one run's per-task costs and bytes moved.

    Each step (a dask computation the client waits for) is a set of tasks:
    their measured compute seconds are scheduled longest first on the workers
    (greedy), the steps one after another; the bytes moved are sent at
    ``bandwidth`` per worker in parallel; the client's own work (what the run
    spent outside the workers) stays as measured.  Per-partition work is kept
    as measured: more workers than partitions leave workers idle.

    With ``split``, a step with fewer tasks than twice the workers has each
    task cut into that many pieces (``npartitions=`` raised so), each piece's
    time the task's share plus the halo the extra cuts add: the halo is
    measured (``halo_points`` / ``owned_points``) and grows with the square
    root of the number of pieces (a partition's perimeter over its area).
    """
    import heapq

    tasks = _tasks(row)
    measured = row["seconds"]
    busy = sum(sum(v) for v in tasks.values())
    w0 = row["workers"]
    rep = row.get("report", {})
    halo = rep.get("halo_points", 0) / max(rep.get("owned_points", 1), 1)
    # the client's part: what the measured run did not spend computing on the workers
    total_w0 = 0.0
    out = {}
    for w in [w0] + list(workers):
        span = 0.0
        for durs in tasks.values():
            cut = max(1, -(-2 * w // len(durs))) if split and w != w0 else 1
            if cut > 1:
                grow = (1.0 + halo * np.sqrt(cut)) / (1.0 + halo)
                durs = [d / cut * grow for d in durs for _ in range(cut)]
            heap = [0.0] * w
            for d in sorted(durs, reverse=True):
                heapq.heapreplace(heap, heap[0] + d)
            span += max(heap)
        span += row["stream"]["bytes_moved"] / (bandwidth * w)
        if w == w0:
            total_w0 = span
            continue
        out[w] = round(float(measured - total_w0 + span), 1)
    out["client_seconds"] = round(max(measured - total_w0, 0.0), 1)
    out["worker_busy_seconds"] = round(busy, 1)
    return out


def markdown(data, target):
    lines = [json.loads(x) for x in open(Path(data) / "results.jsonl") if x.strip()]
    ratios = [r for r in lines if r.get("kind") == "ratio"]
    runs = [r for r in lines if r.get("kind") == "run"]
    latest = {}
    for r in ratios:
        latest[r["n"]] = r
    big = {}
    for r in runs:
        big[(r["n"], r["workers"], bool(r.get("spill")), r.get("data", ""))] = r
    out = [SECTION, "",
           "`soid_geo.dask.outline(folder, mu=1.0)` on a GeoParquet folder (maximal Poisson-disk "
           "sample of a 100 km square with three holes, UTM metres, ~1M-row files; made by "
           "`python benchmarks/scale_dask.py make`), against one process with the accessor "
           "(`geopandas.read_parquet(folder).soid.outline(mu=1.0)`), both timed from the read "
           "to the returned frame, best of the runs given, the `distributed.LocalCluster` of "
           "single-threaded worker processes started before the clock.  Command: "
           "`make bench-dask` (`python benchmarks/scale_dask.py ratio ...`).  The machine (2 "
           "cores) was shared with other jobs: `load` is the load average before each run, "
           "and every figure here is as slow as that load made it.", "",
           "| points | workers | partitions | dask (s) | accessor (s) | ratio | same region | "
           "worker CPU (s) | worker peak (MB) | halo | repairs (rounds / points) | load |",
           "| ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | --- |"]
    for n, r in sorted(latest.items()):
        rep = r["report"]
        same = "yes" if r["symdiff_rel"] <= 1e-9 else f"no ({r['symdiff_rel']:.1e})"
        halo = rep.get("halo_points", 0) / max(rep.get("owned_points", r["n"]), 1)
        cpu = " + ".join(f"{c:.0f}" for c in r.get("worker_cpu", []))
        peak = " / ".join(str(p) for p in r.get("worker_peak_mb", []))
        out.append(f"| {n:,} | {r['workers']} | {rep.get('partitions', '')} | "
                   f"{r['seconds']:.1f} | {r['single_machine_seconds']:.1f} | "
                   f"**{r['ratio']:.2f}** | {same} | {cpu} | {peak} | {100 * halo:.1f}% | "
                   f"{rep.get('rounds', 0)} / {rep.get('added_points', 0):,} | "
                   f"{', '.join(str(x) for x in r['load_before'])} |")
    if big:
        out += ["", "The dask path alone, `python benchmarks/scale_dask.py run` (`--tiled`: "
                "tiles of the 1M sample written file by file by `... tiles`, `mtiles` every "
                "other one mirrored; `--spill DIR`: out of core, `spill_dir=`), each worker's "
                "resident memory (peak) and the bytes of results it held (`kept`, dask's "
                "`sizeof`, peak) sampled twice a second; `stored`: bytes the run wrote to its "
                "spill directory, per point:", "",
                "| points | data | workers | out of core | memory limit | seconds | µs / point | "
                "worker peak (MB) | kept (MB) | stored (B / point) | load |",
                "| ---: | --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
        for (n, w, spill, _), r in sorted(big.items()):
            peak = " / ".join(str(p) for p in r.get("worker_peak_mb", []))
            rep = r.get("report", {})
            kept = " / ".join(str(p) for p in rep.get("worker_kept_mb", [])) or "–"
            stored = f"{rep['stored_bytes'] / n:.0f}" if rep.get("stored_bytes") else "–"
            waves = f"yes ({rep.get('waves')} waves)" if spill else "no"
            # rows before the data was recorded: tiles, mirrored from 18:25 on
            tiles = "mtiles" if r.get("when", "") >= "2026-12-17 18:25" else "tiles"
            data = r.get("data") or (f"{tiles}_{n:.0e}" if n > 15e6 else f"points_{n:.0e}")
            out.append(f"| {n:,} | {data} | {w} | {waves} | "
                       f"{r.get('memory_limit')} | {r['seconds']:.1f} | "
                       f"{r['us_per_point']:.2f} | {peak} | {kept} | {stored} | "
                       f"{r['load_before']} |")
    phases = ["seconds_read", "seconds_frame", "seconds_spatial", "seconds_proofs",
              "seconds_mu", "seconds_output"]
    out += ["", "Where the dask run's time goes (seconds, same runs): reading the chunks' "
            "summaries, the working frame and offset, reading again and sorting along the "
            "Hilbert curve (with the partition summaries and the occupancy pyramid), the local "
            "triangulations with their proofs and repairs, the boundary at mu, the output frame.",
            "", "| points | workers | out of core | read | frame | spatial | proofs | mu | "
            "output |", "| ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in sorted(list(latest.values()) + list(big.values()), key=lambda r: r["n"]):
        rep = r["report"]
        out.append(f"| {r['n']:,} | {r['workers']} | {'yes' if r.get('spill') else 'no'} | "
                   + " | ".join(f"{rep.get(p, 0):.1f}" for p in phases) + " |")
    curves = {}
    for r in lines:
        # (curve rows before 23:28 on 2026-12-17 were taken before session 5's
        # changes to the rounds and repairs: left out)
        if r.get("kind") == "curve" and r["when"] >= "2026-12-17 23:28":
            curves[(r["n"], r["report"].get("partitions"))] = r
    if curves:
        out += ["", "Partitions against time (`python benchmarks/scale_dask.py curve --n N "
                "--partitions ...`: one cluster of 2 single-threaded workers, the accessor "
                "timed alongside, best of `repeat` runs each, the same region in every row; "
                "the load rose during some curves, so later rows ran on a busier machine):", "",
                "| points | partitions | points / partition | dask (s) | accessor (s) | ratio | "
                "worker CPU (s) | worker peak (MB) | halo | repairs (rounds / points) | "
                "repeat | load | when |",
                "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | "
                "--- | --- |"]
        for (n, k), r in sorted(curves.items()):
            rep = r["report"]
            halo = rep.get("halo_points", 0) / max(rep.get("owned_points", n), 1)
            cpu = " + ".join(f"{c:.1f}" for c in r.get("worker_cpu", []))
            peak = " / ".join(str(p) for p in r.get("worker_peak_mb", []))
            same = "" if r["symdiff_rel"] <= 1e-9 else f" (region differs: {r['symdiff_rel']:.1e})"
            out.append(f"| {n:,} | {k} | {n // max(k, 1):,} | {r['seconds']:.2f}{same} | "
                       f"{r['single_machine_seconds']:.2f} | {r['ratio']:.2f} | {cpu} | {peak} | "
                       f"{100 * halo:.1f}% | {rep.get('rounds', 0)} / "
                       f"{rep.get('added_points', 0):,} | {r.get('repeat', 1)} | "
                       f"{', '.join(str(x) for x in r['load_before'])} | {r['when'][11:]} |")
    cpus = {}
    for r in lines:
        if r.get("kind") == "cpu":
            cpus[r["n"]] = r
    if cpus:
        out += ["", "CPU seconds of both paths in one process (`python benchmarks/scale_dask.py "
                "cpu --n ...`: dask's synchronous scheduler, `SOID_GEO_THREADS=1`, "
                "`time.process_time`), the measure the load hardly changes (taken outside the "
                "bench lock: other jobs slow it, they do not add to it).  On 2 idle cores, 2 "
                "workers would take about half the dask figure; the accessor's threads take "
                "its wall time below its figure too.", "",
                "| points | dask (CPU s) | accessor (CPU s) | ratio | same region | load |",
                "| ---: | ---: | ---: | ---: | --- | ---: |"]
        for n, r in sorted(cpus.items()):
            same = "yes" if r["symdiff_rel"] <= 1e-9 else f"no ({r['symdiff_rel']:.1e})"
            out.append(f"| {n:,} | {r['dask_cpu']:.1f} | {r['accessor_cpu']:.1f} | "
                       f"**{r['ratio']:.2f}** | {same} | {r['load_before']} |")
    # (the first out-of-core runs' tasks were all named "on" / "stored": left out here)
    rows = [r for r in sorted(list(latest.values()) + list(big.values()), key=lambda r: r["n"])
            if r.get("stream", {}).get("tasks")
            and not {"on", "stored"} & set(r["stream"]["tasks"])]
    if rows:
        steps = list(breakdown(rows[0]))
        out += ["", "Where the workers' time goes (compute seconds summed over the workers, "
                "from dask's task stream of the same runs; `moving results` is the time "
                "workers spent fetching other workers' results: serialisation and the "
                "socket; the client's own time is the wall time the table above gives "
                "minus the workers' span):", "",
                "| step | " + " | ".join(f"{r['n']:,} ({r['workers']} w"
                                        + (", out of core)" if r.get("spill") else ")")
                                        for r in rows) + " |",
                "| --- | " + " | ".join("---:" for _ in rows) + " |"]
        got = [breakdown(r) for r in rows]
        for step in steps:
            out.append(f"| {step} | " + " | ".join(
                f"{g[step]:.1f} ({100 * g[step] / max(sum(g.values()), 1e-9):.0f} %)"
                for g in got) + " |")
    sims = [(r, simulate(r, [1, 8, 64])) for r in sorted(latest.values(), key=lambda r: r["n"])
            if r.get("stream", {}).get("tasks")]
    if sims:
        out += ["", "More workers, by simulation from the same runs (`simulate` in the script): "
                "each step's measured task times scheduled longest first on w workers, the "
                "steps one after another, the bytes the workers moved sent at 1 GB/s per "
                "worker, the client's own time as measured; the partitions as in the run, so "
                "workers beyond the partition count idle (a cluster run would use more, "
                "smaller partitions: `npartitions=`).", "",
                "| points | measured (2 workers) | 1 worker | 8 workers | 64 workers | "
                "client (s) | worker busy (s) | bytes moved |",
                "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
        for r, sim in sims:
            out.append(f"| {r['n']:,} | {r['seconds']:.1f} | {sim[1]} | {sim[8]} | {sim[64]} | "
                       f"{sim['client_seconds']} | {sim['worker_busy_seconds']} | "
                       f"{r['stream']['bytes_moved'] / 1e6:.0f} MB |")
        out += ["", "The same with the partitions cut finer where a step has fewer tasks than "
                "twice the workers (`simulate(..., split=True)`: each piece the task's share "
                "plus the halo the extra cuts add, growing with the square root of the pieces; "
                "the client's time still as measured, so it bounds the curve):", "",
                "| points | 8 workers | 64 workers |", "| ---: | ---: | ---: |"]
        for r, _ in sims:
            sim = simulate(r, [8, 64], split=True)
            out.append(f"| {r['n']:,} | {sim[8]} | {sim[64]} |")
    path = Path(target)
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    # hand-written notes between the markers survive a rewrite of the section
    if NOTES[0] in text and NOTES[1] in text:
        out += ["", text[text.index(NOTES[0]):text.index(NOTES[1]) + len(NOTES[1])]]
    section = "\n".join(out) + "\n"
    if SECTION in text:
        head, rest = text.split(SECTION, 1)
        nxt = rest.find("\n## ")
        tail = rest[nxt + 1:] if nxt >= 0 else ""
        text = head + section + ("\n" + tail if tail else "")
    else:
        text = text.rstrip("\n") + "\n\n" + section
    path.write_text(text)
    print(f"wrote {SECTION!r} in {path}")


def plot(data, out):
    """The partition curve as a figure: wall and workers' CPU against points a partition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [json.loads(x) for x in open(Path(data) / "results.jsonl") if x.strip()]
    curves = {}
    for r in rows:  # as markdown: the rows of session 5's code on
        if r.get("kind") == "curve" and r["when"] >= "2026-12-17 23:28":
            curves.setdefault(r["n"], {})[r["report"]["partitions"]] = r
    fig, axes = plt.subplots(1, len(curves), figsize=(5.2 * len(curves), 3.8), squeeze=False)
    for ax, (n, by) in zip(axes[0], sorted(curves.items())):
        ks = sorted(by)
        per = [n / k for k in ks]
        ax.plot(per, [by[k]["seconds"] for k in ks], "o-", label="dask, 2 workers (wall)")
        ax.plot(per, [sum(by[k]["worker_cpu"]) / 2 for k in ks], "s--",
                label="dask, CPU per worker")
        acc = min(by[k]["single_machine_seconds"] for k in ks)
        ax.axhline(acc, color="k", lw=1, label=f"accessor, one process ({acc:.1f} s)")
        ax.axhline(1.05 * acc, color="k", lw=1, ls=":", label="1.05 x accessor")
        for k in ks:
            ax.annotate(str(k), (n / k, by[k]["seconds"]), textcoords="offset points",
                        xytext=(0, 6), ha="center", fontsize=8)
        ax.set_xscale("log")
        ax.set_xlabel("points per partition (labels: partitions)")
        ax.set_ylabel("seconds")
        ax.set_ylim(0, None)
        ax.set_title(f"{n:,} points")
        ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=["make", "tiles", "seamless", "ratio", "cpu", "run",
                                     "curve", "markdown", "plot"])
    ap.add_argument("--n", type=float, nargs="+", default=[2e6])
    ap.add_argument("--data", default=os.path.join(os.environ.get("TMPDIR", "/tmp"),
                                                   "soid_scale"))
    ap.add_argument("--workers", type=int, nargs="+", default=[2])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--memory", default="8GiB", help="memory limit per worker")
    ap.add_argument("--progress", action="store_true", help="dask's progress bar")
    ap.add_argument("--tiled", action="store_true", help="run: the mtiles_<n> dataset (tiles)")
    ap.add_argument("--seamless", action="store_true",
                    help="run: the seamless_<n> dataset (periodic tiles, no seams)")
    ap.add_argument("--markdown", default=None, help="file whose section to rewrite")
    ap.add_argument("--spill", default=None, help="run: out of core, spill_dir= of the run")
    ap.add_argument("--plot", default="docs/img/dask_partition_curve.png",
                    help="plot: the figure to write")
    ap.add_argument("--partitions", type=int, nargs="+", default=[0],
                    help="curve: the npartitions= to try (0: the default rule)")
    a = ap.parse_args(argv)
    Path(a.data).mkdir(parents=True, exist_ok=True)
    if a.what == "make":
        for n in a.n:
            make(int(n), a.data)
    elif a.what == "tiles":
        for n in a.n:
            tiles(int(n), a.data)
    elif a.what == "seamless":
        for n in a.n:
            seamless(int(n), a.data)
    elif a.what == "ratio":
        for n in a.n:
            ratio(int(n), a.data, a.workers[0], a.repeat, a.memory)
    elif a.what == "curve":
        for n in a.n:
            curve(int(n), a.data, a.workers[0], a.repeat, a.memory, a.partitions)
    elif a.what == "cpu":
        for n in a.n:
            cpu(int(n), a.data)
    elif a.what == "run":
        for n in a.n:
            layer = "seamless" if a.seamless else "mtiles" if a.tiled else "points"
            run(int(n), a.data, a.workers, a.memory, a.progress, layer, a.spill)
    elif a.what == "plot":
        plot(a.data, a.plot)
    if a.markdown and a.what in ("ratio", "run", "curve", "markdown"):
        markdown(a.data, a.markdown)


if __name__ == "__main__":
    sys.exit(main())
