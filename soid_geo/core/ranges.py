"""Range measures of IUCN Red List criterion B on point records (numpy + scipy).

* Extent of occurrence (EOO): area of the minimum convex polygon of the
  records.  :func:`spherical_hull` finds its vertices on the sphere: in a
  gnomonic projection great circles are straight lines, so the planar
  convex hull there is the hull bounded by great-circle arcs (geodesics of
  the sphere; the geo layer measures it on the ellipsoid).
* Area of occupancy (AOO): the number of grid cells (2 x 2 km by default)
  holding a record, times the cell area.  :func:`occupied_cells` counts them
  on a grid with a fixed origin in equal-area coordinates, or takes the
  minimum over shifted grids (the IUCN guidelines note that the count
  depends on the grid's position).

Examples
--------
>>> import numpy as np
>>> lon = np.array([10.0, 10.1, 10.1, 10.0, 10.05])
>>> lat = np.array([50.0, 50.0, 50.1, 50.1, 50.05])
>>> sorted(spherical_hull(lon, lat).tolist())
[0, 1, 2, 3]
>>> occupied_cells(np.array([0.0, 100.0, 2500.0]), np.array([0.0, 0.0, 0.0]), 2000.0)
2
"""

import numpy as np

from .errors import ExtentError, InvalidParameterError

__all__ = ["range_records", "spherical_hull", "occupied_cells", "cell_keys", "union_count",
           "validate_cell", "check_grid", "grid_shifts", "eoo_aoo", "eoo_of",
           "AOO_CRS", "AOO_GRIDS", "DEFAULT_AOO_CELL"]

#: Equal-area CRS of the AOO grid (World Cylindrical Equal Area).
AOO_CRS = "ESRI:54034"
#: ``aoo_grid`` values: the grid with its origin at (0, 0) of :data:`AOO_CRS`,
#: or the minimum over 4 x 4 grids shifted by a quarter cell.
AOO_GRIDS = ("fixed", "min")
#: The IUCN's cell size for species AOO, metres.
DEFAULT_AOO_CELL = 2000.0


def range_records(n_points, result=None):
    """Which of a group's records count for its EOO and AOO: all but the outliers left out.

    The outline leaves gross outliers out (labelled -1, reported with their
    reason: a record on another continent, a sign-flipped coordinate); the
    range measures leave out the same records, as the IUCN guidelines
    exclude vagrant and erroneous records from the EOO, so an outline and
    its EOO never disagree about which records are the species'.  Without a
    result (the group could not be outlined) every record counts.

    Parameters
    ----------
    n_points : int
        Number of records of the group (the result's labels' length).
    result : Reconstruction, optional
        The group's outline; its ``irregularities["outliers"]`` are left out.

    Returns
    -------
    numpy.ndarray of int64
        Indices of the records that count.

    Examples
    --------
    >>> import numpy as np
    >>> from soid_geo.core import Diagram
    >>> rng = np.random.default_rng(0)
    >>> xy = np.vstack([rng.random((300, 2)), [[40.0, 40.0], [90.0, -60.0]]])
    >>> r = Diagram(xy).reconstruct("auto")
    >>> keep = range_records(len(xy), r)
    >>> len(keep), r.n_outliers
    (300, 2)
    >>> len(range_records(5))
    5
    """
    keep = np.ones(int(n_points), dtype=bool)
    if result is not None:
        keep[np.asarray(result.irregularities["outliers"], dtype=np.int64)] = False
    return np.flatnonzero(keep)


def validate_cell(cell):
    """The AOO cell size as a float > 0, or :class:`InvalidParameterError`."""
    try:
        c = float(cell)
    except (TypeError, ValueError):
        c = float("nan")
    if not (np.isfinite(c) and c > 0):
        raise InvalidParameterError(f"aoo_cell must be a cell size > 0 in metres, got {cell!r}")
    return c


def check_grid(aoo_grid):
    """``aoo_grid`` if it is one of :data:`AOO_GRIDS`, else :class:`InvalidParameterError`."""
    if aoo_grid not in AOO_GRIDS:
        raise InvalidParameterError(
            f"aoo_grid must be one of {', '.join(AOO_GRIDS)}, got {aoo_grid!r}")
    return aoo_grid


def eoo_aoo(lonlat, to_grid, polygon_area, *, aoo_cell=DEFAULT_AOO_CELL, aoo_grid="fixed",
            wide="raise"):
    """``(eoo_km2, aoo_km2, aoo_cells)`` of lon/lat records; the shells supply the geodesy.

    The rules live here, once, for the accessor (pyproj) and the QGIS plugin
    (QgsCoordinateTransform, QgsDistanceArea): the hull on the sphere, the
    grid and its origin, and the IUCN guidelines' "an EOO below the AOO is
    raised to the AOO".

    Parameters
    ----------
    lonlat : (n, 2) array_like
        Degrees (WGS 84); rows with a non-finite value are left out.
    to_grid : callable
        ``(lon, lat) -> (x, y)`` in :data:`AOO_CRS`, metres.
    polygon_area : callable
        ``(lon, lat) -> m^2``: geodesic area of the polygon with these vertices.
    aoo_cell : float, default 2000
        Cell size, metres.
    aoo_grid : {"fixed", "min"}, default "fixed"
    wide : {"raise", "nan"}, default "raise"
        Records spread over more than a hemisphere have no convex hull:
        raise :class:`ExtentError`, or give a NaN EOO (one row of a
        layer outlined group by group; the AOO is still counted).

    Examples
    --------
    >>> ll = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> plate = lambda lon, lat: (lon * 111e3, lat * 111e3)  # a stand-in projection
    >>> eoo_aoo(ll, plate, lambda lon, lat: 6.2e9, aoo_cell=2000.0)
    (6200.0, 12.0, 3)
    """
    cell = validate_cell(aoo_cell)
    check_grid(aoo_grid)
    ll = np.asarray(lonlat, dtype=float).reshape(-1, 2)
    ll = ll[np.isfinite(ll).all(axis=1)]
    if len(ll) == 0:
        return float("nan"), float("nan"), 0
    x, y = to_grid(ll[:, 0], ll[:, 1])
    cells = occupied_cells(x, y, cell, shifts=grid_shifts(aoo_grid))
    aoo = cells * cell * cell / 1e6
    return eoo_of(ll, polygon_area, aoo, wide=wide), aoo, cells


