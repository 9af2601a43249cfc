"""The pyproj side of the geo layer: the working CRS and geodesic measures.

mu is a ratio of local distances, so the diagram must be computed in a
conformal metric frame.  :func:`working_frame` chooses it for one group of
points:

* a geographic source CRS (lon/lat) is projected with the core's oblique
  stereographic projection centred on the data
  (:func:`soid_geo.core.projection.conformal_proj_string`); it maps circles
  on the sphere to circles in the plane, so the planar Delaunay triangulation
  is the spherical one;
* a projected source CRS is used as is, with a warning when its shape
  distortion over the data is large enough to change mu noticeably
  (:data:`MAX_SHAPE_DISTORTION`);
* no CRS means planar coordinates, with a warning when the coordinates look
  like lon/lat (:func:`looks_like_lonlat` says when);
* ``crs=`` overrides the choice with any projected CRS.

Output vertices are the input points, so outputs are built from the source
coordinates by index and never inverse-projected.  Areas and perimeters are
geodesic, on the ellipsoid of the source CRS (:func:`geodesic_area_perimeter`).

Examples
--------
>>> import numpy as np
>>> frame = working_frame(np.array([[24.9, 60.1], [25.0, 60.2], [25.1, 60.1]]),
...                       "EPSG:4326")
>>> frame.kind, frame.crs.is_projected
('conformal', True)
>>> xy = frame.transform(np.array([[24.9, 60.1], [25.0, 60.2], [25.1, 60.1]]))
>>> bool(np.abs(xy).max() < 1e4)
True
"""

import warnings
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pyproj

from ..core.arrays import ring_successors, thread_count
from ..core.errors import CRSError, ExtentError
from ..core.messages import render_template
from ..core.projection import conformal_frame

__all__ = [
    "MAX_SHAPE_DISTORTION",
    "WorkingFrame",
    "as_crs",
    "working_frame",
    "to_lonlat",
    "shape_distortion",
    "looks_like_lonlat",
    "LONLAT_NULL_BOX",
    "flat_geodesic_area_perimeter",
    "flat_planar_area_perimeter",
    "geodesic_area_perimeter",
    "planar_area_perimeter",
    "ring_measures",
]

#: Largest relative difference between the largest and smallest scale factor
#: at a point (Tissot's a/b - 1) tolerated before warning that a projected CRS
#: is not conformal enough: mu, a ratio of distances, changes by up to this
#: fraction with the direction of an edge.
MAX_SHAPE_DISTORTION = 0.02

# Points used to estimate the distortion of a projected CRS: the extremes of
# the data plus an even subsample, enough to see the largest distortion.
_DISTORTION_SAMPLE = 2000

_WGS84 = pyproj.CRS.from_epsg(4326)


def as_crs(crs):
    """Return ``crs`` as a :class:`pyproj.CRS` (or None), with a soid_geo error.

    Parameters
    ----------
    crs : None, str, int, dict or pyproj.CRS
        Anything :meth:`pyproj.CRS.from_user_input` accepts.

    Returns
    -------
    pyproj.CRS or None

    Raises
    ------
    CRSError
        When pyproj does not know the CRS.

    Examples
    --------
    >>> as_crs("EPSG:3413").is_projected
    True
    >>> as_crs(None) is None
    True
    """
    if crs is None:
        return None
    try:
        return pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError as err:
        raise CRSError(
            f"unknown CRS {crs!r}: give an EPSG code ('EPSG:3413'), a PROJ string or WKT ({err})"
        ) from err


def _transformer(src, dst):
    return pyproj.Transformer.from_crs(src, dst, always_xy=True)


def _apply(transformer, xy):
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    x, y = transformer.transform(xy[:, 0], xy[:, 1])
    out = np.column_stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)])
    if not np.all(np.isfinite(out)):
        bad = int((~np.isfinite(out).all(axis=1)).sum())
        raise CRSError(
            f"{bad} point(s) could not be transformed from {transformer.source_crs.name!r} "
            f"to {transformer.target_crs.name!r}: are they inside the CRS's area of use?"
        )
    return out


