"""Cheaper scales and edge sides for ``mu="auto"`` than the 13-nearest-neighbour query (tried).

``robust.edge_correction``'s 13-NN query (the 5th-neighbour scale and the
12-neighbour centroid that finds a part's edge) is the largest single cost of
``mu="auto"`` at 1M points.  Session 5 (#12 part 4) measured definitions that
need no query, or a smaller one, through the quality harness on the same
points as soid auto; none was kept (docs/method.md, "Tried and not kept: a
cheaper scale").  Variants (``--variants``):

``remeasured``
    the 13-NN definition itself with its two offsets measured again on the
    two-strips sample of :func:`calibrate` (0.178 and 0.406 instead of 0.18 and
    0.44): how far the scores move when nothing but a constant does.
``ring``
    no query at all.  Scale: a winsorised geometric mean of each point's
    incident Delaunay edge lengths (start at the log of their arithmetic mean,
    which a near-duplicate's short edge barely moves; then rounds of the mean
    of log lengths clipped to a factor 3 around the point's estimate), averaged
    over the point and its near neighbours (edges within twice the estimate),
    times the constant that gives the 5th-neighbour scale's 99th percentile of
    face thresholds inside uniform random points.  Edge side: the 1-ring offset
    vectors (sum of the near edges' vectors) averaged over the point and its
    near neighbours, over the sum of their lengths; holes closed below 12 s^2
    (8 on the 5th-neighbour scale).
``ring_max16``
    the same, the correction up to 1.6 instead of sqrt(2).
``ring_scale`` / ``ring_edge``
    only the ring's scale (the 12-neighbour edge side kept), or only its edge
    side (the 5th-neighbour scale kept).
``median_edge`` / ``median_ring`` / ``fifth_ring``
    an order statistic of the point's incident Delaunay edge lengths as the
    scale (their upper median, or the 5th shortest), times the constant matched
    as the ring's; with the 12-neighbour edge side (``median_edge``) or the
    ring's; holes closed below 12 s^2.
``knn6``
    one 6-NN query (0.7x of the 13-NN's cost): the 5th-neighbour scale as now
    and the 5 neighbours' centroid, its offset vector averaged over the point
    and its Delaunay neighbours within 1.5 times its scale; the isolated-point
    fade on the raw offset.

    python -m benchmarks.quality.cheap_scale --jobs 2              # every variant, 270 runs
    python -m benchmarks.quality.cheap_scale --variants ring --seeds 0
    python -m benchmarks.quality.cheap_scale --calibrate           # the constants, printed
    python -m benchmarks.quality.cheap_scale --time 1000000        # cost at 1M uniform points
"""

from __future__ import annotations

import functools

import numpy as np

from soid_geo.core import robust
from soid_geo.core.arrays import run_blocks
from soid_geo.core.complex import _BLOCK, SoidComplex
from soid_geo.core.robust import _undirected

VARIANTS = ("remeasured", "ring", "ring_max16", "ring_scale", "ring_edge", "knn6",
            "median_edge", "median_ring", "fifth_ring")
#: Clip half-width of a point's log edge lengths around its estimate, and rounds.
RING_CLIP, RING_ITERS = float(np.log(3.0)), 4
#: Edges within this many times a point's estimate are its near edges.
RING_NEAR = 2.0
#: Holes closed below this many s^2 on the ring's scale.
RING_MIN_HOLE = 12.0
#: Delaunay neighbours within this many 5th-neighbour distances smooth the 6-NN edge side.
KNN6_NEAR = 1.5
KNN6_FADE, KNN6_ALONE = 0.70, 0.85


def _both_ends(o, d, n, wo, wd=None):
    """Per point, the sum over its edges of ``wo`` (at end o) and ``wd`` (at end d)."""
    return np.bincount(o, wo, n) + np.bincount(d, wo if wd is None else wd, n)


