"""Bridges across long gaps: two parts joined by a few long faces are cut apart (issue #12).

One global mu cannot keep a long, narrow gap open: the first face across it
enters where the gap is narrowest, with the faces the parts need to fill in,
so ``mu="auto"`` (the area-stability rule on the k-th-neighbour scale) joins
two parts that a strip of empty space separates along most of their facing
shores.  A strip w x L empty under the points' density rho has probability
about exp(-rho w L): far from chance once it is long, whatever mu says.

:func:`bridge_faces` finds such bridges below the chosen mu and returns the
faces to bar:

1. **Merges of big components.**  On a grid of mus from the chosen mu down
   to half of it (:data:`BRIDGE_STEP`), the components of kept faces; each
   merge of two components of :data:`BRIDGE_MIN_POINTS` points or more, from
   one level to the next, is a candidate.  Its *crossing edges* are the
   Delaunay edges from one side's points to the other's with threshold up to
   :data:`BRIDGE_GAP` times mu: *closed* where the threshold is at most mu,
   *open* above.
2. **Each side grown near the merge.**  The two sides of a candidate are
   grown over the chosen mu's kept edges within a graph distance of the
   merge's own crossing edges (:data:`BRIDGE_REACH` edges at mu: that many
   times 2 mu r, r the median scale there), every point of that region to
   the nearer side along the kept edges inside it, and their crossing edges
   in it counted again.  (Until session 6 the sides grew over the whole
   part: the same cuts on every run of ``make quality`` from a reach of 16
   on, but a cost of candidates times points, 18 searches over 10M points
   on a uniform layer.)  A bridge is cut when at least
   :data:`BRIDGE_MIN_OPEN` of them are still open (the gap is long) and the
   median threshold of the closed ones is at least :data:`BRIDGE_LONG`
   times mu: a bridge's own edges span the
   gap, so they are long for the points they join, while a part that falls
   apart below mu (a uniform blob, the arms of a bay) comes apart along
   edges of ordinary length (median 0.46 of mu on the benchmark's candidates
   of one true part, against 0.62 across true gaps).
3. **The cut.**  Every side cut off is a seed (a deeper one replaces the
   side it lies in); the other points of the part go to the nearest seed
   along the kept edges, and the kept faces whose corners go to different
   seeds are barred.  What is left of the part splits along the gap; the
   pieces keep or lose their place by their points, as any part.
4. **The pieces checked.**  Two pieces whose closed crossing edges have a
   median threshold under :data:`BRIDGE_TOUCH` times mu meet along ordinary
   edges (a deeper cut replaced a side, and the nearest-seed step drew the
   line through the part's inside): they are one piece again.

All of it is a count or a ratio of thresholds: invariant under translation,
rotation and scale.  Nothing loops per point, edge or face: one full
components pass at the lowest level and small passes on its labels above,
then a loop over the candidate merges, which a cheap test on the two sides'
own crossing edges keeps to a handful (the few open edges find the pairs
that may pass it); each candidate's search costs its region (two
Dijkstras: on one graph of the kept edges up to 2M points, above on the
region's own, reached in rounds of neighbours inside a straight-line bound
and read off the triangulation, so that nothing in proportion to the
layer is built), and only a cut pays one search over the whole part.
"""

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from .arrays import run_blocks
from .boundary import _COO_KERNEL, _coo_csr, _csr_pattern, _symmetric_components, join_labels
from .robust import AUTO_MIN_POINTS, AUTO_STEP

__all__ = [
    "BRIDGE_STEP",
    "BRIDGE_LEVELS",
    "BRIDGE_MIN_POINTS",
    "BRIDGE_GAP",
    "BRIDGE_MIN_OPEN",
    "BRIDGE_LONG",
    "BRIDGE_TOUCH",
    "BRIDGE_REACH",
    "bridge_faces",
    "barred",
]

