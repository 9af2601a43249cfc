"""One benchmark case in a fresh process: ``python benchmarks/cases.py CASE META.json``.

Prints one JSON line: ``seconds`` (wall time of the measured work only),
``peak_mb`` (peak resident memory of the whole process, from getrusage),
``base_mb`` (resident memory just before the measured work: interpreter,
imports and the loaded points) and case-specific ``info`` (parts, holes,
area as a fraction of the true region's area).  ``run.py`` calls this under
a timeout; it is also handy alone for profiling one case.
"""

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import data  # noqa: E402


def _rss_mb(who=resource.RUSAGE_SELF):
    if who == resource.RUSAGE_SELF:
        # The high-water mark of this program's memory since exec: getrusage's
        # ru_maxrss would carry over the parent's peak across fork + exec.
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    return resource.getrusage(who).ru_maxrss / 1024.0


def _current_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _region_area_m2():
    return data.region().area * data.SCALE**2


def _geom_info(geom, area_scale=1.0):
    import shapely

    parts = shapely.get_parts(geom)
    holes = int(sum(shapely.get_num_interior_rings(parts)))
    return {
        "parts": int(len(parts)),
        "holes": holes,
        "area_ratio": float(geom.area * area_scale / _region_area_m2()),
        "valid": bool(shapely.is_valid(geom)),
    }


def _centred(xy):
    return xy - (xy.min(axis=0) + xy.max(axis=0)) / 2


# -- triangulation alone ----------------------------------------------------
def tri_scipy(meta, xy):
    from scipy.spatial import Delaunay

    c = _centred(xy)
    t0 = time.perf_counter()
    tri = Delaunay(c)
    return time.perf_counter() - t0, {"faces": len(tri.simplices)}


def tri_shull(meta, xy):
    import shull

    c = _centred(xy)
    t0 = time.perf_counter()
    tri = shull.Delaunay(c)
    return time.perf_counter() - t0, {"faces": len(tri.simplices)}


def tri_shull_parallel(meta, xy):
    import shull

    c = _centred(xy)
    t0 = time.perf_counter()
    tri = shull.Delaunay(c, parallel=True)
    return time.perf_counter() - t0, {"faces": len(tri.simplices)}


def tri_pythoncdt(meta, xy):
    import pythoncdt as cdt

    c = _centred(xy)
    t0 = time.perf_counter()
    t = cdt.Triangulation(
        cdt.VertexInsertionOrder.AUTO, cdt.IntersectingConstraintEdges.NOT_ALLOWED, 0.0
    )
    t.insert_vertices(c)
    t.erase_super_triangle()
    tt = t.triangles_array(copy=False)
    return time.perf_counter() - t0, {"faces": len(tt)}


# -- soid_geo ---------------------------------------------------------------
def _outline(xy, backend, mu=1.0):
    import soid_geo

    t0 = time.perf_counter()
    d = soid_geo.Diagram(xy, backend=backend)
    r = d.reconstruct(mu)
    g = r.geometry
    dt = time.perf_counter() - t0
    info = _geom_info(g)
    info.update(mu=r.mu, backend=d.backend, uncovered=r.irregularities["n_uncov"])
    return dt, info


def outline_auto_backend(meta, xy):
    return _outline(xy, "auto")


def outline_scipy(meta, xy):
    return _outline(xy, "scipy")


def outline_shull(meta, xy):
    return _outline(xy, "shull")


def outline_pythoncdt(meta, xy):
    return _outline(xy, "pythoncdt")


def auto_mu(meta, xy):
    return _outline(xy, "auto", "auto")


def requery(meta, xy):
    import soid_geo

    d = soid_geo.Diagram(xy)
    d.reconstruct(1.0).geometry  # noqa: B018 - the first query, not timed
    t0 = time.perf_counter()
    r = d.reconstruct(1.2)
    t1 = time.perf_counter()
    g = r.geometry
    dt = time.perf_counter() - t0
    info = _geom_info(g)
    info.update(mu=1.2, backend=d.backend, reconstruct_only_s=t1 - t0)
    return dt, info


