"""Delaunay triangulation backends behind one seam.

A backend takes centred (n, 2) float64 coordinates of distinct points and
returns ``(triangles, neighbours)``: triangles as an (m, 3) integer array
oriented counter-clockwise, and neighbours as an (m, 3) array where
``neighbours[f, k]`` is the face across the half-edge from corner ``k`` to
corner ``k + 1`` (-1 on the convex hull), or ``None`` when the backend does
not know them (they are then derived by sorting edge keys).

scipy's Qhull is the default and the fallback that always works; faster
backends plug in through :func:`register_backend`.
"""

import numpy as np

from .arrays import abs_max, column_bounds, run_blocks
from .errors import DegenerateInputError, InvalidParameterError

__all__ = [
    "triangulate",
    "register_backend",
    "available_backends",
    "installed_backends",
    "neighbours_from_triangles",
    "spatial_order",
]

_BACKENDS: dict = {}

#: Faces whose doubled area is below this many rounding units
#: (eps * |coordinates| * longest edge) are flat (collinear corners) and dropped.
FLAT_ROUNDING = 16.0


def register_backend(name, func, *, priority=0):
    """Register a triangulation backend.

    Parameters
    ----------
    name : str
        Name users pass as ``backend=``.
    func : callable
        ``func(points) -> (triangles, neighbours_or_None)``; it may raise
        ImportError when its library is missing.
    priority : int
        ``backend="auto"`` tries backends from the highest priority down.
    """
    _BACKENDS[name] = (priority, func)


def installed_backends():
    """Names of every registered backend whose library imports, "auto" ones first."""
    names = []
    for name, (_, func) in sorted(_BACKENDS.items(), key=lambda kv: -kv[1][0]):
        probe = getattr(func, "available", None)
        if probe is None or probe():
            names.append(name)
    return names


def available_backends():
    """Names of the backends "auto" may use (library importable, priority >= 0), best first."""
    return [name for name in installed_backends() if _BACKENDS[name][0] >= 0]


def _scipy_backend(points):
    from scipy.spatial import Delaunay

    # "Qbb Qc Qz Q12" is scipy's default for 2-D; "Qt" would triangulate
    # non-simplicial facets, which Delaunay already does.
    tri = Delaunay(points)
    # scipy's neighbours[f, j] is the face opposite corner j, i.e. across the
    # edge from corner j+1 to corner j+2: rotate to index by edge start.
    return tri.simplices, tri.neighbors[:, [2, 0, 1]]


register_backend("scipy", _scipy_backend, priority=0)


def _has_module(name):
    from importlib.util import find_spec

    return lambda: find_spec(name) is not None


def _shull_backend(points):
    # shull (Rust sweep-hull, exact predicates) is GPLv3: an optional extra,
    # never a dependency.  Its neighbours follow scipy's "opposite corner j".
    import shull

    try:
        tri = shull.Delaunay(points)
    except ValueError as err:  # collinear or too few distinct points
        raise DegenerateInputError(f"the points could not be triangulated: {err}") from None
    return tri.simplices, tri.neighbors[:, [2, 0, 1]]


_shull_backend.available = _has_module("shull")  # type: ignore[attr-defined]


def _cdt_backend(points):
    # CDT (MPL-2.0, robust predicates).  It rejects duplicates, which the
    # core merges first; its neighbour k is already across edge k -> k+1,
    # and after erasing the super-triangle vertex i is input point i.
    import pythoncdt as cdt

    t = cdt.Triangulation(
        cdt.VertexInsertionOrder.AUTO, cdt.IntersectingConstraintEdges.NOT_ALLOWED, 0.0
    )
    t.insert_vertices(np.ascontiguousarray(points, dtype=np.float64))
    if t.vertices_count() == len(points) + 3:
        tri, nb = _drop_super_triangle(t.triangles_array(copy=False))
    else:  # pragma: no cover - a CDT whose layout differs: let it do the work
        t.erase_super_triangle()
        tt = t.triangles_array(copy=False)
        # uint32 NO_NEIGHBOR (2**32 - 1) reads as -1 in int32.
        tri = np.ascontiguousarray(tt["vertices"]).view(np.int32)
        nb = np.ascontiguousarray(tt["neighbors"]).view(np.int32)
    if len(tri) == 0:
        raise DegenerateInputError("the points could not be triangulated: all are collinear")
    return tri, nb


