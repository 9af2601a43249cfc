"""Checks and output rows shared by the accessor and the dask scale-out.

One home for what both shells of a GeoDataFrame do the same way: the
keyword checks made before any work, the point-type check, and the pieces of
an outline row (part geometries in the source CRS, validity guard, measures,
column types, provenance).  :mod:`soid_geo.dask` reaches the geo layer only
through this module.

Examples
--------
>>> check_mus([1, "auto"])
[1.0, 'auto']
>>> check_options(snap=0.5, outlier_factor=None)
(0.5, None)
"""

from __future__ import annotations

from typing import Any, Iterable, List, Optional, Sequence, Tuple

import numpy as np
import pandas as pd
import shapely
from shapely.geometry import MultiPolygon

from ..core import schema, validate_mu
from ..core.diagram import check_number
from ..core.errors import GeometryTypeError, InvalidMuError, InvalidParameterError
from ..core.geometry import (
    RingArrays,
    flat_rings_to_multipolygon,
    flat_rings_to_polygons,
)
from ..core.lonlat import needs_split_flat
from . import antimeridian
from .crs import flat_geodesic_area_perimeter, flat_planar_area_perimeter

__all__ = [
    "POINT",
    "MULTIPOINT",
    "check_mus",
    "check_options",
    "check_carto",
    "carto_params",
    "check_sizes",
    "check_point_types",
    "check_group_columns",
    "needs_cut",
    "outline_multipolygon",
    "part_polygons",
    "repair",
    "multipolygon",
    "measures",
    "typed",
    "provenance_attrs",
]

#: shapely type ids of the geometries a point layer may hold (-1: missing).
POINT, MULTIPOINT = 0, 4
TYPE_NAMES = {
    1: "LineString", 2: "LinearRing", 3: "Polygon", 5: "MultiLineString",
    6: "MultiPolygon", 7: "GeometryCollection",
}


# ---------------------------------------------------------------------------
# keyword checks, before any work


def check_mus(mu: Any, allow_list: bool = True) -> List[Any]:
    """The mu values asked for, validated: a list even for one mu.

    Raises
    ------
    InvalidMuError
        A mu that is neither a number > 0 nor ``"auto"``, an empty list, or a
        list where one mu is expected.
    """
    if isinstance(mu, (list, tuple, np.ndarray, pd.Series)):
        if not allow_list:
            raise InvalidMuError("this method takes one mu (a number or 'auto'), not a list")
        values = [validate_mu(m) for m in mu]
        if not values:
            raise InvalidMuError("mu list is empty: give at least one mu")
        return values
    return [validate_mu(mu)]


def check_carto(grow: Any = None, smooth: Any = None, ranges: Any = False,
                aoo_cell: Any = 2000.0, aoo_grid: Any = "fixed") -> dict:
    """The grow / smooth / range options, checked (the core's own messages).

    Examples
    --------
    >>> check_carto(grow="0.5x", ranges=True)["aoo_grid"]
    'fixed'
    >>> check_carto(aoo_cell=0)
    Traceback (most recent call last):
    ...
    soid_geo.core.errors.InvalidParameterError: aoo_cell must be a cell size > 0 in metres, got 0
    """
    from ..core.cartography import parse_grow, parse_smooth
    from ..core.ranges import check_grid, validate_cell

    parse_grow(grow)
    parse_smooth(smooth)
    if not isinstance(ranges, (bool, np.bool_)):
        raise InvalidParameterError(f"ranges must be True or False, got {ranges!r}")
    return {"grow": grow, "smooth": smooth, "ranges": bool(ranges),
            "aoo_cell": validate_cell(aoo_cell), "aoo_grid": check_grid(aoo_grid)}


def carto_params(grow: Any, smooth: Any, ranges: Any, aoo_cell: float, aoo_grid: str) -> dict:
    """The provenance entries of the grow / smooth / range options (only those in use).

    Examples
    --------
    >>> carto_params(True, None, False, 2000.0, "fixed")
    {'grow': True, 'smooth': None}
    """
    out: dict = {}
    if grow or smooth:
        out.update(grow=grow, smooth=smooth)
    if ranges:
        out.update(ranges=True, aoo_cell=float(aoo_cell), aoo_grid=aoo_grid)
    return out


def check_options(snap: Any = 0.0, outlier_factor: Any = None, explode: Any = False,
                  min_hole: Any = None, min_part: Any = None) -> Tuple[float, Optional[float]]:
    """Validated ``(snap, outlier_factor)``; ``explode``, ``min_hole`` and ``min_part`` checked.

    Raises
    ------
    InvalidParameterError
        Naming the keyword and what it accepts, in the words of each shell
        (:mod:`soid_geo.core.messages`).
    """
    if not isinstance(explode, (bool, np.bool_)):
        raise InvalidParameterError.words("{p:explode} must be True or False, got {value!r}",
                                          value=explode)
    snap = check_number("snap", snap, what="a distance")
    if outlier_factor is not None:
        outlier_factor = check_number("outlier_factor", outlier_factor, minimum=1.0,
                                      strict=True, what="None or a number")
    check_sizes(min_hole, min_part)
    return snap, outlier_factor


