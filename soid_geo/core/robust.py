"""The automatic mu on real layers: a k-th-neighbour scale, gross outliers, area stability.

The paper's rule ("the first mu with no irregularity", :func:`first_regular_mu`)
is right on its regime (well-spread samples: it stops near mu = 1) and wrong on
the layers users bring.  There the nearest-neighbour radius is near zero
inside clusters and along geocoded streets, so mu = 1 shatters, and the rule
waits for the last isolated point, so it ends near the convex hull.
``mu="auto"`` therefore keeps the paper's rule where it stops early
(:data:`AUTO_PAPER_MAX`) and otherwise

1. measures each point's scale by the distance to its ``k``-th nearest
   distinct neighbour (:data:`AUTO_K`), which a tight cluster or a pair of
   near-duplicates cannot shrink to zero, capped at :data:`AUTO_CAP` times
   the geometric mean scale of its Delaunay neighbours (an isolated point
   cannot inflate its own sphere of influence to reach the rest); towards
   the empty side of a part's edge, where half its neighbourhood is empty and
   that distance about 1.4 times the inside one, an edge's threshold uses it
   divided by up to sqrt(2) (:func:`edge_correction`), so a gap between two
   parts is measured against their inside scale;
2. leaves out *gross outliers*: points whose scale exceeds
   :data:`AUTO_GROSS` times the median scale of the layer.  Scattered
   outliers are each other's Delaunay neighbours, so a test against the
   neighbours misses them; against the whole layer it does not.  Their
   faces are barred (they lie far from the rest, so the faces between the
   others there are the long faces no mu near 1 keeps: no new triangulation);
3. uses the paper's thresholds with that scale, ``mu(u, v) = |uv| / (s(u) +
   s(v))``, and starts at :data:`AUTO_NU0`; while one step of
   :data:`AUTO_STEP` grows the region's area by :data:`AUTO_GROWTH` or more,
   the region is still filling in between clusters and mu steps up (at most
   to :data:`AUTO_NU_MAX`).  The area at every step comes from one pass
   (face areas binned by threshold), not one reconstruction per step;
4. keeps a part only if it has :data:`AUTO_MIN_POINTS` points or more
   (HDBSCAN's minimum cluster size): the points of smaller parts are
   outliers too;
5. cuts two parts apart that a few long faces join across a long gap
   (:mod:`soid_geo.core.bridges`).

All of it is a ratio of distances or a count: invariant under translation,
rotation and scale.
"""

import copy

import numpy as np

from .arrays import _workers, run_blocks
from .complex import _BLOCK, _NEXT, SoidComplex, distance

__all__ = [
    "AUTO_K",
    "AUTO_CAP",
    "AUTO_GROSS",
    "AUTO_NU0",
    "AUTO_STEP",
    "AUTO_NU_MAX",
    "AUTO_GROWTH",
    "AUTO_MIN_POINTS",
    "AUTO_PAPER_MAX",
    "AUTO_PAPER_UNCOVERED",
    "knn_radius",
    "robust_scale",
    "AUTO_EDGE_K",
    "AUTO_EDGE_INSIDE",
    "AUTO_EDGE_AT",
    "AUTO_EDGE_FADE",
    "AUTO_EDGE_ALONE",
    "AUTO_EDGE_MAX",
    "edge_correction",
    "rescaled",
    "face_areas",
    "area_stable_mu",
    "MU_RULES",
    "STATUS_OK",
    "STATUSES",
    "AUTO_FEW_POINTS",
    "AUTO_MIN_COVER",
    "AUTO_NEAR_HULL",
    "AUTO_GAP_FACE",
    "AUTO_GAP_SHARE",
    "AUTO_GAP_MOSTLY",
    "AUTO_GAP_FROM",
    "wants_gap_share",
    "gap_share",
    "judge",
    "gap_share_at",
]

