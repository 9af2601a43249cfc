"""mu='auto''s background neighbour query on an idle and on a busy machine, tree against tree.

``python benchmarks/busy_query.py TREE [TREE ...] [--busy 0 2] [--process uniform] [--n N]``

The k-nearest-neighbour query of ``mu="auto"`` (``robust.NeighbourQuery``)
runs at the lowest priority during the triangulation.  On an idle machine it
gets the free core; on a busy one it gets next to nothing, and whatever
waits for it waits for a starved thread.  For each ``--busy`` count (CPU-bound
programs at normal priority, started by this script and stopped after it)
and each tree (a checkout, e.g. ``git archive <commit> | tar -x -C
/tmp/before``; this repository is ``.``), in a fresh process on the cached
points of ``benchmarks/patterns.py``: the wall seconds of ``Diagram(xy)``,
of ``reconstruct().geometry`` after it (``mu="auto"``), and of a fresh
``Diagram(xy).reconstruct(1.0).geometry`` (a numeric mu), the share of the
query the background thread did during the build and the blocks
``result()`` did again (a thread that got no time).  One run each: run it
under the benchmark lock, so the only load is the one it makes.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _case(tree: str, process: str, n: int) -> dict:
    sys.path.insert(0, str(Path(tree).resolve()))
    import scipy.spatial  # noqa: F401 - imports outside the timings

    import soid_geo

    assert soid_geo.__file__.startswith(str(Path(tree).resolve())), soid_geo.__file__
    sys.path.insert(1, str(HERE))
    import patterns

    xy = patterns.points(process, n)
    t0 = time.perf_counter()
    d = soid_geo.Diagram(xy)
    t1 = time.perf_counter()
    q = d._query
    share = None if q is None else q._done / len(q.xy)
    r = d.reconstruct()
    r.geometry  # noqa: B018 - the work
    t2 = time.perf_counter()
    del d, r
    t3 = time.perf_counter()
    soid_geo.Diagram(xy).reconstruct(1.0).geometry  # noqa: B018
    t4 = time.perf_counter()
    return {"build": t1 - t0, "auto_after": t2 - t1, "auto": t2 - t0, "mu1": t4 - t3,
            "share": share, "redone": getattr(q, "_redone", None)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="*", default=["."])
    ap.add_argument("--busy", type=int, nargs="+", default=[0, 2],
                    help="CPU-bound programs running meanwhile (one row set per count)")
    ap.add_argument("--process", default="uniform")
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--case", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        print(json.dumps(_case(args.case, args.process, args.n)))
        return
    print(f"{args.process}, n={args.n:,}, {os.cpu_count()} cores, "
          f"load {' '.join(f'{v:.1f}' for v in os.getloadavg())} at the start, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print("| busy programs | tree | Diagram(xy) | mu='auto' after it | outline mu='auto' "
          "| outline mu=1 | query done in the build | blocks done again |")
    print("| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for busy in args.busy:
        hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                for _ in range(busy)]
        try:
            time.sleep(0.5 if busy else 0)
            for tree in args.trees:
                out = subprocess.run(
                    [sys.executable, __file__, "--case", tree, "--process", args.process,
                     "--n", str(args.n)], capture_output=True, text=True, check=True)
                c = json.loads(out.stdout.strip().splitlines()[-1])
                share = "-" if c["share"] is None else f"{100 * c['share']:.0f} %"
                redone = "-" if c["redone"] is None else str(c["redone"])
                print(f"| {busy} | {tree} | {c['build']:.2f} s | {c['auto_after']:.2f} s "
                      f"| {c['auto']:.2f} s | {c['mu1']:.2f} s | {share} | {redone} |",
                      flush=True)
        finally:
            for h in hogs:
                h.kill()
                h.wait()


if __name__ == "__main__":
    main()
