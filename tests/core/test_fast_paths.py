"""Fast paths of the core against their plain definitions, bit for bit."""

import numpy as np
import pytest

from soid_geo.core.robust import gap_share, gap_share_at


@pytest.mark.parametrize("scale,offset", [(1.0, 0.0), (10.0, 5e5), (1e-200, 0.0), (1e200, 1e201)])
def test_gap_share_at_is_gap_share(scale, offset):
    rng = np.random.default_rng(7)
    pts = rng.random((400, 2)) * scale + offset
    pts[:5] *= 40  # a few far corners: faces that bridge a gap
    tri = rng.integers(0, 400, (900, 3))
    assert gap_share_at(pts, tri) == gap_share(pts[tri])
    assert gap_share_at(pts, tri[:0]) == gap_share(pts[tri[:0]]) == 0.0


def test_sphere_strays_is_the_plain_rule():
    # Distinct vectors by a lexsort and the tree in Z-order: the same strays as
    # np.unique(axis=0) and the tree in input order.
    from soid_geo.core.projection import _unit_vectors, sphere_strays
    from soid_geo.core.robust import AUTO_GROSS, knn_radius

    rng = np.random.default_rng(3)
    lon = np.concatenate([rng.uniform(24, 25, 3000), [2.35, 151.2, 151.2, -70.0, 0.0]])
    lat = np.concatenate([rng.uniform(60, 60.5, 3000), [48.9, -33.9, -33.9, -33.0, 0.0]])
    lon[:300], lat[:300] = lon[300:600], lat[300:600]  # exact duplicates
    uniq, inv = np.unique(_unit_vectors(lon, lat), axis=0, return_inverse=True)
    d = knn_radius(uniq)
    want = (d > AUTO_GROSS * np.median(d))[np.ravel(inv)]
    got = sphere_strays(lon, lat)
    assert np.array_equal(got, want) and 4 <= got.sum() <= 5


def test_knn_radius_with_a_pruning_bound_is_the_plain_query():
    # Past _KNN_SAMPLED points the queries are bounded by twice a sample's
    # median and the points beyond are asked again: the same distances.
    from scipy.spatial import cKDTree

    from soid_geo.core.robust import _KNN_SAMPLED, knn_radius

    rng = np.random.default_rng(11)
    xy = np.vstack([rng.random((_KNN_SAMPLED, 2)), rng.normal(0, 1e-3, (3000, 2)) + 0.5,
                    rng.random((40, 2)) * 50 + 10])  # clusters, and sparse points far out
    want = cKDTree(xy).query(xy, [6])[0][:, 0]
    got = knn_radius(xy)
    assert np.array_equal(got, want)
    assert (got > 4 * np.median(got)).sum() >= 40  # some were beyond the bound


@pytest.mark.parametrize("seed", range(3))
def test_free_edges_from_the_interval_table_are_the_thresholds_ones(seed, monkeypatch):
    # Free edges at a mu come from the complex's table of free intervals when
    # many faces are not kept, else from the thresholds of those faces: the
    # same edges in the same order at every mu (events and between).
    import soid_geo.core.diagram as dg
    from soid_geo import Diagram

    rng = np.random.default_rng(seed)
    xy = np.vstack([rng.random((1500, 2)), rng.normal(0, 0.01, (300, 2)) + 0.3])
    mus = np.concatenate([np.geomspace(0.4, 3, 25), Diagram(xy).spectrum()[::97]])
    got = {}
    for share in (-1.0, 2.0):  # always the table, never the table
        monkeypatch.setattr(dg, "_FREE_TABLE_SHARE", share)
        d = Diagram(xy)
        got[share] = [d.reconstruct(float(mu)).irregularities["free_edges"] for mu in mus]
    assert sum(len(f) for f in got[2.0]) > 100
    for a, b in zip(got[-1.0], got[2.0]):
        assert a.dtype == b.dtype and np.array_equal(a, b)


def _thomas(rng, n_parents=40, per=60):
    parents = rng.random((n_parents, 2))
    return (np.repeat(parents, per, axis=0) + rng.normal(0, 0.01, (n_parents * per, 2)))


