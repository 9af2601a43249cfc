"""Fig. 7 of the paper: sampling density and reconstruction at mu = 1.

Maximal Poisson-disk samples of the unit square with r = 0.005 ... 0.020,
mapped linearly onto [-1.6, 2.4]^2, keeping the points with f(x, y) <= 0,
reconstructed at mu = 1.  Prints a markdown table (ours beside the paper's)
and writes docs/img/paper_fig7.png.

    .venv/bin/python benchmarks/paper/fig7.py [--seeds 10]
"""

import argparse

import numpy as np
import shapely
from common import FIG7_PAPER_N, FIG7_RADII, IMG, quartic, quartic_region, to_square

import soid_geo
from soid_geo.sampling import SATURATION_DENSITY, is_maximal, poisson_disk


def sample(r, seed):
    unit = poisson_disk(r, (0.0, 0.0, 1.0, 1.0), seed=seed)
    pts = to_square(unit)
    return unit, pts[quartic(pts[:, 0], pts[:, 1]) <= 0]


def judge(pts, region, mu=1.0):
    """Reconstruct at mu and compare with the true region."""
    d = soid_geo.Diagram(pts)
    rec = d.reconstruct(mu)
    geom = rec.geometry
    irr = rec.irregularities
    parts = list(region.geoms)
    # Correct topology: one part per true component, holding exactly the
    # points of that component, and no hole.
    part_of_comp = []
    for comp in parts:
        inside = shapely.contains_xy(comp, pts[:, 0], pts[:, 1])
        labels = np.unique(rec.labels[inside])
        part_of_comp.append(labels)
    correct = (
        rec.n_parts == len(parts)
        and rec.n_holes == 0
        and all(len(lab) == 1 and lab[0] >= 0 for lab in part_of_comp)
        and len({int(lab[0]) for lab in part_of_comp if len(lab) == 1}) == len(parts)
    )
    return {
        "n": len(pts),
        "parts": rec.n_parts,
        "holes": rec.n_holes,
        "free": irr["n_free"],
        "nonman": irr["n_nonman"],
        "uncov": irr["n_uncov"],
        "area_ratio": geom.area / region.area,
        "iou": geom.intersection(region).area / geom.union(region).area,
        "correct": correct,
        "rec": rec,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="samples per radius (default 10)")
    args = ap.parse_args()
    region = quartic_region()
    parts = list(region.geoms)
    print(
        f"True region f <= 0 in [-1.6, 2.4]^2: {len(parts)} components, "
        f"{sum(len(p.interiors) for p in parts)} holes, areas "
        f"{', '.join(f'{p.area:.4f}' for p in parts)} (total {region.area:.4f}); "
        f"gap between components {parts[0].distance(parts[1]):.3f}"
    )
    print()
    print("| r | paper n | predicted n | our n (seed 0) | our n, mean ± sd over seeds | "
          "correct at mu = 1 | parts / holes (seed 0) | free / non-manifold / uncovered "
          "(all seeds) | area ratio | IoU |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    shown = []
    for r, paper_n in zip(FIG7_RADII, FIG7_PAPER_N):
        rows = []
        for seed in range(args.seeds):
            unit, pts = sample(r, seed)
            if seed == 0:
                assert is_maximal(unit, r, (0.0, 0.0, 1.0, 1.0))
            rows.append(judge(pts, region))
        ns = np.array([x["n"] for x in rows])
        pred = SATURATION_DENSITY / r**2 * region.area / 16.0
        ok = sum(x["correct"] for x in rows)
        irr = [sum(x[k] for x in rows) for k in ("free", "nonman", "uncov")]
        ar = np.array([x["area_ratio"] for x in rows])
        iou = np.array([x["iou"] for x in rows])
        print(
            f"| {r} | {paper_n} | {pred:.0f} | {rows[0]['n']} | {ns.mean():.0f} ± {ns.std():.0f} "
            f"| {ok}/{len(rows)} | {rows[0]['parts']} / {rows[0]['holes']} "
            f"| {irr[0]} / {irr[1]} / {irr[2]} | {ar.min():.3f}-{ar.max():.3f} "
            f"| {iou.min():.3f}-{iou.max():.3f} |"
        )
        shown.append((r, rows[0]))

    # Not maximal: scipy's Bridson dart throwing, same radius, same mapping.
    from scipy.stats import qmc

    print()
    print("| sampler (r = 0.005) | n | correct at mu = 1 | parts | holes | free | non-manifold |")
    print("|---|---|---|---|---|---|---|")
    compared = []
    for name, unit in [
        ("maximal (soid_geo.sampling)", poisson_disk(0.005, seed=0)),
        ("scipy.stats.qmc.PoissonDisk (Bridson)",
         qmc.PoissonDisk(d=2, radius=0.005, seed=0).fill_space()),
    ]:
        pts = to_square(unit)
        pts = pts[quartic(pts[:, 0], pts[:, 1]) <= 0]
        j = judge(pts, region)
        compared.append((name, pts, j))
        print(f"| {name} | {j['n']} | {j['correct']} | {j['parts']} | {j['holes']} "
              f"| {j['free']} | {j['nonman']} |")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 5, figsize=(20, 4.6))
    for ax, (r, j) in zip(axes, shown):
        rec = j["rec"]
        for poly in rec.geometry.geoms:
            x, y = poly.exterior.xy
            ax.fill(x, y, color="#9ecae1", lw=0)
            ax.plot(x, y, color="#08519c", lw=0.8)
            for h in poly.interiors:
                hx, hy = h.xy
                ax.fill(hx, hy, color="white", lw=0)
        for comp in region.geoms:
            x, y = comp.exterior.xy
            ax.plot(x, y, color="#cb181d", lw=0.6, ls="--")
        ax.set_title(f"r = {r}: n = {j['n']}, {j['parts']} parts, {j['holes']} holes", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(-1.3, 1.55)
        ax.set_ylim(-1.65, 2.45)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Fig. 7 reproduced: maximal Poisson-disk samples, reconstruction at mu = 1 "
                 "(blue) and the true region f <= 0 (red dashes)")
    fig.tight_layout()
    IMG.mkdir(parents=True, exist_ok=True)
    out = IMG / "paper_fig7.png"
    fig.savefig(out, dpi=90)
    print(f"\nwrote {out.relative_to(IMG.parents[1])}")

    # Maximal against Bridson: the holes at mu = 1 in red.
    fig, axes = plt.subplots(1, 2, figsize=(11, 6))
    for ax, (name, pts, j) in zip(axes, compared):
        for poly in j["rec"].geometry.geoms:
            ax.fill(*poly.exterior.xy, color="#9ecae1", lw=0)
            for h in poly.interiors:
                ax.fill(*h.xy, color="#cb181d", lw=0)
                ax.plot(*h.xy, color="#cb181d", lw=3)
        ax.plot(pts[:, 0], pts[:, 1], ".", ms=0.6, color="#08306b")
        ax.set_title(f"{name}\nn = {j['n']}, {j['holes']} holes at mu = 1 (red)", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(-1.3, 1.55)
        ax.set_ylim(-1.65, 2.45)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    out = IMG / "paper_bridson.png"
    fig.savefig(out, dpi=90)
    print(f"wrote {out.relative_to(IMG.parents[1])}")


if __name__ == "__main__":
    main()
