"""Boundary rings and parts of the kept faces, without any union.

With faces counter-clockwise, a half-edge of a kept face whose twin is not
kept is a boundary half-edge with the region on its left; chaining them
gives shells counter-clockwise and holes clockwise.  At a non-manifold
vertex each incoming boundary half-edge is paired with the outgoing one of
the same fan (found by turning through kept twins), which splits the vertex
per fan as the paper asks.  A ring that still visits a vertex twice (a C
whose tips touch) is cut there into simple loops by swapping two successors:
counter-clockwise loops are shells, clockwise loops holes, so the output is
OGC-valid.  Parts are the faces connected through shared kept edges.

All steps are vectorised over half-edges; the only loops run over turning
steps around a vertex, pointer-jumping rounds (log of the ring length) and
cutting rounds (one per repeated vertex on the worst ring).
"""

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, depth_first_order

from .arrays import run_blocks
from .complex import _BLOCK

__all__ = [
    "extract_boundary", "Boundary", "chain_rings", "cycle_order", "permutation_cycles",
    "points_in_ring",
    "gap_components",
]


class Boundary:
    """Rings and parts of the kept faces of a :class:`SoidComplex` (local indices).

    Attributes
    ----------
    ring_vertices : list of int arrays
        Vertices of each ring in order (open: first not repeated).
    ring_area : (k,) float
        Signed area of each ring (positive: shell, negative: hole).
    ring_part : (k,) int
        Part index of each ring.
    part_shell : (p,) int
        Ring index of each part's shell.
    face_part : (m,) int
        Part of each face, -1 for faces not kept.
    boundary_he : (b,) int
        Boundary half-edges.
    ring_he : (k,) int
        One boundary half-edge of each ring (its first).
    boundary_org : (b,) int
        Start vertex of each boundary half-edge (``he_org[boundary_he]``).
    out_count : (n,) int
        Boundary half-edges leaving each vertex (2 or more: non-manifold).
    """

    def __init__(
        self, ring_flat, ring_start, ring_area, ring_part, part_shell, face_part, boundary_he,
        ring_he=None, boundary_org=None, out_count=None,
    ):
        self._flat = ring_flat
        self._start = ring_start
        self._rings = None
        self.ring_area = ring_area
        self.ring_part = ring_part
        self.part_shell = part_shell
        self.face_part = face_part
        self.boundary_he = boundary_he
        self.ring_he = boundary_he[:0] if ring_he is None else ring_he
        self.boundary_org = boundary_org
        self.out_count = out_count

    @property
    def ring_vertices(self):
        """Vertices of each ring in order, as a list of arrays (built on first use)."""
        if self._rings is None:
            self._rings = np.split(self._flat, self._start[1:]) if len(self._start) else []
        return self._rings

    @property
    def n_parts(self):
        """Number of parts (polygons)."""
        return len(self.part_shell)

    @property
    def n_holes(self):
        """Number of hole rings."""
        return int(np.count_nonzero(self.ring_area < 0))


def permutation_cycles(succ):
    """Label the cycles of a permutation and rank each element within its cycle.

    Cycle labels from a sparse connected-components pass; ranks by pointer
    jumping (Wyllie), log2(longest cycle) vectorised rounds, counting from the
    smallest element of each cycle.
    """
    b = len(succ)
    pred = np.empty(b, dtype=np.int64)
    pred[succ] = np.arange(b)
    # Each element joined to its successor and predecessor: a symmetric graph
    # whose components are the cycles.
    idt = np.int32 if b < 2**31 - 1 else np.int64
    both = np.column_stack([succ, pred]).astype(idt).ravel()
    n_cyc, label = _symmetric_components(both, np.arange(0, 2 * b + 1, 2, dtype=idt), b)
    del both
    root = np.full(n_cyc, b, dtype=np.int64)
    np.minimum.at(root, label, np.arange(b))
    is_root = np.zeros(b, dtype=bool)
    is_root[root] = True
    ptr = np.where(is_root, np.arange(b), pred)
    rank = (~is_root).astype(np.int64)
    while not is_root[ptr].all():
        rank = rank + np.where(is_root[ptr], 0, rank[ptr])
        ptr = ptr[ptr]
    return n_cyc, label, rank


