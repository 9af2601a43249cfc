"""Choice of a conformal metric projection for lon/lat data.

A pure function of the coordinates returning a PROJ string, so that the geo
layer (pyproj) and the QGIS plugin (``QgsCoordinateReferenceSystem``) build
the very same projection.  The oblique stereographic projection maps circles
on the sphere to circles in the plane, so the planar Delaunay triangulation
of the projected points is the spherical one, and it is conformal, so the
ratios of local distances that define mu are kept.
"""

import numpy as np

from .errors import ExtentError, InvalidParameterError, InvalidPointsError

__all__ = [
    "conformal_frame",
    "sphere_strays",
    "conformal_proj_string",
    "conformal_proj_string_at",
    "spherical_centre",
    "max_angular_distance",
    "wrap_longitudes",
]


def wrap_longitudes(lon):
    """Longitudes brought into [-180, 180]: ``(wrapped, count)``.

    Data written 0..360 (seismology, ocean models) or unwrapped past 180 are
    the same places; output in lon/lat is always within [-180, 180], so such
    longitudes are wrapped once, on input.  Values already within [-180, 180]
    keep every bit (``(lon + 360) - 360`` is not always ``lon``).

    Examples
    --------
    >>> lon, n = wrap_longitudes(np.array([10.0, 180.0, 190.0, 359.5, -190.0]))
    >>> lon.tolist(), n
    ([10.0, 180.0, -170.0, -0.5, 170.0], 3)
    """
    lon = np.asarray(lon, dtype=float)
    out_of_range = np.abs(lon) > 180.0
    n = int(np.count_nonzero(out_of_range))
    if not n:
        return lon, 0
    out = lon.copy()
    out[out_of_range] = (lon[out_of_range] + 180.0) % 360.0 - 180.0
    return out, n


def _unit_vectors(lon, lat):
    lon = np.radians(np.asarray(lon, dtype=float))
    lat = np.radians(np.asarray(lat, dtype=float))
    clat = np.cos(lat)
    return np.column_stack([clat * np.cos(lon), clat * np.sin(lon), np.sin(lat)])


def spherical_centre(lon, lat):
    """Centre of lon/lat points by spherical mean (normalised mean of unit vectors).

    Works across the antimeridian and near the poles, where the arithmetic mean
    of longitudes does not.

    Parameters
    ----------
    lon, lat : array_like
        Longitudes and latitudes in degrees.

    Returns
    -------
    (float, float)
        Longitude in [-180, 180) and latitude of the centre, in degrees.

    Examples
    --------
    >>> lon, lat = spherical_centre([179.0, -179.0], [10.0, 10.0])
    >>> round(lon, 6), round(lat, 2)
    (-180.0, 10.0)
    """
    return _centre_of_vectors(_unit_vectors(lon, lat))


def _centre_of_vectors(v):
    """:func:`spherical_centre` of the points' unit vectors ``v``."""
    if len(v) == 0:
        raise InvalidPointsError("no points given: cannot find a centre of an empty layer")
    m = v.mean(axis=0)
    norm = np.linalg.norm(m)
    if norm < 1e-9:
        raise ExtentError.words(
            "the points are spread evenly over the whole globe: no centre exists; "
            "{a:split_groups}"
        )
    m /= norm
    clon = float(np.degrees(np.arctan2(m[1], m[0])))
    clat = float(np.degrees(np.arcsin(np.clip(m[2], -1.0, 1.0))))
    clon = (clon + 180.0) % 360.0 - 180.0
    return clon, clat


def max_angular_distance(lon, lat, centre):
    """Largest great-circle angle (degrees) from ``centre`` to any point."""
    return _max_angle_of_vectors(_unit_vectors(lon, lat), centre)


def _max_angle_of_vectors(v, centre):
    c = _unit_vectors([centre[0]], [centre[1]])[0]
    return float(np.degrees(np.arccos(np.clip(v @ c, -1.0, 1.0)).max()))


