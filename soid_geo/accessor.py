"""The ``.soid`` accessor on GeoDataFrames and GeoSeries.

Importing :mod:`soid_geo` (with geopandas installed) registers it::

    import soid_geo
    out = gdf.soid.outline(mu=1.0)             # one row, a MultiPolygon
    out = gdf.soid.outline(mu="auto", by="species")
    gdf.geometry.soid.outline(mu=1.0)          # the same on a GeoSeries

The accessor only validates and delegates: each group of points is projected
into a conformal metric frame (:mod:`soid_geo.crs`), outlined by the core
(:class:`soid_geo.Diagram`, built once per group and reused for every mu),
and the rings are turned back into geometry from the *source* coordinates by
index, so output vertices are exactly input points (lon/lat output is split
at the antimeridian and closed along a contained pole by
:mod:`soid_geo.antimeridian`).  Every output follows :mod:`soid_geo.schema`.

Input handling: Point and MultiPoint geometries (MultiPoints are exploded
into their points); Z dropped (noted in ``attrs``); null and empty
geometries skipped and counted in ``n_skipped``; any other geometry type
raises :class:`~soid_geo.errors.GeometryTypeError`; a group too small or
degenerate gives an empty geometry and the reason in ``status``.

Units: ``snap`` is in the working frame's units, that is metres for layers
with a CRS (lon/lat layers are projected to metres), the layer's own units
for a layer without CRS.  ``min_hole`` and ``min_part`` are multiples of
r^2, r the local nearest-neighbour radius, so they need no units.

Examples
--------
>>> import numpy as np, geopandas as gpd, soid_geo
>>> xy = np.mgrid[0:10, 0:10].reshape(2, -1).T * 100.0 + [500000.0, 6650000.0]
>>> gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T), crs="EPSG:32635")
>>> out = gdf.soid.outline(mu=1.0)
>>> out[["n_points", "n_parts", "n_holes", "status"]].to_dict("records")
[{'n_points': 100, 'n_parts': 1, 'n_holes': 0, 'status': 'ok'}]
>>> round(out.area_m2[0] / 1e4)  # 900 m x 900 m, geodesic, in m^2 / 1e4
81
"""

import logging
from dataclasses import dataclass, field
from typing import List, Optional

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely
from shapely.geometry import MultiPolygon

from . import antimeridian, schema
from .core import Diagram, validate_mu
from .core.tuning import DEFAULT_OUTLIER_FACTOR
from .crs import as_crs, geodesic_area_perimeter, planar_area_perimeter, working_frame
from .errors import (
    DegenerateInputError,
    ExtentError,
    GeometryTypeError,
    InvalidMuError,
    InvalidParameterError,
    InvalidPointsError,
)
from .geometry import rings_to_polygons

__all__ = ["SoidAccessor"]

log = logging.getLogger("soid_geo")

_TYPE_NAMES = {
    1: "LineString", 2: "LinearRing", 3: "Polygon", 5: "MultiLineString",
    6: "MultiPolygon", 7: "GeometryCollection",
}
_POINT, _MULTIPOINT = 0, 4


def _version():
    from . import __version__

    return __version__


# ---------------------------------------------------------------------------
# preparing the input: points, groups, frames, diagrams


@dataclass
class _Group:
    key: tuple                      # values of the by= columns (empty without by=)
    label: str                      # printable key, for messages and provenance
    points: np.ndarray              # indices into the exploded point arrays
    n_skipped: int                  # null/empty rows of the group
    xy: np.ndarray                  # source coordinates of its points
    frame: object = None            # crs.WorkingFrame
    diagram: Optional[Diagram] = None
    error: Optional[str] = None     # why there is no diagram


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


def _geometries(obj):
    series = obj.geometry if isinstance(obj, gpd.GeoDataFrame) else obj
    return np.asarray(series.values, dtype=object)