def accessor(meta, xy):
    import geopandas as gpd

    import soid_geo  # noqa: F401 - registers .soid

    ll = np.load(meta["lonlat"])
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*ll.T), crs=4326)
    if not hasattr(gdf, "soid") or not hasattr(gdf.soid, "outline"):
        raise SkipCase("gdf.soid.outline is not available")
    t0 = time.perf_counter()
    out = gdf.soid.outline(mu=1.0)
    dt = time.perf_counter() - t0
    geom = out.geometry.to_crs(data.UTM_EPSG).iloc[0]
    info = _geom_info(geom)
    info["rows"] = len(out)
    return dt, info


def cli(meta, xy):
    import shutil

    exe = Path(sys.executable).with_name("soid")
    if not exe.exists() and shutil.which("soid") is None:
        raise SkipCase("the soid command is not installed")
    out = Path(meta["gpkg"]).with_name(f"cli_out_{meta['n']}.gpkg")
    cmd = [str(exe) if exe.exists() else "soid", "outline", meta["gpkg"], str(out), "-overwrite"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode:
        raise RuntimeError(f"soid outline failed: {proc.stderr[-300:]}")
    import geopandas as gpd

    geom = gpd.read_file(out).geometry.iloc[0]
    info = _geom_info(geom)
    info["child_peak_mb"] = _rss_mb(resource.RUSAGE_CHILDREN)
    info["command"] = "soid outline in.gpkg out.gpkg -overwrite"
    return dt, info


# -- peers ------------------------------------------------------------------
def shapely_concave_hull(meta, xy):
    import shapely

    t0 = time.perf_counter()
    g = shapely.concave_hull(shapely.multipoints(xy), ratio=0.02, allow_holes=True)
    dt = time.perf_counter() - t0
    info = _geom_info(g)
    info["params"] = "ratio=0.02, allow_holes=True"
    return dt, info


def libpysal_alpha_shape_auto(meta, xy):
    from libpysal.cg import alpha_shape_auto

    t0 = time.perf_counter()
    g = alpha_shape_auto(xy)
    dt = time.perf_counter() - t0
    info = _geom_info(g)
    info["params"] = "alpha_shape_auto(xys)"
    return dt, info


def alphashape_fixed(meta, xy):
    import alphashape

    # alphashape keeps triangles of circumradius < 1 / alpha; for a maximal
    # sample of radius r interior triangles have circumradius <= r.  A fixed
    # alpha is its fast mode (alpha=None would search and be far slower).
    alpha = 1.0 / (1.05 * meta["radius_m"])
    t0 = time.perf_counter()
    g = alphashape.alphashape(xy, alpha)
    dt = time.perf_counter() - t0
    info = _geom_info(g)
    info["params"] = "alpha = 1 / (1.05 r) (fixed)"
    return dt, info


class SkipCase(Exception):
    """The case cannot run here (e.g. an optional piece is not installed)."""


CASES = {
    name: f
    for name, f in globals().items()
    if callable(f)
    and getattr(f, "__module__", None) == __name__
    and not name.startswith("_")
    and name not in ("SkipCase",)
}


def main(case, meta_path):
    meta = json.loads(Path(meta_path).read_text())
    xy = np.load(meta["xy"])
    if case.startswith(("outline", "auto", "requery", "accessor")):
        import soid_geo  # noqa: F401 - its import (geopandas too) is in the baseline

    base = _current_mb()
    out = {"case": case, "n": meta["n"]}
    try:
        seconds, info = CASES[case](meta, xy)
        out.update(status="ok", seconds=seconds, info=info)
    except SkipCase as err:
        out.update(status="skipped", note=str(err))
    except ImportError as err:
        out.update(status="skipped", note=f"not installed: {err}")
    out.update(peak_mb=_rss_mb(), base_mb=base)
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