def grid_shifts(aoo_grid):
    """Grid shifts per axis of an ``aoo_grid`` value (1: the fixed grid)."""
    return 1 if check_grid(aoo_grid) == "fixed" else 4


def eoo_of(lonlat, polygon_area, aoo, *, wide="raise"):
    """EOO (km^2) of lon/lat records (or of their chunks' hull vertices), at least ``aoo``.

    See :func:`eoo_aoo` for ``polygon_area`` and ``wide``.
    """
    ll = np.asarray(lonlat, dtype=float).reshape(-1, 2)
    try:
        hull = spherical_hull(ll[:, 0], ll[:, 1])
    except ExtentError:
        if wide == "raise":
            raise
        return float("nan")
    eoo = abs(float(polygon_area(ll[hull, 0], ll[hull, 1]))) / 1e6 if len(hull) >= 3 else 0.0
    return max(eoo, aoo)


def _unit_vectors(lon, lat):
    lo, la = np.radians(lon), np.radians(lat)
    return np.column_stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])


def spherical_hull(lon, lat):
    """Indices of the convex-hull vertices of lon/lat points, counter-clockwise.

    Parameters
    ----------
    lon, lat : (n,) array_like
        Degrees.

    Returns
    -------
    (k,) int array
        Hull vertices in order; fewer than 3 when the points are all on one
        great circle (no area).

    Raises
    ------
    ExtentError
        The points do not lie within one open hemisphere (no convex hull).
    """
    p = _unit_vectors(np.asarray(lon, float), np.asarray(lat, float))
    if len(p) < 3:
        return np.arange(len(p))
    c = p.sum(axis=0)
    if np.linalg.norm(c) < 1e-12 or (p @ (c / np.linalg.norm(c))).min() <= 1e-9:
        raise ExtentError(
            "the records do not lie within one hemisphere: their extent of occurrence (a "
            "convex hull on the sphere) is undefined; split them (by=)"
        )
    c = c / np.linalg.norm(c)
    # Gnomonic projection about c: x = (p / (p . c)) in the tangent plane.
    e1 = np.cross([0.0, 0.0, 1.0], c)
    if np.linalg.norm(e1) < 1e-9:
        e1 = np.array([1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(c, e1)
    g = p / (p @ c)[:, None]
    xy = np.column_stack([g @ e1, g @ e2])
    from scipy.spatial import ConvexHull, QhullError

    try:
        return ConvexHull(xy).vertices  # counter-clockwise in 2-D
    except QhullError:  # all on one great circle
        return np.zeros(0, dtype=np.int64)


def occupied_cells(x, y, cell, *, origin=(0.0, 0.0), shifts=1):
    """Number of ``cell`` x ``cell`` grid cells holding at least one point.

    Parameters
    ----------
    x, y : (n,) array_like
        Equal-area projected coordinates (metres).
    cell : float
        Cell size (metres).
    origin : (float, float)
        A grid corner (the fixed origin).
    shifts : int, default 1
        1: the fixed grid only.  k > 1: the minimum over the k x k grids
        shifted by multiples of ``cell / k`` in x and y.

    Returns
    -------
    int
    """
    cell = validate_cell(cell)
    x = np.asarray(x, dtype=float) - origin[0]
    y = np.asarray(y, dtype=float) - origin[1]
    if len(x) == 0:
        return 0
    return min(len(k) for k in cell_keys(x, y, cell, shifts=shifts))


def cell_keys(x, y, cell, *, shifts=1):
    """Occupied cells, one ``(k, 2)`` int64 array of distinct ``(column, row)`` per grid.

    The grids of :func:`occupied_cells` (``shifts**2`` of them, shifted by
    ``cell / shifts``), with absolute cell numbers, so the cells of separate
    chunks of a layer unite by a plain union (:func:`union_count`).

    Examples
    --------
    >>> [k.tolist() for k in cell_keys(np.array([0.0, 100.0, 2500.0]), np.zeros(3), 2000.0)]
    [[[0, 0], [1, 0]]]
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    out = []
    for i in range(int(shifts)):  # k^2 vectorised passes
        for j in range(int(shifts)):
            cx = np.floor((x - i * cell / shifts) / cell).astype(np.int64)
            cy = np.floor((y - j * cell / shifts) / cell).astype(np.int64)
            out.append(np.unique(np.column_stack([cx, cy]), axis=0))
    return out


def union_count(pieces):
    """Cells occupied in the union of chunks: the minimum over grids of the distinct cells.

    ``pieces`` holds one :func:`cell_keys` list per chunk (the same grids).

    Examples
    --------
    >>> a = cell_keys(np.array([0.0, 2500.0]), np.zeros(2), 2000.0)
    >>> b = cell_keys(np.array([100.0, 4100.0]), np.zeros(2), 2000.0)
    >>> union_count([a, b])
    3
    """
    pieces = [p for p in pieces if p]
    if not pieces:
        return 0
    return min(len(np.unique(np.concatenate([p[g] for p in pieces]), axis=0))
               for g in range(len(pieces[0])))