def test_robust_scale_edges_and_rescaled_cover_are_the_plain_ones():
    # The edges of the robust scale's sums come from face-row masks (same
    # order as the half-edges, so the sums are bit for bit), and a rescaled
    # complex's cover_mu is computed on first use: the plain definitions.
    from soid_geo import Diagram
    from soid_geo.core.robust import _undirected, edge_correction, rescaled, robust_scale

    rng = np.random.default_rng(5)
    g = np.mgrid[0:40, 0:40].reshape(2, -1).T.astype(float)  # ties everywhere
    for xy in (_thomas(rng), np.vstack([g, g[rng.integers(0, len(g), 500)]])):
        cx = Diagram(xy)._full.cx
        h = np.arange(3 * cx.m)
        und = h[(cx.twin < 0) | (h < cx.twin)]
        o, d = _undirected(cx)
        assert np.array_equal(o, cx.he_org[und]) and np.array_equal(d, cx.dst_of(und))
        scale, gross = robust_scale(cx)
        # the edge list made once for both sums: the same values
        gain, u, kth = edge_correction(cx)
        shared = edge_correction(cx, edges=(o, d))
        assert all(np.array_equal(a, b) for a, b in zip(shared, (gain, u, kth)))
        for a, b in zip(robust_scale(cx, knn=kth, edges=(o, d)), (scale, gross)):
            assert np.array_equal(a, b)
        gross[::97] = True  # some excluded vertices: their faces never enter
        rc = rescaled(cx, scale, gross)
        want = np.full(cx.n, np.inf)
        np.minimum.at(want, cx.tri.ravel(), np.repeat(rc.face_mu, 3))
        assert np.array_equal(rc.cover_mu, want) and np.isinf(rc.face_mu).any()
        assert not np.array_equal(rc.cover_mu, cx.cover_mu)  # its own, not the original's


def test_status_from_the_chained_area_is_the_exact_areas():
    # A query's status reads the region's area from the ring chaining unless a
    # rule needs it (capped, or a given mu near the hull): the same status
    # and warnings as with the exact area, which it matches to rounding.
    from soid_geo import Diagram
    from soid_geo.core.geometry import flat_rings_area

    rng = np.random.default_rng(2)
    xy = np.vstack([_thomas(rng), rng.random((300, 2)) * 3])  # clusters and a sparse spread
    d = Diagram(xy)
    seen = set()
    for mu in ("auto", 0.9, 1.2, 2.0, 5.0, 50.0):
        for min_hole in (None, 8.0):
            r = d.reconstruct(mu, min_hole=min_hole)
            f = r._flat
            exact = flat_rings_area(np.arange(len(f.vertices)), f.length,
                                    np.ldexp(d.points[f.vertices], -d._exp))
            assert abs(r._kept["area_estimate"] - exact) <= 1e-12 * d._hull_area()
            status = (r.status, r.warnings)
            del r._kept["area_estimate"]  # the exact area, as before
            r._judge(d._inlier_view().cx.n if r.scale == "nn" else d._full.cx.n, d._hull_area())
            assert (r.status, r.warnings) == status
            seen.add(r.status)
    assert "near_hull" in seen and len(seen) >= 3  # a rule that reads the area, and others


def test_distinct_rows_is_the_full_lexsort():
    # One sort of x and a lexsort of the rows that share an x: the order of
    # np.lexsort and the same rows found equal (NaN equal to nothing).
    from soid_geo.core.projection import _distinct_rows

    rng = np.random.default_rng(4)
    v = rng.integers(0, 6, (5000, 3)).astype(float)  # many shared x, y and z
    v[::7, 1] = np.nan
    v[3::11] = v[5::11][: len(v[3::11])]  # whole rows repeated
    order, new = _distinct_rows(v)
    assert np.array_equal(order, np.lexsort((v[:, 2], v[:, 1], v[:, 0])))
    s = v[order]
    assert np.array_equal(new[1:], np.any(s[1:] != s[:-1], axis=1)) and new[0]


def _plain_strays(lon, lat):
    from scipy.spatial import cKDTree

    from soid_geo.core.projection import _unit_vectors
    from soid_geo.core.robust import AUTO_GROSS

    uniq, inv = np.unique(_unit_vectors(lon, lat), axis=0, return_inverse=True)
    d = cKDTree(uniq).query(uniq, [6])[0][:, 0]
    stray = d > AUTO_GROSS * np.median(d)
    return np.zeros(len(lon), bool) if 2 * stray.sum() >= len(uniq) else stray[np.ravel(inv)]


