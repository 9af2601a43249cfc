"""The sphere-of-influence diagram of distinct points, as arrays.

:class:`SoidComplex` holds the Delaunay triangulation with its half-edge
adjacency, the nearest-neighbour radii and the edge and face thresholds.
Everything here is computed once; a query at a new mu is a threshold test on
these arrays.  Indices are local to the complex (the distinct, centred points
it was built on); :mod:`soid_geo.core.diagram` maps them to input indices.

Half-edge ``h = 3 f + k`` runs from ``tri[f, k]`` to ``tri[f, (k + 1) % 3]``
with face ``f`` on its left (faces are counter-clockwise).
"""

import numpy as np

from .arrays import abs_max, run_blocks
from .triangulation import triangulate

__all__ = ["SoidComplex", "group_median", "fan_count_intervals", "distance"]

_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])
#: Faces per block in whole-complex passes: temporaries stay small and are
#: reused from block to block (fresh large arrays cost page faults).
_BLOCK = 1 << 14


def _blocks(m):
    """Face slices and the matching half-edge slices, block by block."""
    for s in range(0, m, _BLOCK):
        e = min(s + _BLOCK, m)
        yield slice(s, e), slice(3 * s, 3 * e)


def distance(dx, dy):
    """Length of vectors ``(dx, dy)`` exactly as the core's thresholds use it.

    ``sqrt(dx * dx + dy * dy)``: the core computes it on coordinates scaled
    by a power of two, which changes no bit (absent underflow), so code
    that must reproduce the core's radii and thresholds bit for bit (the
    dask partitions) uses this.  Several times faster than ``np.hypot``.

    Examples
    --------
    >>> distance(np.array([3.0]), np.array([4.0]))
    array([5.])
    """
    return np.sqrt(dx * dx + dy * dy)


def _face_lengths(z, tri):
    """Lengths of the edges k -> k+1 of faces ``tri`` ((b, 3)), points as complex ``z``.

    One gather of the three corners per face (x and y of a point share a
    cache line), instead of four per edge: the hot gather of every pass.
    """
    c = z[tri]
    d = np.empty_like(c)  # C-ordered (an indexed copy need not be)
    d[:, :2] = c[:, 1:]
    d[:, 2] = c[:, 0]
    d -= c
    v = d.view(np.float64)  # (b, 6): dx, dy of each edge
    v *= v
    return np.sqrt(np.add(v[:, 0::2], v[:, 1::2]))


def index_dtype(n):
    """Smallest signed integer dtype able to index ``n`` items (saves memory at 1M+ points)."""
    return np.int32 if n < 2**31 - 1 else np.int64