def to_lonlat(xy, crs):
    """Longitudes and latitudes (degrees) on the datum of ``crs``.

    Parameters
    ----------
    xy : (n, 2) array_like
        Coordinates in ``crs`` (x first, as geopandas stores them).
    crs : pyproj.CRS or str
        A geographic or projected CRS.

    Returns
    -------
    (n, 2) ndarray
        Longitude, latitude in degrees, on the geodetic CRS of ``crs`` (so that
        :meth:`pyproj.CRS.get_geod` measures them on the right ellipsoid).

    Examples
    --------
    >>> to_lonlat([[500000.0, 0.0]], "EPSG:32633").round(6).tolist()
    [[15.0, 0.0]]
    """
    crs = as_crs(crs)
    geo = crs.geodetic_crs if crs.geodetic_crs is not None else _WGS84
    if crs.is_geographic and _is_degrees(crs):
        # geopandas keeps x = lon, y = lat whatever the CRS's axis order says
        return np.asarray(xy, dtype=float).reshape(-1, 2).copy()
    if not _is_degrees(geo):
        geo = _WGS84
    return _apply(_transformer(crs, geo), xy)


def _is_degrees(crs):
    return all(a.unit_name == "degree" for a in crs.axis_info[:2])


@dataclass(frozen=True)
class WorkingFrame:
    """The metric frame one group of points is triangulated in.

    Attributes
    ----------
    kind : str
        ``"planar"`` (no CRS, coordinates used as they are), ``"projected"``
        (the source CRS is projected and used as is), ``"conformal"`` (lon/lat
        projected with the core's oblique stereographic projection centred on
        the data) or ``"override"`` (the ``crs=`` given by the caller).
    source_crs : pyproj.CRS or None
        CRS of the input layer.
    crs : pyproj.CRS or None
        CRS of the working frame (None for planar data).
    proj_string : str or None
        PROJ string of the working CRS, for provenance.
    beyond : (n,) bool array or None
        Lon/lat strays farther than a hemisphere from the centre of the others
        (:func:`soid_geo.core.projection.conformal_frame`): left out of the
        diagram, labelled -1 and reported.  None when there are none.
    """

    kind: str
    source_crs: Optional[pyproj.CRS]
    crs: Optional[pyproj.CRS]
    proj_string: Optional[str]
    beyond: Optional[np.ndarray] = None

    def transform(self, xy):
        """Source coordinates (n, 2) -> working-frame coordinates (n, 2), float64."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.kind in ("planar", "projected"):
            return xy.copy()
        return _apply(_transformer(self.source_crs, self.crs), xy)

    def inverse(self, xy):
        """Working-frame coordinates (n, 2) -> source coordinates (n, 2), float64."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.kind in ("planar", "projected"):
            return xy.copy()
        return _apply(_transformer(self.crs, self.source_crs), xy)

    @property
    def is_lonlat(self):
        """True when the source coordinates are longitudes and latitudes."""
        return self.source_crs is not None and self.source_crs.is_geographic

    @property
    def description(self):
        """Short text naming the working CRS, for provenance and messages."""
        if self.kind == "planar":
            return "planar (no CRS)"
        if self.proj_string:
            return self.proj_string
        return self.crs.to_string()


#: Coordinates all within this many units of 0 are never taken for lon/lat:
#: no land lies within 3 degrees of (0, 0) (the nearest, Ghana's coast, is at
#: 4.7 N), while planar layers normalised to a unit or small square (the
#: quartic sample's [-1.6, 2.4]^2, [0, 1]^2, [-1, 1]^2) are common.
LONLAT_NULL_BOX = 3.0


