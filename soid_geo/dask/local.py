"""One spatial partition: its halo, its triangulation, certificates and owned stars.

A partition *owns* the points dask put in it (their *home*).  It triangulates
its owned points together with a *halo*: every point of the layer lying in
its *region*, the fine grid cells of its owned points grown by ``h`` cells.
Each face of that local triangulation incident to an owned vertex is then
*certified* to be a face of the global Delaunay triangulation, or the
partition asks the other partitions for the points that would change it
(*queries*), adds them and triangulates again (*repair*).  The rules, all
proved in ``docs/scale.md``:

* a local face whose closed circumdisk meets no occupied cell outside the
  region (the broadcast :class:`~soid_geo.dask.grid.Occupancy`) is a global
  face; otherwise its disk is asked for (points of the layer outside the
  region inside it): none means it is a global face, some are added;
* a local hull edge is a global hull edge when no vertex of the global
  convex hull outside the local set lies strictly beyond it; otherwise the
  point beyond it that a circle through its ends meets first is asked for;
* a point's nearest-neighbour radius is the local one when the closed disk
  of that radius meets no occupied cell outside the region; otherwise the
  nearest point outside the region within it is asked for;
* an owned vertex whose faces and hull edges are all certified has its whole
  global star: certified faces around it form a closed fan (or a fan between
  its two global hull edges), and global faces do not overlap.

When every owned vertex is resolved, :func:`make_patch` keeps the faces
incident to owned vertices with their thresholds: a :class:`Patch`.  A face
is *owned* by the home of its vertex of smallest global id; an undirected
edge by the home of its end of smallest id; both are counted there only.
"""

import itertools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..core.arrays import column_bounds
from ..core.boundary import points_in_ring
from ..core.complex import distance
from ..core.triangulation import triangulate
from .grid import Region, cell_index
from .ties import canonical_ties, incircle_sign

__all__ = ["Grid", "Patch", "local_phase", "repair", "make_patch", "select_halo",
           "answer_queries", "PointIndex", "part_summary", "part_cells", "make_region",
           "patch_boundary", "patch_critical", "patch_uncovered_in", "patch_part_counts",
           "patch_area_buckets", "patch_areas_in"]

# Relative inflation of every disk tested against the grid or asked for, so
# rounding in a circumcentre never turns a met cell into a missed one.
_INFLATE = 1e-9
# Points an answering partition returns per disk or half-plane query (the
# deepest first); more come in the next round if needed.
_ANSWERS = 16
# A disk some points break comes back with the answering partition's points
# within this many cells beyond it (at most _CONTEXT_POINTS of them, nearest
# first): the asker's new faces there are then proved, not asked about again.
_CONTEXT = 2.0
_CONTEXT_POINTS = 256
# Nearest points per disk from which an answer scans all of its points instead
# (:func:`_scan_disks`).
_SCAN = 4096
_NEXT = np.array([1, 2, 0])


@dataclass(frozen=True)
class Grid:
    """The global frame every task shares.

    Attributes
    ----------
    offset : (float, float)
        Subtracted from working coordinates before anything else: the
        single-machine Diagram's centring (bounding-box midpoint), so every
        length and threshold is computed from the same floats everywhere.
    origin : (float, float)
        Lower-left corner of fine cell (0, 0), in offset coordinates.
    size : float
        Side of a fine cell.
    nx, ny : int
        Fine cells along x and y.
    norm : float
        The core's unit: triangulations see offset coordinates divided by it
        (the largest absolute offset coordinate of the points triangulated).
    rounding : float
        The core's rounding scale relative to ``norm`` (flat-face bound).
    dup_unit : float
        The core's near-duplicate grid: points whose offset coordinates round
        to the same multiple of it are one point.
    """

    offset: tuple
    origin: tuple
    size: float
    nx: int
    ny: int
    norm: float = 1.0
    rounding: float = 1.0
    dup_unit: float = 0.0

    def xy(self, frame):
        """Offset coordinates ``(n, 2)`` of a points frame (columns wx, wy)."""
        return np.column_stack([frame["wx"].to_numpy() - self.offset[0],
                                frame["wy"].to_numpy() - self.offset[1]])

    def cells(self, xy):
        """Fine cell indices of offset coordinates."""
        ix, iy = cell_index(xy, self.origin, self.size)
        return np.clip(ix, 0, self.nx - 1), np.clip(iy, 0, self.ny - 1)


# ---------------------------------------------------------------------------
# small tasks on the points


