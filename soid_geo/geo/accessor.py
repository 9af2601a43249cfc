"""The ``.soid`` accessor on GeoDataFrames and GeoSeries.

Importing :mod:`soid_geo` (with geopandas installed) registers it::

    import soid_geo
    out = gdf.soid.outline(mu=1.0)             # one row, a MultiPolygon
    out = gdf.soid.outline(mu="auto", by="species")
    gdf.geometry.soid.outline(mu=1.0)          # the same on a GeoSeries
    layer = gdf.soid.prepare(by="species")     # triangulate once, query often

The accessor only validates and delegates: each group of points is projected
into a conformal metric frame (:mod:`soid_geo.geo.crs`), outlined by the core
(:class:`soid_geo.Diagram`, built once per group and reused for every mu),
and the rings are turned back into geometry from the *source* coordinates by
index, so output vertices are exactly input points (lon/lat output is split
at the antimeridian and closed along a contained pole by
:mod:`soid_geo.geo.antimeridian`).  Every output follows :mod:`soid_geo.core.schema`.

Input handling: Point and MultiPoint geometries (MultiPoints are exploded
into their points); Z dropped (noted in ``attrs``); null and empty
geometries skipped and counted in ``n_skipped``; any other geometry type
raises :class:`~soid_geo.core.errors.GeometryTypeError`; a group too small or
degenerate gives an empty geometry and the reason in ``status``.

Units: ``snap`` is in the working frame's units, that is metres for layers
with a CRS (lon/lat layers are projected to metres), the layer's own units
for a layer without CRS.  ``min_hole`` and ``min_part`` are multiples of
r^2, r the local nearest-neighbour radius, so they need no units.

Reuse.  The costly steps are the Diagram of each group (a Delaunay
triangulation and its thresholds) and the reconstruction at each mu; both
are computed once and reused:

* :meth:`SoidAccessor.prepare` returns a :class:`PreparedLayer`: the
  layer's groups for fixed ``by``, ``snap``, ``crs`` and ``outlier_factor``,
  with the same methods as the accessor.  Each group is triangulated on
  first use, and its last :data:`RECONSTRUCTIONS_KEPT` reconstructions are
  kept, so ``outline``, ``labels``, ``diagram`` and ``irregularities`` at one
  mu triangulate and reconstruct once (the ``soid`` command line does this).
  It is a snapshot: later changes to the frame are not seen.
* The accessor methods themselves keep the prepared groups of the frames
  they saw last in a small module-level cache, so ``gdf.soid.outline(...)``
  then ``gdf.soid.labels(...)`` with the same ``by``, ``snap``, ``crs`` and
  ``outlier_factor`` triangulate once.  An entry is keyed by the frame's
  identity and those options and checked against a fingerprint of the
  coordinates, group keys and CRS (a frame changed in place is prepared
  again); the cache holds no reference to the frame (an entry goes when its
  frame is garbage-collected) and keeps at most :data:`CACHE_MAX_LAYERS`
  frames and :data:`CACHE_MAX_POINTS` points, least recently used out
  first.  A GeoSeries taken afresh each time (``gdf.geometry.soid...``) is
  a new object each call, so it is prepared each call; keep it in a
  variable, or use :meth:`~SoidAccessor.prepare`.  :func:`clear_cache`
  empties the cache.  Warnings about the CRS are given when a layer is
  prepared, not again on reuse.

Progress.  Every method takes ``progress=``, a callable
``progress(fraction, message)``: it is called with 0 before the work, then
after each group and mu with the fraction done (groups weighted by their
number of points), the last call with 1.  An exception raised in it stops
the work and propagates (a way to cancel).

Examples
--------
The country sample (lon/lat, EPSG:4326), one outline per country:

>>> import geopandas as gpd, soid_geo
>>> gdf = gpd.read_file("sample_data/country_samples.gpkg")
>>> out = gdf.soid.outline(mu="auto", by="name")
>>> out[["name", "n_parts", "n_holes", "n_uncov", "status"]].values.tolist()
... # doctest: +NORMALIZE_WHITESPACE
[['Cyprus', 1, 0, 0, 'ok'], ['Dem. Rep. Congo', 1, 0, 0, 'ok'], ['Mexico', 1, 0, 0, 'ok'],
 ['Spain', 1, 0, 0, 'ok']]
>>> out.crs.to_string(), bool(out.geometry.is_valid.all())
('EPSG:4326', True)

Preparing once, then asking for several things at one mu:

>>> layer = gpd.read_file("sample_data/country_samples.gpkg").soid.prepare(by="name")
>>> layer.n_built                   # groups and working frames only, so far
0
>>> tri = layer.diagram(mu=1.0)     # one Diagram per country, built and kept
>>> lab = layer.labels(mu=1.0)      # the same Diagrams and reconstructions
>>> layer.n_built, bool((lab >= 0).all()), tri.name.unique().tolist() == out.name.tolist()
(4, True, True)
"""

import functools
import logging
import threading
import weakref
from collections import OrderedDict
from dataclasses import dataclass, field
from hashlib import blake2b
from typing import Any, Callable, List, Optional, Sequence, Union

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely
from shapely.geometry import MultiPolygon

from ..core import Diagram, messages, schema
from ..core.errors import (
    DegenerateInputError,
    ExtentError,
    InvalidParameterError,
    InvalidPointsError,
)
from ..core.geometry import RingArrays
from ..core.projection import wrap_longitudes
from ..core.ranges import range_records
from ..core.tuning import DEFAULT_OUTLIER_FACTOR
from . import antimeridian
from .crs import as_crs, working_frame
from .frames import (
    MULTIPOINT,
    carto_params,
    check_carto,
    check_group_columns,
    check_mus,
    check_options,
    check_point_types,
    check_sizes,
    measures,
    outline_multipolygon,
    part_polygons,
    provenance_attrs,
    repair,
    typed,
)

#: A mu: a positive number, "auto", or a list of them (one output row each).
MuArg = Union[float, str, Sequence[Union[float, str]]]
#: ``by=``: a column name, a list of names, or None for the whole layer.
ByArg = Union[str, Sequence[str], None]
#: ``progress=``: called with the fraction done and a short message.
ProgressArg = Optional[Callable[[float, str], Any]]
#: A CRS as pyproj takes it ("EPSG:3035", a pyproj.CRS, WKT...) or None.
CRSArg = Any

__all__ = [
    "SoidAccessor",
    "PreparedLayer",
    "clear_cache",
    "cache_info",
    "CACHE_MAX_LAYERS",
    "CACHE_MAX_POINTS",
    "RECONSTRUCTIONS_KEPT",
]

log = logging.getLogger("soid_geo")

#: Frames whose prepared groups the accessor methods keep for reuse.
CACHE_MAX_LAYERS = 8
#: Points over all cached frames: a Diagram takes about 0.5 kB per point, its
#: kept reconstructions about 0.1 kB per point each.  A larger layer is not
#: cached (hold a :class:`PreparedLayer` instead).
CACHE_MAX_POINTS = 1_000_000
#: Reconstructions (distinct ``mu``, ``min_hole``, ``min_part``) kept per group.
RECONSTRUCTIONS_KEPT = 4


def _version():
    from .. import __version__

    return __version__


# ---------------------------------------------------------------------------
# preparing the input: points, groups, frames, diagrams


