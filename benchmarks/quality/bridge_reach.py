"""How far a bridge candidate's sides must grow: the cut at several reaches against the whole part.

    python -m benchmarks.quality.bridge_reach                  # the 270 runs of make quality
    python -m benchmarks.quality.bridge_reach --reach 8 16 32 --sizes 16000

:func:`soid_geo.core.bridges.bridge_faces` grows the two sides of each
candidate merge only within a graph distance of the merge
(``BRIDGE_REACH`` edges at mu, session 6); before, over the whole part,
which costs candidates x points (at 10M uniform random points, 18 searches
over the whole part).  For each run of ``make quality`` on the
k-th-neighbour scale this compares the faces barred and the cuts at each
reach with those of an unbounded reach (the whole part, the rule before);
docs/method.md ("Bridges across long gaps") has the table.
"""

from __future__ import annotations

import time

import numpy as np

from soid_geo.core import bridges as core_bridges


def main(argv=None):
    import argparse

    import soid_geo

    from .harness import DEFAULT_SEEDS, DEFAULT_SIZES
    from .processes import PROCESSES, sample
    from .regions import REGIONS, region

    ap = argparse.ArgumentParser(prog="python -m benchmarks.quality.bridge_reach",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--reach", nargs="+", type=float,
                    default=[2, 4, 8, 12, 16, 24, core_bridges.BRIDGE_REACH, 64])
    ap.add_argument("--sizes", nargs="+", type=int, default=list(DEFAULT_SIZES))
    ap.add_argument("--seeds", nargs="+", type=int, default=list(DEFAULT_SEEDS))
    ap.add_argument("--regions", nargs="+", default=list(REGIONS))
    ap.add_argument("--processes", nargs="+", default=list(PROCESSES))
    a = ap.parse_args(argv)
    reaches = [np.inf] + list(a.reach)
    differ = dict.fromkeys(reaches, 0)
    cut = dict.fromkeys(reaches, 0)
    spent = dict.fromkeys(reaches, 0.0)
    n_runs = 0
    for reg in a.regions:
        truth, _ = region(reg)
        for proc in a.processes:
            for n in a.sizes:
                for seed in a.seeds:
                    xy, _ = sample(proc, truth, n, seed, cache_key=reg)
                    d = soid_geo.Diagram(xy)
                    mu, _, scale = d.auto()
                    if scale != "knn":
                        continue
                    cx = d._robust_view().cx
                    n_runs += 1
                    base = None
                    for reach in reaches:
                        t = time.perf_counter()
                        faces, n_cuts = core_bridges.bridge_faces(cx, mu, reach=reach)
                        spent[reach] += time.perf_counter() - t
                        base = (faces, n_cuts) if base is None else base
                        cut[reach] += n_cuts > 0
                        if n_cuts != base[1] or not np.array_equal(faces, base[0]):
                            differ[reach] += 1
                            print(f"  differs at reach {reach:g}: {reg} {proc} n={n} seed={seed} "
                                  f"cuts {base[1]} -> {n_cuts}", flush=True)
    print(f"{n_runs} runs on the k-th-neighbour scale")
    print("| reach (edges at mu) | runs with another cut than the whole part | runs with a cut "
          "| search time, all runs |")
    print("| ---: | ---: | ---: | ---: |")
    for reach in reaches:
        name = "whole part (before)" if reach == np.inf else f"{reach:g}"
        print(f"| {name} | {differ[reach]} | {cut[reach]} | {spent[reach]:.1f} s |")


if __name__ == "__main__":
    main()
