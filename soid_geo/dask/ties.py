"""One triangulation for cocircular points, whoever computes it.

Where four or more points lie exactly on one empty circle, the Delaunay
triangulation is not unique: the cell they bound (a convex cocircular
polygon) may be cut by any set of diagonals, and Qhull's cut depends on
everything else it was given.  Two partitions holding the same cell would
then keep overlapping faces.  :func:`canonical_ties` makes the cut a pure
function of the cell: its faces are found as the faces joined across edges
whose incircle test is exactly zero (Shewchuk's error bound, exact rational
arithmetic where the floats cannot tell), and replaced by the fan from the
cell's vertex that comes first in ``order`` (the smallest global id, i.e.
the first in the input).  Every partition then cuts every cell the same way.

Applying the same function in the single-machine core would make the
single-machine and distributed triangulations identical even on lattice
data (it is cheap where there are no ties: one vectorised incircle test per
interior edge).

Examples
--------
>>> import numpy as np
>>> from soid_geo.core.triangulation import triangulate
>>> xy = np.array([[0., 0], [1, 0], [1, 1], [0, 1]])          # one cocircular cell
>>> tri, nb, _ = triangulate(xy, "scipy")
>>> tri2, nb2, n = canonical_ties(xy, tri, nb, order=np.array([3, 2, 1, 0]))
>>> n, sorted(map(sorted, tri2.tolist()))                     # the fan from point 3
(1, [[0, 1, 3], [1, 2, 3]])
"""

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..core.triangulation import neighbours_from_triangles

__all__ = ["canonical_ties", "incircle_sign"]

_NEXT = np.array([1, 2, 0])
_EPS = np.finfo(np.float64).eps / 2
_ICC = (10.0 + 96.0 * _EPS) * _EPS  # Shewchuk's iccerrboundA


def incircle_sign(a, b, c, d):
    """Sign of the incircle determinant: +1 where ``d`` is inside the circle of CCW ``abc``.

    Floating point with Shewchuk's error bound; the few undecided cases are
    evaluated exactly in rationals, so cocircular points get 0, exactly.

    Examples
    --------
    >>> a, b, c = np.array([[0., 0]]), np.array([[1., 0]]), np.array([[0., 1]])
    >>> incircle_sign(a, b, c, np.array([[1., 1]])), incircle_sign(a, b, c, np.array([[.5, .5]]))
    (array([0]), array([1]))
    """
    a, b, c, d = (np.asarray(v, dtype=np.float64).reshape(-1, 2) for v in (a, b, c, d))
    adx, ady = a[:, 0] - d[:, 0], a[:, 1] - d[:, 1]
    bdx, bdy = b[:, 0] - d[:, 0], b[:, 1] - d[:, 1]
    cdx, cdy = c[:, 0] - d[:, 0], c[:, 1] - d[:, 1]
    alift, blift, clift = adx * adx + ady * ady, bdx * bdx + bdy * bdy, cdx * cdx + cdy * cdy
    det = (alift * (bdx * cdy - cdx * bdy) + blift * (cdx * ady - adx * cdy)
           + clift * (adx * bdy - bdx * ady))
    perm = (alift * (np.abs(bdx * cdy) + np.abs(cdx * bdy))
            + blift * (np.abs(cdx * ady) + np.abs(adx * cdy))
            + clift * (np.abs(adx * bdy) + np.abs(bdx * ady)))
    sign = np.sign(det).astype(np.int64)
    # the translation by d is itself rounded: the bound covers the products, so
    # anything near it goes to exact arithmetic on the untranslated floats
    unsure = ~(np.abs(det) > 4.0 * _ICC * perm)
    for i in np.flatnonzero(unsure):
        sign[i] = _incircle_exact(a[i], b[i], c[i], d[i])
    return sign


def _incircle_exact(a, b, c, d):
    from fractions import Fraction

    ax, ay, bx, by, cx, cy, dx, dy = (Fraction(float(v)) for v in (*a, *b, *c, *d))
    adx, ady, bdx, bdy, cdx, cdy = ax - dx, ay - dy, bx - dx, by - dy, cx - dx, cy - dy
    det = ((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
           + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
           + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady))
    return (det > 0) - (det < 0)


#: Faces per block of the tie search: temporaries that stay in cache.
_BLOCK = 1 << 15


