"""A/B of the core's speed on a 1M-point pattern: this tree against another checkout.

``python benchmarks/speed_ab.py TREE [TREE ...] [--only thomas uniform]``

For each tree (a checkout of soid_geo, e.g. ``git archive <commit> | tar -x -C
/tmp/before``; this repository is ``.``), in its own process, on the cached
points of ``benchmarks/patterns.py``: a built diagram, ``reconstruct(1.0)``
and its status first (untimed: the diagram's one-off free-edge table), then a
new mu's polygons (``reconstruct(mu).geometry`` at 1.2 and 1.5), then the
same with its status and labels read; and ``mu="auto"`` on a freshly built
diagram (``reconstruct().geometry`` after the build), and of that the bridge
cut's search (``core.bridges.bridge_faces`` on the same complex and mu, run
again: trees that have it).  Wall and CPU seconds, one run each: run it under
the benchmark lock, trees back to back.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _case(tree: str, processes: list) -> dict:
    sys.path.insert(0, tree)
    import scipy.spatial  # noqa: F401 - imports outside the timings

    import soid_geo

    assert soid_geo.__file__.startswith(str(Path(tree).resolve())), soid_geo.__file__
    sys.path.insert(1, str(HERE))
    import patterns

    out = {}
    for proc in processes:
        xy = patterns.points(proc, 1_000_000)
        d = soid_geo.Diagram(xy)
        r = d.reconstruct(1.0)
        r.geometry, r.status  # noqa: B018
        new = []
        for mu in (1.2, 1.5):
            t0, c0 = time.perf_counter(), time.process_time()
            r = d.reconstruct(mu)
            r.geometry  # noqa: B018
            t1, c1 = time.perf_counter(), time.process_time()
            r.status, r.labels  # noqa: B018
            new.append([mu, t1 - t0, c1 - c0, time.perf_counter() - t0,
                        time.process_time() - c0, r.n_parts])
        d = soid_geo.Diagram(xy)
        t0, c0 = time.perf_counter(), time.process_time()
        r = d.reconstruct()
        r.geometry  # noqa: B018
        out[proc] = {"new_mu": new, "auto": [time.perf_counter() - t0, time.process_time() - c0]}
        try:  # the bridge cut's own search again, on the same complex and mu (not cached)
            from soid_geo.core.bridges import bridge_faces
        except ImportError:  # a tree from before the cut
            continue
        t0, c0 = time.perf_counter(), time.process_time()
        _, n_cuts = bridge_faces(d._robust_view().cx, r.mu)
        out[proc]["bridges"] = [time.perf_counter() - t0, time.process_time() - c0, n_cuts]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="*", help="checkouts of soid_geo to compare")
    ap.add_argument("--only", nargs="+", default=["thomas", "uniform"])
    ap.add_argument("--case", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        print(json.dumps(_case(args.case, args.only)))
        return
    print("| tree | process | new mu (polygons), wall / CPU | with status, labels "
          "| mu='auto' after the build, wall / CPU | of it the bridge search (cuts) |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for tree in args.trees:
        res = subprocess.run([sys.executable, __file__, "--case", tree, "--only", *args.only],
                             capture_output=True, text=True, check=True)
        for proc, r in json.loads(res.stdout.strip().splitlines()[-1]).items():
            slow = max(r["new_mu"], key=lambda x: x[1])
            b = r.get("bridges")
            bridges = f"{b[0]:.2f} / {b[1]:.2f} s ({b[2]})" if b else "-"
            print(f"| {tree} | {proc} | {slow[1]:.2f} / {slow[2]:.2f} s at {slow[0]} "
                  f"({slow[5]:,} parts) | {slow[3]:.2f} / {slow[4]:.2f} s "
                  f"| {r['auto'][0]:.2f} / {r['auto'][1]:.2f} s | {bridges} |")


if __name__ == "__main__":
    main()
