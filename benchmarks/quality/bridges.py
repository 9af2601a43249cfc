"""soid auto with and without :mod:`soid_geo.core.bridges`, and its options swept.

    python -m benchmarks.quality.bridges                    # all runs: the rule on and off
    python -m benchmarks.quality.bridges --min-open 8 --long 0.7 --regions philippines

The rule's evidence in docs/method.md ("Bridges across long gaps") comes from
this script: one set of options for every region and process.
"""

from __future__ import annotations

import numpy as np

from soid_geo.core import bridges as core_bridges


def outline(xy, cut=True, **params):
    """soid auto with the bridges found with ``params`` cut: ``(geometry, info)``."""
    import soid_geo
    from soid_geo.core.diagram import _View

    d = soid_geo.Diagram(xy)
    mu, rule, scale = d.auto()
    r = d.reconstruct("auto", bridges=False)
    info = {"mu": float(mu), "mu_rule": rule}
    if scale != "knn" or not cut:
        return r.geometry, info
    view = d._robust_view(True)
    faces, n_cuts = core_bridges.bridge_faces(view.cx, mu, **params)
    if not n_cuts:
        return r.geometry, info
    v = _View(core_bridges.barred(view.cx, faces), view.vertex_input, view.input_vertex,
              "knn", view.excluded)
    rec = d._reconstruct_view(v, mu, True, float(r.parameters["min_hole"]), 0.0,
                              dict(r.parameters), int(r.parameters["min_points"]))
    return rec.geometry, {**info, "n_cuts": n_cuts}


def main(argv=None):
    import argparse

    from .harness import DEFAULT_SEEDS, DEFAULT_SIZES, run, summary

    ap = argparse.ArgumentParser(prog="python -m benchmarks.quality.bridges",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=int, default=list(DEFAULT_SIZES))
    ap.add_argument("--seeds", nargs="+", type=int, default=list(DEFAULT_SEEDS))
    ap.add_argument("--regions", nargs="+", default=None)
    ap.add_argument("--processes", nargs="+", default=None)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--gap", type=float, default=core_bridges.BRIDGE_GAP)
    ap.add_argument("--min-open", type=int, default=core_bridges.BRIDGE_MIN_OPEN)
    ap.add_argument("--long", type=float, default=core_bridges.BRIDGE_LONG)
    ap.add_argument("--levels", type=int, default=core_bridges.BRIDGE_LEVELS)
    ap.add_argument("--step", type=float, default=core_bridges.BRIDGE_STEP)
    ap.add_argument("--csv", default=None)
    a = ap.parse_args(argv)
    params = {"gap": a.gap, "min_open": a.min_open, "long": a.long, "n_levels": a.levels,
              "step": a.step}
    df = run({"no_bridges": lambda xy: outline(xy, cut=False),
              "bridges": lambda xy: outline(xy, **params)},
             a.processes, a.sizes, a.seeds, a.regions, progress=False, jobs=a.jobs)
    if a.csv:
        df.drop(columns=["geometry"], errors="ignore").to_csv(a.csv, index=False)
    print(summary(df, by=None).to_string())
    g = df.groupby(["method", "n"])
    print(g.agg(parts_right=("parts_right", "mean"), iou=("iou", "median"),
                covered=("covered", "median")).to_string())
    print(df.groupby(["method", "region"])["parts_right"].mean().unstack().to_string())
    print(df.groupby(["method", "process"])["iou"].median().unstack().to_string())
    return np.nan


if __name__ == "__main__":
    main()
