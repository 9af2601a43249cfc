"""An experiment, not soid_geo's rule: parts that earn their place on the diagram's merge tree.

Tried for issue #12 (the true number of parts) and *not kept*: on the 270
runs of ``make quality`` it gains little and loses elsewhere (docs/method.md,
"How a part earns its place").  Kept here so the figures can be reproduced::

    python -m benchmarks.quality.merge_tree            # soid auto vs this rule, all runs
    python -m benchmarks.quality.merge_tree --sizes 16000 --regions philippines
    python -m benchmarks.quality.merge_tree --whole 1.26 --shed 10 --min-points 20
    python -m benchmarks.quality.merge_tree --knn 4     # no tree: the 4th neighbour's scale
    python -m benchmarks.quality.merge_tree --no-edge   # no tree: the scale not edge-corrected

The rule:

One global mu cannot separate two parts whose gap the points bridge before
they fill in: the first face across a long, narrow gap enters early (it is
the shortest of many), so the area settles with the parts joined.  The
diagram's own merge tree sees it.  Going *down* from the automatic mu on a
geometric grid of mus, a part splits when a face it needs leaves; the split
is taken (HDBSCAN's condensed tree, in spirit) only when

* each side has at least :data:`SPLIT_MIN_POINTS` points (smaller pieces are
  points falling off, not new parts),
* each side is *whole*: over the next :data:`SPLIT_WHOLE` factor of mu down,
  it keeps all but :data:`SPLIT_LOSS` of its points in one piece (a part
  that shatters as soon as it splits was never two parts: that is a uniform
  blob breaking up below the level where it fills in),
* and (a variant, off by default: ``shed=``) the split sheds almost nothing:
  at most ``shed`` points of the part, over the factor ``whole`` of mu
  above it, are in neither side (a gap is empty; a thin neck that breaks
  leaves its points behind in pieces).

Each part of the result is then drawn at the largest grid mu at which it is
a part of its own (the mu just below the split), the others at the automatic
mu: the region is the union of their faces.  A part not split is exactly the
automatic mu's.

Components of kept faces (across shared edges) are computed level by level
bottom-up, contracting the previous level's components (one sparse
connected-components pass per level on the components and the faces that
enter), so nothing loops per point, edge or face; the walk over the tree
loops over the few parts that split.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "SPLIT_STEP",
    "SPLIT_LOW",
    "SPLIT_MIN_POINTS",
    "SPLIT_WHOLE",
    "SPLIT_LOSS",
    "split_parts",
]

#: Ratio between successive mus of the grid below the automatic mu (2 ** (1/12)).
SPLIT_STEP = 2.0 ** (1.0 / 12.0)
#: Lowest mu of the grid on the k-th-neighbour scale (the region has long fallen apart there).
SPLIT_LOW = 0.3
#: A side of a split needs this many points.
SPLIT_MIN_POINTS = 10
#: Factor of mu over which a side must stay whole below the split (and the split shed nothing).
SPLIT_WHOLE = 2.0 ** 0.5
#: Share of a side's points it may lose over SPLIT_WHOLE and still be whole.
SPLIT_LOSS = 0.1


def _levels(mu, low=SPLIT_LOW, step=SPLIT_STEP):
    """The grid, ascending, ending at ``mu``."""
    j = int(np.ceil(np.log(max(mu / low, 1.0)) / np.log(step)))
    return mu * step ** -np.arange(j, -1, -1, dtype=float)


def _vertex_faces(cx):
    """A face of least threshold at each vertex ((n,) int, -1 where none)."""
    f = np.repeat(np.arange(cx.m), 3)
    v = cx.tri.ravel()
    hit = cx.face_mu[f] == cx.cover_mu[v]
    vf = np.full(cx.n, -1, dtype=np.int64)
    vf[v[hit]] = f[hit]
    return vf


def _sweep(cx, levels):
    """Components of kept faces at each level, bottom-up.

    Returns ``(entry, lab, new, counts)``: the level each face enters (L:
    never), per level the map from its nodes (previous level's components,
    then the faces entering) to components, the faces entering, and the
    points of each component (a point counts in the component of its first
    face).
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    L = len(levels)
    entry = np.searchsorted(levels, cx.face_mu, side="left")
    he = np.flatnonzero(cx.twin > np.arange(3 * cx.m))
    f1, f2 = he // 3, cx.twin[he] // 3
    ew = np.maximum(entry[f1], entry[f2])
    o = np.argsort(ew, kind="stable")
    f1, f2, ew = f1[o], f2[o], ew[o]
    eb = np.searchsorted(ew, np.arange(L + 1))
    fo = np.argsort(entry, kind="stable")
    fb = np.searchsorted(entry[fo], np.arange(L + 1))
    vf = _vertex_faces(cx)
    ventry = np.where(vf >= 0, entry[np.maximum(vf, 0)], L)
    vo = np.argsort(ventry, kind="stable")
    vb = np.searchsorted(ventry[vo], np.arange(L + 1))
    cur = np.full(cx.m, -1, dtype=np.int64)
    labs, news, counts = [], [], []
    n_prev, prev_counts = 0, np.zeros(0, dtype=np.int64)
    for lv in range(L):  # one pass per level of the grid (a few dozen)
        new = fo[fb[lv]:fb[lv + 1]]
        cur[new] = n_prev + np.arange(len(new))
        a, b = cur[f1[eb[lv]:eb[lv + 1]]], cur[f2[eb[lv]:eb[lv + 1]]]
        nn = n_prev + len(new)
        g = csr_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(nn, nn))
        nc, lab = connected_components(g, directed=False)
        done = fo[:fb[lv + 1]]
        cur[done] = lab[cur[done]]
        cnt = np.bincount(lab[:n_prev], prev_counts, nc).astype(np.int64)
        cnt += np.bincount(cur[vf[vo[vb[lv]:vb[lv + 1]]]], minlength=nc)
        labs.append(lab)
        news.append(new)
        counts.append(cnt)
        n_prev, prev_counts = nc, cnt
    return entry, labs, news, counts


