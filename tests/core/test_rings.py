"""Chaining boundary half-edges into simple rings (shared by the core and the dask client)."""

from fractions import Fraction

import numpy as np
import pytest

import soid_geo
from soid_geo.core.boundary import chain_rings, extract_boundary


def _rings(org, seq, start):
    return [org[r].tolist() for r in np.split(seq, start[1:])]


def _canonical(rings):
    """Rings as sets of cycles: each rotated to start at its smallest vertex, sorted."""
    return sorted(r[int(np.argmin(r)):] + r[:int(np.argmin(r))] for r in rings)


def _loops(xy_loops):
    """Half-edges of closed loops given as vertex lists, chained loop after loop."""
    org = np.concatenate([np.asarray(v) for v in xy_loops])
    dst = np.concatenate([np.roll(v, -1) for v in xy_loops])
    return org, dst


def test_figure_eight_is_cut_into_two_rings():
    org = np.array([0, 1, 2, 0, 3, 4])
    dst = np.array([1, 2, 0, 3, 4, 0])
    succ = np.array([1, 2, 3, 4, 5, 0])
    xy = np.array([[0.0, 0.0], [1, 0], [1, 1], [-1, 0], [-1, -1]])
    seq, start, area = chain_rings(org, dst, succ, xy)
    assert _rings(org, seq, start) == [[0, 1, 2], [0, 3, 4]]
    assert area.tolist() == [0.5, 0.5]
    assert succ.tolist() == [1, 2, 3, 4, 5, 0]  # the input is not cut in place


def test_three_visits_and_nested_contacts():
    # One cycle: vertex 0 visited three times; inside the second piece vertex
    # 5 is visited twice (a contact nested in another).
    # 0-1-2 | 0-3-5-6-7-5-4 | 0-8-9
    xy = np.array([[0.0, 0], [2, 0], [1, 2], [-1, 2], [-2, 0], [-1, 1],
                   [-1.5, 1.8], [-0.5, 1.8], [0, -2], [1, -1]])
    org, dst = _loops([[0, 1, 2, 0, 3, 5, 6, 7, 5, 4, 0, 8, 9]])
    b = len(org)
    succ = (np.arange(b) + 1) % b
    seq, start, area = chain_rings(org, dst, succ, xy)
    got = _rings(org, seq, start)
    assert _canonical(got) == [[0, 1, 2], [0, 3, 5, 4], [0, 8, 9], [5, 6, 7]]
    # every ring simple, every half-edge once, each ring from its smallest half-edge
    assert all(len(set(r)) == len(r) for r in got)
    assert sorted(seq.tolist()) == list(range(b))
    assert all(seq[s] == seq[s:e].min() for s, e in zip(start, np.append(start[1:], b)))
    # the result does not depend on the labelling of the half-edges
    perm = np.random.default_rng(0).permutation(b)
    inv = np.argsort(perm)
    seq2, start2, area2 = chain_rings(org[perm], dst[perm], inv[succ[perm]], xy)
    assert _canonical(_rings(org[perm], seq2, start2)) == _canonical(got)
    assert sorted(area2.tolist()) == pytest.approx(sorted(area.tolist()), rel=1e-12)


def test_area_origins():
    # Far from the origin the plain shoelace cancels; relative to the ring's
    # first vertex it does not.  Both are what they say, formula for formula.
    rng = np.random.default_rng(3)
    xy = rng.random((7, 2)) * 10 + 1e6
    org, dst = _loops([[0, 1, 2, 3], [4, 5, 6]])
    succ = np.array([1, 2, 3, 0, 5, 6, 4])
    seq, start, rel = chain_rings(org, dst, succ, xy)
    _, _, absolute = chain_rings(org, dst, succ, xy, relative_area=False)
    for k, ring in enumerate(_rings(org, seq, start)):
        p = xy[ring]
        q = np.roll(p, -1, axis=0)
        plain = 0.5 * np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1])
        p0, q0 = p - p[0], q - p[0]
        shifted = 0.5 * np.sum(p0[:, 0] * q0[:, 1] - q0[:, 0] * p0[:, 1])
        assert absolute[k] == pytest.approx(plain, rel=1e-12, abs=0)
        assert rel[k] == pytest.approx(shifted, rel=1e-12, abs=0)
        exact = float(sum(Fraction(a) * Fraction(d) - Fraction(c) * Fraction(b)
                          for (a, b), (c, d) in zip(p.tolist(), q.tolist())) / 2)
        assert abs(rel[k] - exact) < 1e-9 * abs(exact) < abs(absolute[k] - exact)