def check_sizes(min_hole: Any, min_part: Any) -> None:
    """``min_hole`` and ``min_part``: None (the default) or a number >= 0, checked now."""
    for name, value in (("min_hole", min_hole), ("min_part", min_part)):
        if value is not None:
            check_number(name, value, what="None or a number")


def check_point_types(geoms: np.ndarray, index: Sequence) -> np.ndarray:
    """Shapely type ids of ``geoms``; refuse anything but points, multipoints and missing."""
    ids = shapely.get_type_id(geoms)
    bad = ~np.isin(ids, (-1, POINT, MULTIPOINT))
    if bad.any():
        kinds, counts = np.unique(ids[bad], return_counts=True)
        found = ", ".join(f"{c} {TYPE_NAMES.get(int(k), str(k))}" for k, c in zip(kinds, counts))
        first = index[np.flatnonzero(bad)[0]]
        raise GeometryTypeError.words(
            "soid outlines point layers, but found {found} geometr{y} (first at row "
            "{first!r}) among {n} rows; {a:to_points}", found=found,
            y="y" if bad.sum() == 1 else "ies", first=first, n=len(geoms))
    return ids


def check_group_columns(names: Iterable[str], columns: Sequence, geometry: str) -> List[str]:
    """``by=`` column names, checked against the layer's columns."""
    names = list(names)
    missing = [b for b in names if b not in columns]
    if missing:
        raise InvalidParameterError.words(
            "{p:by} column(s) {missing} not in the layer; its columns: {columns}",
            missing=", ".join(map(repr, missing)), columns=", ".join(map(str, columns)))
    if geometry in names:
        raise InvalidParameterError.words("{p:by} cannot be the geometry column")
    return names


# ---------------------------------------------------------------------------
# the pieces of an outline row


def needs_cut(xy: np.ndarray, f: RingArrays, lonlat: bool) -> bool:
    """True when lon/lat parts cross the antimeridian (and must be cut there)."""
    return lonlat and needs_split_flat(xy[f.vertices, 0], f.length)


def part_polygons(xy: np.ndarray, rings, lonlat: bool) -> list:
    """One geometry per part (Polygon, or MultiPolygon where split), in source coordinates.

    ``rings`` are the core's rings (per part ``[shell, hole, ...]`` as indices
    into ``xy``, or :class:`~soid_geo.core.geometry.RingArrays`); lon/lat parts that cross the
    antimeridian are split there.
    """
    f = RingArrays.of(rings)
    if not f.n_parts:
        return []
    if needs_cut(xy, f, lonlat):
        return [
            antimeridian.lonlat_polygon(xy[part[0]], [xy[h] for h in part[1:]])
            for part in f.lists()
        ]
    return list(flat_rings_to_polygons(f.vertices, f.length, f.part, xy))


def outline_multipolygon(xy: np.ndarray, f: RingArrays, lonlat: bool, check: bool):
    """All parts as one MultiPolygon, straight from the flat rings where no cut is needed.

    The same geometry as :func:`multipolygon` of :func:`part_polygons` (same
    parts, rings and vertices in the same order), without the per-part
    Polygon objects.
    """
    if not f.n_parts:
        return MultiPolygon()
    if needs_cut(xy, f, lonlat):
        return multipolygon(part_polygons(xy, f, lonlat), check=check)
    geom = flat_rings_to_multipolygon(f.vertices, f.length, f.part, xy)
    return repair(geom) if check else geom


def repair(geom):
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


def multipolygon(parts: list, check: bool = True):
    """The parts as one MultiPolygon (validity guarded unless ``check`` is False)."""
    polys = shapely.get_parts(np.asarray(parts, dtype=object)) if len(parts) else []
    geom = shapely.multipolygons(polys) if len(polys) else MultiPolygon()
    return repair(geom) if check else geom


def measures(xy: np.ndarray, rings, crs, lonlat: Optional[np.ndarray] = None) -> tuple:
    """Per part ``(area_m2, perim_m, area, perim)``: geodesic, or planar without a CRS.

    ``rings``: per part ``[shell, hole, ...]``, or :class:`~soid_geo.core.geometry.RingArrays`;
    ``lonlat``: ``xy`` already in lon/lat (``to_lonlat(xy, crs)``), if known.
    """
    f = RingArrays.of(rings)
    if crs is None:
        a, p = flat_planar_area_perimeter(f.vertices, f.length, f.part, f.n_parts, xy)
        return np.full(f.n_parts, np.nan), np.full(f.n_parts, np.nan), a, p
    a, p = flat_geodesic_area_perimeter(f.vertices, f.length, f.part, f.n_parts, xy, crs,
                                        lonlat=lonlat)
    return a, p, None, None


def typed(frame: pd.DataFrame, spec, key_frame: pd.DataFrame) -> pd.DataFrame:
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


def provenance_attrs(function: str, params: dict, crs, working, notes) -> dict:
    """``attrs`` of an output frame: the schema's provenance record under ``soid_geo``."""
    from .. import __version__

    crs_text = crs.to_string() if crs is not None else None
    return {"soid_geo": schema.provenance(function, params, version=__version__,
                                          source_crs=crs_text, working_crs=working,
                                          notes=notes)}
