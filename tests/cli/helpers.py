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




# Bad command lines: args (with {tmp} the folder of the inputs made by the
# `bad_inputs` fixture, {out} an empty output folder), exit code, words the
# one-line message must contain.  Code 0 marks a case that must succeed.
BAD = {
    "missing input": (["outline", "{tmp}/nope.gpkg", "{out}/o.gpkg"], 2, ["nope.gpkg",
                                                                           "does not exist"]),
    "unreadable input": (["outline", "{tmp}/junk.gpkg", "{out}/o.gpkg"], 1, ["junk.gpkg"]),
    "unknown layer": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "--layer", "nope"], 2,
                      ["layer 'nope'", "pts"]),
    "no layer chosen": (["outline", "{tmp}/two.gpkg", "{out}/o.gpkg"], 2, ["--layer", "pts"]),
    "unknown field": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "--by", "sit"], 2,
                      ["--by", "'sit'", "did you mean 'site'"]),
    "non-point layer": (["outline", "{tmp}/two.gpkg", "{out}/o.gpkg", "--layer", "zones"], 1,
                        ["zones", "Polygon"]),
    "empty layer": (["outline", "{tmp}/empty.gpkg", "{out}/o.gpkg"], 1, ["empty",
                                                                          "no features"]),
    "empty after where": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "-where",
                           "val < 0"], 1, ["no features matching -where"]),
    "bad where": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "-where", "nocol = 1"], 2,
                  ["-where", "nocol"]),
    "unknown driver": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "-f", "NoSuch"], 2,
                       ["NoSuch"]),
    "unguessable driver": (["outline", "{tmp}/points.gpkg", "{out}/o.xyz"], 2, [".xyz", "-f"]),
    "bad mu": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "--mu", "-1"], 2,
               ["--mu", "-1"]),
    "bad mu word": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "--mu", "big"], 2,
                    ["--mu", "big"]),
    "output folder missing": (["outline", "{tmp}/points.gpkg", "{out}/no/o.gpkg"], 2,
                              ["no", "does not exist"]),
    "aux folder missing": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "--labels",
                            "{out}/no/l.gpkg"], 2, ["l.gpkg", "does not exist"]),
    "bad lco": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "-lco", "NOEQUALS"], 2,
                ["-lco", "NOEQUALS"]),
    "bad crs": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "-t_srs", "EPSG:0"], 2,
                ["-t_srs", "EPSG:0"]),
    "bad min-hole": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "--min-hole", "-3"], 2,
                     ["--min-hole"]),
    "overwrite and append": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "-overwrite",
                              "-append"], 2, ["-overwrite", "-append"]),
    "output is input": (["outline", "{tmp}/points.gpkg", "{tmp}/points.gpkg", "-nln", "x"], 2,
                        ["is the input"]),
    "unknown option": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "--nope"], 2,
                       ["--nope"]),
    "missing argument": (["outline", "{tmp}/points.gpkg"], 2, ["OUTPUT"]),
    "too few points": (["outline", "{tmp}/points.gpkg", "{out}/o.gpkg", "-where", "val < 2"],
                       0, []),
    "spectrum missing input": (["spectrum", "{tmp}/nope.shp"], 2, ["nope.shp"]),
    "spectrum unknown field": (["spectrum", "{tmp}/points.gpkg", "--by", "zzz"], 2, ["zzz"]),
    "spectrum non-point": (["spectrum", "{tmp}/two.gpkg", "--layer", "zones"], 1, ["Polygon"]),
    "spectrum plot folder": (["spectrum", "{tmp}/points.gpkg", "--plot", "{out}/no/s.png"], 2,
                             ["s.png"]),
    "spectrum plot type": (["spectrum", "{tmp}/points.gpkg", "--plot", "{out}/s.xyz"], 2,
                           [".xyz"]),
    "spectrum bad mus": (["spectrum", "{tmp}/points.gpkg", "--mus", "1,x"], 2, ["--mus"]),
}
