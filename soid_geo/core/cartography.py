"""Cartographic outlines: grown so the area is unbiased, smoothed for small scales.

The exact SOID outline runs through the outermost sample points, so it lies
inside the true boundary and zig-zags through the sample.  :func:`grow_rings`
pushes each ring outward by the local offset that makes the area unbiased
(``docs/method.md`` derives it: each boundary vertex misses, on average, half
a Delaunay triangle of area), capped at 0.45 times the gap to any other
boundary so no two parts merge and no hole closes.  :func:`smooth_rings` filters
the rings along their length with a Gaussian of width relative to the local
spacing, keeps evenly spaced vertices (at most half in all) and pushes the few vertices that
would leave a covered point outside back out.  Both keep the ring
structure (every part, every hole) and are checked for validity with
numpy segment tests; a ring that cannot be repaired falls back to its
exact (or grown) form, so the result is always valid.

Everything is vectorised over ring vertices (numpy + scipy only: the QGIS
plugin uses it as it is); the only loops run over a few neighbour shifts
and repair rounds.
"""

import numpy as np
from scipy.spatial import cKDTree

from .errors import InvalidParameterError

__all__ = [
    "CartographicOutline",
    "FlatRings",
    "parse_grow",
    "parse_smooth",
    "local_spacing",
    "grow_rings",
    "smooth_rings",
    "cartographic_rings",
    "crossing_segments",
    "GAP_CAP",
]

#: An offset is at most this fraction of the gap to the nearest other boundary
#: (strictly below half, so two boundaries grown towards each other never meet).
GAP_CAP = 0.45
#: A corner moves at most this many times its edges' offset (mitre limit).
MITRE_LIMIT = 2.0
#: Gaussian width of ``smooth=True``, in local spacings.
DEFAULT_SMOOTH = 1.0
#: A smoothed ring keeps covered points at least this many local spacings inside.
COVER_MARGIN = 0.05
#: Neighbours looked at for the gap (k nearest boundary vertices).
_GAP_NEIGHBOURS = 12
#: Points per block of the depth test (bounds its (points x 42) temporaries).
_DEPTH_CHUNK = 16384
_EPS = 1e-300


def parse_grow(value):
    """``(kind, amount)`` of a ``grow=`` option, or None for no growing.

    ``True`` / ``"auto"``: the area-unbiased offset; a number: a distance in
    coordinate units (metres in a working frame); ``"<k>x"``: k times the
    local spacing.

    Examples
    --------
    >>> parse_grow(True), parse_grow(2.5), parse_grow("0.5x"), parse_grow(False)
    (('auto', 1.0), ('distance', 2.5), ('spacing', 0.5), None)
    """
    if value is None or value is False:
        return None
    if value is True:
        return ("auto", 1.0)
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("auto", "true", "yes", "on"):
            return ("auto", 1.0)
        if text in ("", "false", "no", "off", "none"):
            return None
        try:
            if text.endswith("x"):
                k = float(text[:-1])
                if np.isfinite(k) and k >= 0:
                    return ("spacing", k)
            else:
                d = float(text)
                if np.isfinite(d) and d >= 0:
                    return ("distance", d)
        except ValueError:
            pass
        raise InvalidParameterError(
            f"grow must be True/'auto', a distance >= 0, or a multiple of the local spacing "
            f"such as '0.5x', got {value!r}"
        )
    if isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value) \
            and value >= 0:
        return ("distance", float(value))
    raise InvalidParameterError(
        f"grow must be True/'auto', a distance >= 0, or a multiple of the local spacing "
        f"such as '0.5x', got {value!r}"
    )


def parse_smooth(value):
    """Gaussian width of a ``smooth=`` option in local spacings, or None.

    Examples
    --------
    >>> parse_smooth(True), parse_smooth(2), parse_smooth("0.5"), parse_smooth(False)
    (1.0, 2.0, 0.5, None)
    """
    if value is None or value is False:
        return None
    if value is True:
        return DEFAULT_SMOOTH
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("auto", "true", "yes", "on"):
            return DEFAULT_SMOOTH
        if text in ("", "false", "no", "off", "none"):
            return None
        try:
            value = float(text)
        except ValueError:
            value = None
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) \
            and np.isfinite(value) and value > 0:
        return float(value)
    raise InvalidParameterError(
        f"smooth must be True or a tolerance > 0 in local spacings (1 = one spacing), got "
        f"{value!r}"
    )