def conformal_proj_string_at(lon0, lat0):
    """PROJ string of the oblique stereographic projection centred at a given point.

    The one place the string is written: :func:`conformal_proj_string` (the
    accessor, the QGIS plugin) and the dask layer, which finds the centre from
    its partitions, give PROJ the same text for the same centre.

    Parameters
    ----------
    lon0, lat0 : float
        Centre in degrees (WGS 84), latitude within [-90, 90].

    Returns
    -------
    str
        Centre written with 10 decimals (about 10 micrometres).

    Raises
    ------
    InvalidParameterError
        When the centre is not finite or the latitude is beyond +-90.

    Examples
    --------
    >>> conformal_proj_string_at(24.94, 60.17).split()[:3]
    ['+proj=sterea', '+lat_0=60.1700000000', '+lon_0=24.9400000000']
    """
    lon0, lat0 = float(lon0), float(lat0)
    if not (np.isfinite(lon0) and np.isfinite(lat0) and abs(lat0) <= 90.0):
        raise InvalidParameterError(
            f"the projection centre must be a finite lon/lat with |lat| <= 90, "
            f"got ({lon0!r}, {lat0!r})"
        )
    return (
        f"+proj=sterea +lat_0={lat0:.10f} +lon_0={lon0:.10f} +k=1 "
        "+x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs"
    )


def conformal_proj_string(lon, lat, *, max_angle=90.0):
    """PROJ string of an oblique stereographic projection centred on the data.

    Parameters
    ----------
    lon, lat : array_like
        Longitudes and latitudes in degrees (WGS 84 or any geographic CRS on
        the same datum).
    max_angle : float, default 90
        Largest great-circle distance (degrees) allowed between the centre and
        a point.  Beyond a hemisphere the stereographic scale grows without
        bound and the data must be split.

    Returns
    -------
    str
        For example ``"+proj=sterea +lat_0=60.17 +lon_0=24.94 +k=1 +x_0=0
        +y_0=0 +datum=WGS84 +units=m +no_defs"``.

    Raises
    ------
    ExtentError
        When the points spread over more than ``max_angle`` from their centre.

    Examples
    --------
    >>> conformal_proj_string([24.9, 25.0], [60.1, 60.2]).split()[:2]
    ['+proj=sterea', '+lat_0=60.1500094182']
    """
    lon = np.asarray(lon, dtype=float)
    lat = np.asarray(lat, dtype=float)
    if not (np.all(np.isfinite(lon)) and np.all(np.isfinite(lat))):
        raise InvalidPointsError("longitudes and latitudes must be finite numbers")
    if np.any(np.abs(lat) > 90.0):
        raise InvalidPointsError(
            "latitudes beyond +-90 degrees: are the coordinates lon/lat? "
            "If they are projected, give the layer its real CRS"
        )
    return _proj_string_of_vectors(_unit_vectors(lon, lat), max_angle)


def _proj_string_of_vectors(v, max_angle):
    """:func:`conformal_proj_string` of checked points' unit vectors ``v``."""
    centre = _centre_of_vectors(v)
    spread = _max_angle_of_vectors(v, centre)
    if spread > max_angle:
        raise ExtentError.words(
            "the points spread {spread:.1f} degrees from their centre, more than a "
            "hemisphere ({max_angle:g}): no single conformal projection fits; {a:split_groups} "
            "or {a:metric_crs}", spread=spread, max_angle=max_angle
        )
    return conformal_proj_string_at(*centre)


def sphere_strays(lon, lat):
    """(n,) bool: gross outliers of lon/lat points, found on the sphere.

    The rule of ``mu="auto"`` (:func:`soid_geo.core.robust.robust_scale`) on
    3D unit vectors, before any projection is chosen: a point whose chord to
    its :data:`~soid_geo.core.robust.AUTO_K`-th nearest distinct point exceeds
    :data:`~soid_geo.core.robust.AUTO_GROSS` times the layer's median is a
    stray (records on other continents, (0, 0) or sign-flipped points), unless
    such points are no minority.  Duplicates count once.

    Examples
    --------
    >>> import numpy as np
    >>> g = np.mgrid[0:10, 0:10].reshape(2, -1) * 0.1
    >>> lon, lat = np.append(g[0] - 84.0, [2.35, 151.2]), np.append(g[1] + 44.0, [48.9, -33.9])
    >>> np.flatnonzero(sphere_strays(lon, lat)).tolist()
    [100, 101]
    """
    return _strays_of_vectors(_unit_vectors(lon, lat), lon, lat)


