"""The public core: :class:`Diagram` and its :class:`Reconstruction`.

A :class:`Diagram` validates and merges the input points, centres them,
triangulates once and precomputes every threshold.  :meth:`Diagram.reconstruct`
is then a threshold query: a new mu never recomputes the triangulation.
"""

import numpy as np

from . import messages
from .arrays import _workers, abs_max, column_bounds
from .boundary import extract_boundary, gap_components, points_in_ring
from .bridges import barred, bridge_faces
from .complex import SoidComplex
from .errors import DegenerateInputError, InvalidMuError, InvalidParameterError, InvalidPointsError
from .geometry import RingArrays
from .robust import (
    AUTO_FEW_POINTS,
    AUTO_MIN_POINTS,
    AUTO_NU0,
    AUTO_PAPER_MAX,
    AUTO_PAPER_UNCOVERED,
    NeighbourQuery,
    _undirected,
    area_stable_mu,
    edge_correction,
    face_areas,
    gap_share_at,
    judge,
    rescaled,
    robust_scale,
    wants_gap_share,
)
from .triangulation import spatial_order
from .tuning import (
    AUTO_MIN_HOLE,
    AUTO_MIN_PART,
    AUTO_MU_MIN,
    DEFAULT_OUTLIER_FACTOR,
    first_regular_mu,
)

__all__ = ["Diagram", "Reconstruction", "outline", "validate_mu", "check_number"]


def validate_mu(mu):
    """Return ``mu`` as a float, or ``"auto"``; raise :class:`InvalidMuError` otherwise.

    Examples
    --------
    >>> validate_mu("1.2"), validate_mu("auto")
    (1.2, 'auto')
    """
    if isinstance(mu, str):
        text = mu.strip().lower()
        if text == "auto":
            return "auto"
        try:
            mu = float(text)
        except ValueError:
            raise InvalidMuError.words(MU_REFUSED, value=mu) from None
    if isinstance(mu, bool) or not isinstance(mu, (int, float, np.integer, np.floating)):
        raise InvalidMuError.words(MU_REFUSED, value=mu)
    mu = float(mu)
    if not np.isfinite(mu) or mu <= 0:
        raise InvalidMuError.words(MU_REFUSED, value=mu)
    return mu


MU_REFUSED = "{p:mu} must be {r:mu}, got {value!r}"


def check_number(name, value, *, minimum=0.0, strict=False, what="a number"):
    """``value`` as a float when it is a real number >= ``minimum`` (> with ``strict``).

    Raises :class:`InvalidParameterError` naming the parameter ``name`` in
    the words of each shell (:mod:`soid_geo.core.messages`) otherwise:
    strings, booleans, NaN and infinities are refused, whatever their text.

    Examples
    --------
    >>> check_number("min_hole", 4)
    4.0
    >>> check_number("min_hole", "4")
    Traceback (most recent call last):
    ...
    soid_geo.core.errors.InvalidParameterError: min_hole must be a number >= 0, got '4' (a str)
    """
    # each shell's own wording of the rule where it has one (messages.RULES), else the bound
    bound = f"{what} {'>' if strict else '>='} {minimum:g}"
    rule = f"{{r:{name}}}" if name in messages.RULES else bound
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))
    if ok:
        number = float(value)
        ok = bool(np.isfinite(number) and (number > minimum if strict else number >= minimum))
    if not ok:
        kind = "" if isinstance(value, (int, float)) and not isinstance(value, bool) else (
            f" (a {type(value).__name__})")
        raise InvalidParameterError.words(
            "{p:%s} must be %s, got {value!r}{kind}" % (name, rule),  # noqa: UP031
            value=value, kind=kind)
    return number


def _validate_points(points):
    try:
        pts = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidPointsError(f"points must be an (n, 2) array of numbers: {err}") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        if pts.size == 0:
            raise InvalidPointsError("no points given: the input is empty")
        raise InvalidPointsError(
            f"points must be an (n, 2) array of x, y coordinates, got shape {pts.shape}"
        )
    if len(pts) == 0:
        raise InvalidPointsError("no points given: the input is empty")
    # min and max are NaN if any value is, +-inf if any is infinite: two
    # fast reductions before any per-row work.
    if not (np.isfinite(pts.min()) and np.isfinite(pts.max())):
        bad = ~np.isfinite(pts).all(axis=1)
        rows = np.flatnonzero(bad)
        raise InvalidPointsError(
            f"{len(rows)} point(s) have NaN or infinite coordinates (first at row {rows[0]}); "
            "drop or fix them first"
        )
    return pts


#: A point farther than this many times the spread of the others from their
#: median is left out of the diagram when keeping it would merge the others
#: (at double precision they would all be within the duplicate tolerance of
#: the extent it makes): one stray point never empties a layer.
FAR_FACTOR = 1e6