def test_sphere_strays_shown_absent_by_the_grid_count_is_the_plain_rule():
    # Past _STRAY_GRID_MIN distinct points a grid count may show there is no
    # stray (then no neighbour query is made): the same answer as the plain
    # rule on every layer, shown or not, strays or not.
    from soid_geo.core.projection import _STRAY_GRID_MIN, _no_strays, _unit_vectors, sphere_strays

    rng = np.random.default_rng(8)
    n = _STRAY_GRID_MIN + 5000
    uni = (rng.uniform(24, 25, n), rng.uniform(60, 60.5, n))
    parents = rng.uniform([24, 60], [25, 60.5], (60, 2))
    th = np.repeat(parents, n // 60 + 1, axis=0)[:n] + rng.normal(0, 0.01, (n, 2))
    g = np.mgrid[0:160, 0:160].reshape(2, -1).T * 0.002 + [-70.0, -33.0]
    grid = np.vstack([g, g[rng.integers(0, len(g), 8000)]])  # ties and 8000 duplicates
    lone = (np.append(uni[0], 25.04), np.append(uni[1], 60.25))  # far, but under 8x the median
    far = (np.append(uni[0], [2.35, 151.2]), np.append(uni[1], [48.9, -33.9]))
    shown = []
    for lon, lat in (uni, (th[:, 0], th[:, 1]), (grid[:, 0], grid[:, 1]), lone, far):
        got = sphere_strays(lon, lat)
        assert np.array_equal(got, _plain_strays(lon, lat))
        uv = np.unique(_unit_vectors(lon, lat), axis=0)
        shown.append(_no_strays(uv))
    assert shown[0] and not shown[-1]  # the count shows it on even layers, never with strays


@pytest.mark.parametrize("kind", ["thomas", "lattice", "duplicates", "outliers"])
def test_a_queries_labels_and_status_on_first_read_are_the_same_in_any_order(kind):
    # The label pass, the irregularities and the status run when first read
    # (a new mu's polygons need none of them): whatever is read first, the
    # same values; polygons alone leave them unread.
    from soid_geo import Diagram

    rng = np.random.default_rng(9)
    if kind == "thomas":
        xy = np.vstack([_thomas(rng), rng.random((300, 2)) * 3])
    elif kind == "lattice":
        xy = np.mgrid[0:40, 0:40].reshape(2, -1).T.astype(float)
    elif kind == "duplicates":
        base = rng.random((1500, 2))
        xy = np.vstack([base, base[:450]])  # 30 % stacked
    else:
        xy = np.vstack([rng.random((2000, 2)), rng.random((20, 2)) * 40 + 5])

    def fields(r, order):
        got = {}
        for name in order:
            got[name] = getattr(r, name)
        return got

    names = ["status", "warnings", "labels", "covered", "outliers", "n_outliers", "irregularities"]
    for mu, kw in [("auto", {}), (1.0, {}), (1.3, {"min_hole": 8.0}), (2.5, {"scale": "knn"})]:
        d = Diagram(xy)
        first = d.reconstruct(mu, **kw)
        wkb = first.geometry.wkb
        assert callable(first._details) and callable(first._judged[1])  # nothing read yet
        a = fields(first, names)
        b = fields(d.reconstruct(mu, **kw), names[::-1])
        c = d.reconstruct(mu, **kw)
        assert c.geometry.wkb == wkb and (c.n_parts, c.n_holes) == (first.n_parts, first.n_holes)
        c = fields(c, ["irregularities", "labels", "status"] + names)
        for got in (b, c):
            assert got["status"] == a["status"] and got["warnings"] == a["warnings"]
            assert np.array_equal(got["labels"], a["labels"]) and got["covered"] == a["covered"]
            assert np.array_equal(got["outliers"], a["outliers"])
            assert got["n_outliers"] == a["n_outliers"]
            for key, value in a["irregularities"].items():
                assert np.array_equal(got["irregularities"][key], value)
        # labels agree with the polygons they label
        lab = a["labels"]
        assert lab.max() < first.n_parts and a["covered"] == np.mean(lab >= 0)


@pytest.mark.parametrize("kind", ["thomas", "uniform", "lattice", "duplicates"])
def test_parts_carried_up_from_a_lower_mu_are_the_full_pass(kind):
    # A query's parts and boundary half-edges come from the last mu asked
    # below it (only the faces that entered since are joined): the same
    # rings, parts and face parts as the full pass, up, down and at the same
    # mu again.
    from soid_geo import Diagram
    from soid_geo.core.boundary import extract_boundary

    rng = np.random.default_rng(12)
    if kind == "thomas":
        xy = np.vstack([_thomas(rng), rng.random((300, 2)) * 3])
    elif kind == "uniform":
        xy = rng.random((4000, 2))
    elif kind == "lattice":
        xy = np.mgrid[0:50, 0:50].reshape(2, -1).T.astype(float)
    else:
        base = rng.random((2000, 2))
        xy = np.vstack([base, base[:600]])
    cx = Diagram(xy)._full.cx
    carried = 0
    for mu in [0.9, 1.0, 1.2, 1.2, 3.0, 1.1, 1.15, 0.5, 0.7, 60.0]:
        keep = cx.face_mu <= mu
        state = cx.__dict__.get("_parts_below")
        carried += state is not None and state[0] <= mu
        got, want = extract_boundary(cx, keep, mu), extract_boundary(cx, keep)
        for name in ("_flat", "_start", "ring_area", "ring_part", "part_shell", "face_part",
                     "boundary_he", "ring_he", "boundary_org", "out_count"):
            assert np.array_equal(getattr(got, name), getattr(want, name)), name
    assert carried >= 5


def test_largest_ring_per_part_is_the_lexsorts_first():
    # Each part's shell: the first ring of largest area, as np.lexsort((-area,
    # part)) ranks them (ties by index, NaN after every number), from scatters.
    from soid_geo.core.boundary import _largest_per_group

    rng = np.random.default_rng(13)
    for _ in range(500):
        n, k = int(rng.integers(1, 60)), int(rng.integers(1, 15))
        g = rng.integers(0, k, n)
        v = rng.choice([0.0, -0.0, 1.0, 2.5, -1.0, np.inf, -np.inf, np.nan], n)
        o = np.lexsort((-v, g))
        want = o[np.concatenate([[True], g[o][1:] != g[o][:-1]])]
        assert np.array_equal(_largest_per_group(g, v, k), want)


def test_next_and_previous_half_edge_are_the_table_lookups():
    from soid_geo.core.complex import _NEXT, _PREV, SoidComplex

    for dt in (np.int32, np.int64):
        h = np.arange(-3, 3000, dtype=dt)  # -1 (no twin) maps as it always did
        for got, table in ((SoidComplex.next_he(h), _NEXT), (SoidComplex.prev_he(h), _PREV)):
            want = h - h % 3 + table[h % 3]
            assert np.array_equal(got, want) and got.dtype == want.dtype


def _plain_kept_edges(cx, keep):
    """The kept faces' edges ``(u, v, length)``, each once, from the half-edges."""
    h = np.flatnonzero(np.repeat(keep, 3))
    t = cx.twin[h]
    h = h[(t < 0) | (h < t) | ~np.append(keep, False)[t // 3]]
    u, v = cx.he_org[h], cx.dst_of(h)
    d = cx.xy[u] - cx.xy[v]
    return u, v, np.maximum(np.hypot(d[:, 0], d[:, 1]), np.finfo(float).tiny)


def _plain_nearest_seed(edges, seed):
    """One Dijkstra over the edges at an unseeded vertex, on its own vertices."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    u, v, w = edges
    free = seed < 0
    sel = free[u] | free[v]
    u, v, w = u[sel], v[sel], w[sel]
    owner = seed.copy()
    if not len(u):
        return owner
    nodes, loc = np.unique(np.concatenate([u, v]), return_inverse=True)
    g = csr_matrix((w, (loc[:len(u)], loc[len(u):])), shape=(len(nodes), len(nodes)))
    src = np.flatnonzero(~free[nodes])
    if not len(src):
        return owner
    _, _, sources = dijkstra(g, directed=False, indices=src, min_only=True,
                             return_predecessors=True)
    hit = sources >= 0
    owner[nodes[hit]] = seed[nodes[sources[hit]]]
    return owner


def _bridge_layers():
    from .helpers import lattice
    from .test_auto_parts import _strips

    rng = np.random.default_rng(5)
    uniform = rng.random((3000, 2)) * 40
    geocoded = np.round(rng.random((3000, 2)) * 40)  # a street grid: ties everywhere
    geocoded[:900] = geocoded[900:1800]  # 30 % stacked
    gradient = rng.random((3000, 2)) ** [1.0, 3.0] * 40
    outliers = np.vstack([uniform[:2970], rng.random((30, 2)) * 4000 - 2000])
    ij = np.indices((50, 60)).reshape(2, -1).T
    return {"uniform": uniform, "thomas": _thomas(rng), "gradient": gradient,
            "geocoded": geocoded, "outliers": outliers, "strips": _strips(3.0, 0),
            "lattice": lattice(ij), "square": ij.astype(float)}


@pytest.mark.parametrize("kind", sorted(_bridge_layers()))
def test_bridge_sides_on_the_sorted_kept_graph_are_the_plain_search(kind, monkeypatch):
    # core.bridges grows sides over a CSR graph of the kept edges cut out per
    # search (not the edges' own subgraph): the same owner for every vertex
    # under any seeds (ties on lattices and grids included), the same cut.
    from soid_geo import Diagram
    from soid_geo.core import bridges

    d = Diagram(_bridge_layers()[kind])
    mu = d.auto()[0]
    cx = d._robust_view().cx
    keep = cx.face_mu <= mu
    fast = bridges._kept_graph(cx, keep, bridges._edge_table(cx))
    plain = _plain_kept_edges(cx, keep)
    rng = np.random.default_rng(1)
    for n_seeds, n_sides in [(2, 2), (40, 2), (300, 5), (cx.n // 2, 3), (cx.n, 1)]:
        seed = np.full(cx.n, -1)
        seed[rng.choice(cx.n, n_seeds, replace=False)] = rng.integers(0, n_sides, n_seeds)
        assert np.array_equal(bridges._nearest_seed(fast, seed), _plain_nearest_seed(plain, seed))
    got = bridges.bridge_faces(cx, mu)
    monkeypatch.setattr(bridges, "_kept_graph", lambda cx, keep, _: _plain_kept_edges(cx, keep))
    monkeypatch.setattr(bridges, "_nearest_seed", _plain_nearest_seed)
    want = bridges.bridge_faces(cx, mu)
    assert got[1] == want[1] and np.array_equal(got[0], want[0])
    if kind == "strips":
        assert got[1] >= 1


@pytest.mark.parametrize("kind", ["thomas", "uniform", "gradient", "outliers", "lattice"])
def test_bridge_levels_are_each_levels_own_components(kind):
    # core.bridges' grid levels come from one components pass at the lowest
    # level and small passes on the labels above: the same partition of the
    # vertices as a components pass over each level's kept faces on its own.
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from soid_geo import Diagram
    from soid_geo.core import bridges

    d = Diagram(_bridge_layers()[kind])
    mu = d.auto()[0]
    cx = d._robust_view().cx
    vf = bridges._first_faces(cx)
    levels, got = bridges._levels_ascending(cx, mu, 6, bridges.BRIDGE_STEP, vf)
    nbr = cx.twin.reshape(-1, 3) // 3
    f = np.repeat(np.arange(cx.m), 3)
    for level, labels in zip(levels, got):
        keep = cx.face_mu <= level
        j = (nbr.ravel() >= 0) & keep[f] & keep[np.maximum(nbr.ravel(), 0)]
        g = coo_matrix((np.ones(j.sum()), (f[j], nbr.ravel()[j])), shape=(cx.m, cx.m))
        comp = connected_components(g, directed=False)[1]
        want = np.where((vf >= 0) & keep[np.maximum(vf, 0)], comp[np.maximum(vf, 0)], -1)
        assert np.array_equal(labels < 0, want < 0)
        pairs = np.unique(np.column_stack([labels, want]), axis=0)
        assert len(pairs) == len(np.unique(labels)) == len(np.unique(want))
    assert len(np.unique(got[0])) > len(np.unique(got[-1]))  # components merged on the way


def test_join_labels_is_the_components_pass():
    # Labels joined on the touched ones alone (compact ids): the partition of
    # a components pass over every label, each label its component's smallest.
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from soid_geo.core.boundary import join_labels

    rng = np.random.default_rng(21)
    for n, k in [(1, 0), (5, 0), (10, 3), (200, 50), (2000, 1500), (3000, 6000)]:
        a = rng.integers(0, n, k).astype(np.int32)
        b = rng.integers(0, n, k).astype(np.int32)
        got = join_labels(n, a, b)
        comp = connected_components(coo_matrix((np.ones(k), (a, b)), shape=(n, n)),
                                    directed=False)[1]
        smallest = np.full(comp.max() + 1, n)
        np.minimum.at(smallest, comp, np.arange(n))
        assert got.dtype == np.int32 and np.array_equal(got, smallest[comp])


def test_parts_by_decreasing_area_are_the_lexsorts_order():
    from soid_geo.core.boundary import _by_decreasing

    rng = np.random.default_rng(22)
    for _ in range(300):
        n = int(rng.integers(0, 40))
        ids = rng.permutation(100)[:n]
        v = rng.choice([0.0, -0.0, 1.0, 2.5, np.inf, np.nan], 100) if rng.random() < 0.5 \
            else rng.random(100)
        assert np.array_equal(_by_decreasing(ids, v), ids[np.lexsort((ids, -v[ids]))])


def test_csr_pattern_from_scipys_kernel_is_the_public_conversions():
    # The private COO -> CSR counting sort (rows unsorted, duplicates kept)
    # against the public conversion (duplicates summed): the same neighbours
    # in every row, every entry kept.
    from soid_geo.core.boundary import _COO_KERNEL, _csr_pattern

    assert _COO_KERNEL is not None  # scipy >= 1.10 has it; the fallback is the public path
    rng = np.random.default_rng(23)
    for n, k in [(1, 0), (7, 20), (500, 3000)]:
        r, c = (rng.integers(0, n, k).astype(np.int32) for _ in range(2))
        fast, plain = _csr_pattern(r, c, n), _csr_pattern(r, c, n, kernel=None)
        assert fast[1][-1] == k
        for i in range(n):
            a, b = (ind[ptr[i]:ptr[i + 1]] for ind, ptr in (fast, plain))
            assert sorted(a.tolist()) == sorted(c[r == i].tolist())
            assert set(a.tolist()) == set(b.tolist())


def _as_if_threads_did(q, share, held=0):
    """Blocks of NeighbourQuery ``q`` done as its background threads do them:
    the first ``share`` of them finished, then ``held`` taken and not finished
    (a thread at the lowest priority that got no time)."""
    tree = q._make_tree()
    out = (q.off, q.u, q.kth)
    for _ in range(int(share * len(q._todo))):
        s = q._todo.pop()
        q._block(tree, s, out)
        q._finished.append(s)
    held = min(held, len(q._todo))
    for _ in range(held):
        q._todo.pop()
    return held


def _plain_neighbour_query(xy, k=12, knn=5):
    """NeighbourQuery's values from one query of all points in input order."""
    from scipy.spatial import cKDTree

    k = min(k, len(xy) - 1)
    d, i = cKDTree(xy, balanced_tree=False, compact_nodes=False).query(xy, k + 1)
    z = np.ascontiguousarray(xy, dtype=np.float64).view(np.complex128).ravel()
    c = np.add.reduce(z[i[:, 1:]], axis=1) / k - z
    nc = np.abs(c)
    with np.errstate(invalid="ignore", divide="ignore"):
        return nc / d[:, k], np.where(nc > 0, -c / nc, 0), d[:, min(knn, k)]


def _query_layers():
    rng = np.random.default_rng(29)
    uniform = rng.random((5000, 2)) * 1e3 + 5e5  # random input order, UTM-like
    stacked = uniform.copy()
    stacked[: 1500] = stacked[rng.integers(1500, 5000, 1500)]  # 30 % exact duplicates
    lattice = np.mgrid[0:70, 0:70].reshape(2, -1).T.astype(float)  # ties everywhere
    rng.shuffle(lattice)
    return {"uniform": uniform, "stacked": stacked, "lattice": lattice,
            "few": rng.random((6, 2)), "two": np.array([[0.0, 0.0], [1.0, 2.0]])}


@pytest.mark.parametrize("kind", sorted(_query_layers()))
def test_neighbour_query_is_one_plain_query_however_its_blocks_run(kind, monkeypatch):
    # The background threads' scheduling (blocks of any size, 1 to 3
    # threads, paused anywhere, a block held by a starved thread and done
    # again) never changes a bit of the offsets, directions and k-th distances.
    import time

    from soid_geo.core.robust import NeighbourQuery

    xy = _query_layers()[kind]
    want = _plain_neighbour_query(xy)

    def same(q):
        for got, w in zip(q.result(), want):
            assert np.array_equal(got, w, equal_nan=True)

    same(NeighbourQuery(xy))  # no thread at all
    for block in (1, 7, 300):
        for share, held in ((0.5, 0), (0.5, 2), (0, 1)):
            q = NeighbourQuery(xy, block=block)
            held = _as_if_threads_did(q, share, held)
            same(q)
            assert q._redone == held
    for threads in ("2", "4"):
        monkeypatch.setenv("SOID_GEO_THREADS", threads)
        for wait in (0.0, 0.02, 10.0):  # paused at once, part way, at the end
            q = NeighbourQuery(xy, block=64)
            q.start()
            end = time.monotonic() + wait
            while q._todo and time.monotonic() < end:
                time.sleep(0.002)
            q.pause()
            same(q)


def test_neighbour_query_pause_does_not_wait_for_its_threads(monkeypatch):
    # pause() only tells the threads to stop: a thread at the lowest priority
    # on a busy machine may take long to end its block; the caller (the
    # build, a numeric mu) goes on, and result() does that block itself.
    import threading

    from soid_geo.core.robust import NeighbourQuery

    xy = _query_layers()["uniform"]
    q = NeighbourQuery(xy, block=1000)
    gate = threading.Event()
    real = q._make_tree
    caller = threading.current_thread()

    def held_tree():  # the background thread's tree: held until we say (never forever)
        if threading.current_thread() is not caller:
            gate.wait(60)
        return real()

    q._make_tree = held_tree
    q.start()
    q.pause()
    thread = q._threads[0]
    assert thread.is_alive()  # still held: pause did not wait
    for got, w in zip(q.result(), _plain_neighbour_query(xy)):
        assert np.array_equal(got, w)
    gate.set()
    thread.join()


@pytest.mark.parametrize("kind", ["uniform", "gradient", "outliers", "lattice"])
def test_neighbour_query_run_during_the_build_is_the_plain_query(kind, monkeypatch):
    # mu="auto"'s k-NN query starts in a thread during the triangulation and
    # stops when it is done; the rest is done on first use: the same
    # correction, scale and automatic result as the query made at once,
    # wherever the thread stopped (nothing, part, all of it).
    import soid_geo.core.diagram as dg
    from soid_geo import Diagram
    from soid_geo.core.robust import NeighbourQuery, edge_correction

    xy = _bridge_layers()[kind]
    monkeypatch.setattr(dg, "OVERLAP_MIN_POINTS", 0)
    monkeypatch.setattr(dg, "_workers", lambda: 2)
    d = Diagram(xy)
    assert isinstance(d._query, NeighbourQuery)
    cx = d._full.cx
    plain = edge_correction(cx)
    for share in (0, 1 / 3, 1):
        q = NeighbourQuery(cx.xy, block=256)
        _as_if_threads_did(q, share)
        for got, want in zip(edge_correction(cx, query=q), plain):
            assert np.array_equal(got, want)
    r = d.reconstruct()
    assert (d._query is None) == (r.scale == "knn")  # used (then dropped) on that scale only
    monkeypatch.setattr(dg, "OVERLAP_MIN_POINTS", 1 << 62)
    plain_d = Diagram(xy)
    assert plain_d._query is None
    want = plain_d.reconstruct()
    assert (r.mu, r.mu_rule, r.n_parts) == (want.mu, want.mu_rule, want.n_parts)
    assert r.geometry.wkb == want.geometry.wkb and np.array_equal(r.labels, want.labels)


@pytest.mark.parametrize("kind", sorted(_bridge_layers()))
def test_rescaled_thresholds_from_each_edge_once_are_the_faces_own(kind):
    # robust.rescaled computes each edge's threshold once (not per face):
    # the same face thresholds as the faces' own edges, bit for bit, with
    # and without the edge correction, outliers barred or not.
    from soid_geo import Diagram
    from soid_geo.core.robust import rescaled

    d = Diagram(_bridge_layers()[kind])
    view = d._robust_view()
    cx = d._full.cx
    scale, gross = d._scale
    from soid_geo.core.robust import _undirected

    for edge, excluded, edges in [(d._edge, gross if gross.any() else None, None),
                                  (None, None, None), (d._edge, None, _undirected(cx))]:
        out = rescaled(cx, scale, excluded, edge, edges=edges)
        em = out._face_edge_mu(out._scaled_points(), slice(0, cx.m))
        want = np.maximum(np.maximum(em[:, 0], em[:, 1]), em[:, 2])
        if excluded is not None:
            want[excluded[cx.tri].any(axis=1)] = np.inf
        assert np.array_equal(out.face_mu, want)
        h = np.arange(3 * cx.m)
        assert np.array_equal(out.edge_mu(h).reshape(-1, 3), em)
        # the edge table it leaves for the bridge search: the plain one, the same thresholds
        from soid_geo.core import bridges

        eh, eu, ev, emu = out.__dict__["_edge_table"]
        plain = (cx.twin > h) | (cx.twin < 0)
        assert np.array_equal(eh, np.flatnonzero(plain))
        assert np.array_equal(eu, cx.he_org[eh]) and np.array_equal(ev, cx.dst_of(eh))
        assert np.array_equal(emu, out.edge_mu(eh))
        assert all(a is b for a, b in zip(bridges._edge_table(out), (eh, eu, ev)))
    assert view.cx.face_mu is not None


def _plain_near_merge(cx, keep, vl, sides, merge, bound):
    """The region around a merge and its distances to each side, on the whole kept graph."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    u, v, w = _plain_kept_edges(cx, keep)
    g = csr_matrix((np.concatenate([w, w]), (np.concatenate([u, v]), np.concatenate([v, u]))),
                   shape=(cx.n, cx.n))
    dist = dijkstra(g, directed=True, indices=merge, min_only=True)
    reg = np.flatnonzero(np.isfinite(dist) & (dist <= bound))
    lab = vl[reg]
    src = np.flatnonzero((lab == sides[0]) | (lab == sides[1]))
    d0 = dijkstra(g[reg][:, reg], directed=True, indices=src[lab[src] == sides[0]], min_only=True)
    d1 = dijkstra(g[reg][:, reg], directed=True, indices=src[lab[src] == sides[1]], min_only=True)
    hit = np.isfinite(np.minimum(d0, d1))
    return reg[hit], d0[hit], d1[hit]


@pytest.mark.parametrize("whole", [True, False])
@pytest.mark.parametrize("kind", sorted(_bridge_layers()))
def test_bridge_sides_near_a_merge_are_the_plain_search(kind, whole, monkeypatch):
    # core.bridges grows a candidate's sides only within a graph distance of
    # its merge, found from a straight-line bound in rounds of neighbours and
    # searched on that small graph: the same region as two Dijkstras on the
    # whole kept graph, each vertex to a nearest side (either one on a tie);
    # on the whole kept graph (small layers) or each region's own (large).
    from soid_geo import Diagram
    from soid_geo.core import bridges

    if not whole:
        monkeypatch.setattr(bridges, "_WHOLE_GRAPH_POINTS", 0)

    d = Diagram(_bridge_layers()[kind])
    mu = d.auto()[0]
    cx = d._robust_view().cx
    keep = cx.face_mu <= mu
    work = bridges._Scratch(cx, keep, bridges._edge_table(cx))
    vf = bridges._first_faces(cx)
    lowest = bridges._levels_ascending(cx, mu, 6, bridges.BRIDGE_STEP, vf)[1][0]
    r = 2 * mu * np.asarray(cx.r, dtype=float)
    rng = np.random.default_rng(4)
    scattered = rng.integers(-1, 8, cx.n).astype(np.int32)  # sides everywhere: many ties
    for reach, n_merge, vl in [(2.0, 2, lowest), (8.0, 30, scattered), (32.0, 5, lowest),
                               (np.inf, 10, lowest), (np.inf, 40, scattered)]:
        labels = np.unique(vl[vl >= 0])
        sides = rng.choice(labels, 2, replace=False) if len(labels) > 1 else (labels[0], 99)
        merge = np.unique(rng.choice(np.flatnonzero(np.isin(vl, sides)), n_merge))
        got = bridges._near_merge(cx, keep, r, vl, sides, merge, reach, work)
        side = work.owner[got].copy()
        work.clear(got)
        assert (work.owner == -1).all() and (work.graph is not None) == whole
        if not whole:
            assert not work.seen.any() and not work.near.any() and (work.loc == -1).all()
        want, d0, d1 = _plain_near_merge(cx, keep, vl, sides, merge,
                                         reach * np.median(r[merge]))
        assert np.array_equal(got, want)
        assert np.all(np.where(side == 0, d0 <= d1, d1 <= d0))
        assert np.array_equal(side[d0 < d1], np.zeros((d0 < d1).sum()))
        assert np.array_equal(side[d1 < d0], np.ones((d1 < d0).sum()))


@pytest.mark.parametrize("whole", [True, False])
@pytest.mark.parametrize("kind", sorted(_bridge_layers()))
def test_bridge_reach_unbounded_is_the_whole_part_growth(kind, whole, monkeypatch):
    # With no bound on the reach, a candidate's sides grow over the whole part
    # (the rule before session 6): the same cut as the nearest-seed search
    # over all kept edges from the two whole sides.
    from soid_geo import Diagram
    from soid_geo.core import bridges

    if not whole:
        monkeypatch.setattr(bridges, "_WHOLE_GRAPH_POINTS", 0)
    d = Diagram(_bridge_layers()[kind])
    mu = d.auto()[0]
    cx = d._robust_view().cx
    got = bridges.bridge_faces(cx, mu, reach=np.inf)
    kept = bridges._kept_graph(cx, cx.face_mu <= mu, bridges._edge_table(cx))

    def whole(cx_, keep, r, vl, sides, merge, reach, work):
        two = np.full(cx.n, -1, dtype=np.int64)
        two[vl == sides[0]] = 0
        two[vl == sides[1]] = 1
        own = bridges._nearest_seed(kept, two)
        at = np.flatnonzero(own >= 0)
        work.owner[at] = own[at]
        return at

    monkeypatch.setattr(bridges, "_near_merge", whole)
    want = bridges.bridge_faces(cx, mu)
    assert got[1] == want[1] and np.array_equal(got[0], want[0])
    if kind == "strips":
        assert got[1] >= 1


def test_bridge_graph_both_ways_is_the_public_conversion():
    # The side searches' graph by scipy's COO-to-CSR kernel alone (rows not
    # sorted): the same matrix as the public conversion.
    from soid_geo.core import bridges

    rng = np.random.default_rng(8)
    u = rng.integers(0, 300, 2000)
    v = (u + rng.integers(1, 299, 2000)) % 300
    key = np.unique(np.minimum(u, v) * 300 + np.maximum(u, v))  # each edge once
    u, v, w = key // 300, key % 300, rng.random(len(key))
    fast = bridges._both_ways(u, v, w, 300)
    plain = bridges._both_ways(u, v, w, 300, kernel=None)
    assert (fast != plain).nnz == 0 and fast.nnz == plain.nnz == 2 * len(key)
    assert (fast != fast.T).nnz == 0