def looks_like_lonlat(xy):
    """True when coordinates without a CRS could be longitudes and latitudes.

    The rule, each part needed:

    1. every x within [-180, 360] and every y within [-90, 90];
    2. not all on an integer grid (image-derived dot patterns often are);
    3. some coordinate farther than :data:`LONLAT_NULL_BOX` (3) from 0:
       points all within 3 degrees of (0, 0) would lie in the Gulf of
       Guinea, far from any land, so such data are taken as planar (a unit
       or small normalised square).

    The extent is not looked at: a lon/lat layer of one small site (a few
    metres, 1e-4 degrees) must still be caught, as degrees are not metres
    away from the equator and mu would be wrong.

    Examples
    --------
    >>> looks_like_lonlat([[24.93, 60.17], [24.95, 60.16]])       # Helsinki
    True
    >>> looks_like_lonlat([[-0.127, 51.507], [-0.125, 51.509]])   # London
    True
    >>> looks_like_lonlat([[1200.5, 900.0], [13.0, 44.0]])        # beyond lon/lat
    False
    >>> looks_like_lonlat([[-1.6, 2.4], [0.37, -1.15]])          # a normalised square
    False
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) == 0:
        return False
    x, y = xy[:, 0], xy[:, 1]
    in_range = (x.min() >= -180.0) and (x.max() <= 360.0) and (np.abs(y).max() <= 90.0)
    integral = np.all(xy == np.round(xy))
    off_null = np.abs(xy).max() > LONLAT_NULL_BOX
    return bool(in_range and not integral and off_null)


def shape_distortion(xy, crs):
    """Largest Tissot shape distortion a/b - 1 of ``crs`` at the points.

    Parameters
    ----------
    xy : (n, 2) array_like
        Coordinates in the projected CRS ``crs``.
    crs : pyproj.CRS or str
        Projected CRS.

    Returns
    -------
    float
        0 for a conformal projection; the relative error mu can take with the
        direction of an edge otherwise.

    Examples
    --------
    >>> round(shape_distortion([[500000.0, 6650000.0]], "EPSG:32633"), 6)
    0.0
    >>> shape_distortion([[0.0, 6000000.0]], "EPSG:4087") > 0.5   # plate carree at 54N
    True
    """
    crs = as_crs(crs)
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) > _DISTORTION_SAMPLE:
        ext = np.concatenate([np.argmin(xy, axis=0), np.argmax(xy, axis=0)])
        step = np.linspace(0, len(xy) - 1, _DISTORTION_SAMPLE).astype(int)
        xy = xy[np.unique(np.concatenate([ext, step]))]
    lonlat = to_lonlat(xy, crs)
    factors = pyproj.Proj(crs).get_factors(lonlat[:, 0], lonlat[:, 1])
    omega = np.radians(np.asarray(factors.angular_distortion, dtype=float))
    omega = omega[np.isfinite(omega)]
    if len(omega) == 0:
        return 0.0
    s = np.sin(omega.max() / 2.0)  # sin(omega / 2) = (a - b) / (a + b)
    return float((1.0 + s) / (1.0 - s) - 1.0)


def working_frame(xy, source_crs, crs=None):
    """Choose the metric frame to triangulate one group of points in.

    Parameters
    ----------
    xy : (n, 2) array_like
        Source coordinates (x = lon for geographic CRSs, as in geopandas).
    source_crs : pyproj.CRS, str or None
        CRS of the layer.
    crs : pyproj.CRS, str or None
        Projected CRS to use instead of the automatic choice.

    Returns
    -------
    WorkingFrame

    Raises
    ------
    CRSError
        For a geocentric source CRS, a geographic ``crs=``, or ``crs=`` on a
        layer without a CRS.
    ExtentError
        When lon/lat data spread over more than a hemisphere.

    Warns
    -----
    UserWarning
        When a layer without CRS looks like lon/lat, or when a projected CRS
        distorts shapes over the data by more than :data:`MAX_SHAPE_DISTORTION`.

    Examples
    --------
    >>> import numpy as np
    >>> working_frame(np.array([[0.0, 0.0], [3.0, 1.0]]), None).kind
    'planar'
    >>> working_frame(np.array([[500000.0, 0.0]]), "EPSG:32633").kind
    'projected'
    >>> working_frame(np.array([[179.9, -16.0], [-179.9, -16.1]]), "EPSG:4326").proj_string[:30]
    '+proj=sterea +lat_0=-16.050023'
    """
    source_crs = as_crs(source_crs)
    override = as_crs(crs)
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if override is not None:
        if source_crs is None:
            raise CRSError.words(
                "{p:crs} needs to know the layer's own CRS, and this layer has none: "
                "{a:set_crs}"
            )
        if not override.is_projected:
            raise CRSError.words(
                "{p:crs} {name!r} is not a projected CRS: the diagram needs metric "
                "coordinates; give a conformal projected CRS (e.g. a UTM zone or 'EPSG:3413'), "
                "or none for the automatic stereographic choice", name=override.name
            )
        return WorkingFrame("override", source_crs, override, override.to_string())
    if source_crs is None:
        if looks_like_lonlat(xy):
            warnings.warn(
                render_template(
                    "the layer has no CRS but its coordinates look like longitudes and "
                    "latitudes; they are used as planar coordinates. If they are lon/lat, "
                    "{a:set_crs} and soid_geo will project them conformally"),
                UserWarning,
                stacklevel=3,
            )
        return WorkingFrame("planar", None, None, None)
    if source_crs.is_geographic:
        lonlat = _apply(_transformer(source_crs, _WGS84), xy)
        try:
            # Centred on the points other than strays far from the rest, found on
            # the sphere first; strays beyond the hemisphere are left out.
            proj, beyond = conformal_frame(lonlat[:, 0], lonlat[:, 1])
        except ExtentError as err:
            if err.template is None:
                raise
            raise ExtentError.words(
                err.template + ". For a polar region, {a:to_polar}", **err.values) from err
        return WorkingFrame("conformal", source_crs, pyproj.CRS.from_proj4(proj), proj,
                            beyond if beyond.any() else None)
    if source_crs.is_projected:
        distortion = shape_distortion(xy, source_crs)
        if distortion > MAX_SHAPE_DISTORTION:
            warnings.warn(
                render_template(
                    "the layer's CRS {name!r} is not conformal over these points: shapes are "
                    "stretched by up to {pct:.1f}%, and mu with them. Give {p:crs} a conformal "
                    "CRS (a UTM zone, a stereographic or Lambert conformal CRS), or "
                    "{a:to_lonlat} to get the automatic stereographic choice",
                    name=source_crs.name, pct=100 * distortion),
                UserWarning,
                stacklevel=3,
            )
        return WorkingFrame("projected", source_crs, source_crs, None)
    raise CRSError.words(
        "the layer's CRS {name!r} is neither geographic nor projected; {a:to_lonlat}",
        name=source_crs.name)


def ring_measures(rings, lonlat, geod):
    """Geodesic signed area and perimeter of each ring.

    Parameters
    ----------
    rings : list of int arrays
        Open rings, indices into ``lonlat``; region on the left (shells
        counter-clockwise, holes clockwise).
    lonlat : (n, 2) ndarray
        Longitudes and latitudes in degrees.
    geod : pyproj.Geod
        The ellipsoid.

    Returns
    -------
    area, perimeter : (k,) ndarray
        Signed areas (m^2, positive for shells) and perimeters (m).  A ring
        around a pole gets the area of the cap on its left, so summing the
        signed areas of a part's rings is right in every case.
    """
    if not len(rings):
        return np.empty(0), np.empty(0)
    length = np.fromiter((len(r) for r in rings), dtype=np.int64, count=len(rings))
    return _flat_ring_measures(np.asarray(lonlat, dtype=float)[np.concatenate(rings)], length,
                               geod)


#: Below this many vertices the geodesic measures run in the calling thread.
_PARALLEL_MIN_VERTICES = 1 << 17


def _flat_ring_measures(ll, length, geod):
    """:func:`ring_measures` of rings given flat: their vertices' lon/lat, ring after ring."""
    area = np.empty(len(length))
    perim = np.empty(len(length))
    if not len(length):
        return area, perim
    # Longitudes and latitudes contiguous; then one C call per ring on its
    # slices.  pyproj's public method copies its inputs through Python-level
    # buffer checks first (80 % of the time at 40k rings); its C kernel is
    # called directly where present, with arrays of the kind it is given after
    # those checks (same numbers).  The kernel's geodesic arithmetic is now
    # the cost (one call on all vertices at once takes as long).
    lon = np.ascontiguousarray(ll[:, 0], dtype=np.float64)
    lat = np.ascontiguousarray(ll[:, 1], dtype=np.float64)
    ends = np.cumsum(length)
    kernel = getattr(geod, "_polygon_area_perimeter", None)
    if kernel is None:  # pragma: no cover - older or newer pyproj
        kernel = geod.polygon_area_perimeter

    def rings(first, last):  # one C call per ring, not per vertex
        start = int(ends[first - 1]) if first else 0
        for i, end in enumerate(ends[first:last].tolist(), first):
            area[i], perim[i] = kernel(lon[start:end], lat[start:end], radians=False)
            start = end

    # The kernel releases the GIL: on many vertices, blocks of rings (equal
    # in vertices) run in threads; each ring is measured alone, so the
    # numbers do not depend on the threads.
    workers = thread_count() if len(lon) >= _PARALLEL_MIN_VERTICES else 1
    if workers == 1:
        rings(0, len(length))
        return area, perim
    from concurrent.futures import ThreadPoolExecutor

    cut = np.searchsorted(ends, np.linspace(0, len(lon), 2 * workers + 1)[1:-1]).tolist()
    bounds = list(zip([0] + cut, cut + [len(length)]))
    with ThreadPoolExecutor(workers) as pool:
        list(pool.map(lambda b: rings(*b), bounds))
    return area, perim


