"""Point layers for the geo tests: shapes drawn in a local metric frame."""

from pathlib import Path

import numpy as np
import pyproj
import shapely

#: The repository's sample_data folder (see sample_data/README.md).
SAMPLES = Path(__file__).resolve().parents[2] / "sample_data"


def hex_sample(polygon, spacing, jitter=0.1, seed=0):
    """Jittered triangular lattice inside ``polygon``.

    Deterministic and dense enough that mu = 1.3 recovers the drawn parts and
    holes: interior edges have thresholds near 0.5, gaps of a few spacings
    stay open.
    """
    xmin, ymin, xmax, ymax = polygon.bounds
    h = spacing * np.sqrt(3) / 2
    j, i = np.mgrid[0:int((ymax - ymin) / h) + 2, 0:int((xmax - xmin) / spacing) + 2]
    x = xmin + (i + 0.5 * (j % 2) + 0.25) * spacing
    y = ymin + (j + 0.3) * h
    xy = np.column_stack([x.ravel(), y.ravel()])
    rng = np.random.default_rng(seed)
    xy = xy + rng.uniform(-jitter, jitter, xy.shape) * spacing
    return xy[shapely.contains_xy(polygon, xy[:, 0], xy[:, 1])]


def sample(polygon, spacing, seed=0):
    """Points filling ``polygon`` about ``spacing`` apart."""
    return hex_sample(polygon, spacing, seed=seed)


def local_frame(lon0, lat0):
    """Azimuthal equidistant CRS centred on (lon0, lat0): the local metric frame."""
    return pyproj.CRS.from_proj4(
        f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m +no_defs")


def to_crs(xy, src, dst):
    t = pyproj.Transformer.from_crs(src, dst, always_xy=True)
    x, y = t.transform(xy[:, 0], xy[:, 1])
    return np.column_stack([x, y])


def ring_with_hole_and_island(radius, hole_at=(0.0, 0.0), hole_radius=None):
    """A disk with a hole, plus a separate square island: 2 parts, 1 hole."""
    disk = shapely.Point(0, 0).buffer(radius, 64)
    hr = hole_radius if hole_radius is not None else radius / 3
    hole = shapely.Point(*hole_at).buffer(hr, 64)
    island = shapely.box(radius * 1.25, -radius * 0.25, radius * 1.75, radius * 0.25)
    return shapely.union(disk.difference(hole), island)
