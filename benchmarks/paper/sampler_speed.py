"""Speed and memory of the maximal Poisson-disk sampler.

    .venv/bin/python benchmarks/paper/sampler_speed.py [--n 10000 100000 1000000] [--certify]

For each target size n, the radius giving about n points in the unit
square; reports points, seconds, peak memory (tracemalloc, numpy arrays)
and optionally certifies maximality (a Delaunay triangulation: slow at 1M).
"""

import argparse
import time
import tracemalloc

import numpy as np
from common import REPO  # noqa: F401  (puts the repository on sys.path)

from soid_geo.sampling import SATURATION_DENSITY, is_maximal, poisson_disk, poisson_disk_in


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--certify", action="store_true", help="also run is_maximal")
    ap.add_argument("--polygon", action="store_true", help="a disk with a hole instead")
    args = ap.parse_args()
    import shapely

    domain = (0.0, 0.0, 1.0, 1.0)
    if args.polygon:
        domain = shapely.Point(0.5, 0.5).buffer(0.5, 64).difference(
            shapely.Point(0.6, 0.5).buffer(0.2, 64))
    area = 1.0 if not args.polygon else domain.area
    print("| target n | radius | points | seconds | peak MB | maximal |")
    print("|---|---|---|---|---|---|")
    for n in args.n:
        r = float(np.sqrt(SATURATION_DENSITY * area / n))
        tracemalloc.start()
        t = time.perf_counter()
        if args.polygon:
            pts = poisson_disk_in(domain, r, seed=0)
        else:
            pts = poisson_disk(r, domain, seed=0)
        dt = time.perf_counter() - t
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        ok = is_maximal(pts, r, domain) if args.certify else "not checked"
        print(f"| {n} | {r:.3g} | {len(pts)} | {dt:.2f} | {peak:.0f} | {ok} |")


if __name__ == "__main__":
    main()
