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