def _strays_of_vectors(v, lon, lat):
    """:func:`sphere_strays` of the points' unit vectors ``v`` (and their lon/lat)."""
    from .robust import AUTO_GROSS, AUTO_K, knn_radius
    from .triangulation import spatial_order

    out = np.zeros(len(v), dtype=bool)
    if len(v) <= AUTO_K:
        return out
    # Distinct vectors: rows in lexicographic order (the order of
    # np.lexsort((z, y, x)), stable), equal rows then side by side.  One
    # argsort of x, and a lexsort of only the rows whose x another shares
    # (duplicates, mostly): a full lexsort takes three sorting passes.
    order, new = _distinct_rows(v)
    rep = None if new.all() else order[new]  # None: every row distinct
    uniq = v if rep is None else v[rep]
    if len(uniq) <= AUTO_K:
        return out
    if _no_strays(uniq):  # nothing to find: no neighbour query
        return out
    # The tree built and queried in a Z-order of lon/lat: each query then
    # walks the nodes the last one did (the distances do not depend on it).
    lonlat = np.column_stack([np.asarray(lon, float), np.asarray(lat, float)])
    z = spatial_order(lonlat if rep is None else lonlat[rep])
    d = np.empty(len(uniq))
    d[z] = knn_radius(uniq[z], AUTO_K)
    stray = d > AUTO_GROSS * np.median(d)
    if 2 * stray.sum() >= len(uniq):  # no majority to measure against
        return out
    if rep is None:
        return stray
    inverse = np.empty(len(v), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return stray[inverse]


def _distinct_rows(v):
    """Rows in lexicographic order and which of them differ from the one before.

    ``order`` is the permutation ``np.lexsort((v[:, 2], v[:, 1], v[:, 0]))``
    (stable), ``new[i]`` whether row ``order[i]`` differs from row
    ``order[i - 1]`` (NaN differs from everything).  One sort of x, and a
    lexsort and comparison of only the rows whose x another row shares
    (duplicates, mostly): a full lexsort takes three sorting passes, and the
    rows need not be gathered.

    Examples
    --------
    >>> v = np.array([[1.0, 0, 2], [0, 5, 5], [1, 0, 1], [0, 5, 5], [-1, 9, 9]])
    >>> order, new = _distinct_rows(v)
    >>> order.tolist() == np.lexsort((v[:, 2], v[:, 1], v[:, 0])).tolist(), new.tolist()
    (True, [True, True, False, True, True])
    """
    order = np.argsort(v[:, 0])
    x = v[order, 0]
    tie = x[1:] == x[:-1]
    new = np.ones(len(v), dtype=bool)
    if tie.any():
        # Runs of equal x: ordered by (y, z, index) within the run.
        in_run = np.zeros(len(v), dtype=bool)
        in_run[1:] = tie
        in_run[:-1] |= tie
        pos = np.flatnonzero(in_run)
        run = np.cumsum(np.concatenate([[True], ~tie]))[pos]
        sub = order[pos]
        sub = sub[np.lexsort((sub, v[sub, 2], v[sub, 1], run))]
        order[pos] = sub
        # Rows of different runs differ in x: only neighbours in a run can be equal.
        rows = v[sub]
        new[pos[1:]] = np.any(rows[1:] != rows[:-1], axis=1)
    return order, new


#: From this many distinct points on, :func:`sphere_strays` first tries to show
#: by a grid count that there is no stray (below, the query is cheap anyway).
_STRAY_GRID_MIN = 20_000
#: The grid count is tried only when every point is within this angle of the
#: points' mean direction (there the tangent plane is a near-isometric map).
_STRAY_GRID_CAP = 25.0
#: At most this many points whose grid count is not enough are counted one by one.
_STRAY_GRID_WEAK = 5000
#: Relative allowance for rounding in the grid count's bounds (far above it).
_STRAY_ROUNDING = 1e-9


def _no_strays(u):
    """True when grid counts prove that no row of ``u`` (distinct unit vectors) is a stray.

    The rule is ``d > AUTO_GROSS * median(d)``, ``d`` the chord to the
    ``AUTO_K``-th nearest other row.  The rows are projected on the tangent
    plane at their mean direction (every chord is at least its projection,
    and at most its projection over cos(theta), theta the cap's radius) and
    counted in a square grid:

    1. with cells of side ``t``, a row with at most ``AUTO_K`` rows in its
       3x3 block has ``d >= t`` (any row nearer than ``t`` is in the block);
       if that holds for more than half of the rows, ``median(d) >= t``;
    2. with cells of side ``AUTO_GROSS * t * cos(theta) / (3 sqrt 2)``, a row
       with ``AUTO_K`` others in its 5x5 block has ``d <= AUTO_GROSS * t``;
       the few rows that have not are counted against every row.

    Then every ``d <= AUTO_GROSS * t <= AUTO_GROSS * median(d)``: no stray,
    the answer of the neighbour query, which is not made.  False when any
    step cannot show it (then the query decides).  All bounds keep a margin
    of :data:`_STRAY_ROUNDING` for rounding.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> lon, lat = rng.uniform(24, 25, 30000), rng.uniform(60, 60.5, 30000)
    >>> _no_strays(_unit_vectors(lon, lat))
    True
    >>> _no_strays(_unit_vectors(np.append(lon, 151.2), np.append(lat, -33.9)))
    False
    """
    from .robust import AUTO_GROSS, AUTO_K

    n = len(u)
    if n < _STRAY_GRID_MIN:
        return False
    c = u.sum(axis=0)
    norm = float(np.sqrt(c @ c))
    if not norm > 0:
        return False
    c = c / norm
    cos_t = float((u @ c).min()) - _STRAY_ROUNDING
    if not cos_t >= np.cos(np.radians(_STRAY_GRID_CAP)):
        return False
    e1 = np.cross(c, [1.0, 0.0, 0.0] if abs(c[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.sqrt(e1 @ e1)
    e2 = np.cross(c, e1)
    px, py = u @ e1, u @ e2
    lo = (float(px.min()), float(py.min()))
    span = (float(px.max()) - lo[0]) * (float(py.max()) - lo[1])
    if not span > 0:
        return False
    # The density where the points are (cells of a coarse grid that hold
    # any), for the first t tried: about 0.6 of the median d.
    coarse = 2.0 * np.sqrt(span / n)
    occupied = np.count_nonzero(_block_counts(px, py, lo, coarse, 0)[1])
    spacing = np.sqrt(occupied * coarse * coarse / n)
    for f in (0.75, 0.65, 0.55, 0.45, 0.35):  # step 1, the largest t that shows it
        t = f * spacing
        cnt = _block_counts(px, py, lo, t * (1 + _STRAY_ROUNDING), 1)
        if cnt is None:
            return False
        if np.count_nonzero(cnt[0] <= AUTO_K) >= n // 2 + 1:
            break
    else:
        return False
    reach = AUTO_GROSS * t * (1 - _STRAY_ROUNDING)  # every d must be within this
    side = reach * cos_t / (3 * np.sqrt(2.0))
    cnt = _block_counts(px, py, lo, side, 2)
    if cnt is None:
        return False
    weak = np.flatnonzero(cnt[0] < AUTO_K + 1)
    if len(weak) > _STRAY_GRID_WEAK:
        return False
    if len(weak):
        # Rows within reach of a weak row lie within `band` cells of it: the
        # rows sorted by cell, each weak row reads its bands of cells.
        cell, gx = cnt[2], cnt[3]
        by = np.argsort(cell, kind="stable")
        sc = cell[by]
        band = int(np.ceil(reach / side)) + 1
        for i in weak:
            ix, iy = cell[i] % gx, cell[i] // gx
            lo_x, hi_x = max(ix - band, 0), min(ix + band, gx - 1)
            near = np.concatenate([
                by[np.searchsorted(sc, y * gx + lo_x):np.searchsorted(sc, y * gx + hi_x, "right")]
                for y in range(max(iy - band, 0), iy + band + 1)])
            w = u[near] - u[i]  # chords as the query computes them, self (0) included
            chord = np.sqrt((w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1]) + w[:, 2] * w[:, 2])
            if np.count_nonzero(chord <= reach) < AUTO_K + 1:
                return False
    return True


def _block_counts(px, py, lo, side, r):
    """Rows in the (2r+1)x(2r+1) block of grid cells of ``side`` around each row's cell.

    Returns ``(counts, cell_counts, cell, gx)``: per row, per cell (row-major,
    ``gx`` cells a row), and each row's cell; None when the grid would be too
    large (points too unevenly spread).
    """
    ix = ((px - lo[0]) / side).astype(np.int64)
    iy = ((py - lo[1]) / side).astype(np.int64)
    gx, gy = int(ix.max()) + 1, int(iy.max()) + 1
    if (gx + 2 * r) * (gy + 2 * r) > 16 * len(px) + 1_000_000:
        return None
    cell = iy * gx + ix
    per_cell = np.bincount(cell, minlength=gx * gy)
    if r == 0:
        return per_cell[cell], per_cell, cell, gx
    grid = np.zeros((gy + 2 * r + 1, gx + 2 * r + 1), dtype=np.int32)  # a summed-area table
    grid[r + 1: r + 1 + gy, r + 1: r + 1 + gx] = per_cell.reshape(gy, gx)
    grid.cumsum(axis=0, out=grid)
    grid.cumsum(axis=1, out=grid)
    w = 2 * r + 1
    box = grid[w:, w:] - grid[:-w, w:] - grid[w:, :-w] + grid[:-w, :-w]  # (gy, gx)
    return box.ravel()[cell], per_cell, cell, gx


def conformal_frame(lon, lat, *, max_angle=90.0):
    """PROJ string of the conformal frame centred on the inliers, and the points beyond it.

    Like :func:`conformal_proj_string`, but the centre is that of the points
    other than :func:`sphere_strays`, so a few strays on other continents
    neither pull the projection off the region nor make the layer "more than
    a hemisphere": strays farther than ``max_angle`` from the centre are
    returned as ``beyond`` (to be left out of the diagram, labelled -1 and
    reported); the others are projected (``mu="auto"`` leaves them out as
    gross outliers).

    Returns
    -------
    (str, (n,) bool array)
        The PROJ string and the points beyond ``max_angle``.

    Raises
    ------
    ExtentError
        When the inliers themselves spread over more than ``max_angle``.

    Examples
    --------
    >>> import numpy as np
    >>> g = np.mgrid[0:10, 0:10].reshape(2, -1) * 0.1
    >>> lon, lat = np.append(g[0] - 84.0, [2.35, 151.2]), np.append(g[1] + 44.0, [48.9, -33.9])
    >>> proj, beyond = conformal_frame(lon, lat)
    >>> proj.split()[1:3], np.flatnonzero(beyond).tolist()
    (['+lat_0=44.4503599088', '+lon_0=-83.5500000000'], [101])
    """
    lon = np.asarray(lon, dtype=float)
    lat = np.asarray(lat, dtype=float)
    beyond = np.zeros(len(lon), dtype=bool)
    if not (np.all(np.isfinite(lon)) and np.all(np.isfinite(lat))) or np.any(np.abs(lat) > 90):
        return conformal_proj_string(lon, lat, max_angle=max_angle), beyond  # its own error
    # The unit vectors once, for the strays, the centre and the spread (the
    # same values as each public function's own: an elementwise function).
    v = _unit_vectors(lon, lat)
    stray = _strays_of_vectors(v, lon, lat)
    keep = ~stray
    if not stray.any():
        return _proj_string_of_vectors(v, max_angle), beyond
    vk = v[keep]
    proj = _proj_string_of_vectors(vk, max_angle)
    centre = _centre_of_vectors(vk)
    c = _unit_vectors([centre[0]], [centre[1]])[0]
    ang = np.degrees(np.arccos(np.clip(v @ c, -1.0, 1.0)))
    beyond = stray & (ang > max_angle)
    return proj, beyond
