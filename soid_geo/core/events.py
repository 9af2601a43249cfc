"""Where the topology changes along mu: counts at every event, and jumps between them.

The region at mu is the set of faces with threshold <= mu, so the counts of a
reconstruction (``n_parts``, ``n_holes``, ``n_free``, ``n_nonman``,
``n_uncov``, as in :meth:`Diagram.profile`, no hole or part filter) only
change at *events*: face thresholds, and edge thresholds where an edge
enters before its faces (a free edge).  :class:`TopologyEvents` gets the
counts at any event or mu from sorted threshold arrays, without tracing a
single ring:

* ``n_uncov``, ``n_free`` and ``n_nonman`` count intervals of mu (a point is
  uncovered before its first face, an edge is free from its threshold to its
  first face's, a vertex is non-manifold while its kept faces form two fans
  or more);
* ``n_parts`` = kept faces - merges, where the merges are the edges of a
  minimum spanning forest of the face adjacency graph weighted by the later
  face of each pair (Kruskal: the forest's edges of weight <= mu span the
  kept faces' components), one scipy call;
* ``n_holes`` from the Euler characteristic: a part (faces joined through
  edges) is a planar region with ``1 - V + E - F`` holes, so summed over
  parts ``n_holes = E_kept - merges - sum_v comps(v)``, where ``comps(v)`` is
  the number of parts meeting at vertex v.  That is 1 at a covered manifold
  vertex and the number of fans or fewer at a non-manifold one: the fans
  counted here, and the few fans joined elsewhere (a C whose tips touch)
  found from one connected-components pass at that mu, only where a
  non-manifold vertex exists and the parts or fans just changed.

A jump to the next (previous) change scans the events from the current mu
in growing vectorised batches and stops at the first whose counts differ:
on a million points it touches a few batches of searchsorted, never one
reconstruction per event.

Examples
--------
>>> import numpy as np
>>> from soid_geo.core import Diagram
>>> g = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
>>> ev = TopologyEvents(Diagram(g))
>>> ev.counts([0.5, 1.0])["n_parts"].tolist()
[0, 1]
>>> round(ev.next_change(0.5), 4), ev.prev_change(0.5)
(0.7071, None)
"""

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from .boundary import _symmetric_components

__all__ = ["COUNTS", "TopologyEvents", "mu_range", "next_change_of", "prev_change_of"]

#: The counts whose change is a change of topology, in this order.
COUNTS = ("n_parts", "n_holes", "n_free", "n_nonman", "n_uncov")

_FIRST_BATCH = 64
_MAX_BATCH = 1 << 16


def mu_range(critical_mu, auto_mu=None):
    """The mu range an interactive explorer spans: the one rule of every shell.

    From ``min(0.5, half the smallest critical or automatic mu)`` to
    ``max(2, 1.5 times the largest critical or automatic mu)``, over all
    groups: below 1 and the critical mu (where the region breaks up), past the
    automatic mu (where false holes have closed) with room to see the region
    fill towards the convex hull.  The QGIS explore dock and the notebook
    explorer (``gdf.soid.explore()``) both take their slider range from here.

    Parameters
    ----------
    critical_mu : float or sequence of float
        Critical mu of each group (``Diagram.critical_mu``).
    auto_mu : float or sequence of float, optional
        Automatic mu of each group (``Diagram.auto_mu()``); None or NaN
        entries (not known yet) are left out.

    Returns
    -------
    (float, float)
        ``(lo, hi)`` with ``0 < lo < 1 < hi``.

    Examples
    --------
    >>> mu_range(1.2, 2.0)
    (0.5, 3.0)
    >>> mu_range([0.8, 1.85], [1.1, 4.25])  # two groups: the auto mu 4.25 is in
    (0.4, 6.375)
    >>> mu_range(0.6)
    (0.3, 2.0)
    """
    mus = [np.ravel(np.asarray(v, dtype=float)) for v in (critical_mu, auto_mu)
           if v is not None]  # fmt: skip
    mus = np.concatenate(mus) if mus else np.zeros(0)
    mus = mus[np.isfinite(mus) & (mus > 0)]
    if not len(mus):
        return 0.5, 2.0
    return float(min(0.5, 0.5 * mus.min())), float(max(2.0, 1.5 * mus.max()))


def _fan_rows(cx):
    """Spans of mu on which a vertex has two fans or more, with the number of fans."""
    return cx.nonmanifold_intervals(with_fans=True)


