"""Regime 2, no ``by=``: one point set of any size, in spatial partitions.

The steps (each a dask computation; nothing but small summaries and the
boundary comes back to the client):

1. explode the geometries into points, each with a global id that follows
   the input order (partition number, then position), so "smallest id"
   means "first in the layer" everywhere, as the core's merging of
   duplicates does;
2. choose the working frame for the whole layer exactly as the accessor
   does (the stereographic centre from a sum of unit vectors), and the one
   global offset, the midpoint of the working bounding box, that the
   single-machine :class:`~soid_geo.Diagram` subtracts: every length and
   threshold is then computed from the same floats in every partition;
3. sort the points along a Hilbert curve (dask-geopandas'
   ``hilbert_distance``, dask's ``set_index``) into spatial partitions,
   whatever the input partitioning;
4. per partition: a spacing sample, the bounding box and the convex hull;
   on the client the fine grid; per partition its occupied cells; one task
   builds the occupancy pyramid every partition gets (:mod:`.grid`);
5. per partition: its region, its halo (the other partitions' points in its
   region), the local triangulation and its certificates; rounds of queries
   and repairs until every owned vertex is resolved (:mod:`.local`);
6. the patches: owned stars with thresholds; ``mu="auto"`` and the outlier
   policy are computed from them in a few rounds of small messages;
7. per mu, the boundary half-edges come to the client, which chains the
   rings once (:mod:`.rings`) and builds the accessor's row.
"""

import dataclasses
import logging
import math
import os
import time
from uuid import uuid4

import dask
import numpy as np
import pandas as pd
import pyproj

from ..core.arrays import column_bounds
from ..core.errors import CRSError, InvalidPointsError
from ..core.projection import conformal_proj_string_at
from ..geo.frames import check_mus, provenance_attrs
from . import store
from .common import capture, outline_params, rewarn, trim_workers
from .local import (
    AREA_SHIFT,
    Grid,
    Patch,
    PointIndex,
    State,
    answer_queries,
    area_keys,
    local_phase,
    make_patch,
    make_region,
    part_cells,
    part_summary,
    patch_area_buckets,
    patch_areas_in,
    patch_boundary,
    patch_part_counts,
    patch_uncovered_in,
    repair,
    select_halo,
)
from .rings import assemble

__all__ = ["outline_layer", "Settings"]

#: Points per spatial partition aimed at when ``npartitions`` is not given, in
#: memory: fewer, larger partitions triangulate fewer halo points and repair less
#: (2M: 3.8 % halo and 2,143 points fetched at 500 000 a partition, 8.5 % and
#: 6,147 at 250 000), and were as fast or faster at 2M and 10M (docs/scale.md).
POINTS_PER_PARTITION = 500_000
#: The same out of core, where the waves' partitions bound a worker's memory.
POINTS_PER_PARTITION_SPILL = 250_000
#: Fewest points a partition is given when a small layer is spread over many threads.
MIN_PARTITION_POINTS = 50_000
#: Fine grid cell side, in median nearest-neighbour distances.
CELL_FACTOR = 4.0
#: Halo width, in the partition's own median nearest-neighbour distances.
HALO_FACTOR = 8.0
#: Most repair rounds before giving up (each adds points; a guard, not a limit hit).
MAX_ROUNDS = 64

_GID_SHIFT = 40  # global id = input partition << 40 | position in it

log = logging.getLogger("soid_geo")

#: What the last whole-layer run did (partitions, halo points, repair rounds,
#: points fetched by repairs...): for benchmarks and curious users.
LAST_REPORT = {}
#: Points above which a one-layer mu="auto" (outlined on the client) is logged.
AUTO_ON_CLIENT_WARN = 2_000_000


class Settings:
    """Knobs of the spatial regime (module defaults; tests and benchmarks vary them)."""

    cell_factor = CELL_FACTOR
    halo_factor = HALO_FACTOR
    #: None: ``POINTS_PER_PARTITION`` in memory, ``POINTS_PER_PARTITION_SPILL`` out of core.
    points_per_partition = None
    #: Hilbert distances splitting the spatial partitions (None: quantiles, as
    #: dask's ``set_index`` picks them); an explicit list may leave some empty.
    divisions = None
    #: Show dask's progress bar on the long steps (set per run by ``progress=``).
    progress = False
    #: Out of core (set per run by ``spill_dir=``): the directory the spatial
    #: partitions, the shuffle's chunks and the patches are written to.
    spill_dir = None
    #: Partitions resolved at once when spilling (their states, and the
    #: answering indexes they use, live only during their wave); None: four
    #: per worker thread, at least 8.
    wave_partitions = None


def _nbytes(obj):
    """Bytes of the numpy arrays (and frames) an object holds, one level of containers deep."""
    from dask.sizeof import sizeof

    total = 0
    for v in vars(obj).values():
        if isinstance(v, (np.ndarray, pd.DataFrame, pd.Series)):
            total += sizeof(v)
        elif isinstance(v, (list, tuple)):
            total += sum(sizeof(x) for x in v if isinstance(x, np.ndarray))
        elif type(v).__name__ == "cKDTree":  # its copy of the points and their order
            total += v.data.nbytes + v.indices.nbytes
    return total


def _register_sizes():
    # dask measures a result with sys.getsizeof unless told: a patch of 40 MB of
    # arrays counted as a few hundred bytes, so workers' memory limits, spilling
    # and the dashboard never saw the states and patches
    from dask.sizeof import sizeof

    for cls in (State, Patch, PointIndex):
        sizeof.register(cls)(_nbytes)


#: What a stored patch's reference carries (the client reads these without the file).
PATCH_META = ("stats", "n_owned_points", "n_owned_vertices", "critical")

_register_sizes()  # every worker imports this module with its first task (_bucket, _extract)


def persist(*objs, label=None):
    """``dask.persist``, with dask's own progress bar on a long step when asked.

    On a ``distributed`` client the bar is :func:`distributed.progress` over
    the persisted futures; on dask's local schedulers it is
    :class:`dask.diagnostics.ProgressBar`.
    """
    if not (Settings.progress and label):
        return dask.persist(*objs)
    try:
        import distributed

        distributed.get_client()
    except (ImportError, ValueError):
        from dask.diagnostics import ProgressBar

        print(f"soid_geo.dask: {label}", flush=True)
        with ProgressBar():
            return dask.persist(*objs)
    out = dask.persist(*objs)
    print(f"soid_geo.dask: {label}", flush=True)
    distributed.progress(*out)
    print(flush=True)
    return out


# ---------------------------------------------------------------------------
# 1. points out of the input partitions


def _extract(part, geometry, index):
    import shapely

    from ..geo.frames import check_point_types
    from .common import as_geoframe

    gdf = as_geoframe(part, geometry, None)
    geoms = np.asarray(gdf.geometry.values, dtype=object)
    ids = check_point_types(geoms, gdf.index)
    has_z = bool(shapely.has_z(geoms).any()) if len(geoms) else False
    xy, row = shapely.get_coordinates(geoms, return_index=True)
    finite = np.isfinite(xy).all(axis=1)
    n_bad = int((~finite).sum())
    xy, row = xy[finite], row[finite]
    empty = np.ones(len(geoms), dtype=bool)
    empty[row] = False
    return _extract_xy(xy, row, index, has_z=has_z,
                       multi=bool((ids == 4).any()) if len(ids) else False,
                       n_skipped=int(empty.sum()), n_bad=n_bad)


#: Points of each input chunk sampled for the working frame and the spatial splitters.
SAMPLE = 1024