def _drop_super_triangle(tt):
    """CDT's faces without its super-triangle, with neighbours renumbered.

    The super-triangle's vertices are CDT's vertices 0, 1, 2 (input point i
    is vertex i + 3); only the few faces touching them (about as many as
    hull edges) go, by :func:`remove_faces`: several times faster than CDT's
    own erase at 1M points.  CDT's NO_NEIGHBOR (2**32 - 1) reads as -1 in
    int32.
    """
    raw = tt.view(np.uint32).reshape(len(tt), 6)  # vertices 0:3, neighbours 3:6
    gone = np.flatnonzero(np.minimum(np.minimum(raw[:, 0], raw[:, 1]), raw[:, 2]) < 3)
    tri = raw[:, :3].view(np.int32) - 3
    nb = np.ascontiguousarray(raw[:, 3:].view(np.int32))
    return remove_faces(tri, nb, gone)


def remove_faces(tri, nb, gone):
    """Remove faces ``gone`` (sorted, unique) from a triangulation, in place.

    Each removed face below the new end is filled with a kept face from
    beyond it, so only the neighbours of removed and moved faces are
    renumbered (-1 where the neighbour was removed): the cost is in the few
    removed faces, not in the whole triangulation, and nothing full-size is
    allocated.  Returns prefix views ``tri[:m], nb[:m]`` (still contiguous).

    Examples
    --------
    >>> import numpy as np
    >>> tri = np.array([[0, 1, 2], [2, 1, 3], [3, 1, 4]])
    >>> nb = np.array([[-1, 1, -1], [0, 2, -1], [1, -1, -1]])
    >>> t, n = remove_faces(tri, nb, np.array([0]))
    >>> t.tolist(), n.tolist()
    ([[3, 1, 4], [2, 1, 3]], [[1, -1, -1], [-1, 0, -1]])
    """
    m_all = len(tri)
    m = m_all - len(gone)
    if len(gone) == 0:
        return tri, nb
    holes = gone[gone < m]  # slots to fill ...
    tail = np.setdiff1d(np.arange(m, m_all), gone)  # ... with these kept faces
    # Faces pointing at a removed or moved face are neighbours of one.
    touched = np.concatenate([nb[gone].ravel(), nb[tail].ravel()])
    touched = np.unique(touched[touched >= 0])
    tri[holes] = tri[tail]
    nb[holes] = nb[tail]
    old_ids = np.concatenate([gone, tail]).astype(nb.dtype)
    new_ids = np.concatenate([np.full(len(gone), -1), holes]).astype(nb.dtype)
    order = np.argsort(old_ids)
    old_sorted, new_sorted = old_ids[order], new_ids[order]

    def renumber(ids):
        pos = np.searchsorted(old_sorted, ids).clip(max=len(old_sorted) - 1)
        return np.where(old_sorted[pos] == ids, new_sorted[pos], ids)

    # Rows to fix: the touched faces where they now are (removed ones: none).
    rows = renumber(touched)
    rows = rows[(rows >= 0) & (rows < m)]
    nb[rows] = renumber(nb[rows])
    return tri[:m], nb[:m]


_cdt_backend.available = _has_module("pythoncdt")  # type: ignore[attr-defined]

# "auto" order: robust and fast first (docs/benchmarks.md); scipy always works.
# shull is fastest but leaves a point out of every face next to a nearly
# collinear hull (tests/core/test_backends.py), so "auto" never picks it:
# it is used only when asked for by name.
register_backend("pythoncdt", _cdt_backend, priority=10)
register_backend("shull", _shull_backend, priority=-10)


def neighbours_from_triangles(triangles):
    """Face across each half-edge, found by sorting undirected edge keys.

    Parameters
    ----------
    triangles : (m, 3) int array
        Counter-clockwise triangles.

    Returns
    -------
    (m, 3) int64 array
        ``out[f, k]`` is the face across the edge from corner k to k+1, or -1.

    Examples
    --------
    >>> import numpy as np
    >>> neighbours_from_triangles(np.array([[0, 1, 2], [2, 1, 3]]))
    array([[-1,  1, -1],
           [ 0, -1, -1]])
    """
    m = len(triangles)
    a = triangles.ravel()
    b = triangles[:, [1, 2, 0]].ravel()
    lo = np.minimum(a, b).astype(np.int64)
    hi = np.maximum(a, b).astype(np.int64)
    key = lo * (int(hi.max(initial=0)) + 1) + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    out = np.full(3 * m, -1, dtype=np.int64)
    first = order[:-1][same]
    second = order[1:][same]
    out[first] = second // 3
    out[second] = first // 3
    return out.reshape(m, 3)


