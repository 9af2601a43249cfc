"""Benchmark points: one region, several sizes, cached on disk.

The region (unit coordinates) has two components: a disk with two holes (a
round one and a square one) and a bar with one round hole.  Points are a
*maximal* Poisson-disk sample of it from :func:`soid_geo.sampling.poisson_disk_in`
(the kind of sample the method reconstructs without false holes at mu = 1),
or, where that module is missing, a jittered hexagonal grid.  They are then
shuffled (input order carries no spatial locality, the worst case for
triangulators) and placed in UTM zone 35N metres, the region 20 km across
(EPSG:32635, in southern Finland), so the coordinates are UTM-sized.  The
same points are also written as lon/lat (EPSG:4326) and as GeoPackages for
the accessor, CLI and QGIS cases.
"""

import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

UTM_EPSG = 32635
SCALE = 10_000.0  # metres per unit of the region
OFFSET = np.array([500_000.0, 6_700_000.0])


def region():
    """The benchmark region as a shapely MultiPolygon in unit coordinates."""
    import shapely

    disk = shapely.Point(0, 0).buffer(1.0, quad_segs=64)
    disk = disk.difference(shapely.Point(-0.35, 0.1).buffer(0.3, quad_segs=32))
    disk = disk.difference(shapely.box(0.3, -0.55, 0.6, -0.25))
    bar = shapely.box(1.3, -0.5, 2.3, 0.5).difference(
        shapely.Point(1.8, 0.0).buffer(0.2, quad_segs=32)
    )
    return shapely.MultiPolygon([disk, bar])


def _hex_grid(reg, n, rng):
    import shapely

    s = np.sqrt(2 * reg.area / (np.sqrt(3) * n))
    x0, y0, x1, y1 = reg.bounds
    rows = np.arange(y0, y1 + s, s * np.sqrt(3) / 2)
    cols = np.arange(x0, x1 + s, s)
    gx, gy = np.meshgrid(cols, rows)
    gx = gx + (np.arange(len(rows))[:, None] % 2) * s / 2
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    xy += rng.uniform(-0.1 * s, 0.1 * s, xy.shape)
    return xy[shapely.contains_xy(reg, xy[:, 0], xy[:, 1])], s


def make_points(n, seed=0):
    """About ``n`` points of :func:`region` and a description of how they were made.

    Returns
    -------
    xy : (k, 2) float array
        Region coordinates (units of the region, not yet metres), shuffled.
    info : dict
        ``sampler`` and its ``radius`` (or grid spacing).
    """
    reg = region()
    rng = np.random.default_rng(seed)
    try:
        from soid_geo.sampling import SATURATION_DENSITY, poisson_disk_in
    except ImportError:
        xy, s = _hex_grid(reg, n, rng)
        info = {"sampler": "jittered hexagonal grid (10% jitter)", "spacing": s}
    else:
        radius = np.sqrt(SATURATION_DENSITY * reg.area / n)
        xy = poisson_disk_in(reg, radius, seed=seed)
        info = {"sampler": "maximal Poisson-disk (soid_geo.sampling.poisson_disk_in)",
                "radius": radius}
    return xy[rng.permutation(len(xy))], info


def cache_dir():
    """Where generated points live (``SOID_BENCH_CACHE`` or the temp folder)."""
    d = Path(os.environ.get("SOID_BENCH_CACHE", Path(tempfile.gettempdir()) / "soid_geo_bench"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def dataset(n, seed=0, gpkg=True):
    """Paths of the cached data set of about ``n`` points, generating it once.

    Returns a dict: ``xy`` (.npy, UTM metres), ``lonlat`` (.npy), ``gpkg``
    (UTM) and ``gpkg_lonlat`` paths, ``n`` (actual count), ``sampler`` and
    the sampling radius in metres.
    """
    base = cache_dir() / f"points_{n}_{seed}"
    meta_path = base.with_suffix(".json")
    if meta_path.exists():
        meta = json.loads(meta_path.read_text())
        if not gpkg or Path(meta["gpkg"]).exists():
            return meta
    t0 = time.perf_counter()
    xy, info = make_points(n, seed)
    xy = xy * SCALE + OFFSET
    from pyproj import Transformer

    lon, lat = Transformer.from_crs(UTM_EPSG, 4326, always_xy=True).transform(xy[:, 0], xy[:, 1])
    lonlat = np.column_stack([lon, lat])
    meta = {
        "n": len(xy),
        "requested": n,
        "seed": seed,
        "xy": str(base) + "_utm.npy",
        "lonlat": str(base) + "_lonlat.npy",
        "gpkg": str(base) + "_utm.gpkg",
        "gpkg_lonlat": str(base) + "_lonlat.gpkg",
        "crs": f"EPSG:{UTM_EPSG}",
        "sampler": info["sampler"],
        "radius_m": float(info.get("radius", info.get("spacing")) * SCALE),
        "region_area_m2": region().area * SCALE**2,
    }
    np.save(meta["xy"], xy)
    np.save(meta["lonlat"], lonlat)
    if gpkg:
        import geopandas as gpd

        for key, coords, crs in (("gpkg", xy, UTM_EPSG), ("gpkg_lonlat", lonlat, 4326)):
            gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*coords.T), crs=crs)
            gdf.to_file(meta[key], driver="GPKG", engine="pyogrio")
    meta["seconds_to_make"] = time.perf_counter() - t0
    meta_path.write_text(json.dumps(meta, indent=1))
    return meta
