"""Rings of point indices to shapely geometry, vectorised.

The only module of the package proper that builds shapely objects from the
core's output; polygons are assembled directly from the rings
(``shapely.linearrings`` and ``shapely.polygons`` with ``indices=``), never by
unioning triangles.
"""

import numpy as np

__all__ = [
    "RingArrays",
    "flat_rings_area",
    "rings_to_multipolygon",
    "rings_to_polygons",
    "flat_rings_to_multipolygon",
    "flat_rings_to_polygons",
    "flatten_rings",
    "triangles_to_polygons",
]


def flatten_rings(rings):
    """Per-part ring lists as flat arrays ``(vertices, length, part)`` (``None`` each if empty).

    Examples
    --------
    >>> import numpy as np
    >>> v, length, part = flatten_rings([[np.arange(4), np.arange(4, 7)], [np.arange(7, 10)]])
    >>> length.tolist(), part.tolist()
    ([4, 3, 3], [0, 0, 1])
    """
    parts = [ring for part in rings for ring in part]
    if not parts:
        return None, None, None
    verts = np.concatenate(parts)
    length = np.fromiter((len(r) for r in parts), dtype=np.int64, count=len(parts))
    per_part = np.fromiter((len(p) for p in rings), dtype=np.int64, count=len(rings))
    part_of_ring = np.repeat(np.arange(len(rings)), per_part)
    return verts, length, part_of_ring


class RingArrays:
    """An outline's rings as flat arrays, part by part, each part's shell first.

    The one form every layer passes rings in: no per-ring Python objects
    (at 150k parts those cost more than the core's whole new-mu step), the
    per-part lists made only when asked for.

    Parameters
    ----------
    vertices : (k,) int array
        Input indices, ring after ring (open rings).
    length : (r,) int array
        Vertices of each ring.
    part : (r,) int array
        Part of each ring, non-decreasing.
    n_parts : int
        Number of parts.

    Examples
    --------
    >>> import numpy as np
    >>> f = RingArrays.of([[np.arange(4), np.arange(4, 7)], [np.arange(7, 10)]])
    >>> f.length.tolist(), f.part.tolist(), f.n_holes().tolist()
    ([4, 3, 3], [0, 0, 1], [1, 0])
    >>> [len(r) for r in f.part_rings(0)]
    [4, 3]
    """

    def __init__(self, vertices, length, part, n_parts):
        self.vertices = np.asarray(vertices, dtype=np.int64)
        self.length = np.asarray(length, dtype=np.int64)
        self.part = np.asarray(part, dtype=np.int64)
        self.n_parts = int(n_parts)
        self._lists = None

    @classmethod
    def of(cls, rings) -> "RingArrays":
        """From per-part ``[shell, hole, ...]`` lists, or a reconstruction (``ring_arrays``)."""
        if isinstance(rings, cls):
            return rings
        if hasattr(rings, "ring_arrays"):
            vertices, length, part = rings.ring_arrays
            return cls(vertices, length, part, rings.n_parts)
        v, length, part = flatten_rings(rings)
        if v is None:
            return cls(np.zeros(0), np.zeros(0), np.zeros(0), len(rings))
        return cls(v, length, part, len(rings))

    def lists(self) -> list:
        """Per part ``[shell, hole, ...]`` (made once)."""
        if self._lists is None:
            cut = np.cumsum(self.length)[:-1]
            rings = np.split(self.vertices, cut) if len(self.length) else []
            first = np.searchsorted(self.part, np.arange(self.n_parts + 1))
            self._lists = [rings[a:b] for a, b in zip(first[:-1], first[1:])]
        return self._lists

    def part_rings(self, pid: int) -> list:
        """``[shell, hole, ...]`` of one part, without building every list."""
        a, b = np.searchsorted(self.part, [pid, pid + 1])
        ends = np.cumsum(self.length[: b])
        return [self.vertices[ends[i] - self.length[i] : ends[i]] for i in range(a, b)]

    def n_holes(self) -> np.ndarray:
        """Holes of each part."""
        return np.bincount(self.part, minlength=self.n_parts) - 1


def _ragged(vertices, length, part, coords):
    """Closed ring coordinates and GeoArrow offsets of flat rings: ``(xy, ring_off, part_off)``.

    Polygons are then built in one shapely call from flat coordinates and
    offsets: no intermediate ring and polygon objects to create, copy into
    their parents and free, which cost twice the building at 200k parts.
    """
    length = np.asarray(length, dtype=np.int64)
    part = np.asarray(part, dtype=np.int64)
    closed = length + 1
    ring_off = np.zeros(len(length) + 1, dtype=np.int64)
    np.cumsum(closed, out=ring_off[1:])
    k = np.arange(int(ring_off[-1])) - np.repeat(ring_off[:-1], closed)  # place in its ring
    k[ring_off[1:] - 1] = 0  # the closing vertex is the first
    src = np.repeat(np.cumsum(length) - length, closed) + k
    # points as complex numbers: x and y of a vertex in one gather
    z = np.ascontiguousarray(coords, dtype=float).view(np.complex128).ravel()
    xy = z[np.asarray(vertices)[src]].view(np.float64).reshape(-1, 2)
    n_parts = int(part[-1]) + 1
    part_off = np.zeros(n_parts + 1, dtype=np.int64)
    np.cumsum(np.bincount(part, minlength=n_parts), out=part_off[1:])
    return xy, ring_off, part_off