@dataclass(eq=False)
class _Group:
    key: tuple                      # values of the by= columns (empty without by=)
    label: str                      # printable key, for messages and provenance
    points: np.ndarray              # indices into the exploded point arrays
    n_skipped: int                  # null/empty rows of the group
    xy: np.ndarray                  # source coordinates of its points
    frame: object = None            # crs.WorkingFrame
    diagram: Optional[Diagram] = None
    error: Optional[str] = None     # why there is no diagram
    exc: Optional[Exception] = None  # the error itself (raised with on_group_error="raise")
    built: bool = False             # diagram (or error) decided
    recon: OrderedDict = field(default_factory=OrderedDict, repr=False)
    lock: object = field(default_factory=threading.Lock, repr=False)
    lonlat: Optional[np.ndarray] = field(default=None, repr=False)  # of xy, on first measure

    def source_lonlat(self, crs):
        """``xy`` in lon/lat on the datum of ``crs``, transformed once per group.

        Each new mu measures its rings' vertices: gathered from here, not
        transformed again (the transform is per point: the same numbers).
        """
        if self.lonlat is None:
            from .crs import to_lonlat

            self.lonlat = to_lonlat(self.xy, crs)
        return self.lonlat

    def build(self, snap, outlier_factor):
        """The group's Diagram, built on first use; None (and ``error``) if there is none."""
        if not self.built:
            if self.error is not None:  # no working frame (e.g. over a hemisphere)
                pass
            elif len(self.xy) == 0:
                self.error = "no points (every geometry of the group is null or empty)"
                self.exc = InvalidPointsError(f"group {self.label}: {self.error}")
            else:
                beyond = getattr(self.frame, "beyond", None)
                try:
                    self.diagram = Diagram(self.frame.transform(self.xy), snap=snap,
                                           outlier_factor=outlier_factor, leave_out=beyond)
                except (DegenerateInputError, InvalidPointsError) as err:
                    self.error = str(err)
                    self.exc = err if self.label == "all" else type(err)(
                        f"group {self.label}: {err}")
                else:
                    if beyond is not None:
                        where = "" if self.label == "all" else f"group {self.label}: "
                        log.warning("%s%s", where, messages.render_template(
                            messages.MESSAGES["beyond_points"], count=int(beyond.sum()),
                            total=len(beyond)))
                    for note in self.diagram.notes:
                        where = "" if self.label == "all" else f"group {self.label}: "
                        log.warning("%s%s", where, note)
            self.built = True
        return self.diagram

    def reconstruct(self, mu, min_hole, min_part):
        """``diagram.reconstruct``, the last few kept (a threshold query is not free)."""
        key = (mu, min_hole, min_part)
        with self.lock:
            r = self.recon.get(key)
            if r is not None:
                self.recon.move_to_end(key)
                return r
        r = self.diagram.reconstruct(mu, min_hole=min_hole, min_part=min_part)
        with self.lock:
            self.recon[key] = r
            while len(self.recon) > RECONSTRUCTIONS_KEPT:
                self.recon.popitem(last=False)
        return r


@dataclass
class _Input:
    obj: object
    crs: object
    xy: np.ndarray                  # (n, 2) exploded source coordinates
    row: np.ndarray                 # positional row of each point
    point: np.ndarray               # number of the point within its row
    multi: bool                     # some row is a MultiPoint
    keys: List[str]
    key_frame: pd.DataFrame         # one row per group: the key values
    groups: List[_Group]
    notes: List[str] = field(default_factory=list)
    codes: Optional[np.ndarray] = None   # group number of each row

    @property
    def index(self):
        return self.obj.index


def _geometries(obj):
    series = obj.geometry if isinstance(obj, gpd.GeoDataFrame) else obj
    return np.asarray(series.values, dtype=object)


def _group_codes(obj, by):
    """Group number of each row, the key columns and one row of keys per group."""
    n = len(obj)
    if by is None:
        return np.zeros(n, dtype=np.int64), [], pd.DataFrame(index=[0])
    if isinstance(by, (pd.Series, np.ndarray, list, tuple)) and not (
        isinstance(by, (list, tuple)) and all(isinstance(b, str) for b in by)
    ):
        values = pd.Series(np.asarray(by), index=obj.index)
        if len(values) != n:
            raise InvalidParameterError.words("{p:by} has {k} values for {n} rows",
                                              k=len(values), n=n)
        name = getattr(by, "name", None) or "group"
        table = pd.DataFrame({name: values})
    else:
        names = [by] if isinstance(by, str) else list(by)
        if not isinstance(obj, gpd.GeoDataFrame):
            raise InvalidParameterError(
                "by= on a GeoSeries takes the group values (an array or Series), "
                "not column names; use gdf.soid.outline(by=...) on the GeoDataFrame"
            )
        check_group_columns(names, obj.columns, obj.geometry.name)
        table = pd.DataFrame({b: obj[b] for b in names})
    # dropna=False: a null key is a group of its own, never silently dropped
    codes = table.groupby(list(table.columns), dropna=False, sort=True, observed=True).ngroup()
    codes = codes.to_numpy(dtype=np.int64)
    first = pd.Series(np.arange(n)).groupby(codes).first().to_numpy()
    return codes, list(table.columns), table.iloc[first].reset_index(drop=True)


def _label(keys, key_row):
    if not keys:
        return "all"
    return ", ".join(f"{k}={'null' if _isna(key_row[k]) else repr(key_row[k])}" for k in keys)


def _isna(value):
    try:
        return bool(pd.isna(value))
    except (TypeError, ValueError):  # array-like keys
        return False


def _parse(obj, by):
    """Points, rows and groups of ``obj``: the cheap, vectorised part of preparing."""
    geoms = _geometries(obj)
    ids = check_point_types(geoms, obj.index)
    notes = []
    if shapely.has_z(geoms).any():
        notes.append("Z coordinates dropped: outlines are 2-D (x, y)")
    xy, row = shapely.get_coordinates(geoms, return_index=True)
    finite = np.isfinite(xy).all(axis=1)
    if not finite.all():
        notes.append(f"{int((~finite).sum())} point(s) with NaN/infinite coordinates skipped")
        xy, row = xy[finite], row[finite]
    crs = as_crs(obj.crs)
    if crs is not None and crs.is_geographic and len(xy):
        lon, n_wrapped = wrap_longitudes(xy[:, 0])
        if n_wrapped:
            xy = np.column_stack([lon, xy[:, 1]])
            notes.append(f"{n_wrapped} longitude(s) outside [-180, 180] (e.g. written 0..360) "
                         "wrapped into [-180, 180]: the outputs are within it")
    start = np.searchsorted(row, row, side="left")  # rows come out in order
    point = np.arange(len(row)) - start
    empty_rows = np.ones(len(geoms), dtype=bool)
    empty_rows[row] = False
    if empty_rows.any():
        notes.append(f"{int(empty_rows.sum())} row(s) with a null or empty geometry skipped")
    codes, keys, key_frame = _group_codes(obj, by)
    n_groups = len(key_frame)
    skipped = np.bincount(codes[empty_rows], minlength=n_groups)
    pcode = codes[row]
    order = np.argsort(pcode, kind="stable")
    bounds = np.searchsorted(pcode[order], np.arange(n_groups + 1))
    groups = []
    for g in range(n_groups):
        key_row = key_frame.iloc[g]
        members = order[bounds[g]:bounds[g + 1]]
        groups.append(_Group(tuple(key_row[k] for k in keys), _label(keys, key_row), members,
                             int(skipped[g]), xy[members]))
    for note in notes:
        log.info(note)
    multi = bool((ids == MULTIPOINT).any())
    return _Input(obj, crs, xy, row, point, multi, keys, key_frame, groups, notes,
                  codes)