def _gain(off, raw, edges, n, inside, at, fade, alone, edge_max):
    """The correction minus 1, as ``robust.edge_correction`` makes it from an offset."""
    o, d = edges
    ramp = np.clip((off - inside) / (at - inside), 0.0, 1.0)
    fd = np.clip((alone - raw) / (alone - fade), 0.0, 1.0)
    lf = np.log1p((edge_max - 1.0) * ramp * fd)
    cnt = np.bincount(o, minlength=n) + np.bincount(d, minlength=n) + 1
    return np.expm1((_both_ends(o, d, n, lf[d], lf[o]) + lf) / cnt) * fd


def ring(cx, edges):
    """``(log scale, offset, offset vector)`` of every point from its Delaunay edges only."""
    o, d = edges
    n = cx.n
    z = np.ascontiguousarray(cx.xy, dtype=np.float64).view(np.complex128).ravel()
    dz = z[d] - z[o]
    length = np.abs(dz)
    ll = np.log(length)
    deg = np.bincount(o, minlength=n) + np.bincount(d, minlength=n)
    m = np.log(_both_ends(o, d, n, length) / deg)
    for _ in range(RING_ITERS):  # m + mean of the clipped deviations: the winsorised mean
        a = np.clip(ll - m[o], -RING_CLIP, RING_CLIP)
        b = np.clip(ll - m[d], -RING_CLIP, RING_CLIP)
        m = m + _both_ends(o, d, n, a, b) / deg
    lim = np.log(RING_NEAR) + m
    wo, wd = (ll <= lim[o]).astype(float), (ll <= lim[d]).astype(float)
    cnt = 1 + _both_ends(o, d, n, wo, wd)
    m = (m + _both_ends(o, d, n, wo * m[d], wd * m[o])) / cnt
    lim = np.log(RING_NEAR) + m
    wo, wd = (ll <= lim[o]).astype(float), (ll <= lim[d]).astype(float)
    c = (_both_ends(o, d, n, wo * dz.real, -wd * dz.real)
         + 1j * _both_ends(o, d, n, wo * dz.imag, -wd * dz.imag))
    tot = _both_ends(o, d, n, wo * length, wd * length)
    # the 1-ring vectors averaged over the near neighbours: inside they cancel
    c = c + _both_ends(o, d, n, wo * c.real[d], wd * c.real[o]) + 1j * _both_ends(
        o, d, n, wo * c.imag[d], wd * c.imag[o])
    tot = tot + _both_ends(o, d, n, wo * tot[d], wd * tot[o])
    with np.errstate(invalid="ignore", divide="ignore"):
        off = np.abs(c) / tot
    off[~np.isfinite(off)] = 0.0
    return m, off, c


def incident_order(cx, edges, rank):
    """Per point, an order statistic of its incident Delaunay edge lengths: the upper
    median (``rank=None``) or the ``rank``-th shortest (the longest if it has fewer)."""
    o, d = edges
    n = cx.n
    z = np.ascontiguousarray(cx.xy, dtype=np.float64).view(np.complex128).ravel()
    a, b = np.concatenate([o, d]), np.concatenate([d, o])
    length = np.abs(z[b] - z[a])
    order = np.lexsort((length, a))
    cnt = np.bincount(a, minlength=n)
    start = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    k = cnt // 2 if rank is None else np.minimum(rank - 1, cnt - 1)
    return length[order[start + k]]


