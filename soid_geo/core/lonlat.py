"""Lon/lat ring arithmetic shared by every shell: unwrapping, winding, splits, measures.

Numpy only, so that the shapely shell (:mod:`soid_geo.geo.antimeridian`) and
the QGIS plugin (its ``lonlat.py``, with QgsGeometry) take these rules from
one place and only do the cutting with their own geometry engine.

Rings follow the core's convention: open, region on the left (shells
counter-clockwise, holes clockwise), vertices as (lon, lat) in degrees.

Examples
--------
>>> import numpy as np
>>> wrap(np.array([190.0, -190.0, 30.0]))
array([-170.,  170.,   30.])
>>> ring_winding(np.array([[179.0, 0.0], [-179.0, 0.0], [-179.0, 1.0]]))
0
"""

import numpy as np

from .arrays import ring_successors

__all__ = ["wrap", "unwrapped", "ring_winding", "needs_split", "needs_split_flat", "snap_lon",
           "midpoints", "planar_measures"]  # fmt: skip


def wrap(d):
    """Longitudes (or their differences) brought into [-180, 180)."""
    return (np.asarray(d, dtype=float) + 180.0) % 360.0 - 180.0


def unwrapped(ring):
    """Ring with longitudes made continuous (each edge shorter than 180 degrees).

    Returns the unwrapped open ring and the net longitude turn of the closed
    ring (0, or +-360 for a ring around a pole).  Whole turns are added to
    the input longitudes (not a cumulated sum), so vertices that need no
    shift stay bit-for-bit the input ones.

    Examples
    --------
    >>> unwrapped([[179.0, 0.0], [-179.0, 0.0], [-179.0, 1.0]])[0][:, 0].tolist()
    [179.0, 181.0, 181.0]
    """
    ring = np.asarray(ring, dtype=float).reshape(-1, 2)
    step = wrap(np.diff(ring[:, 0], append=ring[:1, 0]))
    cont = ring[0, 0] + np.concatenate([[0.0], np.cumsum(step[:-1])])
    out = ring.copy()
    out[:, 0] += 360.0 * np.round((cont - ring[:, 0]) / 360.0)
    return out, 360.0 * round(float(step.sum()) / 360.0)


def ring_winding(ring):
    """Net number of turns a closed lon/lat ring makes around the poles (+1 east, -1 west).

    Examples
    --------
    >>> lon = np.arange(0.0, 360.0, 30.0)
    >>> ring_winding(np.column_stack([lon, np.full_like(lon, 80.0)]))
    1
    """
    return int(round(unwrapped(ring)[1] / 360.0))


def needs_split(rings):
    """True when some open lon/lat ring has an edge longer than 180 degrees of longitude.

    Examples
    --------
    >>> needs_split([np.array([[179.0, 0.0], [-179.0, 0.0], [-179.0, 1.0]])])
    True
    >>> needs_split([np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])])
    False
    """
    rings = [np.asarray(r, dtype=float).reshape(-1, 2) for r in rings]
    if not rings:
        return False
    lon = np.concatenate([r[:, 0] for r in rings])
    return needs_split_flat(lon, np.array([len(r) for r in rings]))


def needs_split_flat(lon, size):
    """:func:`needs_split` of rings given flat: vertex longitudes ring after ring, ring sizes.

    Examples
    --------
    >>> needs_split_flat(np.array([179.0, -179.0, -179.0, 0.0, 1.0, 1.0]), np.array([3, 3]))
    True
    """
    lon = np.asarray(lon, dtype=float)
    size = np.asarray(size, dtype=np.int64)
    if not len(size):
        return False
    nxt = ring_successors(size)
    return bool(np.any(np.abs(lon[nxt] - lon) > 180.0))


def snap_lon(coords, lons):
    """Give vertices shifted by whole turns back their exact input longitude.

    ``(lon + 360) - 360`` is not always ``lon`` in floating point, and output
    vertices must be the input points: longitudes within 1e-9 degrees of an
    input longitude take it (vertices on the cut at +-180 are left alone).

    Examples
    --------
    >>> bool(snap_lon(np.array([[(10.1 + 360.0) - 360.0, 0.0]]), np.array([10.1]))[0, 0] == 10.1)
    True
    """
    lons = np.asarray(lons, dtype=float)
    # wrapping is not exact either: wrap only longitudes outside [-180, 180]
    targets = np.unique(np.where(np.abs(lons) <= 180.0, lons, wrap(lons)))
    c = np.asarray(coords, dtype=float)
    x = c[:, 0]
    if len(targets) == 1:
        targets = np.array([targets[0], targets[0]])
    pos = np.clip(np.searchsorted(targets, x), 1, len(targets) - 1)
    lo, hi = targets[pos - 1], targets[pos]
    near = np.where(np.abs(x - lo) <= np.abs(hi - x), lo, hi)
    ok = (np.abs(near - x) <= 1e-9) & (np.abs(x) < 180.0)
    out = c.copy()
    out[ok, 0] = near[ok]
    return out


def midpoints(a, b):
    """Midpoints of lon/lat segments the short way round (across +-180 where shorter).

    Examples
    --------
    >>> midpoints([[179.0, 0.0]], [[-179.0, 2.0]]).tolist()
    [[-180.0, 1.0]]
    """
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    mid = a + np.column_stack([wrap(b[:, 0] - a[:, 0]), b[:, 1] - a[:, 1]]) / 2.0
    mid[:, 0] = wrap(mid[:, 0])
    return mid


def planar_measures(rings, xy):
    """Planar ``(area, perimeter)`` of core rings (shells CCW, holes CW), in ``xy``'s units.

    The measures of a layer without CRS.  Centred first: the shoelace of
    large coordinates (UTM metres) cancels badly otherwise.

    Examples
    --------
    >>> sq = np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]])
    >>> planar_measures([[np.arange(4)]], sq)
    (4.0, 8.0)
    """
    flat = [np.asarray(r) for part in rings for r in part]
    if not flat:
        return 0.0, 0.0
    xy = np.asarray(xy, dtype=float)
    idx = np.concatenate(flat)
    nxt = np.concatenate([np.roll(r, -1) for r in flat])
    origin = xy[idx].mean(axis=0)
    a, b = xy[idx] - origin, xy[nxt] - origin
    area = 0.5 * float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))  # holes are negative
    perim = float(np.hypot(*(b - a).T).sum())
    return area, perim