def _set_frames(inp, crs):
    """The working frame of each group (cheap; refuses a group over a hemisphere)."""
    for grp in inp.groups:
        if len(grp.xy) == 0:
            continue
        try:
            grp.frame = working_frame(grp.xy, inp.crs, crs)
        except ExtentError as err:
            if grp.label == "all":  # the layer itself: nothing else to outline
                raise
            # One group over a hemisphere: its row says so, the others are
            # outlined (on_group_error="raise" makes it fatal).
            grp.error = str(err)
            grp.exc = ExtentError(f"group {grp.label}: {err}")


def _fingerprint(inp):
    """Digest of everything the prepared groups depend on: points, rows, groups, keys, CRS."""
    h = blake2b(digest_size=20)
    h.update(np.ascontiguousarray(inp.xy, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(inp.row, dtype=np.int64).tobytes())
    h.update(np.ascontiguousarray(inp.codes, dtype=np.int64).tobytes())
    if inp.keys:
        try:
            digest = pd.util.hash_pandas_object(inp.key_frame, index=False).to_numpy()
            h.update(digest.tobytes())
        except TypeError:  # unhashable key values
            h.update(repr(inp.key_frame.to_numpy().tolist()).encode())
    h.update(repr(inp.keys).encode())
    h.update((inp.crs.to_wkt() if inp.crs is not None else "").encode())
    return h.digest()


GROUP_POLICIES = ("empty", "raise")


def _check_group_policy(value):
    if value not in GROUP_POLICIES:
        raise InvalidParameterError.words(
            "{p:on_group_error} must be 'empty' or 'raise', got {value!r}", value=value)


def _warn_empty(out, inp):
    """One warning counting the rows with an empty geometry, and why (never silent)."""
    status = out[schema.STATUS_FIELD] if len(out) else []
    is_empty = out.geometry.is_empty.to_numpy() if len(out) else []
    unsound = [i for i, text in enumerate(status) if text != schema.STATUS_OK
               and not is_empty[i]]
    if unsound:  # a region that is there but not sound (shattered, near the hull, ...)
        first = out.iloc[unsound[0]]
        label = _label(inp.keys, first) if inp.keys else "the layer"
        log.warning("%d of %d outline row(s) are not sound (see their status), first %s: %s",
                    len(unsound), len(out), label, first[schema.STATUS_FIELD])
    empty = [i for i, text in enumerate(status) if text != schema.STATUS_OK and is_empty[i]]
    if not empty:
        return
    keys = inp.keys
    first = out.iloc[empty[0]]
    label = _label(keys, first) if keys else "the layer"
    text = messages.render_template(
        messages.MESSAGES["bad_group"], count=len(empty), total=len(out),
        first=f"{label}: {first[schema.STATUS_FIELD]}")
    log.warning("%s", text)


def _check_progress(progress):
    if progress is not None and not callable(progress):
        raise InvalidParameterError(
            f"progress must be a callable progress(fraction, message) or None, got {progress!r}")
    return progress


class _Ticker:
    """Calls ``progress(fraction, message)``: 0 first, then after each (group, mu)."""

    def __init__(self, progress, function, groups, n_mus):
        self.progress = _check_progress(progress)
        self.function = function
        self.total = len(groups) * n_mus
        weights = np.array([max(len(g.xy), 1) for g in groups], dtype=float)
        self.share = (weights / (weights.sum() * n_mus)).tolist() if len(weights) else []
        self.count = 0
        self.done = 0.0
        self.labelled = len(groups) > 1 or (len(groups) == 1 and groups[0].label != "all")
        if self.progress is not None:
            self.progress(0.0, f"{function}: {len(groups)} group(s)"
                          + (f", {n_mus} mu" if n_mus > 1 else ""))

    def __call__(self, g, grp, mu=None, r=None):
        if self.progress is None:
            return
        self.count += 1
        self.done += self.share[g]
        fraction = 1.0 if self.count >= self.total else min(self.done, 1.0)
        where = [f"group {grp.label}"] if self.labelled else []
        if r is not None:
            where.append(f"mu={r.mu:.4g}" + (" (auto)" if mu == "auto" else ""))
        elif mu is not None:
            where.append(f"mu={mu}")
        self.progress(fraction, f"{self.function}: {', '.join(where) or 'done'} "
                      f"({self.count}/{self.total})")


# ---------------------------------------------------------------------------
# the cache of prepared groups, per frame


@dataclass(eq=False)
class _Entry:
    ref: object                     # weakref.ref to the frame
    fingerprint: bytes
    groups: List[_Group]
    n_points: int


_CACHE: "OrderedDict[tuple, _Entry]" = OrderedDict()  # (id(frame), options) -> _Entry
_LOCK = threading.Lock()
_DEAD: List[_Entry] = []  # entries whose frame died while _LOCK was held


def _pop_if(key, ref):
    entry = _CACHE.get(key)
    if entry is not None and entry.ref is ref:
        del _CACHE[key]


def _purge():
    while _DEAD:
        _pop_if(*_DEAD.pop())


def _forget(key, ref):
    # A weakref callback: it may run inside a locked section of this very
    # thread (garbage collection), so it never waits for the lock.
    if _LOCK.acquire(blocking=False):
        try:
            _pop_if(key, ref)
        finally:
            _LOCK.release()
    else:
        _DEAD.append((key, ref))


def _cached_groups(key, obj, fingerprint):
    with _LOCK:
        _purge()
        entry = _CACHE.get(key)
        if entry is None:
            return None
        if entry.ref() is not obj or entry.fingerprint != fingerprint:
            del _CACHE[key]  # another frame at a reused id, or changed in place
            return None
        _CACHE.move_to_end(key)
        return entry.groups


def _cache(key, obj, fingerprint, groups, n_points):
    if n_points > CACHE_MAX_POINTS or CACHE_MAX_LAYERS < 1:
        return
    try:
        ref = weakref.ref(obj, functools.partial(_forget, key))
    except TypeError:  # not weak-referenceable: do not cache
        return
    with _LOCK:
        _purge()
        _CACHE[key] = _Entry(ref, fingerprint, groups, n_points)
        _CACHE.move_to_end(key)
        total = sum(e.n_points for e in _CACHE.values())
        while len(_CACHE) > CACHE_MAX_LAYERS or total > CACHE_MAX_POINTS:
            _, old = _CACHE.popitem(last=False)
            total -= old.n_points


def clear_cache():
    """Forget every prepared layer the accessor methods keep for reuse.

    Examples
    --------
    >>> clear_cache()
    >>> cache_info()["layers"]
    0
    """
    with _LOCK:
        _CACHE.clear()
        _DEAD.clear()


def cache_info():
    """What the accessor's cache holds: ``layers``, ``points``, ``diagrams`` (built so far).

    Examples
    --------
    >>> import geopandas as gpd
    >>> clear_cache()
    >>> gdf = gpd.read_file("sample_data/quartic_samples.gpkg", layer="r0_020")
    >>> n = gdf.soid.outline(mu=1.0).n_parts.iloc[0]   # prepares and caches gdf
    >>> info = cache_info()
    >>> info["layers"], info["points"] == len(gdf), info["diagrams"]
    (1, True, 1)
    >>> del gdf                                          # the entry goes with the frame
    >>> cache_info()["layers"]
    0
    """
    with _LOCK:
        _purge()
        entries = list(_CACHE.values())
    return {"layers": len(entries), "points": int(sum(e.n_points for e in entries)),
            "diagrams": sum(g.diagram is not None for e in entries for g in e.groups)}


def _prepared(obj, by, snap, crs, outlier_factor):
    """The :class:`PreparedLayer` of ``obj``, its groups from the cache where they fit."""
    snap_f, factor = check_options(snap, outlier_factor)
    crs_key = as_crs(crs)
    inp = _parse(obj, by)
    key = (id(obj), tuple(inp.keys), snap_f,
           crs_key.to_wkt() if crs_key is not None else None, factor)
    fingerprint = _fingerprint(inp)
    groups = _cached_groups(key, obj, fingerprint)
    if groups is not None:
        inp.groups = groups
    else:
        _set_frames(inp, crs)
        _cache(key, obj, fingerprint, inp.groups, len(inp.xy))
    return PreparedLayer(inp, by=by, snap=snap, crs=crs, outlier_factor=outlier_factor)


# ---------------------------------------------------------------------------
# geometry and measures from rings, in source coordinates


def _is_lonlat(inp):
    return inp.crs is not None and inp.crs.is_geographic


def _same_plane(grp):
    """True when the diagram was built on the source coordinates themselves.

    Then the geometry is the core's, valid by construction, and the validity
    guard (costly on many parts) is skipped.
    """
    return grp.frame is not None and grp.frame.kind in ("planar", "projected")


def _cartographic(grp, r, carto):
    """``(RingArrays, source xy, moved)`` of the grown / smoothed outline, or the exact one."""
    if not carto or not (carto.get("grow") or carto.get("smooth")):
        return RingArrays.of(r), grp.xy, False
    c = r.cartographic(grow=carto.get("grow"), smooth=carto.get("smooth"))
    return RingArrays.of(c.rings), grp.frame.inverse(c.coords), True


def _ranges(inp, grp, idx, carto):
    """``{eoo_km2, aoo_km2}`` of the group's points ``idx`` (null without CRS)."""
    if inp.crs is None:
        return {"eoo_km2": np.nan, "aoo_km2": np.nan}
    from .crs import to_lonlat
    from .ranges import eoo_aoo_lonlat

    # Over a hemisphere: a NaN EOO in this group's row, not an error for the layer.
    eoo, aoo, _ = eoo_aoo_lonlat(to_lonlat(grp.xy[idx], inp.crs), aoo_cell=carto["aoo_cell"],
                                 aoo_grid=carto["aoo_grid"], wide="nan")
    return {"eoo_km2": eoo, "aoo_km2": aoo}


# ---------------------------------------------------------------------------
# the prepared layer and the accessor


class PreparedLayer:
    """A point layer ready to outline: its groups, working frames and Diagrams.

    Made by :meth:`SoidAccessor.prepare` for fixed ``by``, ``snap``, ``crs``
    and ``outlier_factor``; its methods are those of the accessor without
    these options.  Each group is triangulated once, on first use, and its
    last :data:`RECONSTRUCTIONS_KEPT` reconstructions (per ``mu``,
    ``min_hole``, ``min_part``) are kept, so asking for the outline, labels,
    diagram and irregularities at one mu triangulates and reconstructs each
    group once.  It is a snapshot of the layer when it was prepared: changes
    to the frame afterwards are not seen (prepare again).

    Attributes
    ----------
    groups : list of str
        The groups, as labelled in provenance (``"all"`` without ``by=``).
    n_points : int
        Points used (MultiPoints exploded; null, empty and NaN points left out).

    Examples
    --------
    >>> import geopandas as gpd, soid_geo
    >>> gdf = gpd.read_file("sample_data/country_samples.gpkg")
    >>> layer = gdf.soid.prepare(by="name")
    >>> layer.groups
    ["name='Cyprus'", "name='Dem. Rep. Congo'", "name='Mexico'", "name='Spain'"]
    >>> layer.outline(mu=[1.0, "auto"]).mu.round(3).tolist()
    [1.0, 1.0, 1.0, 1.042, 1.0, 1.0, 1.0, 1.0]
    >>> layer.n_built   # Diagrams built so far: one per group, reused from now on
    4
    """

    def __init__(self, inp, *, by=None, snap=0.0, crs=None,
                 outlier_factor=DEFAULT_OUTLIER_FACTOR):
        self._inp = inp
        self._by = by
        self._params = {"by": by, "snap": snap, "crs": crs, "outlier_factor": outlier_factor}
        self._snap, self._outlier_factor = check_options(snap, outlier_factor)

    def __repr__(self):
        return (f"<PreparedLayer: {len(self._inp.groups)} group(s), {self.n_points} points, "
                f"{self.n_built} Diagram(s) built>")

    @property
    def groups(self):
        """Labels of the groups, in output order."""
        return [g.label for g in self._inp.groups]

    @property
    def n_points(self):
        """Points used, over all groups."""
        return len(self._inp.xy)

    @property
    def n_built(self):
        """Diagrams built so far (groups without one, too small or degenerate, not counted)."""
        return sum(g.diagram is not None for g in self._inp.groups)

    # -- helpers -------------------------------------------------------------
    def _diagram(self, grp):
        return grp.build(self._snap, self._outlier_factor)

    def _reconstructions(self, grp, mus, min_hole, min_part):
        d = self._diagram(grp)
        for mu in mus:
            yield mu, (None if d is None else grp.reconstruct(mu, min_hole, min_part))

    def _attrs(self, function, params):
        inp = self._inp
        working = {
            g.label: (g.frame.description if g.frame is not None else None) for g in inp.groups
        }
        return provenance_attrs(function, params, inp.crs, working, inp.notes)

    def _params_with(self, **params):
        out = dict(params)
        out.update(self._params)
        order = ["mu", "mus", "by", "min_hole", "min_part", "snap", "crs", "explode",
                 "outlier_factor", "grow", "smooth", "ranges", "aoo_cell", "aoo_grid"]
        return {k: out[k] for k in order if k in out}

    # -- outline -------------------------------------------------------------
    def outline(self, mu: MuArg = "auto", *, min_hole: Optional[float] = None,
                min_part: Optional[float] = None, explode: bool = False,
                progress: ProgressArg = None,
                grow: Any = None, smooth: Any = None, ranges: bool = False,
                aoo_cell: float = 2000.0, aoo_grid: str = "fixed",
                on_group_error: str = "empty") -> gpd.GeoDataFrame:
        """Outline the points; see :meth:`SoidAccessor.outline`."""
        mus = check_mus(mu)
        check_sizes(min_hole, min_part)
        check_options(0.0, None, explode)
        carto = check_carto(grow, smooth, ranges, aoo_cell, aoo_grid)
        _check_group_policy(on_group_error)
        inp = self._inp
        if on_group_error == "raise":  # fail before any work on the other groups
            for grp in inp.groups:
                if self._diagram(grp) is None and grp.exc is not None:
                    raise grp.exc
        tick = _Ticker(progress, "outline", inp.groups, len(mus))
        planar = inp.crs is None
        spec = schema.outline_columns(inp.keys, planar=planar, explode=explode,
                                      ranges=bool(ranges))
        cols = [n for n, _ in spec]
        records, geoms = [], []
        for g, grp in enumerate(inp.groups):
            for mu_in, r in self._reconstructions(grp, mus, min_hole, min_part):
                recs, gs = _outline_rows(inp, grp, mu_in, r, planar, explode, carto)
                records += recs
                geoms += gs
                tick(g, grp, mu_in, r)
        frame = pd.DataFrame.from_records(records, columns=cols) if records else pd.DataFrame(
            columns=cols)
        frame = typed(frame, spec, inp.key_frame)
        out = gpd.GeoDataFrame(frame, geometry=gpd.GeoSeries(geoms, crs=inp.crs), crs=inp.crs)
        extra = carto_params(grow, smooth, ranges, carto["aoo_cell"], aoo_grid)
        out.attrs = self._attrs("outline", self._params_with(
            mu=mu if not isinstance(mu, (np.ndarray, pd.Series)) else list(mu),
            min_hole=min_hole, min_part=min_part, explode=explode, **extra))
        _warn_empty(out, inp)
        return out

    # -- labels --------------------------------------------------------------
    def labels(self, mu: Union[float, str] = "auto", *, min_hole: Optional[float] = None,
               min_part: Optional[float] = None, as_frame: bool = False,
               progress: ProgressArg = None) -> Union[pd.Series, pd.DataFrame]:
        """Part id of each input point; see :meth:`SoidAccessor.labels`."""
        (mu,) = check_mus(mu, allow_list=False)
        check_sizes(min_hole, min_part)
        inp = self._inp
        tick = _Ticker(progress, "labels", inp.groups, 1)
        lab = np.full(len(inp.xy), -1, dtype=np.int64)
        mu_of = np.full(len(inp.xy), np.nan)
        used = {}
        for g, grp in enumerate(inp.groups):
            for _, r in self._reconstructions(grp, [mu], min_hole, min_part):
                used[grp.label] = None if r is None else float(r.mu)
                if r is not None:
                    lab[grp.points] = r.labels
                    mu_of[grp.points] = r.mu
                tick(g, grp, mu, r)
        index = inp.index
        if inp.multi:
            names = [index.name or "row", "point"]
            index = pd.MultiIndex.from_arrays([index[inp.row], inp.point], names=names)
        else:  # one entry per row: null and empty rows get -1 (and no mu)
            full = np.full(len(index), -1, dtype=np.int64)
            full[inp.row] = lab
            full_mu = np.full(len(index), np.nan)
            full_mu[inp.row] = mu_of
            lab, mu_of = full, full_mu
        if as_frame:
            out = pd.DataFrame({schema.PART_ID: lab, "mu": mu_of}, index=index)
        else:
            out = pd.Series(lab, index=index, name=schema.PART_ID)
        out.attrs = self._attrs("labels", self._params_with(
            mu=mu, min_hole=min_hole, min_part=min_part))
        out.attrs["soid_geo"]["mu_used"] = used
        return out

    # -- diagram -------------------------------------------------------------
    def diagram(self, mu: Union[float, str] = "auto", *, min_hole: Optional[float] = None,
                min_part: Optional[float] = None,
                progress: ProgressArg = None) -> gpd.GeoDataFrame:
        """The kept triangles; see :meth:`SoidAccessor.diagram`."""
        (mu,) = check_mus(mu, allow_list=False)
        check_sizes(min_hole, min_part)
        inp = self._inp
        tick = _Ticker(progress, "diagram", inp.groups, 1)
        spec = schema.diagram_columns(inp.keys)
        frames, geoms = [], []
        for g, grp in enumerate(inp.groups):
            for _, r in self._reconstructions(grp, [mu], min_hole, min_part):
                if r is not None and len(r.kept_triangles):
                    tri = r.kept_triangles
                    rec: dict = {k: [v] * len(tri) for k, v in zip(inp.keys, grp.key)}
                    # the core's own part id and threshold of each kept face
                    rec.update(mu=np.full(len(tri), r.mu), part_id=r.kept_face_part,
                               face_mu=r.kept_face_mu)
                    frames.append(pd.DataFrame(rec, columns=[n for n, _ in spec]))
                    geoms.append(_triangles(inp, grp, tri))
                tick(g, grp, mu, r)
        frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=[n for n, _ in spec])
        frame = typed(frame, spec, inp.key_frame)
        shapes = np.concatenate(geoms) if geoms else np.empty(0, dtype=object)
        out = gpd.GeoDataFrame(frame, geometry=gpd.GeoSeries(shapes, crs=inp.crs), crs=inp.crs)
        out.attrs = self._attrs("diagram", self._params_with(
            mu=mu, min_hole=min_hole, min_part=min_part))
        return out

    # -- irregularities ------------------------------------------------------
    def irregularities(self, mu: Union[float, str] = "auto", *,
                       min_hole: Optional[float] = None, min_part: Optional[float] = None,
                       progress: ProgressArg = None) -> gpd.GeoDataFrame:
        """Free edges, non-manifold and uncovered points; see the accessor's method."""
        (mu,) = check_mus(mu, allow_list=False)
        check_sizes(min_hole, min_part)
        inp = self._inp
        tick = _Ticker(progress, "irregularities", inp.groups, 1)
        spec = schema.irregularity_columns(inp.keys)
        frames, geoms = [], []
        index = inp.index
        for g, grp in enumerate(inp.groups):
            for _, r in self._reconstructions(grp, [mu], min_hole, min_part):
                if r is not None:
                    frame, geom = _irregularity_rows(inp, grp, r, spec)
                    frames.append(frame)
                    geoms.append(geom)
                tick(g, grp, mu, r)
        frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=[n for n, _ in spec])
        frame = typed(frame, spec, inp.key_frame)
        if len(frame):
            frame["row"] = pd.array(frame["row"].tolist(), dtype=index.dtype)
        shapes = np.concatenate(geoms) if geoms else np.empty(0, dtype=object)
        out = gpd.GeoDataFrame(frame, geometry=gpd.GeoSeries(shapes, crs=inp.crs), crs=inp.crs)
        out.attrs = self._attrs("irregularities", self._params_with(
            mu=mu, min_hole=min_hole, min_part=min_part))
        return out

    # -- spectrum ------------------------------------------------------------
    def spectrum(self, mus: Optional[Sequence[float]] = None, *,
                 progress: ProgressArg = None) -> pd.DataFrame:
        """The mu-spectrum per group; see :meth:`SoidAccessor.spectrum`."""
        inp = self._inp
        tick = _Ticker(progress, "spectrum", inp.groups, 1)
        spec = schema.spectrum_columns(inp.keys)
        frames, notes = [], []
        for g, grp in enumerate(inp.groups):
            d = self._diagram(grp)
            if d is None:
                notes.append(f"group {grp.label}: no diagram ({grp.error})")
            else:
                prof = d.profile(mus)
                rec = {k: [v] * len(prof["mu"]) for k, v in zip(inp.keys, grp.key)}
                rec.update({k: prof[k] for k in ("mu", "n_parts", "n_holes", "n_free",
                                                 "n_nonman", "n_uncov")})
                rec.update(d.marks())
                frames.append(pd.DataFrame(rec, columns=[n for n, _ in spec]))
            tick(g, grp)
        frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=[n for n, _ in spec])
        frame = typed(frame, spec, inp.key_frame)
        frame.attrs = self._attrs("spectrum", self._params_with(
            mus=None if mus is None else np.asarray(mus, dtype=float).tolist()))
        frame.attrs["soid_geo"]["notes"] += notes
        return frame


