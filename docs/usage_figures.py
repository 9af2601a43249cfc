"""Make the figures of docs/usage.md (docs/img/usage_*.png) and print their numbers.

Run from the repository root: ``python docs/usage_figures.py``.  The sample
is drawn here (no data files): two "species" near Helsinki in lon/lat,
species "a" a ring (a disk with a hole), species "b" two lobes joined by a
neck, sampled on a jittered lattice about 250 m apart, which leaves small
false holes at mu = 1 for the automatic mu to deal with.
"""

import sys
from pathlib import Path

import geopandas as gpd
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyproj  # noqa: E402
import shapely  # noqa: E402

import soid_geo  # noqa: E402,F401  (registers .soid)

HERE = Path(__file__).resolve().parent


def jittered_lattice(polygon, spacing, jitter, rng):
    """Triangular lattice points inside ``polygon``, each moved by up to ``jitter`` spacings."""
    xmin, ymin, xmax, ymax = polygon.bounds
    h = spacing * np.sqrt(3) / 2
    j, i = np.mgrid[0:int((ymax - ymin) / h) + 2, 0:int((xmax - xmin) / spacing) + 2]
    xy = np.column_stack([(xmin + (i + 0.5 * (j % 2)) * spacing).ravel(),
                          (ymin + j * h).ravel()])
    xy += rng.uniform(-jitter, jitter, xy.shape) * spacing
    return xy[shapely.contains_xy(polygon, xy[:, 0], xy[:, 1])]


def sample_layer(seed=3):
    """The sample of docs/usage.md: a GeoDataFrame of points in EPSG:4326."""
    rng = np.random.default_rng(seed)
    ring = shapely.Point(0, 0).buffer(3000).difference(shapely.Point(300, 200).buffer(1200))
    lobes = shapely.union_all([shapely.Point(6500, 1500).buffer(1800),
                               shapely.Point(9500, -1200).buffer(1500),
                               shapely.LineString([(6500, 1500), (9500, -1200)]).buffer(500)])
    a = jittered_lattice(ring, 250.0, 0.3, rng)
    b = jittered_lattice(lobes, 250.0, 0.3, rng)
    local = pyproj.CRS.from_proj4("+proj=aeqd +lat_0=60.17 +lon_0=24.94 +datum=WGS84")
    to_ll = pyproj.Transformer.from_crs(local, "EPSG:4326", always_xy=True)
    lon, lat = to_ll.transform(*np.vstack([a, b]).T)
    species = ["a"] * len(a) + ["b"] * len(b)
    return gpd.GeoDataFrame({"species": species}, geometry=gpd.points_from_xy(lon, lat),
                            crs="EPSG:4326")


def main(folder=HERE / "img"):
    """Write ``usage_outline.png`` into ``folder`` and print the numbers of the page."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    gdf = sample_layer()
    out = gdf.soid.outline(mu="auto", by="species")
    at1 = gdf.soid.outline(mu=1.0, by="species")
    tri = gdf.soid.diagram(mu=1.0, by="species")
    irr = gdf.soid.irregularities(mu=1.0, by="species")
    spec = gdf.soid.spectrum(by="species")
    cols = ["species", "mu", "n_points", "n_parts", "n_holes", "area_m2", "perim_m",
            "n_free", "n_nonman", "n_uncov", "status"]
    print("points", len(gdf))
    print("mu=1\n", at1[cols].round(3).to_string(index=False))
    print("auto\n", out[cols].round(3).to_string(index=False))
    print("irregularities at mu=1\n", irr.groupby(["species", "kind"]).size().to_string())

    # display in a metric frame so shapes are not stretched by the latitude
    disp = "EPSG:3067"
    colors = {"a": "tab:blue", "b": "tab:orange"}
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8))
    ax = axes[0]
    for sp, grp in gdf.to_crs(disp).groupby("species"):
        ax.plot(grp.geometry.x, grp.geometry.y, ".", ms=2, color=colors[sp])
    out.to_crs(disp).plot(ax=ax, facecolor="none", edgecolor="k", linewidth=1.2)
    ax.set_title('gdf.soid.outline(mu="auto", by="species")')
    ax = axes[1]
    for sp, t in tri.to_crs(disp).groupby("species"):
        t.plot(ax=ax, facecolor=colors[sp], alpha=0.35, edgecolor="0.5", linewidth=0.2)
    free = irr[irr.kind == "free_edge"].to_crs(disp)
    if len(free):
        free.plot(ax=ax, color="red", linewidth=1.5)
    pts = irr[irr.kind != "free_edge"].to_crs(disp)
    if len(pts):
        pts.plot(ax=ax, color="red", markersize=12)
    ax.set_title("diagram(mu=1) and irregularities (red)")
    for ax in axes[:2]:
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    ax = axes[2]
    for sp, s in spec.groupby("species"):
        ax.plot(s.mu, s.n_holes, "-", color=colors[sp], label=f"{sp}: holes")
        ax.plot(s.mu, s.n_free + s.n_nonman + s.n_uncov, "--", color=colors[sp],
                label=f"{sp}: free + non-manifold + uncovered")
        ax.axvline(s.auto_mu.iloc[0], color=colors[sp], linewidth=0.8, linestyle=":")
    ax.set_xscale("log")
    ax.set_yscale("symlog")
    ax.set_ylim(bottom=0)
    ax.set_xlabel("mu")
    ax.set_title("gdf.soid.spectrum(by=\"species\"); dotted: auto mu")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = folder / "usage_outline.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print("wrote", path)
    return path


if __name__ == "__main__":
    main(*sys.argv[1:])