#: Ratio between successive mus of the grid below the chosen mu (2 ** (1/6)).
BRIDGE_STEP = AUTO_STEP
#: Levels of the grid below the chosen mu (6: down to half of it).
BRIDGE_LEVELS = 6
#: Points each side of a bridge needs (a part's own minimum).
BRIDGE_MIN_POINTS = AUTO_MIN_POINTS
#: Crossing edges up to this factor of mu are the gap's.
BRIDGE_GAP = 3.0
#: Crossing edges of the gap still open at mu for a bridge to be cut (its length).
BRIDGE_MIN_OPEN = 12
#: Median threshold of a bridge's closed crossing edges, as a share of mu (at least).
BRIDGE_LONG = 0.75
#: Two pieces of a cut part whose closed crossing edges have a median threshold
#: under this share of mu touch along ordinary edges: they are one piece again.
BRIDGE_TOUCH = 0.6
#: How far a candidate's sides grow from the merge, in edges at mu: graph
#: distance up to this many times 2 mu r (r the median scale at the merge).
BRIDGE_REACH = 32.0
#: The cheap test on the merging components themselves, before growing the sides:
#: at least this many open crossing edges, at most this share of them closed.
_FIRST_OPEN = 6
_FIRST_SHARE = 0.8


def _levels_ascending(cx, mu, n_levels, step, vf):
    """Component of each vertex at each grid mu, lowest first (-1: on no kept face).

    ``vf`` is a face of least threshold at each vertex: a vertex enters with
    it and stays in its component (components only merge as mu grows).  The
    lowest level gets a components pass over its own faces; each level above
    joins only the faces that entered since to their kept neighbours, on the
    components' labels (a gather over the labels, not over the faces), and
    only the current level's labels are held.  Labels are int32 (cheaper
    gathers); their numbering is free.
    """
    levels = mu * step ** -np.arange(n_levels, -1, -1, dtype=float)
    # level at which each face enters (n_levels + 1: never), small ints
    small = np.int8 if n_levels < 126 else np.int32
    entry = np.searchsorted(levels, cx.face_mu).astype(small)
    entry_x = np.append(entry, small(n_levels + 1))  # [-1]: no neighbour
    twin = cx.twin.reshape(-1, 3)
    # The lowest level: one pass of the boundary's components kernel on its
    # faces' neighbour table, on their own ids (a face not joined to a
    # neighbour points at itself).
    k = np.flatnonzero(entry == 0).astype(np.int32)
    face_id = np.full(cx.m + 1, -1, dtype=np.int32)  # [-1]: no neighbour (or no face)
    face_id[k] = np.arange(len(k), dtype=np.int32)
    nb = twin[k]
    np.floor_divide(nb, 3, out=nb)  # -1 // 3 = -1: no neighbour
    nb = face_id[nb]
    np.copyto(nb, np.arange(len(k), dtype=np.int32)[:, None], where=nb < 0)
    indptr = np.arange(0, 3 * len(k) + 1, 3, dtype=np.int32)
    n_cur, comp = _symmetric_components(nb.ravel(), indptr, len(k))
    del nb, indptr
    # Ids: the lowest level's components, then the faces entering above, in order.
    face_id[k] = comp
    del k, comp
    n_ids = n_cur
    for i in range(1, n_levels + 1):
        new = np.flatnonzero(entry == i)
        face_id[new] = n_ids + np.arange(len(new), dtype=np.int32)
        n_ids += len(new)
    # Each vertex's id (its first face's; -1: none, or a face never kept) and
    # the level it enters at: its label at a level is its id's there.
    vid = face_id[vf]  # vf -1: face_id's and entry_x's last (none, never)
    ventry = entry_x[vf]

    def labels(cur, i):
        out = np.full(cx.n, -1, dtype=np.int32)
        at = np.flatnonzero(ventry <= i)
        out[at] = cur[vid[at]]
        return out

    # id -> component at the current level (ids entering later: their own)
    ids = np.arange(n_ids, dtype=np.int32)
    out = [labels(ids, 0)]
    for i in range(1, n_levels + 1):
        new = np.flatnonzero(entry == i)  # again: cheaper than holding them
        nb = twin[new] // 3
        ok = entry_x[nb] <= i
        cur = ids[:n_cur + len(new)]
        a = cur[np.repeat(face_id[new], 3).reshape(-1, 3)[ok]]
        b = cur[face_id[nb[ok]]]
        # joined on the touched labels alone (labels stay below the bound nn)
        n_cur += len(new)
        cur[:] = join_labels(n_cur, a, b)[cur]
        out.append(labels(ids, i))
    return levels, out


def _first_faces(cx):
    """A face of least threshold at each vertex (-1 where none): where it enters."""
    vf = np.full(cx.n, -1, dtype=np.int64)
    cover = cx.cover_mu
    for k in range(3):  # column passes: a face attaining its corner's cover mu
        v = cx.tri[:, k]
        hit = np.flatnonzero(cx.face_mu == cover[v])
        vf[v[hit]] = hit
    return vf


