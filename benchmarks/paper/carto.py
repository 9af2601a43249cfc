"""Issue #18: area bias of exact, grown and smoothed outlines on Fig. 7's region.

Maximal Poisson-disk samples (soid_geo.sampling) at the paper's five radii,
and three samples that are not blue noise (scipy's Bridson dart throwing,
a jittered grid, uniform random points at mu = "auto"), all of the region
f <= 0.  Prints markdown tables and writes docs/img/carto_outlines.png.
``--smooth-only`` prints instead the smoothing table of docs/method.md: vertex
share, validity, parts, holes and cover on the public dot patterns (mu = 1
and "auto") and on the quality benchmark's six processes in its regions
(mu = "auto", what users run).

    nice -n 10 .venv/bin/python benchmarks/paper/carto.py [--seeds 5]
    nice -n 10 .venv/bin/python benchmarks/paper/carto.py --smooth-only
"""

import argparse
import time

import numpy as np
from common import FIG7_RADII, IMG, quartic, quartic_region, to_square

import soid_geo
from soid_geo.sampling import poisson_disk


def inside(unit):
    pts = to_square(unit)
    return pts[quartic(pts[:, 0], pts[:, 1]) <= 0]


def measure(pts, true_area, mu=1.0):
    rec = soid_geo.Diagram(pts).reconstruct(mu)
    row = {"n": len(pts), "exact": rec.geometry.area / true_area,
           "nv_exact": sum(len(r) for p in rec.rings for r in p), "rec": rec}
    t0 = time.perf_counter()
    g = rec.cartographic(grow=True)
    row["t_grow"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    s = rec.cartographic(smooth=True)
    row["t_smooth"] = time.perf_counter() - t0
    b = rec.cartographic(grow=True, smooth=True)
    for key, out in (("grown", g), ("smooth", s), ("both", b)):
        geom = out.geometry
        row[key] = geom.area / true_area
        row["nv_" + key] = out.n_vertices
        row["ok_" + key] = (geom.is_valid and len(geom.geoms) == rec.n_parts
                            and sum(len(p.interiors) for p in geom.geoms) == rec.n_holes)
        row["geom_" + key] = geom
    return row


def smooth_row(name, pts, mu):
    """Vertex shares and the #18 properties of smooth=True and grow+smooth."""
    import shapely

    d = soid_geo.Diagram(pts)
    rec = d.reconstruct(mu)
    nv = sum(len(r) for p in rec.rings for r in p)
    cov = np.flatnonzero(rec.labels >= 0)
    cells = []
    ok = True
    t_best = np.inf
    for kw in (dict(smooth=True), dict(grow=True, smooth=True)):
        t0 = time.perf_counter()
        out = rec.cartographic(**kw)
        t_best = min(t_best, time.perf_counter() - t0)
        g = out.geometry
        polys = list(g.geoms)
        ok &= bool(g.is_valid and len(polys) == rec.n_parts
                   and [len(p.interiors) for p in polys] == [len(p) - 1 for p in rec.rings])
        for pid, poly in enumerate(polys):  # each covered point by its own part
            mine = cov[rec.labels[cov] == pid]
            ok &= bool(shapely.covers(poly, shapely.points(d.points[mine])).all())
        cells.append(f"{out.n_vertices} ({out.n_vertices / max(nv, 1):.2f})")
    mu_s = f"{rec.mu:.2f}" if mu == "auto" else f"{mu:g}"
    print(f"| {name} | {len(pts)} | {mu_s} | {rec.n_parts} / {rec.n_holes} | {nv} "
          f"| {cells[0]} | {cells[1]} | {ok} | {t_best:.2f} |", flush=True)


def smooth_table(n=5000):
    print("| points | n | mu | parts / holes | exact vertices | smoothed (share) "
          "| grown + smoothed (share) | valid, parts, holes, cover | smooth time (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    import sys

    # Appended: tests/packaging must not shadow the packaging distribution.
    sys.path.append(str(IMG.parents[1] / "tests"))
    sys.path.insert(0, str(IMG.parents[1] / "benchmarks"))
    from conftest import shared_dir

    base = shared_dir()
    for name in ("ALIEN", "CAT", "DOLPHIN", "dog-5", "simple1", "turtle01-10_10"):
        if base is None:
            break
        pts = np.loadtxt(base / "datasets" / "dotpatterns" / f"{name}.txt")
        for mu in (1.0, "auto"):
            smooth_row(f"dot pattern {name}", pts, mu)
    from quality.processes import PROCESSES, sample
    from quality.regions import region

    for reg in ("archipelago", "nyc", "philippines"):
        geom, _ = region(reg)
        for proc in PROCESSES:
            xy, _ = sample(proc, geom, n, 0, cache_key=reg)
            smooth_row(f"{reg}, {proc}", xy, "auto")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--smooth-only", action="store_true",
                    help="only the smoothing table (dot patterns, quality processes)")
    args = ap.parse_args()
    if args.smooth_only:
        smooth_table()
        return
    region = quartic_region()
    true_area = region.area
    print(f"true area {true_area:.4f}\n")
    print("| sample | r | n | exact area / true | grown | smoothed | grown + smoothed "
          "| vertices exact / smoothed / both | parts, holes kept, valid "
          "| grow, smooth time (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    curve = []
    shown = None

    def line(name, r, rows):
        f = lambda k: f"{min(x[k] for x in rows):.3f}-{max(x[k] for x in rows):.3f}"  # noqa: E731
        ok = all(x["ok_grown"] and x["ok_smooth"] and x["ok_both"] for x in rows)
        nv = rows[0]
        print(f"| {name} | {r} | {rows[0]['n']} | {f('exact')} | {f('grown')} | {f('smooth')} "
              f"| {f('both')} | {nv['nv_exact']} / {nv['nv_smooth']} / {nv['nv_both']} "
              f"| {ok} | {min(x['t_grow'] for x in rows):.3f}, "
              f"{min(x['t_smooth'] for x in rows):.3f} |")

    for r in FIG7_RADII:
        rows = [measure(inside(poisson_disk(r, (0.0, 0.0, 1.0, 1.0), seed=s)), true_area)
                for s in range(args.seeds)]
        line("maximal Poisson disk", r, rows)
        curve.append((r, [[x[k] for x in rows] for k in ("exact", "grown", "smooth", "both")]))
        if r == 0.02:
            shown = rows[0]
    from scipy.stats import qmc

    rng = np.random.default_rng(0)
    seeds = range(min(args.seeds, 2))
    for r in (0.02,):
        rows = [measure(inside(qmc.PoissonDisk(d=2, radius=r, seed=s).fill_space()), true_area,
                        mu="auto") for s in seeds]
        line("Bridson (scipy, not maximal), mu auto", r, rows)
        h = r * 1.2  # about the same density as the maximal sample
        rows = []
        for s in seeds:
            g = np.mgrid[0:1:h, 0:1:h].reshape(2, -1).T
            g = g + (np.random.default_rng(s).random(g.shape) - 0.5) * h
            rows.append(measure(inside(g[(g >= 0).all(1) & (g <= 1).all(1)]), true_area,
                                mu="auto"))
        line("jittered grid, mu auto", r, rows)
        n = int(0.6967 / r**2)
        rows = [measure(inside(np.random.default_rng(s).random((n, 2))), true_area, mu="auto")
                for s in seeds]
        line("uniform random, mu auto", r, rows)
    del rng

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.6), gridspec_kw={"width_ratios": [1.1, 1]})
    rec = shown["rec"]
    pts = rec._diagram.points
    for geom, color, lw, label in ((shown["geom_grown"], "#2ca02c", 1.2, "grown"),
                                   (shown["geom_smooth"], "#ff7f0e", 1.2, "smoothed"),
                                   (shown["geom_both"], "#9467bd", 1.6, "grown + smoothed")):
        for k, poly in enumerate(geom.geoms):
            ax.plot(*poly.exterior.xy, color=color, lw=lw, label=label if k == 0 else None)
    for k, poly in enumerate(rec.geometry.geoms):
        ax.plot(*poly.exterior.xy, color="#1f77b4", lw=1.0, label="exact" if k == 0 else None)
    for k, comp in enumerate(region.geoms):
        ax.plot(*comp.exterior.xy, color="#d62728", lw=1.0, ls="--",
                label="true boundary" if k == 0 else None)
    ax.plot(pts[:, 0], pts[:, 1], ".", ms=2.5, color="black")
    # Zoom on the rightmost stretch of the true boundary.
    ring = max(region.geoms, key=lambda p: p.area).exterior.coords
    x0, y0 = max(ring, key=lambda c: c[0])
    ax.set_xlim(x0 - 0.75, x0 + 0.15)
    ax.set_ylim(y0 - 0.45, y0 + 0.45)
    ax.set_aspect("equal")
    ax.set_title(f"r = 0.02 (n = {shown['n']}), zoom on the right edge", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    rs = [c[0] for c in curve]
    for i, (label, color) in enumerate((("exact", "#1f77b4"), ("grown", "#2ca02c"),
                                        ("smoothed", "#ff7f0e"),
                                        ("grown + smoothed", "#9467bd"))):
        vals = np.array([c[1][i] for c in curve])
        bx.errorbar(rs, (vals.mean(axis=1) - 1) * 100, yerr=vals.std(axis=1) * 100, marker="o",
                    color=color, label=label, capsize=3)
    bx.axhline(0, color="black", lw=0.8)
    bx.axhspan(-3, 3, color="#dddddd", zorder=0, label="goal: within 3 %")
    bx.set_xlabel("sample radius r (unit square)")
    bx.set_ylabel("area bias (%), mean ± sd over seeds")
    bx.set_title(f"Area against the true area {true_area:.3f} (maximal Poisson disk, mu = 1)",
                 fontsize=10)
    bx.legend(fontsize=8)
    fig.tight_layout()
    IMG.mkdir(parents=True, exist_ok=True)
    out = IMG / "carto_outlines.png"
    fig.savefig(out, dpi=90)
    print(f"\nwrote {out.relative_to(IMG.parents[1])}")


if __name__ == "__main__":
    main()
