"""What the input order is worth to mu='auto', stage by stage: random order against a sorted copy.

``python benchmarks/locality.py [--process uniform thomas] [--n N] [--repeat 2]``

The same points twice, in a fresh process each: as cached by
``benchmarks/patterns.py`` (random order, as most layers come: the
benchmark's, GBIF exports) and sorted along a Z-order curve
(``triangulation.spatial_order``).  The diagram numbers its vertices along
that curve before it triangulates, so every later stage works on the same
arrays either way; what differs is the build's first gathers and sort, and
the gathers back to input order.  CPU seconds per stage (process time, all
threads: steadier than wall time on a shared machine), best of ``--repeat``
alternating runs: the build, the neighbour query's finish and edge
correction (``edge_correction``), ``robust_scale``, ``rescaled``, the rest of
the choice of mu, the bridge search and the outline (its geometry and
labels).

``--query`` times instead the 13-nearest-neighbour query alone (one thread,
blocks of 16,384 as ``robust.NeighbourQuery`` runs them, best of
``--repeat``) on the diagram's vertices in three orders: the input's
(random), the diagram's own (Z-order), and the tree's
(``cKDTree.indices``), with the results checked equal after un-permuting.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

STAGES = ("build", "edge_correction", "robust_scale", "rescaled", "choice", "bridges",
          "outline", "total")


def _case(process: str, n: int, order: str) -> dict:
    import numpy as np
    import patterns
    import scipy.spatial  # noqa: F401 - imports outside the timings

    import soid_geo
    from soid_geo.core import diagram
    from soid_geo.core.triangulation import spatial_order

    xy = patterns.points(process, n)
    if order == "sorted":
        xy = np.ascontiguousarray(xy[spatial_order(xy)])
    spent: dict = {}

    def timed(fn, key):
        def run(*a, **k):
            c = time.process_time()
            try:
                return fn(*a, **k)
            finally:
                spent[key] = spent.get(key, 0.0) + time.process_time() - c
        return run

    for name in ("edge_correction", "robust_scale", "rescaled"):
        setattr(diagram, name, timed(getattr(diagram, name), name))
    diagram.bridge_faces = timed(diagram.bridge_faces, "bridges")
    diagram.Diagram.auto = timed(diagram.Diagram.auto, "auto")
    c0 = time.process_time()
    d = soid_geo.Diagram(xy)
    c1 = time.process_time()
    r = d.reconstruct()
    r.geometry, r.labels  # noqa: B018 - the work
    c2 = time.process_time()
    out = {k: spent.get(k, 0.0) for k in ("edge_correction", "robust_scale", "rescaled",
                                            "bridges")}
    scale = out["edge_correction"] + out["robust_scale"] + out["rescaled"]
    out.update(build=c1 - c0, total=c2 - c0, choice=spent["auto"] - scale,
               outline=c2 - c1 - spent["auto"] - out["bridges"])
    return out


def _query_orders(process: str, n: int, repeat: int) -> dict:
    """Seconds of the 13-NN query over the same points in three orders."""
    import numpy as np
    import patterns
    from scipy.spatial import cKDTree

    from soid_geo.core import diagram

    xy = patterns.points(process, n)
    diagram.OVERLAP_MIN_POINTS = 1 << 62  # no background query: the vertices only
    zxy = diagram.Diagram(xy)._full.cx.xy
    rng = np.random.default_rng(0)
    perm = rng.permutation(len(zxy))
    shuffled = np.ascontiguousarray(zxy[perm])
    tree = cKDTree(zxy, balanced_tree=False, compact_nodes=False)
    orders = {"random": shuffled, "diagram (Z-order)": zxy,
              "tree (cKDTree.indices)": np.ascontiguousarray(zxy[tree.indices])}
    want = tree.query(zxy, 13)
    best = {}
    for _ in range(repeat):
        for name, pts in orders.items():
            t = time.perf_counter()
            d = np.empty((len(pts), 13))
            i = np.empty((len(pts), 13), dtype=np.intp)
            for s in range(0, len(pts), 1 << 14):
                d[s : s + (1 << 14)], i[s : s + (1 << 14)] = tree.query(
                    pts[s : s + (1 << 14)], 13, workers=1)
            best[name] = min(time.perf_counter() - t, best.get(name, np.inf))
            back = {"random": perm, "diagram (Z-order)": slice(None)}.get(name, tree.indices)
            # the same neighbours, ties included, whatever the order asked in
            assert np.array_equal(d, want[0][back]) and np.array_equal(i, want[1][back]), name
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--process", nargs="+", default=["uniform", "thomas"])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--query", action="store_true",
                    help="time the 13-NN query alone in three point orders")
    ap.add_argument("--case", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.query:
        print(f"13-NN query, one thread, n={args.n:,}, load "
              f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}, "
              f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, best of {args.repeat}")
        print("| process | " + " | ".join(("random", "diagram (Z-order)", "tree order")) + " |")
        print("| --- | ---: | ---: | ---: |")
        for process in args.process:
            b = _query_orders(process, args.n, args.repeat)
            print(f"| {process} | " + " | ".join(f"{v:.2f} s" for v in b.values()) + " |",
                  flush=True)
        return
    if args.case:
        print(json.dumps(_case(args.case[0], args.n, args.case[1])))
        return
    print(f"n={args.n:,}, {os.cpu_count()} cores, load "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())} at the start, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; CPU seconds, best of "
          f"{args.repeat}")
    print("| process | input order | " + " | ".join(STAGES) + " |")
    print("| --- | --- | " + " | ".join("---:" for _ in STAGES) + " |")
    for process in args.process:
        best: dict = {}
        for _ in range(args.repeat):
            for order in ("random", "sorted"):
                out = subprocess.run([sys.executable, __file__, "--case", process, order,
                                      "--n", str(args.n)],
                                     capture_output=True, text=True, check=True)
                c = json.loads(out.stdout.strip().splitlines()[-1])
                for k, v in c.items():
                    best[(order, k)] = min(v, best.get((order, k), v))
        for order in ("random", "sorted"):
            print(f"| {process} | {order} | "
                  + " | ".join(f"{best[(order, k)]:.2f}" for k in STAGES) + " |", flush=True)


if __name__ == "__main__":
    main()