def _extract_xy(xy, row, index, *, has_z, multi, n_skipped, n_bad):
    """The points frame (gid, sx, sy) and the summary of one input chunk."""
    gid = (np.int64(index) << _GID_SHIFT) + np.arange(len(xy), dtype=np.int64)
    frame = pd.DataFrame({"gid": gid, "sx": xy[:, 0], "sy": xy[:, 1]})
    stats = {"n": len(xy), "n_skipped": n_skipped, "n_bad": n_bad, "has_z": has_z,
             "multi": multi}
    if len(xy):
        stats["min"], stats["max"] = column_bounds(xy)
        px, py = xy[:, 0], xy[:, 1]  # (by column, as column_bounds: several times faster)
        ext = np.array([px.argmin(), py.argmin(), px.argmax(), py.argmax()])
        step = np.linspace(0, len(xy) - 1, min(len(xy), SAMPLE)).astype(int)
        stats["sample"] = xy[np.unique(np.concatenate([ext, step]))]
        head = xy[:1 << 16]
        frac = np.flatnonzero((head != np.round(head)).any(axis=1))
        if len(frac) == 0:
            frac = np.flatnonzero((xy != np.round(xy)).any(axis=1))
        stats["nonint"] = xy[frac[:1]]
    return frame, stats


def _lonlat_sums(frame, source_crs):
    if len(frame) == 0:
        return np.zeros(3), 0.0, 0
    lonlat = _to_wgs84(frame, source_crs)
    v = _unit(lonlat)
    return v.sum(axis=0), float(np.abs(lonlat[:, 1]).max()), len(v)


def _to_wgs84(frame, source_crs):
    t = pyproj.Transformer.from_crs(source_crs, pyproj.CRS.from_epsg(4326), always_xy=True)
    x, y = t.transform(frame["sx"].to_numpy(), frame["sy"].to_numpy())
    out = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    if not np.all(np.isfinite(out)):
        bad = int((~np.isfinite(out).all(axis=1)).sum())
        raise CRSError(
            f"{bad} point(s) could not be transformed from {source_crs.name!r} to 'WGS 84': "
            "are they inside the CRS's area of use?")
    return out


def _unit(lonlat):
    lon = np.radians(lonlat[:, 0])
    lat = np.radians(lonlat[:, 1])
    c = np.cos(lat)
    return np.column_stack([c * np.cos(lon), c * np.sin(lon), np.sin(lat)])


def _max_angle(frame, source_crs, centre_vec):
    if len(frame) == 0:
        return 0.0
    v = _unit(_to_wgs84(frame, source_crs))
    return float(np.degrees(np.arccos(np.clip(v @ centre_vec, -1.0, 1.0))).max())


def _to_working(frame, working, keep_source):
    xy = working.transform(np.column_stack([frame["sx"].to_numpy(), frame["sy"].to_numpy()]))
    out = pd.DataFrame({"gid": frame["gid"].to_numpy(), "wx": xy[:, 0], "wy": xy[:, 1]})
    if keep_source:
        out["sx"] = frame["sx"].to_numpy()
        out["sy"] = frame["sy"].to_numpy()
    return out


def _bounds(frame):
    if len(frame) == 0:
        return None
    return (frame["wx"].min(), frame["wy"].min(), frame["wx"].max(), frame["wy"].max())


def _working_frame(stats, source_crs, crs, exts):
    """The accessor's working frame for the whole layer, from partition summaries."""
    from ..geo.crs import WorkingFrame, as_crs, working_frame

    override = as_crs(crs)
    sample = np.vstack([s["sample"] for s in stats if s["n"]]
                       + [s["nonint"] for s in stats if s["n"] and len(s["nonint"])])
    if override is not None or source_crs is None or not source_crs.is_geographic:
        # working_frame decides from the extremes and (for layers without a CRS) whether
        # some coordinate is fractional: the sample carries both
        frame, caught = capture(working_frame, sample, source_crs, crs)
        return frame, caught
    sums = dask.compute(*[dask.delayed(_lonlat_sums)(f, source_crs) for f in exts])
    total = sum(s[0] for s in sums)
    n = sum(s[2] for s in sums)
    if max(s[1] for s in sums) > 90.0:
        raise InvalidPointsError(
            "latitudes beyond +-90 degrees: are the coordinates lon/lat? "
            "If they are projected, give the layer its real CRS")
    m = total / n
    norm = np.linalg.norm(m)
    if norm < 1e-9:
        return None, []  # no centre of all points: the accessor's rule on the client
    m = m / norm
    clon = float(np.degrees(np.arctan2(m[1], m[0])))
    clat = float(np.degrees(np.arcsin(np.clip(m[2], -1.0, 1.0))))
    clon = (clon + 180.0) % 360.0 - 180.0
    c = _unit(np.array([[clon, clat]]))[0]
    spread = max(dask.compute(*[dask.delayed(_max_angle)(f, source_crs, c) for f in exts]))
    if spread > 90.0:
        # Over a hemisphere from the centre of all points: the accessor finds the
        # strays on the sphere (core.projection.sphere_strays, a k-th neighbour
        # rule over the whole layer), centres on the others and leaves out those
        # beyond (Diagram(leave_out=)), or raises its extent error.  Its rule runs
        # on the client, on the gathered points (None: the caller does that).
        return None, []
    proj = conformal_proj_string_at(clon, clat)  # the accessor's string for this centre
    return WorkingFrame("conformal", source_crs, pyproj.CRS.from_proj4(proj), proj), []


# ---------------------------------------------------------------------------
# the orchestration


def outline_layer(ddf, geometry, crs, mu, options, npartitions=None, progress=False,
                  carto=None, extra=None, spill_dir=None):
    """``gdf.soid.outline(mu, **options)`` for one huge point set (no ``by=``).

    ``ddf`` is a dask-geopandas collection or a :class:`.parquet.ParquetPoints`
    (a GeoParquet dataset read chunk by chunk, without shapely objects).
    ``spill_dir``: out of core, the partitions and patches in files there
    (:mod:`.store`; default ``Settings.spill_dir``).
    """
    spill_dir = spill_dir if spill_dir is not None else Settings.spill_dir
    spill = store.Store(os.fspath(spill_dir)) if spill_dir is not None else None
    try:
        return _outline_layer(ddf, geometry, crs, mu, options, npartitions, progress, carto,
                              extra, spill)
    finally:
        if spill is not None:
            spill.close()