def _far_points(z):
    """(n,) bool: points that would swallow the others' precision (see FAR_FACTOR).

    Cheap in the usual case: only a layer spanning more than FAR_FACTOR
    times its median spread is looked at further.
    """
    n = len(z)
    none = np.zeros(n, dtype=bool)
    if n < 4:
        return none
    lo, hi = column_bounds(z)
    # The spread from an evenly strided sample (a few thousand points), so
    # the usual layer costs two reductions and a small median.
    sample = z[:: max(1, n // 8192)]
    med = np.median(sample, axis=0)
    ds = np.abs(sample - med).max(axis=1)
    spread = float(np.median(ds))
    if spread == 0.0:  # over half the points coincide: the rest's spread
        spread = float(np.median(ds[ds > 0])) if (ds > 0).any() else 0.0
    if spread == 0.0 or float((hi - lo).max()) <= FAR_FACTOR * spread:
        return none
    d = np.abs(z - med).max(axis=1)
    far = d > FAR_FACTOR * spread
    if far.all() or (~far).sum() < 3:
        return none
    # Left out only if keeping them merges points of the others that are
    # distinct on their own: a far but harmless point stays.
    rest = z[~far]
    rest = rest - (rest.min(axis=0) + rest.max(axis=0)) / 2.0
    full_cell = DUPLICATE_TOLERANCE * float(np.abs(z - (lo + hi) / 2.0).max())
    with_far = _cells_merge(rest, full_cell)
    if with_far is None:
        return none
    alone = _cells_merge(rest, DUPLICATE_TOLERANCE * (abs_max(rest) or 1.0))
    n_alone = len(rest) if alone is None else len(alone[0])
    return far if len(with_far[0]) < n_alone else none


#: Points closer than this fraction of the layer's extent are merged even
#: without ``snap``: below it double precision cannot orient their triangles.
DUPLICATE_TOLERANCE = 1e-12


def _cells_merge(xy, cell):
    """``(rep, vertex_of)`` for points grouped by identical cells ``round(xy / cell)``.

    ``None`` when every point has a cell of its own (the usual case).
    """
    n = len(xy)
    # A 64-bit mix of both cells (wrapping multiply by an odd constant, the
    # golden ratio in 64 bits): one sort of values shows whether any cell
    # repeats (usually none does), instead of a two-key lexsort.  Built by
    # blocks: no (n, 2) integer array.
    key = np.empty(n, dtype=np.int64)
    for s in range(0, n, 1 << 16):
        q = np.round(xy[s : s + (1 << 16)] / cell).astype(np.int64)
        np.add(q[:, 0] * np.int64(-7046029254386353131), q[:, 1], out=key[s : s + (1 << 16)])
    ks = np.sort(key)
    if not (ks[1:] == ks[:-1]).any():
        return None
    del ks
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    member = np.zeros(n, dtype=bool)
    member[1:] |= same
    member[:-1] |= same
    cand = order[member]
    # Exact groups among the candidates (a key collision is no duplicate).
    qc = np.round(xy[cand] / cell).astype(np.int64)
    by_cell = np.lexsort((cand, qc[:, 1], qc[:, 0]))
    cand, qc = cand[by_cell], qc[by_cell]
    new = np.concatenate([[True], (qc[1:] != qc[:-1]).any(axis=1)])
    root = np.arange(n)
    root[cand] = cand[np.flatnonzero(new)][np.cumsum(new) - 1]  # smallest index of the group
    is_rep = root == np.arange(n)
    return np.flatnonzero(is_rep), (np.cumsum(is_rep) - 1)[root]


def _merge(xy, snap):
    """Representatives of groups of coincident (or within ``snap``) points.

    Returns ``(rep, vertex_of)``: ``rep`` the input index of each distinct
    point (the smallest index of its group, ascending), ``vertex_of`` the
    distinct point of each input point; ``None`` when all points are
    distinct.
    """
    n = len(xy)
    if snap > 0:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import cKDTree

        pairs = cKDTree(xy).query_pairs(snap, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), (n, n))
        _, group = connected_components(graph, directed=False)
    else:
        # Exact duplicates, and points equal to within DUPLICATE_TOLERANCE of
        # the extent (same cell of that grid).
        return _cells_merge(xy, DUPLICATE_TOLERANCE * (abs_max(xy) or 1.0))
    first = np.full(group.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, group, np.arange(n))
    rep = np.sort(first)
    index_of_group = np.empty_like(first)
    index_of_group[np.argsort(first)] = np.arange(len(first))
    return rep, index_of_group[group]


def _collinear(xy):
    """Whether all points lie on one line, to within rounding."""
    scale = abs_max(xy) or 1.0
    mean = xy.mean(axis=0)
    # The 2x2 Gram matrix of the centred points (BLAS, by blocks: no
    # full-size temporaries) settles the common case: a spread off the best
    # line far above rounding.  Its eigenvalues are squared singular values,
    # so near the 1e-12 tolerance only the SVD is exact.
    gram = np.zeros((2, 2))
    for s in range(0, len(xy), 1 << 18):
        c = (xy[s : s + (1 << 18)] - mean) / scale
        gram += c.T @ c
    lam = np.linalg.eigvalsh(gram)
    if lam[0] > 1e-8 * lam[1]:
        return False
    sv = np.linalg.svd((xy - mean) / scale, compute_uv=False)
    return bool(sv[1] <= 1e-12 * sv[0] * np.sqrt(len(xy)))


def _build_complex(xy, backend, rounding_scale=None, alongside=None):
    """Triangulate distinct points, with a clear error for degenerate input."""
    if len(xy) < 3:
        raise DegenerateInputError(
            f"need at least 3 distinct points to outline a region, got {len(xy)}"
        )
    if _collinear(xy):
        raise DegenerateInputError(
            "all points lie on one line: they enclose no region "
            "(check the coordinate columns, or that the layer is not one road or transect)"
        )
    try:
        return SoidComplex(xy, backend, rounding_scale=rounding_scale, alongside=alongside)
    except DegenerateInputError:
        raise
    except Exception as err:  # Qhull's own errors on degenerate input
        if type(err).__name__ == "QhullError":
            raise DegenerateInputError(
                f"the points could not be triangulated (degenerate input): {err}"
            ) from None
        raise


#: From this many distinct points on, the k-nearest-neighbour query of
#: ``mu="auto"`` starts during the triangulation (:class:`NeighbourQuery`).
OVERLAP_MIN_POINTS = 1 << 16

#: A hole narrower than this many rounding units of the layer's extent (area
#: over perimeter) is flat: its corners are collinear to the coordinates'
#: precision, and it is closed.
FLAT_HOLE_ROUNDING = 64.0


def _flat_holes(xy, flat, ring_first, lengths, area):
    """(k,) bool: hole rings narrower than the coordinates' precision (area over perimeter)."""
    # Only hole rings can be flat holes: their vertices alone are gathered
    # (as complex numbers: x and y in one gather), each ring's perimeter
    # summed as over the whole array.
    holes = np.flatnonzero(area < 0)
    out = np.zeros(len(area), dtype=bool)
    if len(holes) == 0:
        return out
    hl = lengths[holes]
    first = np.cumsum(hl) - hl
    pos = np.repeat(ring_first[holes] - first, hl) + np.arange(int(hl.sum()))
    nxt = pos + 1
    nxt[first + hl - 1] = ring_first[holes]  # each ring closes on its first vertex
    z = np.ascontiguousarray(xy, dtype=np.float64).view(np.complex128).ravel()
    seg = z[flat[nxt]] - z[flat[pos]]
    perim = np.add.reduceat(np.sqrt(seg.real * seg.real + seg.imag * seg.imag), first)
    tol = FLAT_HOLE_ROUNDING * np.finfo(float).eps * (abs_max(xy) or 1.0) * perim
    out[holes] = np.abs(area[holes]) <= tol
    return out


#: Rounding allowance (share of the hull) between a region's area from the
#: ring chaining and the exact one :meth:`Reconstruction._judge` computes.
_AREA_MARGIN = 1e-6

#: Share of faces not kept above which free edges come from the complex's
#: interval table (built once) instead of the thresholds of those faces.
_FREE_TABLE_SHARE = 0.05


class _View:
    """A complex plus the maps between its vertices and the input points."""

    def __init__(self, cx, vertex_input, input_vertex, scale="nn", excluded=None):
        self.cx = cx
        self.vertex_input = vertex_input  # complex vertex -> input index
        self.input_vertex = input_vertex  # input index -> complex vertex or -1
        self.scale = scale  # "nn": the paper's radius; "knn": the robust scale
        self.excluded = excluded  # complex vertices left out (their faces barred)

    def auto_mu(self, mu_min):
        cx = self.cx
        cover = cx.cover_mu[np.isfinite(cx.cover_mu)]
        fs, fe = cx.free_edge_intervals()
        ns, ne, _ = cx.nonmanifold_intervals(mu_min)
        starts = np.concatenate([np.zeros(len(cover)), fs, ns])
        ends = np.concatenate([cover, fe, ne])
        return first_regular_mu(starts, ends, mu_min)


def _points_on_ring(pts, ring_xy, tol):
    """Whether each point lies within ``tol`` of the ring's edges (vectorised)."""
    a = ring_xy[None, :, :]
    ab = np.roll(ring_xy, -1, axis=0)[None, :, :] - a
    ap = pts[:, None, :] - a
    # a (near-)degenerate edge (|ab|^2 zero or subnormal, e.g. a point at 1e-310)
    # gives t = +-inf or nan: clipped to an end of the edge, which is the nearest point
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = np.clip((ap * ab).sum(axis=2) / (ab * ab).sum(axis=2), 0.0, 1.0)
    t = np.nan_to_num(t)
    gap = ap - t[:, :, None] * ab
    return (np.hypot(gap[:, :, 0], gap[:, :, 1]) <= tol).any(axis=1)


class Reconstruction:
    """The region at one mu: rings, labels, irregularities, geometry.

    Created by :meth:`Diagram.reconstruct`; not meant to be built directly.

    Attributes
    ----------
    mu : float
        The mu used.
    auto : bool
        Whether mu was chosen automatically.
    rings : list of lists of int arrays
        Per part ``[shell, hole, ...]``: indices into :attr:`Diagram.points`,
        shells counter-clockwise, holes clockwise, open rings.
    labels : (n,) int array
        Part index covering each input point, -1 where none does.  A point on
        two touching parts gets the lower part id.
    irregularities : dict
        ``n_free``, ``n_nonman``, ``n_uncov``, ``n_outliers``, ``n_dropped``
        (counts) and ``free_edges`` ((k, 2) input index pairs),
        ``nonmanifold_vertices``, ``uncovered_points``, ``outliers``,
        ``dropped_points`` (input indices).
    kept_triangles : (k, 3) int array
        Kept faces as input indices (counter-clockwise).
    kept_face_part : (k,) int array
        Part id of each kept face.
    kept_face_mu : (k,) float array
        Threshold of each kept face.
    parameters : dict
        The options in effect (mu, min_hole, min_part, outliers, ...).
    mu_rule : str
        Why this mu: ``"given"`` (a numeric mu), or for ``mu="auto"`` the
        criterion that decided (:data:`soid_geo.core.robust.MU_RULES`).
    scale : str
        The radius the thresholds divide by: ``"nn"`` (the paper's
        nearest-neighbour radius) or ``"knn"`` (the k-th-neighbour scale of
        ``mu="auto"`` on irregular layers; see :mod:`soid_geo.core.robust`).
    covered : float
        Share of the input points inside the region (label >= 0).
    n_outliers : int
        Input points left out as outliers (for ``mu="auto"``: gross outliers
        and the points of parts too small to count), see :attr:`outliers`.
    n_bridges : int
        Bridges across long gaps cut by ``mu="auto"`` (two parts the chosen
        mu joins by a few long faces; ``Diagram.reconstruct(bridges=)``), 0
        for a numeric mu.
    status : str
        ``"ok"`` when the region is sound, else why not
        (:data:`soid_geo.core.robust.STATUSES`); :attr:`warnings` says more.
    warnings : list of str
        One sentence per problem found; empty when ``status`` is ``"ok"``.
    """

    def __init__(self, diagram, mu, auto, rings, labels, irregularities, kept, parameters):
        self._diagram = diagram
        self._flat = rings
        self.mu = mu
        self.auto = auto
        self.mu_rule = parameters.get("mu_rule", "given")
        self.scale = parameters.get("scale", "nn")
        # ``labels`` may be a function giving ``(labels, irregularities)``: the
        # label pass, the fields read from it and the status then run on first
        # read (a new mu's polygons need none of them; same values either way).
        self._details = labels if callable(labels) else (labels, irregularities)
        self._judged = None  # (status, warnings), or how to judge them on first read
        self._kept = kept  # values, or functions computing them on first use
        self.parameters = parameters
        self._geometry = None

    def _detail(self, i):
        if callable(self._details):
            self._details = self._details()
        return self._details[i]

    @property
    def labels(self):
        """Part index covering each input point, -1 where none does ((n,) int)."""
        return self._detail(0)

    @property
    def irregularities(self):
        """Free edges, non-manifold vertices, uncovered, outlier and dropped points (dict)."""
        return self._detail(1)

    @property
    def covered(self):
        """Share of the input points inside the region (label >= 0)."""
        if "_covered" not in self.__dict__:
            labels = self.labels
            n = len(labels)
            self._covered = float((labels >= 0).sum() / n) if n else 0.0
        return self._covered

    @property
    def outliers(self):
        """Input points left out as outliers (sorted input indices)."""
        if "_outliers" not in self.__dict__:
            irr = self.irregularities
            out = irr["outliers"]
            if self.parameters.get("min_points"):
                out = np.union1d(out, irr["dropped_points"])
            self._outliers = out
        return self._outliers

    @property
    def n_outliers(self):
        """Number of input points left out as outliers."""
        return len(self.outliers)

    @property
    def n_bridges(self):
        """Number of bridges across long gaps cut (``mu="auto"`` only; 0 otherwise)."""
        return int(self.parameters.get("bridges_cut", 0))

    @property
    def status(self):
        """``"ok"`` when the region is sound, else why not (judged on first read)."""
        return self._verdict()[0]

    @property
    def warnings(self):
        """One sentence per problem found; empty when ``status`` is ``"ok"``."""
        return self._verdict()[1]

    def _verdict(self):
        if self._judged is None:
            return ("ok", [])
        if callable(self._judged[1]):  # (n_distinct, hull_area function): judge now
            n_distinct, hull_area = self._judged
            self._judge(n_distinct, hull_area())
        return self._judged

    def _kept_value(self, key):
        value = self._kept[key]
        if callable(value):
            value = self._kept[key] = value()
        return value

    @property
    def kept_triangles(self):
        """Kept faces as input indices ((k, 3) int, counter-clockwise)."""
        return self._kept_value("triangles")

    @property
    def kept_face_part(self):
        """Part id of each kept face ((k,) int)."""
        return self._kept_value("part")

    @property
    def kept_face_mu(self):
        """Threshold of each kept face ((k,) float)."""
        return self._kept_value("mu")

    @property
    def rings(self):
        """Per part ``[shell, hole, ...]``: input indices, shells CCW, holes CW, open rings."""
        return self._flat.lists()

    @property
    def ring_arrays(self):
        """The rings flat, no per-ring objects: ``(vertices, length, part)``.

        ``vertices``: input indices ring after ring (open rings, as
        :attr:`rings`); ``length``: vertices per ring; ``part``: part of each
        ring, non-decreasing, each part's shell first.

        Examples
        --------
        >>> import numpy as np
        >>> g = np.mgrid[0:4, 0:4].reshape(2, -1).T.astype(float)
        >>> v, length, part = Diagram(g).reconstruct(1.0).ring_arrays
        >>> length.tolist(), part.tolist()
        ([12], [0])
        """
        f = self._flat
        return f.vertices, f.length, f.part

    @property
    def n_parts(self):
        """Number of parts (polygons)."""
        return self._flat.n_parts

    @property
    def n_holes(self):
        """Number of holes over all parts."""
        return len(self._flat.length) - self._flat.n_parts

    @property
    def geometry(self):
        """The region as a valid shapely MultiPolygon, vertices from the input points."""
        if self._geometry is None:
            from .geometry import flat_rings_to_multipolygon

            f = self._flat
            self._geometry = flat_rings_to_multipolygon(
                f.vertices, f.length, f.part, self._diagram.points
            )
        return self._geometry

    def cartographic(self, *, grow=None, smooth=None):
        """The outline grown (area-unbiased) and/or smoothed, for maps and areas.

        Parameters
        ----------
        grow : bool, float or str, optional
            ``True``: push every ring outward by the offset that makes the
            area unbiased (about half a Delaunay triangle per boundary
            vertex, see docs/method.md); a number: that distance in
            coordinate units; ``"<k>x"``: k times the local spacing.  Capped
            at 0.45 times the gap to any other boundary: parts never merge,
            holes never close.
        smooth : bool or float, optional
            ``True`` (or a width in local spacings, default 1): a Gaussian
            filter along each ring, at most half the vertices, every covered
            point still covered.

        Returns
        -------
        CartographicOutline
            Same parts and holes as :attr:`rings`, new coordinates.

        Examples
        --------
        >>> import numpy as np
        >>> g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float)
        >>> r = Diagram(g).reconstruct(1.0)
        >>> r.geometry.area, round(r.cartographic(grow=True).geometry.area, 2)
        (81.0, 100.0)
        """
        from .cartography import CartographicOutline, cartographic_rings, parse_grow, parse_smooth

        key = (parse_grow(grow), parse_smooth(smooth))
        cache = self.__dict__.setdefault("_cartographic", {})
        if key not in cache:
            parts, info = cartographic_rings(
                self.rings, self._diagram.points, self.kept_triangles, self.labels,
                grow=grow, smooth=smooth)
            cache[key] = CartographicOutline(parts, info)
        return cache[key]

    def _judge(self, n_distinct, hull_area):
        """Set :attr:`status` and :attr:`warnings` (automatic or numeric mu alike)."""
        sizes = np.bincount(self.labels[self.labels >= 0], minlength=self.n_parts)
        # numpy only (no shapely: the core also runs in QGIS and in PL/Python)
        from .geometry import flat_rings_area

        f = self._flat
        # The rings' area from their chaining (the complex's centred frame)
        # differs from the exact one below by rounding only, far under
        # _AREA_MARGIN of the hull: where no rule can use the area (most
        # queries, e.g. 150k parts at 1M points) it is not recomputed.
        est = self._kept.get("area_estimate")
        if est is None or self.mu_rule == "capped" or (self.mu_rule == "given" and (
                wants_gap_share(est + _AREA_MARGIN * hull_area, hull_area))):
            # In the complex's frame, as hull_area (the points times 2**-exp: exact), so
            # their ratio is the share of the hull whatever the layer's units.
            area = flat_rings_area(np.arange(len(f.vertices)), f.length, np.ldexp(
                self._diagram.points[f.vertices], -self._diagram._exp)) if self.n_parts else 0.0
        else:  # judge() reads the area only for a capped or a given mu near the hull
            area = est
        gaps = None
        if self.mu_rule == "given" and wants_gap_share(area, hull_area):
            gaps = self._kept_value("gap_share")  # only where it can decide
        self._judged = judge(
            gaps=gaps,
            n_distinct=n_distinct,
            covered=self.covered,
            part_sizes=sizes,
            area=area,
            hull_area=hull_area,
            mu_rule=self.mu_rule,
            mu=self.mu,
        )

    def __repr__(self):
        irr = self.irregularities
        return (
            f"<Reconstruction mu={self.mu:.4g}{' (auto)' if self.auto else ''}: "
            f"{self.n_parts} part(s), {self.n_holes} hole(s), {irr['n_free']} free edge(s), "
            f"{irr['n_nonman']} non-manifold, {irr['n_uncov']} uncovered"
            f"{'' if self.status == 'ok' else ', status ' + self.status}>"
        )


class Diagram:
    """Sphere-of-influence diagram of a planar point set, built once.

    Parameters
    ----------
    points : (n, 2) array_like
        Planar coordinates (a metric projection for geographic data).
    snap : float, default 0
        Points closer than this (in coordinate units) are merged into one,
        whose position is the first of them.  Duplicates (equal to within
        1e-12 of the layer's extent) are always merged.  Merged points share
        a label.
    outlier_factor : float or None, default 4.0
        For ``mu="auto"``: a point whose nearest-neighbour radius exceeds this
        many times the median radius of its Delaunay neighbours is an
        outlier; outliers are left out, labelled -1 and reported, so one
        isolated point cannot drag the automatic mu towards the convex hull.
        ``None`` keeps every point.
    backend : str, default "auto"
        Triangulation backend (see :mod:`soid_geo.core.triangulation`).
    leave_out : (n,) bool array_like, optional
        Points to leave out of the diagram whatever mu (labelled -1 and
        reported as outliers), whose coordinates are not used and may be NaN:
        e.g. lon/lat strays beyond the hemisphere of the working projection
        (:func:`soid_geo.core.projection.conformal_frame`).

    Examples
    --------
    >>> import numpy as np
    >>> g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float)
    >>> d = Diagram(g)
    >>> round(d.critical_mu, 3)  # the diagonals of a unit grid
    0.707
    >>> r = d.reconstruct(mu=1.0)
    >>> r.n_parts, r.n_holes, r.geometry.area
    (1, 0, 81.0)
    """

    def __init__(
        self, points, *, snap=0.0, outlier_factor=DEFAULT_OUTLIER_FACTOR, backend="auto",
        leave_out=None,
    ):
        leave = None
        if leave_out is not None:
            raw = np.array(points, dtype=np.float64)
            leave = np.asarray(leave_out, dtype=bool)
            if leave.shape != raw.shape[:1] or raw.ndim != 2:
                raise InvalidParameterError(
                    f"leave_out must be one bool per point ({len(raw)}), got shape {leave.shape}")
            if (~leave).sum() < 1:
                raise InvalidPointsError("no points given: every point is left out")
            if not leave.any():
                leave = None
            else:  # stand-ins on a kept point: never a vertex, never labelled
                raw[leave] = raw[np.flatnonzero(~leave)[0]]
            points = raw
        pts = _validate_points(points)
        snap = check_number("snap", snap)
        if outlier_factor is not None:
            outlier_factor = check_number("outlier_factor", outlier_factor, minimum=1.0,
                                          strict=True)
        self.points = pts
        self.snap = float(snap)
        self.outlier_factor = outlier_factor
        # Work on the points times a power of two (np.ldexp: exact, no bit of
        # a coordinate changes, and mu is a ratio of lengths), brought to unit
        # size: every product downstream (squared lengths, cross products,
        # areas) then stays within float range at any magnitude, subnormal
        # 1e-310 or 1e300.  Results in source units are scaled back exactly.
        self._exp = int(np.frexp(abs_max(pts) or 1.0)[1])
        z = np.ldexp(pts, -self._exp)
        #: Points left out because they lie so far from the others that, at
        #: double precision, the others would merge (see :data:`FAR_FACTOR`).
        self.far = _far_points(z)
        self.notes = []
        bulk = None
        if self.far.any():
            first = int(np.flatnonzero(self.far)[0])
            self.notes.append(messages.render_template(
                messages.MESSAGES["far_points"], count=int(self.far.sum()), factor=FAR_FACTOR,
                row=first))
        if leave is not None:  # no note: the caller says why it left them out
            self.far |= leave
        self._left_out = leave
        if self.far.any():
            bulk = np.flatnonzero(~self.far)
            z = z[bulk]
        # Centre on the bounding box so UTM-sized coordinates keep precision,
        # then bring the centred points to unit size too (areas and squared
        # lengths of a small layer far from the origin must not underflow).
        lo, hi = column_bounds(z)
        offset = (lo + hi) / 2.0
        self.offset = np.ldexp(offset, self._exp)
        self._rounding = abs_max(z)
        xy = z  # in place: no second copy of the points
        xy -= offset
        del z
        inner = int(np.frexp(abs_max(xy) or 1.0)[1])
        np.ldexp(xy, -inner, out=xy)
        self._rounding = float(np.ldexp(self._rounding, -inner))
        self._exp += inner
        merged = _merge(xy, np.ldexp(self.snap, -self._exp))
        #: Points closer than about this are one point of the diagram.
        self.merge_tolerance = max(
            self.snap, float(np.ldexp(DUPLICATE_TOLERANCE * (abs_max(xy) or 1.0), self._exp))
        )
        # Number the distinct points along a Z-order curve: triangulating and
        # every later gather then touch memory nearly in order (several times
        # faster at 1M points).  Only internal numbering changes.
        order = spatial_order(xy if merged is None else xy[merged[0]])
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        if merged is None:  # all distinct: the permutation is the whole map
            rep, vertex_of = order, rank
        else:
            rep, vertex_of = merged[0][order], rank[merged[1]]
        cxy = xy[rep]
        del xy, order, rank, merged  # not held while the backend works
        # The triangulation runs on one core with the GIL released: the
        # k-nearest-neighbour query that mu="auto" needs (points only) runs
        # meanwhile on another and stops when the triangulation is done (a
        # numeric mu pays nothing after it; auto finishes the rest).
        query = None
        if len(cxy) >= OVERLAP_MIN_POINTS and _workers() > 1:
            query = NeighbourQuery(cxy)
        cx = _build_complex(cxy, backend, self._rounding, alongside=query)
        self._query = query
        del cxy
        if bulk is not None:  # back to input indices; far points have no vertex
            rep = bulk[rep]
            full = np.full(len(pts), -1, dtype=np.int64)
            full[bulk] = vertex_of
            vertex_of = full
        self._full = _View(cx, rep, self._absorb_orphans(cx, vertex_of))
        self._inliers = None
        self._robust = None
        self._scale = None
        self._edge = None
        self._auto_mu = {}
        self._auto_choice = {}

    def _absorb_orphans(self, cx, input_vertex):
        """Map input points whose vertex is in no face to the nearest vertex that is.

        A triangulator may leave a point that is within its own precision of
        another (or of a hull edge) out of every face; such a point is a
        near-duplicate, so it is merged like one, and the merge tolerance
        grows to say so.
        """
        orphan = ~np.isfinite(cx.cover_mu)
        if not orphan.any() or orphan.all():
            return input_vertex
        from scipy.spatial import cKDTree

        has = np.flatnonzero(~orphan)
        dist, j = cKDTree(cx.xy[has]).query(cx.xy[orphan])
        remap = np.arange(cx.n)
        remap[orphan] = has[j]
        self.merge_tolerance = max(self.merge_tolerance,
                                   float(np.ldexp(float(dist.max()) * (1 + 1e-9), self._exp)))
        out = input_vertex.copy()
        ok = out >= 0  # -1: left out by the outlier policy
        out[ok] = remap[out[ok]]
        return out

    # -- basic facts ---------------------------------------------------------
    @property
    def n_points(self):
        """Number of input points (before merging)."""
        return len(self.points)

    @property
    def backend(self):
        """Name of the triangulation backend used."""
        return self._full.cx.backend

    @property
    def triangles(self):
        """All Delaunay faces, counter-clockwise, as input indices ((m, 3) int)."""
        return self._full.vertex_input[self._full.cx.tri]

    @property
    def face_neighbours(self):
        """The face across each edge of each face ((m, 3) int, -1 on the convex hull).

        Edge k of face f runs from ``triangles[f, k]`` to ``triangles[f, (k + 1) % 3]``.

        Examples
        --------
        >>> import numpy as np
        >>> Diagram(np.array([[0., 0], [1, 0], [0, 1], [1, 1]])).face_neighbours.max().item()
        1
        """
        return self._full.cx.nb

    @property
    def face_mu(self):
        """Threshold of each Delaunay face: the mu from which it is kept ((m,) float)."""
        return self._full.cx.face_mu

    @property
    def radii(self):
        """Nearest-neighbour radius of each input point ((n,) float)."""
        iv = self._full.input_vertex
        return np.where(iv >= 0, np.ldexp(self._full.cx.r[iv], self._exp), np.nan)

    @property
    def critical_mu(self):
        """Smallest mu at which every point lies on a kept face (the paper's critical value)."""
        c = self._full.cx.cover_mu
        return float(c[np.isfinite(c)].max())

    def spectrum(self):
        """The mu-spectrum: sorted face thresholds.

        Examples
        --------
        >>> import numpy as np
        >>> Diagram(np.array([[0., 0], [1, 0], [0, 1]])).spectrum()
        array([0.70710678])
        """
        return np.sort(self._full.cx.face_mu)

    # -- outliers ------------------------------------------------------------
    @property
    def outliers(self):
        """(n,) bool: points the outlier policy leaves out for ``mu="auto"``."""
        view = self._inlier_view()
        return view.input_vertex < 0

    def _inlier_view(self):
        if self._inliers is None:
            full = self._full
            cx = full.cx
            if self.outlier_factor is None:
                self._inliers = full
            else:
                bad = cx.isolated_points(self.outlier_factor)
                self._inliers = full
                if bad.any():
                    # Outliers change their neighbours' Delaunay faces, so the
                    # inliers get a triangulation of their own, once (cached).
                    keep = np.flatnonzero(~bad)
                    try:
                        sub = _build_complex(cx.xy[keep], cx.backend, self._rounding)
                    except DegenerateInputError:
                        sub = None  # the inliers alone enclose nothing: keep all
                    if sub is not None:
                        new_of_old = np.full(cx.n, -1, dtype=np.int64)
                        new_of_old[keep] = np.arange(len(keep))
                        self._inliers = _View(
                            sub,
                            full.vertex_input[keep],
                            self._absorb_orphans(sub, np.where(
                                full.input_vertex >= 0, new_of_old[full.input_vertex], -1)),
                        )
        return self._inliers

    def _robust_view(self, exclude=True):
        """The full triangulation with thresholds on the k-th-neighbour scale (cached).

        With ``exclude``, gross outliers (see
        :func:`soid_geo.core.robust.robust_scale`) keep their vertices but
        their faces never enter, and they map to no vertex.
        """
        if self._robust is None:
            self._robust = {}
        if exclude not in self._robust:
            full = self._full
            knn = None
            # both sum over the Delaunay edges: the edge list made once
            edges = _undirected(full.cx) if self._edge is None or self._scale is None else None
            if self._edge is None:  # one neighbour query for the edges and the scale
                *self._edge, knn = edge_correction(full.cx, edges=edges, query=self._query)
                self._query = None  # its arrays now belong to the scale
            if self._scale is None:
                self._scale = robust_scale(full.cx, knn=knn, edges=edges)
            scale, gross = self._scale
            if not exclude or not gross.any():
                gross = None
            cx = rescaled(full.cx, scale, gross, self._edge, edges=edges)
            del edges
            iv = full.input_vertex
            if gross is not None:
                iv = iv.copy()
                ok = iv >= 0
                iv[ok & gross[np.maximum(iv, 0)]] = -1
            self._robust[exclude] = _View(cx, full.vertex_input, iv, "knn", gross)
        return self._robust[exclude]

    def _paper_regime(self, mu_min, exclude=True):
        """The paper's first regular mu when it is at most AUTO_PAPER_MAX, else None.

        A cheap test first (no outlier search, no new triangulation): in the
        paper's regime no point is left uncovered at AUTO_PAPER_MAX, outliers
        aside; a layer with more than AUTO_PAPER_UNCOVERED of its points
        uncovered there is not in it (uniform random points leave about 3 %).
        """
        if not self._paper_covered(mu_min):
            return None
        mu = self._view_auto_mu(self._inlier_view() if exclude else self._full, mu_min)
        return mu if mu <= max(AUTO_PAPER_MAX, mu_min) else None

    def _paper_covered(self, mu_min):
        """Whether at most AUTO_PAPER_UNCOVERED of the points are uncovered at AUTO_PAPER_MAX."""
        limit = max(AUTO_PAPER_MAX, mu_min)
        full = self._full
        return np.count_nonzero(full.cx.cover_mu > limit) <= AUTO_PAPER_UNCOVERED * full.cx.n

    def _settled(self, mu_min, exclude):
        """The area-stability rule on the paper's radius, from mu = max(1, mu_min); None if capped.

        For well-spread layers (every point covered by AUTO_PAPER_MAX) whose
        first regular mu comes late (an irregularity along a thin coast or
        neck): their radius is the right scale, and the k-th-neighbour one
        would bridge gaps up to about three spacings wide.
        """
        view = self._inlier_view() if exclude else self._full
        areas = getattr(view, "face_areas", None)
        if areas is None:
            areas = view.face_areas = face_areas(view.cx)
        nu, rule = area_stable_mu(view.cx.face_mu, areas, nu0=max(float(mu_min), 1.0))
        return None if rule == "capped" else nu

    def auto(self, *, mu_min=AUTO_MU_MIN, outliers="exclude"):
        """What ``mu="auto"`` chooses: ``(mu, rule, scale)``.

        The paper's rule where it stops early (the first regular mu, at most
        :data:`~soid_geo.core.robust.AUTO_PAPER_MAX`: ``rule="regular"``,
        ``scale="nn"``); on a well-spread layer whose first regular mu comes
        later, the area-stability rule on the paper's radius from mu = 1
        (``rule="settled"``, ``scale="nn"``); otherwise the area-stability
        rule on the k-th-neighbour scale (``rule`` ``"stable"``, ``"filled"``
        or ``"capped"``, ``scale="knn"``).  See :mod:`soid_geo.core.robust`.
        ``outliers="keep"`` makes the choice with every point.

        Examples
        --------
        >>> import numpy as np
        >>> g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float)
        >>> Diagram(g).auto()
        (1.0, 'regular', 'nn')
        >>> rng = np.random.default_rng(0)
        >>> mu, rule, scale = Diagram(rng.uniform(0, 1, (2000, 2))).auto()
        >>> rule, scale
        ('stable', 'knn')
        """
        if outliers not in ("exclude", "keep"):
            raise InvalidParameterError(f"outliers must be 'exclude' or 'keep', got {outliers!r}")
        exclude = outliers == "exclude"
        key = (float(mu_min), exclude)
        if key not in self._auto_choice:
            mu = self._paper_regime(key[0], exclude)
            settled = None
            # (a handful of points has no area to watch settle: the rules below)
            if mu is None and self._full.cx.n >= AUTO_FEW_POINTS and self._paper_covered(key[0]):
                settled = self._settled(key[0], exclude)
            if mu is not None:
                choice = (float(mu), "regular", "nn")
            elif settled is not None:
                choice = (float(settled), "settled", "nn")
            else:
                cx = self._robust_view(exclude).cx
                # mu_min above 1 moves the first mu tried by the same factor.
                nu, rule = area_stable_mu(
                    cx.face_mu, self._face_areas(), nu0=max(key[0], 1.0) * AUTO_NU0
                )
                choice = (nu, rule, "knn")
            self._auto_choice[key] = choice
        return self._auto_choice[key]

    def marks(self, *, mu_min=AUTO_MU_MIN):
        """The mus a spectrum marks (crit, auto, paper) and the automatic rule and scale.

        ``auto_mu`` is what ``mu="auto"`` chooses (:meth:`auto`), ``auto_rule``
        why, and ``auto_scale`` its scale: ``"nn"`` puts it on the spectrum's
        mu axis (the paper's radius), ``"knn"`` on the k-th-neighbour scale
        (``reconstruct(auto_mu, scale="knn")``).  ``paper_mu`` is the paper's
        rule, the first regular mu (:meth:`auto_mu`), always on the axis.  The
        accessor's, the CLI's and QGIS's spectrum columns of the same names.

        Examples
        --------
        >>> import numpy as np
        >>> rng = np.random.default_rng(0)
        >>> m = Diagram(rng.uniform(0, 1, (2000, 2))).marks()
        >>> m["auto_rule"], m["auto_scale"], m["paper_mu"] > m["auto_mu"]
        ('stable', 'knn', True)
        """
        mu, rule, scale = self.auto(mu_min=mu_min)
        return {"crit_mu": float(self.critical_mu), "auto_mu": float(mu), "auto_rule": rule,
                "auto_scale": scale, "paper_mu": float(self.auto_mu(mu_min=mu_min))}

    def _face_areas(self):
        """Unsigned area of each Delaunay face (cached)."""
        if getattr(self, "_areas", None) is None:
            self._areas = face_areas(self._full.cx)
        return self._areas

    # -- automatic mu --------------------------------------------------------
    def auto_mu(self, *, mu_min=AUTO_MU_MIN):
        """The paper's automatic mu: the first regular mu at or above ``mu_min``.

        This is the paper's rule on the paper's radius (the mu axis of
        :meth:`spectrum` and :meth:`profile`); ``mu="auto"`` keeps it only
        where it stops early, see :meth:`auto`.

        The smallest mu >= ``mu_min`` at which every point (outliers aside) is
        covered and there is no free edge and no non-manifold vertex, found
        from the intervals on which these irregularities exist.

        Examples
        --------
        >>> import numpy as np
        >>> g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float)
        >>> Diagram(g).auto_mu()
        1.0
        """
        return self._view_auto_mu(self._inlier_view(), mu_min)

    def _view_auto_mu(self, view, mu_min):
        mu_min = check_number("mu_min", mu_min, strict=True)
        key = (id(view), mu_min)
        if key not in self._auto_mu:
            self._auto_mu[key] = view.auto_mu(float(mu_min))
        return self._auto_mu[key]

    # -- queries -------------------------------------------------------------
    def reconstruct(
        self,
        mu="auto",
        *,
        min_hole=None,
        min_part=None,
        min_points=None,
        outliers=None,
        mu_min=AUTO_MU_MIN,
        scale="nn",
        bridges=None,
    ):
        """The region at ``mu``.

        Parameters
        ----------
        mu : float or "auto", default "auto"
            Scaling of the spheres of influence (positive; ``1`` is the
            paper's diagram), or "auto" for :meth:`auto`.
        min_hole : float, optional
            Close holes whose area is below ``min_hole * r**2``, r the mean
            nearest-neighbour radius on the hole's ring.  Default: off for a
            numeric mu (no hole is dropped), ``AUTO_MIN_HOLE`` (8) for "auto".
        min_part : float, optional
            Drop parts whose area is below ``min_part * r**2`` (r on the
            shell).  Default: off for numeric mu, ``AUTO_MIN_PART`` for "auto".
        outliers : {"exclude", "keep"}, optional
            Whether the outlier policy applies.  Default: "exclude" for "auto"
            and for ``scale="knn"``, "keep" for a numeric mu (the paper's
            diagram on all points).
        min_points : int, optional
            Drop parts with fewer points (their points are outliers).
            Default: off for a numeric mu, ``AUTO_MIN_POINTS`` (10) for "auto"
            on the k-th-neighbour scale.
        mu_min : float, default 1
            Lower bound for the automatic mu.
        scale : {"nn", "knn"}, default "nn"
            For a numeric mu: the radius thresholds divide by, the paper's
            nearest-neighbour radius or the k-th-neighbour scale that
            ``mu="auto"`` uses on irregular layers (gross outliers left out).
            ``reconstruct(r.mu, scale="knn", min_hole=8, min_points=10,
            bridges=True)`` repeats an automatic result whose ``r.scale`` is
            ``"knn"``.
        bridges : bool, optional
            Cut parts apart that are joined across a long gap by a few long
            faces (:mod:`soid_geo.core.bridges`); only on the
            k-th-neighbour scale.  Default: on for "auto" where it chose that
            scale, off for a numeric mu (the paper's diagram).

        Returns
        -------
        Reconstruction

        Examples
        --------
        >>> import numpy as np
        >>> g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float)
        >>> r = Diagram(g).reconstruct("auto")
        >>> r.mu, r.n_parts, int((r.labels >= 0).sum())
        (1.0, 1, 100)
        """
        mu = validate_mu(mu)
        auto = mu == "auto"
        if scale not in ("nn", "knn"):
            raise InvalidParameterError(f"scale must be 'nn' or 'knn', got {scale!r}")
        rule = "given"
        if outliers is None:  # the paper's diagram keeps every point
            outliers = "exclude" if auto or scale == "knn" else "keep"
        if outliers not in ("exclude", "keep"):
            raise InvalidParameterError(f"outliers must be 'exclude' or 'keep', got {outliers!r}")
        mu_min = check_number("mu_min", mu_min, strict=True)
        if auto:
            mu, rule, scale = self.auto(mu_min=mu_min, outliers=outliers)
        if min_points is None:
            min_points = AUTO_MIN_POINTS if auto and rule != "regular" else 0
        if isinstance(min_points, bool) or not (
            isinstance(min_points, (int, np.integer)) and min_points >= 0
        ):
            raise InvalidParameterError(f"min_points must be an integer >= 0, got {min_points!r}")
        if min_hole is None:
            min_hole = AUTO_MIN_HOLE if auto else 0.0
        if min_part is None:
            min_part = AUTO_MIN_PART if auto else 0.0
        min_hole = check_number("min_hole", min_hole)
        min_part = check_number("min_part", min_part)
        if bridges is None:
            bridges = auto and scale == "knn"
        if not isinstance(bridges, (bool, np.bool_)):
            raise InvalidParameterError(f"bridges must be True or False, got {bridges!r}")
        if bridges and scale != "knn":
            raise InvalidParameterError("bridges=True needs scale='knn' (the automatic scale)")
        n_cuts = 0
        if scale == "knn":
            view = self._robust_view(outliers == "exclude")
            if bridges:
                view, n_cuts = self._bridged_view(view, float(mu))
        else:
            view = self._inlier_view() if outliers == "exclude" else self._full
        params = {
            "mu": mu,
            "auto": auto,
            "min_hole": float(min_hole),
            "min_part": float(min_part),
            "outliers": outliers,
            "outlier_factor": self.outlier_factor,
            "snap": self.snap,
            "mu_min": float(mu_min) if auto else None,
            "mu_rule": rule,
            "scale": scale,
            "min_points": int(min_points),
            "bridges": bool(bridges),
            "bridges_cut": int(n_cuts),
        }
        rec = self._reconstruct_view(
            view, mu, auto, float(min_hole), float(min_part), params, int(min_points)
        )
        rec._judged = (view.cx.n, self._hull_area)  # judged on first read of the status
        return rec

    def _bridged_view(self, view, mu):
        """``view`` with the bridges across long gaps at ``mu`` barred, and how many (cached)."""
        cache = self.__dict__.setdefault("_bridged", {})
        key = (id(view), mu)
        if key not in cache:
            faces, n_cuts = bridge_faces(view.cx, mu)
            view.cx.__dict__.pop("_edge_table", None)  # rescaled's, for the search: done
            if n_cuts:
                view = _View(barred(view.cx, faces), view.vertex_input, view.input_vertex,
                             view.scale, view.excluded)
            cache[key] = (view, n_cuts)
        return cache[key]

    def _hull_area(self):
        """Area of the convex hull of the points (that of the triangulation)."""
        if getattr(self, "_hull", None) is None:
            self._hull = float(self._face_areas().sum())
        return self._hull

    def _reconstruct_view(self, view, mu, auto, min_hole, min_part, params, min_points=0):
        cx = view.cx
        keep = cx.face_mu <= mu
        bd = extract_boundary(cx, keep, mu)
        flat, ring_first = bd._flat, bd._start
        n_rings = len(ring_first)
        lengths = np.diff(np.append(ring_first, len(flat))).astype(np.int64)
        area = bd.ring_area
        ring_part = bd.ring_part
        drop_ring = np.zeros(n_rings, dtype=bool)
        drop_part = np.zeros(bd.n_parts, dtype=bool)
        if n_rings and (min_hole > 0 or min_part > 0):
            r_local = np.add.reduceat(cx.r[flat], ring_first) / lengths
            small = np.abs(area) < np.where(area < 0, min_hole, min_part) * r_local**2
            drop_ring = small & (area < 0)
            drop_part[ring_part[bd.part_shell]] = small[bd.part_shell]
        if min_points > 0 and bd.n_parts:
            # Points of a part (vertices split per fan): Euler's formula for a
            # triangulated disk with h holes, V = 1 - h + (F + B) / 2.
            nf = np.bincount(bd.face_part[keep], minlength=bd.n_parts)
            nb = np.bincount(bd.face_part[bd.boundary_he // 3], minlength=bd.n_parts)
            nh = np.bincount(ring_part, minlength=bd.n_parts) - 1
            drop_part |= 1 - nh + (nf + nb) // 2 < min_points
        if n_rings and (area < 0).any():
            # A hole of no area (a flat face removed between kept faces, its
            # corners collinear to rounding) is no hole: as a ring it would
            # make the polygon invalid.  Closed like a small hole.
            drop_ring |= _flat_holes(cx.xy, flat, ring_first, lengths, area)

        # int32 part ids (fewer than faces): half the memory of per-face int64.
        n_keep_parts = bd.n_parts - int(drop_part.sum())
        new_id = np.full(bd.n_parts, -1, dtype=np.int32)
        new_id[~drop_part] = np.arange(n_keep_parts)
        kf = np.flatnonzero(keep)
        face_new = new_id[bd.face_part[kf]] if len(kf) else np.zeros(0, np.int32)
        ok = face_new >= 0

        # Closed holes: whatever lies inside them (uncovered points, islands)
        # now belongs to the part around the hole.  The inside of a hole is
        # one component of the faces not kept, bordered by the twins of the
        # hole's half-edges and of the islands' shells: one labelling pass.
        island_drop = np.zeros(bd.n_parts, dtype=bool)
        merged_into = np.arange(n_keep_parts)
        closing = np.flatnonzero(drop_ring & ~drop_part[ring_part])
        gap = fill = None
        if len(closing):
            gap = gap_components(cx, keep)
            fill = np.full(cx.m, -1, dtype=np.int64)  # gap label -> part it now joins
            fill[gap[cx.twin[bd.ring_he[closing]] // 3]] = new_id[ring_part[closing]]
            live = np.flatnonzero(~drop_part)
            stw = cx.twin[bd.ring_he[bd.part_shell[live]]]
            host = np.where(stw >= 0, fill[gap[np.maximum(stw, 0) // 3]], -1)
            isl = host >= 0
            if isl.any():
                island_drop[live[isl]] = True
                merged_into[new_id[live[isl]]] = host[isl]
                for _ in range(8):  # an island in a hole of an island: follow
                    merged_into = merged_into[merged_into]

        # Surviving rings per part, shell first, as flat arrays (per-ring
        # Python objects only if ``rings`` is asked for: 200k parts at 1M).
        vin = view.vertex_input
        alive = ~drop_part & ~island_drop
        new_part = np.cumsum(alive) - 1
        is_shell = np.zeros(n_rings, dtype=bool)
        is_shell[bd.part_shell] = True
        take = (is_shell | ((area < 0) & ~drop_ring)) & alive[ring_part]
        sel = np.flatnonzero(take)
        # by part, its shell first, then ring: one sort of a unique key (no lexsort)
        sel = sel[np.argsort((ring_part[sel] * 2 + ~is_shell[sel]) * n_rings + sel)]
        sel_len = lengths[sel]
        pos = np.repeat(ring_first[sel] - (np.cumsum(sel_len) - sel_len), sel_len)
        pos += np.arange(len(pos))
        rings = RingArrays(vin[flat[pos]], sel_len, new_part[ring_part[sel]], int(alive.sum()))
        remap = np.arange(n_keep_parts)
        if island_drop.any():
            # Renumber labels to the surviving parts, order kept.
            remap = np.full(n_keep_parts, -1, dtype=np.int64)
            remap[new_id[alive]] = np.arange(int(alive.sum()))

        def details():
            """Labels and irregularities: on first use (a new mu's polygons need neither)."""
            # Labels: lowest surviving part id among each vertex's kept faces.
            big = np.iinfo(np.int32).max
            # Every face at a vertex is kept and in one part, or the vertex starts
            # a boundary half-edge in each fan of kept faces it has: so one face
            # per vertex, then the lowest part over its boundary half-edges.
            # part -> surviving id, big where none ([-1]: a face of no part);
            # read at the faces wanted only, not mapped over every face
            idmap = np.append(np.where(new_id >= 0, new_id, big), big).astype(np.int32)
            vf = cx.vertex_face
            lab = idmap[bd.face_part[np.maximum(vf, 0)]]
            lab[vf < 0] = big  # a vertex on no face
            b_org = bd.boundary_org
            lab[b_org] = big
            np.minimum.at(lab, b_org, idmap[bd.face_part[bd.boundary_he // 3]])
            in_dropped_part = np.zeros(cx.n, dtype=bool)
            in_dropped_part[cx.tri[kf[~ok]].ravel()] = True
            in_dropped_part &= lab == big
            if gap is not None:  # what lies in a closed hole joins the part around it
                nk = np.flatnonzero(~keep)
                into = fill[gap[nk]]
                sel = into >= 0
                vv = cx.tri[nk[sel]].ravel()
                pv = np.repeat(into[sel], 3)
                free = lab[vv] == big
                lab[vv[free]] = pv[free]
                if island_drop.any():
                    has = lab != big
                    lab[has] = merged_into[lab[has]]
            lab[lab == big] = -1
            if island_drop.any():
                lab = np.where(lab >= 0, remap[np.maximum(lab, 0)], -1)
            labels = np.full(self.n_points, -1, dtype=np.int64)
            has_v = view.input_vertex >= 0
            labels[has_v] = lab[view.input_vertex[has_v]]
            if not has_v.all() and rings.n_parts:
                self._label_left_out(labels, has_v, rings)
            return labels, self._irregularities(view, keep, mu, bd, lab, in_dropped_part)

        faces = kf[ok]
        # Built on first use: most queries never look at the kept faces, and
        # at 1M points they are a 6M-entry gather.
        kept = {
            "triangles": lambda: vin[cx.tri[faces]],
            "part": lambda: remap[merged_into[face_new[ok]]],
            "mu": lambda: cx.face_mu[faces],
            # The kept faces' gap share from the input points in the view's
            # (Z-)order: the same coordinates as points[kept_triangles], but
            # nearly sequential gathers (the input order is often shuffled).
            "gap_share": lambda: gap_share_at(self._view_points(view), cx.tri[faces]),
            # the surviving rings' signed areas as chained (shells +, holes -)
            "area_estimate": float(area[sel].sum()),
        }
        return Reconstruction(self, mu, auto, rings, details, None, kept, params)

    def _label_left_out(self, labels, has_v, rings):
        """Label in place the points left out of the diagram (outliers) inside a part.

        They belong to the part covering them, as the diagram's points do.
        """
        out = np.flatnonzero(~has_v if self._left_out is None
                             else ~has_v & ~self._left_out)  # stand-ins stay out
        e = -self._exp  # unit-sized coordinates: no overflow in the ring tests
        q = np.ldexp(self.points[out], e)
        tol = np.ldexp(self.merge_tolerance, e)
        for pid in range(rings.n_parts - 1, -1, -1):  # lowest id wins
            part = rings.part_rings(pid)
            shell = np.ldexp(self.points[part[0]], e)
            # Only points in the shell's box (grown by tol) can be inside
            # or on it: the ring tests (points x edges) run on those alone.
            near = np.flatnonzero(((q >= shell.min(axis=0) - tol)
                                   & (q <= shell.max(axis=0) + tol)).all(axis=1))
            if len(near) == 0:
                continue
            qn = q[near]
            inside = points_in_ring(qn, shell) | _points_on_ring(qn, shell, tol)
            for hole in part[1:]:
                hxy = np.ldexp(self.points[hole], e)
                inside &= ~points_in_ring(qn, hxy) | _points_on_ring(qn, hxy, tol)
            labels[out[near[inside]]] = pid

    def _view_points(self, view):
        """The input points of a view's vertices, in vertex order (cached on the view)."""
        pts = getattr(view, "points", None)
        if pts is None:
            pts = view.points = self.points[view.vertex_input]
        return pts

    def _irregularities(self, view, keep, mu, bd, lab, in_dropped_part):
        cx = view.cx
        vin = view.vertex_input
        nk = np.flatnonzero(~keep)
        if len(nk) > _FREE_TABLE_SHARE * cx.m:
            # Many faces not kept (a layer that is not blue noise): the edges
            # free on some interval of mu, sorted once by its start, are
            # looked up (free at mu: start <= mu < end), in half-edge order.
            start, end, he = cx.free_edge_table()
            first = he[: np.searchsorted(start, mu, side="right")]
            fh = np.sort(first[end[: len(first)] > mu])
        else:
            # Only an edge of a face that is not kept can be free: look at
            # those (whole rows of twins at once), each undirected edge once.
            tw = cx.twin.reshape(-1, 3)[nk]
            h = 3 * nk[:, None] + np.arange(3)
            keep_x = np.append(keep, False)
            cand = h[((tw < 0) | (h < tw)) & ~keep_x[np.where(tw >= 0, tw // 3, -1)]]
            fh = cand[cx.edge_mu(cand) <= mu]
        if view.excluded is not None:
            fh = fh[~(view.excluded[cx.he_org[fh]] | view.excluded[cx.dst_of(fh)])]
        free_edges = np.column_stack([vin[cx.he_org[fh]], vin[cx.dst_of(fh)]])
        nonman = vin[np.flatnonzero(bd.out_count >= 2)]
        uncovered = np.flatnonzero((lab < 0) & ~in_dropped_part)
        # Report every input point (duplicates included) by input index.
        iv = view.input_vertex
        # Masks over the vertices (and a False for -1, no vertex) instead of
        # np.isin's sort of every input index.
        mask = np.zeros(cx.n + 1, dtype=bool)
        mask[uncovered] = True
        uncov_in = np.flatnonzero(mask[iv])
        mask[:-1] = in_dropped_part
        dropped_in = np.flatnonzero(mask[iv])
        outl = np.flatnonzero(iv < 0)
        return {
            "n_free": len(free_edges),
            "n_nonman": len(nonman),
            "n_uncov": len(uncov_in),
            "n_outliers": len(outl),
            "n_dropped": len(dropped_in),
            "free_edges": free_edges,
            "nonmanifold_vertices": nonman,
            "uncovered_points": uncov_in,
            "outliers": outl,
            "dropped_points": dropped_in,
        }

    def profile(self, mus=None):
        """How parts, holes and irregularities change along mu.

        Parameters
        ----------
        mus : array_like, optional
            The mu values to evaluate.  Default: the critical and the
            automatic mu and 40 values spread geometrically between half the
            smaller and twice the larger of them.

        Returns
        -------
        dict of arrays
            ``mu``, ``n_parts``, ``n_holes``, ``n_free``, ``n_nonman``,
            ``n_uncov``, ``area`` (in coordinate units squared), sorted by mu.

        Examples
        --------
        >>> import numpy as np
        >>> g = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
        >>> p = Diagram(g).profile([0.4, 1.0])
        >>> p["n_parts"].tolist(), p["n_uncov"].tolist()
        ([0, 1], [36, 0])
        """
        if mus is None:
            lo = min(self.critical_mu, self.auto_mu())
            hi = max(self.critical_mu, self.auto_mu())
            mus = np.concatenate([np.geomspace(lo / 2, hi * 2, 40), [lo, hi]])
        mus = np.unique(np.array([validate_mu(m) for m in np.atleast_1d(mus)], dtype=float))
        cx = self._full.cx
        n_parts = np.zeros(len(mus), dtype=np.int64)
        n_holes = np.zeros(len(mus), dtype=np.int64)
        n_nonman = np.zeros(len(mus), dtype=np.int64)
        area = np.zeros(len(mus))
        tri = cx.xy[cx.tri]
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        face_area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])  # unit-sized units
        for i, mu in enumerate(mus):  # one vectorised pass per requested mu, ascending
            keep = cx.face_mu <= mu
            bd = extract_boundary(cx, keep, mu)  # parts carried up from the mu before
            n_parts[i], n_holes[i] = bd.n_parts, bd.n_holes
            n_nonman[i] = np.count_nonzero(bd.out_count >= 2)
            area[i] = face_area[keep].sum()
        # Free edges and uncovered points straight from their intervals.
        fs, fe = cx.free_edge_intervals()
        n_free = np.searchsorted(np.sort(fs), mus, side="right") - np.searchsorted(
            np.sort(fe), mus, side="right"
        )
        cover = np.sort(cx.cover_mu[self._full.input_vertex])
        n_uncov = len(cover) - np.searchsorted(cover, mus, side="right")
        return {
            "mu": mus,
            "n_parts": n_parts,
            "n_holes": n_holes,
            "n_free": n_free,
            "n_nonman": n_nonman,
            "n_uncov": n_uncov,
            "area": np.ldexp(area, 2 * self._exp),
        }


def outline(points, mu="auto", **kwargs):
    """The region of ``points`` at ``mu`` as a shapely MultiPolygon.

    Shorthand for ``Diagram(points).reconstruct(mu, ...).geometry``; keyword
    options of :class:`Diagram` and :meth:`Diagram.reconstruct` are accepted,
    and ``grow=`` / ``smooth=`` of :meth:`Reconstruction.cartographic`.
    The default ``mu="auto"`` chooses mu (:meth:`Diagram.auto`); ``mu=1`` is
    the paper's diagram.

    Examples
    --------
    >>> import numpy as np
    >>> g = np.mgrid[0:5, 0:5].reshape(2, -1).T.astype(float)
    >>> outline(g, mu=1.0).area
    16.0
    """
    dkeys = {"snap", "outlier_factor", "backend"}
    ckeys = {"grow", "smooth"}
    d = Diagram(points, **{k: v for k, v in kwargs.items() if k in dkeys})
    r = d.reconstruct(mu, **{k: v for k, v in kwargs.items() if k not in dkeys | ckeys})
    if kwargs.get("grow") or kwargs.get("smooth"):
        return r.cartographic(grow=kwargs.get("grow"), smooth=kwargs.get("smooth")).geometry
    return r.geometry