def _outline_rows(inp, grp, mu_in, r, planar, explode, carto=None):
    """Records and geometries of one group at one mu (one row, or one per part)."""
    carto = carto or {}
    ranges = carto.get("ranges", False)
    base = {k: v for k, v in zip(inp.keys, grp.key)}
    base["mu"] = r.mu if r is not None else (np.nan if mu_in == "auto" else mu_in)
    base["n_skipped"] = grp.n_skipped
    irr = r.irregularities if r is not None else {}
    tail = {k: int(irr.get(k, 0)) for k in ("n_free", "n_nonman", "n_uncov")}
    # What the result says of itself (mu_rule, covered, n_outliers, n_bridges, status).
    tail.update(mu_rule=getattr(r, "mu_rule", "auto" if mu_in == "auto" else "given"),
                covered=float(getattr(r, "covered", 0.0)),
                n_outliers=int(getattr(r, "n_outliers", 0)),
                n_bridges=int(getattr(r, "n_bridges", 0)))
    status_ok = getattr(r, "status", schema.STATUS_OK)
    if r is None or r.n_parts == 0:
        reason = grp.error or (
            f"no face kept at mu={r.mu:.4g} (every point is covered from "
            f"mu={grp.diagram.critical_mu:.4g})"
        )
        rec = dict(base, n_points=len(grp.xy), n_parts=0, n_holes=0, area_m2=np.nan,
                   perim_m=np.nan, status=schema.status_empty(reason), **tail)
        if planar:
            rec.update(area=np.nan, perim=np.nan)
        if ranges:
            rec.update(_ranges(inp, grp, range_records(len(grp.xy), r), carto) if len(grp.xy)
                       else {"eoo_km2": np.nan, "aoo_km2": np.nan})
        if explode:
            rec[schema.PART_ID] = -1
        return [rec], [MultiPolygon() if not explode else shapely.Polygon()]
    rings, xy, moved = _cartographic(grp, r, carto)
    ll = grp.source_lonlat(inp.crs) if inp.crs is not None and not moved else None
    a_m2, p_m, a_pl, p_pl = measures(xy, rings, inp.crs, lonlat=ll)
    # Moved vertices valid in the working plane: check them in the source CRS
    # too unless that is the working plane.
    check = not _same_plane(grp)
    if not explode:
        rec = dict(base, n_points=len(grp.xy), n_parts=r.n_parts, n_holes=r.n_holes,
                   area_m2=float(a_m2.sum()), perim_m=float(p_m.sum()),
                   status=status_ok, **tail)
        if planar:
            rec.update(area=float(a_pl.sum()), perim=float(p_pl.sum()))
        if ranges:
            rec.update(_ranges(inp, grp, range_records(len(grp.xy), r), carto))
        return [rec], [outline_multipolygon(xy, rings, _is_lonlat(inp), check or moved)]
    parts = part_polygons(xy, rings, _is_lonlat(inp))
    n_holes = rings.n_holes()
    records, geoms = [], []
    counts = np.bincount(r.labels[r.labels >= 0], minlength=r.n_parts)
    for pid, geom in enumerate(parts):
        rec = dict(base, n_points=int(counts[pid]), n_parts=1,
                   n_holes=int(n_holes[pid]), area_m2=a_m2[pid],
                   perim_m=p_m[pid], status=status_ok, **tail)
        rec[schema.PART_ID] = pid
        if planar:
            rec.update(area=a_pl[pid], perim=p_pl[pid])
        if ranges:
            rec.update(_ranges(inp, grp, np.flatnonzero(r.labels == pid), carto))
        records.append(rec)
        geoms.append(geom if not (check or moved) else repair(geom))
    return records, geoms