def test_empty():
    e = np.zeros(0, dtype=np.int64)
    seq, start, area = chain_rings(e, e, e, np.zeros((0, 2)))
    assert len(seq) == len(start) == len(area) == 0


@pytest.mark.parametrize("seed", range(6))
def test_random_kept_faces_give_simple_closed_rings(seed):
    # Random face subsets: many pinched vertices and rings touching themselves.
    rng = np.random.default_rng(seed)
    cx = soid_geo.Diagram(rng.random((600, 2)))._full.cx
    keep = rng.random(cx.m) < 0.6
    bd = extract_boundary(cx, keep)
    B = bd.boundary_he
    org, dst = cx.he_org[B], cx.dst_of(B)
    # the successor as the core pairs it: turn through kept faces
    bnd = np.zeros(3 * cx.m, dtype=bool)
    bnd[B] = True
    nxt = cx.next_he(B)
    while not bnd[nxt].all():
        turn = ~bnd[nxt]
        nxt[turn] = cx.next_he(cx.twin[nxt[turn]])
    seq, start, area = chain_rings(org, dst, np.searchsorted(B, nxt), cx.xy)
    rings = np.split(seq, start[1:])
    assert len(rings) > 10
    assert sorted(seq.tolist()) == list(range(len(B)))
    for r in rings:
        assert len(np.unique(org[r])) == len(r)  # simple
        assert (dst[r] == org[np.roll(r, -1)]).all()  # chained and closed
    # the region's area: kept faces' minus nothing (holes negative)
    t = cx.xy[cx.tri[keep]]
    u, v = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    assert area.sum() == pytest.approx(0.5 * np.sum(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]))
    # extract_boundary's rings and areas are these, bit for bit
    assert [x.tolist() for x in bd.ring_vertices] == [org[r].tolist() for r in rings]
    assert np.array_equal(np.abs(bd.ring_area), np.abs(area))


def _chain_rings_reference(org, dst, succ, xy):
    """The former chaining, kept as the reference: cycle labels and pointer-jumping
    ranks (``permutation_cycles``) and full sorts, the whole cut search over all
    half-edges, areas from separate x and y gathers."""
    from soid_geo.core.boundary import permutation_cycles

    succ = np.array(succ, copy=True)
    while True:
        n_cyc, label, rank = permutation_cycles(succ)
        order = np.lexsort((rank, org, label))
        lo, vo = label[order], org[order]
        same = (lo[1:] == lo[:-1]) & (vo[1:] == vo[:-1])
        if not same.any():
            break
        grp_id = np.cumsum(np.concatenate([[True], ~same])) - 1
        rep = np.bincount(grp_id)[grp_id] > 1
        members, gid = order[rep], grp_id[rep]
        nxt = np.roll(members, -1)
        nxt[np.concatenate([gid[1:] != gid[:-1], [True]])] = members[
            np.concatenate([[True], gid[1:] != gid[:-1]])]
        pred = np.empty_like(succ)
        pred[succ] = np.arange(len(succ))
        succ[pred[nxt]] = members
    seq = np.lexsort((rank, label))
    counts = np.bincount(label, minlength=n_cyc)
    start = np.cumsum(counts) - counts
    o = xy[org[seq[start]]][label]
    a, b = xy[org] - o, xy[dst] - o
    area = 0.5 * np.bincount(label, weights=a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1], minlength=n_cyc)
    return seq, start, area