def _outline_layer(ddf, geometry, crs, mu, options, npartitions, progress, carto, extra,
                   spill):
    global LAST_REPORT
    from .parquet import ParquetPoints, read_chunk

    # grow / smooth / ranges only ever reach here with mu="auto" (the caller
    # refuses them with a numeric mu): the client's accessor applies them.
    client_options = dict(options, **(carto or {}))

    Settings.progress = bool(progress)
    mus = check_mus(mu)
    clock = _Clock()
    source_crs = pyproj.CRS.from_user_input(crs) if crs is not None else None
    if isinstance(ddf, ParquetPoints):
        n_in = len(ddf.chunks)
        reads = [dask.delayed(read_chunk, pure=True)(ddf, i) for i in range(n_in)]
        if spill is None:
            # in memory the chunks' points (24 bytes a point) stay in the cluster until
            # the shuffle has them: the shuffle read and decoded every chunk again
            # (2M: 4 reads of 0.17-0.20 s for 2 chunks)
            reads = list(dask.persist(*reads))
        # only the summaries come back; out of core the shuffle reads the chunks
        # again (cheaper than keeping a copy of every point in the cluster)
        stats = dask.compute(*[dask.delayed(_get)(e, 1) for e in reads])
    else:
        n_in = ddf.npartitions
        reads = dask.persist(*[dask.delayed(_extract)(p, geometry, i)
                               for i, p in enumerate(ddf.to_delayed())])
        stats = dask.compute(*[dask.delayed(_get)(e, 1) for e in reads])
    frames = [dask.delayed(_get)(e, 0) for e in reads]
    ranges = None
    if (carto or {}).get("ranges") and not any(isinstance(m, str) for m in mus):
        # EOO / AOO of all the points from each chunk's hull vertices and cells
        # (the accessor's numbers exactly: geo.ranges.combine_pieces)
        ranges = dask.compute(*[dask.delayed(_range_piece)(f, crs, carto) for f in frames])
    n_points = sum(s["n"] for s in stats)
    n_skipped = sum(s["n_skipped"] for s in stats)
    notes = []
    if any(s["has_z"] for s in stats):
        notes.append("Z coordinates dropped: outlines are 2-D (x, y)")
    n_bad = sum(s["n_bad"] for s in stats)
    if n_bad:
        notes.append(f"{n_bad} point(s) with NaN/infinite coordinates skipped")
    if n_skipped:
        notes.append(f"{n_skipped} row(s) with a null or empty geometry skipped")
    if n_points < 3:
        return _on_client(ddf, mu, client_options)
    if any(isinstance(m, str) for m in mus):
        # mu="auto" chooses with a robust scale (core.robust: each point's 5th
        # neighbour, gross outliers against the layer's median, the whole
        # region's area along mu), not yet split over partitions: one layer is
        # then outlined on the client, exactly as the accessor outlines it.  A
        # numeric mu scales out.
        if n_points > AUTO_ON_CLIENT_WARN:
            log.warning("soid_geo.dask: mu='auto' on one layer of %d points runs on the "
                        "client (one process); give a numeric mu to spread it over the "
                        "cluster", n_points)
        LAST_REPORT = {"on_client": True, "n_points": n_points}
        return _on_client(ddf, mu, client_options)
    clock("seconds_read")

    working, caught = _working_frame(stats, source_crs, options["crs"], frames)
    rewarn(caught, stacklevel=4)
    if working is None:  # lon/lat over a hemisphere: strays, or the accessor's error
        if n_points > AUTO_ON_CLIENT_WARN:
            log.warning("soid_geo.dask: a lon/lat layer of %d points spreading over a "
                        "hemisphere is outlined on the client (one process): its strays "
                        "are found over the whole layer", n_points)
        LAST_REPORT = {"on_client": True, "n_points": n_points}
        return _on_client(ddf, mu, client_options)
    keep_source = working.kind in ("conformal", "override")
    full = [s for s in stats if s["n"]]
    sample = np.vstack([s["sample"] for s in full])
    weight = np.concatenate([np.full(len(s["sample"]), s["n"] / len(s["sample"])) for s in full])
    if working.kind in ("planar", "projected"):  # the source coordinates themselves
        wmin = np.min([s["min"] for s in full], axis=0)
        wmax = np.max([s["max"] for s in full], axis=0)
    else:
        got = dask.compute(*[dask.delayed(_working_bounds)(f, working) for f in frames])
        got = [g for g in got if g is not None]
        wmin = np.min([g[0] for g in got], axis=0)
        wmax = np.max([g[1] for g in got], axis=0)
        sample = working.transform(sample)
    offset = (wmin + wmax) / 2.0  # the Diagram's centring, bit for bit
    clock("seconds_frame")

    # 3. Hilbert-sorted spatial partitions: a sample sort of numpy buffers
    n_sp = npartitions or partition_count(n_points, n_in, _threads(), spill is not None)
    bounds = (*wmin, *wmax)
    splitters = _splitters(sample, weight, bounds, n_sp)
    n_sp = len(splitters) + 1
    if spill is None:
        pieces = [dask.delayed(_bucket, nout=n_sp)(f, working, keep_source, bounds, splitters)
                  for f in frames]
        parts = list(persist(*[dask.delayed(_gather)(*[p[k] for p in pieces])
                               for k in range(n_sp)], label="read and sort the points"))
        del pieces
    else:
        # out of core: each chunk sorted along the curve to a file, each partition
        # reads its slice of every chunk (memory: a chunk or a partition per task)
        chunks = dask.compute(*persist(*[
            dask.delayed(_bucket_to)(spill.path("chunk"), f, working, keep_source, bounds,
                                     splitters) for f in frames],
            label="read and sort the chunks"))
        parts = list(dask.compute(*persist(*[
            _stored(spill.path(f"part{k}"), _gather_from, k, *chunks)
            for k in range(n_sp)], label="spatial partitions")))
        for c in chunks:
            os.remove(c[0])
    del reads, frames  # only the spatial partitions stay (in memory or in the store)
    summaries = _each(part_summary, parts, tuple(offset))
    hull = _global_hull(summaries)
    if hull is None:  # collinear or (nearly) so: the core decides, on the client
        return _on_client(ddf, mu, client_options)
    grid, h = _grid(summaries, offset, float(options["snap"]))
    # the core's frame for its triangulations: unit, rounding scale, duplicate grid
    from ..core.diagram import DUPLICATE_TOLERANCE

    extent = float(max(np.abs(wmin - offset).max(), np.abs(wmax - offset).max())) or 1.0
    rounding = float(max(np.abs(wmin).max(), np.abs(wmax).max()))
    grid = dataclasses.replace(grid, norm=extent, rounding=max(1.0, rounding / extent),
                               dup_unit=0.0 if float(options["snap"]) > 0
                               else DUPLICATE_TOLERANCE * extent)
    clock("seconds_spatial")

    run = _Run(parts, summaries, grid, h, hull, rounding, spill)
    run.first_mu = float(mus[0])  # its boundary is asked of each patch as soon as it is made
    merge = run.snap_merge(float(options["snap"])) if float(options["snap"]) > 0 else None
    if merge is not None:  # the core's unit is taken over the points kept
        run.renorm(merge[0])
    full = run.patches(merge=merge)
    clock("seconds_proofs")

    # 6. per mu
    # (numeric mus only: "auto" was outlined on the client above)
    records = []
    n_distinct = None
    from ..core.geometry import flat_rings_area

    hull_area = flat_rings_area(np.arange(len(hull[1])), [len(hull[1])], hull[1])
    min_hole = float(options["min_hole"] or 0.0)
    min_part = float(options["min_part"] or 0.0)
    for mu_in in mus:
        early = run.early_boundary if float(mu_in) == run.first_mu else None
        records.append(_at_mu(full, float(mu_in), min_hole, min_part, n_points,
                              explode=bool(options["explode"]), early=early))
        records[-1]["mu_rule"] = "given"
        if records[-1]["rings"].n_parts:
            if n_distinct is None:
                n_distinct = sum(m["n_owned_vertices"] for m in run.meta)
            records[-1]["status"], warns = _status(
                records[-1], full, n_points, n_distinct, hull_area,
                early=run.early_buckets if float(mu_in) == run.first_mu else None)
            if warns:  # the accessor's warning for a region that is there but not sound
                log.warning("1 of 1 outline row(s) are not sound (see their status), first "
                            "the layer: %s", records[-1]["status"])
    critical = _critical(run.meta)
    clock("seconds_mu")
    out = _frame(records, mus, critical, n_points, n_skipped, crs, working, options)
    if ranges is not None:
        out = _with_ranges(out, ranges, crs, carto, options)
    clock("seconds_output")
    work = {"all": working.description}
    params = dict(outline_params(mu, None, **options), **(extra or {}))
    out.attrs = provenance_attrs("outline", params, crs, work, notes)
    LAST_REPORT = dict(run.report(), n_points=n_points, cell=grid.size,
                       occupied_cells=int(dask.compute(
                           dask.delayed(_attr)(run.occ, "n_cells"))[0]),
                       halo_cells=[int(v) for v in run.h], **clock.laps)
    log.info("soid_geo.dask run: %s", LAST_REPORT)
    return out


def _threads():
    """Task threads of the scheduler in use: a client's workers', else this host's cores."""
    if dask.config.get("scheduler", None) in ("sync", "synchronous", "single-threaded"):
        return 1
    try:
        import distributed

        return sum(w["nthreads"] for w in
                   distributed.get_client().scheduler_info()["workers"].values()) or 1
    except (ImportError, ValueError):
        return os.cpu_count() or 1


def partition_points(spill=False):
    """Points a spatial partition is aimed at (the setting, or the regime's default)."""
    if Settings.points_per_partition:
        return int(Settings.points_per_partition)
    return POINTS_PER_PARTITION_SPILL if spill else POINTS_PER_PARTITION