def flat_geodesic_area_perimeter(vertices, length, part, n_parts, xy, crs, lonlat=None):
    """:func:`geodesic_area_perimeter` of rings given flat (as ``Reconstruction.ring_arrays``).

    Only the rings' vertices are taken to lon/lat (the transform is per point:
    the same numbers as transforming the whole layer), or gathered from
    ``lonlat`` (``to_lonlat(xy, crs)``) when the caller keeps it.

    Examples
    --------
    >>> import numpy as np
    >>> sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> a, p = flat_geodesic_area_perimeter(np.arange(4), np.array([4]), np.array([0]), 1,
    ...                                     sq, "EPSG:4326")
    >>> print(round(a[0] / 1e9, 2), round(p[0] / 1e3))
    12.31 444
    """
    if not len(length):
        return np.zeros(n_parts), np.zeros(n_parts)
    crs = as_crs(crs)
    if lonlat is not None:
        ll = np.asarray(lonlat, dtype=float)[np.asarray(vertices)]
    else:
        ll = to_lonlat(np.asarray(xy, dtype=float).reshape(-1, 2)[np.asarray(vertices)], crs)
    geod = (crs.geodetic_crs or _WGS84).get_geod()
    a, p = _flat_ring_measures(ll, np.asarray(length, dtype=np.int64), geod)
    return (np.bincount(part, weights=a, minlength=n_parts),
            np.bincount(part, weights=p, minlength=n_parts))


