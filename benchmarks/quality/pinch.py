"""An experiment, not soid_geo's rule: a small part pinched to another at one vertex is filled in.

Tried for issue #12 (the true number of parts, session 4) and *not kept*: on
the 270 runs of ``make quality`` it gains 0 to 2 runs depending on its two
settings, chosen on those same runs (docs/method.md, "Bridges across long
gaps", after the table).  Kept here so the figures can be reproduced::

    python -m benchmarks.quality.pinch --jobs 2                      # 20 points, 1.5 mu
    python -m benchmarks.quality.pinch --jobs 2 --max-points 30 --face 3

The rule: at the automatic mu (after the bridge cut), a vertex whose kept
faces belong to two parts or more (a pinch: the parts touch at one point, as
a bowtie) where one of those parts has fewer than ``max_points`` vertices
gets the faces of its star that are not kept admitted, up to a threshold of
``face`` times mu: the small part is then joined to its neighbour along
edges instead of at a point.  Of the runs with one part too many, several
have such a piece (an 18-point cluster of street-grid points touching South
Africa's mainland at a vertex; 13 points of a Thomas cluster on a Philippine
island), but so do runs that were right (two parts too many and too few at
once).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from soid_geo.core import bridges as core_bridges


def pinch_faces(cx, mu, max_points=20, face=1.5):
    """Faces of ``cx`` not kept at ``mu`` to admit at the pinches of small parts."""
    keep = cx.face_mu <= mu
    nbr = cx.twin.reshape(-1, 3) // 3
    kf = np.flatnonzero(keep)
    ok = (nbr[kf] >= 0) & keep[np.maximum(nbr[kf], 0)]
    a, b = np.repeat(kf, 3)[ok.ravel()], nbr[kf][ok]
    _, comp = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(cx.m, cx.m)),
                                   directed=False)
    key = np.unique(cx.tri[kf].ravel().astype(np.int64) * cx.m + comp[np.repeat(kf, 3)])
    vv, pp = key // cx.m, key % cx.m  # (vertex, part) pairs of the kept corners
    size = np.bincount(pp, minlength=cx.m)
    pinch = np.bincount(vv, minlength=cx.n) >= 2
    at = np.zeros(cx.n, dtype=bool)
    at[vv[pinch[vv] & (size[pp] < max_points)]] = True
    return np.flatnonzero(~keep & at[cx.tri].any(axis=1) & (cx.face_mu <= face * mu))


def outline(xy, max_points=20, face=1.5):
    """soid auto with the pinches of small parts filled in: ``(geometry, info)``."""
    import soid_geo
    from soid_geo.core.diagram import _View

    d = soid_geo.Diagram(xy)
    r = d.reconstruct()
    info = {"mu": float(r.mu), "mu_rule": r.mu_rule}
    if r.scale != "knn":
        return r.geometry, info
    view, _ = d._bridged_view(d._robust_view(True), float(r.mu))
    faces = pinch_faces(view.cx, float(r.mu), max_points, face)
    if not len(faces):
        return r.geometry, info
    cx = core_bridges.barred(view.cx, np.zeros(0, dtype=np.int64))  # a copy, caches dropped
    cx.face_mu[faces] = float(r.mu)
    v = _View(cx, view.vertex_input, view.input_vertex, "knn", view.excluded)
    rec = d._reconstruct_view(v, float(r.mu), True, float(r.parameters["min_hole"]), 0.0,
                              dict(r.parameters), int(r.parameters["min_points"]))
    return rec.geometry, {**info, "n_pinch_faces": len(faces)}


def main(argv=None):
    import argparse

    from .harness import add_subset_arguments, run, summary

    ap = argparse.ArgumentParser(prog="python -m benchmarks.quality.pinch",
                                 description=__doc__.splitlines()[0])
    add_subset_arguments(ap)
    ap.add_argument("--max-points", type=int, default=20)
    ap.add_argument("--face", type=float, default=1.5, help="admit faces up to this times mu")
    a = ap.parse_args(argv)
    df = run({"soid_auto": lambda xy: outline(xy, max_points=0),
              "pinch": lambda xy: outline(xy, a.max_points, a.face)},
             a.processes, a.sizes, a.seeds, a.regions, progress=False, jobs=a.jobs)
    print(summary(df, by=None).to_string())
    print(df.groupby(["method", "region"])["parts_right"].mean().unstack().to_string())
    return None


if __name__ == "__main__":
    main()