def step_down(idx):
    """Whether an index batch runs downwards."""
    return len(idx) > 1 and idx[1] < idx[0]


def _count(sorted_values, t):
    """How many of ``sorted_values`` are <= each t."""
    return np.searchsorted(sorted_values, t, side="right")


class TopologyEvents:
    """Counts of a :class:`~soid_geo.core.Diagram` at every mu, and the mu where they change.

    Built once per diagram (sorting the thresholds and one minimum spanning
    forest: about as long as building the diagram); each query after that is
    a few searchsorted calls, plus one connected-components pass at mus
    where a non-manifold vertex makes the hole count depend on parts joined
    elsewhere.  The counts are those of ``diagram.profile`` (all points, no
    hole or part filter).

    Parameters
    ----------
    diagram : Diagram
        The diagram (its full triangulation: outliers are kept, as for a
        numeric mu).

    Attributes
    ----------
    events : (k,) float array
        Sorted distinct mus at which something enters: face thresholds and
        the thresholds of edges entering before their faces.  The counts are
        constant on ``[events[i], events[i + 1])``.

    Examples
    --------
    >>> import numpy as np
    >>> from soid_geo.core import Diagram
    >>> rng = np.random.default_rng(1)
    >>> d = Diagram(rng.uniform(0, 10, (300, 2)))
    >>> ev = TopologyEvents(d)
    >>> mu = ev.next_change(1.0)
    >>> c = ev.counts([1.0, mu])
    >>> [k for k in COUNTS if c[k][0] != c[k][1]] != []
    True
    >>> p = d.profile([mu])
    >>> all(int(p[k][0]) == int(c[k][1]) for k in COUNTS)
    True
    """

    def __init__(self, diagram):
        view = diagram._full
        cx = view.cx
        self._cx = cx
        self.n_points = diagram.n_points
        m = cx.m
        fmu = cx.face_mu
        tw = cx.twin
        und = cx.edge_half_edges()
        inner = und[tw[und] >= 0]
        left = fmu[und // 3]
        right = np.where(tw[und] >= 0, fmu[np.maximum(tw[und], 0) // 3], np.inf)
        first_face = np.minimum(left, right)
        estart = cx.edge_mu(und)
        free = first_face > estart
        self._free_start = np.sort(estart[free])
        self._free_end = np.sort(first_face[free])
        self._edge_in = np.sort(first_face)
        self._face_in = np.sort(fmu)
        self._cover_v = np.sort(cx.cover_mu)
        self._cover_in = np.sort(cx.cover_mu[view.input_vertex])
        # Non-manifold spans, and the fans beyond the first that they add.
        ts, te, vs, fans = _fan_rows(cx)
        self._nm = (ts, te, vs, fans)
        by_s, by_e = np.argsort(ts, kind="stable"), np.argsort(te, kind="stable")
        self._nm_start, self._nm_end = ts[by_s], te[by_e]
        extra = (fans - 1).astype(np.int64)
        self._nm_wstart = np.concatenate([[0], np.cumsum(extra[by_s])])
        self._nm_wend = np.concatenate([[0], np.cumsum(extra[by_e])])
        # Face adjacency weighted by the later face of each pair.
        self._pair_a = (inner // 3).astype(np.int64)
        self._pair_b = (tw[inner] // 3).astype(np.int64)
        self._pair_w = np.maximum(fmu[self._pair_a], fmu[self._pair_b])
        ok = np.isfinite(self._pair_w)
        graph = coo_matrix(
            (self._pair_w[ok], (self._pair_a[ok], self._pair_b[ok])), shape=(m, m)
        ).tocsr()
        self._merge = np.sort(minimum_spanning_tree(graph).data)
        ev = np.unique(np.concatenate([fmu, estart[free]]))
        self.events = ev[np.isfinite(ev)]
        self._excess_cache = {}
        # For the holes of fans joined elsewhere (:meth:`_excess`): the face
        # across each edge (-1 on the hull picks an appended False), and the
        # corners at vertices that are ever non-manifold.
        self._nb = cx.nb
        self._self_slot = np.arange(m, dtype=self._nb.dtype)[:, None]
        self._indptr = np.arange(0, 3 * m + 1, 3, dtype=self._nb.dtype)
        ever = np.zeros(cx.n, dtype=bool)
        ever[vs] = True
        corners = np.flatnonzero(ever[cx.he_org])
        corners = corners[np.argsort(cx.he_org[corners], kind="stable")]  # by vertex
        self._nm_corner_v = cx.he_org[corners]
        self._nm_corner_f = corners // 3
        self._lab_state = None  # (mu, labels, pairs joined, label map): see _labels
        self._pairs_by_w = None

    # -- counts ------------------------------------------------------------
    def _partial(self, t):
        """Counts at each t with the holes of fans joined elsewhere not yet added.

        Returns a (5, len(t)) int64 array in :data:`COUNTS` order and the
        number of non-manifold vertices (spans) active at each t.
        """
        t = np.asarray(t, dtype=float)
        faces = _count(self._face_in, t)
        merges = _count(self._merge, t)
        edges = _count(self._edge_in, t)
        ns, ne = _count(self._nm_start, t), _count(self._nm_end, t)
        extra = self._nm_wstart[ns] - self._nm_wend[ne]
        out = np.empty((5, len(t)), dtype=np.int64)
        out[0] = faces - merges
        out[1] = edges - merges - _count(self._cover_v, t) - extra
        out[2] = _count(self._free_start, t) - _count(self._free_end, t)
        out[3] = ns - ne
        out[4] = self.n_points - _count(self._cover_in, t)
        return out

    def _excess(self, t):
        """Holes added by fans of one vertex that belong to the same part, at mu ``t``.

        Zero unless a non-manifold vertex exists at ``t``; then the parts
        of the kept faces (:meth:`_labels`) at the corners of the
        non-manifold vertices.
        """
        t = float(t)
        if t in self._excess_cache:
            return self._excess_cache[t]
        ts, te, vs, fans = self._nm
        act = (ts <= t) & (te > t)
        if not act.any():
            return 0
        cx = self._cx
        kept = cx.face_mu <= t
        label = self._labels(t, kept)
        # Parts meeting at each active non-manifold vertex: over its corners
        # only (the corners of vertices ever non-manifold, grouped once).
        v = vs[act]  # sorted and distinct: a vertex's spans do not overlap
        lo = np.searchsorted(self._nm_corner_v, v, side="left")
        hi = np.searchsorted(self._nm_corner_v, v, side="right")
        ln = hi - lo
        at = np.repeat(lo - (np.cumsum(ln) - ln), ln) + np.arange(int(ln.sum()))
        cv, cf = self._nm_corner_v[at], self._nm_corner_f[at]
        use = kept[cf]
        key = cv[use].astype(np.int64) * cx.m + label[cf[use]]
        key.sort()
        value = int(fans[act].sum()) - (len(key) > 0) - int(np.count_nonzero(key[1:] != key[:-1]))
        if len(self._excess_cache) > 256:
            self._excess_cache.clear()
        self._excess_cache[t] = value
        return value

    def _labels(self, t, kept):
        """Part labels of the faces at mu ``t`` (any ids; a face not kept is alone).

        Parts only merge as mu grows, so from the last labelled mu upwards
        only the face pairs that entered since are joined: a components pass
        over the few labels they touch and one relabelling gather, instead
        of a pass over the whole face graph (the spectrum of an explorer
        asks its mus in ascending order).  Going down, or the first time,
        one full pass over the face graph in CSR form (three slots per face,
        a self-loop where the neighbour is not kept).
        """
        cx = self._cx
        state = self._lab_state
        if state is None or t < state[0]:
            nb = self._nb
            slots = np.where(kept[:, None] & np.append(kept, False)[nb], nb, self._self_slot)
            label = _symmetric_components(slots.ravel(), self._indptr, cx.m)[1].astype(np.int64)
            if self._pairs_by_w is None:
                order = np.argsort(self._pair_w, kind="stable")
                self._pairs_by_w = (self._pair_w[order], self._pair_a[order], self._pair_b[order])
            done = int(np.searchsorted(self._pairs_by_w[0], t, side="right"))
            self._lab_state = (t, label, done, np.arange(cx.m, dtype=np.int64))
            return label
        _, label, done, to = state
        w, pa, pb = self._pairs_by_w
        now = int(np.searchsorted(w, t, side="right"))
        if now > done:
            la, lb = label[pa[done:now]], label[pb[done:now]]
            join = la != lb
            if join.any():
                la, lb = la[join], lb[join]
                nodes, inv = np.unique(np.concatenate([la, lb]), return_inverse=True)
                k = len(la)
                graph = coo_matrix(
                    (np.ones(k, dtype=np.int8), (inv[:k], inv[k:])), shape=(len(nodes),) * 2
                )
                n_sub, sub = connected_components(graph, directed=False)
                rep = np.full(n_sub, np.iinfo(np.int64).max)
                np.minimum.at(rep, sub, nodes)
                to[nodes] = rep[sub]  # every touched label to its group's smallest
                label = to[label]
        self._lab_state = (t, label, now, to)
        return label

    def counts(self, mus):
        """The counts at each mu, exactly as :meth:`Diagram.profile` gives them.

        Parameters
        ----------
        mus : array_like of float

        Returns
        -------
        dict of int arrays
            ``mu`` (float, as given) and the :data:`COUNTS`.

        Examples
        --------
        >>> import numpy as np
        >>> from soid_geo.core import Diagram
        >>> g = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
        >>> c = TopologyEvents(Diagram(g)).counts([0.4, 1.0])
        >>> c["n_parts"].tolist(), c["n_uncov"].tolist()
        ([0, 1], [36, 0])
        """
        mus = np.atleast_1d(np.asarray(mus, dtype=float))
        out = self._partial(mus)
        need = np.flatnonzero(out[3] > 0)
        for i in need[np.argsort(mus[need], kind="stable")]:  # ascending: labels grow
            out[1, i] += self._excess(mus[i])
        res = {"mu": mus}
        res.update({k: out[j] for j, k in enumerate(COUNTS)})
        return res

    def state(self, mu):
        """The counts at one mu, as a dict of ints."""
        c = self.counts([mu])
        return {k: int(c[k][0]) for k in COUNTS}

    # -- jumps ---------------------------------------------------------------
    def _index(self, mu):
        """Index of the last event <= mu (-1 before the first)."""
        return int(np.searchsorted(self.events, float(mu), side="right")) - 1

    def _tuple_at(self, i):
        if i < 0:
            return np.array([0, 0, 0, 0, self.n_points], dtype=np.int64)
        t = self.events[i]
        out = self._partial([t])[:, 0]
        if out[3] > 0:
            out[1] += self._excess(t)
        return out

    def _scan(self, i0, step):
        """First event index from ``i0`` in direction ``step`` (+1/-1) with other counts.

        Returns the index (-1 stands for "before the first event", reached
        only going down) or None when the counts never change that way.
        """
        base = self._tuple_at(i0)
        n_ev = len(self.events)
        pos = i0 + step
        size = _FIRST_BATCH
        while (0 <= pos < n_ev) if step > 0 else (pos >= -1):
            if step > 0:
                idx = np.arange(pos, min(pos + size, n_ev))
            else:
                idx = np.arange(pos, max(pos - size, -2), -1)
            found = self._first_change(idx, base)
            if found is not None:
                return found
            pos = int(idx[-1]) + step
            size = min(2 * size, _MAX_BATCH)
        return None

    def _first_change(self, idx, base):
        """First index of ``idx`` (in its order) whose counts differ from ``base``."""
        real = idx >= 0
        t = self.events[np.maximum(idx, 0)]
        part = self._partial(t)
        part[:, ~real] = self._tuple_at(-1)[:, None]
        hard = (part[[0, 2, 3, 4]] != base[[0, 2, 3, 4], None]).any(axis=0)
        stop = int(np.argmax(hard)) if hard.any() else len(idx)
        # Before ``stop`` only the holes can differ, by the fans joined
        # elsewhere (zero where no vertex is non-manifold): constant over
        # stretches of events where neither parts nor fans change, so it is
        # evaluated once per stretch, in scan order, until a count differs.
        holes = part[1, :stop]
        active = part[3, :stop] > 0
        plain = (holes != base[1]) & ~active
        limit = int(np.argmax(plain)) if plain.any() else stop
        starts = self._stretches(t[:stop], active, descending=step_down(idx))
        ends = np.append(starts[1:], stop)
        for a, b in zip(starts, ends):
            if a >= limit:
                break
            if not active[a]:
                continue
            b = min(b, limit)
            d = holes[a:b] + self._excess(t[a]) != base[1]
            if d.any():
                return int(idx[a + int(np.argmax(d))])
        return int(idx[limit]) if limit < len(idx) else None

    def _stretches(self, t, active, descending):
        """Positions (in scan order) where the fans joined elsewhere may change.

        Between events k - 1 and k they may change only if parts merge or a
        non-manifold vertex gains a face at event k.
        """
        if len(t) == 0:
            return np.zeros(0, dtype=np.int64)
        moved = np.zeros(len(t), dtype=bool)
        for arr in (self._merge, self._nm_start, self._nm_end):
            moved |= np.searchsorted(arr, t, side="right") > np.searchsorted(arr, t, side="left")
        # scanning down, what event k brings separates positions of k and k - 1
        change = moved[:-1] if descending else moved[1:]
        start = np.concatenate([[True], change | (active[1:] != active[:-1])])
        return np.flatnonzero(start)

    def next_change(self, mu):
        """The smallest event above ``mu`` whose counts differ from those at ``mu``.

        Returns
        -------
        float or None
            None when nothing changes above ``mu`` (the whole triangulation
            is kept).
        """
        i = self._scan(self._index(mu), +1)
        return None if i is None else float(self.events[i])

    def last_change(self, mu, *, strict=False):
        """The largest event <= ``mu`` (< ``mu`` with ``strict``) where the counts change.

        That is where the counts in force at ``mu`` (just below ``mu``) begin.

        Returns
        -------
        float or None
            None below the first event (the empty diagram: nothing changed yet).
        """
        side = "left" if strict else "right"
        i = int(np.searchsorted(self.events, float(mu), side=side)) - 1
        if i < 0:
            return None
        k = self._scan(i, -1)
        return None if k is None else float(self.events[k + 1])

    def prev_change(self, mu):
        """Where the previous topology begins, going down from ``mu``.

        The counts at ``mu`` hold on some range ``[a, b)`` of events; the
        counts just below ``a`` hold on ``[c, a)``: this returns ``c``, so
        ``next_change(prev_change(mu))`` is ``a``.  With
        :meth:`last_change`: ``last_change(last_change(mu), strict=True)``.

        Returns
        -------
        float or None
            None when the counts below ``a`` are those of the empty diagram
            (no face or edge kept).
        """
        a = self.last_change(mu)
        return None if a is None else self.last_change(a, strict=True)


# -- several groups at once: the jumps of every explorer (QGIS dock, notebook, page) ----------

def next_change_of(events, mu):
    """The nearest mu above ``mu`` where the topology of some group changes.

    The jump rule of every explorer showing several groups (``by=``): the
    smallest of the groups' :meth:`TopologyEvents.next_change`.

    Parameters
    ----------
    events : iterable of TopologyEvents
        One per group.
    mu : float

    Returns
    -------
    float or None
        None when no group changes above ``mu``.

    Examples
    --------
    >>> import numpy as np
    >>> from soid_geo.core import Diagram
    >>> rng = np.random.default_rng(0)
    >>> a = TopologyEvents(Diagram(rng.random((200, 2))))
    >>> b = TopologyEvents(Diagram(rng.random((200, 2)) + 5))
    >>> next_change_of([a, b], 1.0) == min(a.next_change(1.0), b.next_change(1.0))
    True
    """
    found = [f for f in (e.next_change(mu) for e in events) if f is not None]
    return min(found) if found else None


def prev_change_of(events, mu):
    """Where the previous topology of all groups together begins, going down from ``mu``.

    The counts of all groups at ``mu`` hold from ``a``, the latest change at
    or below ``mu`` over the groups; the previous ones from the latest change
    below ``a`` over the groups.  For one group this is
    :meth:`TopologyEvents.prev_change`.

    Parameters
    ----------
    events : sequence of TopologyEvents
        One per group.
    mu : float

    Returns
    -------
    float or None
        None when below ``a`` nothing is kept in any group.

    Examples
    --------
    >>> import numpy as np
    >>> from soid_geo.core import Diagram
    >>> ev = TopologyEvents(Diagram(np.random.default_rng(0).random((200, 2))))
    >>> prev_change_of([ev], 1.2) == ev.prev_change(1.2)
    True
    """
    events = list(events)
    starts = [s for s in (e.last_change(mu) for e in events) if s is not None]
    if not starts:
        return None
    a = max(starts)
    before = [b for b in (e.last_change(a, strict=True) for e in events) if b is not None]
    return max(before) if before else None