def _check_types(geoms, index):
    ids = shapely.get_type_id(geoms)
    bad = ~np.isin(ids, (-1, _POINT, _MULTIPOINT))
    if bad.any():
        kinds, counts = np.unique(ids[bad], return_counts=True)
        found = ", ".join(f"{c} {_TYPE_NAMES.get(int(k), str(k))}" for k, c in zip(kinds, counts))
        first = index[np.flatnonzero(bad)[0]]
        raise GeometryTypeError(
            f"soid outlines point layers, but found {found} geometr"
            f"{'y' if bad.sum() == 1 else 'ies'} (first at row {first!r}) among "
            f"{len(geoms)} rows; turn them into points first, e.g. "
            "gdf.set_geometry(gdf.representative_point()), or select the point rows"
        )
    return ids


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
            raise InvalidParameterError(f"by= has {len(values)} values for {n} rows")
        name = getattr(by, "name", None) or "group"
        table = pd.DataFrame({name: values})
    else:
        names = [by] if isinstance(by, str) else list(by)
        if not isinstance(obj, gpd.GeoDataFrame):
            raise InvalidParameterError(
                "by= on a GeoSeries takes the group values (an array or Series), "
                "not column names; use gdf.soid.outline(by=...) on the GeoDataFrame"
            )
        missing = [b for b in names if b not in obj.columns]
        if missing:
            raise InvalidParameterError(
                f"by= column(s) {', '.join(map(repr, missing))} not in the layer; "
                f"its columns: {', '.join(map(str, obj.columns))}"
            )
        if obj.geometry.name in names:
            raise InvalidParameterError("by= cannot be the geometry column")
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


def _prepare(obj, *, by, snap, crs, outlier_factor, build=True):
    geoms = _geometries(obj)
    ids = _check_types(geoms, obj.index)
    notes = []
    if shapely.has_z(geoms).any():
        notes.append("Z coordinates dropped: outlines are 2-D (x, y)")
    xy, row = shapely.get_coordinates(geoms, return_index=True)
    finite = np.isfinite(xy).all(axis=1)
    if not finite.all():
        notes.append(f"{int((~finite).sum())} point(s) with NaN/infinite coordinates skipped")
        xy, row = xy[finite], row[finite]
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
    source_crs = as_crs(obj.crs)
    groups = []
    for g in range(n_groups):
        key_row = key_frame.iloc[g]
        members = order[bounds[g]:bounds[g + 1]]
        grp = _Group(tuple(key_row[k] for k in keys), _label(keys, key_row), members,
                     int(skipped[g]), xy[members])
        if build:
            _build(grp, source_crs, crs, snap, outlier_factor)
        groups.append(grp)
    for note in notes:
        log.info(note)
    multi = bool((ids == _MULTIPOINT).any())
    return _Input(obj, source_crs, xy, row, point, multi, keys, key_frame, groups, notes)


def _build(grp, source_crs, crs, snap, outlier_factor):
    if len(grp.xy) == 0:
        grp.error = "no points (every geometry of the group is null or empty)"
        return
    try:
        grp.frame = working_frame(grp.xy, source_crs, crs)
    except ExtentError as err:
        where = "" if grp.label == "all" else f"group {grp.label}: "
        raise ExtentError(f"{where}{err}") from err
    try:
        grp.diagram = Diagram(grp.frame.transform(grp.xy), snap=snap,
                              outlier_factor=outlier_factor)
    except (DegenerateInputError, InvalidPointsError) as err:
        grp.error = str(err)


def _mus(mu, allow_list=True):
    if isinstance(mu, (list, tuple, np.ndarray, pd.Series)):
        if not allow_list:
            raise InvalidMuError("this method takes one mu (a number or 'auto'), not a list")
        values = [validate_mu(m) for m in mu]
        if not values:
            raise InvalidMuError("mu list is empty: give at least one mu")
        return values
    return [validate_mu(mu)]


def _check_options(snap, outlier_factor, explode=False):
    if not isinstance(explode, (bool, np.bool_)):
        raise InvalidParameterError(f"explode must be True or False, got {explode!r}")
    try:
        snap = float(snap)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"snap must be a distance >= 0, got {snap!r}") from None
    return snap


# ---------------------------------------------------------------------------
# geometry and measures from rings, in source coordinates


def _is_lonlat(inp):
    return inp.crs is not None and inp.crs.is_geographic