@pytest.mark.parametrize("seed", range(4))
def test_chaining_is_the_reference_bit_for_bit(seed):
    # Random kept faces: thousands of rings, pinches and rings cut at a vertex;
    # the one-pass ordering and the cut-ring reordering give the same
    # rings, in the same order, with the same areas, to the last bit.
    rng = np.random.default_rng(seed)
    cx = soid_geo.Diagram(rng.random((4000, 2)))._full.cx
    keep = rng.random(cx.m) < 0.55 + 0.1 * seed
    B = extract_boundary(cx, keep).boundary_he
    bnd = np.zeros(3 * cx.m, dtype=bool)
    bnd[B] = True
    nxt = cx.next_he(B)
    while not bnd[nxt].all():
        turn = ~bnd[nxt]
        nxt[turn] = cx.next_he(cx.twin[nxt[turn]])
    org, dst, succ = cx.he_org[B], cx.dst_of(B), np.searchsorted(B, nxt)
    got = chain_rings(org, dst, succ, cx.xy)
    want = _chain_rings_reference(org, dst, succ, cx.xy)
    n_ref_cycles = len(np.unique(soid_geo.core.boundary.permutation_cycles(succ)[1]))
    assert len(want[1]) > n_ref_cycles > 50  # rings were cut at pinched vertices
    for g, w in zip(got, want):
        assert g.dtype == w.dtype and np.array_equal(g, w)


def test_cycle_order():
    from soid_geo.core.boundary import cycle_order

    rng = np.random.default_rng(5)
    succ = rng.permutation(5000)
    seq, start = cycle_order(succ)
    rings = np.split(seq, start[1:])
    assert sorted(seq.tolist()) == list(range(5000))
    assert [r[0] for r in rings] == sorted(r.min() for r in rings)  # by smallest element
    for r in rings:  # each from its smallest element, following succ
        assert r[0] == r.min() and (succ[r] == np.roll(r, -1)).all()


@pytest.mark.parametrize("mu", [0.8, 1.0, 1.3])
def test_multipolygon_from_flat_rings_is_the_ring_by_ring_one(mu):
    # One call from offsets builds the same MultiPolygon, coordinate for
    # coordinate, as rings and polygons made one level at a time.
    import shapely

    from soid_geo.core.geometry import flat_rings_to_multipolygon

    xy = np.random.default_rng(1).random((3000, 2)) * 1e4 + 5e5
    f = soid_geo.Diagram(xy).reconstruct(mu)._flat
    assert len(f.length) >= f.n_parts > 20  # many parts (with holes at the larger mu)
    ring_id = np.repeat(np.arange(len(f.length)), f.length)
    lr = shapely.linearrings(xy[f.vertices], indices=ring_id)
    want = shapely.multipolygons(shapely.polygons(lr, indices=f.part))
    got = flat_rings_to_multipolygon(f.vertices, f.length, f.part, xy)
    assert shapely.to_wkb(got) == shapely.to_wkb(want)
    assert got.is_valid


def test_polygons_per_part_are_the_ring_by_ring_ones():
    import shapely

    from soid_geo.core.geometry import rings_to_polygons

    xy = np.random.default_rng(2).random((3000, 2)) * 1e4 + 5e5
    rings = soid_geo.Diagram(xy).reconstruct(1.3).rings
    assert sum(len(p) for p in rings) > len(rings) > 20
    flat = [r for p in rings for r in p]
    lr = shapely.linearrings(xy[np.concatenate(flat)],
                             indices=np.repeat(np.arange(len(flat)), [len(r) for r in flat]))
    want = shapely.polygons(lr, indices=np.repeat(np.arange(len(rings)), [len(p) for p in rings]))
    got = rings_to_polygons(rings, xy)
    assert len(got) == len(want)
    assert all(shapely.to_wkb(a) == shapely.to_wkb(b) for a, b in zip(got, want))