class _Tree:
    """The big components (``min_points`` or more) of each level and their children."""

    def __init__(self, counts, parent, min_points, depth):
        L = len(counts)
        self.counts = counts
        self.parent = parent
        # Children of level lv + 1's components: the big components of level lv,
        # grouped by parent (sorted), found by binary search.
        self.kids, self.kid_parent = [], []
        for lv in range(L - 1):
            big = np.flatnonzero(counts[lv] >= min_points)
            p = parent[lv][big]
            o = np.argsort(p, kind="stable")
            self.kids.append(big[o])
            self.kid_parent.append(p[o])
        # below[lv][i]: most points of one big descendant ``depth`` levels under
        # the i-th big component of level lv (0: none), as an array per level.
        big_at = [np.flatnonzero(c >= min_points) for c in counts]
        cur = [counts[lv][big_at[lv]] for lv in range(L)]
        for _ in range(depth):
            nxt = [np.zeros(len(big_at[0]), dtype=np.int64)]
            for lv in range(1, L):
                best = np.zeros(len(counts[lv]), dtype=np.int64)
                np.maximum.at(best, parent[lv - 1][big_at[lv - 1]], cur[lv - 1])
                nxt.append(best[big_at[lv]])
            cur = nxt
        self.big_at = big_at
        self.below = cur

    def children(self, lv, c):
        """Big components of level ``lv - 1`` inside component ``c`` of level ``lv``."""
        kp = self.kid_parent[lv - 1]
        lo, hi = np.searchsorted(kp, [c, c + 1])
        return self.kids[lv - 1][lo:hi]

    def whole_below(self, lv, comps):
        """Most points of one big descendant of each of ``comps`` (big, level lv) deep down."""
        return self.below[lv][np.searchsorted(self.big_at[lv], comps)]


def split_parts(cx, mu, *, min_points=SPLIT_MIN_POINTS, whole=SPLIT_WHOLE, shed=None):
    """The faces of the parts that earn their place at or below ``mu``.

    Parameters
    ----------
    cx : SoidComplex
        The complex with the thresholds the automatic mu was chosen on.
    mu : float
        The automatic mu.
    min_points : int
        Points a side of a split needs.
    whole : float
        Factor of mu over which each side must stay whole below the split.
    shed : int, optional
        Points a split may shed and still be a gap (None: not tested).

    Returns
    -------
    keep : (m,) bool or None
        The faces of the region, or None when no part splits (the region is
        the one at ``mu``).
    part_mu : list of float
        The mu each split part is drawn at.

    Examples
    --------
    >>> import numpy as np
    >>> from soid_geo import Diagram
    >>> rng = np.random.default_rng(1)
    >>> d = Diagram(rng.uniform(0, 1, (800, 2)))
    >>> mu, rule, scale = d.auto()
    >>> split_parts(d._robust_view().cx, mu)[0] is None  # one blob: nothing splits
    True
    """
    levels = _levels(float(mu))
    L = len(levels)
    if L < 2:
        return None, []
    entry, labs, news, counts = _sweep(cx, levels)
    n_prev = [0] + [len(c) for c in counts[:-1]]
    parent = [labs[lv + 1][:n_prev[lv + 1]] for lv in range(L - 1)]  # level lv -> lv + 1
    depth = max(int(round(np.log(whole) / np.log(SPLIT_STEP))), 1)
    tree = _Tree(counts, parent, min_points, depth)
    top = L - 1
    chosen = []  # (level, component) drawn there

    def up_count(lv, c, k):
        for j in range(lv, min(lv + k, top)):
            c = parent[j][c]
        return counts[min(lv + k, top)][c]

    def walk(lv, c):
        # Follow a part down the grid (through its largest piece) until a
        # split that earns its place; each side is then followed the same way.
        draw = (lv, c)
        while lv > 0:
            big = tree.children(lv, c)
            if len(big) >= 2 and lv - 1 - depth >= 0:
                n_big = counts[lv - 1][big]
                ok = bool(np.all(n_big <= (1 + SPLIT_LOSS) * tree.whole_below(lv - 1, big)))
                if ok and shed is not None:
                    ok = up_count(lv, c, depth - 1) - n_big.sum() <= shed
                if ok:
                    for b in big:
                        walk(lv - 1, int(b))
                    return
            if len(big) == 0:
                break
            c = int(big[np.argmax(counts[lv - 1][big])])
            lv -= 1
        chosen.append(draw)

    # Every part at mu is a root (the smallest are left out afterwards, as at mu).
    for c in range(len(counts[top])):
        walk(top, int(c))
    split = sorted({lv for lv, _ in chosen if lv != top})
    if not split:
        return None, []
    # Replay the sweep's relabelling to read the components at the levels drawn.
    want = {}
    for lv, c in chosen:
        want.setdefault(lv, []).append(c)
    keep = np.zeros(cx.m, dtype=bool)
    cur = np.full(cx.m, -1, dtype=np.int64)
    n = 0
    for lv in range(L):
        new = news[lv]
        cur[new] = n + np.arange(len(new))
        done = np.flatnonzero(entry <= lv)
        cur[done] = labs[lv][cur[done]]
        n = len(counts[lv])
        if lv in want:
            keep[done[np.isin(cur[done], want[lv])]] = True
    return keep, [float(levels[lv]) for lv, _ in chosen if lv != top]