def _part_geometries(inp, grp, rings):
    """One geometry per part (Polygon, or MultiPolygon where split), source coordinates."""
    if not rings:
        return []
    if _is_lonlat(inp):
        ring_list = [grp.xy[r] for part in rings for r in part]
        if antimeridian.needs_split(ring_list):
            return [
                antimeridian.lonlat_polygon(grp.xy[part[0]], [grp.xy[h] for h in part[1:]])
                for part in rings
            ]
    return list(rings_to_polygons(rings, grp.xy))


def _repair(geom):
    """Repair a part that is not valid in the source CRS (a guard).

    A part valid in the working plane is valid in the source CRS in practice
    (edges are short next to the curvature of the projection); should it not
    be, repair rather than return invalid geometry.
    """
    if geom.is_valid:
        return geom
    fixed = shapely.make_valid(geom)
    polys = [g for g in shapely.get_parts(fixed) if g.geom_type == "Polygon"]
    if geom.geom_type == "Polygon" and len(polys) == 1:
        return polys[0]
    return MultiPolygon(polys)


def _same_plane(grp):
    """True when the diagram was built on the source coordinates themselves.

    Then the geometry is the core's, valid by construction, and the validity
    guard (costly on many parts) is skipped.
    """
    return grp.frame is not None and grp.frame.kind in ("planar", "projected")


def _multipolygon(parts, check=True):
    polys = shapely.get_parts(np.asarray(parts, dtype=object)) if parts else []
    geom = shapely.multipolygons(polys) if len(polys) else MultiPolygon()
    return _repair(geom) if check else geom


def _measures(inp, grp, rings):
    if inp.crs is None:
        a, p = planar_area_perimeter(rings, grp.xy)
        return np.full(len(rings), np.nan), np.full(len(rings), np.nan), a, p
    a, p = geodesic_area_perimeter(rings, grp.xy, inp.crs)
    return a, p, None, None