def _tie_edges(xy, tri, nb):
    """Interior edges ``(f, g)`` (each once, f < g) whose four points are exactly cocircular.

    By blocks of faces: the three corners of each face are gathered once for
    its three edges, and the float incircle determinant with Shewchuk's error
    bound settles nearly every edge; only the undecided ones are evaluated
    exactly (:func:`incircle_sign`).
    """
    m = len(tri)
    out_f, out_g = [], []
    # a face's corners summed: the corner of g opposite an edge (e0, e1) is the sum
    # less e0 and e1 (one gather per edge, not g's three corners)
    tsum = tri[:, 0].astype(np.int64) + tri[:, 1] + tri[:, 2]
    for s in range(0, m, _BLOCK):
        t = tri[s:s + _BLOCK]
        n = nb[s:s + _BLOCK]
        p = xy.take(t, axis=0)  # (b, 3, 2); take: several times faster than xy[t]
        ax, ay = p[:, 0, 0], p[:, 0, 1]
        bx, by = p[:, 1, 0], p[:, 1, 1]
        cx, cy = p[:, 2, 0], p[:, 2, 1]
        f_ids = np.arange(s, s + len(t))
        for k in range(3):
            g = n[:, k]
            sel = np.flatnonzero(g > f_ids)  # each interior edge once
            if len(sel) == 0:
                continue
            gg = g[sel]
            e0 = t[sel, k].astype(np.int64)
            e1 = t[sel, (k + 1) % 3].astype(np.int64)
            d = xy.take(tsum.take(gg) - e0 - e1, axis=0)
            dx, dy = d[:, 0], d[:, 1]
            adx, ady = ax[sel] - dx, ay[sel] - dy
            bdx, bdy = bx[sel] - dx, by[sel] - dy
            cdx, cdy = cx[sel] - dx, cy[sel] - dy
            alift = adx * adx + ady * ady
            blift = bdx * bdx + bdy * bdy
            clift = cdx * cdx + cdy * cdy
            bc = bdx * cdy - cdx * bdy
            ca = cdx * ady - adx * cdy
            ab = adx * bdy - bdx * ady
            det = alift * bc + blift * ca + clift * ab
            perm = (alift * (np.abs(bdx * cdy) + np.abs(cdx * bdy))
                    + blift * (np.abs(cdx * ady) + np.abs(adx * cdy))
                    + clift * (np.abs(adx * bdy) + np.abs(bdx * ady)))
            unsure = np.flatnonzero(~(np.abs(det) > 4.0 * _ICC * perm))
            if len(unsure) == 0:
                continue
            rows = sel[unsure]
            sign = incircle_sign(p[rows, 0], p[rows, 1], p[rows, 2], d[unsure])
            hit = sign == 0
            out_f.append(f_ids[rows[hit]])
            out_g.append(gg[unsure[hit]])
    if not out_f:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(out_f).astype(np.int64), np.concatenate(out_g).astype(np.int64)


def canonical_ties(xy, tri, nb, order, faces=None):
    """Re-cut every exactly cocircular Delaunay cell as the fan from its first vertex.

    Parameters
    ----------
    xy : (n, 2) float array
    tri : (m, 3) int array
        Counter-clockwise Delaunay triangles (indices into ``xy``).
    nb : (m, 3) int array
        Face across the half-edge from corner k to k + 1, -1 on the hull.
    order : (n,) int array
        Rank of each point (smallest first): the fan's apex is the cell's
        vertex of smallest rank.
    faces : int array, optional
        Only cells containing one of these faces are re-cut (default all).

    Returns
    -------
    tri, nb : arrays
        The triangulation with its cells re-cut (unchanged where no tie).
    n_cells : int
        Cells re-cut.
    """
    m = len(tri)
    if m < 2:
        return tri, nb, 0
    fa, ga = _tie_edges(xy, tri, nb)
    if len(fa) == 0:
        return tri, nb, 0
    graph = coo_matrix((np.ones(len(fa), np.int8), (fa, ga)), shape=(m, m))
    n_comp, comp = connected_components(graph, directed=False)
    size = np.bincount(comp, minlength=n_comp)
    cells = np.flatnonzero(size >= 2)
    if faces is not None:
        wanted = np.zeros(n_comp, dtype=bool)
        wanted[comp[np.asarray(faces)]] = True
        cells = cells[wanted[cells]]
    if len(cells) == 0:
        return tri, nb, 0
    in_cell = np.isin(comp, cells)
    cf = np.flatnonzero(in_cell)
    # vertices of each cell, in angular order around the cell's circle
    pairs = np.column_stack([np.repeat(comp[cf], 3), tri[cf].ravel()])
    pairs = np.unique(pairs, axis=0)
    cell_of, vert = pairs[:, 0], pairs[:, 1]
    first_face = np.full(n_comp, -1, dtype=np.int64)
    first_face[comp[cf[::-1]]] = cf[::-1]
    centre = _circumcentres(xy, tri[first_face[cell_of]])
    ang = np.arctan2(xy[vert, 1] - centre[:, 1], xy[vert, 0] - centre[:, 0])
    seq = np.lexsort((ang, cell_of))
    cell_of, vert = cell_of[seq], vert[seq]
    start = np.flatnonzero(np.concatenate([[True], cell_of[1:] != cell_of[:-1]]))
    count = np.diff(np.append(start, len(cell_of)))
    # rotate each cell's cycle so that its vertex of smallest rank comes first
    rank = order[vert]
    cell_idx = np.repeat(np.arange(len(start)), count)
    pos = np.arange(len(vert)) - start[cell_idx]
    apex = np.full(len(start), np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(apex, cell_idx, rank)
    shift = np.full(len(start), len(vert), dtype=np.int64)
    np.minimum.at(shift, cell_idx, np.where(rank == apex[cell_idx], pos, len(vert)))
    ring = np.empty_like(vert)
    ring[start[cell_idx] + (pos - shift[cell_idx]) % count[cell_idx]] = vert
    # the fan: (v0, v_i, v_{i+1}), i = 1 .. count - 2, counter-clockwise
    n_tri = count - 2
    base = np.repeat(start, n_tri)
    i = np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri) + 1
    fan = np.column_stack([ring[base], ring[base + i], ring[base + i + 1]])
    keep = np.flatnonzero(~in_cell)
    new_tri = np.vstack([tri[keep], fan]).astype(tri.dtype)
    return new_tri, neighbours_from_triangles(new_tri).astype(nb.dtype), len(start)


def _circumcentres(xy, tri):
    p = xy.take(tri, axis=0)
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    bx, by = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    cx, cy = c[:, 0] - a[:, 0], c[:, 1] - a[:, 1]
    d = 2.0 * (bx * cy - by * cx)
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    return np.column_stack([a[:, 0] + (cy * b2 - by * c2) / d, a[:, 1] + (bx * c2 - cx * b2) / d])