def part_summary(frame, grid_offset, sample=512, seed=0):
    """Bounding box, a nearest-neighbour spacing sample and the convex hull of a partition.

    The spacing sample is measured inside runs of consecutive points (the
    partition is in Hilbert order, so a run is a compact patch of the plane):
    a kd-tree per run instead of one over the whole partition.  It only sets
    the grid's cell and the halo width, never a proof.  The hull is Qhull's
    over the points outside the octagon of the extreme points (Akl and
    Toussaint's filter: the others cannot be hull vertices).
    """
    from scipy.spatial import ConvexHull, QhullError, cKDTree

    n = len(frame)
    out = {"n": n, "bbox": None, "spacing": np.zeros(0), "hull_gid": np.zeros(0, np.int64),
           "hull_xy": np.zeros((0, 2))}
    if n == 0:
        return out
    xy = np.column_stack([frame["wx"].to_numpy() - grid_offset[0],
                          frame["wy"].to_numpy() - grid_offset[1]])
    gid = frame["gid"].to_numpy()
    lo, hi = column_bounds(xy)
    out["bbox"] = (*lo, *hi)
    if n >= 2:
        rng = np.random.default_rng(seed)
        run = min(n, 8192)
        starts = rng.integers(0, n - run + 1, size=max(1, min(8, n // run)))
        got = []
        for s0 in starts:
            block = xy[s0:s0 + run]
            pick = rng.choice(run, size=min(sample // len(starts) + 1, run), replace=False)
            d, _ = cKDTree(block).query(block[pick], k=2)
            got.append(d[:, 1])
        out["spacing"] = np.concatenate(got)  # duplicates give 0, left out later
    cand = _hull_candidates(xy)
    try:
        verts = cand[ConvexHull(xy[cand]).vertices] if len(cand) >= 3 else cand
    except QhullError:  # collinear: every point may be an extreme one
        verts = np.arange(n)
    out["hull_gid"] = gid[verts]
    out["hull_xy"] = xy[verts]
    return out


def _hull_candidates(xy):
    """Indices of the points that may be convex hull vertices (outside the extremes' octagon)."""
    n = len(xy)
    if n < 64:
        return np.arange(n)
    u, v = xy[:, 0] + xy[:, 1], xy[:, 0] - xy[:, 1]
    ext = np.unique([xy[:, 0].argmin(), v.argmin(), xy[:, 1].argmax(), u.argmax(),
                     xy[:, 0].argmax(), v.argmax(), xy[:, 1].argmin(), u.argmin()])
    # counter-clockwise order of the extremes: W, SW... by angle around their mean
    poly = xy[ext]
    c = poly.mean(axis=0)
    poly = poly[np.argsort(np.arctan2(poly[:, 1] - c[1], poly[:, 0] - c[0]))]
    if len(poly) < 3:
        return np.arange(n)
    inside = np.ones(n, dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        # strictly left of every edge: strictly inside, no hull vertex
        inside &= (b[0] - a[0]) * (xy[:, 1] - a[1]) - (b[1] - a[1]) * (xy[:, 0] - a[0]) > 0
    return np.flatnonzero(~inside)


def part_cells(frame, grid):
    """Occupied fine cells of a partition, ``(ix, iy)`` unique."""
    if len(frame) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ix, iy = grid.cells(grid.xy(frame))
    key = np.unique(ix * grid.ny + iy)
    return key // grid.ny, key % grid.ny


def make_region(cells, grid, dilate):
    """The region of a partition: its occupied cells grown by ``dilate`` cells."""

    class _Dims:
        ny = grid.ny

    return Region.from_cells(cells[0], cells[1], _Dims, dilate=dilate)


def select_halo(frame, region, grid, home):
    """The points of partition ``home`` lying in ``region`` (another partition's halo)."""
    if len(frame) == 0:
        return frame.assign(home=np.zeros(0, np.int64))
    ix, iy = grid.cells(grid.xy(frame))
    inside = region.contains(ix, iy)
    return frame[inside].assign(home=np.int64(home))


# ---------------------------------------------------------------------------
# geometry helpers


def _circumcircles(xy, tri):
    # by coordinate column (contiguous gathers; a reduction along a length-2
    # axis, np.hypot and strided views were half of the time)
    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    t0, t1, t2 = (np.ascontiguousarray(tri[:, j]) for j in range(3))
    ax, ay = x.take(t0), y.take(t0)
    bx, by = x.take(t1) - ax, y.take(t1) - ay
    cx, cy = x.take(t2) - ax, y.take(t2) - ay
    d = 2.0 * (bx * cy - by * cx)
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ux = (cy * b2 - by * c2) / d
        uy = (bx * c2 - cx * b2) / d
        rad = np.sqrt(ux * ux + uy * uy)
    ex, ey = bx - cx, by - cy
    longest = np.sqrt(np.maximum(np.maximum(b2, c2), ex * ex + ey * ey))
    # a relative margin plus the rounding of the coordinates themselves
    scale = np.maximum(np.abs(ax), np.abs(ay))
    rad = rad * (1.0 + _INFLATE) + _INFLATE * longest + 4e-16 * scale
    bad = ~np.isfinite(rad)
    rad[bad] = np.inf
    return ax + ux, ay + uy, rad


def _rows(a, idx):
    """``a[idx]`` along the first axis, by ``take``.

    Several times faster than fancy indexing on the (n, 2) and (m, 3) arrays
    here (numpy's 2-D indexing path): 0.49 s against 0.05 s for the 1.3M
    half-edges of a 220k-point triangulation.
    """
    return a.take(idx, axis=0)


def _compact(idx):
    """Index arrays as int32 where they fit: half the memory of int64.

    Kept states and patches hold several index arrays per face; at 700 bytes a
    point, memory, not time, bounded how many points a worker could take.
    """
    idx = np.asarray(idx)
    if idx.dtype != np.int32 and (len(idx) == 0 or
                                  max(-int(idx.min()), int(idx.max())) < 2**31 - 1):
        return idx.astype(np.int32)
    return idx


def _next_corner(tri):
    """End vertex of each half-edge ``3 f + k`` (corner k + 1 of face f), flat."""
    return tri.take(_NEXT, axis=1).ravel()


def _any_corner(flag, tri):
    """``flag[tri].any(axis=1)``, by corner column (a third of its time)."""
    out = flag.take(tri[:, 0])
    out |= flag.take(tri[:, 1])
    out |= flag.take(tri[:, 2])
    return out


def _first_of_each(gids):
    """Rows of the first occurrence of each face (sorted global id triple), in order."""
    g = np.sort(np.asarray(gids, dtype=np.int64), axis=1)
    order = np.lexsort((g[:, 2], g[:, 1], g[:, 0]))
    gs = g[order]
    new = np.ones(len(g), dtype=bool)
    new[1:] = (gs[1:] != gs[:-1]).any(axis=1)
    # among equal faces the first row in the input order (lexsort is stable)
    return np.sort(order[new])


def _face_keys(gids):
    """Orientation-free key of each face: its sorted global ids as one void scalar."""
    s = np.ascontiguousarray(np.sort(np.asarray(gids, dtype=np.int64), axis=1))
    return s.view(np.dtype((np.void, 24))).ravel()


def _edge_keys(a, b):
    e = np.ascontiguousarray(np.column_stack([a, b]).astype(np.int64))
    return e.view(np.dtype((np.void, 16))).ravel()


def _sorted_gid(st):
    """The local global ids, sorted (cached until points are added)."""
    if getattr(st, "_sgid", None) is None:
        st._sgid = np.sort(st.gid)
    return st._sgid


def _in_sorted(keys, table):
    if len(table) == 0 or len(keys) == 0:
        return np.zeros(len(keys), dtype=bool)
    pos = np.minimum(np.searchsorted(table, keys), len(table) - 1)
    return table[pos] == keys


# ---------------------------------------------------------------------------
# the local phase


@dataclass
class State:
    """A partition between rounds: its local points and what is proved so far.

    ``final`` holds the faces proved global around owned vertices already
    resolved; ``unresolved`` the owned vertices still open; ``sub``, ``tri``,
    ``nb`` the current triangulation (of all local points at first, of a window
    around the open vertices in repairs), in local point indices.
    """

    k: int
    h: int
    gid: np.ndarray            # local points: global id (the smallest of merged duplicates)
    xy: np.ndarray             # offset coordinates
    src: np.ndarray            # source coordinates (output vertices)
    home: np.ndarray           # partition owning each point
    mult: np.ndarray           # input points merged into each one
    r_v: object = None         # nearest-neighbour distance among the local points
    unresolved: object = None
    final: list = field(default_factory=list)
    final_twin: list = field(default_factory=list)
    verified_faces: np.ndarray = field(default_factory=lambda: np.zeros(0, "V24"))
    verified_hull: np.ndarray = field(default_factory=lambda: np.zeros(0, "V16"))
    nn_gid: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    nn_dist: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tri: object = None
    nb: object = None
    queries: dict = field(default_factory=dict)
    degenerate: bool = False
    rounds: int = 0
    n_halo: int = 0
    x_gid: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    stats: dict = field(default_factory=dict)

    @property
    def n_owned(self):
        """Owned (distinct) points."""
        return int(np.count_nonzero(self.home == self.k))


def _vertices(own, halos, k, grid, merge):
    frames = [own.assign(home=np.int64(k))] + [h for h in halos if len(h)]
    pts = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    gid = pts["gid"].to_numpy(dtype=np.int64)
    home = pts["home"].to_numpy(dtype=np.int64)
    xy = grid.xy(pts)
    # output vertices are input points: their source coordinates travel along
    # (the working ones when the layer is used in its own CRS)
    sxc, syc = ("sx", "sy") if "sx" in pts.columns else ("wx", "wy")
    src = np.column_stack([pts[sxc].to_numpy(), pts[syc].to_numpy()])
    n = len(gid)
    if merge is not None:
        # snap= merging decided globally (duplicates included): drop the merged-away
        # points, count them on the one kept
        drop_gid, rep_gid, rep_extra = merge
        keep = np.flatnonzero(~_in_sorted(gid, drop_gid))
        mult = np.ones(len(keep), dtype=np.int64)
        if len(rep_gid):
            pos = np.minimum(np.searchsorted(rep_gid, gid[keep]), len(rep_gid) - 1)
            hit = rep_gid[pos] == gid[keep]
            mult += np.where(hit, rep_extra[pos], 0)
    else:
        # duplicates, and near-duplicates on the core's grid: one point, the smallest
        # global id (its position), at home where that one is
        key = _dup_key(xy, grid)
        order = _key_order(key, gid)
        sx, sy = key[:, 0].take(order), key[:, 1].take(order)
        new = np.ones(n, dtype=bool)
        if n > 1:
            new[1:] = (sx[1:] != sx[:-1]) | (sy[1:] != sy[:-1])
        keep = order[new]
        mult = np.diff(np.append(np.flatnonzero(new), n)).astype(np.int64)
    return gid[keep], _rows(xy, keep), _rows(src, keep), home[keep], mult


def _key_order(key, gid):
    """``np.lexsort((gid, key[:, 1], key[:, 0]))``, a third of its time on real layers.

    One sort by x; only the runs of equal x (duplicates, lattices) are then
    ordered by y and id, in place.

    Examples
    --------
    >>> key = np.array([[2, 0], [1, 5], [1, 3], [1, 3]])
    >>> gid = np.array([0, 1, 3, 2])
    >>> _key_order(key, gid).tolist() == np.lexsort((gid, key[:, 1], key[:, 0])).tolist()
    True
    """
    kx = np.ascontiguousarray(key[:, 0])
    order = np.argsort(kx)
    sx = kx.take(order)
    same = sx[1:] == sx[:-1]
    if same.any():
        run = np.zeros(len(kx), dtype=bool)
        run[1:] |= same
        run[:-1] |= same
        pos = np.flatnonzero(run)
        sub = order[pos]
        # the runs are blocks of the x order: sorting their union by (x, y, id)
        # puts each run's points back into its own block, in lexsort's order
        order[pos] = sub[np.lexsort((gid[sub], key[sub, 1], kx[sub]))]
    return order


def _dup_key(xy, grid):
    """The core's near-duplicate key (exact coordinates without a grid)."""
    if grid.dup_unit > 0:
        return np.round(xy / grid.dup_unit).astype(np.int64)
    return xy


def local_phase(own, halos, k, h, region, occ, hull, grid, merge=None, backend="auto"):
    """Triangulate a partition with its halo and certify what it can.

    Parameters
    ----------
    own : pandas.DataFrame
        The partition's points (columns gid, wx, wy[, sx, sy]).
    halos : list of pandas.DataFrame
        Points of other partitions in the region, with their ``home``.
    k, h : int
        Partition number and region growth in cells.
    region : Region
    occ : Occupancy
    hull : (ndarray, ndarray)
        Global ids and offset coordinates of the global convex hull's vertices.
    grid : Grid
    merge : tuple, optional
        ``snap=`` merging: ids merged away, kept ids and how many merged into each.

    Returns
    -------
    State
    """
    gid, xy, src, home, mult = _vertices(own, halos, k, grid, merge)
    st = State(k=k, h=h, gid=gid, xy=xy, src=src, home=home, mult=mult)
    st.grid = grid
    st.n_halo = int(np.count_nonzero(home != k))
    st.unresolved = np.flatnonzero(home == k)
    if len(st.unresolved) == 0:
        st.tri = np.zeros((0, 3), np.int64)
        st.nb = np.zeros((0, 3), np.int64)
        st.r_v = np.full(len(gid), np.inf)
        return st
    if not _triangulate(st, np.arange(len(gid)), backend):
        return st
    org = st.tri.ravel()
    dst = _next_corner(st.tri)
    d = _rows(xy, dst) - _rows(xy, org)
    length = distance(d[:, 0], d[:, 1])
    # the nearest neighbour is a Delaunay neighbour: r from the edges, as the core
    st.r_v = np.full(len(gid), np.inf)
    np.minimum.at(st.r_v, org, length)
    np.minimum.at(st.r_v, dst, length)
    return _analyse(st, region, occ, hull, grid, backend)


def _triangulate(st, sub, backend):
    """Delaunay triangulation of the local points ``sub`` (local indices kept)."""
    try:
        if len(sub) < 3:
            raise ValueError("fewer than 3 points")
        # the core's frame: offset coordinates over its unit, its rounding scale, so
        # the backends and the flat-face test see the very same numbers
        g = st.grid
        unit_xy = _rows(st.xy, sub) / g.norm
        tri, nb, _ = triangulate(unit_xy, backend, rounding_scale=g.rounding)
    except Exception as err:  # QhullError (collinear, too few): grow the region
        if type(err).__name__ not in ("QhullError", "ValueError", "DegenerateInputError"):
            raise
        st.degenerate = True
        return False
    st.degenerate = False
    # exactly cocircular cells cut one way everywhere (the fan from the first point)
    tri, nb, n_cells = canonical_ties(unit_xy, tri, nb, st.gid[sub])
    st.tri, st.nb = _compact(sub[tri]), _compact(nb)
    st.stats["tie_cells"] = st.stats.get("tie_cells", 0) + n_cells
    return True


def _analyse(st, region, occ, hull, grid, backend, window=False):
    """Certify the faces and hull edges at the unresolved owned vertices.

    With ``window`` the triangulation covers only some local points: its faces
    must also hold no other local point in their circumdisks (checked on a
    kd-tree of all local points), and its hull edges none beyond them; points
    that fail this join the window, until none does (or the window is all).
    """
    tri, nb, xy = st.tri, st.nb, st.xy
    target = np.zeros(len(xy), dtype=bool)
    target[st.unresolved] = True
    fidx = np.flatnonzero(_any_corner(target, tri))
    tf = _rows(tri, fidx)  # the faces at open vertices
    ccx, ccy, rad = _circumcircles(xy, tf)
    org = tri.ravel()
    dst = _next_corner(tri)
    he = np.flatnonzero((nb.ravel() < 0) & (target[org] | target[dst]))

    if window:
        extra = _window_misses(st, fidx, ccx, ccy, rad, he)
        if len(extra):
            return extra  # the caller widens the window

    hk = st.h
    cix, ciy = grid.cells(xy)
    inside = np.zeros(len(fidx), dtype=bool)
    s = grid.size
    ox, oy = grid.origin
    with np.errstate(invalid="ignore"):
        lo_x = np.floor((ccx - rad - ox) / s)
        hi_x = np.floor((ccx + rad - ox) / s)
        lo_y = np.floor((ccy - rad - oy) / s)
        hi_y = np.floor((ccy + rad - oy) / s)
    owned = st.home == st.k
    # (cells as floats once: a float-int comparison converts on every call)
    fx, fy = cix.astype(np.float64), ciy.astype(np.float64)
    for j in range(3):
        v = np.ascontiguousarray(tf[:, j])
        vx, vy = fx.take(v), fy.take(v)
        inside |= owned.take(v) & (lo_x >= vx - hk) & (hi_x <= vx + hk) & (
            lo_y >= vy - hk) & (hi_y <= vy + hk)
    rest = np.flatnonzero(~inside)
    suspect = np.zeros(len(fidx), dtype=bool)
    if len(rest):
        suspect[rest] = occ.disks_meet(ccx[rest], ccy[rest], rad[rest], region)
    if suspect.any() and len(st.verified_faces):
        sf = np.flatnonzero(suspect)
        ok = _in_sorted(_face_keys(st.gid[tf[sf]]), st.verified_faces)
        suspect[sf[ok]] = False

    # local hull half-edges at open vertices, against the global hull
    hull_gid, hull_xy = hull
    bad_hull = np.zeros(len(he), dtype=bool)
    if len(he):
        far = ~_in_sorted(hull_gid, _sorted_gid(st))
        hx = hull_xy[far]
        if len(hx):
            a, b = _rows(xy, org[he]), _rows(xy, dst[he])
            ex, ey = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
            for c0 in range(0, len(hx), 4096):
                hc = hx[c0:c0 + 4096]
                cross = ex[:, None] * (hc[None, :, 1] - a[:, 1, None]) - ey[:, None] * (
                    hc[None, :, 0] - a[:, 0, None])
                bad_hull |= (cross < 0).any(axis=1)
        if bad_hull.any() and len(st.verified_hull):
            bh = np.flatnonzero(bad_hull)
            ok = _in_sorted(_edge_keys(st.gid[org[he[bh]]], st.gid[dst[he[bh]]]),
                            st.verified_hull)
            bad_hull[bh[ok]] = False

    # open vertices whose faces and hull edges are all proved are resolved
    still = np.zeros(len(xy), dtype=bool)
    still[tf[suspect].ravel()] = True
    still[org[he[bad_hull]]] = True
    still[dst[he[bad_hull]]] = True
    still &= target
    done = target & ~still
    fin = fidx[_any_corner(done, tf)]
    if len(fin):
        st.final.append(_rows(tri, fin))
        st.final_twin.append(_block_twins(tri, nb, fin))
    st.unresolved = np.flatnonzero(still)

    # nearest-neighbour radii of every vertex of the faces at open vertices
    used = np.zeros(len(xy), dtype=bool)
    used[tf.ravel()] = True
    verts = np.flatnonzero(used)
    r_v = st.r_v
    vx, vy = xy[:, 0].take(verts), xy[:, 1].take(verts)  # (columns: see _circumcircles)
    nrad = r_v.take(verts) * (1.0 + _INFLATE) + 4e-16 * np.maximum(np.abs(vx), np.abs(vy))
    vin = owned.take(verts) & np.isfinite(nrad)
    cvx, cvy = fx.take(verts), fy.take(verts)
    with np.errstate(invalid="ignore"):
        vin &= (np.floor((vx - nrad - ox) / s) >= cvx - hk) & (
            np.floor((vx + nrad - ox) / s) <= cvx + hk) & (
            np.floor((vy - nrad - oy) / s) >= cvy - hk) & (
            np.floor((vy + nrad - oy) / s) <= cvy + hk)
    vrest = np.flatnonzero(~vin & np.isfinite(nrad))
    nn_open = np.zeros(len(verts), dtype=bool)
    if len(vrest):
        nn_open[vrest] = occ.disks_meet(vx[vrest], vy[vrest], nrad[vrest], region)
    known = _in_sorted(st.gid[verts], st.nn_gid)
    nn_open &= ~known

    q = {}
    sf = np.flatnonzero(suspect)
    if len(sf):
        q["disk"] = {"key": _face_keys(st.gid[tf[sf]]), "cx": ccx[sf], "cy": ccy[sf],
                     "rad": rad[sf], "abc": _rows(xy, tf[sf])}
    bh = np.flatnonzero(bad_hull)
    if len(bh):
        q["half"] = {"a_gid": st.gid[org[he[bh]]], "b_gid": st.gid[dst[he[bh]]],
                     "a": xy[org[he[bh]]], "b": xy[dst[he[bh]]]}
    nq = verts[nn_open]
    if len(nq):
        q["nn"] = {"gid": st.gid[nq], "xy": xy[nq], "rad": nrad[nn_open]}
    st.queries = q
    prev = st.stats
    st.stats = dict(prev) | {"faces": int(len(tri)) + prev.get("faces", 0),
                "suspect_faces": int(len(sf)) + prev.get("suspect_faces", 0),
                "bad_hull": int(len(bh)) + prev.get("bad_hull", 0),
                "nn_queries": int(len(nq)) + prev.get("nn_queries", 0),
                "grid_tested": int(len(rest)) + prev.get("grid_tested", 0),
                "windows": prev.get("windows", 0) + int(window),
                "window_points": prev.get("window_points", 0) + (
                    int(np.count_nonzero(np.bincount(tri.ravel(), minlength=len(xy))))
                    if window else 0)}
    return st


def _window_misses(st, fidx, ccx, ccy, rad, he):
    """Local points outside the window that break its faces or hull edges at open vertices."""
    tri, xy = st.tri, st.xy
    inwin = np.zeros(len(xy), dtype=bool)
    inwin[tri.ravel()] = True
    miss = []
    if len(fidx):
        fin = np.isfinite(rad)
        kk = min(_ANSWERS, len(xy))
        dist, idx = _nearest(st, np.column_stack([ccx[fin], ccy[fin]]), kk)
        rows = np.repeat(np.flatnonzero(fin), kk)
        cand = idx.ravel()
        ok = (dist.ravel() <= rad[rows]) & ~inwin[cand]
        rows, cand = rows[ok], cand[ok]
        if len(cand):
            abc = xy[tri[fidx[rows]]]
            u = st.grid.norm  # in the triangulation's own numbers
            bad = incircle_sign(abc[:, 0] / u, abc[:, 1] / u, abc[:, 2] / u, xy[cand] / u) >= 0
            miss.append(cand[bad])
        if (~fin).any():
            return np.flatnonzero(~inwin)
    if len(he):
        out = np.flatnonzero(~inwin)
        org = tri.ravel()[he]
        dst = tri[:, _NEXT].ravel()[he]
        for a_i, b_i in zip(org, dst):
            a, b = xy[a_i], xy[b_i]
            e = b - a
            p = xy[out]
            cross = e[0] * (p[:, 1] - a[1]) - e[1] * (p[:, 0] - a[0])
            right = out[cross < 0]
            if len(right):
                mid = 0.5 * (a + b)
                nrm = np.array([e[1], -e[0]]) / np.hypot(*e)
                pm = xy[right] - mid
                tau = (np.einsum("ij,ij->i", pm, pm) - np.dot(a - mid, a - mid)) / (
                    2.0 * (pm @ nrm))
                miss.append(right[np.argsort(-tau)[:_ANSWERS]])
    return np.unique(np.concatenate(miss)) if miss else np.zeros(0, np.int64)


def _tree(xy):
    """A kd-tree built fast: unbalanced (sliding midpoint), full nodes, leaves of 32.

    For 270 000 points 38 ms with leaves of 16, 30 ms with 32, and its
    16-nearest queries no slower; scipy's default (balanced, compact) 108 ms.
    """
    from scipy.spatial import cKDTree

    return cKDTree(xy, leafsize=32, balanced_tree=False, compact_nodes=False)


class PointIndex:
    """A partition's points ready to answer queries: coordinates, cells, a kd-tree.

    Built once per partition (and kept in the cluster) the first time it answers.
    """

    def __init__(self, frame, grid):
        self.frame = frame
        self.xy = grid.xy(frame) if len(frame) else np.zeros((0, 2))
        self.gid = frame["gid"].to_numpy(dtype=np.int64)
        self.ix, self.iy = grid.cells(self.xy) if len(frame) else (np.zeros(0, np.int64),) * 2
        # (an unbalanced tree of full nodes, leaves of 32: under half the build
        # time of scipy's default, the same nearest points up to ties)
        self.tree = _tree(self.xy) if len(frame) else None


class _Outside:
    """Which points of an answering partition lie outside an asker's local set.

    Indexed like a bool mask (``mine[idx]``), but computed only for the points
    asked about: the region and added-point tests over all of a partition's
    points, once per asker, were most of the answering time.
    """

    def __init__(self, region, ix, iy, gid, x_gid):
        self.region, self.ix, self.iy, self.gid = region, ix, iy, gid
        self.x_gid = np.sort(np.asarray(x_gid, dtype=np.int64))

    def __getitem__(self, idx):
        idx = np.asarray(idx, dtype=np.int64)
        flat = idx.ravel()
        ok = ~self.region.contains(self.ix[flat], self.iy[flat])
        if len(self.x_gid):
            ok &= ~_in_sorted(self.gid[flat], self.x_gid)
        return ok.reshape(idx.shape)

    def everywhere(self):
        """The whole mask."""
        return self[np.arange(len(self.gid))]


def answer_queries(index, grid, queries, regions):
    """Answer other partitions' queries from this partition's points.

    Parameters
    ----------
    index : PointIndex
        This partition's points.
    grid : Grid
    queries : dict
        ``asker -> queries dict`` (as :attr:`State.queries`, plus ``"x_gid"``:
        the points the asker already added).
    regions : dict
        ``asker -> Region``: points in it are the asker's already.

    Returns
    -------
    dict
        ``asker -> {"points": frame of points found, "disk_empty": keys of disks
        with nothing outside the asker's set, "half_empty": ..., "nn": (gid, dist)}``.
    """
    out = {}
    frame = index.frame
    if len(frame) == 0:
        return {k: _empty_answer() for k in queries}
    xy, gid, ix, iy, tree = index.xy, index.gid, index.ix, index.iy, index.tree
    for asker, q in queries.items():
        mine = _Outside(regions[asker], ix, iy, gid, q.get("x_gid", ()))
        found = []
        ans = {"nn_gid": np.zeros(0, np.int64), "nn_dist": np.zeros(0)}
        if "disk" in q:
            # The points of this partition nearest to the disk's centre come first: if
            # the nearest is not inside the circle, none is.  Points inside (or on) the
            # circle are outside the asker's set (its face is Delaunay there), so each is
            # a real conflict; at most the deepest _ANSWERS are sent per disk.
            dq = q["disk"]
            centres = np.column_stack([dq["cx"], dq["cy"]])
            fin = np.flatnonzero(np.isfinite(dq["rad"]))
            kk = min(_ANSWERS, len(gid))
            conflict = np.zeros(len(dq["rad"]), dtype=bool)
            while len(fin):
                if kk >= _SCAN:
                    _scan_disks(xy, centres, dq, fin, mine, grid.norm, found, conflict)
                    break
                dist, idx = tree.query(centres[fin], k=kk)
                dist = dist.reshape(-1, kk)
                idx = idx.reshape(-1, kk)
                within = dist <= dq["rad"][fin, None]
                rows = np.repeat(fin, kk)[within.ravel()]
                cand = idx.ravel()[within.ravel()]
                ok = mine[cand]
                rows, cand = rows[ok], cand[ok]
                hits = np.zeros(len(fin), dtype=int)
                if len(cand):
                    abc = dq["abc"][rows]
                    u = grid.norm  # in the triangulation's own numbers
                    inside = incircle_sign(abc[:, 0] / u, abc[:, 1] / u, abc[:, 2] / u,
                                           xy[cand] / u) >= 0
                    found.append(cand[inside])
                    conflict[rows[inside]] = True
                    np.add.at(hits, np.searchsorted(fin, rows[inside]), 1)
                # every nearest point inside the disk but the asker's own already:
                # look further, or a conflict behind them would be missed
                full = within.all(axis=1) & (hits < _ANSWERS) & (kk < len(gid))
                fin = fin[full]
                kk = min(kk * 4, len(gid))
            if not np.isfinite(dq["rad"]).all():  # a flat face's disk: any points beyond
                found.append(np.flatnonzero(mine.everywhere())[:_ANSWERS])
            if conflict.any():
                # context: the points around each broken disk too (any points of the
                # layer may join a local set), so that the faces the asker makes
                # with the conflicting points are proved in the next round, not asked
                # about again and again
                c = np.flatnonzero(conflict)
                reach = dq["rad"][c] + _CONTEXT * grid.size
                kc = min(_CONTEXT_POINTS, len(gid))
                dist, idx = tree.query(centres[c], k=kc, distance_upper_bound=reach.max())
                dist = dist.reshape(-1, kc)
                idx = idx.reshape(-1, kc)
                ok = dist <= reach[:, None]
                cand = idx[ok]
                found.append(cand[mine[cand]])
        if "half" in q:
            hq = q["half"]
            px, py = xy[:, 0], xy[:, 1]
            for i in range(len(hq["a_gid"])):
                a, b = hq["a"][i], hq["b"][i]
                e = b - a
                right = np.flatnonzero(e[0] * (py - a[1]) - e[1] * (px - a[0]) < 0)
                right = right[mine[right]]
                if len(right) == 0:
                    continue
                mid = 0.5 * (a + b)
                nrm = np.array([e[1], -e[0]]) / np.hypot(*e)
                pm = xy[right] - mid
                tau = (np.einsum("ij,ij->i", pm, pm) - np.dot(a - mid, a - mid)) / (
                    2.0 * (pm @ nrm))
                best = right[np.lexsort((gid[right], -tau))][:_ANSWERS]
                found.append(best)
        if "nn" in q:
            # the nearest point outside the asker's set within each radius: the k
            # nearest of all at once, looking further only where all were left out
            nq = q["nn"]
            best = np.full(len(nq["gid"]), np.inf)
            todo = np.arange(len(nq["gid"]))
            kk = min(_ANSWERS, len(gid))
            while len(todo):
                dist, idx = tree.query(nq["xy"][todo], k=kk)
                dist = dist.reshape(len(todo), kk)
                idx = idx.reshape(len(todo), kk)
                within = np.isfinite(dist) & (dist <= nq["rad"][todo, None])
                use = within & mine[idx] & (gid[idx] != nq["gid"][todo, None])
                dd = distance(xy[idx, 0] - nq["xy"][todo, None, 0],
                              xy[idx, 1] - nq["xy"][todo, None, 1])
                best[todo] = np.where(use, dd, np.inf).min(axis=1)
                more = within.all(axis=1) & ~use.any(axis=1) & (kk < len(gid))
                todo = todo[more]
                kk = min(kk * 4, len(gid))
            got = np.isfinite(best)
            ans = {"nn_gid": nq["gid"][got].astype(np.int64), "nn_dist": best[got]}
        idx = np.unique(np.concatenate(found)) if found else np.zeros(0, np.int64)
        ans["points"] = frame.iloc[idx]
        out[asker] = ans
    return out


def _scan_disks(xy, centres, dq, fin, mine, u, found, conflict):
    """The deepest conflicts of the disks ``fin`` by one pass over the points each.

    For disks whose nearest points are many and all within the (inflated)
    radius but none inside: the far centres of near-flat faces along the
    layer's straight edges (radii up to 1e13 m at 10M), whose circles have a
    band of points just outside them within the radius's rounding margin.
    Growing ``k`` walked whole partitions through the kd-tree there (0.05 s a
    query, 2 of the 5 s of answering at 10M).  Every point within the radius
    is looked at, so nothing the kd-tree's search would find is missed; the
    deepest ``_ANSWERS`` conflicts are sent (any one breaks the face).
    """
    px, py = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    for i in fin:  # a few disks per answer, each a vectorised pass
        dx, dy = px - centres[i, 0], py - centres[i, 1]
        d2 = dx * dx + dy * dy
        cand = np.flatnonzero(d2 <= dq["rad"][i] ** 2)
        cand = cand[mine[cand]]
        if len(cand) == 0:
            continue
        abc = np.broadcast_to(dq["abc"][i] / u, (len(cand), 3, 2))
        hit = cand[incircle_sign(abc[:, 0], abc[:, 1], abc[:, 2], xy[cand] / u) >= 0]
        if len(hit):
            found.append(hit[np.argsort(d2[hit], kind="stable")[:_ANSWERS]])
            conflict[i] = True


def _empty_answer():
    return {"points": None, "nn_gid": np.zeros(0, np.int64), "nn_dist": np.zeros(0)}


def repair(st, answers, region, occ, hull, grid, home_of, backend="auto"):
    """Take the answers to a partition's queries and analyse its open vertices again.

    A face or hull edge asked about is proved if it survives the new points:
    each answering partition sent the points of its own inside the disk,
    deepest first (its nearest to the centre is either inside or shows that
    none is), now local; the same for the points beyond a hull edge.  New
    points join the local set (not owned); only a window around the open
    vertices is triangulated again, grown until no local point outside it
    breaks one of its faces there.
    """
    q = st.queries
    new = [a["points"].assign(home=home_of[j]) for j, a in answers
           if a.get("points") is not None and len(a["points"])]
    nn_g = [a["nn_gid"] for _, a in answers]
    nn_d = [a["nn_dist"] for _, a in answers]
    st.rounds += 1
    # remote nearest neighbours: the smallest distance found anywhere
    if "nn" in q:
        g = np.concatenate([q["nn"]["gid"]] + nn_g)
        dd = np.concatenate([np.full(len(q["nn"]["gid"]), np.inf)] + nn_d)
        order = np.lexsort((dd, g))
        g, dd = g[order], dd[order]
        first = np.concatenate([[True], g[1:] != g[:-1]])
        allg = np.concatenate([st.nn_gid, g[first]])
        alld = np.concatenate([st.nn_dist, dd[first]])
        o = np.argsort(allg, kind="stable")
        st.nn_gid, st.nn_dist = allg[o], alld[o]
    if "disk" in q:
        st.verified_faces = np.unique(np.concatenate([st.verified_faces, q["disk"]["key"]]))
    if "half" in q:
        keys = _edge_keys(q["half"]["a_gid"], q["half"]["b_gid"])
        st.verified_hull = np.unique(np.concatenate([st.verified_hull, keys]))
    added = _add_points(st, new, grid)
    if len(added) == 0:
        # nothing new: the same triangulation, its open faces now proved (or asked again)
        return _analyse(st, region, occ, hull, grid, backend)
    win = _window(st, added, grid)
    for _ in range(8):
        if not _triangulate(st, win, backend):
            win = np.arange(len(st.gid))
            if not _triangulate(st, win, backend):
                return st
        full = len(win) == len(st.gid)
        got = _analyse(st, region, occ, hull, grid, backend, window=not full)
        if isinstance(got, State):
            return got
        win = np.union1d(win, got)
    _triangulate(st, np.arange(len(st.gid)), backend)
    return _analyse(st, region, occ, hull, grid, backend)


def _add_points(st, new, grid):
    """Append answered points to the local set; returns their local indices."""
    from scipy.spatial import cKDTree

    if not new:
        return np.zeros(0, np.int64)
    pts = pd.concat(new, ignore_index=True).drop_duplicates("gid")
    pts = pts[~_in_sorted(pts["gid"].to_numpy(dtype=np.int64), _sorted_gid(st))]
    if len(pts) == 0:
        return np.zeros(0, np.int64)
    xy_new = grid.xy(pts)
    # a new point on top of a local one (a duplicate of a point added in an
    # earlier round), or of another new one, is that point already
    _, first = np.unique(xy_new, axis=0, return_index=True)
    keep = np.zeros(len(xy_new), dtype=bool)
    keep[first] = True
    g = getattr(st, "grid", grid)
    d0, j0 = _nearest(st, xy_new, 1)
    d0, j0 = d0[:, 0], j0[:, 0]
    reach = 2.0 * g.dup_unit if g.dup_unit > 0 else 0.0
    near = d0 <= reach
    if near.any():  # same point on the core's duplicate grid as a local one
        same = (_dup_key(xy_new[near], g) == _dup_key(st.xy[j0[near]], g)).all(axis=1)
        keep[np.flatnonzero(near)[same]] = False
    pts, xy_new, j_old = pts[keep], xy_new[keep], j0[keep]
    if len(pts) == 0:
        return np.zeros(0, np.int64)
    n0 = len(st.gid)
    added = pts["gid"].to_numpy(dtype=np.int64)
    st.gid = np.concatenate([st.gid, added])
    st.xy = np.vstack([st.xy, xy_new])
    sxc, syc = ("sx", "sy") if "sx" in pts.columns else ("wx", "wy")
    st.src = np.vstack([st.src, np.column_stack([pts[sxc].to_numpy(), pts[syc].to_numpy()])])
    st.home = np.concatenate([st.home, pts["home"].to_numpy(dtype=np.int64)])
    st.mult = np.concatenate([st.mult, np.ones(len(pts), np.int64)])
    st.x_gid = np.concatenate([st.x_gid, added])
    st._sgid = None
    # nearest-neighbour distances among the local points, with the newcomers
    idx_new = np.arange(n0, len(st.gid))
    r_old = st.r_v
    tree_new = cKDTree(xy_new)
    fin = r_old[np.isfinite(r_old)]
    bound = float(fin.max()) * (1 + 1e-9) if len(fin) and len(fin) == len(r_old) else np.inf
    # Only a local point with a newcomer within its radius changes.  Those of an
    # ordinary radius (up to 4 median radii) lie within that of a newcomer: a ball
    # query on the local tree; the few with a larger radius are all looked at.
    # (Asking the newcomers' tree about every local point cost 40 % of a repair.)
    finite = np.isfinite(r_old[:n0])
    cap = 4.0 * float(np.median(r_old[:n0][finite])) if finite.any() else np.inf
    cand = [np.flatnonzero(~(r_old[:n0] <= cap)), np.arange(min(st._n_base, n0), n0)]
    if np.isfinite(cap):
        balls = st._tree_base.query_ball_point(xy_new, cap * (1 + 1e-6), return_sorted=False)
        cand.append(np.fromiter(itertools.chain.from_iterable(balls), dtype=np.int64))
    cand = np.unique(np.concatenate(cand))
    r = np.concatenate([r_old, np.full(len(idx_new), np.inf)])
    if len(cand):
        d, j = tree_new.query(_rows(st.xy, cand), k=1, distance_upper_bound=bound)
        near = np.isfinite(d) & (d <= r_old[cand] * (1 + 1e-9))
        q = cand[near]
        dd = _rows(st.xy, idx_new[j[near]]) - _rows(st.xy, q)
        r[q] = np.minimum(r[q], distance(dd[:, 0], dd[:, 1]))
    # each newcomer's nearest local point, itself excluded: the nearest old one
    # (found above) or the nearest other newcomer (no second look at all points)
    others = [j_old]
    if len(idx_new) > 1:
        _, jj = tree_new.query(xy_new, k=2)  # no two newcomers coincide: [:, 0] is itself
        others.append(idx_new[jj[:, 1]])
    for other in others:
        dd = _rows(st.xy, other) - _rows(st.xy, idx_new)
        r[idx_new] = np.minimum(r[idx_new], distance(dd[:, 0], dd[:, 1]))
    st.r_v = r
    return idx_new


#: Points added since the base tree beyond which they get a kd-tree of their own.
_EXTRA_TREE = 64


def _nearest(st, pts, k):
    """The ``k`` local points nearest to each of ``pts``: ``(dist, index)``, (q, k) arrays.

    A kd-tree of the points held after the local phase, built once per
    partition, plus a direct look at the (few) points repairs added since.
    """
    from scipy.spatial import cKDTree

    if getattr(st, "_tree_base", None) is None or len(st.xy) - st._n_base > 2048:
        # (again, once many points were added; unbalanced, as PointIndex's)
        st._tree_base = _tree(st.xy)
        st._n_base = len(st.xy)
    nb = st._n_base
    kk = min(k, nb)
    d, j = st._tree_base.query(pts, k=kk)
    d = np.asarray(d, dtype=float).reshape(len(pts), kk)
    j = np.asarray(j, dtype=np.int64).reshape(len(pts), kk)
    extra = st.xy[nb:]
    if len(extra) > _EXTRA_TREE:
        # many points added since: their k nearest from a tree of their own (a
        # dense distance matrix over up to 2048 of them, sorted row by row, was
        # 3 of 88 CPU s at 10M); the same distances, ties may pick other points
        if getattr(st, "_extra_key", None) != (nb, len(st.xy)):
            st._tree_extra, st._extra_key = cKDTree(extra), (nb, len(st.xy))
        ke = min(k, len(extra))
        de, je = st._tree_extra.query(pts, k=ke)
        de = np.asarray(de, dtype=float).reshape(len(pts), ke)
        je = np.asarray(je, dtype=np.int64).reshape(len(pts), ke) + nb
        d, j = np.hstack([d, de]), np.hstack([j, je])
    elif len(extra):
        de = distance(pts[:, None, 0] - extra[None, :, 0], pts[:, None, 1] - extra[None, :, 1])
        d = np.hstack([d, de])
        j = np.hstack([j, np.broadcast_to(np.arange(nb, len(st.xy)), de.shape)])
    order = np.argsort(d, axis=1, kind="stable")[:, :k]
    d = np.take_along_axis(d, order, axis=1)
    j = np.take_along_axis(j, order, axis=1)
    if d.shape[1] < k:  # fewer local points than asked
        pad = k - d.shape[1]
        d = np.hstack([d, np.full((len(pts), pad), np.inf)])
        j = np.hstack([j, np.zeros((len(pts), pad), np.int64)])
    return d, j


def _window(st, added, grid):
    """Local points around the open vertices and the new points: the cells of their boxes."""
    tri, xy = st.tri, st.xy
    open_ = st.unresolved
    boxes = []
    if len(open_):
        at = np.zeros(len(xy), dtype=bool)
        at[open_] = True
        f = _rows(tri, np.flatnonzero(_any_corner(at, tri)))
        for j in range(3):
            boxes.append(np.column_stack([xy[f[:, j]], xy[f[:, j]]]))
    if len(added):
        from scipy.spatial import cKDTree

        anchors = open_ if len(open_) else np.flatnonzero(st.home == st.k)
        _, nearest = cKDTree(xy[anchors]).query(xy[added])
        a, b = xy[added], xy[anchors[nearest]]
        boxes.append(np.column_stack([np.minimum(a, b), np.maximum(a, b)]))
    box = np.vstack(boxes)
    margin = (st.h + 1) * grid.size
    cx, cy = grid.cells(xy)
    lo = grid.cells(box[:, :2] - margin)
    hi = grid.cells(box[:, 2:] + margin)
    inside = _in_boxes(cx, cy, lo, hi, grid.ny, 4 * len(xy) + 10_000)
    if inside is None:  # a window as big as the partition: all of it
        return np.arange(len(xy))
    inside[added] = True
    return np.flatnonzero(inside)


def _in_boxes(cx, cy, lo, hi, ny, bound):
    """Which cells ``(cx, cy)`` lie in at least one box ``lo..hi`` (cell ranges, inclusive).

    None when that would mean looking at more than ``bound`` cells.  Cells
    beyond the points' own range hold none of them, so the boxes are clipped to
    it first (a box from a point across a hole to an open vertex is wide, and
    overlapping boxes summed overstate the window: 4 of 12 repair windows at 2M
    were whole partitions for it).  The union of the boxes on the points' cell
    raster, a 2-D difference array (one +1 / -1 per box corner, summed along
    both axes); where the raster is far larger than the boxes, each box's cells
    listed instead: the same cells.  (The listing sorted up to a million cell
    keys per repair window at 10M, where the raster has some 50 000 cells.)

    Examples
    --------
    >>> cx, cy = np.array([0, 5, 9]), np.array([0, 5, 9])
    >>> _in_boxes(cx, cy, (np.array([4]), np.array([4])), (np.array([6]), np.array([6])), 10, 100)
    array([False,  True, False])
    """
    if len(cx) == 0:
        return np.zeros(0, dtype=bool)
    x0, x1, y0, y1 = cx.min(), cx.max(), cy.min(), cy.max()
    lx, ly = np.maximum(lo[0], x0), np.maximum(lo[1], y0)
    hx, hy = np.minimum(hi[0], x1), np.minimum(hi[1], y1)
    ok = (lx <= hx) & (ly <= hy)
    lx, ly, hx, hy = lx[ok], ly[ok], hx[ok], hy[ok]
    w, h = hx - lx + 1, hy - ly + 1
    count = w * h
    nx, nyr = int(x1 - x0 + 1), int(y1 - y0 + 1)
    total = int(count.sum())
    if total <= bound and (nx * nyr > bound or 16 * total < nx * nyr):
        # every cell of every box, vectorised: box b covers w_b * h_b cells
        box = np.repeat(np.arange(len(w)), count)
        j = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        keys = np.unique((lx[box] + j % w[box]) * ny + (ly[box] + j // w[box]))
        return _in_sorted(cx * ny + cy, keys)
    if nx * nyr > bound:
        return None
    d = np.zeros((nx + 1, nyr + 1), np.int32)
    ax, ay, bx, by = lx - x0, ly - y0, hx - x0 + 1, hy - y0 + 1
    for px, py, sign in ((ax, ay, 1), (bx, ay, -1), (ax, by, -1), (bx, by, 1)):
        np.add.at(d, (px, py), sign)
    covered = d.cumsum(axis=0).cumsum(axis=1) > 0
    return covered[cx - x0, cy - y0]


# ---------------------------------------------------------------------------
# the patch: owned stars, and what each mu asks of them


@dataclass
class Patch:
    """The global faces incident to a partition's owned vertices, with thresholds.

    Vertex arrays are compact (only vertices of these faces); ``tri`` is
    counter-clockwise; ``twin`` is the opposite half-edge (``3 f + k`` runs
    from corner k to k + 1) where both faces are here, which is always the case
    around an owned vertex.
    """

    k: int
    gid: np.ndarray
    xy: np.ndarray
    src: object
    mult: np.ndarray
    r: np.ndarray
    owned: np.ndarray
    tri: np.ndarray
    twin: np.ndarray
    nb: np.ndarray
    edge_mu: np.ndarray
    face_mu: np.ndarray
    n_owned_points: int
    stats: dict

    @property
    def n_owned_vertices(self):
        """Distinct points this partition owns."""
        return int(np.count_nonzero(self.owned))

    @property
    def critical(self):
        """:func:`patch_critical` (kept with a stored patch's reference: no mu reads it)."""
        return patch_critical(self)


def _block_twins(tri, nb, fin):
    """Twin half-edges among the faces ``fin`` of one triangulation; -2 where not among them.

    Half-edge ``3 i + k`` of the block runs from corner k to k + 1 of face
    ``fin[i]``.  Hull edges are -2 too: the block may come from a window
    triangulation, whose hull is no hull of the layer; :func:`make_patch`
    settles every -2 by matching edge keys, over those few half-edges only.
    """
    # (int32 throughout where it fits: the gathers here are memory bound)
    it = np.int32 if 3 * len(tri) < 2**31 - 1 else np.int64
    pos = np.full(len(tri), -1, dtype=it)
    pos[fin] = np.arange(len(fin), dtype=it)
    nf = _rows(nb, fin).ravel()
    g = np.maximum(nf, 0)
    gp = pos.take(g)
    gp[nf < 0] = -1
    dst = _next_corner(_rows(tri, fin))
    # the twin starts where this half-edge ends: corner 0, 1 or 2 of the neighbour
    # (gathers from contiguous columns: a strided column gathers several times slower)
    col = (np.ascontiguousarray(tri[:, 1]).take(g) == dst).astype(it)
    at2 = np.ascontiguousarray(tri[:, 2]).take(g) == dst
    col += at2
    col += at2
    col += 3 * gp
    col[gp < 0] = -2
    return _compact(col)


def _settle_twins(tri, twin):
    """Replace every -2 in ``twin`` by the opposite half-edge among the -2 ones (or -1)."""
    open_ = np.flatnonzero(twin == -2)
    if len(open_) == 0:
        return twin
    org = tri.ravel()[open_].astype(np.int64)
    dst = tri[:, _NEXT].ravel()[open_].astype(np.int64)
    n = int(max(org.max(), dst.max())) + 1
    key = org * n + dst
    order = np.argsort(key)
    ks = key[order]
    want = dst * n + org
    pos = np.minimum(np.searchsorted(ks, want), len(ks) - 1)
    hit = ks[pos] == want
    twin = twin.copy()
    twin[open_] = np.where(hit, open_[order[pos]], -1)
    return twin


def make_patch(st):
    """The :class:`Patch` of a resolved partition: its proved faces, thresholds and radii."""
    owned_all = st.home == st.k
    if st.final:
        faces = np.vstack(st.final).astype(np.int64)
        sizes = [len(f) for f in st.final]
        base = np.repeat(3 * np.cumsum([0] + sizes[:-1]), [3 * z for z in sizes])
        twin = np.concatenate(st.final_twin)
        twin = np.where(twin >= 0, twin + base, twin)
    else:
        faces = np.zeros((0, 3), np.int64)
        twin = np.zeros(0, np.int64)
    if len(st.final) > 1:
        # faces proved in several rounds may repeat: only faces at vertices some
        # later round resolved can, so only those are compared
        later = np.zeros(len(st.gid), dtype=bool)
        later[np.vstack(st.final[1:]).ravel()] = True
        cand = np.flatnonzero(_any_corner(later, faces))
        first = cand[_first_of_each(st.gid[faces[cand]])]
        keep = np.ones(len(faces), dtype=bool)
        keep[cand] = False
        keep[first] = True
        if not keep.all():
            he_keep = np.repeat(keep, 3)
            # half-edges pointing at a dropped copy: settled again by edge keys
            twin = np.where((twin >= 0) & ~he_keep[np.maximum(twin, 0)], -2, twin)
            new_face = np.cumsum(keep) - 1
            twin = np.where(twin >= 0, 3 * new_face[twin // 3] + twin % 3, twin)[he_keep]
            faces = faces[keep]
    # owned points in no face (Qhull leaves out none but numerically doubtful ones)
    # stay as vertices without faces: uncovered at every mu, as in the core
    used = np.zeros(len(st.gid), dtype=bool)
    used[faces.ravel()] = True
    verts = np.flatnonzero(used | owned_all)
    remap = np.full(len(st.gid), -1, dtype=np.int64)
    remap[verts] = np.arange(len(verts))
    tri = remap[faces] if len(faces) else np.zeros((0, 3), np.int64)
    xy = _rows(st.xy, verts)
    r = (st.r_v if st.r_v is not None else np.full(len(st.gid), np.inf))[verts].copy()
    if len(st.nn_gid):
        pos = np.minimum(np.searchsorted(st.nn_gid, st.gid[verts]), len(st.nn_gid) - 1)
        hit = st.nn_gid[pos] == st.gid[verts]
        r[hit] = np.minimum(r[hit], st.nn_dist[pos[hit]])
    twin = _settle_twins(tri, twin) if len(tri) else np.zeros(0, np.int64)
    nb = np.where(twin >= 0, twin // 3, -1).reshape(-1, 3)
    org = tri.ravel()
    dst = _next_corner(tri)
    # by coordinate column: contiguous gathers (the (n, 2) rows were a quarter of this)
    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    length = distance(x.take(dst) - x.take(org), y.take(dst) - y.take(org))
    edge_mu = length / (r.take(org) + r.take(dst))
    face_mu = np.maximum(np.maximum(edge_mu[0::3], edge_mu[1::3]), edge_mu[2::3])
    stats = dict(st.stats, rounds=st.rounds, n_halo=st.n_halo, n_added=int(len(st.x_gid)))
    return Patch(k=st.k, gid=st.gid[verts], xy=xy, src=_rows(st.src, verts), mult=st.mult[verts],
                 r=r, owned=owned_all[verts], tri=_compact(tri), twin=_compact(twin),
                 nb=_compact(nb), edge_mu=edge_mu,
                 face_mu=face_mu, n_owned_points=int(st.mult[owned_all].sum()), stats=stats)


def _canonical_edges(p, h=None):
    """Half-edges standing for the undirected edges this partition owns (each once).

    ``h``: only those of these half-edges (the rule read on fewer of them).
    """
    if h is None:
        h = np.arange(3 * len(p.tri))
    org = p.tri.ravel().take(h)
    dst = p.tri.ravel().take(h - h % 3 + _NEXT[h % 3])
    go, gd = p.gid.take(org), p.gid.take(dst)
    low = np.where(go < gd, org, dst)
    canon = (p.twin.take(h) < 0) | (go < gd)
    return h[canon & p.owned.take(low)]


def _boundary(p, keep):
    """Boundary half-edges (kept face, twin not kept) and the successor map."""
    org = p.tri.ravel()
    dst = p.tri[:, _NEXT].ravel()
    he_keep = np.repeat(keep, 3)
    tw = p.twin
    tw_keep = np.zeros(len(tw), dtype=bool)
    has = tw >= 0
    tw_keep[has] = he_keep[tw[has]]
    bnd = he_keep & ~tw_keep
    return org, dst, bnd


def patch_boundary(p, mu):
    """What the client needs of this partition at ``mu``.

    Returns
    -------
    dict
        ``org``, ``dst``, ``nxt`` (global ids: boundary half-edge ``org -> dst``
        whose end this partition owns, followed on its ring by ``dst -> nxt``);
        ``xy``, ``src``, ``r`` of ``dst``; ``probe``: centroid of the kept face on
        the half-edge's left; counts ``n_free``, ``n_nonman``, ``n_uncov`` (input
        points of owned vertices on no kept face).
    """
    keep = p.face_mu <= mu
    org, dst, bnd = _boundary(p, keep)
    B = np.flatnonzero(bnd & p.owned[dst])
    succ = B - B % 3 + _NEXT[B % 3]
    active = np.flatnonzero(~bnd[succ])
    while len(active):  # turn around the (owned) end vertex through kept faces
        t = p.twin[succ[active]]
        succ[active] = t - t % 3 + _NEXT[t % 3]
        active = active[~bnd[succ[active]]]
    probe = _rows(p.xy, _rows(p.tri, B // 3)).mean(axis=1)
    out_bnd = bnd & p.owned[org]
    n_nonman = int(np.count_nonzero(np.bincount(org[out_bnd], minlength=len(p.gid)) >= 2))
    # free edges: at most mu, neither face kept (few: the owner's rule read on those only)
    loose = np.flatnonzero((p.edge_mu <= mu) & ~np.repeat(keep, 3))
    ce = _canonical_edges(p, loose)
    tw = p.twin[ce]
    tw_kept = np.where(tw >= 0, keep[np.maximum(tw, 0) // 3], False)
    n_free = int(np.count_nonzero(~tw_kept))
    covered = np.zeros(len(p.gid), dtype=bool)
    covered[p.tri[keep].ravel()] = True
    unc = p.owned & ~covered
    return {
        "org": p.gid[org[B]], "dst": p.gid[dst[B]], "nxt": p.gid[dst[succ]],
        "xy": p.xy[dst[B]], "src": p.src[dst[B]],
        "r": p.r[dst[B]], "probe": probe,
        "n_free": n_free, "n_nonman": n_nonman, "n_uncov": int(p.mult[unc].sum()),
        "n_kept": int(np.count_nonzero(keep & _owned_faces(p))),
    }


def _owner_vertex(p):
    """Local vertex of smallest global id of each face (its owner's vertex)."""
    if len(p.tri) == 0:
        return np.zeros(0, np.int64)
    # by corner column (the (m, 3) gather and argmin along it were most of a mu step's pass)
    t0, t1, t2 = (np.ascontiguousarray(p.tri[:, j]) for j in range(3))
    g0, g1, g2 = p.gid.take(t0), p.gid.take(t1), p.gid.take(t2)
    return np.where((g0 < g1) & (g0 < g2), t0, np.where(g1 < g2, t1, t2)).astype(np.int64)


def _owned_faces(p):
    """Which faces this partition owns (a byte a face, kept on the patch once found).

    The mu step's tasks (boundary, area buckets, areas in buckets) each asked
    for it: three passes over the faces' ids for one answer.
    """
    got = getattr(p, "_owned", None)
    if got is None or len(got) != len(p.tri):
        got = p.owned[_owner_vertex(p)]
        p._owned = got
    return got


def patch_uncovered_in(p, mu, holes):
    """Input points of owned vertices on no kept face lying inside one of ``holes``.

    ``holes``: list of (k, 2) offset-coordinate rings (the holes ``min_hole``
    closes); the crossing-number test of the core.
    """
    keep = p.face_mu <= mu
    covered = np.zeros(len(p.gid), dtype=bool)
    covered[p.tri[keep].ravel()] = True
    cand = np.flatnonzero(p.owned & ~covered)
    inside = np.zeros(len(cand), dtype=bool)
    for ring in holes:
        lo, hi = ring.min(axis=0), ring.max(axis=0)
        sel = np.flatnonzero(~inside & (p.xy[cand] >= lo).all(axis=1)
                             & (p.xy[cand] <= hi).all(axis=1))
        if len(sel):
            inside[sel] = points_in_ring(p.xy[cand[sel]], ring)
    return int(p.mult[cand[inside]].sum())


def patch_part_counts(p, polys):
    """Input points of owned vertices labelled with each part (for ``explode=True``).

    A point's label is the lowest part whose polygon (holes ``min_hole`` closed
    filled in, dropped parts gone) meets it: the core's lowest part among the
    kept faces at the vertex, points in closed holes and on islands inside them
    going to the part around the hole.
    """
    import shapely

    counts = np.zeros(len(polys), dtype=np.int64)
    own = np.flatnonzero(p.owned)
    if len(own) == 0 or len(polys) == 0:
        return counts
    # the tree over the points, the parts as queries: shapely prepares each part
    # once (a tree over the parts tests every point against an unprepared part,
    # a walk of all its vertices per point: 7 ms a point on a 200k-vertex ring)
    tree = shapely.STRtree(shapely.points(p.xy[own]))
    gi, pi = tree.query(polys, predicate="intersects")
    lab = np.full(len(own), len(polys), dtype=np.int64)
    np.minimum.at(lab, pi, gi)
    ok = lab < len(polys)
    np.add.at(counts, lab[ok], p.mult[own[ok]])
    return counts


def patch_kept_areas(p, mu):
    """Areas of the kept faces this partition owns at ``mu`` (each face counted once)."""
    keep = np.flatnonzero((p.face_mu <= mu) & _owned_faces(p))
    t = _rows(p.xy, _rows(p.tri, keep))
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    return 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


#: Kept faces' areas are bucketed by the top bits of their float64 pattern
#: (for floats >= 0 the bits order as the values): 256 buckets an octave.
AREA_SHIFT = 44


def area_keys(a):
    """The bucket of each area (``a >= 0``): its float64 bits shifted right."""
    return np.abs(np.asarray(a, dtype=np.float64)).view(np.int64) >> AREA_SHIFT


def patch_area_buckets(p, mu):
    """Buckets of this partition's kept faces' areas at ``mu``: keys, counts, sums.

    The areas stay on the patch for :func:`patch_areas_in` (the next pass of the
    same mu), which lets them go.
    """
    a = patch_kept_areas(p, mu)
    p._areas = (mu, a)
    return area_buckets(a)


def area_buckets(a):
    """The buckets (:func:`area_keys`) of areas ``a >= 0``: keys, counts, sums, by key."""
    if len(a) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    k = area_keys(a)
    k0 = int(k.min())
    # a few octaves of 256 buckets: counting beats sorting (np.unique)
    cnt = np.bincount(k - k0)
    sums = np.bincount(k - k0, weights=a)
    nz = np.flatnonzero(cnt)
    return nz + k0, cnt[nz].astype(np.int64), sums[nz]


def patch_areas_in(p, mu, keys):
    """The kept faces' areas at ``mu`` of this partition in the buckets ``keys`` (sorted)."""
    got = vars(p).pop("_areas", None)
    a = got[1] if got is not None and got[0] == mu else patch_kept_areas(p, mu)
    return a[_in_sorted(area_keys(a), keys)]


def patch_critical(p):
    """Largest cover mu of the owned vertices (the core's critical mu is the maximum)."""
    cover = np.full(len(p.gid), np.inf)
    if len(p.tri):
        np.minimum.at(cover, p.tri.ravel(), np.repeat(p.face_mu, 3))
    oc = cover[p.owned]
    oc = oc[np.isfinite(oc)]
    return float(oc.max()) if len(oc) else -np.inf

