"""soid auto with and without :mod:`soid_geo.core.bridges`, and its options swept.

    python -m benchmarks.quality.bridges                    # all runs: the rule on and off
    python -m benchmarks.quality.bridges --min-open 8 --long 0.7 --regions philippines
    python -m benchmarks.quality.bridges --touch 0          # the pieces not checked (before)
    python -m benchmarks.quality.bridges --figure docs/img/bridges.png   # the figure only

The rule's evidence in docs/method.md ("Bridges across long gaps") comes from
this script: one set of options for every region and process.
"""

from __future__ import annotations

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


def _strips(gap, seed):
    """Two strips of uniform random points ``gap`` spacings apart, as the tests make them."""
    from tests.core.test_auto_parts import _strips as strips

    return strips(gap, seed)


def figure(path):
    """Before / after the cut: the Philippines (gradient, n = 4000, seed 0) and two strips."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import soid_geo

    from .processes import sample
    from .regions import region

    geom, _ = region("philippines")
    xy, _ = sample("gradient", geom, 4000, 0, cache_key="philippines")
    cases = [("the Philippines (scaled down), density gradient, n = 4000", xy, geom),
             ("two strips 3 spacings apart, n = 1600", _strips(3.0, 0), None)]
    fig, axs = plt.subplots(2, 2, figsize=(11, 9.5), gridspec_kw={"height_ratios": [2.2, 1]})
    for row, (name, pts, truth) in zip(axs, cases):
        d = soid_geo.Diagram(pts)
        for ax, cut in zip(row, (False, True)):
            r = d.reconstruct("auto", bridges=cut)
            for k, poly in enumerate(r.geometry.geoms):
                ax.fill(*poly.exterior.xy, color=f"C{k % 10}", alpha=0.45, lw=0)
                for hole in poly.interiors:
                    ax.fill(*hole.xy, color="white", lw=0)
            if truth is not None:
                for poly in getattr(truth, "geoms", [truth]):
                    ax.plot(*poly.exterior.xy, color="red", lw=0.6, ls="--")
            ax.plot(pts[:, 0], pts[:, 1], "k.", ms=0.6)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            what = f"bridges cut: {r.parameters['bridges_cut']}" if cut else "no cut (before)"
            ax.set_title(f"{name}\nmu = {r.mu:.2f}, {r.n_parts} parts; {what}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(argv=None):
    import argparse

    from .harness import add_subset_arguments, run, summary

    ap = argparse.ArgumentParser(prog="python -m benchmarks.quality.bridges",
                                 description=__doc__.splitlines()[0])
    add_subset_arguments(ap)
    ap.add_argument("--gap", type=float, default=core_bridges.BRIDGE_GAP)
    ap.add_argument("--min-open", type=int, default=core_bridges.BRIDGE_MIN_OPEN)
    ap.add_argument("--long", type=float, default=core_bridges.BRIDGE_LONG)
    ap.add_argument("--levels", type=int, default=core_bridges.BRIDGE_LEVELS)
    ap.add_argument("--step", type=float, default=core_bridges.BRIDGE_STEP)
    ap.add_argument("--touch", type=float, default=core_bridges.BRIDGE_TOUCH,
                    help="pieces meeting along closed edges of median threshold under this "
                         "share of mu are joined again (0: never)")
    ap.add_argument("--csv", default=None)
    ap.add_argument("--figure", default=None, help="write the before/after figure here and stop")
    a = ap.parse_args(argv)
    if a.figure:
        figure(a.figure)
        return None
    params = {"gap": a.gap, "min_open": a.min_open, "long": a.long, "n_levels": a.levels,
              "step": a.step, "touch": a.touch}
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
    return None


if __name__ == "__main__":
    main()