#: Faces per block in whole-triangulation passes: small temporaries, reused
#: from block to block (fresh large arrays cost page faults).
_FACE_BLOCK = 1 << 14


def _orient_ccw(points, triangles, neighbours, near):
    """Turn clockwise faces counter-clockwise; find the faces with ``|cross| <= near``.

    Returns ``(triangles, neighbours, cand, cross_cand)``: the few faces
    whose doubled area is at most ``near`` (flat candidates) and their
    cross products.  By blocks of faces, with the three corners of a face
    gathered at once as complex numbers (x and y share a cache line); no
    full-size cross-product array is kept.
    """
    z = np.ascontiguousarray(points, dtype=np.float64).view(np.complex128).ravel()
    found = {}  # block start -> (flips, candidates, their cross products)

    def block(f, _, __):
        c = z[triangles[f]]
        e1 = c[:, 1] - c[:, 0]
        e2 = c[:, 2] - c[:, 0]
        cross = e1.real * e2.imag - e1.imag * e2.real
        near_here = np.flatnonzero(np.abs(cross) <= near)
        found[f.start] = (np.flatnonzero(cross < 0) + f.start, near_here + f.start,
                          cross[near_here])

    run_blocks(block, len(triangles), _FACE_BLOCK)
    parts = [found[s] for s in sorted(found)]  # in face order, whatever the threads did
    flips = [p[0] for p in parts]
    cands = [p[1] for p in parts]
    crosses = [p[2] for p in parts]
    flip = np.concatenate(flips) if flips else np.zeros(0, dtype=np.int64)
    if len(flip):
        triangles = triangles.copy()
        triangles[flip] = triangles[flip][:, [0, 2, 1]]
        if neighbours is not None:
            # edges (0->1, 1->2, 2->0) become (0->2, 2->1, 1->0): the face
            # across new edge k is the one across old edge (2, 1, 0)[k].
            neighbours = neighbours.copy()
            neighbours[flip] = neighbours[flip][:, [2, 1, 0]]
    if not cands:
        return triangles, neighbours, np.zeros(0, dtype=np.int64), np.zeros(0)
    return triangles, neighbours, np.concatenate(cands), np.concatenate(crosses)


def spatial_order(points):
    """A permutation of ``points`` along a Z-order (Morton) curve.

    Numbering points in this order before triangulating makes every later
    gather (coordinates, radii of the corners of each face) nearly sequential
    in memory: several times faster at a million points, and the
    triangulators themselves run faster on it.  Ties are broken by index, so
    the order does not depend on the sorting algorithm.

    Examples
    --------
    >>> import numpy as np
    >>> spatial_order(np.array([[1.0, 1.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    array([1, 2, 3, 0])
    """
    n = len(points)
    lo, hi = column_bounds(points)
    span = float((hi - lo).max()) or 1.0

    def spread(v):  # 16 bits to the even bits of 32
        v = (v | (v << np.uint64(8))) & np.uint64(0x00FF00FF)
        v = (v | (v << np.uint64(4))) & np.uint64(0x0F0F0F0F)
        v = (v | (v << np.uint64(2))) & np.uint64(0x33333333)
        return (v | (v << np.uint64(1))) & np.uint64(0x55555555)

    # Unique keys (code, index) built by blocks (small temporaries): a plain
    # in-place sort of values, no argsort needed.
    key = np.empty(n, dtype=np.uint64)
    step = 1 << 16
    for s in range(0, n, step):
        q = ((points[s : s + step] - lo) * (65535.0 / span)).astype(np.uint64)
        code = spread(q[:, 0]) | (spread(q[:, 1]) << np.uint64(1))
        if n >= 2**32:  # pragma: no cover - beyond any sample that fits in memory
            key[s : s + step] = code
        else:
            key[s : s + step] = (code << np.uint64(32)) | np.arange(
                s, s + len(q), dtype=np.uint64
            )
    if n >= 2**32:  # pragma: no cover
        return np.argsort(key, kind="stable")
    key.sort()
    return (key & np.uint64(0xFFFFFFFF)).astype(np.int64)


