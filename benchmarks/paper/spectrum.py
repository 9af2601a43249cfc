"""The mu-spectrum against the alpha-spectrum, and what scaling does to them.

For each point set: the face thresholds of alpha-shapes (circumradius of
each Delaunay triangle) and of the sphere-of-influence diagram (face mu),
their range and critical value (smallest threshold at which every point is a
vertex of a kept face), at several scales of the same points.  Prints
markdown tables and writes docs/img/paper_spectrum.png.

    .venv/bin/python benchmarks/paper/spectrum.py
"""

import numpy as np
from common import IMG, quartic, to_square

import soid_geo
from soid_geo.sampling import poisson_disk

SCALES = [1e-3, 1.0, 1e3, 1e6]


def circumradius(p, tri):
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    la = np.hypot(*(b - c).T)
    lb = np.hypot(*(c - a).T)
    lc = np.hypot(*(a - b).T)
    u, v = b - a, c - a
    area2 = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    return la * lb * lc / (2.0 * area2)


def critical(n, tri, thr):
    """Smallest threshold at which every point is a vertex of a kept face.

    Exact duplicates (left out of the triangulation) are ignored.
    """
    best = np.full(n, np.inf)
    for k in range(3):
        np.minimum.at(best, tri[:, k], thr)
    return best[np.isfinite(best)].max()


def spectra(pts):
    d = soid_geo.Diagram(pts)
    p, tri = d.points, d.triangles
    alpha = circumradius(p, tri)
    mu = d.face_mu
    return {
        "alpha": alpha, "mu": mu,
        "alpha_crit": critical(len(p), tri, alpha), "mu_crit": critical(len(p), tri, mu),
        "diagram_crit": d.critical_mu,
    }


def datasets():
    unit = poisson_disk(0.005, seed=0)
    q = to_square(unit)
    yield "Fig. 7 quartic, r = 0.005", q[quartic(q[:, 0], q[:, 1]) <= 0]
    import sys

    sys.path.insert(0, str(IMG.parents[1] / "tests"))
    from conftest import shared_dir

    base = shared_dir()
    if base is None:
        print("(../shared/datasets not found: dot patterns left out)\n")
        return
    for name in ("ALIEN", "CAT", "DOLPHIN", "dog-5", "simple1", "turtle01-10_10"):
        yield f"dot pattern {name}", np.loadtxt(base / "datasets" / "dotpatterns" / f"{name}.txt")


def main():
    print("| points | n | scale | faces | alpha min | alpha max | alpha max/min | "
          "alpha critical | mu min | mu max | mu max/min | mu critical |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    keep = None
    for name, pts in datasets():
        pts = pts - pts.mean(axis=0)
        for s in SCALES:
            sp = spectra(pts * s)
            a, m = sp["alpha"], sp["mu"]
            print(f"| {name} | {len(pts)} | {s:g} | {len(m)} | {a.min():.4g} | {a.max():.4g} | "
                  f"{a.max() / a.min():.3g} | {sp['alpha_crit']:.4g} | {m.min():.3f} | "
                  f"{m.max():.2f} | {m.max() / m.min():.3g} | {sp['mu_crit']:.3f} |")
            if keep is None or name == keep[0]:
                keep = (name, pts, keep[2] if keep else {})
                keep[2][s] = sp
    print("\nCritical values are computed here from the face thresholds (exact duplicates "
          "ignored). Where the face count changes with the scale, the Delaunay triangulation "
          "itself changed: ties among cocircular or nearly collinear points break differently "
          "after rounding; mu of a given triangle does not depend on the scale.")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name, _, by_scale = keep
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for s, sp in by_scale.items():
        frac = np.linspace(0, 1, len(sp["alpha"]))
        axes[0].plot(frac, np.sort(sp["alpha"]), label=f"points x {s:g}")
        axes[1].plot(frac, np.sort(sp["mu"]), label=f"points x {s:g}", lw=3 if s == 1e-3 else 1.2)
    axes[0].set_yscale("log")
    axes[0].set_title("alpha-spectrum (circumradii): moves with the scale", fontsize=10)
    axes[1].set_yscale("log")
    axes[1].axhline(1.0, color="k", lw=0.6, ls="--")
    axes[1].set_title("mu-spectrum: the same at every scale (curves overlap)", fontsize=10)
    for ax in axes:
        ax.set_xlabel("fraction of Delaunay faces (sorted)")
        ax.legend(fontsize=8)
    fig.suptitle(f"{name}: face thresholds", fontsize=11)
    fig.tight_layout()
    IMG.mkdir(parents=True, exist_ok=True)
    out = IMG / "paper_spectrum.png"
    fig.savefig(out, dpi=90)
    print(f"\nwrote {out.relative_to(IMG.parents[1])}")


if __name__ == "__main__":
    main()