def geodesic_area_perimeter(parts, xy, crs):
    """Geodesic area (m^2) and perimeter (m) of each part, from its rings.

    Measured on the rings themselves, so a part split at the antimeridian for
    display is measured whole (the cut is not part of its perimeter).

    Parameters
    ----------
    parts : list of list of int arrays
        Per part ``[shell, hole, ...]``, indices into ``xy`` (as ``r.rings``).
    xy : (n, 2) array_like
        Source coordinates.
    crs : pyproj.CRS or str
        Source CRS (geographic or projected).

    Returns
    -------
    area, perimeter : (len(parts),) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> a, p = geodesic_area_perimeter([[np.arange(4)]], sq, "EPSG:4326")
    >>> print(round(a[0] / 1e9, 2), round(p[0] / 1e3))
    12.31 444
    """
    flat = [ring for part in parts for ring in part]
    if not flat:
        return np.zeros(0), np.zeros(0)
    owner = np.repeat(np.arange(len(parts)), [len(part) for part in parts])
    length = np.fromiter((len(r) for r in flat), dtype=np.int64, count=len(flat))
    return flat_geodesic_area_perimeter(np.concatenate(flat), length, owner, len(parts), xy, crs)


def planar_area_perimeter(parts, xy):
    """Planar area and perimeter of each part in the units of ``xy`` (shoelace).

    Examples
    --------
    >>> import numpy as np
    >>> sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> planar_area_perimeter([[np.arange(4)]], sq)
    (array([4.]), array([8.]))
    """
    flat = [ring for part in parts for ring in part]
    if not flat:
        return np.zeros(0), np.zeros(0)
    owner = np.repeat(np.arange(len(parts)), [len(part) for part in parts])
    length = np.fromiter((len(r) for r in flat), dtype=np.int64, count=len(flat))
    return flat_planar_area_perimeter(np.concatenate(flat), length, owner, len(parts), xy)


def flat_planar_area_perimeter(vertices, length, part, n_parts, xy):
    """:func:`planar_area_perimeter` of rings given flat (as ``Reconstruction.ring_arrays``).

    Examples
    --------
    >>> import numpy as np
    >>> sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> flat_planar_area_perimeter(np.arange(4), np.array([4]), np.array([0]), 1, sq)
    (array([4.]), array([8.]))
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    length = np.asarray(length, dtype=np.int64)
    if not len(length):
        return np.zeros(n_parts), np.zeros(n_parts)
    owner_ring = np.repeat(np.arange(len(length)), length)
    idx = np.asarray(vertices)
    nxt = idx[ring_successors(length)]
    n_rings = len(length)
    # Scaled to unit size by a power of two (exact), so products neither
    # overflow nor underflow at any magnitude (1e-310 or 1e300); the area is
    # scaled back exactly, inf only where it exceeds the float range.
    exp = int(np.frexp(float(np.abs(xy[idx]).max()) or 1.0)[1])
    z = np.ldexp(xy, -exp)
    # centre first: shoelace on large coordinates loses digits
    c = z[idx].mean(axis=0)
    p, q = z[idx] - c, z[nxt] - c
    cross = p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
    edge = np.hypot(*(q - p).T)
    with np.errstate(over="ignore"):
        ring_area = np.ldexp(0.5 * np.bincount(owner_ring, weights=cross, minlength=n_rings),
                             2 * exp)
        ring_perim = np.ldexp(np.bincount(owner_ring, weights=edge, minlength=n_rings), exp)
    return (
        np.bincount(part, weights=ring_area, minlength=n_parts),
        np.bincount(part, weights=ring_perim, minlength=n_parts),
    )