def triangulate(points, backend="auto", *, rounding_scale=1.0):
    """Delaunay triangulation of distinct, centred points.

    Parameters
    ----------
    points : (n, 2) float64 array
        Distinct points, preferably centred on the origin.
    backend : str, default "auto"
        A registered backend name, or "auto" for the best one installed.
    rounding_scale : float, default 1
        Magnitude, in units of ``points``, at which the input coordinates
        were rounded (before centring and scaling): it sets the bound under
        which a face counts as flat.

    Returns
    -------
    triangles : (m, 3) int32 or int64 array
        Counter-clockwise triangles; zero-area faces are dropped.
    neighbours : (m, 3) int array of the same type
        Face across each half-edge (corner k to k+1), -1 where none.
    backend : str
        The backend used.

    Examples
    --------
    >>> import numpy as np
    >>> tri, nb, name = triangulate(np.array([[0., 0], [1, 0], [0, 1], [1, 1]]), "scipy")
    >>> tri.shape, name
    ((2, 3), 'scipy')
    """
    if backend == "auto":
        names = available_backends()
    elif backend in _BACKENDS:
        names = [backend]
    else:
        raise InvalidParameterError(
            f"unknown triangulation backend {backend!r}; choose one of "
            f"{sorted(_BACKENDS)} or 'auto'"
        )
    last_error = None
    for name in names:
        try:
            triangles, neighbours = _BACKENDS[name][1](points)
        except ImportError as err:  # library missing: try the next backend
            last_error = err
            continue
        except Exception as err:  # noqa: BLE001 - a backend's own failure
            # Under "auto" a failing fast backend gives way to the next one
            # (scipy last, which raises its own clear errors); named, it fails.
            if backend != "auto" or name == names[-1]:
                raise
            last_error = err
            continue
        break
    else:
        raise InvalidParameterError(f"triangulation backend {backend!r} unavailable: {last_error}")
    # Keep the backend's int32 where it has it: half the memory of int64.
    idt = np.int32 if np.asarray(triangles).dtype == np.int32 else np.int64
    triangles = np.asarray(triangles, dtype=idt)
    if neighbours is not None:
        neighbours = np.asarray(neighbours, dtype=idt)
    # A face of (nearly) collinear corners is no region, and the sign of its
    # rounded area is noise: flipping it would overlap its neighbour.  Such
    # faces only occur on the hull (as Qhull's merged-facet slivers), so they
    # are dropped when the cross product is within its rounding error,
    # about eps * |coordinates| * (longest edge); a thin but real triangle
    # stays.
    extent = abs_max(points)
    tol = FLAT_ROUNDING * np.finfo(float).eps * max(extent, rounding_scale)
    # No edge is longer than 2 sqrt(2) * extent, so only faces with
    # |cross| <= tol * 3 * extent can be flat: measure those few only.
    triangles, neighbours, cand, cross = _orient_ccw(
        points, triangles, neighbours, tol * 3.0 * extent
    )
    x, y = points[:, 0], points[:, 1]
    size2 = np.zeros(len(cand))
    for i in range(3):  # three vectorised passes, one per edge of each candidate
        a, b = triangles[cand, i], triangles[cand, (i + 1) % 3]
        np.maximum(size2, (x.take(a) - x.take(b)) ** 2 + (y.take(a) - y.take(b)) ** 2, out=size2)
    flat = np.zeros(len(triangles), dtype=bool)
    flat[cand] = np.abs(cross) <= tol * np.sqrt(size2)
    if neighbours is None:
        triangles = triangles[~flat]
        neighbours = neighbours_from_triangles(triangles).astype(triangles.dtype)
    elif flat.any():  # a zero-area face is no region: remove it, locally
        if not (triangles.flags.writeable and neighbours.flags.writeable):
            triangles, neighbours = triangles.copy(), neighbours.copy()
        triangles, neighbours = remove_faces(triangles, neighbours, np.flatnonzero(flat))
    return triangles, neighbours, name