def points_in_ring(pts, ring_xy):
    """Crossing-number test of points against one closed ring (vectorised)."""
    a = ring_xy
    b = np.roll(ring_xy, -1, axis=0)
    px = pts[:, None, 0]
    py = pts[:, None, 1]
    straddle = (a[None, :, 1] > py) != (b[None, :, 1] > py)
    # a crossing past the float range is +-inf, still on the right side of px
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        xcross = a[None, :, 0] + (py - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (
            b[None, :, 1] - a[None, :, 1]
        )
    return (np.count_nonzero(straddle & (px < xcross), axis=1) % 2) == 1


def _labelling_kernel():
    # scipy's undirected labelling takes a graph and its transpose; for a
    # symmetric graph both are the graph itself, which skips the transpose
    # (a full CSR conversion) that the public ``directed=False`` makes and
    # is 2.5x faster than the public strong-components pass.  It is a
    # private function (scipy >= 1.11), so it is used only when present and
    # checked on a small graph; otherwise the public pass runs.
    try:
        from scipy.sparse.csgraph import _traversal

        kernel = _traversal._connected_components_undirected
        ind = np.array([1, 0, 2], dtype=np.int32)
        labels = np.empty(3, dtype=np.int32)
        n = kernel(ind, np.arange(4, dtype=np.int32), ind, np.arange(4, dtype=np.int32), labels)
        if n == 2 and labels[0] == labels[1] != labels[2]:
            return kernel
    except Exception:  # noqa: BLE001 - absent or changed: use the public API
        pass
    return None


_SYMMETRIC_KERNEL = _labelling_kernel()


def _coo_kernel():
    # scipy's own COO -> CSR counting sort (O(entries + rows)), without the
    # sort of each row and the summing of duplicates that the public
    # conversion adds (a components pass needs neither: 4x faster).  A
    # private function: used when present and checked, else the public one.
    try:
        from scipy.sparse._sparsetools import coo_tocsr

        i = np.array([1, 0, 1], dtype=np.int32)
        j = np.array([0, 2, 1], dtype=np.int32)
        ptr, ind = np.empty(3, dtype=np.int32), np.empty(3, dtype=np.int32)
        coo_tocsr(2, 3, 3, i, j, np.ones(3, dtype=np.int8), ptr, ind, np.empty(3, dtype=np.int8))
        if ptr.tolist() == [0, 1, 3] and sorted(ind[1:].tolist()) == [0, 1] and ind[0] == 2:
            return coo_tocsr
    except Exception:  # noqa: BLE001 - absent or changed: use the public API
        pass
    return None


_COO_KERNEL = _coo_kernel()


def _coo_csr(row, col, data, n, *, kernel=_COO_KERNEL):
    """``(indptr, indices, data)`` in CSR form of the (n, n) entries ``(row[i], col[i], data[i])``.

    Any order in.  By scipy's counting sort alone where present and the ids
    are int32 (rows not sorted within, repeats kept); else by the public
    conversion (rows sorted, repeats summed).
    """
    if kernel is not None and row.dtype == col.dtype == np.int32:
        indptr = np.empty(n + 1, dtype=np.int32)
        indices = np.empty(len(row), dtype=np.int32)
        out = np.empty_like(data)
        kernel(n, n, len(row), row, col, data, indptr, indices, out)
        return indptr, indices, out
    g = coo_matrix((data, (row, col)), shape=(n, n)).tocsr()
    return g.indptr, g.indices, g.data


def _csr_pattern(row, col, n, *, kernel=_COO_KERNEL):
    """``(indices, indptr)`` of the (n, n) pattern of entries ``(row[i], col[i])`` (any order)."""
    indptr, indices, _ = _coo_csr(row, col, np.ones(len(row), dtype=np.int8), n, kernel=kernel)
    return indices.astype(row.dtype, copy=False), indptr.astype(row.dtype, copy=False)


def _symmetric_components(indices, indptr, m, *, kernel=_SYMMETRIC_KERNEL):
    """Connected components of a symmetric graph given in CSR form: ``(count, labels)``."""
    if kernel is not None and indices.dtype == np.int32 and indptr.dtype == np.int32:
        labels = np.empty(m, dtype=np.int32)
        return int(kernel(indices, indptr, indices, indptr, labels)), labels
    graph = csr_matrix((np.ones(len(indices), dtype=np.int8), indices, indptr),
                       shape=(m, m), copy=True)
    # Repeated entries (join_labels' pairs, a cycle of two) are merged first:
    # scipy 1.10's strong-components pass (Debian's, under QGIS) never
    # returns on a graph with them.  A copy: the caller's arrays stay as given.
    graph.sum_duplicates()
    # Symmetric: its strong components are the components.
    return connected_components(graph, directed=True, connection="strong")


def _signed_areas(xy, org, seq, ring_start, label, relative):
    """Shoelace per ring, relative to the ring's first vertex (``relative``) or to the origin.

    Points are gathered once, in ring order, as complex numbers (x and y in
    one gather; the subtraction is the same two float subtractions); a
    half-edge ends where the next one on its ring starts.  The products are
    summed per ring in half-edge order, as ``bincount`` always has.
    """
    z = np.ascontiguousarray(xy, dtype=np.float64).view(np.complex128).ravel()
    a = z[org[seq]]
    counts = np.diff(np.append(ring_start, len(seq)))
    if relative:
        a -= np.repeat(a[ring_start], counts)
    b = np.empty_like(a)  # a shifted by one (a slice, not a gather) ...
    b[:-1] = a[1:]
    b[ring_start + counts - 1] = a[ring_start]  # ... a ring's last half-edge ends at its first
    cross = np.empty(len(seq))
    cross[seq] = a.real * b.imag - b.real * a.imag
    return 0.5 * np.bincount(label, weights=cross, minlength=len(ring_start))


def cycle_order(succ):
    """The cycles of a permutation in order: each from its smallest element.

    One depth-first pass in C (scipy's ``depth_first_order``) on a graph of
    the elements and one helper node per element: helper ``i`` leads to
    element ``i`` and then to helper ``i + 1``; element ``i`` leads to
    ``succ[i]``.  Walking from helper 0, a cycle is entered at its smallest
    element and followed to its end before the next helper is tried, so the
    elements come cycle after cycle, cycles in order of their smallest
    element.  Each node has at most two edges, so the pass is O(b) (no
    rescans of a long adjacency list).  Replaces labelling the cycles,
    ranking by pointer jumping (log2 of the longest cycle rounds) and a sort.

    Returns ``(seq, start)``: the elements cycle after cycle, and where each
    cycle begins in ``seq``.

    Examples
    --------
    >>> seq, start = cycle_order(np.array([2, 0, 1, 4, 3, 5]))
    >>> seq.tolist(), start.tolist()
    ([0, 2, 1, 3, 4, 5], [0, 3, 5])
    """
    b = len(succ)
    if b == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    idt = np.int32 if 3 * b < 2**31 - 1 else np.int64
    ind = np.empty(3 * b, dtype=idt)
    ind[:b] = succ
    helper = ind[b:].reshape(-1, 2)
    helper[:, 0] = np.arange(b, dtype=idt)
    helper[:, 1] = np.arange(b + 1, 2 * b + 1, dtype=idt)
    helper[-1, 1] = b  # the last helper leads back to the first (visited: no edge taken)
    indptr = np.empty(2 * b + 1, dtype=idt)
    indptr[: b + 1] = np.arange(b + 1, dtype=idt)
    indptr[b + 1:] = b + 2 * np.arange(1, b + 1, dtype=idt)
    ones = np.broadcast_to(np.float64(1.0), ind.shape)
    graph = csr_matrix((ones, ind, indptr), shape=(2 * b, 2 * b))
    order = depth_first_order(graph, b, directed=True, return_predecessors=False)
    elem = order < b
    seq = order[elem].astype(np.int64)
    # A cycle's first element comes right after the helper that leads to it;
    # every other one right after its predecessor (the walk goes straight on).
    after_helper = np.empty_like(elem)
    after_helper[0] = False
    np.logical_not(elem[:-1], out=after_helper[1:])
    start = np.flatnonzero(after_helper[elem])
    return seq, start


def chain_rings(org, dst, succ, xy, *, relative_area=True, org_count=None):
    """Chain boundary half-edges into simple rings: order, ring starts, signed areas.

    The successor permutation is split into cycles; a cycle that visits a
    vertex more than once (a C whose tips touch) is cut there into simple
    loops, so every ring is simple.  Shared by
    :func:`extract_boundary` and the dask client (:mod:`soid_geo.dask.rings`).

    Parameters
    ----------
    org, dst : (b,) int arrays
        Start and end vertex of each boundary half-edge (a half-edge ends
        where its successor starts: ``dst == org[succ]``, which is what the
        areas use).
    succ : (b,) int array
        Successor of each half-edge on its ring (a permutation of
        ``range(b)``); not modified.
    xy : (v, 2) float array
        Vertex coordinates (centred, for precision).
    relative_area : bool, default True
        Shoelace relative to the ring's first vertex (the core: no
        cancellation), or to the origin of ``xy`` (the dask client, whose
        ``min_hole``/``min_part`` tests and part order have always compared
        those floats; the two agree only to rounding, so it is kept).
    org_count : (v,) int array, optional
        ``np.bincount(org)`` (any ``minlength``), if already made.

    Returns
    -------
    seq : (b,) int array
        Half-edges ring by ring, rings in order of their smallest half-edge,
        each ring in order from its smallest half-edge; ``org[seq]`` are the
        ring vertices (open rings).
    start : (k,) int array
        Position in ``seq`` where each ring begins.
    area : (k,) float array
        Signed area of each ring (positive counter-clockwise).

    Examples
    --------
    Two triangles touching at vertex 0, given as one cycle, come out as two rings:

    >>> org = np.array([0, 1, 2, 0, 3, 4])
    >>> dst = np.array([1, 2, 0, 3, 4, 0])
    >>> xy = np.array([[0.0, 0.0], [1, 0], [1, 1], [-1, 0], [-1, -1]])
    >>> seq, start, area = chain_rings(org, dst, np.array([1, 2, 3, 4, 5, 0]), xy)
    >>> [org[r].tolist() for r in np.split(seq, start[1:])], area.tolist()
    ([[0, 1, 2], [0, 3, 4]], [0.5, 0.5])
    """
    if len(succ) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    b = len(succ)
    succ = np.array(succ, copy=True)  # cut in place below
    org = np.asarray(org)
    # Only a vertex that starts two or more boundary half-edges can repeat
    # on a ring: the search for repeats looks at those half-edges alone.
    is_multi = ((np.bincount(org) if org_count is None else org_count) >= 2)[org]
    n_vert = int(org.max()) + 1
    # Cut rings that visit a vertex more than once into simple loops.  For a
    # vertex visited at ring positions a1 < ... < ak, the in-half-edge that
    # ends each piece [a_i, a_i+1) is sent back to the piece's start a_i.
    # Self-contacts of a planar boundary are laminar (nested or disjoint),
    # so all cuts can be made in one vectorised round.  Should a round leave
    # repeats, later rounds cut one pair per ring, which always splits a ring
    # in two and so ends.
    seq, ring_start = cycle_order(succ)
    looked = seq  # the elements whose rings may repeat a vertex, ring after ring
    rounds = 0
    while True:
        rounds += 1
        n_cyc = len(ring_start)
        counts = np.diff(np.append(ring_start, b))
        label = np.empty(b, dtype=np.int64)
        label[seq] = np.repeat(np.arange(n_cyc), counts)
        # The candidates in ring order (ring, then place on it); a stable
        # sort by (ring, vertex) then puts each vertex's visits in order.
        ms = looked[is_multi[looked]]
        order = ms[np.argsort(label[ms] * n_vert + org[ms], kind="stable")]
        lo, vo = label[order], org[order]
        same = (lo[1:] == lo[:-1]) & (vo[1:] == vo[:-1])
        if not same.any():
            break
        grp_start = np.concatenate([[True], ~same])
        grp_id = np.cumsum(grp_start) - 1
        size = np.bincount(grp_id)
        rep = size[grp_id] > 1
        members = order[rep]
        gid = grp_id[rep]
        if rounds > 2:  # pragma: no cover - fallback; planar input never gets here
            # First two visits of the first repeated vertex of each ring.
            first_pos = np.concatenate([[True], gid[1:] != gid[:-1]])
            ring_of = label[members]
            _, one = np.unique(ring_of[first_pos], return_index=True)
            start = np.flatnonzero(first_pos)[one]
            keep_m = np.zeros(len(members), dtype=bool)
            keep_m[start] = keep_m[start + 1] = True
            members, gid = members[keep_m], gid[keep_m]
        # Next member of the same group, cyclically.
        nxt = np.roll(members, -1)
        last = np.concatenate([gid[1:] != gid[:-1], [True]])
        firsts = members[np.concatenate([[True], gid[1:] != gid[:-1]])]
        nxt[last] = firsts
        pred = np.empty_like(succ)
        pred[succ] = np.arange(len(succ))
        succ[pred[nxt]] = members
        # Only the rings just cut can still repeat a vertex: the next round
        # looks at theirs alone (the others are as they were, simple).
        seq, ring_start, looked = _reorder_cut(seq, ring_start, label, succ,
                                               np.unique(label[members]))

    return seq, ring_start, _signed_areas(xy, org, seq, ring_start, label, relative_area)


def _reorder_cut(seq, ring_start, label, succ, cut):
    """:func:`cycle_order` of ``succ`` after the rings ``cut`` (ids, sorted) were cut.

    Cutting splits a ring into pieces and leaves every other ring as it
    was, so only the cut rings' elements are walked again; all rings are
    then put back in order of their smallest element.  Returns the new
    ``(seq, start)`` and the cut rings' elements, ring after ring.
    """
    b = len(seq)
    n_cyc = len(ring_start)
    counts = np.diff(np.append(ring_start, b))
    was_cut = np.zeros(n_cyc, dtype=bool)
    was_cut[cut] = True
    elems = np.flatnonzero(was_cut[label])  # sorted: local order is global order
    loc = np.empty(b, dtype=np.int64)
    loc[elems] = np.arange(len(elems))
    sub_seq, sub_start = cycle_order(loc[succ[elems]])
    sub_seq = elems[sub_seq]
    sub_counts = np.diff(np.append(sub_start, len(sub_seq)))
    # Every ring, old and new, as (smallest element, where it lies, length).
    keep = np.flatnonzero(~was_cut)
    first = np.concatenate([seq[ring_start[keep]], sub_seq[sub_start]])
    where = np.concatenate([ring_start[keep], b + sub_start])
    length = np.concatenate([counts[keep], sub_counts])
    by = np.argsort(first, kind="stable")
    where, length = where[by], length[by]
    new_start = np.cumsum(length) - length
    src = np.repeat(where - new_start, length) + np.arange(b)
    return np.concatenate([seq, sub_seq])[src], new_start, sub_seq


def _largest_per_group(group, value, n_groups):
    """Per group present, the first index of its largest value (NaN below any number).

    What ``np.lexsort((-value, group))`` puts first in each group, in group
    order, from two scatters over the rings instead of a sort of them.

    Examples
    --------
    >>> _largest_per_group(np.array([1, 0, 1, 1]), np.array([2.0, 5.0, 3.0, 3.0]), 3).tolist()
    [1, 2]
    """
    nan = np.isnan(value)
    key = np.where(nan, -np.inf, value)
    best = np.full(n_groups, -np.inf)
    np.maximum.at(best, group, key)
    has_number = np.zeros(n_groups, dtype=bool)
    has_number[group[~nan]] = True
    cand = np.flatnonzero((key == best[group]) & ~(nan & has_number[group]))
    first = np.full(n_groups, len(group), dtype=np.int64)
    np.minimum.at(first, group[cand], cand)
    return first[first < len(group)]


def _by_decreasing(ids, value):
    """``ids`` by decreasing ``value[ids]``, ties by id (NaN last), as ``np.lexsort`` orders them.

    One sort of the ids, then of the values: a quicksort where no two values
    tie (the order is then unique), else a stable sort.

    Examples
    --------
    >>> _by_decreasing(np.array([5, 2, 7]), np.arange(8.0) % 3).tolist()
    [2, 5, 7]
    """
    ids = np.sort(ids)
    key = -value[ids]
    o = np.argsort(key)
    s = key[o]
    if (s[1:] == s[:-1]).any() or np.count_nonzero(np.isnan(s)) > 1:
        o = np.argsort(key, kind="stable")
    return ids[o]


def extract_boundary(cx, keep, mu=None):
    """Rings, parts and per-face part ids of the faces where ``keep`` is True.

    Parameters
    ----------
    cx : SoidComplex
        The complex.
    keep : (m,) bool array
        Kept faces.
    mu : float, optional
        The mu at which ``keep`` is ``cx.face_mu <= mu``, if it is: then the
        parts are carried up from the last mu asked below it (see
        :func:`_parts_from_below`), the same parts.

    Returns
    -------
    Boundary
    """
    twin = cx.twin
    m = cx.m
    state = _state_below(cx, mu) if mu is not None else None
    below = bnd = None
    if state is not None:
        # Only the faces that entered since the last mu below change the
        # parts and the boundary half-edges: both carried up from there.
        mu0, n0, comp0, bnd0 = state
        new = np.flatnonzero(keep & ~(cx.face_mu <= mu0))
        below = _parts_from_below(cx, keep, new, n0, comp0)
        bnd = _boundary_from_below(cx, keep, new, bnd0)
        slots = np.empty(3 * m, dtype=twin.dtype)  # scratch for the positions below
    else:
        # By blocks of faces (small temporaries, no whole-array intp copy, on
        # all cores): the face across each half-edge (twin // 3; the hull's -1
        # stays -1), whether it is kept (-1 picks the appended False), the
        # boundary half-edges (kept face, other side not kept), and the face
        # graph of the parts: kept faces joined across shared kept edges, in
        # CSR form, three slots per face (a self-loop where there is no kept
        # neighbour), written in place of the neighbour array.
        nb = np.empty((m, 3), dtype=twin.dtype)
        keep_x = np.append(keep, False)
        bnd = np.empty((m, 3), dtype=bool)

        def block(f, h, _, nb=nb, bnd=bnd):  # bound now: nb is deleted later
            g = nb[f]
            np.floor_divide(twin[h].reshape(-1, 3), 3, out=g)
            tw_keep = keep_x[g]
            kf = keep[f][:, None]
            np.greater(kf, tw_keep, out=bnd[f])  # kept here, not across
            np.copyto(g, np.arange(f.start, f.stop, dtype=g.dtype)[:, None],
                      where=~(kf & tw_keep))

        run_blocks(block, m, _BLOCK)
        bnd = bnd.ravel()
        slots = nb.ravel()
        del nb
    B = np.flatnonzero(bnd)
    if len(B) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return Boundary(empty, empty, np.zeros(0), empty, empty, np.full(cx.m, -1), empty,
                        None, empty, np.zeros(cx.n, dtype=np.int64))

    if below is None:
        indptr = np.arange(0, 3 * m + 1, 3, dtype=slots.dtype)
        n_comp, comp = _symmetric_components(slots, indptr, m)
        del indptr
    else:
        n_comp, comp = below
    if mu is not None:
        cx.__dict__["_parts_below"] = (float(mu), cx.face_mu, n_comp, comp, bnd)

    # Successor of each boundary half-edge: turn around its end vertex
    # through kept faces until the next boundary half-edge (same fan).
    succ_he = cx.next_he(B)
    active = np.flatnonzero(~bnd[succ_he])
    while len(active):
        succ_he[active] = cx.next_he(twin[succ_he[active]])
        active = active[~bnd[succ_he[active]]]
    # Position in B of each successor: a map over half-edges, written only at
    # B, in the slots' memory (done with, and already touched: fresh pages
    # cost more than the writes), several times faster than a binary search.
    where = slots
    where[B] = np.arange(len(B), dtype=where.dtype)
    succ = where[succ_he]
    del where, slots
    org = cx.he_org[B]
    # (the labels' lowest part and the non-manifold vertices read these too)
    out_count = np.bincount(org, minlength=cx.n)
    seq, ring_start, area = chain_rings(org, cx.dst_of(B), succ, cx.xy, org_count=out_count)
    n_cyc = len(ring_start)
    ring_comp = comp[B[seq[ring_start]] // 3]

    # Each part has exactly one outer ring (the split surface is a disk with
    # holes): the ring of largest signed area.  Choosing it by topology, not
    # by the sign of a sliver's area, keeps near-degenerate parts whole.
    shells = _largest_per_group(ring_comp, area, n_comp)
    is_shell = np.zeros(n_cyc, dtype=bool)
    is_shell[shells] = True
    # Holes run clockwise by construction; keep the sign convention exact.
    area = np.where(is_shell, np.abs(area), -np.abs(area))
    # Order parts by decreasing shell area (largest first), ties by ring id.
    part_order = _by_decreasing(shells, area)
    comp_part = np.full(n_comp, -1, dtype=np.int32)  # parts < faces < 2**31
    comp_part[ring_comp[part_order]] = np.arange(len(part_order))
    ring_part = comp_part[ring_comp].astype(np.int64)
    face_part = comp_part[comp]  # faces not kept are components of no ring: -1
    return Boundary(
        org[seq], ring_start, area, ring_part, part_order, face_part, B, B[seq[ring_start]],
        org, out_count,
    )


def _state_below(cx, mu):
    """``(mu0, count, labels, boundary mask)`` at the last mu asked, if it is at most ``mu``."""
    state = cx.__dict__.get("_parts_below")
    if state is None or state[1] is not cx.face_mu or not state[0] <= mu:
        return None
    return state[0], state[2], state[3], state[4]


def _parts_from_below(cx, keep, new, n0, comp0):
    """``(count, labels)`` of the parts of ``keep`` from those ``(n0, comp0)`` at a lower mu.

    Parts only merge as mu grows: the faces kept at a lower mu keep their
    labels, and only the faces that entered since (``new``) are joined to
    their kept neighbours (a components pass over the labels, most of them
    alone, and one relabelling gather) instead of a pass over the whole face
    graph.  The same parts (the labels' numbers differ; nothing downstream
    reads them but to group).
    """
    if len(new) == 0:
        return n0, comp0
    nbr = cx.twin.reshape(-1, 3)[new] // 3
    ok = (nbr >= 0) & np.append(keep, False)[nbr]
    a = np.repeat(comp0[new], 3).reshape(-1, 3)[ok]
    b = comp0[nbr[ok]]
    if len(a) == 0:  # no face that entered touches a kept one
        return n0, comp0
    # Each label joined takes the smallest label of its component: the labels
    # stay below n0 (a bound on them now; some go unused).
    return n0, join_labels(n0, a, b)[comp0]


def _boundary_from_below(cx, keep, new, bnd0):
    """The boundary half-edges of ``keep`` (mask) from those ``bnd0`` at a lower mu.

    Only the half-edges of the faces that entered (``new``) and their twins
    change: a new face's half-edge is on the boundary where the face across
    is not kept, and a kept face across a new one is no longer bounded there.
    """
    bnd = bnd0.copy()
    if len(new):
        h = (3 * new[:, None] + np.arange(3)).ravel()
        tw = cx.twin[h]
        across = np.append(keep, False)[tw // 3]  # -1 // 3 = -1: the hull, not kept
        bnd[h] = ~across
        bnd[tw[across]] = False
    return bnd


def join_labels(n, a, b):
    """Labels ``0..n-1`` joined pairwise (``a[i]`` with ``b[i]``): each label's new label.

    Each label takes the smallest label of its component, so the new labels
    stay below ``n`` (some go unused) and a label no pair touches keeps its
    own.  Only the labels the pairs touch form the graph, in compact ids (a
    few of them where most labels are left alone): no pass over every label
    but a mask, no transpose (the graph is built symmetric).

    Examples
    --------
    >>> join_labels(6, np.array([4, 1]), np.array([2, 4])).tolist()
    [0, 1, 1, 3, 1, 5]
    """
    relabel = np.arange(n, dtype=np.result_type(a.dtype, b.dtype, np.int32))
    if len(a) == 0:
        return relabel
    touched = np.zeros(n, dtype=bool)
    touched[a] = True
    touched[b] = True
    ids = np.flatnonzero(touched)
    k = len(ids)
    idt = np.int32 if 2 * len(a) < 2**31 - 1 and k < 2**31 - 1 else np.int64
    loc = np.empty(n, dtype=idt)
    loc[ids] = np.arange(k, dtype=idt)
    la, lb = loc[a], loc[b]
    del loc, touched
    indices, indptr = _csr_pattern(np.concatenate([la, lb]), np.concatenate([lb, la]), k)
    _, cc = _symmetric_components(indices, indptr, k)
    del indices, indptr
    first = np.full(int(cc.max()) + 1, k, dtype=np.int64)
    np.minimum.at(first, cc, np.arange(k))
    relabel[ids] = ids[first[cc]]
    return relabel


def gap_components(cx, keep):
    """Components of the faces not kept, joined across edges of two such faces.

    Returns ``(m,)`` labels (kept faces are components of their own).  The
    inside of a hole ring is one component, bordered by the hole's
    half-edges' twins (and by the shells of the islands inside it).
    """
    m = cx.m
    nb = np.empty((m, 3), dtype=cx.twin.dtype)
    np.floor_divide(cx.twin.reshape(-1, 3), 3, out=nb)
    gap_x = np.append(~keep, False)
    join = ~keep[:, None] & gap_x[nb]
    np.copyto(nb, np.arange(m, dtype=nb.dtype)[:, None], where=~join)
    indptr = np.arange(0, 3 * m + 1, 3, dtype=nb.dtype)
    return _symmetric_components(nb.ravel(), indptr, m)[1]