def _irregularity_rows(inp, grp, r, spec):
    """The irregularity rows of one group at one mu, and their geometries."""
    irr = r.irregularities
    fe = np.asarray(irr["free_edges"], dtype=np.int64).reshape(-1, 2)
    lines = _segments(inp, grp, fe)
    kinds, first = ["free_edge"] * len(fe), [fe[:, 0]]
    pts = []
    for kind, key in (("nonmanifold", "nonmanifold_vertices"),
                      ("uncovered", "uncovered_points"), ("outlier", "outliers")):
        idx = np.asarray(irr.get(key, []), dtype=np.int64)
        kinds += [kind] * len(idx)
        first.append(idx)
        pts.append(idx)
    pidx = np.concatenate(pts)
    first = np.concatenate(first)
    glob = grp.points[first]
    rec = {k: [v] * len(first) for k, v in zip(inp.keys, grp.key)}
    rec.update(mu=np.full(len(first), r.mu), kind=kinds,
               row=np.asarray(inp.index[inp.row[glob]], dtype=object),
               point=inp.point[glob])
    frame = pd.DataFrame(rec, columns=[n for n, _ in spec])
    return frame, np.concatenate([lines, shapely.points(grp.xy[pidx])])


class SoidAccessor:
    """``.soid``: sphere-of-influence outlines of a point layer.

    Registered on :class:`geopandas.GeoDataFrame` and
    :class:`geopandas.GeoSeries` when :mod:`soid_geo` is imported.  Every
    method takes the same keyword-only options:

    by : str, list of str, or array-like, optional
        Group key column(s) (on a GeoSeries: the group values).  Each group
        gets its own projection centre, Diagram and, for ``mu="auto"``, its
        own mu.  Null keys form a group of their own.
    min_hole, min_part : float, optional
        Close holes / drop parts smaller than this many r^2 (see
        :meth:`soid_geo.Diagram.reconstruct`; defaults: off for a numeric
        mu, 8 and 0 for "auto").
    snap : float, default 0
        Merge points closer than this, in metres for layers with a CRS (the
        layer's units without one).
    crs : CRS-like, optional
        Projected CRS to compute the diagram in instead of the automatic
        choice.  Output stays in the layer's CRS.
    outlier_factor : float or None, default 4
        Outlier policy of ``mu="auto"`` (see :class:`soid_geo.Diagram`).
    progress : callable, optional
        ``progress(fraction, message)``, called with 0 first, then after
        each group and mu, the last time with 1 (see the module notes).

    Repeated calls on the same frame with the same ``by``, ``snap``, ``crs``
    and ``outlier_factor`` reuse its Diagrams (see the module notes);
    :meth:`prepare` makes that explicit.
    """

    def __init__(self, obj):
        if isinstance(obj, gpd.GeoDataFrame):
            if obj._geometry_column_name not in obj.columns:
                raise AttributeError(
                    "the .soid accessor needs an active geometry column: "
                    "set one with gdf.set_geometry('column')"
                )
        elif isinstance(obj, gpd.GeoSeries):
            pass
        elif isinstance(obj, pd.Series) and isinstance(obj.dtype, gpd.array.GeometryDtype):
            obj = gpd.GeoSeries(obj)
        else:
            raise AttributeError(
                "the .soid accessor works on GeoDataFrames and GeoSeries; build one with "
                "geopandas.GeoDataFrame(df, geometry=geopandas.points_from_xy(df.x, df.y))"
            )
        self._obj = obj

    # -- preparing -----------------------------------------------------------
    def prepare(self, *, by: ByArg = None, snap: float = 0.0, crs: CRSArg = None,
                outlier_factor: Optional[float] = DEFAULT_OUTLIER_FACTOR) -> "PreparedLayer":
        """The layer ready to outline many times: groups, frames, Diagrams built once.

        Parameters
        ----------
        by, snap, crs, outlier_factor
            See :class:`SoidAccessor`.

        Returns
        -------
        PreparedLayer
            With the methods ``outline``, ``labels``, ``diagram``,
            ``irregularities`` and ``spectrum`` of the accessor, minus these
            options.  Each group is triangulated once, on first use.

        Raises
        ------
        GeometryTypeError, InvalidParameterError, CRSError, ExtentError
            As the methods do, but now, before any triangulation.

        Examples
        --------
        >>> import geopandas as gpd, soid_geo
        >>> gdf = gpd.read_file("sample_data/quartic_samples.gpkg", layer="r0_010")
        >>> layer = gdf.soid.prepare()
        >>> layer.outline(mu=1.0)[["n_parts", "n_holes"]].values.tolist()
        [[2, 0]]
        >>> layer.irregularities(mu=1.0).empty, layer.n_built
        (True, 1)
        """
        return _prepared(self._obj, by, snap, crs, outlier_factor)

    def _input(self, by, snap, crs, outlier_factor, build=True):
        layer = self.prepare(by=by, snap=snap, crs=crs, outlier_factor=outlier_factor)
        if build:
            for grp in layer._inp.groups:
                layer._diagram(grp)
        return layer._inp

    def _reconstructions(self, grp, mus, min_hole, min_part):
        for mu in mus:
            if grp.diagram is None:
                yield mu, None
            else:
                yield mu, grp.reconstruct(mu, min_hole, min_part)

    # -- outline -------------------------------------------------------------
    def outline(self, mu: MuArg = "auto", *, by: ByArg = None, min_hole: Optional[float] = None,
                min_part: Optional[float] = None, snap: float = 0.0, crs: CRSArg = None,
                explode: bool = False,
                outlier_factor: Optional[float] = DEFAULT_OUTLIER_FACTOR,
                progress: ProgressArg = None,
                grow: Any = None, smooth: Any = None, ranges: bool = False,
                aoo_cell: float = 2000.0, aoo_grid: str = "fixed",
                on_group_error: str = "empty") -> gpd.GeoDataFrame:
        """Outline the points as (Multi)Polygons with holes.

        Parameters
        ----------
        mu : float, "auto", or list of them, default "auto"
            Scaling of the spheres of influence.  A list gives one row per mu
            (per group), all from one Diagram per group.
        explode : bool, default False
            One row per part (``part_id`` as in :meth:`labels`) instead of
            one MultiPolygon per group; an empty group keeps one row with
            ``part_id`` -1.
        grow : bool, float or str, optional
            ``True``: push the outline outward by the offset that makes its
            area unbiased (the exact outline runs through the outermost
            points, inside the true boundary); a number: that distance in
            metres of the working frame (layer units without CRS);
            ``"<k>x"``: k times the local point spacing.  Capped at 0.45 of
            the gap to any other boundary: parts never merge, holes never
            close.
        smooth : bool or float, optional
            ``True`` (or a Gaussian width in local spacings, default 1): a
            smooth boundary with at most half the vertices that still covers
            every covered point.  Combines with ``grow``.
        ranges : bool, default False
            Add ``eoo_km2`` and ``aoo_km2`` (IUCN Red List criterion B) of
            the points: see :func:`soid_geo.geo.ranges.range_measures`.
        aoo_cell : float, default 2000
            AOO grid cell size in metres.
        aoo_grid : {"fixed", "min"}, default "fixed"
            AOO grid with its origin fixed, or the minimum over 16 shifts.
        on_group_error : {"empty", "raise"}, default "empty"
            A group that cannot be outlined (too few or collinear points,
            spread over more than a hemisphere) gives a row with an empty
            geometry and the reason in ``status``, the other groups are
            outlined, and one warning counts such rows; ``"raise"`` raises
            the group's error instead, before any outline is made.
        by, min_hole, min_part, snap, crs, outlier_factor, progress
            See :class:`SoidAccessor`.

        Returns
        -------
        geopandas.GeoDataFrame
            In the layer's CRS, columns as :func:`soid_geo.core.schema.outline_columns`,
            provenance in ``attrs["soid_geo"]``.  Per exploded row ``n_points``
            counts the points labelled with the part; irregularity counts are
            the group's.

        Raises
        ------
        GeometryTypeError
            Geometries other than Point and MultiPoint.
        InvalidMuError, InvalidParameterError
            Bad options.
        ExtentError
            A group spreads over more than a hemisphere (split it with by=).

        Examples
        --------
        The quartic sample (no CRS: planar ``area`` in its own units) has
        two components and no hole, which mu = 1 recovers; at mu = 0.9 a
        part breaks off and false holes open:

        >>> import geopandas as gpd, soid_geo
        >>> gdf = gpd.read_file("sample_data/quartic_samples.gpkg", layer="r0_010")
        >>> out = gdf.soid.outline(mu=[0.9, 1.0])
        >>> out[["mu", "n_parts", "n_holes", "n_uncov", "status"]].values.tolist()
        [[0.9, 3, 42, 0, 'ok'], [1.0, 2, 0, 0, 'ok']]
        >>> parts = gdf.soid.outline(mu=1.0, explode=True)
        >>> parts[["part_id", "n_points"]].values.tolist()
        [[0, 1601], [1, 213]]
        """
        check_mus(mu)
        check_options(snap, outlier_factor, explode)
        _check_progress(progress)
        check_carto(grow, smooth, ranges, aoo_cell, aoo_grid)
        _check_group_policy(on_group_error)
        return self.prepare(by=by, snap=snap, crs=crs, outlier_factor=outlier_factor).outline(
            mu, min_hole=min_hole, min_part=min_part, explode=explode, progress=progress,
            grow=grow, smooth=smooth, ranges=ranges, aoo_cell=aoo_cell, aoo_grid=aoo_grid,
            on_group_error=on_group_error)

    # -- labels --------------------------------------------------------------
    def labels(self, mu: Union[float, str] = "auto", *, by: ByArg = None,
               min_hole: Optional[float] = None, min_part: Optional[float] = None,
               snap: float = 0.0, crs: CRSArg = None,
               outlier_factor: Optional[float] = DEFAULT_OUTLIER_FACTOR, as_frame: bool = False,
               progress: ProgressArg = None) -> Union[pd.Series, pd.DataFrame]:
        """Part id of each input point at ``mu``, -1 where no part covers it.

        The ids are those of ``outline(..., explode=True)`` (per group with
        ``by=``).  A point on two touching parts gets the lower part id.
        Points of null or empty geometries and uncovered points get -1; an
        outlier left out by ``mu="auto"`` gets the id of the part it falls
        in, -1 outside every part.

        Parameters
        ----------
        as_frame : bool, default False
            Return a DataFrame with ``part_id`` and ``mu``, the mu used for
            the point's group (the automatic one for ``"auto"``; NaN where the
            group has no diagram or the row no point).
        by, min_hole, min_part, snap, crs, outlier_factor, progress
            See :class:`SoidAccessor`.

        Returns
        -------
        pandas.Series of int64 (or DataFrame with ``as_frame=True``)
            Aligned with the layer's index when every geometry is a Point (or
            null/empty); with a (row, point) MultiIndex, one entry per point,
            as soon as a row is a MultiPoint (null/empty rows then have no
            entry).  ``attrs["soid_geo"]["mu_used"]`` maps each group's
            label (as in ``working_crs``) to the mu used (None without a
            diagram).

        Examples
        --------
        >>> import geopandas as gpd, soid_geo
        >>> gdf = gpd.read_file("sample_data/quartic_samples.gpkg", layer="r0_010")
        >>> gdf.soid.labels(mu=1.0).value_counts().sort_index().to_dict()
        {0: 1601, 1: 213}

        Each country gets its own automatic mu:

        >>> countries = gpd.read_file("sample_data/country_samples.gpkg")
        >>> lab = countries.soid.labels(mu="auto", by="name", as_frame=True)
        >>> lab.groupby(countries.name).mu.first().round(3).to_dict()
        {'Cyprus': 1.0, 'Dem. Rep. Congo': 1.042, 'Mexico': 1.0, 'Spain': 1.0}
        >>> lab.attrs["soid_geo"]["mu_used"]["name='Spain'"]
        1.0
        """
        check_mus(mu, allow_list=False)
        check_options(snap, outlier_factor)
        _check_progress(progress)
        return self.prepare(by=by, snap=snap, crs=crs, outlier_factor=outlier_factor).labels(
            mu, min_hole=min_hole, min_part=min_part, as_frame=as_frame, progress=progress)

    # -- diagram -------------------------------------------------------------
    def diagram(self, mu: Union[float, str] = "auto", *, by: ByArg = None,
                min_hole: Optional[float] = None, min_part: Optional[float] = None,
                snap: float = 0.0, crs: CRSArg = None,
                outlier_factor: Optional[float] = DEFAULT_OUTLIER_FACTOR,
                progress: ProgressArg = None) -> gpd.GeoDataFrame:
        """The kept Delaunay triangles at ``mu``, for display.

        Returns
        -------
        geopandas.GeoDataFrame
            One triangle per row (split at the antimeridian where a lon/lat
            triangle crosses it), columns as
            :func:`soid_geo.core.schema.diagram_columns`: ``part_id`` (the part
            the triangle belongs to, as in :meth:`labels`) and ``face_mu``
            (the mu from which it is kept; for ``mu="auto"`` with outliers,
            its threshold in the outlier-free triangulation).

        Examples
        --------
        The Helsinki buildings (lon/lat) at the automatic mu: every kept
        triangle has its threshold, at most the mu used:

        >>> import geopandas as gpd, soid_geo
        >>> gdf = gpd.read_file("sample_data/helsinki_buildings.gpkg")
        >>> tri = gdf.soid.diagram(mu="auto")
        >>> list(tri.columns)
        ['mu', 'part_id', 'face_mu', 'geometry']
        >>> bool((tri.face_mu <= tri.mu).all()), tri.part_id.unique().tolist()
        (True, [0])
        """
        check_mus(mu, allow_list=False)
        check_options(snap, outlier_factor)
        _check_progress(progress)
        return self.prepare(by=by, snap=snap, crs=crs, outlier_factor=outlier_factor).diagram(
            mu, min_hole=min_hole, min_part=min_part, progress=progress)

    # -- irregularities ------------------------------------------------------
    def irregularities(self, mu: Union[float, str] = "auto", *, by: ByArg = None,
                       min_hole: Optional[float] = None, min_part: Optional[float] = None,
                       snap: float = 0.0, crs: CRSArg = None,
                       outlier_factor: Optional[float] = DEFAULT_OUTLIER_FACTOR,
                       progress: ProgressArg = None) -> gpd.GeoDataFrame:
        """Free edges, non-manifold vertices, uncovered points and outliers at ``mu``.

        Returns
        -------
        geopandas.GeoDataFrame
            Columns as :func:`soid_geo.core.schema.irregularity_columns`: ``kind``
            (``free_edge`` LineStrings, split at the antimeridian in lon/lat;
            ``nonmanifold``, ``uncovered`` and ``outlier`` Points), ``row``
            (input row label; a free edge's first end) and ``point`` (within
            a MultiPoint row).

        Examples
        --------
        Below mu = 1 the quartic sample is not regular yet:

        >>> import geopandas as gpd, soid_geo
        >>> gdf = gpd.read_file("sample_data/quartic_samples.gpkg", layer="r0_010")
        >>> gdf.soid.irregularities(mu=0.8).kind.value_counts().to_dict()
        {'free_edge': 178, 'nonmanifold': 167, 'uncovered': 15}
        >>> len(gdf.soid.irregularities(mu=1.0))
        0
        """
        check_mus(mu, allow_list=False)
        check_options(snap, outlier_factor)
        _check_progress(progress)
        return self.prepare(by=by, snap=snap, crs=crs,
                            outlier_factor=outlier_factor).irregularities(
            mu, min_hole=min_hole, min_part=min_part, progress=progress)

    # -- spectrum ------------------------------------------------------------
    def spectrum(self, mus: Optional[Sequence[float]] = None, *, by: ByArg = None,
                 snap: float = 0.0, crs: CRSArg = None,
                 outlier_factor: Optional[float] = DEFAULT_OUTLIER_FACTOR,
                 progress: ProgressArg = None) -> pd.DataFrame:
        """Critical mu, automatic mu and the irregularities along mu, per group.

        Parameters
        ----------
        mus : array_like, optional
            The mu values to evaluate (default: around the critical and the
            automatic mu, see :meth:`soid_geo.Diagram.profile`).
        by, snap, crs, outlier_factor, progress
            See :class:`SoidAccessor` (``progress`` is called per group).

        Returns
        -------
        pandas.DataFrame
            One row per (group, mu), columns as
            :func:`soid_geo.core.schema.spectrum_columns`; ``crit_mu``,
            ``auto_mu`` (what ``mu="auto"`` chooses), ``auto_rule``,
            ``auto_scale`` and ``paper_mu`` (the paper's rule) repeat on the
            group's rows (:meth:`soid_geo.Diagram.marks`).  Groups without a diagram
            (too few or degenerate points) are left out and listed in
            ``attrs["soid_geo"]["notes"]``.

        Examples
        --------
        >>> import geopandas as gpd, soid_geo
        >>> gdf = gpd.read_file("sample_data/quartic_samples.gpkg", layer="r0_010")
        >>> s = gdf.soid.spectrum([0.9, 1.0, 1.5])
        >>> s.mu.tolist(), s.n_parts.tolist(), s.n_holes.tolist(), s.n_nonman.tolist()
        ([0.9, 1.0, 1.5], [3, 2, 2], [42, 0, 0], [8, 0, 0])
        >>> s.crit_mu.iloc[0].round(3).item(), s.auto_mu.iloc[0].item()  # 1 is regular
        (0.853, 1.0)
        >>> s.auto_rule.iloc[0], s.auto_scale.iloc[0], s.paper_mu.iloc[0].item()
        ('regular', 'nn', 1.0)
        """
        check_options(snap, outlier_factor)
        _check_progress(progress)
        return self.prepare(by=by, snap=snap, crs=crs, outlier_factor=outlier_factor).spectrum(
            mus, progress=progress)

    # -- explore -------------------------------------------------------------
    def explore(self, mu: Union[float, str] = 1.0, *, by: ByArg = None, snap: float = 0.0,
                crs: CRSArg = None, widgets: bool = True, basemap: Optional[str] = "auto",
                attribution: Optional[str] = None) -> Any:
        """Explore mu on a web map: a live slider, jumps between topology changes, the spectrum.

        Delegates to :class:`soid_geo.geo.explore.Explorer` (see there): each
        group's Diagram is built once; the browser draws the region at any
        mu from the faces' thresholds.  In Jupyter the returned object shows
        itself as a widget (``pip install soid_geo[explore]``);
        ``.save("outline.html")`` writes it as one page that works offline;
        ``widgets=False`` gives the object alone.

        Examples
        --------
        >>> import numpy as np, geopandas as gpd, soid_geo
        >>> xy = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
        >>> ex = gpd.GeoSeries(gpd.points_from_xy(*xy.T)).soid.explore(0.6, widgets=False)
        >>> ex.next_change(), ex.counts["n_parts"]
        (0.7071067811865476, 1)
        """
        from .explore import Explorer

        return Explorer(self._obj, mu, by=by, snap=snap, crs=crs, widgets=widgets,
                        basemap=basemap, attribution=attribution)


def _triangles(inp, grp, tri):
    xy = grp.xy[tri]  # (k, 3, 2), source coordinates by index
    polys = shapely.polygons(xy)
    if _is_lonlat(inp):
        lon = xy[:, :, 0]
        cross = np.flatnonzero(np.abs(lon - np.roll(lon, 1, axis=1)).max(axis=1) > 180.0)
        for i in cross:  # only the few triangles straddling the antimeridian
            polys[i] = antimeridian.lonlat_polygon(xy[i])
    return polys


def _segments(inp, grp, edges):
    a, b = grp.xy[edges[:, 0]], grp.xy[edges[:, 1]]
    if _is_lonlat(inp):
        return antimeridian.lonlat_segments(a, b)
    return shapely.linestrings(np.stack([a, b], axis=1))


def _register():
    # pandas' own accessor registry (geopandas has none of its own): the
    # accessor refuses (AttributeError) anything that is not geometry.
    pd.api.extensions.register_dataframe_accessor("soid")(SoidAccessor)
    pd.api.extensions.register_series_accessor("soid")(SoidAccessor)


_register()