#: The scale of a point is its distance to the AUTO_K-th nearest distinct point.
AUTO_K = 5
#: A point's scale is at most this many times its Delaunay neighbours' (geometric mean).
AUTO_CAP = 2.0
#: A point whose scale exceeds this many times the layer's median is a gross outlier.
AUTO_GROSS = 8.0
#: First mu tried on the k-th-neighbour scale (2 ** (1/3)).
AUTO_NU0 = 2.0 ** (1.0 / 3.0)
#: Ratio between successive mus tried (2 ** (1/6)).
AUTO_STEP = 2.0 ** (1.0 / 6.0)
#: Largest mu tried on the k-th-neighbour scale.
AUTO_NU_MAX = 4.0
#: Relative growth of the area over one step below which the area is stable.
AUTO_GROWTH = 0.03
#: Parts with fewer points are not significant: left out, their points outliers.
AUTO_MIN_POINTS = 10
#: Neighbours whose centroid tells whether a point lies at a part's edge.
AUTO_EDGE_K = 12
#: Median offset of that centroid, over the AUTO_EDGE_K-th neighbour distance,
#: inside uniform random points (no correction up to it) ...
AUTO_EDGE_INSIDE = 0.18
#: ... and at a straight edge of them (full correction from it on).  A half-disk's
#: centroid is 4 / (3 pi) = 0.42 of its radius from the centre.
AUTO_EDGE_AT = 0.44
#: From this offset the correction fades out, and it is none from AUTO_EDGE_ALONE
#: on: there the neighbours lie in a narrow cone far off, an isolated point whose
#: scale must not shrink (a sector's centroid is at most 2/3 of its radius off).
AUTO_EDGE_FADE = 0.60
AUTO_EDGE_ALONE = 0.75
#: The k-th-neighbour distance is divided by up to this towards a point's empty
#: side: half a disk holds the k neighbours at sqrt(2) times a whole disk's radius.
AUTO_EDGE_MAX = 2.0 ** 0.5
#: The paper's first regular mu is kept when it is at most this.
AUTO_PAPER_MAX = 1.5
#: Share of points uncovered at AUTO_PAPER_MAX beyond which the paper's rule
#: is not tried (0 on the public dot patterns, about 3 % on uniform random points).
AUTO_PAPER_UNCOVERED = 0.01


