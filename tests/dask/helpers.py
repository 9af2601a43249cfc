"""Point layers and comparisons for the dask tests."""

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely
from shapely.geometry import Point

from soid_geo.sampling import poisson_disk_in


def blob_layer(seed=0, crs=None, offset=(500.0, 0.0), scale=1.0):
    """Three parts (a disk with a hole, a bar, a ring) sampled with a maximal
    Poisson-disk sample (radius 1): about 800 points, holes and gaps wide
    enough to stay open at mu = 1.  The default offset keeps the coordinates
    from looking like lon/lat."""
    disk = Point(0, 0).buffer(16, 48).difference(Point(3, 2).buffer(5, 32))
    bar = shapely.box(20, -14, 26, 14)
    ring = Point(44, 0).buffer(10, 48).difference(Point(44, 0).buffer(6, 32))
    xy = poisson_disk_in(shapely.union_all([disk, bar, ring]), 1.0, seed=seed)
    xy = xy * scale + np.asarray(offset)
    key = np.where(xy[:, 0] < 18 * scale + offset[0], "disk",
                   np.where(xy[:, 0] < 30 * scale + offset[0], "bar", None))
    return gpd.GeoDataFrame({"part": pd.array(key, dtype=object), "i": np.arange(len(xy))},
                            geometry=gpd.points_from_xy(*xy.T), crs=crs)


def assert_same_region(a, b, rel=1e-9):
    """Two (Multi)Polygons cover the same region: valid, symmetric difference of no area."""
    assert a.is_valid and b.is_valid
    scale = max(a.area, b.area, 1e-300)
    assert shapely.symmetric_difference(a, b).area <= rel * scale, (a.area, b.area)


def assert_same_outline(out, ref, rel=1e-9, exact=False):
    """``out`` is the accessor's ``ref``: same columns, dtypes, values and regions."""
    assert list(out.columns) == list(ref.columns)
    assert out.dtypes.equals(ref.dtypes), (out.dtypes, ref.dtypes)
    assert len(out) == len(ref)
    assert out.crs == ref.crs
    cols = [c for c in ref.columns if c != "geometry"]
    for c in cols:
        x, y = out[c].to_numpy(), ref[c].to_numpy()
        if ref[c].dtype.kind == "f" and not exact:
            np.testing.assert_allclose(x, y, rtol=rel, atol=0, err_msg=c, equal_nan=True)
        else:
            assert pd.Series(x).equals(pd.Series(y)), (c, x, y)
    for ga, gb in zip(out.geometry, ref.geometry):
        if exact:
            assert ga.equals(gb)
        assert_same_region(ga, gb, rel)
    assert out.attrs == ref.attrs
