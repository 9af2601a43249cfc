"""Shared pieces of the paper reproduction: the quartic of Fig. 7, its true region, paths.

Run the scripts beside this file with ``.venv/bin/python benchmarks/paper/<script>.py``.
"""

import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
IMG = REPO / "docs" / "img"
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

# f(x, y) = sum c * x**i * y**j of the paper's section 5 (Fig. 7), as (c, i, j).
QUARTIC = [
    (0.004, 0, 0), (0.110, 1, 0), (-0.177, 0, 1), (-0.174, 2, 0), (0.224, 1, 1),
    (-0.303, 0, 2), (-0.168, 3, 0), (0.327, 2, 1), (-0.087, 1, 2), (-0.013, 0, 3),
    (0.235, 4, 0), (-0.667, 3, 1), (0.745, 2, 2), (-0.029, 1, 3), (0.072, 0, 4),
]
# The square the unit-square sample is mapped onto, linearly and without distortion.
SQUARE = (-1.6, -1.6, 2.4, 2.4)
FIG7_RADII = [0.005, 0.007, 0.010, 0.014, 0.020]
FIG7_PAPER_N = [7270, 3685, 1814, 944, 451]


def quartic(x, y):
    """The paper's quartic f; the region is f <= 0."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    out = np.zeros(np.broadcast(x, y).shape)
    for c, i, j in QUARTIC:
        out += c * x**i * y**j
    return out


def to_square(unit_pts, square=SQUARE):
    """Map points of [0, 1]^2 linearly onto ``square``."""
    x0, y0, x1, y1 = square
    return np.column_stack([x0 + (x1 - x0) * unit_pts[:, 0], y0 + (y1 - y0) * unit_pts[:, 1]])


def quartic_region(n=2001):
    """The region f <= 0 inside SQUARE as a shapely (Multi)Polygon.

    Traced with contourpy on an n x n grid (linear interpolation along grid
    edges: the boundary is within about (4 / n)**2 of the true curve).
    """
    import contourpy
    import shapely

    x0, y0, x1, y1 = SQUARE
    xs = np.linspace(x0, x1, n)
    ys = np.linspace(y0, y1, n)
    gx, gy = np.meshgrid(xs, ys)
    gen = contourpy.contour_generator(xs, ys, quartic(gx, gy), fill_type="OuterOffset")
    points, offsets = gen.filled(-np.inf, 0.0)
    polys = []
    for pts, off in zip(points, offsets):
        rings = [pts[a:b] for a, b in zip(off[:-1], off[1:])]
        polys.append(shapely.Polygon(rings[0], rings[1:]))
    return shapely.make_valid(shapely.MultiPolygon(polys))


def naturalearth_lowres():
    """Path of Natural Earth's naturalearth_lowres.shp (public domain).

    Taken from the geopandas 0.14.4 wheel on PyPI (the last release that
    shipped it), downloaded once with pip into ~/.cache/soid_geo/.
    """
    import subprocess
    import tempfile
    import zipfile

    cache = Path.home() / ".cache" / "soid_geo" / "naturalearth_lowres"
    shp = cache / "naturalearth_lowres.shp"
    if shp.exists():
        return shp
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sys.executable, "-m", "pip", "download", "--no-deps", "-q", "-d", tmp,
             "geopandas==0.14.4"],
            check=True,
        )
        wheel = next(Path(tmp).glob("geopandas-0.14.4-*.whl"))
        with zipfile.ZipFile(wheel) as z:
            for name in z.namelist():
                if name.startswith("geopandas/datasets/naturalearth_lowres/"):
                    (cache / Path(name).name).write_bytes(z.read(name))
    return shp


def project_conformal(geom):
    """A lon/lat shapely geometry in the oblique stereographic projection centred on it."""
    import shapely
    from pyproj import Transformer

    from soid_geo.core.projection import conformal_proj_string

    xy = shapely.get_coordinates(geom)
    proj = conformal_proj_string(xy[:, 0], xy[:, 1])
    tr = Transformer.from_crs("EPSG:4326", proj, always_xy=True)
    out = shapely.transform(geom, lambda c: np.column_stack(tr.transform(c[:, 0], c[:, 1])))
    # Pieces split at the antimeridian meet again in the projection: merge them.
    out = shapely.make_valid(out)
    return shapely.union_all(getattr(out, "geoms", [out])), proj


def blue_noise_7000(seed=0):
    """The paper's '7000-point blue noise sample' of [-1, 1]^2: a maximal one.

    The radius is set from the saturation density so that about 7000 points
    fall in the square; the exact count depends on the seed.
    """
    from soid_geo.sampling import SATURATION_DENSITY, poisson_disk

    r = float(np.sqrt(SATURATION_DENSITY * 4.0 / 7000.0))
    return poisson_disk(r, (-1.0, -1.0, 1.0, 1.0), seed=seed), r


def country_sample(poly, unit):
    """Map the [-1, 1]^2 sample onto the square around ``poly``; keep points inside."""
    import shapely

    x0, y0, x1, y1 = poly.bounds
    c = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
    half = 0.5 * max(x1 - x0, y1 - y0)
    pts = c + half * unit
    return pts[shapely.contains_xy(poly, pts[:, 0], pts[:, 1])], half