def _group_median(inv, values, n):
    """Median of ``values`` per group ``inv`` (0..n-1; groups with none give nan)."""
    o = np.lexsort((values, inv))
    cnt = np.bincount(inv, minlength=n)
    start = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    lo = start + (cnt - 1) // 2
    hi = start + cnt // 2
    s = values[o]
    med = np.full(n, np.nan)
    has = cnt > 0
    med[has] = 0.5 * (s[lo[has]] + s[hi[has]])
    return med


def _edge_table(cx):
    """Each Delaunay edge once ``(h, u, v)``: its lower half-edge (or its only one) and ends.

    :func:`~soid_geo.core.robust.rescaled` leaves it (and the edges'
    thresholds) on the complex it makes: read from there when present.
    """
    made = cx.__dict__.get("_edge_table")
    if made is not None:
        return made[:3]
    h = cx.edge_half_edges()
    return h, cx.he_org[h], cx.dst_of(h)


def _kept_edges(cx, keep, table):
    """The kept faces' edges ``(u, v, length)``, each once, read off the edge table.

    From a kept face's half-edge (the lower one when both of its faces are kept).
    """
    h, eu, ev = table
    kl = keep[h // 3]
    kh = np.append(keep, False)[cx.twin[h] // 3]  # -1 // 3 = -1: no twin, not kept
    sel = kl | kh
    kl, eu, ev = kl[sel], eu[sel], ev[sel]
    u, v = np.where(kl, eu, ev), np.where(kl, ev, eu)
    w = np.empty(len(u))

    z = np.ascontiguousarray(cx.xy, dtype=np.float64).view(np.complex128).ravel()

    def lengths(f, _, acc):  # hypot (the slow part) in blocks on all cores
        d = z[u[f]] - z[v[f]]  # x and y in one gather: the same differences
        np.maximum(np.hypot(d.real, d.imag), np.finfo(float).tiny, out=w[f])  # 0: no edge

    run_blocks(lengths, len(u), 1 << 16)
    return u, v, w


def _kept_graph(cx, keep, table):
    """The kept faces' edges as a sorted CSR graph on the vertices, weights their lengths.

    Each edge once (:func:`_kept_edges`).  Returns ``(graph, row)``, ``row``
    the start vertex of each stored entry.
    """
    u, v, w = _kept_edges(cx, keep, table)
    g = csr_matrix((w, (u, v)), shape=(cx.n, cx.n))  # rows sorted, whatever the input order
    return g, np.repeat(np.arange(cx.n, dtype=g.indices.dtype), np.diff(g.indptr))


def _nearest_seed(kept, seed):
    """The seed of the nearest seeded vertex along the kept edges (-1: none reachable).

    Only the edges at an unseeded vertex matter (a path to it from its
    nearest seeded vertex passes no other seeded one): one Dijkstra from
    the seeded vertices at their edge over that subgraph.  The subgraph is
    cut out of the sorted graph ``kept`` (:func:`_kept_graph`) on all the
    vertices: those it does not touch are isolated, so the search runs as on
    the subgraph's own vertices (numbered in the same order).
    """
    g, row = kept
    free = seed < 0
    col = g.indices
    on = free[row] | free[col]
    owner = seed.copy()
    if not on.any():
        return owner
    r, c = row[on], col[on]
    n = len(seed)
    touched = np.zeros(n, dtype=bool)
    touched[r] = True
    touched[c] = True
    src = np.flatnonzero(touched & ~free)
    if not len(src):
        return owner
    indptr = np.zeros(n + 1, dtype=g.indptr.dtype)
    np.cumsum(np.bincount(r, minlength=n), out=indptr[1:])
    sub = csr_matrix((g.data[on], c, indptr), shape=(n, n))
    _, _, sources = dijkstra(sub, directed=False, indices=src, min_only=True,
                             return_predecessors=True)
    hit = sources >= 0
    owner[hit] = seed[sources[hit]]
    return owner


def _rows(csr, rows):
    """The entries of ``rows`` of a CSR pattern ``(indptr, indices)``: ``(row, column)`` each."""
    indptr, indices = csr
    start = indptr[rows]
    k = indptr[rows + 1] - start
    rep = np.repeat(rows, k)
    return rep, indices[np.arange(len(rep)) + np.repeat(start - (np.cumsum(k) - k), k)]


#: Up to this many points the side searches run on one graph of all kept edges
#: (built once per call, 12 bytes per entry); above, on each region's own graph,
#: read off the triangulation (no memory in proportion to the layer).
_WHOLE_GRAPH_POINTS = 1 << 21


def _both_ways(u, v, w, n, *, kernel=_COO_KERNEL):
    """The CSR graph of edges ``(u, v)`` of weights ``w``, each stored both ways.

    By scipy's COO-to-CSR counting sort alone where present (a Dijkstra
    needs no order within a row, and no edge repeats).
    """
    r, c = np.concatenate([u, v]), np.concatenate([v, u])
    if len(r) < 2**31:  # int32 ids: the counting sort's
        r, c = r.astype(np.int32, copy=False), c.astype(np.int32, copy=False)
    indptr, indices, data = _coo_csr(r, c, np.concatenate([w, w]), n, kernel=kernel)
    return csr_matrix((data, indices, indptr), shape=(n, n))


class _Scratch:
    """What :func:`_near_merge` reads: the whole kept graph, or per-vertex work arrays.

    The work arrays (large layers) are reset where used: no pass over all
    vertices per search.
    """

    def __init__(self, cx, keep, table):
        self.graph = None
        if cx.n <= _WHOLE_GRAPH_POINTS:
            table = _edge_table(cx) if table is None else table
            self.graph = _both_ways(*_kept_edges(cx, keep, table), cx.n)
        else:
            self.seen = np.zeros(cx.m, dtype=bool)  # faces
            self.near = np.zeros(cx.n, dtype=np.int8)
            self.loc = np.full(cx.n, -1, dtype=np.int32)
        self.owner = np.full(cx.n, -1, dtype=np.int8)

    def clear(self, vertices):
        self.owner[vertices] = -1


def _region_graph(cx, keep, merge, bound, work):
    """The vertices near ``merge`` and their kept edges: ``(vertices, graph, merge's rows)``.

    The corners no farther than ``bound`` in a straight line of the faces
    reached from ``merge``'s faces across edges, through faces with such a
    corner (three neighbours a face: no turning around vertices).  A path
    is no shorter than the straight line, and the faces around each vertex
    of a path are such faces, so every vertex within graph distance
    ``bound`` is among them, with its kept edges.
    """
    xy, tri, twin = cx.xy, cx.tri, cx.twin
    tree = cKDTree(xy[merge])
    near, seen = work.near, work.seen  # per vertex: 0 not asked, 1 within, 2 beyond
    near[merge] = 1
    asked = [merge]
    front = np.unique(cx.vertex_face[merge]).astype(np.int64)  # 3 * face: no overflow
    seen[front] = True
    found = [front]
    while len(front):
        nb = (twin[3 * front[:, None] + np.arange(3)] // 3).ravel().astype(np.int64)
        nb = nb[nb >= 0]
        nb = np.unique(nb[~seen[nb]])
        if not len(nb):
            break
        c = tri[nb]
        ask = np.unique(c[near[c] == 0])
        if len(ask):
            near[ask] = np.where(tree.query(xy[ask], distance_upper_bound=bound)[0] <= bound,
                                 1, 2)
            asked.append(ask)
        nb = nb[(near[c] == 1).any(axis=1)]
        seen[nb] = True
        found.append(nb)
        front = nb
    faces = np.concatenate(found)
    asked = np.concatenate(asked)
    sup = np.sort(asked[near[asked] == 1])
    # their kept edges, each once: from a kept face reached, unless the face
    # across is kept and reached too and holds the edge's lower half-edge
    f = faces[keep[faces]]
    h = (3 * f[:, None] + np.arange(3)).ravel()
    t = twin[h]
    tf = t // 3
    h = h[(t < 0) | ~keep[tf] | ~seen[tf] | (h < t)]
    seen[faces] = False
    loc = work.loc
    loc[sup] = np.arange(len(sup), dtype=np.int32)
    u, v = cx.he_org[h], cx.dst_of(h)
    lu, lv = loc[u], loc[v]
    inner = (lu >= 0) & (lv >= 0)
    u, v, lu, lv = u[inner], v[inner], lu[inner], lv[inner]
    d = xy[v] - xy[u]
    w = np.maximum(np.hypot(d[:, 0], d[:, 1]), np.finfo(float).tiny)
    g = _both_ways(lu, lv, w, len(sup))
    m = loc[merge]
    loc[sup] = -1
    near[asked] = 0
    return sup, g, m


def _near_merge(cx, keep, r, vl, sides, merge, reach, work):
    """The two sides grown around their merge: the vertices reached, their side in ``work.owner``.

    The region is every vertex within graph distance (along the kept edges)
    ``reach`` times ``r`` of the merge's own crossing edges' ends ``merge``
    (``r``: an edge's length at mu per vertex, its median over ``merge``);
    each vertex of it goes to the nearer side (``sides``: two labels of
    ``vl``) along the kept edges inside it (0: the first, 1: the second).
    The caller clears ``work.owner`` at the vertices returned.  Two
    Dijkstras (symmetric graphs): the region's, bounded, then the sides'.
    """
    bound = reach * float(np.median(r[merge]))
    if work.graph is not None:
        sup, g, m = None, work.graph, merge
    else:
        sup, g, m = _region_graph(cx, keep, merge, bound, work)
    dist = dijkstra(g, directed=True, indices=m, min_only=True, limit=bound)
    reg = np.flatnonzero(dist <= min(bound, np.finfo(float).max))  # inf: not reached
    if sup is not None:
        reg, at = sup[reg], reg
    else:
        at = reg
    lab = vl[reg]
    src = np.flatnonzero((lab == sides[0]) | (lab == sides[1]))
    _, _, near = dijkstra(g[at][:, at], directed=True, indices=src, min_only=True,
                          return_predecessors=True)
    hit = np.flatnonzero(near >= 0)
    got = reg[hit]
    work.owner[got] = lab[near[hit]] == sides[1]
    return got


def _rejoin(cx, mu, own, table, keep, touch):
    """Join again the pieces of ``own`` that touch along ordinary edges: ``(own, joins)``.

    The sides are tested as the levels find them, and the pieces are what the
    nearest-seed step makes of them; where a deeper cut replaced a side, two
    final pieces can meet inside a part, along many crossing edges of ordinary
    length (median threshold under ``touch * mu``, where a bridge's are long).
    Those are one piece again; ``joins`` is how many cuts that undoes.  Only
    pieces of one part (corners of one kept face, ``keep``) are joined;
    ``table`` is :func:`_edge_table`'s.
    """
    h, eu, ev = table
    oa, ob = own[eu], own[ev]
    sel = (oa >= 0) & (ob >= 0) & (oa != ob)
    h, oa, ob = h[sel], oa[sel], ob[sel]
    emu = cx.edge_mu(h)
    closed = emu <= mu  # the closed crossing edges decide, as for a bridge
    oa, ob, emu = oa[closed], ob[closed], emu[closed]
    if not len(oa):
        return own, 0
    m = own >= 0
    ids = np.unique(own[m])
    k = len(ids)
    x, y = np.searchsorted(ids, oa), np.searchsorted(ids, ob)
    key, pinv = np.unique(np.minimum(x, y) * k + np.maximum(x, y), return_inverse=True)
    med = _group_median(pinv.ravel(), emu, len(key))
    o = own[cx.tri[keep]]
    ku, kv = o.ravel(), np.roll(o, 1, axis=1).ravel()  # each kept face's three sides
    ks = (ku >= 0) & (kv >= 0) & (ku != kv)
    ku, kv = np.searchsorted(ids, ku[ks]), np.searchsorted(ids, kv[ks])
    one_part = np.isin(key, np.minimum(ku, kv) * k + np.maximum(ku, kv))
    join = (med < touch * mu) & one_part
    if not join.any():
        return own, 0
    pairs = coo_matrix((np.ones(int(join.sum()), dtype=np.int8),
                        (key[join] // k, key[join] % k)), shape=(k, k))
    n_pieces, piece = connected_components(pairs, directed=False)
    out = own.copy()
    out[m] = piece[np.searchsorted(ids, own[m])]
    return out, k - n_pieces


def bridge_faces(cx, mu, *, min_points=BRIDGE_MIN_POINTS, gap=BRIDGE_GAP,
                 min_open=BRIDGE_MIN_OPEN, long=BRIDGE_LONG, n_levels=BRIDGE_LEVELS,
                 step=BRIDGE_STEP, touch=BRIDGE_TOUCH, reach=BRIDGE_REACH):
    """The faces kept at ``mu`` to bar so that parts bridged across a long gap come apart.

    Parameters
    ----------
    cx : SoidComplex
        The complex whose thresholds ``mu`` was chosen on (the k-th-neighbour
        scale of ``mu="auto"``).
    mu : float
        The chosen mu.
    min_points, gap, min_open, long, n_levels, step, touch, reach
        See the module's constants.

    Returns
    -------
    faces : (k,) int array
        Faces kept at ``mu`` to bar (empty when nothing is cut).
    n_cuts : int
        Bridges cut.

    Examples
    --------
    Two strips of uniform random points 3 point spacings apart: the chosen
    mu bridges them, the bridge is cut.

    >>> import numpy as np
    >>> from soid_geo import Diagram
    >>> rng = np.random.default_rng(0)
    >>> s = np.sqrt(2 * 40 * 10 / 1600)
    >>> a = rng.uniform([0, 0], [40, 10], (800, 2))
    >>> b = rng.uniform([0, 10 + 3 * s], [40, 20 + 3 * s], (800, 2))
    >>> d = Diagram(np.concatenate([a, b]))
    >>> mu, rule, scale = d.auto()
    >>> faces, n_cuts = bridge_faces(d._robust_view().cx, mu)
    >>> n_cuts, len(faces) > 0
    (1, True)
    """
    none = np.zeros(0, dtype=np.int64), 0
    if cx.m == 0 or not np.isfinite(mu):
        return none
    made = cx.__dict__.get("_edge_table")
    table = _edge_table(cx)
    h, eu, ev = table
    emu = made[3] if made is not None else None  # the same numbers as edge_mu's
    if made is not None and cx.n > _WHOLE_GRAPH_POINTS:
        # A large layer: of rescaled's table only the ends are kept, its
        # half-edges and thresholds (16 bytes an edge) let go before the
        # levels' peak; the few edges apart get theirs again (the same
        # function on the same ends: the same bits), a cut the table.
        cx.__dict__.pop("_edge_table")
        made = table = h = emu = None
    vf = _first_faces(cx)
    levels, vls = _levels_ascending(cx, float(mu), n_levels, step, vf)
    lowest = vls[0]
    # The Delaunay edges (each once) that can cross between two components at
    # some level: ends apart at the lowest level, threshold within the gap.
    apart = np.empty(len(eu), dtype=bool)
    for b in range(0, len(eu), 1 << 22):  # in blocks: small temporaries at 10M points
        a = lowest[eu[b:b + (1 << 22)]]
        apart[b:b + (1 << 22)] = (a != lowest[ev[b:b + (1 << 22)]]) | (a < 0)
    eu, ev = eu[apart], ev[apart]
    if emu is not None:
        emu = emu[apart]
    elif h is not None:
        emu = cx.edge_mu(h[apart])
    else:  # rescaled's own per-edge thresholds, in blocks on all cores
        emu = np.empty(len(eu))
        z = cx._scaled_points()

        def thresholds(f, _, __):
            emu[f] = cx._directed_mu(z, eu[f], ev[f])

        run_blocks(thresholds, len(eu), 1 << 16)
    near = emu <= gap * mu
    eu, ev, emu = eu[near], ev[near], emu[near]
    closed = emu <= mu
    if not len(eu):
        return none
    top = levels[-1]
    keep = cx.face_mu <= top
    work = None
    seed = np.full(cx.n, -1, dtype=np.int64)
    n_cuts = next_id = 0
    # From just below mu down: a shallower cut's seeds are replaced by deeper ones.
    ou, ov = eu[~closed], ev[~closed]
    for i in range(n_levels, 0, -1):
        vl, up = vls[i - 1], vls[i]
        # The cheap test first needs _FIRST_OPEN open edges between the two
        # sides: the (few) open edges find the pairs that may pass it.
        a, b = vl[ou], vl[ov]
        ok = (a >= 0) & (b >= 0) & (a != b) & (up[ou] == up[ov])
        if not ok.any():
            continue
        cnt = np.bincount(vl[vl >= 0], minlength=1)
        n_lab = int(cnt.size)
        ok &= (cnt[np.maximum(a, 0)] >= min_points) & (cnt[np.maximum(b, 0)] >= min_points)
        x, y = np.minimum(a[ok], b[ok]).astype(np.int64), np.maximum(a[ok], b[ok])
        pk, n_pk = np.unique(x * n_lab + y, return_counts=True)  # int64: no overflow
        pk = pk[n_pk >= _FIRST_OPEN]
        if not len(pk):
            continue
        # Only those pairs can pass: the gap edges between two of their labels
        # (which share their component above and are big), then each pair's.
        on = np.zeros(n_lab + 1, dtype=bool)  # [-1]: no label
        on[pk // n_lab] = on[pk % n_lab] = True
        a, b = vl[eu], vl[ev]
        sel = np.flatnonzero(on[a] & on[b])
        a, b = a[sel], b[sel]
        kk = np.minimum(a, b).astype(np.int64) * n_lab + np.maximum(a, b)
        inv = np.minimum(np.searchsorted(pk, kk), len(pk) - 1)
        ok = np.zeros(len(eu), dtype=bool)
        ok[sel] = pk[inv] == kk
        inv, key = inv[ok[sel]], pk
        n_gap = np.bincount(inv, minlength=len(key))
        n_closed = np.bincount(inv, closed[ok], minlength=len(key))
        med = _group_median(inv[closed[ok]], emu[ok][closed[ok]], len(key))
        first = ((n_gap - n_closed >= _FIRST_OPEN) & (n_closed <= _FIRST_SHARE * n_gap)
                 & ~(med < long * mu))  # nan (none closed) passes
        cand = np.flatnonzero(first)
        if not len(cand):
            continue
        if work is None:  # what the side searches read, made once per call
            work = _Scratch(cx, keep, table)
            gap_at = _csr_pattern(eu.astype(np.int32), np.arange(len(eu), dtype=np.int32),
                                  cx.n)[::-1]  # the gap edges by their first end
            r2 = 2 * float(mu) * np.asarray(cx.r, dtype=float)  # an edge's length at mu
        # each candidate's own crossing edges, grouped (one sort per level)
        o = np.argsort(inv, kind="stable")
        bounds = np.searchsorted(inv[o], np.stack([cand, cand + 1])).T
        okf = np.flatnonzero(ok)[o]
        cut = []
        for j, (lo, hi) in zip(cand, bounds):  # a loop over candidate merges, not points
            sx, sy = int(key[j] // n_lab), int(key[j] % n_lab)
            e = okf[lo:hi]
            merge = np.unique(np.concatenate([eu[e], ev[e]]))
            got = _near_merge(cx, keep, r2, vl, (sx, sy), merge, reach, work)
            _, e = _rows(gap_at, got)  # the gap edges read: those at the region
            oa, ob = work.owner[eu[e]], work.owner[ev[e]]
            work.clear(got)
            cross = (oa >= 0) & (ob >= 0) & (oa != ob)
            n_open = int((cross & ~closed[e]).sum())
            c = e[cross & closed[e]]
            if n_open >= min_open and len(c) and np.median(emu[c]) >= long * mu:
                cut.append((sx, sy))
        if not cut:
            continue
        n_cuts += len(cut)
        sides = np.unique(np.array(cut).ravel())
        parents = np.unique(up[np.isin(vl, sides)])
        seed[np.isin(up, parents)] = -1  # a deeper cut replaces the seed it lies in
        on = np.isin(vl, sides)
        seed[on] = next_id + vl[on].astype(np.int64)
        next_id += n_lab
    if n_cuts == 0:
        return none
    del work
    if table is None:
        table = _edge_table(cx)
    own = _nearest_seed(_kept_graph(cx, keep, table), seed)
    own, undone = _rejoin(cx, mu, own, table, keep, touch)
    n_cuts -= undone
    if n_cuts <= 0:
        return none
    kf = np.flatnonzero(keep)
    o = own[cx.tri[kf]]
    mixed = (o >= 0).all(axis=1) & ((o[:, 0] != o[:, 1]) | (o[:, 1] != o[:, 2]))
    return kf[mixed], n_cuts


def barred(cx, faces):
    """A shallow copy of complex ``cx`` in which ``faces`` never enter (threshold inf).

    The triangulation and scale are shared; the caches that depend on the
    thresholds are not.
    """
    import copy

    out = copy.copy(cx)
    for key in ("_free_table", "_parts_below", "_cover_mu", "cover_mu"):
        out.__dict__.pop(key, None)
    face_mu = cx.face_mu.copy()
    face_mu[faces] = np.inf
    out.face_mu = face_mu
    return out