def rings_to_polygons(rings, coords):
    """One shapely Polygon per part.

    Parameters
    ----------
    rings : list of lists of int arrays
        Per part, ``[shell, hole, ...]`` as indices into ``coords`` (open rings).
    coords : (n, 2) float array
        Coordinates the indices refer to (typically the source coordinates).

    Returns
    -------
    numpy.ndarray of shapely.Polygon

    Examples
    --------
    >>> import numpy as np
    >>> xy = np.array([[0., 0], [1, 0], [1, 1], [0, 1]])
    >>> rings_to_polygons([[np.array([0, 1, 2, 3])]], xy)[0].area
    1.0
    """
    verts, length, part_of_ring = flatten_rings(rings)
    if verts is None:
        return np.empty(0, dtype=object)
    return flat_rings_to_polygons(verts, length, part_of_ring, coords)


def flat_rings_to_polygons(vertices, length, part, coords):
    """One shapely Polygon per part from flat rings (as :func:`flat_rings_to_multipolygon`).

    Examples
    --------
    >>> import numpy as np
    >>> xy = np.array([[0., 0], [1, 0], [1, 1], [0, 1]])
    >>> flat_rings_to_polygons(np.arange(4), np.array([4]), np.array([0]), xy)[0].area
    1.0
    """
    import shapely

    if len(length) == 0:
        return np.empty(0, dtype=object)
    xy, ring_off, part_off = _ragged(vertices, length, part, coords)
    return shapely.from_ragged_array(shapely.GeometryType.POLYGON, xy, (ring_off, part_off))


def rings_to_multipolygon(rings, coords):
    """All parts as one shapely MultiPolygon (empty when there are no parts).

    Examples
    --------
    >>> import numpy as np
    >>> xy = np.array([[0., 0], [1, 0], [1, 1], [0, 1]])
    >>> rings_to_multipolygon([[np.array([0, 1, 2, 3])]], xy).geom_type
    'MultiPolygon'
    """
    import shapely

    return shapely.multipolygons(rings_to_polygons(rings, coords))


def flat_rings_to_multipolygon(vertices, length, part, coords):
    """A MultiPolygon from rings given as flat arrays (no per-ring Python objects).

    ``vertices``: indices into ``coords``, ring after ring (open rings);
    ``length``: vertices per ring; ``part``: part of each ring, non-decreasing,
    each part's shell first.

    Examples
    --------
    >>> import numpy as np
    >>> xy = np.array([[0., 0], [3, 0], [3, 3], [0, 3], [1, 1], [1, 2], [2, 2], [2, 1]])
    >>> g = flat_rings_to_multipolygon(np.arange(8), np.array([4, 4]), np.array([0, 0]), xy)
    >>> g.geom_type, g.area
    ('MultiPolygon', 8.0)
    """
    import shapely

    if len(length) == 0:
        return shapely.MultiPolygon()
    xy, ring_off, part_off = _ragged(vertices, length, part, coords)
    n_parts = len(part_off) - 1
    offsets = (ring_off, part_off, np.array([0, n_parts], dtype=np.int64))
    return shapely.from_ragged_array(shapely.GeometryType.MULTIPOLYGON, xy, offsets)[0]


def flat_rings_area(vertices, length, coords):
    """Area of the region of flat rings (shells counter-clockwise, holes clockwise), numpy only.

    The shoelace sum over every ring: holes, clockwise, subtract themselves.
    No shapely, so the core's automatic mu works where shapely is missing
    (QGIS's Python, the PostgreSQL server's PL/Python).

    Examples
    --------
    >>> import numpy as np
    >>> xy = np.array([[0., 0], [3, 0], [3, 3], [0, 3], [1, 1], [1, 2], [2, 2], [2, 1]])
    >>> float(flat_rings_area(np.arange(8), np.array([4, 4]), xy))
    8.0
    """
    length = np.asarray(length, dtype=np.int64)
    if len(length) == 0:
        return 0.0
    p = np.asarray(coords, dtype=float)[vertices]
    p = p - p.min(axis=0)  # small numbers: no cancellation at UTM-sized coordinates
    # an exact power-of-two scale to unit size: no overflow at 1e300, no underflow
    # at 1e-300 in the products; scaled back exactly (inf only past the float range)
    _, e = np.frexp(max(float(np.abs(p).max()), np.finfo(float).tiny))
    p = np.ldexp(p, -int(e))
    ends = np.cumsum(length)
    nxt = np.arange(1, len(p) + 1)
    nxt[ends - 1] = ends - length  # each ring's last vertex is followed by its first
    unit = 0.5 * float(np.sum(p[:, 0] * p[nxt, 1] - p[nxt, 0] * p[:, 1]))
    with np.errstate(over="ignore"):
        return float(np.ldexp(unit, 2 * int(e)))


def triangles_to_polygons(triangles, coords):
    """One triangle Polygon per row of ``triangles`` (indices into ``coords``)."""
    import shapely

    triangles = np.asarray(triangles)
    if len(triangles) == 0:
        return np.empty(0, dtype=object)
    xy = np.asarray(coords, dtype=float)[triangles]  # (k, 3, 2)
    return shapely.polygons(xy)