def group_median(groups, values, n_groups):
    """Upper median of ``values`` per integer group id, NaN for empty groups.

    Examples
    --------
    >>> group_median(np.array([0, 0, 0, 1]), np.array([3.0, 1.0, 2.0, 5.0]), 3)
    array([ 2.,  5., nan])
    """
    order = np.lexsort((values, groups))
    counts = np.bincount(groups, minlength=n_groups)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    out = np.full(n_groups, np.nan)
    has = counts > 0
    out[has] = values[order[starts[has] + counts[has] // 2]]
    return out


def fan_count_intervals(vs, ts, dsorted, *, with_fans=False):
    """Intervals of mu on which a vertex has two or more fans.

    ``vs``, ``ts``, ``dsorted``: fan-count events (vertex, threshold, change
    of its fan count) sorted by vertex, then threshold and tie order.  A
    running sum restarted at each vertex gives the fan count between
    consecutive events.  Returns ``(start, end, vertex)`` of the non-empty
    intervals with a count of at least two, and their counts ``with_fans``.
    """
    dsorted = dsorted.astype(np.int32)
    running = np.cumsum(dsorted)
    group_start = np.concatenate([[True], vs[1:] != vs[:-1]])
    # Restart the running sum at each vertex: subtract the sum before the
    # first event of its group.
    first = np.maximum.accumulate(np.where(group_start, np.arange(len(vs)), 0))
    fans = running - (running - dsorted)[first]
    nxt_t = np.concatenate([ts[1:], [np.inf]])
    last = np.concatenate([vs[1:] != vs[:-1], [True]])
    nxt_t[last] = np.inf
    bad = (fans >= 2) & (nxt_t > ts)
    if with_fans:
        return ts[bad], nxt_t[bad], vs[bad], fans[bad]
    return ts[bad], nxt_t[bad], vs[bad]


class SoidComplex:
    """Delaunay triangulation plus SOID thresholds of distinct, centred points.

    Parameters
    ----------
    xy : (n, 2) float64 array
        Distinct points, centred on the origin for precision.
    backend : str
        Triangulation backend, see :func:`soid_geo.core.triangulation.triangulate`.
    rounding_scale : float, optional
        Magnitude of the coordinates before centring (where the input was
        rounded); defaults to that of ``xy``.
    alongside : object, optional
        Work with ``start()`` and ``pause()`` to run while the backend
        triangulates (on one core, the GIL released), paused when it is done.
    """

    def __init__(self, xy, backend="auto", *, rounding_scale=None, alongside=None):
        self.xy = xy
        n = len(xy)
        self.n = n
        # Backends see unit-extent coordinates: their predicates and
        # tolerances then act the same at every scale (mu is scale-invariant;
        # the faces must be too), and tiny or huge units cannot underflow.
        extent = abs_max(xy) or 1.0
        rel = 1.0 if rounding_scale is None else max(1.0, rounding_scale / extent)
        unit = xy / extent
        if alongside is not None:
            alongside.start()
        try:
            tri, nb, self.backend = triangulate(unit, backend, rounding_scale=rel)
        finally:
            if alongside is not None:
                alongside.pause()
        del unit
        idt = index_dtype(max(n, 3 * len(tri) + 1))
        self.tri = tri.astype(idt, copy=False)
        m = len(tri)
        self.m = m
        self.he_org = self.tri.ravel()  # a view: half-edge h starts at he_org[h]
        # Only the twins are kept: the face across a half-edge is twin // 3,
        # so a separate neighbour array would be 12 bytes per face for nothing.
        self.twin = self._twins(nb.astype(idt, copy=False))
        del nb
        self._thresholds()

    @property
    def nb(self):
        """Face across each half-edge ((m, 3), -1 on the hull), from the twins on each access."""
        return (self.twin // 3).reshape(-1, 3)  # -1 // 3 is -1: the hull stays -1

    def dst_of(self, h):
        """End vertex of half-edges ``h``: the start of the next half-edge of its face."""
        return self.he_org[self.next_he(h)]

    def edge_mask(self):
        """(3m,) bool: the half-edges that stand for their Delaunay edge (each edge once).

        The lower half-edge of each edge, or its only one on the hull.
        """
        tw = self.twin
        return (tw < 0) | (np.arange(3 * self.m, dtype=tw.dtype) < tw)

    def edge_half_edges(self):
        """Each Delaunay edge once: its lower half-edge (its only one on the hull), ascending."""
        return np.flatnonzero(self.edge_mask())

    def _thresholds(self):
        """Radii, face and cover thresholds (edge thresholds are computed on demand)."""
        tri = self.tri
        # Lengths in coordinates scaled by a power of two (exact) to at most
        # 1: then sqrt(dx^2 + dy^2) can neither overflow nor underflow (points
        # that close are merged), and it is several times faster than hypot.
        # mu is a ratio of lengths, so only r is scaled back.
        self._scale = 2.0 ** -np.frexp(abs_max(self.xy) or 1.0)[1]
        z = self._scaled_points()
        # A point's nearest neighbour is a Delaunay neighbour, so r comes
        # from the edges in O(n): each corner of a face sees its two edges,
        # and every edge is an edge of some face at both of its endpoints.
        # Points the triangulation left out keep r = inf (never covered).
        def radii(f, _, r):
            lf = _face_lengths(z, tri[f])
            np.minimum.at(r, tri[f].ravel(), np.minimum(lf, lf[:, _PREV]).ravel())

        r = self._min_over_blocks(radii)
        # face_mu: the largest edge_mu = length / (r[org] + r[dst]) of a face
        # (lengths again, block by block: cheaper than a stored 3m-float
        # array's fresh pages); cover_mu: the mu at which each point first
        # lies on a kept face.
        face_mu = np.empty(self.m)
        self._r_scaled = r

        def faces(f, _, cover):
            em = self._face_edge_mu(z, f)
            np.maximum(np.maximum(em[:, 0], em[:, 1]), em[:, 2], out=face_mu[f])
            np.minimum.at(cover, tri[f].ravel(), np.repeat(face_mu[f], 3))

        self.cover_mu = self._min_over_blocks(faces)
        self.face_mu = face_mu
        self.r = r / self._scale  # exact: a power of two

    def _min_over_blocks(self, fn):
        """Minimum over all blocks of ``fn(faces, half_edges, acc)``'s scatters.

        The per-thread ``(n,)`` accumulators are combined elementwise: exact,
        so independent of how the blocks fell to the threads.
        """
        accs = run_blocks(fn, self.m, _BLOCK, local=lambda: np.full(self.n, np.inf))
        out = accs[0]
        for other in accs[1:]:
            np.minimum(out, other, out=out)
        return out

    def _scaled_points(self):
        """The points times the power-of-two scale, as complex numbers (x + iy)."""
        return np.ascontiguousarray(self.xy * self._scale).view(np.complex128).ravel()

    def _face_edge_mu(self, z, f):
        """edge_mu of the half-edges of faces ``f`` (a slice), as a (b, 3) array."""
        t = self.tri[f]
        em = _face_lengths(z, t)
        rc = self._r_scaled[t]
        em /= rc + rc[:, _NEXT]
        return em

    def edge_mu(self, h):
        """Threshold of half-edges ``h``: length / (r[org] + r[dst]), as the faces' were computed.

        Computed on demand (not stored: 24 bytes per face at 10M points).
        """
        h = np.asarray(h)
        o, d = self.he_org[h], self.dst_of(h)
        # The scaled points as complex numbers: x and y in one gather each,
        # the same products and differences as the faces' lengths (so
        # bit for bit their thresholds), several times faster on many edges.
        z = self._scaled_points()
        dz = z[d]
        dz -= z[o]
        em = distance(dz.real, dz.imag)
        em /= self._r_scaled[o] + self._r_scaled[d]
        return em

    # -- adjacency ---------------------------------------------------------
    def _twins(self, nb):
        """Opposite half-edge of each half-edge, -1 on the convex hull."""
        nb = nb.ravel()
        tri = self.tri
        twin = np.empty(3 * self.m, dtype=tri.dtype)

        def block(f, h, _):
            g = nb[h]
            base = 3 * np.maximum(g, 0)
            dst = tri[f][:, _NEXT].ravel()
            # The twin starts where this half-edge ends: column 0, 1 or 2 of
            # g (whole rows gathered: a face's corners share a cache line).
            rows = tri[np.maximum(g, 0)]
            base += rows[:, 1] == dst
            base += 2 * (rows[:, 2] == dst)
            twin[h] = np.where(g >= 0, base, -1)

        run_blocks(block, self.m, _BLOCK)
        return twin

    @property
    def vertex_face(self):
        """One face at each vertex (-1 for a vertex in no face), computed once."""
        vf = self.__dict__.get("_vertex_face")
        if vf is None:
            vf = np.full(self.n, -1, dtype=self.tri.dtype)
            faces = np.arange(self.m, dtype=self.tri.dtype)
            for k in range(3):  # three column passes: no 3m-long temporary
                vf[self.tri[:, k]] = faces
            self._vertex_face = vf
        return vf

    @staticmethod
    def next_he(h):
        """Next half-edge in the same face (``h - h % 3 + _NEXT[h % 3]``, one modulo)."""
        return h + np.where(h % 3 == 2, -2, 1)

    @staticmethod
    def prev_he(h):
        """Previous half-edge in the same face (``h - h % 3 + _PREV[h % 3]``)."""
        return h + np.where(h % 3 == 0, 2, -1)

    # -- neighbourhood statistics -----------------------------------------
    def isolated_points(self, factor):
        """Points whose radius exceeds ``factor`` times their neighbours' median radius.

        Neighbours already flagged do not count, and flagging repeats (only
        ever adding points, so it ends) until nothing changes, so a few
        outliers next to each other, whose medians are each other's large
        radii, are found too.  If half the points or more would be flagged,
        the layer has no majority to be measured against: none is flagged.
        The median is only needed where ``r`` exceeds ``factor`` times the
        smallest neighbouring radius, so it is taken for those few points.
        """
        tri, n = self.tri, self.n
        flagged = np.zeros(n, dtype=bool)
        finite = np.isfinite(self.r)
        while True:
            # Smallest radius among each point's unflagged Delaunay
            # neighbours: over the faces at it, the other two corners (every
            # edge is an edge of a face), by blocks.
            r_use = np.where(flagged, np.inf, self.r)

            def smallest(f, _, low, r_use=r_use):  # bound now: r_use changes per round
                rt = r_use[tri[f]]
                np.minimum.at(low, tri[f].ravel(), np.minimum(rt[:, _NEXT], rt[:, _PREV]).ravel())

            low = self._min_over_blocks(smallest)
            with np.errstate(invalid="ignore"):
                cand = finite & ~flagged & ~(self.r <= factor * low)
            # The candidates' neighbours, each once: from their faces' corners.
            fc, kc = np.nonzero(cand[tri])
            src = np.repeat(tri[fc, kc], 2)
            nbr = np.column_stack([tri[fc, _NEXT[kc]], tri[fc, _PREV[kc]]]).ravel()
            pair = np.unique(src.astype(np.int64) * n + nbr)
            src, nbr = pair // n, pair % n
            keep = ~flagged[nbr]
            ref = group_median(src[keep], self.r[nbr[keep]], n)
            with np.errstate(invalid="ignore"):
                # NaN reference (every neighbour flagged): isolated too.
                now = flagged | (cand & ~(self.r <= factor * ref))
            if 2 * now.sum() >= n:
                return np.zeros(n, dtype=bool)
            if (now == flagged).all():
                return flagged
            flagged = now

    # -- irregularity intervals -------------------------------------------
    def free_edge_intervals(self):
        """Intervals ``[start, end)`` of mu on which each Delaunay edge is free.

        An edge is in the diagram from its own threshold and stops being free
        when the first of its (at most two) faces enters.  Returns arrays
        ``(start, end)`` over undirected edges, empty intervals removed.
        """
        start, end, _ = self._free_edges()
        return start, end

    def free_edge_table(self):
        """Edges that are free on some interval of mu, sorted by its start (computed once).

        ``(start, end, h)``: the interval ``[start, end)`` and the half-edge
        representing the edge (on the hull, or the lower of the two), as in
        :meth:`free_edge_intervals`, in order of ``start``.  The free edges
        at a mu are then a prefix of it filtered by ``end``: no threshold of
        the faces not kept is computed again at every query.
        """
        table = self.__dict__.get("_free_table")
        if table is None:
            start, end, he = self._free_edges()
            order = np.argsort(start, kind="stable")
            table = self._free_table = (start[order], end[order], he[order])
        return table

    def _free_edges(self):
        """``(start, end, h)`` of every edge free on a non-empty interval, in half-edge order."""
        z = self._scaled_points()
        fmu = np.append(self.face_mu, np.inf)  # [-1]: no face beyond the hull
        starts, ends, hs = [], [], []
        for f, h in _blocks(self.m):  # by blocks: no 3m-long index arrays
            em = self._face_edge_mu(z, f)
            tw = self.twin[h].reshape(-1, 3)
            he = np.arange(h.start, h.stop).reshape(-1, 3)
            # Each undirected edge once: on the hull, or from its lower half-edge.
            once = (tw < 0) | (he < tw)
            end = np.minimum(self.face_mu[f][:, None], fmu[np.where(tw >= 0, tw // 3, -1)])
            sel = once & (end > em)
            starts.append(em[sel])
            ends.append(end[sel])
            hs.append(he[sel])
        if not starts:
            return np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64)
        return np.concatenate(starts), np.concatenate(ends), np.concatenate(hs)

    def nonmanifold_intervals(self, mu_min=None, *, with_fans=False):
        """Intervals ``[start, end)`` of mu on which a vertex is non-manifold.

        Around a vertex, kept faces form fans (runs in the cyclic order of its
        faces).  When a face enters, the number of fans changes by
        ``1 - (#of its two neighbours around the vertex already kept)``.  A
        cumulative sum over the vertex's faces sorted by threshold gives the
        fan count between consecutive events; two or more fans mean a
        non-manifold vertex.  Ties are broken by face index, consistently.

        With ``mu_min``, only what happens from ``mu_min`` on is reported:
        the events up to it are summed per vertex into one event at
        ``mu_min`` (intervals that end by then are left out, one covering
        ``mu_min`` starts there).  That is all an automatic mu needs, and at
        mu >= 1 few faces are still to enter, so there is little to sort.
        ``with_fans`` also returns the number of fans on each interval.
        """
        m, t = self.m, self.face_mu
        if mu_min is not None:
            return self._nonmanifold_from(float(mu_min), with_fans)
        # Rank of each face in (threshold, index) order: "entered earlier" is
        # then one integer comparison, ties broken by face index.
        face_rank = np.empty(m + 1, dtype=np.int64)
        face_rank[np.argsort(t, kind="stable")] = np.arange(m)
        face_rank[m] = m  # no face (the hull): never earlier
        nb = self.nb  # (m, 3): the face across the edge leaving corner k
        earlier = face_rank[np.where(nb >= 0, nb, m)] < face_rank[:m, None]
        del nb
        # The face across the edge entering corner k is across edge k - 1.
        delta = 1 - earlier.astype(np.int8) - earlier[:, _PREV]
        # The fan count is (#+1 events) - (#-1 events) so far: a vertex whose
        # only +1 event is its first face never has two fans, so only
        # vertices with two or more +1 events are followed.  Corners that do
        # not change the count (delta 0) would only split an interval.
        starts = np.bincount(self.tri[delta == 1], minlength=self.n)
        f, k = np.nonzero((delta != 0) & (starts >= 2)[self.tri])
        v = self.tri[f, k]
        order = np.argsort(v.astype(np.int64) * m + face_rank[f])
        return fan_count_intervals(
            v[order], t[f][order], delta[f, k][order], with_fans=with_fans
        )

    def _nonmanifold_from(self, mu_min, with_fans=False):
        """:meth:`nonmanifold_intervals` from ``mu_min`` on."""
        m, n, t, tri = self.m, self.n, self.face_mu, self.tri
        nb = self.nb
        kept = t <= mu_min
        kept_x = np.append(kept, False)  # [-1]: no face beyond the hull
        # Fans at mu_min without any ordering: kept faces at a vertex minus
        # kept edges between two of them (each edge at v leaves v in exactly
        # one of its faces), plus one for a closed ring of kept faces.
        inner = kept[:, None] & kept_x[nb]
        n_kept = np.bincount(tri[kept].ravel(), minlength=n)
        n_inner = np.bincount(tri[inner], minlength=n)
        on_hull = np.zeros(n, dtype=bool)
        on_hull[tri[nb < 0]] = True
        closed = ~on_hull & (n_kept == np.bincount(tri.ravel(), minlength=n))
        before = n_kept - n_inner + closed
        # Faces still to enter, ranked among themselves in (threshold, index)
        # order; a face kept at mu_min entered before all of them.
        late = np.flatnonzero(~kept)
        rank = np.full(m + 1, np.iinfo(np.int64).max)  # [-1]: the hull, never earlier
        rank[late[np.argsort(t[late], kind="stable")]] = np.arange(len(late))
        rank[:m][kept] = -1
        g = nb[late]
        earlier = rank[g] < rank[late][:, None]
        delta = 1 - earlier.astype(np.int8) - earlier[:, _PREV]
        vl = tri[late]
        follow = before + np.bincount(vl[delta == 1], minlength=n) >= 2
        i, k = np.nonzero((delta != 0) & follow[vl])
        v0 = np.flatnonzero(follow & (before != 0))
        v = np.concatenate([v0, vl[i, k]]).astype(np.int64)
        # The summed event at mu_min sorts before every later one of its vertex.
        r = np.concatenate([np.full(len(v0), -1), rank[late[i]]])
        ts = np.concatenate([np.full(len(v0), mu_min), t[late[i]]])
        d = np.concatenate([before[v0], delta[i, k]])
        order = np.argsort(v * (len(late) + 1) + r)
        return fan_count_intervals(v[order], ts[order], d[order], with_fans=with_fans)