def knn_query(cx, k):
    """``(offset, offset vector, 5th-neighbour distance)`` from one (k+1)-NN query."""
    from scipy.spatial import cKDTree

    n, xy = cx.n, cx.xy
    z = np.ascontiguousarray(xy, dtype=np.float64).view(np.complex128).ravel()
    tree = cKDTree(xy, balanced_tree=False, compact_nodes=False)
    cv, s5 = np.empty(n, dtype=np.complex128), np.empty(n)

    def block(f, _, __):
        dist, i = tree.query(xy[f], k + 1, workers=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cv[f] = (np.add.reduce(z[i[:, 1:]], axis=1) / k - z[f]) / dist[:, k]
        s5[f] = dist[:, robust.AUTO_K]

    run_blocks(block, n, _BLOCK)
    cv[~np.isfinite(cv)] = 0.0
    return np.abs(cv), cv, s5


def knn6_smoothed(cx, cv, s5, edges):
    """The 5-NN offset vectors averaged over the point and its near Delaunay neighbours."""
    o, d = edges
    n = cx.n
    z = np.ascontiguousarray(cx.xy, dtype=np.float64).view(np.complex128).ravel()
    length = np.abs(z[d] - z[o])
    wo = (length <= KNN6_NEAR * s5[o]).astype(float)
    wd = (length <= KNN6_NEAR * s5[d]).astype(float)
    cnt = 1 + _both_ends(o, d, n, wo, wd)
    re = cv.real + _both_ends(o, d, n, wo * cv.real[d], wd * cv.real[o])
    im = cv.imag + _both_ends(o, d, n, wo * cv.imag[d], wd * cv.imag[o])
    return (re + 1j * im) / cnt


def _unit(c):
    nc = np.abs(c)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(nc > 0, -c / nc, 0)


def correction(variant, cx, edges, cal):
    """``(gain, u, scale, min_hole)`` of a variant (``cal``: :func:`calibrate`'s constants)."""
    n = cx.n
    ek = functools.partial(_gain, edges=edges, n=n, fade=robust.AUTO_EDGE_FADE,
                           alone=robust.AUTO_EDGE_ALONE)
    if variant in ("remeasured", "ring_scale", "ring_edge"):
        off, cv, s5 = knn_query(cx, robust.AUTO_EDGE_K)
        k_gain = ek(off, off, inside=cal["knn13"][0], at=cal["knn13"][1],
                    edge_max=robust.AUTO_EDGE_MAX)
        if variant == "remeasured":
            return k_gain, _unit(cv), s5, None
    if variant in ("median_edge", "median_ring", "fifth_ring"):
        s = cal[variant] * incident_order(cx, edges, 5 if variant == "fifth_ring" else None)
        if variant == "median_edge":
            g, u, _ = robust.edge_correction(cx, edges=edges)
            return g, u, s, RING_MIN_HOLE
        _, off, c = ring(cx, edges)
        return (_gain(off, np.zeros(n), edges, n, *cal["ring"], 9.0, 10.0,
                      robust.AUTO_EDGE_MAX), _unit(c), s, RING_MIN_HOLE)
    if variant.startswith("ring"):
        m, off, c = ring(cx, edges)
        inside, at = cal["ring"]
        top = 1.6 if variant == "ring_max16" else robust.AUTO_EDGE_MAX
        r_gain = _gain(off, np.zeros(n), edges, n, inside, at, 9.0, 10.0, top)  # no fade
        s = cal["ring_cal"] * np.exp(m)
        if variant == "ring_scale":
            return k_gain, _unit(cv), s, RING_MIN_HOLE
        if variant == "ring_edge":
            return r_gain, _unit(c), s5, None
        return r_gain, _unit(c), s, RING_MIN_HOLE
    raw, cv, s5 = knn_query(cx, 5)
    cv = knn6_smoothed(cx, cv, s5, edges)
    inside, at = cal["knn6"]
    return (_gain(np.abs(cv), raw, edges, n, inside, at, KNN6_FADE, KNN6_ALONE,
                  robust.AUTO_EDGE_MAX), _unit(cv), s5, None)


def reconstruction(xy, variant, cal):
    """soid auto's :class:`~soid_geo.core.diagram.Reconstruction` with a variant's scale and
    edge side (``variant=None``: as it is)."""
    import soid_geo

    d = soid_geo.Diagram(xy)
    if variant is None:
        return d.reconstruct("auto")
    cx = d._full.cx
    min_hole = None
    if cx.n >= robust.AUTO_FEW_POINTS:
        edges = _undirected(cx)
        gain, u, s, min_hole = correction(variant, cx, edges, cal)
        d._edge = [gain, u]  # before the choice: it reads the cached scale and edge side
        d._scale = robust.robust_scale(cx, knn=s, edges=edges)
    return d.reconstruct("auto") if min_hole is None else d.reconstruct("auto", min_hole=min_hole)


def outline(xy, variant, cal):
    """soid auto with a variant's scale and edge side: ``(geometry, info)``."""
    r = reconstruction(xy, variant, cal)
    return r.geometry, {"mu": float(r.mu), "mu_rule": r.mu_rule}


def strips(variants, cal, seeds=range(6)):
    """Parts of tests/core/test_auto_parts.py's cases per seed: two strips 6, 4, 3.5 and 3
    spacings apart (2 right), a uniform blob (1 right)."""
    from tests.core.test_auto_parts import _strips

    cases = [(f"strips {g} apart", lambda s, g=g: _strips(g, s)) for g in (6.0, 4.0, 3.5, 3.0)]
    cases.append(("uniform blob", lambda s: np.random.default_rng(s).uniform(0, 40, (2000, 2))))
    for name, make in cases:
        cells = []
        for v in (None, *variants):
            parts = [reconstruction(make(s), v, cal).n_parts for s in seeds]
            cells.append(f"{v or 'now'} {''.join(map(str, parts))}")
        print(f"{name}: " + ", ".join(cells))


def _strips_complex(n=160_000, gap=6.0, seed=1):
    """Two 400 x 200 strips of uniform points ``gap`` spacings apart, unit spacing."""
    rng = np.random.default_rng(seed)
    length, width = 400.0, 200.0
    h = np.sqrt(2 * length * width / n)
    a = rng.uniform([0, 0], [length, width], (n // 2, 2))
    b = rng.uniform([0, width + gap * h], [length, 2 * width + gap * h], (n // 2, 2))
    cx = SoidComplex(np.concatenate([a, b]) / h)
    x, y = cx.xy[:, 0], cx.xy[:, 1]
    w = width / h
    mid = (x > 20) & (x < length / h - 20)
    return cx, mid & (np.abs(y - w / 2) < w / 4), mid & (y > w - 0.5) & (y <= w)


def calibrate(verbose=False):
    """The offsets' medians inside and at the gap edge of :func:`_strips_complex`, and the
    ring scale's constant (matched on uniform random points' face thresholds)."""
    cx, inner, edge = _strips_complex()
    e = _undirected(cx)
    out = {}
    off13, _, _ = knn_query(cx, robust.AUTO_EDGE_K)
    m, offr, _ = ring(cx, e)
    raw, cv, s5 = knn_query(cx, 5)
    off6 = np.abs(knn6_smoothed(cx, cv, s5, e))
    for key, off in (("knn13", off13), ("ring", offr), ("knn6", off6)):
        out[key] = (float(np.median(off[inner])), float(np.median(off[edge])))
    # the constant: the 5th-neighbour scale's 99th percentile of face thresholds inside
    # uniform random points (where the area-stability rule decides), corrections on
    rng = np.random.default_rng(0)
    side = np.sqrt(200_000)
    ux = SoidComplex(rng.uniform(0, side, (200_000, 2)))
    ue = _undirected(ux)
    g, u, s = robust.edge_correction(ux, edges=ue)
    fk = robust.rescaled(ux, robust.robust_scale(ux, knn=s, edges=ue)[0], None, (g, u)).face_mu
    m, off, c = ring(ux, ue)
    gr = _gain(off, np.zeros(ux.n), ue, ux.n, *out["ring"], 9.0, 10.0, robust.AUTO_EDGE_MAX)
    sr = robust.robust_scale(ux, knn=np.exp(m), edges=ue)[0]
    fr = robust.rescaled(ux, sr, None, (gr, _unit(c))).face_mu
    cen = ux.xy[ux.tri].mean(axis=1)
    inside = np.all((cen > 10) & (cen < side - 10), axis=1)
    q99 = np.quantile(fk[inside], 0.99)
    out["ring_cal"] = float(np.quantile(fr[inside], 0.99) / q99)
    for key, rank in (("median_edge", None), ("median_ring", None), ("fifth_ring", 5)):
        so = incident_order(ux, ue, rank)
        edge = (g, u) if key == "median_edge" else (gr, _unit(c))
        fo = robust.rescaled(ux, robust.robust_scale(ux, knn=so, edges=ue)[0], None, edge).face_mu
        out[key] = float(np.quantile(fo[inside], 0.99) / q99)
    if verbose:
        s5c = knn_query(cx, 5)[2]
        mc = ring(cx, e)[0]
        print(f"log-scale sd inside: 5th neighbour {np.std(np.log(s5c[inner])):.3f}, "
              f"ring {np.std(mc[inner]):.3f}; scale at the gap edge over inside: "
              f"5th neighbour {np.median(s5c[edge]) / np.median(s5c[inner]):.3f}, "
              f"ring {np.median(np.exp(mc[edge])) / np.median(np.exp(mc[inner])):.3f}")
    return out


def time_variants(n, repeat=2):
    """Seconds of each definition's scale and edge side at ``n`` uniform points (best of)."""
    import time

    import soid_geo

    rng = np.random.default_rng(0)
    cx = soid_geo.Diagram(rng.uniform(0, 1e4, (n, 2)))._full.cx  # in the diagram's order
    e = _undirected(cx)
    cases = {"13-NN (now): edge_correction": lambda: robust.edge_correction(cx, edges=e),
             "ring: no query": lambda: ring(cx, e),
             "knn6: 6-NN query + smoothing": lambda: knn6_smoothed(cx, *knn_query(cx, 5)[1:], e)}
    for name, fn in cases.items():
        best = np.inf
        for _ in range(repeat):
            t = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t)
        print(f"{name}: {best:.2f} s")


def row(df, name):
    """One markdown row: parts right (all, per size, per region), holes right, median IoU."""
    g = df[df["method"] == name]
    cells = [f"{g['parts_right'].mean():.1%}"]
    cells += [f"{g[g['n'] == k]['parts_right'].mean():.1%}" for k in sorted(g["n"].unique())]
    cells += [f"{g[g['region'] == r]['parts_right'].mean():.1%}"
              for r in sorted(g["region"].unique())]
    cells += [f"{g['holes_right'].mean():.1%}", f"{g['iou'].median():.3f}",
              f"{g['covered'].median():.3f}", f"{g['outliers_out'].mean():.0%}"]
    return f"| {name} | " + " | ".join(c.replace("%", " %") for c in cells) + " |"


def main(argv=None):
    import argparse

    from .harness import add_subset_arguments, run

    ap = argparse.ArgumentParser(prog="python -m benchmarks.quality.cheap_scale",
                                 description=__doc__.splitlines()[0])
    add_subset_arguments(ap)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--calibrate", action="store_true", help="print the constants and stop")
    ap.add_argument("--time", type=int, default=0, metavar="N",
                    help="time each definition at N uniform points and stop")
    ap.add_argument("--strips", action="store_true",
                    help="the parts of tests/core/test_auto_parts.py's cases, seeds 0-5, and stop")
    ap.add_argument("--csv", default=None)
    a = ap.parse_args(argv)
    if a.time:
        time_variants(a.time)
        return None
    cal = calibrate(verbose=a.calibrate)
    print(cal)
    if a.calibrate:
        return None
    if a.strips:
        strips(a.variants, cal)
        return None
    methods = {"soid_auto": None}
    for v in a.variants:
        methods[v] = functools.partial(outline, variant=v, cal=cal)
    df = run(methods, a.processes, a.sizes, a.seeds, a.regions, progress=False, jobs=a.jobs)
    if a.csv:
        df.drop(columns=["geometry"], errors="ignore").to_csv(a.csv, index=False)
    g = df[df["method"] == "soid_auto"]
    print("| variant | parts right, all | " + " | ".join(
        [f"n = {k}" for k in sorted(g["n"].unique())] + sorted(g["region"].unique()))
        + " | holes right | median IoU | median covered | outliers left out |")
    for name in methods:
        print(row(df, name))
    return None


if __name__ == "__main__":
    main()