class FlatRings:
    """Rings as one coordinate array: ring of each vertex, steps along rings.

    Parameters
    ----------
    xy : (k, 2) float array
        Vertices of all rings, ring after ring (open rings).
    ring_len, ring_part : (r,) int arrays
        Vertices and part of each ring.
    ring_hole : (r,) bool array
        Whether each ring is a hole (the region is on the left of every ring).
    """

    def __init__(self, xy, ring_len, ring_part, ring_hole):
        self.xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        self.ring_len = np.asarray(ring_len, dtype=np.int64)
        self.ring_part = np.asarray(ring_part, dtype=np.int64)
        self.ring_hole = np.asarray(ring_hole, dtype=bool)
        self.ring_start = np.concatenate([[0], np.cumsum(self.ring_len)[:-1]]).astype(np.int64)
        self.ring_id = np.repeat(np.arange(len(self.ring_len)), self.ring_len)
        self.pos = np.arange(len(self.xy)) - self.ring_start[self.ring_id]

    @classmethod
    def from_rings(cls, rings, coords):
        """From per-part ``[shell, hole, ...]`` index arrays into ``coords``."""
        flat = [r for part in rings for r in part]
        if not flat:
            return cls(np.zeros((0, 2)), [], [], [])
        xy = np.asarray(coords, dtype=float)[np.concatenate(flat)]
        part = np.repeat(np.arange(len(rings)), [len(p) for p in rings])
        hole = np.concatenate([[False] + [True] * (len(p) - 1) for p in rings])
        return cls(xy, [len(r) for r in flat], part, hole)

    def like(self, xy):
        """The same rings with other coordinates."""
        return FlatRings(xy, self.ring_len, self.ring_part, self.ring_hole)

    def shift(self, k):
        """Index of the vertex ``k`` steps on along each vertex's ring."""
        return self.ring_start[self.ring_id] + (self.pos + k) % self.ring_len[self.ring_id]

    def window_mean(self, values, w):
        """Mean of ``values`` over each vertex's ``2w + 1`` ring neighbours."""
        out = np.zeros(len(values))
        cnt = np.zeros(len(values))
        ln = self.ring_len[self.ring_id]
        for k in range(-w, w + 1):  # 2w + 1 vectorised passes
            ok = 2 * abs(k) < ln
            out += np.where(ok, values[self.shift(k)], 0.0)
            cnt += ok
        return out / cnt

    def edge_length(self, xy=None):
        """Length of each edge ``i -> next(i)``."""
        xy = self.xy if xy is None else xy
        return np.hypot(*(xy[self.shift(1)] - xy).T)

    def signed_area(self, xy=None):
        """Signed area of each ring (shells positive, holes negative)."""
        xy = self.xy if xy is None else xy
        nxt = self.shift(1)
        cross = xy[:, 0] * xy[nxt, 1] - xy[nxt, 0] * xy[:, 1]
        return 0.5 * np.bincount(self.ring_id, weights=cross, minlength=len(self.ring_len))

    def to_parts(self, xy=None):
        """Per part ``[shell, hole, ...]`` as (k, 2) coordinate arrays."""
        xy = self.xy if xy is None else xy
        n_parts = int(self.ring_part.max()) + 1 if len(self.ring_part) else 0
        out = [[] for _ in range(n_parts)]
        for s, ln, p in zip(self.ring_start, self.ring_len, self.ring_part):
            out[p].append(xy[s:s + ln])
        return out


# ---------------------------------------------------------------------------
# numpy segment tests


def _orient(a, b, c):
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def _in_box(a, b, p):
    return ((np.minimum(a[:, 0], b[:, 0]) <= p[:, 0]) & (p[:, 0] <= np.maximum(a[:, 0], b[:, 0]))
            & (np.minimum(a[:, 1], b[:, 1]) <= p[:, 1])
            & (p[:, 1] <= np.maximum(a[:, 1], b[:, 1])))


