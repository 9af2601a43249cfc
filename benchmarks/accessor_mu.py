"""A new mu through the accessor at 1M points (#12 part 4): what users meet.

``python benchmarks/accessor_mu.py [--n 1000000] [--repeat 2] [--process uniform]``

The points of ``benchmarks/patterns.py`` (uniform random by default, UTM
metres) as a GeoDataFrame in their UTM CRS and in lon/lat.  Once the layer's
Diagram is built (``gdf.soid.outline(mu=1.0)``, not timed here), each round
asks ``gdf.soid.outline(mu=m)`` at a mu not asked before (1.2, 1.21, ...: a
reconstruction is cached per mu, so every round is a new mu) and, for the
share of the core, ``Diagram.reconstruct(m)`` on the same Diagram at one more
new mu.  The fastest of ``--repeat`` rounds is printed, with the load.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import data  # noqa: E402
import patterns  # noqa: E402


def frames(process: str, n: int):
    """``{name: GeoDataFrame}``: the points in UTM and in lon/lat."""
    import geopandas as gpd
    from pyproj import Transformer

    xy = patterns.points(process, n)
    lon, lat = Transformer.from_crs(data.UTM_EPSG, 4326, always_xy=True).transform(*xy.T)
    return {
        "projected (UTM)": gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T),
                                            crs=data.UTM_EPSG),
        "lon/lat": gpd.GeoDataFrame(geometry=gpd.points_from_xy(lon, lat), crs=4326),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--process", default="uniform", choices=patterns.PROCESSES)
    args = ap.parse_args(argv)
    import logging

    import soid_geo

    logging.getLogger("soid_geo").setLevel(logging.ERROR)  # "shattered" per call
    print(f"soid_geo {soid_geo.__file__}; load {os.getloadavg()}")
    print("| layer | n | parts | gdf.soid.outline(mu) | Diagram.reconstruct(mu) |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, gdf in frames(args.process, args.n).items():
        layer = gdf.soid.prepare()
        layer.outline(mu=1.0)
        diagram = layer._inp.groups[0].diagram
        acc, core = [], []
        for i in range(args.repeat):
            mu = 1.2 + 0.02 * i
            t0 = time.perf_counter()
            out = layer.outline(mu=mu)
            acc.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            diagram.reconstruct(mu + 0.01)
            core.append(time.perf_counter() - t0)
        print(f"| {name} | {len(gdf):,} | {int(out.n_parts.iloc[0]):,} | {min(acc):.2f} s "
              f"| {min(core):.2f} s |", flush=True)
        del layer, diagram, out


if __name__ == "__main__":
    main()