# ---------------------------------------------------------------------------
# the accessor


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
    outlier_factor : float or None, default 3
        Outlier policy of ``mu="auto"`` (see :class:`soid_geo.Diagram`).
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

    # -- helpers -------------------------------------------------------------
    def _input(self, by, snap, crs, outlier_factor, build=True):
        snap = _check_options(snap, outlier_factor)
        return _prepare(self._obj, by=by, snap=snap, crs=crs, outlier_factor=outlier_factor,
                        build=build)

    def _attrs(self, inp, function, params):
        working = {
            g.label: (g.frame.description if g.frame is not None else None) for g in inp.groups
        }
        crs = inp.crs.to_string() if inp.crs is not None else None
        return {"soid_geo": schema.provenance(function, params, version=_version(),
                                              source_crs=crs, working_crs=working,
                                              notes=inp.notes)}

    def _reconstructions(self, grp, mus, min_hole, min_part):
        for mu in mus:
            if grp.diagram is None:
                yield mu, None
            else:
                yield mu, grp.diagram.reconstruct(mu, min_hole=min_hole, min_part=min_part)

    # -- outline -------------------------------------------------------------
    def outline(self, mu=1.0, *, by=None, min_hole=None, min_part=None, snap=0.0, crs=None,
                explode=False, outlier_factor=DEFAULT_OUTLIER_FACTOR):
        """Outline the points as (Multi)Polygons with holes.

        Parameters
        ----------
        mu : float, "auto", or list of them, default 1
            Scaling of the spheres of influence.  A list gives one row per mu
            (per group), all from one Diagram per group.
        explode : bool, default False
            One row per part (``part_id`` as in :meth:`labels`) instead of
            one MultiPolygon per group; an empty group keeps one row with
            ``part_id`` -1.
        by, min_hole, min_part, snap, crs, outlier_factor
            See :class:`SoidAccessor`.

        Returns
        -------
        geopandas.GeoDataFrame
            In the layer's CRS, columns as :func:`soid_geo.schema.outline_columns`,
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
        >>> import numpy as np, geopandas as gpd, soid_geo
        >>> xy = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
        >>> gdf = gpd.GeoDataFrame({"g": np.repeat(["a", "b"], 18)},
        ...                        geometry=gpd.points_from_xy(*xy.T))
        >>> out = gdf.soid.outline(mu=[1.0, 1.2], by="g")
        >>> out[["g", "mu", "n_parts", "area"]].values.tolist()
        [['a', 1.0, 1, 10.0], ['a', 1.2, 1, 10.0], ['b', 1.0, 1, 10.0], ['b', 1.2, 1, 10.0]]
        """
        mus = _mus(mu)
        _check_options(snap, outlier_factor, explode)
        inp = self._input(by, snap, crs, outlier_factor)
        planar = inp.crs is None
        cols = [n for n, _ in schema.outline_columns(inp.keys, planar=planar, explode=explode)]
        records, geoms = [], []
        for grp in inp.groups:
            for mu_in, r in self._reconstructions(grp, mus, min_hole, min_part):
                base = {k: v for k, v in zip(inp.keys, grp.key)}
                base["mu"] = r.mu if r is not None else (np.nan if mu_in == "auto" else mu_in)
                base["n_skipped"] = grp.n_skipped
                irr = r.irregularities if r is not None else {}
                tail = {k: int(irr.get(k, 0)) for k in ("n_free", "n_nonman", "n_uncov")}
                if r is None or r.n_parts == 0:
                    reason = grp.error or (
                        f"no face kept at mu={r.mu:.4g} (every point is covered from "
                        f"mu={grp.diagram.critical_mu:.4g})"
                    )
                    rec = dict(base, n_points=len(grp.xy), n_parts=0, n_holes=0,
                               area_m2=np.nan, perim_m=np.nan, status=schema.status_empty(reason),
                               **tail)
                    if planar:
                        rec.update(area=np.nan, perim=np.nan)
                    if explode:
                        rec[schema.PART_ID] = -1
                    records.append(rec)
                    geoms.append(MultiPolygon() if not explode else shapely.Polygon())
                    continue
                parts = _part_geometries(inp, grp, r.rings)
                a_m2, p_m, a_pl, p_pl = _measures(inp, grp, r.rings)
                if explode:
                    counts = np.bincount(r.labels[r.labels >= 0], minlength=r.n_parts)
                    for pid, geom in enumerate(parts):
                        rec = dict(base, n_points=int(counts[pid]), n_parts=1,
                                   n_holes=len(r.rings[pid]) - 1, area_m2=a_m2[pid],
                                   perim_m=p_m[pid], status=schema.STATUS_OK, **tail)
                        rec[schema.PART_ID] = pid
                        if planar:
                            rec.update(area=a_pl[pid], perim=p_pl[pid])
                        records.append(rec)
                        geoms.append(geom if _same_plane(grp) else _repair(geom))
                else:
                    rec = dict(base, n_points=len(grp.xy), n_parts=r.n_parts,
                               n_holes=r.n_holes, area_m2=float(a_m2.sum()),
                               perim_m=float(p_m.sum()), status=schema.STATUS_OK, **tail)
                    if planar:
                        rec.update(area=float(a_pl.sum()), perim=float(p_pl.sum()))
                    records.append(rec)
                    geoms.append(_multipolygon(parts, check=not _same_plane(grp)))
        frame = pd.DataFrame.from_records(records, columns=cols) if records else pd.DataFrame(
            columns=cols)
        frame = _typed(frame, schema.outline_columns(inp.keys, planar=planar, explode=explode),
                       inp.key_frame)
        out = gpd.GeoDataFrame(frame, geometry=gpd.GeoSeries(geoms, crs=inp.crs), crs=inp.crs)
        out.attrs = self._attrs(inp, "outline", {
            "mu": mu if not isinstance(mu, (np.ndarray, pd.Series)) else list(mu), "by": by,
            "min_hole": min_hole, "min_part": min_part, "snap": snap, "crs": crs,
            "explode": explode, "outlier_factor": outlier_factor})
        return out

    # -- labels --------------------------------------------------------------
    def labels(self, mu=1.0, *, by=None, min_hole=None, min_part=None, snap=0.0, crs=None,
               outlier_factor=DEFAULT_OUTLIER_FACTOR):
        """Part id of each input point at ``mu``, -1 where no part covers it.

        The ids are those of ``outline(..., explode=True)`` (per group with
        ``by=``).  A point on two touching parts gets the lower part id.
        Points of null or empty geometries, points left out as outliers
        (``mu="auto"``) and uncovered points get -1.

        Returns
        -------
        pandas.Series of int64
            Aligned with the layer's index when every geometry is a Point (or
            null/empty); with a (row, point) MultiIndex, one entry per point,
            as soon as a row is a MultiPoint (null/empty rows then have no
            entry).

        Examples
        --------
        >>> import numpy as np, geopandas as gpd, soid_geo
        >>> sq = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=float)
        >>> xy = np.vstack([sq, sq + [10, 0]])
        >>> gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T))
        >>> gdf.soid.labels(mu=1.0).tolist()
        [0, 0, 0, 0, 1, 1, 1, 1]
        """
        (mu,) = _mus(mu, allow_list=False)
        inp = self._input(by, snap, crs, outlier_factor)
        lab = np.full(len(inp.xy), -1, dtype=np.int64)
        for grp in inp.groups:
            for _, r in self._reconstructions(grp, [mu], min_hole, min_part):
                if r is not None:
                    lab[grp.points] = r.labels
        index = inp.obj.index
        if inp.multi:
            names = [index.name or "row", "point"]
            mi = pd.MultiIndex.from_arrays([index[inp.row], inp.point], names=names)
            out = pd.Series(lab, index=mi, name="part_id")
        else:
            full = np.full(len(index), -1, dtype=np.int64)
            full[inp.row] = lab
            out = pd.Series(full, index=index, name="part_id")
        out.attrs = self._attrs(inp, "labels", {
            "mu": mu, "by": by, "min_hole": min_hole, "min_part": min_part, "snap": snap,
            "crs": crs, "outlier_factor": outlier_factor})
        return out

    # -- diagram -------------------------------------------------------------
    def diagram(self, mu=1.0, *, by=None, min_hole=None, min_part=None, snap=0.0, crs=None,
                outlier_factor=DEFAULT_OUTLIER_FACTOR):
        """The kept Delaunay triangles at ``mu``, for display.

        Returns
        -------
        geopandas.GeoDataFrame
            One triangle per row (split at the antimeridian where a lon/lat
            triangle crosses it), columns as
            :func:`soid_geo.schema.diagram_columns`: ``part_id`` (the part
            the triangle belongs to) and ``face_mu`` (the mu from which it is
            kept; null for faces of the outlier-free triangulation of
            ``mu="auto"``).

        Examples
        --------
        >>> import numpy as np, geopandas as gpd, soid_geo
        >>> xy = np.mgrid[0:3, 0:3].reshape(2, -1).T.astype(float)
        >>> tri = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T)).soid.diagram(mu=1.0)
        >>> len(tri), float(tri.area.sum())
        (8, 4.0)
        """
        (mu,) = _mus(mu, allow_list=False)
        inp = self._input(by, snap, crs, outlier_factor)
        spec = schema.diagram_columns(inp.keys)
        frames, geoms = [], []
        for grp in inp.groups:
            for _, r in self._reconstructions(grp, [mu], min_hole, min_part):
                if r is None or len(r.kept_triangles) == 0:
                    continue
                tri = r.kept_triangles
                d = grp.diagram
                part = r.labels[tri].max(axis=1)
                fmu = _face_mu(tri, d.triangles, d.face_mu)
                g = _triangles(inp, grp, tri)
                rec = {k: [v] * len(tri) for k, v in zip(inp.keys, grp.key)}
                rec.update(mu=np.full(len(tri), r.mu), part_id=part, face_mu=fmu)
                frames.append(pd.DataFrame(rec, columns=[n for n, _ in spec]))
                geoms.append(g)
        frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=[n for n, _ in spec])
        frame = _typed(frame, spec, inp.key_frame)
        g = np.concatenate(geoms) if geoms else np.empty(0, dtype=object)
        out = gpd.GeoDataFrame(frame, geometry=gpd.GeoSeries(g, crs=inp.crs), crs=inp.crs)
        out.attrs = self._attrs(inp, "diagram", {
            "mu": mu, "by": by, "min_hole": min_hole, "min_part": min_part, "snap": snap,
            "crs": crs, "outlier_factor": outlier_factor})
        return out

    # -- irregularities ------------------------------------------------------
    def irregularities(self, mu=1.0, *, by=None, min_hole=None, min_part=None, snap=0.0,
                       crs=None, outlier_factor=DEFAULT_OUTLIER_FACTOR):
        """Free edges, non-manifold vertices, uncovered points and outliers at ``mu``.

        Returns
        -------
        geopandas.GeoDataFrame
            Columns as :func:`soid_geo.schema.irregularity_columns`: ``kind``
            (``free_edge`` LineStrings, split at the antimeridian in lon/lat;
            ``nonmanifold``, ``uncovered`` and ``outlier`` Points), ``row``
            (input row label; a free edge's first end) and ``point`` (within
            a MultiPoint row).

        Examples
        --------
        At mu = 0.6 the sides of a unit square are kept (1 / (1 + 1) <= 0.6)
        but not its diagonal (1.41 / 2 > 0.6): four free edges and no face, so
        no point is covered.

        >>> import numpy as np, geopandas as gpd, soid_geo
        >>> xy = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=float)
        >>> gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T))
        >>> gdf.soid.irregularities(mu=0.6).kind.value_counts().to_dict()
        {'free_edge': 4, 'uncovered': 4}
        """
        (mu,) = _mus(mu, allow_list=False)
        inp = self._input(by, snap, crs, outlier_factor)
        spec = schema.irregularity_columns(inp.keys)
        frames, geoms = [], []
        index = inp.obj.index
        for grp in inp.groups:
            for _, r in self._reconstructions(grp, [mu], min_hole, min_part):
                if r is None:
                    continue
                irr = r.irregularities
                fe = np.asarray(irr["free_edges"], dtype=np.int64).reshape(-1, 2)
                lines = _segments(inp, grp, fe)
                kinds, first = ["free_edge"] * len(fe), list(fe[:, 0])
                pts = []
                for kind, key in (("nonmanifold", "nonmanifold_vertices"),
                                  ("uncovered", "uncovered_points"), ("outlier", "outliers")):
                    idx = np.asarray(irr.get(key, []), dtype=np.int64)
                    kinds += [kind] * len(idx)
                    first += list(idx)
                    pts.append(idx)
                pidx = np.concatenate(pts)
                first = np.asarray(first, dtype=np.int64)
                glob = grp.points[first]
                rec = {k: [v] * len(first) for k, v in zip(inp.keys, grp.key)}
                rec.update(mu=np.full(len(first), r.mu), kind=kinds,
                           row=np.asarray(index[inp.row[glob]], dtype=object),
                           point=inp.point[glob])
                frames.append(pd.DataFrame(rec, columns=[n for n, _ in spec]))
                geoms.append(np.concatenate([lines, shapely.points(grp.xy[pidx])]))
        frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=[n for n, _ in spec])
        frame = _typed(frame, spec, inp.key_frame)
        if len(frame):
            frame["row"] = pd.array(frame["row"].tolist(), dtype=index.dtype)
        g = np.concatenate(geoms) if geoms else np.empty(0, dtype=object)
        out = gpd.GeoDataFrame(frame, geometry=gpd.GeoSeries(g, crs=inp.crs), crs=inp.crs)
        out.attrs = self._attrs(inp, "irregularities", {
            "mu": mu, "by": by, "min_hole": min_hole, "min_part": min_part, "snap": snap,
            "crs": crs, "outlier_factor": outlier_factor})
        return out

    # -- spectrum ------------------------------------------------------------
    def spectrum(self, mus=None, *, by=None, snap=0.0, crs=None,
                 outlier_factor=DEFAULT_OUTLIER_FACTOR):
        """Critical mu, automatic mu and the irregularities along mu, per group.

        Parameters
        ----------
        mus : array_like, optional
            The mu values to evaluate (default: around the critical and the
            automatic mu, see :meth:`soid_geo.Diagram.profile`).

        Returns
        -------
        pandas.DataFrame
            One row per (group, mu), columns as
            :func:`soid_geo.schema.spectrum_columns`; ``crit_mu`` and
            ``auto_mu`` repeat on the group's rows.  Groups without a diagram
            (too few or degenerate points) are left out and listed in
            ``attrs["soid_geo"]["notes"]``.

        Examples
        --------
        >>> import numpy as np, geopandas as gpd, soid_geo
        >>> xy = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
        >>> s = gpd.GeoSeries(gpd.points_from_xy(*xy.T)).soid.spectrum([0.5, 1.0])
        >>> s[["mu", "n_parts", "n_uncov", "crit_mu", "auto_mu"]].round(3).values.tolist()
        [[0.5, 0.0, 36.0, 0.707, 1.0], [1.0, 1.0, 0.0, 0.707, 1.0]]
        """
        inp = self._input(by, snap, crs, outlier_factor)
        spec = schema.spectrum_columns(inp.keys)
        frames = []
        for grp in inp.groups:
            d = grp.diagram
            if d is None:
                inp.notes.append(f"group {grp.label}: no diagram ({grp.error})")
                continue
            prof = d.profile(mus)
            rec = {k: [v] * len(prof["mu"]) for k, v in zip(inp.keys, grp.key)}
            rec.update({k: prof[k] for k in ("mu", "n_parts", "n_holes", "n_free", "n_nonman",
                                             "n_uncov")})
            rec.update(crit_mu=d.critical_mu, auto_mu=d.auto_mu())
            frames.append(pd.DataFrame(rec, columns=[n for n, _ in spec]))
        frame = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
            columns=[n for n, _ in spec])
        frame = _typed(frame, spec, inp.key_frame)
        frame.attrs = self._attrs(inp, "spectrum", {
            "mus": None if mus is None else np.asarray(mus, dtype=float).tolist(), "by": by,
            "snap": snap, "crs": crs, "outlier_factor": outlier_factor})
        return frame

    # -- explore -------------------------------------------------------------
    def explore(self, mu=1.0, *, by=None, snap=0.0, crs=None, widgets=True):
        """Explore mu interactively: a slider, jumps between topology changes, the spectrum.

        Delegates to :class:`soid_geo.explore.Explorer` (see there): each
        group's Diagram is built once, every new mu is a threshold query.  In
        Jupyter the returned object shows itself as an ipywidgets panel
        (``pip install soid_geo[explore]``); ``widgets=False`` gives the
        object alone.

        Examples
        --------
        >>> import numpy as np, geopandas as gpd, soid_geo
        >>> xy = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
        >>> ex = gpd.GeoSeries(gpd.points_from_xy(*xy.T)).soid.explore(0.6, widgets=False)
        >>> ex.next_change(), ex.counts["n_parts"]
        (0.7071067811865476, 1)
        """
        from .explore import Explorer

        return Explorer(self._obj, mu, by=by, snap=snap, crs=crs, widgets=widgets)


def _typed(frame, spec, key_frame):
    """Cast columns to the schema dtypes; keys keep the input's dtype."""
    for name, dtype in spec:
        if dtype is None:
            if name in key_frame.columns and len(frame):
                try:
                    frame[name] = frame[name].astype(key_frame[name].dtype)
                except (TypeError, ValueError):
                    pass
            continue
        frame[name] = frame[name].astype(dtype)
    return frame


def _face_mu(tri, all_tri, all_mu):
    """Threshold of each kept triangle, by matching vertex triples (NaN if absent)."""
    def keys(t):
        t = np.ascontiguousarray(np.sort(np.asarray(t, dtype=np.int64), axis=1))
        return t.view(np.dtype((np.void, 3 * 8))).ravel()

    ka, kt = keys(all_tri), keys(tri)
    order = np.argsort(ka)
    pos = np.minimum(np.searchsorted(ka[order], kt), len(ka) - 1)
    hit = ka[order][pos] == kt
    return np.where(hit, np.asarray(all_mu)[order][pos], np.nan)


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