def _box_pairs(a, b):
    """Pairs ``(i, j)``, ``i < j``, of segments whose bounding boxes share a grid cell."""
    n = len(a)
    if n < 2:
        return np.zeros((0, 2), dtype=np.int64)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    ext = (hi - lo).max(axis=1)
    span = float((hi.max(axis=0) - lo.min(axis=0)).max())
    # Cells about one typical segment wide; a long segment fills a few more
    # (at most 64 along its length).
    cell = max(float(np.median(ext)), float(ext.max()) / 64.0, span * 1e-9, _EPS)
    origin = lo.min(axis=0)
    c0 = np.floor((lo - origin) / cell).astype(np.int64)
    c1 = np.floor((hi - origin) / cell).astype(np.int64)
    nx, ny = c1[:, 0] - c0[:, 0] + 1, c1[:, 1] - c0[:, 1] + 1
    cnt = nx * ny
    seg = np.repeat(np.arange(n), cnt)
    k = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    key = (c0[seg, 0] + k % nx[seg]) * (int(c1[:, 1].max()) + 2) + (c0[seg, 1] + k // nx[seg])
    order = np.lexsort((seg, key))
    key, seg = key[order], seg[order]
    pairs = []
    step = 1
    while step < len(key):  # one vectorised pass per rank within a cell
        same = key[step:] == key[:-step]
        if not same.any():
            break
        pairs.append(np.column_stack([seg[:-step][same], seg[step:][same]]))
        step += 1
    if not pairs:
        return np.zeros((0, 2), dtype=np.int64)
    p = np.sort(np.concatenate(pairs), axis=1)
    return np.unique(p[p[:, 0] != p[:, 1]], axis=0)


def crossing_segments(rings, xy=None):
    """(k,) bool: edge ``i -> next(i)`` crosses, touches or overlaps another edge.

    Two edges may share an end point (consecutive edges, and the pinch
    vertices between rings the exact outline has) unless they run back
    along each other or are two edges of one ring that are not consecutive.

    Examples
    --------
    >>> import numpy as np
    >>> bow = FlatRings([[0, 0], [1, 1], [1, 0], [0, 1]], [4], [0], [False])
    >>> crossing_segments(bow).tolist()
    [True, False, True, False]
    """
    xy = rings.xy if xy is None else xy
    a, b = xy, xy[rings.shift(1)]
    bad = np.zeros(len(xy), dtype=bool)
    p = _box_pairs(a, b)
    if not len(p):
        return bad
    i, j = p[:, 0], p[:, 1]
    A, B, C, D = a[i], b[i], a[j], b[j]
    o1, o2, o3, o4 = _orient(A, B, C), _orient(A, B, D), _orient(C, D, A), _orient(C, D, B)
    ac, ad, bc, bd = ((A == C).all(1), (A == D).all(1), (B == C).all(1), (B == D).all(1))
    shared = ac | ad | bc | bd
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    touch = (((o1 == 0) & _in_box(A, B, C)) | ((o2 == 0) & _in_box(A, B, D))
             | ((o3 == 0) & _in_box(C, D, A)) | ((o4 == 0) & _in_box(C, D, B)))
    # Sharing an end point: wrong only when the other ends run the same way.
    u = np.where((ac | ad)[:, None], B - A, A - B)
    from_c = (ac | bc)[:, None]
    v = np.where(from_c, D, C) - np.where(from_c, C, D)
    back = (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0] == 0) & ((u * v).sum(1) > 0)
    # A ring through one point twice is not simple (two rings may touch).
    nxt = rings.shift(1)
    twice = (rings.ring_id[i] == rings.ring_id[j]) & (nxt[i] != j) & (nxt[j] != i)
    wrong = np.where(shared, back | twice, proper | touch) | (ac & bd) | (ad & bc)
    bad[i[wrong]] = True
    bad[j[wrong]] = True
    # Rings through one point must not cross there: the two edges of one
    # ring at a shared vertex lie on one side of the other ring's two edges.
    _, inv, cnt = np.unique(xy, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    shared_v = np.flatnonzero(cnt[inv] > 1)
    if len(shared_v):
        order = shared_v[np.argsort(inv[shared_v], kind="stable")]
        g = inv[order]
        pairs = []
        step = 1
        while step < len(order):
            same = g[step:] == g[:-step]
            if not same.any():
                break
            pairs.append(np.column_stack([order[:-step][same], order[step:][same]]))
            step += 1
        if pairs:
            p = np.concatenate(pairs)
            u, v = p[:, 0], p[:, 1]
            prv = rings.shift(-1)
            ang = lambda k, w: np.arctan2(xy[w, 1] - xy[k, 1], xy[w, 0] - xy[k, 0])  # noqa: E731
            tau = 2 * np.pi

            def inside(k, w):  # ray k -> w strictly inside the region wedge of k's ring
                s0 = ang(k, nxt[k])
                span = (ang(k, prv[k]) - s0) % tau
                off = (ang(k, w) - s0) % tau
                return (off > 0) & (off < span)

            cross = ((inside(u, nxt[v]) != inside(u, prv[v]))
                     | (inside(v, nxt[u]) != inside(v, prv[u])))
            for k in (u[cross], v[cross]):
                bad[k] = True
                bad[prv[k]] = True
    return bad


def _ring_boxes(rings, xy):
    st = rings.ring_start
    lo = np.column_stack([np.minimum.reduceat(xy[:, k], st) for k in (0, 1)])
    hi = np.column_stack([np.maximum.reduceat(xy[:, k], st) for k in (0, 1)])
    return lo, hi


def _ring_in_ring(rings, xy, outer, inner):
    """Whether ring ``inner[p]`` lies inside ring ``outer[p]`` (rings that do not cross).

    Tested at the middle of the inner ring's first edge: a vertex may be a
    pinch on the outer ring, the middle of an edge is not.
    """
    q = 0.5 * (xy[rings.ring_start[inner]] + xy[rings.shift(1)[rings.ring_start[inner]]])
    ln = rings.ring_len[outer]
    pair = np.repeat(np.arange(len(outer)), ln)
    e = np.repeat(rings.ring_start[outer], ln) + (np.arange(int(ln.sum()))
                                                  - np.repeat(np.cumsum(ln) - ln, ln))
    a, b = xy[e], xy[rings.shift(1)[e]]
    py, px = q[pair, 1], q[pair, 0]
    straddle = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    hits = np.bincount(pair, weights=straddle & (px < xc), minlength=len(outer))
    return (hits.astype(np.int64) % 2) == 1


def nesting_changed(before, xy0, after, xy1):
    """(r,) bool: rings whose inside/outside relation to another part's ring changed.

    ``before`` and ``after`` hold the same rings (maybe with other vertex
    counts), neither with crossing edges, so one point per ring settles
    whether a ring lies inside another.  Only rings whose boxes overlap are
    compared.
    """
    n = len(before.ring_len)
    bad = np.zeros(n, dtype=bool)
    if n < 2:
        return bad
    lo0, hi0 = _ring_boxes(before, xy0)
    lo1, hi1 = _ring_boxes(after, xy1)
    p = _box_pairs(np.minimum(lo0, lo1), np.maximum(hi0, hi1))
    p = p[before.ring_part[p[:, 0]] != before.ring_part[p[:, 1]]]
    if not len(p):
        return bad
    outer = np.concatenate([p[:, 0], p[:, 1]])
    inner = np.concatenate([p[:, 1], p[:, 0]])
    changed = (_ring_in_ring(before, xy0, outer, inner)
               != _ring_in_ring(after, xy1, outer, inner))
    bad[outer[changed]] = True
    bad[inner[changed]] = True
    return bad


# ---------------------------------------------------------------------------
# local spacing, gaps, offsets


def local_spacing(rings, face_area, w=3):
    """Area per boundary vertex and mean boundary edge length around each vertex.

    Parameters
    ----------
    rings : FlatRings
        The exact rings.
    face_area : (k,) float array
        Mean area of the kept faces at each ring vertex.
    w : int
        Half-width of the moving window along the ring, in vertices.

    Returns
    -------
    area, edge : (k,) float arrays
        ``area`` estimates ``1 / (2 lambda)`` (lambda the local density:
        a Delaunay triangulation has two triangles per point), ``edge`` the
        mean boundary edge length; the local spacing is
        ``sqrt(2 * area)``.
    """
    seg = rings.edge_length()
    edge = 0.5 * (seg + seg[rings.shift(-1)])
    return rings.window_mean(face_area, w), rings.window_mean(edge, w)


def gap(rings, k=_GAP_NEIGHBOURS):
    """Distance from each vertex to the nearest boundary vertex across empty space.

    A vertex of another ring is across; so is one of the same ring whose way
    along the ring is more than twice the straight distance (the two sides
    of a bay, a thin hole or a sharp concave corner).
    """
    xy = rings.xy
    n = len(xy)
    if n < 2:
        return np.full(n, np.inf)
    kk = min(k + 1, n)
    dist, j = cKDTree(xy).query(xy, k=kk)
    dist, j = dist[:, 1:], j[:, 1:]
    seg = rings.edge_length()
    cum = np.cumsum(seg) - seg
    ring_arc = np.bincount(rings.ring_id, weights=seg, minlength=len(rings.ring_len))
    i = np.arange(n)[:, None]
    along = np.abs(cum[j] - cum[i])
    along = np.minimum(along, ring_arc[rings.ring_id][:, None] - along)
    across = (rings.ring_id[j] != rings.ring_id[i]) | (along > 2.0 * dist * (1 + 1e-9))
    g = np.where(across, dist, np.inf).min(axis=1)
    if kk < n:  # nothing across among the k nearest: the gap is at least the k-th
        g = np.minimum(g, np.where(np.isinf(g), dist[:, -1], np.inf))
    return g


def offset(rings, d_vertex):
    """Mitred outward offset of every ring: new vertex coordinates.

    Edge ``i -> next(i)`` moves out by ``min(d[i], d[next(i)])`` (parallel);
    each vertex goes to the crossing of its two moved edges, at most
    :data:`MITRE_LIMIT` times the offset away (along the bisector beyond).
    A vertex with an edge that does not move stays put.
    """
    xy = rings.xy
    nxt, prv = rings.shift(1), rings.shift(-1)
    d_edge = np.minimum(d_vertex, d_vertex[nxt])
    t = xy[nxt] - xy
    t = t / np.maximum(np.hypot(t[:, 0], t[:, 1]), _EPS)[:, None]
    nrm = np.column_stack([t[:, 1], -t[:, 0]])  # right of travel: outward
    na, nb, da, db = nrm[prv], nrm, d_edge[prv], d_edge
    det = na[:, 0] * nb[:, 1] - na[:, 1] * nb[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.column_stack([(da * nb[:, 1] - db * na[:, 1]) / det,
                                 (na[:, 0] * db - nb[:, 0] * da) / det])
    dmax = np.maximum(da, db)
    size = np.hypot(delta[:, 0], delta[:, 1])
    bis = na + nb
    blen = np.hypot(bis[:, 0], bis[:, 1])
    # Bisector, or straight on at a hairpin (the two edges run back).
    bdir = np.where((blen > 0.1)[:, None], bis / np.maximum(blen, _EPS)[:, None], t[prv])
    sharp = ~np.isfinite(size) | (size > MITRE_LIMIT * dmax) | (np.abs(det) < 1e-9)
    # Straight on (parallel edges): the mean offset along the common normal;
    # otherwise as far along the bisector as the mitre limit lets it.
    straight = (np.abs(det) < 1e-9) & (blen > 0.1)
    reach = np.where(np.isfinite(size) & ~straight, np.minimum(size, MITRE_LIMIT * dmax),
                     np.where(straight, np.minimum((da + db) / np.maximum(blen, _EPS),
                                                   MITRE_LIMIT * dmax), MITRE_LIMIT * dmax))
    delta = np.where(sharp[:, None], bdir * reach[:, None], delta)
    # A vertex on an edge that does not move stays exactly where it is (a
    # pinch and its neighbours: the point stays covered, not up to rounding).
    delta[np.minimum(da, db) == 0] = 0.0
    return xy + delta


def grow_rings(rings, d, *, rounds=8):
    """Rings pushed outward by ``d`` per vertex, capped by the gaps, always valid.

    Returns
    -------
    xy : (k, 2) float array
        New vertex coordinates (vertex ``i`` is the grown vertex ``i``).
    d : (k,) float array
        The offsets used (capped, halved where a crossing had to be undone).
    """
    d = np.minimum(np.asarray(d, dtype=float), GAP_CAP * gap(rings))
    d = np.where(np.isfinite(d) & (d > 0), d, 0.0)
    sign0 = np.sign(rings.signed_area())
    fix = np.zeros(len(d), dtype=bool)
    for _ in range(rounds):
        xy = offset(rings, d)
        bad = crossing_segments(rings, xy)
        flipped = np.sign(rings.signed_area(xy)) != sign0
        if not bad.any():
            flipped |= nesting_changed(rings, rings.xy, rings, xy)
        if not bad.any() and not flipped.any():
            return xy, d
        # Halve the offset around each crossing edge (both ends, one more each side).
        fix = bad | bad[rings.shift(-1)] | flipped[rings.ring_id]
        fix |= fix[rings.shift(1)] | fix[rings.shift(-1)]
        d = np.where(fix, 0.5 * d, d)
    d = np.where(fix, 0.0, d)
    while True:  # whole rings back to exact until no crossing is left
        xy = offset(rings, d)
        bad = crossing_segments(rings, xy)
        flipped = np.sign(rings.signed_area(xy)) != sign0
        ring_bad = np.zeros(len(rings.ring_len), dtype=bool)
        ring_bad[rings.ring_id[bad]] = True
        ring_bad |= flipped
        if not ring_bad.any():
            ring_bad = nesting_changed(rings, rings.xy, rings, xy)
        undo = ring_bad[rings.ring_id] & (d > 0)
        if not undo.any():
            return xy, d
        d = np.where(undo, 0.0, d)


# ---------------------------------------------------------------------------
# smoothing


def _gauss_along(rings, xy, sigma, step, kmax=24):
    """Gaussian filter of ring coordinates along each ring, width ``sigma`` per vertex."""
    if not np.any(sigma > 0):
        return xy.copy()
    k_all = int(min(kmax, np.ceil(3.0 * np.max(sigma / np.maximum(step, _EPS)))))
    ln = rings.ring_len[rings.ring_id]
    acc = np.zeros_like(xy)
    wsum = np.zeros(len(xy))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(-k_all, k_all + 1):  # one vectorised pass per shift
            z = np.where(sigma > 0, k * step / np.maximum(sigma, _EPS), np.where(k, np.inf, 0.0))
            w = np.exp(-0.5 * z * z) * (2 * abs(k) < ln)
            acc += w[:, None] * xy[rings.shift(k)]
            wsum += w
    return acc / wsum[:, None]


def _decimate(rings, forced, budget, f_min=0.25):
    """(k,) bool: vertices a smoothed ring keeps, at most ``budget`` in all where possible.

    Every ``forced`` vertex (pinches, stretches kept as they were), all of a
    ring of 3 or fewer, at least 3 of any other, and about evenly spaced
    vertices in between: the same share ``f`` of every ring, the largest
    ``f <= 1/2`` whose total fits the budget (tiny holes need 3 of their 4
    vertices, so the larger rings give up more), not below ``f_min``.
    """
    n_rings = len(rings.ring_len)
    ln = rings.ring_len
    lnv = ln[rings.ring_id]
    # Spacing starts at each ring's first forced vertex (one pinch costs nothing).
    fpos = np.where(forced, rings.pos, lnv)
    first = np.minimum.reduceat(fpos, rings.ring_start) % np.maximum(ln, 1)
    q = (rings.pos - first[rings.ring_id]) % lnv

    def pick(f):
        n_new = np.clip(np.floor(ln * f), np.minimum(3, ln), ln).astype(np.int64)[rings.ring_id]
        i = -((-q * n_new) // lnv)  # first even slot at or after q
        return forced | ((i < n_new) & ((i * lnv) // n_new == q))

    lo, hi = f_min, 0.5
    if np.count_nonzero(pick(hi)) <= budget:
        return pick(hi)
    for _ in range(20):  # bisection on the shared share (cheap numpy passes)
        mid = 0.5 * (lo + hi)
        if np.count_nonzero(pick(mid)) <= budget:
            lo = mid
        else:
            hi = mid
    return pick(lo) if n_rings else forced


def _vertex_normals(rings, xy):
    t1 = xy - xy[rings.shift(-1)]
    t2 = xy[rings.shift(1)] - xy
    t1 = t1 / np.maximum(np.hypot(*t1.T), _EPS)[:, None]
    t2 = t2 / np.maximum(np.hypot(*t2.T), _EPS)[:, None]
    n = np.column_stack([t1[:, 1] + t2[:, 1], -(t1[:, 0] + t2[:, 0])])
    ln = np.hypot(*n.T)
    return np.where((ln > 1e-6)[:, None], n / np.maximum(ln, _EPS)[:, None],
                    np.column_stack([t2[:, 1], -t2[:, 0]]))


def _signed_depth(rings, xy, pts, pts_part, home=None, k=6, w=3):
    """Signed distance of each point to its own part's boundary (> 0 inside), edge nearest.

    For each of the point's ``k`` nearest vertices that belong to its part,
    the ``2w`` edges around it are looked at; the nearest of them all tells
    inside from outside.  A point with none of its part's vertices among
    them is deep inside (``inf``).
    ``home`` (vertex index or -1) adds one candidate per point: the vertex
    a ring point became, found even where other parts' vertices crowd it.
    """
    n = len(pts)
    if n == 0:
        return np.zeros(0), np.zeros(0, dtype=np.int64)
    kk = min(k, len(xy))
    _, nv = cKDTree(xy).query(pts, k=kk)
    nv = nv.reshape(n, kk)
    if home is not None:
        nv = np.column_stack([nv, np.maximum(home, 0)])
    own = rings.ring_part[rings.ring_id[nv]] == pts_part[:, None]
    if home is not None:
        own[:, -1] &= home >= 0
    nxt = rings.shift(1)
    depth = np.full(n, np.inf)
    best_edge = np.zeros(n, dtype=np.int64)
    steps = np.arange(-w, w)
    for lo in range(0, n, _DEPTH_CHUNK):  # all candidate edges of a chunk at once
        sl = slice(lo, lo + _DEPTH_CHUNK)
        cand = nv[sl]
        rid = rings.ring_id[cand]
        ln = rings.ring_len[rid][:, :, None]
        e = (rings.ring_start[rid][:, :, None]
             + (rings.pos[cand][:, :, None] + steps) % ln).reshape(len(cand), -1)
        ok = np.repeat(own[sl], 2 * w, axis=1)
        a = xy[e]
        ab = xy[nxt[e]] - a
        ap = pts[sl, None, :] - a
        ab2 = np.maximum((ab * ab).sum(-1), _EPS)
        t = np.clip((ap * ab).sum(-1) / ab2, 0.0, 1.0)
        off = ap - t[..., None] * ab
        dist = np.where(ok, np.hypot(off[..., 0], off[..., 1]), np.inf)
        side = (ab[..., 0] * ap[..., 1] - ab[..., 1] * ap[..., 0]) / np.sqrt(ab2)
        # The nearest edge decides; at a corner both edges are equally near,
        # and the one the point is farther off the line of decides (the
        # pseudo-normal rule).
        best = dist.min(axis=1)
        tie = ok & (dist <= best[:, None] * (1 + 1e-12))
        pick = np.where(tie, np.abs(side), -1.0).argmax(axis=1)
        rows = np.arange(len(cand))
        found = np.isfinite(best)  # no vertex of its part among them: deep inside
        depth[sl] = np.where(found, np.where(side[rows, pick] >= 0, best, -best), np.inf)
        best_edge[sl] = np.where(found, e[rows, pick], 0)
    return depth, best_edge


def smooth_rings(rings, xy, sigma, step, margin, pts, pts_part, pts_home=None, *, rounds=8):
    """Smoothed rings with at most half the vertices, covering ``pts``, always valid.

    Parameters
    ----------
    rings : FlatRings
        The rings being smoothed (exact or grown), coordinates ``xy``.
    xy : (k, 2) float array
        Their vertices.
    sigma, step, margin : (k,) float arrays
        Gaussian width, mean edge length and cover margin at each vertex.
    pts : (m, 2) float array
        Points that must stay covered, each by its part ``pts_part``.
    pts_home : (m,) int array, optional
        Vertex of ``rings`` each point is (-1 for none).

    Returns
    -------
    FlatRings
        The smoothed rings (a ring that could not be smoothed validly keeps
        ``xy`` as it was).
    n_kept : int
        Rings with a stretch left as it was (smoothing it broke validity).
    """
    n_rings = len(rings.ring_len)
    sign0 = np.sign(rings.signed_area(xy))
    # Pinch vertices (one position on two rings) stay where they are and are
    # kept: moving one copy would make the two rings cross.
    _, inv, cnt = np.unique(xy, axis=0, return_inverse=True, return_counts=True)
    pinned = cnt[inv.ravel()] > 1
    # Only points near a boundary can be uncovered by moving it.
    if len(pts) and len(xy):
        dist, j = cKDTree(rings.xy).query(pts)
        moved = np.hypot(*(xy - rings.xy).T)
        near = dist < 3.0 * (sigma[j] + step[j]) + margin[j] + moved[j]
        if pts_home is not None:
            near |= pts_home >= 0
        pts, pts_part = pts[near], pts_part[near]
        pts_home = None if pts_home is None else pts_home[near]
    budget = len(xy) // 2
    # Where a smoothed stretch goes wrong, smooth it less; after three
    # halvings keep that stretch as it was (all its vertices).
    factor = np.ones(len(xy))
    whole = np.zeros(len(xy), dtype=bool)
    for _attempt in range(10):
        sm = _gauss_along(rings, xy, np.where(pinned | whole, 0.0, sigma * factor), step)
        idx = np.flatnonzero(_decimate(rings, pinned | whole, budget))
        out = FlatRings(np.where(whole[idx][:, None], xy[idx], sm[idx]),
                        np.bincount(rings.ring_id[idx], minlength=n_rings),
                        rings.ring_part, rings.ring_hole)
        cur, mg = out.xy, margin[idx]
        movable = ~(pinned[idx] | whole[idx])
        home = None
        if pts_home is not None:  # a ring point's vertex: the last kept one before it
            # (before a ring's first kept vertex: its last one, round the ring).
            hv = np.maximum(pts_home, 0)
            h = np.searchsorted(idx, hv, side="right") - 1
            ring = rings.ring_id[hv]
            end = rings.ring_start[ring] + rings.ring_len[ring] - 1
            wrap = (h < 0) | (rings.ring_id[idx[np.maximum(h, 0)]] != ring)
            h = np.where(wrap, np.searchsorted(idx, end, side="right") - 1, h)
            home = np.where(pts_home >= 0, h, -1)
        # Push out where a covered point is too near.  Pushes only grow the
        # region, so a point once deep enough stays so: later rounds look at
        # the points still too near only (the full test below checks all).
        active = np.arange(len(pts))
        for _ in range(rounds):
            depth, edge = _signed_depth(out, cur, pts[active], pts_part[active],
                                        None if home is None else home[active])
            # Too near, on an edge with an end that may move (a pinch or a kept
            # stretch does not: pushing again would not help).
            short = (depth < mg[edge]) & (movable[edge] | movable[out.shift(1)[edge]])
            if not short.any():
                break
            need = mg[edge[short]] - depth[short]
            push = np.zeros(len(cur))
            np.maximum.at(push, edge[short], need)
            np.maximum.at(push, out.shift(1)[edge[short]], need)
            cur = cur + (push * movable)[:, None] * _vertex_normals(out, cur)
            active = active[short]
        bad_edge = crossing_segments(out, cur)
        depth, edge = _signed_depth(out, cur, pts, pts_part, home)
        bad_edge[edge[depth < 0]] = True
        # A stretch kept as it was is its input, right by itself (and the
        # local depth test can misjudge a point far from a smoothed ring).
        as_input = whole[idx] & (rings.shift(1)[idx] == idx[out.shift(1)])
        bad_edge &= ~as_input
        if home is not None:
            # A ring point left outside next to a kept stretch: the smoothed
            # edge at its own vertex (a thin spike cut off) is the culprit.
            lost = (depth < 0) & (home >= 0)
            bad_edge[home[lost]] |= ~as_input[home[lost]]
        ring_bad = np.sign(out.signed_area(cur)) != sign0
        if not bad_edge.any() and not ring_bad.any():
            ring_bad = nesting_changed(rings, xy, out, cur)
            if not ring_bad.any():
                return out.like(cur), int(np.count_nonzero(
                    np.bincount(rings.ring_id[whole], minlength=n_rings)))
        # Input vertices behind each bad edge (its two ends), a few more each
        # side, and every vertex of a ring that flipped or changed nesting.
        mark = np.zeros(len(xy), dtype=bool)
        e = np.flatnonzero(bad_edge)
        mark[idx[e]] = True
        mark[idx[out.shift(1)[e]]] = True
        for _ in range(4):
            mark |= mark[rings.shift(1)] | mark[rings.shift(-1)]
        mark |= ring_bad[rings.ring_id]
        mark &= ~whole
        if not mark.any():  # only stretches already kept: keep the rings whole
            whole |= np.isin(rings.ring_id, out.ring_id[e]) | ring_bad[rings.ring_id]
            continue
        whole |= mark & (factor < 0.2)
        factor = np.where(mark, 0.5 * factor, factor)
    return rings.like(xy), n_rings


# ---------------------------------------------------------------------------
# the whole step


class CartographicOutline:
    """A grown and/or smoothed outline: rings as coordinates, geometry, facts.

    Attributes
    ----------
    parts : list of lists of (k, 2) float arrays
        Per part ``[shell, hole, ...]`` (open rings, same order as the
        reconstruction's parts).
    rings : list of lists of int arrays
        The same as indices into :attr:`coords` (the form the exact
        outline's rings have, for code that takes rings plus coordinates).
    coords : (k, 2) float array
        All ring vertices.
    info : dict
        ``offset`` (mean offset used), ``spacing`` (mean local spacing),
        ``n_capped`` (vertices whose offset a gap capped), ``n_kept``
        (rings smoothing had to leave unsmoothed to stay valid).
    """

    def __init__(self, parts, info):
        self.parts = parts
        self.info = info
        flat = [r for part in parts for r in part]
        self.coords = np.concatenate(flat) if flat else np.zeros((0, 2))
        ends = np.cumsum([len(r) for r in flat]).tolist()
        it = iter(zip([0] + ends[:-1], ends))
        self.rings = [[np.arange(*next(it)) for _ in part] for part in parts]
        self._geometry = None

    @property
    def n_vertices(self):
        """Vertices over all rings."""
        return len(self.coords)

    @property
    def geometry(self):
        """The outline as a shapely MultiPolygon (shapely imported here only)."""
        if self._geometry is None:
            from .geometry import rings_to_multipolygon

            self._geometry = rings_to_multipolygon(self.rings, self.coords)
        return self._geometry


def face_area_at_vertices(points, triangles, n):
    """Mean area of the faces at each of ``n`` points (0 where none)."""
    t = np.asarray(points, dtype=float)[triangles]
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    s = np.bincount(triangles.ravel(), weights=np.repeat(area, 3), minlength=n)
    c = np.bincount(triangles.ravel(), minlength=n)
    return s / np.maximum(c, 1)


def cartographic_rings(rings, points, triangles, labels, *, grow=None, smooth=None):
    """Grown and/or smoothed rings of an exact outline.

    Parameters
    ----------
    rings : list of lists of int arrays
        Per part ``[shell, hole, ...]``, indices into ``points`` (as
        :attr:`Reconstruction.rings`).
    points : (n, 2) float array
        Planar (working-frame) coordinates.
    triangles : (m, 3) int array
        The kept faces (indices into ``points``).
    labels : (n,) int array
        Part covering each point, -1 for none.
    grow : bool, float or str, optional
        See :func:`parse_grow`.
    smooth : bool or float, optional
        See :func:`parse_smooth`.

    Returns
    -------
    parts : list of lists of (k, 2) float arrays
        Per part ``[shell, hole, ...]`` coordinates (open rings).
    info : dict
        ``offset`` (mean offset used), ``spacing`` (mean local spacing),
        ``n_capped`` (vertices whose offset the gaps capped),
        ``n_kept`` (rings smoothing had to leave as they were).

    Examples
    --------
    >>> import numpy as np
    >>> from soid_geo.core import Diagram
    >>> g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float)
    >>> r = Diagram(g).reconstruct(1.0)
    >>> parts, info = cartographic_rings(r.rings, g, r.kept_triangles, r.labels, grow=True)
    >>> round(info["offset"], 3)   # half a unit cell: 81 + 4 * 9 * 0.5 + corners
    0.5
    """
    how = parse_grow(grow)
    tol = parse_smooth(smooth)
    points = np.asarray(points, dtype=float)
    fr = FlatRings.from_rings(rings, points)
    info = {"offset": 0.0, "spacing": float("nan"), "n_capped": 0, "n_kept": 0}
    if len(fr.xy) == 0:
        return fr.to_parts(), info
    verts = np.concatenate([r for part in rings for r in part])
    area, edge = local_spacing(fr, face_area_at_vertices(points, triangles, len(points))[verts])
    spacing = np.sqrt(2.0 * area)
    info["spacing"] = float(spacing.mean())
    xy = fr.xy
    if how is not None:
        kind, amount = how
        if kind == "auto":
            want = amount * area / np.maximum(edge, _EPS)
        elif kind == "spacing":
            want = amount * spacing
        else:
            want = np.full(len(xy), amount)
        xy, used = grow_rings(fr, want)
        info["offset"] = float(used.mean())
        info["n_capped"] = int(np.count_nonzero(used < want * (1 - 1e-9)))
    out = fr.like(xy)
    if tol is not None:
        cov = np.flatnonzero(labels >= 0)
        # Each ring point's vertex on a ring of its own part (a pinch point
        # is on two parts' rings).
        home = np.full(len(points), -1, dtype=np.int64)
        mine = fr.ring_part[fr.ring_id] == labels[verts]
        home[verts[mine]] = np.flatnonzero(mine)
        out, n_kept = smooth_rings(fr, xy, tol * spacing, edge, COVER_MARGIN * spacing,
                                   points[cov], labels[cov], home[cov])
        info["n_kept"] = n_kept
    return out.to_parts(), info