def partition_count(n_points, n_in, threads, spill=False):
    """Spatial partitions for a layer when ``npartitions`` is not given.

    The aim, ``Settings.points_per_partition`` points a partition (by default
    500 000 in memory, 250 000 out of core; at least the input's
    partitions), then, in memory, a multiple of the task
    threads: every step is one task per partition, so with 9 partitions on 2
    threads one worker did 5 tasks of each step and the other waited for it
    (the rounds and the patches wait for every partition).  Below the aim the
    count is lowered to the multiple (partitions a little larger); a layer of
    fewer partitions than threads is spread over all of them, down to
    ``MIN_PARTITION_POINTS`` a partition.  Out of core the aim alone counts
    (the waves bound what a worker holds).

    Examples
    --------
    >>> partition_count(2_000_753, 2, threads=2), partition_count(9_998_812, 10, threads=2)
    (4, 20)
    >>> partition_count(300_000, 1, threads=8), partition_count(2_000_753, 2, 2, spill=True)
    (6, 9)
    """
    aim = max(n_in, math.ceil(n_points / partition_points(spill)))
    if spill or threads <= 1:
        return aim
    if aim >= threads:
        return threads * (aim // threads)
    return max(aim, min(threads, n_points // MIN_PARTITION_POINTS))


class _Clock:
    def __init__(self):
        self.t = time.perf_counter()
        self.laps = {}

    def __call__(self, name):
        now = time.perf_counter()
        self.laps[name] = round(now - self.t, 3)
        self.t = now


def _range_piece(frame, crs, carto):
    from ..geo.ranges import range_piece

    if crs is None or not len(frame):
        return None
    return range_piece(frame[["sx", "sy"]].to_numpy(), crs, aoo_cell=carto["aoo_cell"],
                       aoo_grid=carto["aoo_grid"])


def _with_ranges(out, pieces, crs, carto, options):
    """The outline frame with the accessor's eoo_km2 / aoo_km2 columns (same on every row)."""
    from ..core import schema
    from ..geo.ranges import combine_pieces

    eoo = aoo = np.nan
    if crs is not None:
        eoo, aoo = combine_pieces([p for p in pieces if p is not None],
                                  aoo_cell=carto["aoo_cell"])
    out = out.assign(eoo_km2=float(eoo), aoo_km2=float(aoo))
    cols = [n for n, _ in schema.outline_columns(None, planar=crs is None,
                                                 explode=bool(options["explode"]), ranges=True)]
    return out[cols + [out.geometry.name]]


def _on_client(ddf, mu, options):
    """Tiny or degenerate layers: the accessor itself, on the gathered points."""
    from .common import as_geoframe
    from .parquet import ParquetPoints

    if isinstance(ddf, ParquetPoints):
        import geopandas as gpd

        gdf = pd.concat([gpd.read_parquet(f, columns=[ddf.column]) for f in ddf.files],
                        ignore_index=True)
        return gpd.GeoDataFrame(gdf, geometry=ddf.column, crs=ddf.crs).soid.outline(
            mu=mu, **options)
    part = ddf.compute()
    gdf = as_geoframe(part, part.geometry.name if hasattr(part, "geometry") else None, ddf.crs)
    return gdf.soid.outline(mu=mu, **options)


def _hilbert(x, y, bounds, level=16):
    """dask-geopandas' Hilbert distance of points, from their coordinates.

    The same numbers ``GeoSeries.hilbert_distance(total_bounds, level)`` gives
    for points (their envelope midpoints are themselves), without building
    millions of shapely points first.
    """
    from geopandas.tools.hilbert_curve import _continuous_to_discrete, _encode

    side = (2**level) - 1
    ix = _continuous_to_discrete(np.asarray(x, dtype=float), (bounds[0], bounds[2]), side)
    iy = _continuous_to_discrete(np.asarray(y, dtype=float), (bounds[1], bounds[3]), side)
    return np.asarray(_encode(level, ix, iy))


def _splitters(sample, weight, bounds, n_sp):
    """Hilbert distances cutting the layer into ``n_sp`` parts of about equal size.

    Weighted quantiles of the chunks' samples (each sample point stands for
    ``n / len(sample)`` points of its chunk); ``Settings.divisions`` overrides
    them (dask's ``set_index`` convention: partition i holds d_i <= h < d_i+1).
    """
    if Settings.divisions is not None:
        return np.asarray(Settings.divisions[1:-1], dtype=np.int64)
    hd = _hilbert(sample[:, 0], sample[:, 1], bounds).astype(np.int64)
    order = np.argsort(hd, kind="stable")
    hd, cum = hd[order], np.cumsum(weight[order])
    want = cum[-1] * np.arange(1, n_sp) / n_sp
    cut = hd[np.minimum(np.searchsorted(cum, want), len(hd) - 1)]
    return np.unique(cut[cut > hd[0]])


def _working_bounds(frame, working):
    if len(frame) == 0:
        return None
    xy = working.transform(np.column_stack([frame["sx"].to_numpy(), frame["sy"].to_numpy()]))
    return column_bounds(xy)


def _sorted_chunk(frame, working, keep_source, bounds, splitters):
    """One input chunk in working coordinates, sorted along the curve; its cuts."""
    w = _to_working(frame, working, keep_source)
    hd = _hilbert(w["wx"].to_numpy(), w["wy"].to_numpy(), bounds).astype(np.int64)
    order = np.argsort(hd, kind="stable")
    hd = hd[order]
    w = w.take(order).reset_index(drop=True)
    w["hd"] = hd
    return w, [0, *np.searchsorted(hd, splitters, side="left"), len(hd)]


def _bucket(frame, working, keep_source, bounds, splitters):
    """One input chunk sorted along the curve, cut at the splitters."""
    w, cuts = _sorted_chunk(frame, working, keep_source, bounds, splitters)
    return tuple(w.iloc[a:b] for a, b in zip(cuts[:-1], cuts[1:]))


def _bucket_to(path, frame, working, keep_source, bounds, splitters):
    """:func:`_bucket` out of core: the sorted chunk to a file, its cuts back."""
    return store.put_chunk(path, *_sorted_chunk(frame, working, keep_source, bounds,
                                                splitters))


def _gather_from(k, *pieces):
    """:func:`_gather` of partition ``k``'s slices of chunks written by :func:`_bucket_to`.

    Only the chunks with rows in the partition are opened: a chunk that is
    compact in space has none in most partitions, and opening every chunk for
    every partition (45,000 slices at 100M points) grew as their product.
    """
    full = [p for p in pieces if p[1][k + 1] > p[1][k]] or list(pieces[:1])
    return _gather(*[store.chunk_slice(p, k) for p in full])


def _gather(*pieces):
    """A spatial partition from its pieces of every chunk, in Hilbert order."""
    pieces = [p for p in pieces if len(p)] or list(pieces[:1])
    frame = pd.concat(pieces, ignore_index=True) if len(pieces) > 1 else pieces[0]
    order = np.argsort(frame["hd"].to_numpy(), kind="stable")
    return frame.take(order).drop(columns="hd").reset_index(drop=True)


def _global_hull(summaries):
    from scipy.spatial import ConvexHull, QhullError

    gid = np.concatenate([s["hull_gid"] for s in summaries])
    xy = np.vstack([s["hull_xy"] for s in summaries if len(s["hull_xy"])])
    uniq = np.unique(xy, axis=0)
    if len(uniq) < 3:
        return None
    try:
        hull = ConvexHull(xy)
    except QhullError:
        return None
    ext = np.ptp(xy, axis=0).max()
    if hull.volume <= 1e-10 * ext * ext:
        return None
    v = hull.vertices
    return gid[v], xy[v]


def _grid(summaries, offset, snap):
    spacing = np.concatenate([s["spacing"] for s in summaries])
    spacing = spacing[spacing > 0]
    boxes = np.array([s["bbox"] for s in summaries if s["bbox"] is not None])
    lo = boxes[:, :2].min(axis=0)
    hi = boxes[:, 2:].max(axis=0)
    extent = float(np.max(hi - lo))
    d = float(np.median(spacing)) if len(spacing) else extent / 1000.0
    size = max(Settings.cell_factor * d, extent * 1e-7, 1e-300)
    nx = int(np.floor((hi[0] - lo[0]) / size)) + 1
    ny = int(np.floor((hi[1] - lo[1]) / size)) + 1
    grid = Grid(offset=tuple(float(v) for v in offset), origin=(float(lo[0]), float(lo[1])),
                size=size, nx=nx, ny=ny)
    h = []
    for s in summaries:
        sp = s["spacing"][s["spacing"] > 0]
        dk = float(np.median(sp)) if len(sp) else d
        width = max(Settings.halo_factor * dk, snap)
        h.append(int(min(max(math.ceil(width / size), 1), 64)))
    return grid, h


def _cell_box(summary, grid, h):
    if summary["bbox"] is None:
        return None
    x0, y0, x1, y1 = summary["bbox"]
    ix0, iy0 = grid.cells(np.array([[x0, y0]]))
    ix1, iy1 = grid.cells(np.array([[x1, y1]]))
    return (int(ix0[0]) - h, int(iy0[0]) - h, int(ix1[0]) + h, int(iy1[0]) + h)


def _meets(a, b):
    return a is not None and b is not None and not (
        a[2] < b[0] or b[2] < a[0] or a[3] < b[1] or b[3] < a[1])


def _get(obj, key):
    return obj[key]


def _on(fn, obj, *args):
    """The task ``fn(obj, *args)``, ``obj`` a partition or patch, stored or not.

    Its key is named after ``fn`` (not ``on``), for dask's dashboard and task stream.
    """
    return dask.delayed(store.on)(fn, obj, *args, dask_key_name=f"{fn.__name__}-{uuid4().hex}")


def _stored(path, fn, *args, meta=None):
    """The task ``store.stored(path, fn, *args)``, its key named after ``fn``."""
    return dask.delayed(store.stored)(path, fn, *args, meta=meta,
                                      dask_key_name=f"{fn.__name__}-{uuid4().hex}")


def _once(value):
    """A large argument of many tasks as one node of the graph.

    Sent once per worker, not once per task: the parts' polygons of a big layer
    are the size of its boundary.
    """
    return dask.delayed(value, traverse=False)


def _each(fn, objs, *args):
    """``fn(obj, *args)`` for every partition or patch (stored or not), computed."""
    return dask.compute(*[_on(fn, p, *args) for p in objs])


def _patch_meta(p):
    """What a stored patch's reference carries (``PATCH_META``), for one in memory."""
    return {m: getattr(p, m) for m in PATCH_META}


def _attr(obj, name):
    if isinstance(obj, store.Stored) and name in obj.meta:
        return obj.meta[name]
    return getattr(obj, name)


def _state_info(st):
    qs = st.queries
    return {"degenerate": st.degenerate, "queries": qs, "x_gid": getattr(st, "x_gid", None),
            "stats": st.stats, "n_owned": st.n_owned}


def _build_occupancy(grid, *cells):
    from .grid import Occupancy

    ix = np.concatenate([c[0] for c in cells]) if cells else np.zeros(0, np.int64)
    iy = np.concatenate([c[1] for c in cells]) if cells else np.zeros(0, np.int64)
    return Occupancy(grid.origin, grid.size, ix, iy)


class _Run:
    """The spatial partitions, their grid, and the rounds that prove their stars."""

    def __init__(self, parts, summaries, grid, h, hull, rounding, spill=None):
        self.rounding = rounding
        self.parts = parts
        self.spill = spill
        self.summaries = summaries
        self.grid = grid
        self.h = list(h)
        self.hull = hull
        self.n = len(parts)
        self.cells = [self.on(part_cells, j, grid) for j in range(self.n)]
        self.occ = dask.persist(dask.delayed(_build_occupancy)(grid, *self.cells))[0]
        self.boxes = [_cell_box(s, grid, 0) for s in summaries]
        self.regions = [None] * self.n
        self.index = [None] * self.n
        self.log = {"partitions": self.n, "rounds": 0, "repaired_partitions": 0, "grown": 0}
        self.first_mu = None
        # futures of what the client reads of each patch, asked as each is made (in memory)
        self.early_meta, self.early_boundary, self.early_buckets = {}, {}, {}
        self._asked = set()  # the partitions that answered in the current wave

    def on(self, fn, j, *args):
        """A task ``fn(partition j, *args)``.

        Out of core, the task reads the partition's file itself: a read where the
        task runs rather than a frame sent from the worker that loaded it.
        """
        return _on(fn, self.parts[j], *args)

    def _region(self, k):
        if self.regions[k] is None:
            self.regions[k] = dask.persist(
                dask.delayed(make_region)(self.cells[k], self.grid, self.h[k]))[0]
        return self.regions[k]

    def renorm(self, exclude):
        """The core's unit over the points left after ``exclude`` (merged away, outliers)."""
        got = _each(_max_abs, self.parts, self.grid, exclude)
        norm = float(max(got)) or 1.0
        self.grid = dataclasses.replace(self.grid, norm=norm,
                                        rounding=max(1.0, self.rounding / norm))

    def _index(self, j):
        if self.index[j] is None:
            self.log["index_builds"] = self.log.get("index_builds", 0) + 1
            self.index[j] = dask.persist(self.on(PointIndex, j, self.grid))[0]
        self._asked.add(j)
        return self.index[j]

    def _neighbours(self, k):
        box = _cell_box(self.summaries[k], self.grid, self.h[k])
        return [j for j in range(self.n) if j != k and _meets(box, self.boxes[j])]

    def _local(self, k, merge):
        region = self._region(k)
        halos = [self.on(select_halo, j, region, self.grid, j)
                 for j in self._neighbours(k)]
        return self.on(local_phase, k, halos, k, self.h[k], region, self.occ,
                   self.hull, self.grid, merge)

    def snap_merge(self, snap):
        """``snap=``: the core's merging (components of pairs within ``snap``), globally."""
        tasks = []
        for k in range(self.n):
            region = self._region(k)
            halos = [self.on(select_halo, j, region, self.grid, j)
                     for j in self._neighbours(k)]
            tasks.append(self.on(_snap_pairs, k, halos, k, self.grid, snap))
        pairs = [p for p in dask.compute(*tasks) if len(p)]
        if not pairs:
            return None
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        pairs = np.vstack(pairs)
        ids, inv = np.unique(pairs, return_inverse=True)
        inv = inv.reshape(-1, 2)
        g = coo_matrix((np.ones(len(inv), np.int8), (inv[:, 0], inv[:, 1])), (len(ids),) * 2)
        _, comp = connected_components(g, directed=False)
        rep = np.full(comp.max() + 1, np.iinfo(np.int64).max, dtype=np.int64)
        np.minimum.at(rep, comp, ids)
        size = np.bincount(comp)
        drop = np.sort(ids[ids != rep[comp]])
        order = np.argsort(rep)
        return drop, rep[order], (size - 1)[order]

    def _wave(self):
        """Partitions resolved at once: all in memory; out of core a bounded wave."""
        if self.spill is None:
            return self.n
        if Settings.wave_partitions:
            return int(Settings.wave_partitions)
        return max(8, 4 * _threads())

    def patches(self, merge):
        """Resolve every partition (rounds of queries) and return persisted patches.

        Out of core, the partitions go in waves along the curve: a wave's states
        and the answering indexes it used are let go before the next wave, and
        each patch is written to the store as it is made.  A partition's proofs
        read only its own state and the other partitions' points (never their
        states), so the waves change when work is done, not what is proved.
        """
        t0 = time.perf_counter()
        laps = dict.fromkeys(("local", "rounds", "patches"), 0.0)
        size = self._wave()
        waves = [list(range(w, min(w + size, self.n))) for w in range(0, self.n, size)]
        self.log["waves"] = len(waves)
        patches = []
        for i, wave in enumerate(waves):
            tag = f" (wave {i + 1} of {len(waves)})" if len(waves) > 1 else ""
            self._asked = set()
            patches += self._resolve(wave, merge, tag, laps)
            self.log["wave_answerers"] = self.log.get("wave_answerers", 0) + len(self._asked)
            if self.spill is not None:
                # the answering indexes the next wave's partitions are likely to ask
                # (their neighbours') stay, the others go: the waves follow the curve,
                # so consecutive waves share most answerers (rebuilt every wave, they
                # were 836 kd-tree builds at 50M for 201 partitions)
                nxt = waves[i + 1] if i + 1 < len(waves) else []
                near = set(nxt).union(*(self._neighbours(k) for k in nxt))
                self.index = [ix if j in near else None for j, ix in enumerate(self.index)]
                for k in wave:
                    self.regions[k] = None
                trim_workers()
        # the answering indexes are done with: freed before the first mu
        self.index = [None] * self.n
        # what the client reads of every patch, mu or not (counts, the critical mu):
        # one round trip here, not one per question later (a stored patch's
        # reference carries it already)
        if self.spill is None and len(self.early_meta) == len(patches):
            from distributed import wait

            wait(list(self.early_meta.values()))
            self.meta = [self.early_meta[k].result() for k in range(len(patches))]
        elif self.spill is None:
            self.meta = list(dask.compute(*[dask.delayed(_patch_meta)(p) for p in patches]))
        else:
            self.meta = [dict(p.meta) for p in patches]
        stats = [m["stats"] for m in self.meta]
        for key, name in (("n_halo", "halo_points"), ("n_added", "added_points"),
                          ("suspect_faces", "suspect_faces"), ("bad_hull", "bad_hull"),
                          ("nn_queries", "nn_queries"), ("windows", "windows"),
                          ("window_points", "window_points")):
            self.log[name] = sum(st.get(key, 0) for st in stats)
        self.log["owned_points"] = sum(m["n_owned_points"] for m in self.meta)
        self.log["seconds_local"] = round(laps["local"], 3)
        self.log["seconds_rounds"] = round(laps["local"] + laps["rounds"], 3)
        self.log["seconds_patches"] = round(time.perf_counter() - t0, 3)
        if self.spill is not None:
            self.log["stored_bytes"] = int(sum(p.nbytes for p in patches)
                                           + sum(p.nbytes for p in self.parts))
        return patches

    def _resolve(self, wave, merge, tag, laps):
        """The patches of the partitions ``wave`` (proved to the end, then let go)."""
        t0 = time.perf_counter()
        states = dict(zip(wave, persist(*[self._local(k, merge) for k in wave],
                                        label=f"triangulate {len(wave)} partitions{tag}")))
        if self.spill is None and self.n > 1:
            # the answering indexes are of points only: built behind the local
            # phases (lower priority), in the time a worker would wait for the
            # last of them, not after them in round 1
            with dask.annotate(priority=-1):
                for j in range(self.n):
                    self._index(j)
            client = _client()
            if client is not None:
                made, t0 = self._rounds_async(client, states, merge, laps, t0)
                return self._patches_of(made, tag, laps, t0, ready=True)
        rounds = 0
        for _ in range(MAX_ROUNDS):
            info = dict(zip(states, dask.compute(*[dask.delayed(_state_info)(s)
                                                   for s in states.values()])))
            now = time.perf_counter()
            laps["rounds" if rounds else "local"] += now - t0
            t0 = now
            grow = [k for k, i in info.items() if i["degenerate"]]
            asking = {k: i for k, i in info.items() if i["queries"] and not i["degenerate"]}
            if not grow and not asking:
                break
            rounds += 1
            for k in grow:  # too few or collinear points around: a wider region
                self.log["grown"] += 1
                self.h[k] = self.h[k] * 2 + 1
                self.regions[k] = None
                states[k] = self._local(k, merge)
            if asking:
                self._count_round(rounds, list(asking.values()))
                states = self._round(states, asking)
            states = dict(zip(states, dask.persist(*states.values())))
        else:  # pragma: no cover - each round adds points, so this is a guard
            raise RuntimeError("soid_geo.dask: the halo repairs did not settle; please report")
        self.log["rounds"] = max(self.log["rounds"], rounds)
        return self._patches_of(states, tag, laps, t0)

    def _rounds_async(self, client, states, merge, laps, t0):
        """The rounds without a barrier: each partition's next round as soon as its last is in.

        A partition's queries are answered from the other partitions' *points*
        (their indexes), never their states, so it need not wait for the others'
        rounds: the same queries, answers and repairs as round by round (the
        answers per asker are what an answering task sends each asker), in an
        order the cluster chooses.  Distributed only (futures as they complete).
        A resolved partition's patch is made at once, below the rounds' tasks in
        priority: it fills the workers' waits for the last rounds (at 2M a
        worker with 5 of 8 patches left to make ran 0.6 s after the other was done).
        Returns the persisted patches (in the order of ``states``).
        """
        from distributed import as_completed

        self.log["rounds_without_barrier"] = True
        owner = {}
        rounds = dict.fromkeys(states, 0)
        waiting = set(states)

        def ask(k):
            fut = client.compute(dask.delayed(_state_info)(states[k]))
            owner[fut.key] = k
            return fut

        made = {}
        done = as_completed([ask(k) for k in states], with_results=True)
        for fut, info in done:
            k = owner.pop(fut.key)
            if k in waiting:  # every partition's local phase is in: the rounds' share starts
                waiting.discard(k)
                if not waiting:
                    now = time.perf_counter()
                    laps["local"] += now - t0
                    t0 = now
            if not info["degenerate"] and not info["queries"]:
                with dask.annotate(priority=-2):
                    made[k] = dask.persist(dask.delayed(make_patch)(states[k]))[0]
                    # what the client reads of every patch, and its first mu's boundary
                    self.early_meta[k] = client.compute(dask.delayed(_patch_meta)(made[k]))
                    if self.first_mu is not None:
                        self.early_boundary[k] = client.compute(
                            _on(patch_boundary, made[k], self.first_mu))
                with dask.annotate(priority=-3):
                    if self.first_mu is not None:
                        # what the status asks of a region near its hull: asked before
                        # the client knows (a worker would wait for the rings' area;
                        # unread otherwise, made in the rounds' idle time)
                        self.early_buckets[k] = client.compute(
                            _on(patch_area_buckets, made[k], self.first_mu))
                states[k] = None  # the state goes once its patch is made
                continue
            rounds[k] += 1
            if rounds[k] > MAX_ROUNDS:  # pragma: no cover - each round adds points
                raise RuntimeError("soid_geo.dask: the halo repairs did not settle; please report")
            if info["degenerate"]:  # too few or collinear points around: a wider region
                self.log["grown"] += 1
                self.h[k] = self.h[k] * 2 + 1
                self.regions[k] = None
                states[k] = dask.persist(self._local(k, merge))[0]
            else:
                self._count_round(rounds[k], [info])
                states[k] = dask.persist(self._repair_one(states[k], k, info))[0]
            done.add(ask(k))
        now = time.perf_counter()
        laps["rounds"] += now - t0
        self.log["rounds"] = max([self.log["rounds"], *rounds.values()])
        return {k: made[k] for k in states}, now

    def _count_round(self, r, infos):
        """The per-round log: partitions asking, their disk / hull-edge / radius queries."""
        self.log["repaired_partitions"] += len(infos)
        q = [len(infos)] + [sum(len(i["queries"].get(t, {}).get(f, ())) for i in infos)
                            for t, f in (("disk", "rad"), ("half", "a_gid"), ("nn", "gid"))]
        got = self.log.setdefault("round_queries", [])
        while len(got) < r:
            got.append([0, 0, 0, 0])
        got[r - 1] = [a + b for a, b in zip(got[r - 1], q)]

    def _repair_one(self, state, k, info):
        """Partition ``k``'s repair: its queries routed, answered, applied (one asker)."""
        q = dict(info["queries"])
        q["x_gid"] = info["x_gid"] if info["x_gid"] is not None else np.zeros(0, np.int64)
        region = self._region(k)
        got = []
        for j in range(self.n):
            if j == k or self.boxes[j] is None:
                continue
            sub = _route(q, self.boxes[j], self.grid)
            if sub is not None:
                ans = dask.delayed(answer_queries)(self._index(j), self.grid, {k: sub},
                                                   {k: region})
                got.append((j, dask.delayed(_get)(ans, k)))
        self.log["answer_pairs"] = self.log.get("answer_pairs", 0) + len(got)
        home_of = {j: j for j in range(self.n)}
        return dask.delayed(_repair)(state, got, region, self.occ, self.hull, self.grid,
                                     home_of)

    def _patches_of(self, states, tag, laps, t0, ready=False):
        """The wave's proved patches (the states let go as soon as they are made).

        ``ready``: ``states`` are the patches already (persisted as the rounds ended).
        """
        # the answering indexes (a kd-tree and cells per partition) are done with:
        # let the cluster free them before the patches are made, not after the last mu
        if ready:
            self.index = [None] * self.n
            made = list(states.values())
        elif self.spill is None:
            self.index = [None] * self.n
            made = [dask.delayed(make_patch)(s) for s in states.values()]
        else:
            made = [_stored(self.spill.path(f"patch{k}"), make_patch, s,
                            meta=PATCH_META)
                    for k, s in states.items()]
        patches = persist(*made, label=f"owned stars and thresholds{tag}")
        _wait(patches)
        del states  # the rounds' states go as soon as the patches are made
        if self.spill is not None:  # the references only (a path and a few numbers)
            patches = dask.compute(*patches)
        laps["patches"] += time.perf_counter() - t0
        return list(patches)

    def _round(self, states, asking):
        routes = {j: {} for j in range(self.n)}
        for k, i in asking.items():
            q = dict(i["queries"])
            q["x_gid"] = i["x_gid"] if i["x_gid"] is not None else np.zeros(0, np.int64)
            for j in range(self.n):
                if j == k or self.boxes[j] is None:
                    continue
                sub = _route(q, self.boxes[j], self.grid)
                if sub is not None:
                    routes[j][k] = sub
        self.log["answer_pairs"] = self.log.get("answer_pairs", 0) + sum(
            len(qs) for qs in routes.values())
        answers = {}
        for j, qs in routes.items():
            if qs:
                regions = {k: self._region(k) for k in qs}
                answers[j] = dask.delayed(answer_queries)(self._index(j), self.grid, qs,
                                                          regions)
        home_of = {j: j for j in range(self.n)}
        for k in asking:
            got = [(j, dask.delayed(_get)(answers[j], k)) for j in answers if k in routes[j]]
            states[k] = dask.delayed(_repair)(states[k], got, self._region(k), self.occ,
                                              self.hull, self.grid, home_of)
        return states

    def report(self):
        """What the run did: rounds, repairs, halo sizes (for benchmarks and docs)."""
        return dict(self.log)


def _client():
    """The distributed client in use, or None (dask's local schedulers)."""
    if dask.config.get("scheduler", None) in ("sync", "synchronous", "single-threaded",
                                               "threads", "threading", "processes"):
        return None
    try:
        import distributed

        return distributed.get_client()
    except (ImportError, ValueError):
        return None


def _wait(objs):
    """Block until persisted objects are computed (on a distributed client)."""
    try:
        import distributed
    except ImportError:  # local schedulers only: persist has computed them
        return
    futures = distributed.futures_of(list(objs))
    if futures:
        distributed.wait(futures)


def _max_abs(frame, grid, exclude):
    if len(frame) == 0:
        return 0.0
    xy = grid.xy(frame)
    if exclude is not None and len(exclude):
        gid = frame["gid"].to_numpy(dtype=np.int64)
        pos = np.minimum(np.searchsorted(exclude, gid), len(exclude) - 1)
        xy = xy[exclude[pos] != gid]
    return float(np.abs(xy).max()) if len(xy) else 0.0


def _repair(st, got, region, occ, hull, grid, home_of):
    return repair(st, got, region, occ, hull, grid, home_of)


def _route(q, box, grid):
    """The part of a partition's queries that partition ``box`` can answer (None: none).

    ``box``: the answering partition's cell box (every one of its points is in
    it).  A disk or nearest-neighbour query whose cell range (one cell of margin
    each side) misses the box has no answer there; a half-plane query (the
    points strictly right of a hull edge) none where the box, grown by a cell,
    lies on the edge's closed left side.  Dropping these is exact: the answers
    of the other partitions are the ones the proofs read.  (Before, one
    hull-edge query sent all of a partition's queries to every partition.)
    """
    s, (ox, oy) = grid.size, grid.origin
    bx0, by0, bx1, by1 = box
    out = {"x_gid": q["x_gid"]}

    def meets(cx, cy, rad):
        with np.errstate(invalid="ignore"):
            ok = ((np.floor((cx + rad - ox) / s) + 1 >= bx0)
                  & (np.floor((cx - rad - ox) / s) - 1 <= bx1)
                  & (np.floor((cy + rad - oy) / s) + 1 >= by0)
                  & (np.floor((cy - rad - oy) / s) - 1 <= by1))
        return ok | ~np.isfinite(rad)

    if "disk" in q:
        d = q["disk"]
        sel = np.flatnonzero(meets(d["cx"], d["cy"], d["rad"]))
        if len(sel):
            out["disk"] = {k: v[sel] for k, v in d.items()}
    if "nn" in q:
        n = q["nn"]
        sel = np.flatnonzero(meets(n["xy"][:, 0], n["xy"][:, 1], n["rad"]))
        if len(sel):
            out["nn"] = {k: v[sel] for k, v in n.items()}
    if "half" in q:
        hq = q["half"]
        a, b = hq["a"], hq["b"]
        ex, ey = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
        right = np.zeros(len(a), dtype=bool)
        for cx in (ox + (bx0 - 1) * s, ox + (bx1 + 2) * s):
            for cy in (oy + (by0 - 1) * s, oy + (by1 + 2) * s):
                right |= ex * (cy - a[:, 1]) - ey * (cx - a[:, 0]) < 0
        sel = np.flatnonzero(right)
        if len(sel):
            out["half"] = {k: v[sel] for k, v in hq.items()}
    return out if len(out) > 1 else None


def _snap_pairs(own, halos, k, grid, snap):
    from scipy.spatial import cKDTree

    frames = [own.assign(home=np.int64(k))] + [h for h in halos if len(h)]
    pts = pd.concat(frames, ignore_index=True)
    if len(pts) < 2:
        return np.zeros((0, 2), np.int64)
    xy = grid.xy(pts)
    gid = pts["gid"].to_numpy(dtype=np.int64)
    home = pts["home"].to_numpy()
    pairs = cKDTree(xy).query_pairs(snap, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2), np.int64)
    g = gid[pairs]
    # each pair once: by the home of its smaller id
    low = np.where(g[:, 0] < g[:, 1], pairs[:, 0], pairs[:, 1])
    return g[home[low] == k]


def _critical(metas):
    vals = [m["critical"] for m in metas if np.isfinite(m["critical"])]
    return float(max(vals)) if vals else float("nan")


def _at_mu(patches, mu, min_hole, min_part, n_points, explode=False, early=None):
    if early and len(early) == len(patches):  # asked as the patches were made
        recs = [early[k].result() for k in range(len(patches))]
    else:
        recs = _each(patch_boundary, patches, mu)
    rings = assemble(recs, min_hole, min_part)
    n_uncov = sum(r["n_uncov"] for r in recs)
    if rings.closed_holes and n_uncov:
        n_uncov -= sum(_each(patch_uncovered_in, patches, mu, _once(rings.closed_holes)))
    counts = None
    n_labelled = 0
    if rings.n_parts and not explode and rings.n_dropped == 0:
        # no part dropped: every input point is labelled with a part or uncovered
        # (the core's labels >= 0 or uncovered), so no per-point pass is needed,
        # unless the status needs the points per part (the core's judge: a median
        # part size from 10 parts on, and in its message when under half is covered)
        n_labelled = n_points - int(n_uncov)
    if rings.n_parts and (n_labelled == 0 or rings.n_parts >= 10
                          or 2 * n_labelled < n_points):
        # points per part: the exploded rows' n_points, and the layer's "covered" share
        from ..core.geometry import rings_to_polygons

        polys = rings_to_polygons(rings.parts, rings.xy)
        got = _each(patch_part_counts, patches, _once(polys))
        counts = np.sum(got, axis=0)
        n_labelled = int(np.sum(counts))
    return {"mu": mu, "rings": rings, "n_free": sum(r["n_free"] for r in recs),
            "n_nonman": sum(r["n_nonman"] for r in recs), "n_uncov": int(n_uncov),
            "counts": counts, "n_labelled": n_labelled}


def _status(rec, patches, n_points, n_distinct, hull_area, early=None):
    """The core's status of a numeric mu's region (``Reconstruction._judge``), from summaries.

    Area of the surviving rings, the hull's area, points per part when the rule
    needs them, and (only for a region near its hull) the share of the kept
    faces' area in faces spanning gaps (where it can decide), from the owned kept faces' areas.
    """
    from ..core.geometry import flat_rings_area
    from ..core.robust import AUTO_GAP_FACE, judge, wants_gap_share

    rings = rec["rings"]
    flat = [ring for part in rings.parts for ring in part]
    area = flat_rings_area(np.concatenate(flat), [len(r) for r in flat], rings.xy) if flat \
        else 0.0
    gaps = None
    if wants_gap_share(area, hull_area):
        mu = rec["mu"]
        if early and len(early) == len(patches):  # asked as the patches were made
            buckets = [early[k].result() for k in range(len(patches))]
        else:
            buckets = _each(patch_area_buckets, patches, mu)
        gaps = gap_share(buckets, lambda keys: _each(patch_areas_in, patches, mu, keys),
                         AUTO_GAP_FACE)
    sizes = rec["counts"] if rec["counts"] is not None else np.full(rings.n_parts, n_points)
    status, warns = judge(n_distinct=n_distinct, covered=rec["n_labelled"] / n_points,
                          part_sizes=sizes, area=area, hull_area=hull_area,
                          mu_rule="given", mu=rec["mu"], gaps=gaps)
    return status, warns


def gap_share(buckets, fetch, factor):
    """``core.robust``'s gap share of all kept faces' areas, without gathering them.

    The share of the total area in faces of over ``factor`` times the median
    face.  ``buckets``: per partition, its areas' bucket keys, counts and sums
    (:func:`~soid_geo.dask.local.patch_area_buckets`); ``fetch(keys)``: per
    partition, its areas in those buckets.  The median's bucket comes from the
    counts, then only the areas in it and in the buckets the threshold can fall
    in are fetched: the median is the exact one (``np.median`` of the two middle
    values), the share the same sums taken bucket by bucket.  Gathering every
    area instead held 16 bytes a point on the workers and on the client (1.6 GB
    at 100M points).

    Examples
    --------
    >>> import numpy as np
    >>> from soid_geo.dask.local import area_buckets, area_keys
    >>> a = np.random.default_rng(0).exponential(size=1001) ** 3
    >>> parts = np.array_split(a, 4)
    >>> got = gap_share([area_buckets(x) for x in parts],
    ...                 lambda keys: [x[np.isin(area_keys(x), keys)] for x in parts], 20.0)
    >>> bool(np.isclose(got, a[a > 20 * np.median(a)].sum() / a.sum(), rtol=1e-12))
    True
    """
    keys = np.concatenate([b[0] for b in buckets])
    uk, inv = np.unique(keys, return_inverse=True)
    cnt = np.zeros(len(uk), np.int64)
    np.add.at(cnt, inv, np.concatenate([b[1] for b in buckets]).astype(np.int64))
    sums = np.bincount(inv, weights=np.concatenate([b[2] for b in buckets]),
                       minlength=len(uk))
    n, tot = int(cnt.sum()), float(sums.sum())
    if n == 0 or not tot > 0:
        return 0.0
    cum = np.cumsum(cnt)
    ranks = np.array([(n - 1) // 2, n // 2])  # the middle one, or the middle two
    mb = np.searchsorted(cum, ranks, side="right")  # their buckets
    # the threshold factor * median lies between factor times the median buckets' edges
    edge = np.array([uk[mb[0]], uk[mb[1]] + 1], np.int64) << AREA_SHIFT
    lo, hi = area_keys(factor * edge.view(np.float64))
    want = np.union1d(uk[mb], uk[(uk >= lo) & (uk <= hi)])
    vals = np.sort(np.concatenate(fetch(want)))
    vk = area_keys(vals)
    mid = []
    for r, b in zip(ranks, mb):
        below = int(cum[b - 1]) if b else 0
        mid.append(vals[vk == uk[b]][r - below])
    med = float(np.median(np.array(mid)))
    t = factor * med
    kt = int(area_keys(t))
    big = float(sums[uk > kt].sum()) + float(vals[(vk == kt) & (vals > t)].sum())
    return big / tot


def _frame(records, mus, critical, n_points, n_skipped, crs, working, options):
    """The accessor's outline frame from the per-mu results."""
    import geopandas as gpd
    import shapely
    from shapely.geometry import MultiPolygon

    from ..core import schema
    from ..geo.frames import measures, multipolygon, part_polygons, repair, typed

    planar = crs is None
    explode = bool(options["explode"])
    cols = [n for n, _ in schema.outline_columns(None, planar=planar, explode=explode)]

    rows, geoms = [], []
    for rec in records:
        rings = rec["rings"]
        base = {"mu": rec["mu"], "n_skipped": n_skipped}
        tail = {"n_free": rec["n_free"], "n_nonman": rec["n_nonman"], "n_uncov": rec["n_uncov"],
                "mu_rule": rec.get("mu_rule", "given"),
                # the core's share of points labelled with a kept part
                "covered": float(rec["n_labelled"]) / n_points if n_points else 0.0,
                "n_outliers": 0, "n_bridges": 0}  # a numeric mu: no bridge is cut
        if rings.n_parts == 0:
            reason = (f"no face kept at mu={rec['mu']:.4g} (every point is covered from "
                      f"mu={critical:.4g})")
            row = dict(base, n_points=n_points, n_parts=0, n_holes=0, area_m2=np.nan,
                       perim_m=np.nan, status=schema.status_empty(reason), **tail)
            if planar:
                row.update(area=np.nan, perim=np.nan)
            if explode:
                row[schema.PART_ID] = -1
            rows.append(row)
            geoms.append(MultiPolygon() if not explode else shapely.Polygon())
            continue
        lonlat = crs is not None and crs.is_geographic
        parts = part_polygons(rings.src, rings.parts, lonlat)
        a_m2, p_m, a_pl, p_pl = measures(rings.src, rings.parts, crs)
        if explode:
            for pid, geom in enumerate(parts):
                row = dict(base, n_points=int(rec["counts"][pid]), n_parts=1,
                           n_holes=len(rings.parts[pid]) - 1, area_m2=a_m2[pid],
                           perim_m=p_m[pid], status=rec.get("status", schema.STATUS_OK),
                           **tail)
                row[schema.PART_ID] = pid
                if planar:
                    row.update(area=a_pl[pid], perim=p_pl[pid])
                rows.append(row)
                geoms.append(repair(geom))
            continue
        row = dict(base, n_points=n_points, n_parts=rings.n_parts, n_holes=rings.n_holes,
                   area_m2=float(a_m2.sum()), perim_m=float(p_m.sum()),
                   status=rec.get("status", schema.STATUS_OK), **tail)
        if planar:
            row.update(area=float(a_pl.sum()), perim=float(p_pl.sum()))
        rows.append(row)
        geoms.append(multipolygon(parts))
    frame = pd.DataFrame.from_records(rows, columns=cols)
    frame = typed(frame, schema.outline_columns(None, planar=planar, explode=explode),
                   pd.DataFrame(index=[0]))
    return gpd.GeoDataFrame(frame, geometry=gpd.GeoSeries(geoms, crs=crs), crs=crs)

