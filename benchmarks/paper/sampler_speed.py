"""Speed and memory of the maximal Poisson-disk sampler.

    .venv/bin/python benchmarks/paper/sampler_speed.py [--n 10000 100000 1000000]
        [--polygon] [--certify]

For each target size n, the radius giving about n points in the unit square
(or in a disk with a hole, ``--polygon``).  Each size runs in a fresh process:
wall and CPU seconds of the sampler call and the process's peak resident
memory.  ``--certify`` also runs :func:`soid_geo.sampling.is_maximal` (a
Delaunay triangulation: slower than sampling).
"""

import argparse
import json
import subprocess
import sys

from common import REPO

CHILD = r"""
import json, resource, sys, time
import numpy as np
import shapely
sys.path.insert(0, {repo!r})
from soid_geo.sampling import SATURATION_DENSITY, is_maximal, poisson_disk, poisson_disk_in
n, polygon, certify = {n}, {polygon}, {certify}
if polygon:
    hole = shapely.Point(0.6, 0.5).buffer(0.2, 64)
    dom = shapely.Point(0.5, 0.5).buffer(0.5, 64).difference(hole)
    area = dom.area
else:
    dom, area = (0.0, 0.0, 1.0, 1.0), 1.0
r = float(np.sqrt(SATURATION_DENSITY * area / n))
w, c = time.perf_counter(), time.process_time()
pts = poisson_disk_in(dom, r, seed=0) if polygon else poisson_disk(r, dom, seed=0)
w, c = time.perf_counter() - w, time.process_time() - c
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
ok = bool(is_maximal(pts, r, dom)) if certify else None
print(json.dumps(dict(n=n, r=r, points=len(pts), wall=w, cpu=c, rss=rss, maximal=ok)))
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--polygon", action="store_true", help="a disk with a hole")
    ap.add_argument("--certify", action="store_true", help="also run is_maximal")
    args = ap.parse_args()
    print(f"domain: {'disk with a hole' if args.polygon else 'unit square'}\n")
    print("| target n | radius | points | wall s | CPU s | peak RSS MB | maximal |")
    print("|---|---|---|---|---|---|---|")
    for n in args.n:
        code = CHILD.format(repo=str(REPO), n=n, polygon=args.polygon, certify=args.certify)
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True)
        x = json.loads(out.stdout.strip().splitlines()[-1])
        ok = "not checked" if x["maximal"] is None else x["maximal"]
        print(f"| {n} | {x['r']:.3g} | {x['points']} | {x['wall']:.2f} | {x['cpu']:.2f} "
              f"| {x['rss']:.0f} | {ok} |")


if __name__ == "__main__":
    main()
