"""Extent of occurrence and area of occupancy (IUCN Red List criterion B) of point records.

* **EOO**: geodesic area (WGS 84 ellipsoid, pyproj's ``Geod``) of the
  minimum convex polygon, its vertices found on the sphere
  (:func:`soid_geo.core.ranges.spherical_hull`).  As the IUCN guidelines
  ask, an EOO smaller than the AOO is raised to the AOO.
* **AOO**: occupied ``aoo_cell`` x ``aoo_cell`` cells (2 km by default) of a
  grid in World Cylindrical Equal Area (ESRI:54034) with its origin fixed at
  (0, 0) (``aoo_grid="fixed"``, the convention of rle-python's AOO grids),
  or the minimum over 4 x 4 grids shifted by a quarter cell
  (``aoo_grid="min"``), times the cell area.

Examples
--------
>>> import numpy as np
>>> lonlat = np.array([[10.0, 50.0], [10.5, 50.0], [10.5, 50.5], [10.0, 50.5]])
>>> m = range_measures(lonlat, crs="EPSG:4326")
>>> round(m["eoo_km2"]), m["aoo_cells"], m["aoo_km2"]
(1983, 4, 16.0)
"""

import numpy as np
import pyproj

from ..core.errors import ExtentError, InvalidParameterError
from ..core.ranges import (
    AOO_CRS,
    AOO_GRIDS,
    DEFAULT_AOO_CELL,
    cell_keys,
    check_grid,
    eoo_aoo,
    eoo_of,
    grid_shifts,
    spherical_hull,
    union_count,
    validate_cell,
)
from .crs import as_crs, to_lonlat

__all__ = ["range_measures", "eoo_aoo_lonlat", "range_piece", "combine_pieces", "AOO_CRS",
           "AOO_GRIDS", "DEFAULT_AOO_CELL"]

_GEOD = pyproj.Geod(ellps="WGS84")
_TO_CEA = None
_check_grid = check_grid  # the accessor's name for it


def _to_cea():
    global _TO_CEA
    if _TO_CEA is None:
        _TO_CEA = pyproj.Transformer.from_crs("EPSG:4326", AOO_CRS, always_xy=True)
    return _TO_CEA


def eoo_aoo_lonlat(lonlat, *, aoo_cell=DEFAULT_AOO_CELL, aoo_grid="fixed", wide="raise"):
    """``(eoo_km2, aoo_km2, aoo_cells)`` of lon/lat records (degrees, WGS 84).

    :func:`soid_geo.core.ranges.eoo_aoo` with pyproj's transformer into
    ESRI:54034 and ``Geod`` geodesic polygon areas on the WGS 84 ellipsoid.
    """
    return eoo_aoo(lonlat, _to_cea().transform, _area, aoo_cell=aoo_cell, aoo_grid=aoo_grid,
                   wide=wide)


def _area(lon, lat):
    return _GEOD.polygon_area_perimeter(lon, lat)[0]


def range_piece(xy, crs, *, aoo_cell=DEFAULT_AOO_CELL, aoo_grid="fixed"):
    """What one chunk of a layer adds to its EOO and AOO (for a layer split over workers).

    Returns ``{"hull": lon/lat of the chunk's hull vertices (None: over a
    hemisphere), "keys": its occupied cells per grid}``: the layer's hull is
    the hull of its chunks' hull vertices, its cells the union of theirs, so
    :func:`combine_pieces` gives exactly :func:`eoo_aoo_lonlat` of all the
    points.

    Examples
    --------
    >>> ll = np.array([[10.0, 50.0], [10.5, 50.0], [10.5, 50.5], [10.0, 50.5]])
    >>> pieces = [range_piece(ll[:2], "EPSG:4326"), range_piece(ll[2:], "EPSG:4326")]
    >>> combine_pieces(pieces) == eoo_aoo_lonlat(ll)[:2]
    True
    """
    cell = validate_cell(aoo_cell)
    ll = to_lonlat(np.asarray(xy, dtype=float).reshape(-1, 2), as_crs(crs))
    ll = ll[np.isfinite(ll).all(axis=1)]
    x, y = _to_cea().transform(ll[:, 0], ll[:, 1]) if len(ll) else (ll[:, 0], ll[:, 1])
    keys = cell_keys(x, y, cell, shifts=grid_shifts(aoo_grid))
    try:
        hull = ll[spherical_hull(ll[:, 0], ll[:, 1])] if len(ll) >= 3 else ll
    except ExtentError:
        hull = None
    return {"hull": hull, "keys": keys, "n": len(ll)}


def combine_pieces(pieces, *, aoo_cell=DEFAULT_AOO_CELL):
    """``(eoo_km2, aoo_km2)`` of the union of :func:`range_piece` results.

    A chunk over a hemisphere, or a union that is, gives a NaN EOO (the AOO
    is still counted), as one group of the accessor's rows.
    """
    cell = validate_cell(aoo_cell)
    pieces = [p for p in pieces if p["n"]]
    if not pieces:
        return float("nan"), float("nan")
    aoo = union_count([p["keys"] for p in pieces]) * cell * cell / 1e6
    if any(p["hull"] is None for p in pieces):
        return float("nan"), aoo
    return eoo_of(np.vstack([p["hull"] for p in pieces]), _area, aoo, wide="nan"), aoo


def range_measures(data, *, crs=None, aoo_cell=DEFAULT_AOO_CELL, aoo_grid="fixed"):
    """EOO and AOO of point records, as Red List assessments report them.

    Parameters
    ----------
    data : GeoSeries, GeoDataFrame or (n, 2) array_like
        Point records (MultiPoints are exploded).
    crs : str or pyproj.CRS, optional
        CRS of an array (the layer's own otherwise).  Required.
    aoo_cell : float, default 2000
        AOO grid cell size in metres.
    aoo_grid : {"fixed", "min"}, default "fixed"
        Fixed grid origin, or the minimum over 16 shifted grids.

    Returns
    -------
    dict
        ``eoo_km2``, ``aoo_km2``, ``aoo_cells``, ``n_points``, ``aoo_cell``,
        ``aoo_grid``.
    """
    if hasattr(data, "geometry") or hasattr(data, "geom_type"):
        import shapely

        geoms = getattr(data, "geometry", data)
        crs = crs if crs is not None else geoms.crs
        pts = shapely.get_coordinates(np.asarray(geoms.values, dtype=object))
    else:
        pts = np.asarray(data, dtype=float).reshape(-1, 2)
    if crs is None:
        raise InvalidParameterError(
            "range measures need a CRS (EOO and AOO are areas on the Earth): give crs=")
    ll = to_lonlat(pts, as_crs(crs))
    eoo, aoo, cells = eoo_aoo_lonlat(ll, aoo_cell=aoo_cell, aoo_grid=aoo_grid)
    return {"eoo_km2": eoo, "aoo_km2": aoo, "aoo_cells": cells, "n_points": len(pts),
            "aoo_cell": float(aoo_cell), "aoo_grid": aoo_grid}