def outline(xy, **params):
    """soid auto with the merge-tree split: ``(geometry, info)`` for the harness."""
    import copy

    import soid_geo
    from soid_geo.core.diagram import _View

    d = soid_geo.Diagram(xy)
    mu, rule, scale = d.auto()
    r = d.reconstruct("auto")
    info = {"mu": float(mu), "mu_rule": rule}
    if scale != "knn":  # the paper's radius: left as it is
        return r.geometry, info
    view = d._robust_view(True)
    keep, part_mu = split_parts(view.cx, mu, **params)
    if keep is None:
        return r.geometry, info
    # The same reconstruction with only the chosen faces entering.
    cx = copy.copy(view.cx)
    cx.__dict__.pop("_free_table", None)
    cx.face_mu = np.where(keep, view.cx.face_mu, np.inf)
    v = _View(cx, view.vertex_input, view.input_vertex, "knn", view.excluded)
    rec = d._reconstruct_view(v, mu, True, float(r.parameters["min_hole"]), 0.0,
                              dict(r.parameters), int(r.parameters["min_points"]))
    return rec.geometry, {**info, "mu_rule": rule + "+split", "n_split": len(part_mu)}


def auto_knn(xy, k):
    """soid auto with the k-th (instead of the 5th) neighbour's scale, no tree."""
    import soid_geo
    from soid_geo.core.robust import robust_scale

    d = soid_geo.Diagram(xy)
    d._scale = robust_scale(d._full.cx, k=k)  # before the choice: it reads the cached scale
    r = d.reconstruct("auto")
    return r.geometry, {"mu": float(r.mu), "mu_rule": r.mu_rule}


def auto_no_edge(xy):
    """soid auto on the plain k-th-neighbour scale (no edge correction), no tree."""
    import soid_geo

    d = soid_geo.Diagram(xy)
    n = d._full.cx.n
    d._edge = [np.zeros(n), np.zeros(n, dtype=np.complex128)]  # no gain anywhere
    r = d.reconstruct("auto")
    return r.geometry, {"mu": float(r.mu), "mu_rule": r.mu_rule}


def main(argv=None):
    import argparse

    from .harness import add_subset_arguments, run, summary

    ap = argparse.ArgumentParser(prog="python -m benchmarks.quality.merge_tree",
                                 description=__doc__.splitlines()[0])
    add_subset_arguments(ap)
    ap.add_argument("--whole", type=float, default=SPLIT_WHOLE,
                    help="factor of mu each side stays whole over (default sqrt(2))")
    ap.add_argument("--min-points", type=int, default=SPLIT_MIN_POINTS)
    ap.add_argument("--shed", type=int, default=None)
    ap.add_argument("--knn", type=int, default=None,
                    help="instead of the tree: soid auto on the KNN-th neighbour's scale")
    ap.add_argument("--no-edge", action="store_true",
                    help="instead of the tree: soid auto without the scale's edge correction")
    a = ap.parse_args(argv)
    params = {"whole": a.whole, "min_points": a.min_points, "shed": a.shed}
    if a.no_edge:
        other = {"no_edge": auto_no_edge}
    elif a.knn is None:
        other = {"merge_tree": lambda xy: outline(xy, **params)}
    else:
        other = {f"knn_{a.knn}": lambda xy: auto_knn(xy, a.knn)}
    df = run({"soid_auto": None, **other}, a.processes, a.sizes, a.seeds, a.regions,
             progress=False, jobs=a.jobs)
    print(summary(df, by=None).to_string())
    g = df.groupby(["method", "n"])
    print(g.agg(parts_right=("parts_right", "mean"), iou=("iou", "median"),
                covered=("covered", "median")).to_string())
    print(df.groupby(["method", "region"])["parts_right"].mean().unstack().to_string())


if __name__ == "__main__":
    main()