def knn_radius(xy, k=AUTO_K):
    """Distance of each point to its ``k``-th nearest other point ((n,) float).

    ``xy`` are distinct points; with ``k`` at least ``n`` the farthest point is used.

    Examples
    --------
    >>> g = np.mgrid[0:4, 0:4].reshape(2, -1).T.astype(float)
    >>> knn_radius(g, 1)[:2].tolist(), round(float(knn_radius(g, 5)[5]), 4)
    ([1.0, 1.0], 1.4142)
    """
    from scipy.spatial import cKDTree

    n = len(xy)
    k = int(min(k, n - 1))
    tree = cKDTree(xy, balanced_tree=False, compact_nodes=False)
    if n >= _KNN_SAMPLED:
        # A pruning bound from the exact distances of a sample (a thousand
        # points spread over the input): bounded queries visit fewer nodes
        # (about a fifth less work); the few points beyond the bound come back
        # as inf and are queried again without one.  Exact either way.
        ds, _ = tree.query(xy[:: n // 1000], [k + 1])
        bound = 2.0 * float(np.median(ds[:, 0]))
        if bound > 0 and np.isfinite(bound):
            dist, _ = tree.query(xy, [k + 1], workers=_workers(), distance_upper_bound=bound)
            far = np.flatnonzero(~np.isfinite(dist[:, 0]))
            if len(far):
                dist[far] = tree.query(xy[far], [k + 1], workers=_workers())[0]
            return dist[:, 0]
    dist, _ = tree.query(xy, [k + 1], workers=_workers())
    return dist[:, 0]


#: From this many points on, :func:`knn_radius` prunes its queries by a sampled bound.
_KNN_SAMPLED = 20_000


def _undirected(cx):
    """Both ends of every Delaunay edge once (hull edges included), in half-edge order.

    The half-edges ``h`` with ``twin[h] < 0`` or ``h < twin[h]``, ascending
    (the order fixes the sums of :func:`robust_scale` bit for bit), read as
    rows of the faces: one mask
    (:meth:`~soid_geo.core.complex.SoidComplex.edge_mask`), no index or
    modulo arrays.
    """
    und = cx.edge_mask()
    dst = np.empty_like(cx.tri)
    dst[:, :2] = cx.tri[:, 1:]
    dst[:, 2] = cx.tri[:, 0]
    return cx.he_org[und], dst.ravel()[und]


def robust_scale(cx, k=AUTO_K, cap=AUTO_CAP, gross=AUTO_GROSS, knn=None, edges=None):
    """The k-th-neighbour scale of the complex's points, capped, and the gross outliers.

    ``knn``: the points' k-th-neighbour distances if already known
    (:func:`edge_correction` gives them from its own query); ``edges``:
    :func:`_undirected` ``(cx)`` if already made.  Returns ``(scale,
    outlier)``: (n,) float and (n,) bool.
    """
    s = knn_radius(cx.xy, k) if knn is None else knn
    o, d = _undirected(cx) if edges is None else edges
    ls = np.log(s)
    tot = np.bincount(o, ls[d], cx.n) + np.bincount(d, ls[o], cx.n)
    cnt = np.bincount(o, minlength=cx.n) + np.bincount(d, minlength=cx.n)
    with np.errstate(invalid="ignore", divide="ignore"):
        gmean = np.exp(tot / cnt)
    scale = np.minimum(s, cap * np.where(cnt > 0, gmean, s))
    outlier = s > gross * np.median(s)
    if 2 * outlier.sum() >= cx.n:  # no majority to measure against
        outlier[:] = False
    return scale, outlier


def edge_correction(cx, k=AUTO_EDGE_K, knn=AUTO_K, edges=None, query=None):
    """How much each point's scale is inflated towards the empty side of a part's edge.

    At a part's edge half of a point's neighbourhood is empty, so its
    k-th-neighbour distance is about sqrt(2) times the inside value (1.38 on
    uniform random points), and an edge across a gap between two parts
    enters at a mu that is too small.  The centroid of a point's ``k``
    nearest neighbours tells it: about 0.18 of the k-th distance off inside,
    0.44 at a straight edge (a half-disk's 4 / (3 pi)), 0.75 or more for an
    isolated point whose neighbours lie in a narrow cone far off.  The
    correction ramps from 1 to :data:`AUTO_EDGE_MAX` between the first two
    and fades back to 1 beyond :data:`AUTO_EDGE_FADE` (an isolated point's
    scale must not shrink); its geometric mean over the point and its
    Delaunay neighbours is taken (the offset of 12 points is noisy), times
    the point's own fade (an isolated point next to a part's edge does not
    take its neighbours' correction).

    Returns ``(g, u, s)``: ``g`` (n,) float, the correction minus 1 (0
    inside), ``u`` (n,) complex, the unit vector from the point towards its
    empty side (0 where the neighbours' centroid is the point), both ratios
    and directions (invariant under translation, rotation and scale), and
    ``s``, :func:`knn_radius` ``(cx.xy, knn)`` from the same query.
    ``edges``: :func:`_undirected` ``(cx)`` if already made (both this and
    :func:`robust_scale` sum over the Delaunay edges).  ``query``: a
    :class:`NeighbourQuery` of ``cx.xy`` already started (the diagram runs
    it during the triangulation), finished here; the same values.

    Examples
    --------
    >>> g = np.mgrid[0:20, 0:20].reshape(2, -1).T.astype(float)
    >>> from soid_geo.core.complex import SoidComplex
    >>> gain, u, s = edge_correction(SoidComplex(g))
    >>> bool(gain[210] == 0), bool(gain[10] > 0.2), complex(np.round(u[10], 6))
    (True, True, (-1+0j))
    """
    n = cx.n
    if query is None or not query.matches(cx.xy, k, knn):
        query = NeighbourQuery(cx.xy, k, knn)
    off, u, kth = query.result()
    off = off.copy()
    off[~np.isfinite(off)] = 0.0
    ramp = np.clip((off - AUTO_EDGE_INSIDE) / (AUTO_EDGE_AT - AUTO_EDGE_INSIDE), 0.0, 1.0)
    fade = np.clip((AUTO_EDGE_ALONE - off) / (AUTO_EDGE_ALONE - AUTO_EDGE_FADE), 0.0, 1.0)
    lf = np.log1p((AUTO_EDGE_MAX - 1.0) * ramp * fade)
    o, d = _undirected(cx) if edges is None else edges
    cnt = np.bincount(o, minlength=n) + np.bincount(d, minlength=n) + 1
    gain = np.expm1((np.bincount(o, lf[d], n) + np.bincount(d, lf[o], n) + lf) / cnt)
    gain *= fade  # not from its neighbours either: an isolated point's scale stays whole
    return gain, u, kth


def _idle_priority():
    """Lower the calling thread to the lowest priority (Linux: threads have their own nice)."""
    import os
    import sys
    import threading

    if not sys.platform.startswith("linux"):  # elsewhere a thread id is no process id
        return
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
    except (AttributeError, OSError):  # not allowed: run as is
        pass


class NeighbourQuery:
    """The k-nearest-neighbour query of :func:`edge_correction`, block by block.

    For each point of ``xy``: the offset of its ``k`` nearest neighbours'
    centroid over the k-th distance, the unit vector from the point away from
    that centroid (its empty side), and its ``knn``-th neighbour distance.
    It needs the points alone, so :class:`~soid_geo.core.diagram.Diagram`
    :meth:`start` s it in background threads (one per core the triangulation
    leaves free, :func:`~soid_geo.core.arrays.thread_count` minus one) while
    the triangulation (one core, the GIL released) runs, and :meth:`pause` s
    it when that is done: a numeric mu then pays nothing more.  The threads
    run at the lowest priority, on cores nothing else wants: on a busy
    machine they take no time from the triangulation or other programs, and
    get next to none themselves.  Nothing ever waits for them long: a
    thread takes a block with one atomic ``list.pop`` (no lock to hold while
    starved), :meth:`pause` only tells them to stop, and :meth:`result`
    finishes the blocks left on all cores and does again any block a starved
    thread still holds (into fresh arrays, which that thread no longer
    writes).  A block is the same computation whichever thread runs it, so
    the values are the same.

    Examples
    --------
    >>> g = np.mgrid[0:20, 0:20].reshape(2, -1).T.astype(float)
    >>> q = NeighbourQuery(g)
    >>> q.start()
    >>> q.pause()
    >>> off, u, kth = q.result()
    >>> round(float(kth[210]), 4), float(off[210]), bool(off[0] > 0.5)
    (1.4142, 0.0, True)
    """

    def __init__(self, xy, k=AUTO_EDGE_K, knn=AUTO_K, *, block=_BLOCK):
        n = len(xy)
        self.xy = xy
        self.key = (int(k), int(knn))
        self.k = int(min(k, n - 1))
        self.kr = int(min(knn, self.k))
        self.off, self.kth = np.empty(n), np.empty(n)
        self.u = np.empty(n, dtype=np.complex128)
        self._size = int(block)
        self._tree = None
        # Starts of the blocks nobody has taken, the last first: a thread
        # takes one with list.pop() and appends it to _finished once its rows
        # are written (both atomic: no lock, so no thread at the lowest
        # priority can hold one that the caller waits for).
        self._todo = list(range(0, n, self._size))[::-1]
        self._finished = []
        self._stop = None  # the running threads' stop flag
        self._threads = []
        self._redone = 0  # blocks result() did again (a background thread was starved)

    @property
    def _done(self):
        """Points whose block is finished (a share of the work, for benchmarks)."""
        n = len(self.xy)
        return sum(min(self._size, n - s) for s in list(self._finished))

    def matches(self, xy, k, knn):
        """Whether this is the query of ``xy`` with these ``k`` and ``knn``."""
        return self.xy is xy and self.key == (int(k), int(knn))

    def _make_tree(self):
        from scipy.spatial import cKDTree

        return cKDTree(self.xy, balanced_tree=False, compact_nodes=False)

    def _block(self, tree, s, out):
        """Rows ``[s, s + block)`` into ``out`` = ``(off, u, kth)``."""
        f = slice(s, min(s + self._size, len(self.xy)))
        xy, k = self.xy, self.k
        z = np.ascontiguousarray(xy, dtype=np.float64).view(np.complex128).ravel()
        d, i = tree.query(xy[f], k + 1, workers=1)
        # x and y in one gather (complex), several times faster than a (b, k, 2) mean
        c = np.add.reduce(z[i[:, 1:]], axis=1) / k - z[f]
        nc = np.abs(c)
        off, u, kth = out
        with np.errstate(invalid="ignore", divide="ignore"):
            off[f] = nc / d[:, k]
            u[f] = np.where(nc > 0, -c / nc, 0)
        kth[f] = d[:, self.kr]

    def _work(self, tree, out, stop):
        """Take blocks until none is left or ``stop`` is set (a background thread)."""
        _idle_priority()
        todo, finished = self._todo, self._finished
        while not stop.is_set():
            try:
                s = todo.pop()
            except IndexError:
                return
            self._block(tree, s, out)
            finished.append(s)

    def _run(self, out, stop, helpers):
        """The first background thread: the tree, then the helpers, then blocks."""
        import threading

        _idle_priority()
        tree = self._tree
        if tree is None:
            tree = self._make_tree()
            self._tree = tree  # the caller may use it (one assignment: atomic)
        threads = []
        for _ in range(helpers if not stop.is_set() else 0):
            t = threading.Thread(target=self._work, args=(tree, out, stop), daemon=True,
                                 name="soid-knn")
            t.start()
            threads.append(t)
            self._threads.append(t)
        self._work(tree, out, stop)
        for t in threads:
            t.join()
        if not self._todo and len(self._finished) * self._size >= len(self.xy):
            self._tree = None  # all done: not held for a numeric mu's sake

    def start(self):
        """Run the query in background threads until :meth:`pause` (or the end)."""
        import threading

        if self._stop is not None or not self._todo:
            return
        self._stop = stop = threading.Event()
        t = threading.Thread(target=self._run, name="soid-knn", daemon=True,
                             args=((self.off, self.u, self.kth), stop, _workers() - 2))
        self._threads = [t]
        t.start()

    def pause(self):
        """Tell the background threads to stop after their current block (no wait)."""
        if self._stop is not None:
            self._stop.set()
            self._stop = None

    def result(self):
        """``(off, u, kth)``, the blocks left done now on all cores (raw: ``off`` may be nan)."""
        self.pause()
        mine = []  # the blocks no thread took: ours now
        while True:
            try:
                mine.append(self._todo.pop())
            except IndexError:
                break
        tree = self._tree
        if (mine or self._pending()) and tree is None:
            tree = self._make_tree()  # (a starved thread may still be making its own)
        self._on_all_cores(tree, mine, (self.off, self.u, self.kth))
        self._finished.extend(mine)
        if self._pending():
            # A background thread still holds a block: while the cores were
            # busy it got no time.  Wait a little (the cores are free now),
            # then do its blocks here, into copies it does not write.
            import time

            until = time.monotonic() + _STARVED_WAIT  # one wait for all threads
            for t in self._threads:
                t.join(max(0.0, until - time.monotonic()))
            late = self._pending()
            if late:
                self.off, self.u, self.kth = self.off.copy(), self.u.copy(), self.kth.copy()
                self._on_all_cores(tree, late, (self.off, self.u, self.kth))
                self._redone += len(late)
        self._todo = []
        self._finished = list(range(0, len(self.xy), self._size))
        self._threads = []
        self._tree = None  # done with it
        return self.off, self.u, self.kth

    def _pending(self):
        """Blocks taken by a background thread and not finished (none in _todo left)."""
        return sorted(set(range(0, len(self.xy), self._size)) - set(self._finished)
                      - set(self._todo))

    def _on_all_cores(self, tree, starts, out):
        """Blocks ``starts`` on all cores (points in blocks: (b, k) neighbours stay small)."""
        size = self._size

        def block(f, _, __):
            self._block(tree, starts[f.start // size], out)

        if starts:  # counted in points: parallel from the size a pass always was
            run_blocks(block, len(starts) * size, size)


#: Seconds :meth:`NeighbourQuery.result` waits for a background thread's block
#: (a block takes a few hundredths on a free core) before doing it itself.
_STARVED_WAIT = 0.1


def rescaled(cx, scale, excluded, edge=None, edges=None):
    """A shallow copy of complex ``cx`` whose thresholds use ``scale`` instead of r.

    Faces with an ``excluded`` corner never enter (threshold inf).  With
    ``edge`` (:func:`edge_correction`'s ``(g, u)``), an edge's end uses its
    scale divided by ``1 + g * sqrt(cos a)``, ``a`` the angle between the
    edge and the end's empty side (no correction along a part's edge or
    into it): an edge across a gap enters at the mu it would with both
    parts' inside scale.  ``r`` stays ``scale`` (holes close below 8 s^2, as
    before).  The triangulation, adjacency and caches are shared.  Its
    ``cover_mu`` is computed on first use: ``mu="auto"`` needs only the
    faces' thresholds.  ``edges``: :func:`_undirected` ``(cx)``, if already made.
    """
    out = copy.copy(cx)
    out.__class__ = _Rescaled
    out.__dict__.pop("_vertex_face", None)
    out.__dict__.pop("_free_table", None)  # the thresholds change: not the original's
    out.__dict__.pop("_parts_below", None)
    out.__dict__.pop("cover_mu", None)
    out.__dict__["_vertex_face"] = cx.vertex_face
    out._r_scaled = scale * cx._scale
    out._edge = edge
    out.r = np.asarray(scale, dtype=float).copy()
    z = out._scaled_points()
    face_mu = np.empty(cx.m)
    # Each edge's threshold once (not once per face: half the work), from
    # its lower half-edge; its twin's, the edge run backwards, is the same
    # number (the same operations on negated differences and swapped ends).
    tw = cx.twin
    h = cx.edge_half_edges()
    eo, ed = (cx.he_org[h], cx.dst_of(h)) if edges is None else edges  # _undirected's order
    edge_mu = np.empty(len(h))

    def thresholds(f, _, __):  # on all cores, as the complex's own thresholds
        edge_mu[f] = out._directed_mu(z, eo[f], ed[f])

    run_blocks(thresholds, len(h), _BLOCK)
    # kept for the bridge search (core.bridges), which reads every edge's
    # threshold next; it drops them (barring faces changes no edge's)
    out.__dict__["_edge_table"] = (h, eo, ed, edge_mu)
    # half-edge -> its edge (int32 while it fits: 240 MB less at 10M points,
    # where mu="auto" peaks here)
    small = np.int32 if len(h) < 2**31 else np.int64
    eid = np.empty(3 * cx.m, dtype=small)
    eid[h] = np.arange(len(h), dtype=small)
    th = tw[h]
    has = th >= 0
    eid[th[has]] = np.flatnonzero(has).astype(small)
    del th, has

    def block(f, hs, __):
        em = edge_mu[eid[hs]].reshape(-1, 3)
        # column by column: a reduction along a row of three is several times slower
        fm = np.maximum(np.maximum(em[:, 0], em[:, 1]), em[:, 2], out=face_mu[f])
        if excluded is not None:
            ex = excluded[cx.tri[f]]
            fm[ex[:, 0] | ex[:, 1] | ex[:, 2]] = np.inf

    run_blocks(block, cx.m, _BLOCK)
    out.face_mu = face_mu
    return out


class _Rescaled(SoidComplex):
    """A :class:`SoidComplex` on another scale (made by :func:`rescaled` only)."""

    def _directed_mu(self, z, o, d):
        """Thresholds of the edges ``o -> d`` (flat index arrays), edge-corrected.

        The faces' and :meth:`edge_mu`'s thresholds both come from here: the
        same operations on the same values, so the same bits.
        """
        dz = z[d] - z[o]
        length = distance(dz.real, dz.imag)
        ro, rd = self._r_scaled[o], self._r_scaled[d]
        if self._edge is None:
            return length / (ro + rd)
        g, u = self._edge
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = dz / length
        # cos of the angle between the edge and each end's empty side, >= 0
        co = np.maximum((unit * u[o].conj()).real, 0.0)
        cd = np.maximum(-(unit * u[d].conj()).real, 0.0)
        em = length / (ro / (1.0 + g[o] * np.sqrt(co)) + rd / (1.0 + g[d] * np.sqrt(cd)))
        em[length == 0] = 0.0
        return em

    def _face_edge_mu(self, z, f):
        """edge_mu of the half-edges of faces ``f`` (a slice), as a (b, 3) array."""
        if getattr(self, "_edge", None) is None:
            return super()._face_edge_mu(z, f)
        t = self.tri[f]
        return self._directed_mu(z, t.ravel(), t[:, _NEXT].ravel()).reshape(-1, 3)

    def edge_mu(self, h):
        """Threshold of half-edges ``h``, as the faces' were computed."""
        if getattr(self, "_edge", None) is None:
            return super().edge_mu(h)
        h = np.asarray(h)
        return self._directed_mu(self._scaled_points(), self.he_org[h], self.dst_of(h))

    @property
    def cover_mu(self):
        """The mu at which each point first lies on a kept face (computed once)."""
        cover = self.__dict__.get("_cover_mu")
        if cover is None:
            fmu, tri = self.face_mu, self.tri

            def block(f, _, acc):  # a minimum: exact in any order of blocks
                np.minimum.at(acc, tri[f].ravel(), np.repeat(fmu[f], 3))

            cover = self.__dict__["_cover_mu"] = self._min_over_blocks(block)
        return cover


def face_areas(cx):
    """Unsigned area of every face of the complex ((m,) float)."""
    out = np.empty(cx.m)
    # The corners as complex numbers (x and y in one gather), on all cores;
    # the same differences and products as on separate x and y.
    z = np.ascontiguousarray(cx.xy, dtype=np.float64).view(np.complex128).ravel()

    def block(f, _, __):
        c = z[cx.tri[f]]
        e1, e2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
        out[f] = 0.5 * np.abs(e1.real * e2.imag - e1.imag * e2.real)

    run_blocks(block, cx.m, _BLOCK)
    return out


def area_stable_mu(face_mu, area, nu0=AUTO_NU0, step=AUTO_STEP, nu_max=AUTO_NU_MAX,
                   growth=AUTO_GROWTH):
    """First mu of the grid ``nu0 * step**j`` from which one step adds under ``growth`` of area.

    Returns ``(mu, rule)``: rule ``"stable"`` when ``nu0`` already is,
    ``"filled"`` when mu had to step up, ``"capped"`` when the area still grew
    at ``nu_max`` (then mu is ``nu_max``).

    Examples
    --------
    >>> area_stable_mu(np.array([1.0, 1.2, 5.0]), np.array([10.0, 0.1, 50.0]))
    (1.2599210498948732, 'stable')
    """
    n_steps = int(np.floor(np.log(nu_max / nu0) / np.log(step) + 1e-9))
    grid = nu0 * step ** np.arange(n_steps + 1)
    fin = np.isfinite(face_mu)
    # Bin b holds faces entering in (grid[b-1], grid[b]]; bin 0 everything up to nu0.
    b = np.searchsorted(grid, face_mu[fin], side="left")
    cum = np.cumsum(np.bincount(b, area[fin], minlength=len(grid) + 1))[: len(grid)]
    with np.errstate(invalid="ignore", divide="ignore"):
        grow = cum[1:] / cum[:-1] - 1.0
    small = np.flatnonzero(~(grow >= growth))  # NaN (nothing yet) counts as growing
    small = small[cum[small] > 0]
    if len(small) == 0:
        return float(grid[-1]), "capped"
    j = int(small[0])
    return float(grid[j]), ("stable" if j == 0 else "filled")


#: Why a mu was used (``Reconstruction.mu_rule``, column ``mu_rule``).
MU_RULES = {
    "given": "a numeric mu, as given",
    "regular": "the paper's rule: the first mu >= 1 with every point covered, no free edge "
    "and no non-manifold vertex, kept because it stops early (<= 1.5)",
    "settled": "the paper's radius: every point is covered by mu=1.5 but an irregularity "
    "remains past it, so mu is the first from 1 from which the region's area stops growing",
    "stable": "k-th-neighbour scale: the region's area was already stable at the first mu tried",
    "filled": "k-th-neighbour scale: mu stepped up until the area stopped growing "
    "(clustered points filling in)",
    "capped": "k-th-neighbour scale: the area still grew at the largest mu tried",
}
#: ``status`` of a sound region.
STATUS_OK = "ok"
#: The other statuses of a computed region, and what they mean.
STATUSES = {
    STATUS_OK: "the region is sound",
    "few_points": "too few distinct points to choose mu from (or, at a numeric mu, to tell "
    "a region from a guess)",
    "shattered": "the region falls apart into many parts of a few points each, "
    "or covers under half of the points",
    "near_hull": "the region is close to the convex hull: mu ran up to its largest value "
    "(mu='auto'), or a numeric mu spans the empty space between the points",
    "unstable": "the region's area never settled on the mus tried",
    "low_cover": "a large share of the points is left out of the region",
}
#: Fewer distinct points than this are too few for ``mu="auto"`` to judge (for a
#: numeric mu: fewer than AUTO_MIN_POINTS).
AUTO_FEW_POINTS = 3 * AUTO_MIN_POINTS
#: Below this share of points in the region the status is not ok.
AUTO_MIN_COVER = 0.9
#: A capped region with at least this share of the hull's area is "near_hull".
AUTO_NEAR_HULL = 0.9


#: A kept face with more than this many times the median kept face's area bridges a gap.
AUTO_GAP_FACE = 20.0
#: A region (numeric mu) near the hull with at least this share of its area in
#: gap-bridging faces is "near_hull": it spans empty space between the points.
AUTO_GAP_SHARE = 0.2
#: A region (numeric mu) with at least this share of its area in gap-bridging faces
#: is "near_hull" wherever it lies: it is mostly empty space (e.g. bridged to outliers).
AUTO_GAP_MOSTLY = 0.5
#: The gap share of a numeric mu's region is worth computing from this share of the
#: hull on (below, neither rule above can call it near_hull).
AUTO_GAP_FROM = 0.5


def wants_gap_share(area, hull_area):
    """Whether :func:`judge` needs the gap share of a numeric mu's region.

    Both areas in one frame.  The share costs a pass over the kept faces, so it
    is computed only where it can decide the status.

    Examples
    --------
    >>> wants_gap_share(0.3, 1.0), wants_gap_share(0.8, 1.0)
    (False, True)
    """
    return bool(area >= AUTO_GAP_FROM * hull_area) if hull_area > 0 else False


def gap_share(tri_xy):
    """Share of the area of triangles ``tri_xy`` ((k, 3, 2)) in gap-bridging faces.

    A face bridges a gap when its area exceeds :data:`AUTO_GAP_FACE` times the
    median of the faces' areas: a sample of a region, however uneven, has no
    such faces inside (none in uniform random samples of a disk or a square),
    while a diagram spanning the empty space between clusters or out to
    scattered outliers is made of them.

    Examples
    --------
    >>> t = np.array([[[0, 0], [1, 0], [0, 1]]] * 9 + [[[0, 0], [100, 0], [0, 100]]], float)
    >>> round(gap_share(t), 3)
    0.999
    """
    if len(tri_xy) == 0:
        return 0.0
    # unit-sized first (a ratio of areas): no overflow at 1e300
    t = np.ldexp(tri_xy, -int(np.frexp(float(np.abs(tri_xy).max()))[1]))
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    return _gap_share(0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]))


def gap_share_at(points, triangles):
    """:func:`gap_share` of ``points[triangles]``, bit for bit, without the (k, 3, 2) copy.

    The corners are gathered as complex numbers (x and y in one gather) and
    scaled after the differences: a power-of-two scale commutes exactly with
    them, so the areas are those of :func:`gap_share`.

    Examples
    --------
    >>> p = np.array([[0.0, 0], [1, 0], [0, 1], [100, 0], [0, 100]])
    >>> t = np.array([[0, 1, 2]] * 9 + [[0, 3, 4]])
    >>> gap_share_at(p, t) == gap_share(p[t])
    True
    """
    if len(triangles) == 0:
        return 0.0
    z = np.ascontiguousarray(points, dtype=np.float64).view(np.complex128).ravel()
    triangles = np.asarray(triangles)
    m = len(triangles)

    def largest(f, _, acc):  # per block: no (k, 3) complex array of the whole
        c = z[triangles[f]]
        acc.append(max(float(np.abs(c.real).max()), float(np.abs(c.imag).max())))

    e = -int(np.frexp(max(max(a) for a in run_blocks(largest, m, _BLOCK, local=list)))[1])
    a = np.empty(m)

    def areas(f, _, __):
        c = z[triangles[f]]
        e1, e2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
        x1, y1 = np.ldexp(e1.real, e), np.ldexp(e1.imag, e)
        x2, y2 = np.ldexp(e2.real, e), np.ldexp(e2.imag, e)
        a[f] = 0.5 * np.abs(x1 * y2 - y1 * x2)

    run_blocks(areas, m, _BLOCK)
    return _gap_share(a)


def _gap_share(a):
    tot = a.sum()
    if not tot > 0:
        return 0.0
    return float(a[a > AUTO_GAP_FACE * np.median(a)].sum() / tot)


def judge(*, n_distinct, covered, part_sizes, area, hull_area, mu_rule, mu, gaps=None):
    """``(status, warnings)`` of a result, automatic or at a numeric mu.

    For a numeric mu (``mu_rule="given"``) "near_hull" needs ``gaps``, the
    :func:`gap_share` of its kept faces (a convex region sampled densely is
    near its hull and sound); for ``mu="auto"`` it means mu was capped.

    Examples
    --------
    >>> judge(n_distinct=12, covered=1.0, part_sizes=np.array([12]), area=1.0,
    ...       hull_area=1.0, mu_rule="regular", mu=1.0)[0]
    'few_points'
    >>> judge(n_distinct=500, covered=1.0, part_sizes=np.array([480, 20]), area=0.7,
    ...       hull_area=1.0, mu_rule="stable", mu=1.26)
    ('ok', [])
    >>> judge(n_distinct=500, covered=0.8, part_sizes=np.full(120, 3), area=0.1,
    ...       hull_area=1.0, mu_rule="given", mu=1.0)[0]
    'shattered'
    """
    part_sizes = np.asarray(part_sizes)
    given = mu_rule == "given"
    found = []
    # A given mu is the user's choice: only a handful of points makes it a guess.
    if n_distinct < (AUTO_MIN_POINTS if given else AUTO_FEW_POINTS):
        found.append(("few_points", f"only {n_distinct} distinct points: too few to "
                      + ("tell a region from a guess" if given
                         else "choose mu from, the outline is a guess (give a mu)")))
    if len(part_sizes) == 0 or covered < 0.5 or (
        len(part_sizes) >= 10 and np.median(part_sizes) < 2 * AUTO_MIN_POINTS
    ):
        med = int(np.median(part_sizes)) if len(part_sizes) else 0
        found.append(("shattered", f"{len(part_sizes)} part(s) of median {med} points covering "
                      f"{covered:.0%} of the points at mu={mu:.3g}"))
    with np.errstate(invalid="ignore", over="ignore"):  # areas past the float range
        share = area / hull_area if hull_area > 0 else 0.0
    share = 1.0 if np.isnan(share) else share
    if given:
        if gaps is not None and (gaps >= AUTO_GAP_MOSTLY or (
                share >= AUTO_NEAR_HULL and gaps >= AUTO_GAP_SHARE)):
            found.append(("near_hull", f"at mu={mu:.3g} the region is {share:.0%} of the "
                          f"convex hull, {gaps:.0%} of it in faces spanning empty space "
                          "between the points: try a smaller mu or mu='auto'"))
    elif mu_rule == "capped":
        if share >= AUTO_NEAR_HULL:
            found.append(("near_hull", f"mu ran up to {mu:.3g} and the region is {share:.0%} of "
                          "the convex hull: the points may not outline a region"))
        else:
            found.append(("unstable", f"the region's area still grew at mu={mu:.3g}, the "
                          "largest tried"))
    if covered < AUTO_MIN_COVER and not any(s == "shattered" for s, _ in found):
        found.append(("low_cover", f"only {covered:.0%} of the points are in the region "
                      "(the rest are outliers or in parts too small to count)"))
    if not found:
        return STATUS_OK, []
    return found[0][0], [w for _, w in found]
