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
    v = _unit_vectors(lon, lat)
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
    v = _unit_vectors(lon, lat)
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
    centre = spherical_centre(lon, lat)
    spread = max_angular_distance(lon, lat, centre)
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
    from .robust import AUTO_GROSS, AUTO_K, knn_radius
    from .triangulation import spatial_order

    v = _unit_vectors(lon, lat)
    out = np.zeros(len(v), dtype=bool)
    if len(v) <= AUTO_K:
        return out
    # Distinct vectors by one lexsort of the rows (np.unique(axis=0) sorts a
    # structured view, several times slower; equal by value either way).
    order = np.lexsort((v[:, 2], v[:, 1], v[:, 0]))
    s = v[order]
    new = np.empty(len(s), dtype=bool)
    new[0] = True
    np.any(s[1:] != s[:-1], axis=1, out=new[1:])
    inverse = np.empty(len(v), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    uniq = s[new]
    if len(uniq) <= AUTO_K:
        return out
    # The tree built and queried in a Z-order of lon/lat: each query then
    # walks the nodes the last one did (the distances do not depend on it).
    z = spatial_order(np.column_stack([np.asarray(lon, float), np.asarray(lat, float)])[
        order[new]])
    d = np.empty(len(uniq))
    d[z] = knn_radius(uniq[z], AUTO_K)
    stray = d > AUTO_GROSS * np.median(d)
    if 2 * stray.sum() >= len(uniq):  # no majority to measure against
        return out
    return stray[inverse]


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
    stray = sphere_strays(lon, lat)
    keep = ~stray
    if not stray.any():
        return conformal_proj_string(lon, lat, max_angle=max_angle), beyond
    proj = conformal_proj_string(lon[keep], lat[keep], max_angle=max_angle)
    centre = spherical_centre(lon[keep], lat[keep])
    c = _unit_vectors([centre[0]], [centre[1]])[0]
    ang = np.degrees(np.arccos(np.clip(_unit_vectors(lon, lat) @ c, -1.0, 1.0)))
    beyond = stray & (ang > max_angle)
    return proj, beyond
