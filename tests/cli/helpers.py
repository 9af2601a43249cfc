"""Helpers of the CLI and io tests: point layers written into tmp dirs, digests."""

import hashlib
import os
from pathlib import Path

import geopandas as gpd
import numpy as np

REPO = Path(__file__).resolve().parents[2]
SOID = REPO / ".venv" / "bin" / "soid"

# Extension of each format under test.
FORMATS = {
    "ESRI Shapefile": ".shp",
    "GPKG": ".gpkg",
    "GeoJSON": ".geojson",
    "FlatGeobuf": ".fgb",
    "Parquet": ".parquet",
}
GDAL_FORMATS = [f for f in FORMATS if f != "Parquet"]
ENGINES = ["pyogrio", "fiona"]


def ring_points(cx=0.0, cy=0.0, inner=3.0, outer=8.0, step=1.0):
    """Grid points of an annulus (one part, one hole) around (cx, cy)."""
    g = np.arange(-outer, outer + step / 2, step)
    x, y = np.meshgrid(g, g)
    x, y = x.ravel(), y.ravel()
    r = np.hypot(x, y)
    keep = (r <= outer) & (r >= inner)
    return np.column_stack([x[keep] + cx, y[keep] + cy])


def sample_frame(crs="EPSG:3857", scale=1000.0):
    """Two annuli in a projected CRS with a `site` and a `val` field."""
    a = ring_points(0, 0) * scale
    b = ring_points(30, 0) * scale
    xy = np.vstack([a, b])
    site = np.array(["a"] * len(a) + ["b"] * len(b), dtype=object)
    return gpd.GeoDataFrame(
        {"site": site, "val": np.arange(len(xy), dtype=np.int64)},
        geometry=gpd.points_from_xy(xy[:, 0], xy[:, 1]),
        crs=crs,
    )


def write_frame(frame, path, layer=None, engine="pyogrio"):
    path = str(path)
    if path.endswith(".parquet"):
        frame.to_parquet(path)
    else:
        kw = {"layer": layer} if layer else {}
        frame.to_file(path, engine=engine, **kw)
    return path


def dataset_paths(path):
    """All files of a dataset (Shapefile sidecars included)."""
    path = Path(path)
    if path.suffix.lower() == ".shp":
        return sorted(p for p in path.parent.iterdir()
                      if p.name.lower().startswith(path.stem.lower() + "."))
    return [path] if path.exists() else []


def digest(path):
    """SHA-256 of every file of a dataset, by name."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in dataset_paths(path)}


def folder_listing(folder):
    """Every entry of a folder, hidden ones too (temporary leftovers would show)."""
    return sorted(os.listdir(folder))


