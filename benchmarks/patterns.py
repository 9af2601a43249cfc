"""Speed on any point pattern (#12 part 4): each process of the quality benchmark at 1M points.

``python benchmarks/patterns.py [--n 1000000] [--only uniform thomas ...] [--repeat 2] [--docs]``

The six processes of ``benchmarks/quality/processes.py`` (uniform random,
Thomas clusters, a 20x density gradient, geocoded addresses with 30 % exact
duplicates, uniform plus 1 % gross outliers, maximal blue noise as the
control) sample the region of ``benchmarks/data.py`` (2 parts, 3 holes, in UTM
metres, 20 km across); the blue noise is the benchmark's own cached maximal
Poisson-disk sample of it.  Each process runs in a fresh process (one
``--case`` child per process and run), in rounds over all the processes (so
each sees the machine's load of every round); the fastest of ``--repeat``
rounds is kept for each timing (with ``--merge``, also of the runs before).
Timed, each from its own start:

``outline``
    ``Diagram(xy).reconstruct().geometry``: what ``soid_geo.outline(xy)``
    does (``mu="auto"``, the default).
``outline mu=1``
    ``Diagram(xy).reconstruct(1.0).geometry``: the paper's diagram.
``new mu``
    On that diagram, ``reconstruct(mu).geometry`` at mu = 1.2 and 1.5 (the
    slower is kept): a new mu with all its rings, parts and polygons; and
    with its ``status`` and ``labels`` read too (computed on first read: the
    label pass, irregularities and judging), ``new_mu_full``.
``accessor``
    ``gdf.soid.outline()`` on a lon/lat GeoDataFrame of the points (making
    the frame is not timed): projection, outline, lon/lat rows, measures.

``--docs`` writes the table into ``docs/benchmarks.md`` (between
``<!-- patterns:start -->`` and ``<!-- patterns:end -->``) and the raw figures
to ``docs/img/bench_patterns.json``.

``--split`` times instead where ``mu="auto"``'s outline goes, one fresh
process per pattern: the build (``Diagram(xy)``, during whose triangulation
an idle core starts the 12-neighbour query: ``query_in_build`` is the share it
did), the k-th-neighbour scale (``robust.edge_correction`` with what is left
of that query, ``robust_scale``,
``rescaled``), the choice of mu (``Diagram.auto`` without the scale), the
bridge search (``bridges.bridge_faces``) and the rest (the outline at the
chosen mu and its MultiPolygon), against the paper's outline at mu=1; with
``--docs`` it draws ``docs/img/bench_auto_split.png`` (and its JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(HERE))

import data  # noqa: E402

PROCESSES = ("blue_noise", "uniform", "thomas", "gradient", "geocoded", "outliers")
NEW_MUS = (1.2, 1.5)


def points(process: str, n: int) -> np.ndarray:
    """The points of ``process`` (UTM metres), cached next to the benchmark's own."""
    if process == "blue_noise":
        return np.load(data.dataset(n, gpkg=False)["xy"])
    path = data.cache_dir() / f"pattern_{process}_{n}_0.npy"
    if not path.exists():
        import shapely.affinity

        from benchmarks.quality import processes

        reg = shapely.affinity.affine_transform(
            data.region(), [data.SCALE, 0, 0, data.SCALE, *data.OFFSET])
        xy, _ = processes.sample(process, reg, n, seed=0)
        np.save(path, xy)
    return np.load(path)


def _query_share(d) -> float | None:
    """Share of mu='auto''s neighbour query the build's idle core did (None: not started)."""
    q = getattr(d, "_query", None)
    return None if q is None else q._done / max(len(q.xy), 1)


def _case(process: str, n: int) -> dict:
    """All timings of one process, in this (fresh) process."""
    import scipy.spatial  # noqa: F401 - imports stay outside the timings (as in run.py)

    import soid_geo

    xy = points(process, n)
    out = {"process": process, "n": int(len(xy))}
    t0, c0 = time.perf_counter(), time.process_time()
    d = soid_geo.Diagram(xy)
    out["query_in_build"] = _query_share(d)
    r = d.reconstruct()
    r.geometry  # noqa: B018 - part of the work
    out["outline"] = time.perf_counter() - t0
    out["outline_cpu"] = time.process_time() - c0  # all threads: steadier on a shared machine
    out["auto_mu"], out["auto_rule"], out["auto_parts"] = float(r.mu), r.mu_rule, r.n_parts
    out["status"] = r.status
    del r, d
    t0 = time.perf_counter()
    d = soid_geo.Diagram(xy)
    r = d.reconstruct(1.0)
    r.geometry  # noqa: B018
    out["outline_mu1"] = time.perf_counter() - t0
    out["mu1_parts"] = r.n_parts
    # Not timed: a diagram's first status read builds its free-edge table, once.
    r.status  # noqa: B018
    new = []
    for mu in NEW_MUS:
        t0, c0 = time.perf_counter(), time.process_time()
        r = d.reconstruct(mu)
        r.geometry  # noqa: B018
        t1, c1 = time.perf_counter(), time.process_time()
        r.status, r.labels  # noqa: B018 - read on first use: the label pass, irregularities
        new.append((t1 - t0, mu, r.n_parts, c1 - c0, time.perf_counter() - t0))
    (out["new_mu"], out["new_mu_at"], out["new_mu_parts"], out["new_mu_cpu"],
     out["new_mu_full"]) = max(new)
    del d, r
    import geopandas as gpd
    from pyproj import Transformer

    lon, lat = Transformer.from_crs(data.UTM_EPSG, 4326, always_xy=True).transform(*xy.T)
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(lon, lat), crs=4326)
    t0, c0 = time.perf_counter(), time.process_time()
    frame = gdf.soid.outline()
    out["accessor"] = time.perf_counter() - t0
    out["accessor_cpu"] = time.process_time() - c0
    out["accessor_rows"] = len(frame)
    return out


def _split(process: str, n: int) -> dict:
    """Where ``mu="auto"``'s outline of ``process`` goes, in this (fresh) process."""
    import scipy.spatial  # noqa: F401 - imports stay outside the timings

    import soid_geo
    from soid_geo.core import diagram

    spent = {"scale": 0.0, "bridges": 0.0, "auto": 0.0}

    def timed(fn, key):
        def run(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[key] += time.perf_counter() - t
        return run

    for name in ("edge_correction", "robust_scale", "rescaled"):
        setattr(diagram, name, timed(getattr(diagram, name), "scale"))
    diagram.bridge_faces = timed(diagram.bridge_faces, "bridges")
    diagram.Diagram.auto = timed(diagram.Diagram.auto, "auto")
    xy = points(process, n)
    t0 = time.perf_counter()
    d = soid_geo.Diagram(xy)
    t1 = time.perf_counter()
    share = _query_share(d)
    d.reconstruct().geometry  # noqa: B018 - the work
    total = time.perf_counter() - t0
    del d
    t2 = time.perf_counter()
    soid_geo.Diagram(xy).reconstruct(1.0).geometry  # noqa: B018
    mu1 = time.perf_counter() - t2
    choice = spent["auto"] - spent["scale"]  # the scale is made inside auto()
    return {"process": process, "n": int(len(xy)), "total": total, "mu1": mu1,
            "build": t1 - t0, "scale": spent["scale"], "choice": choice,
            "bridges": spent["bridges"], "query_in_build": share,
            "rest": total - (t1 - t0) - spent["auto"] - spent["bridges"]}


SPLIT = (("build", "build (Diagram(xy))"),
         ("scale", "k-th-neighbour scale (the 12-NN query the build left)"),
         ("choice", "choice of mu"), ("bridges", "bridge search"),
         ("rest", "outline at the chosen mu"))


def split_figure(rows: list, path: Path, title: str) -> None:
    """Stacked bars of :func:`_split`'s stages per pattern, the mu=1 outline as a tick."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    y = np.arange(len(rows))[::-1]
    left = np.zeros(len(rows))
    colours = ("#9e9e9e", "#d95f02", "#7570b3", "#e7298a", "#1b9e77")
    for (key, label), c in zip(SPLIT, colours):
        w = np.array([max(r[key], 0.0) for r in rows])
        ax.barh(y, w, left=left, color=c, label=label, height=0.6)
        left += w
    ax.scatter([r["mu1"] for r in rows], y, marker="|", s=400, color="black", zorder=3,
               label="outline at mu=1")
    blue = next((r["total"] for r in rows if r["process"] == "blue_noise"), None)
    if blue is not None:
        ax.axvline(1.3 * blue, color="black", ls=":", lw=1, label="1.3x blue noise's")
    ax.set_yticks(y, [r["process"] for r in rows])
    ax.set_xlabel("seconds (wall), 1M points")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=4, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: The timings of a row; the faster of several runs is kept for each.
TIMINGS = ("outline", "outline_cpu", "outline_mu1", "new_mu", "new_mu_cpu", "new_mu_full",
           "accessor", "accessor_cpu")


def best_of(best: dict, res: dict) -> dict:
    """``best`` with each faster timing of ``res`` (other fields kept from the first run)."""
    best = dict(best)
    for k, v in res.items():
        if k in TIMINGS:
            best[k] = min(v, best.get(k, np.inf))
        else:
            best.setdefault(k, v)
    return best


def run(process: str, n: int, timeout: float) -> dict:
    """One fresh-process run of one process."""
    cmd = [sys.executable, __file__, "--case", process, "--n", str(n)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode:
        raise RuntimeError(f"{process}: {proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def table(results: dict) -> str:
    """The markdown table, each time also as a multiple of blue noise's in the same run."""
    rows = results["rows"]
    base = next((r for r in rows if r["process"] == "blue_noise"), None)

    def cell(r, key):
        if key not in r:  # a row from before the column existed
            return "-"
        s = f"{r[key]:.2f} s"
        if base is not None and r is not base and key in base:
            s += f" ({r[key] / base[key]:.2f}x)"
        return s

    lines = [
        "| process | n | outline (mu='auto') | its CPU | mu chosen, parts, status "
        "| outline mu=1 (parts) | new mu on the diagram (parts) | with status, labels "
        "| auto / outline mu=1 | gdf.soid.outline() | its CPU |",
        "| --- | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        full = f"{r['new_mu_full']:.2f} s" if "new_mu_full" in r else "-"
        lines.append(
            f"| {r['process']} | {r['n']:,} | {cell(r, 'outline')} | {cell(r, 'outline_cpu')} "
            f"| {r['auto_mu']:.3g} ({r['auto_rule']}), {r['auto_parts']}, {r['status']} "
            f"| {cell(r, 'outline_mu1')} ({r['mu1_parts']:,}) "
            f"| {r['new_mu']:.2f} s, CPU {r.get('new_mu_cpu', float('nan')):.2f} s, at "
            f"{r['new_mu_at']} ({r['new_mu_parts']:,}) | {full} "
            f"| {r['outline'] / r['outline_mu1']:.2f}x | {cell(r, 'accessor')} "
            f"| {cell(r, 'accessor_cpu')} |"
        )
    return "\n".join(lines)


def report(results: dict) -> str:
    return (
        f"Generated by `{results['command']}` on {results['date']} ({results['machine']}; "
        f"load average (1, 5, 15 min) at the start of each round over the processes: "
        f"{results['load']}). Best of {results['repeat']} fresh-process runs per cell, one "
        "per round; in brackets, the multiple of blue "
        "noise's time in the same run; CPU: process time over all threads, steadier than wall "
        "time on a shared machine.\n\n" + table(results)
    )


def write_docs(results: dict, text: str) -> None:
    img = REPO / "docs" / "img"
    img.mkdir(parents=True, exist_ok=True)
    (img / "bench_patterns.json").write_text(json.dumps(results, indent=1))
    doc = REPO / "docs" / "benchmarks.md"
    start, end = "<!-- patterns:start -->", "<!-- patterns:end -->"
    body = doc.read_text()
    if start not in body:
        body += f"\n{start}\n{end}\n"
    pre, rest = body.split(start, 1)
    post = rest.split(end, 1)[1]
    doc.write_text(f"{pre}{start}\n{text}\n{end}{post}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="points per process")
    ap.add_argument("--only", nargs="+", choices=PROCESSES, help="run only these processes")
    ap.add_argument("--repeat", type=int, default=2, help="fresh-process runs; the fastest kept")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per run")
    ap.add_argument("--merge", action="store_true", help="add to the last results")
    ap.add_argument("--docs", action="store_true", help="write docs/benchmarks.md's table")
    ap.add_argument("--report", action="store_true",
                    help="run nothing: print (and with --docs write) the last results")
    ap.add_argument("--split", action="store_true",
                    help="time the stages of mu='auto' instead (with --docs: the figure)")
    ap.add_argument("--case", choices=PROCESSES, help=argparse.SUPPRESS)
    ap.add_argument("--case-split", choices=PROCESSES, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        print(json.dumps(_case(args.case, args.n)))
        return
    if args.case_split:
        print(json.dumps(_split(args.case_split, args.n)))
        return
    if args.split:
        chosen = args.only or PROCESSES
        for process in chosen:
            points(process, args.n)
        rows = []
        for process in chosen:
            cmd = [sys.executable, __file__, "--case-split", process, "--n", str(args.n)]
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout,
                                 check=True)
            rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
            print(json.dumps(rows[-1]), file=sys.stderr)
        load = " ".join(f"{x:.1f}" for x in os.getloadavg())
        cmd = " ".join(["benchmarks/patterns.py", *(sys.argv[1:] if argv is None else argv)])
        when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
        title = f"mu='auto' at 1M points, stage by stage ({cmd}; {when}, load {load})"
        for r in rows:
            q = r.get("query_in_build")
            print(f"{r['process']:10s} " + "  ".join(f"{k} {r[k]:.2f}" for k, _ in SPLIT)
                  + f"  total {r['total']:.2f}  mu=1 {r['mu1']:.2f}"
                  + ("" if q is None else f"  query done in the build {q:.0%}"))
        if args.docs:
            img = REPO / "docs" / "img"
            (img / "bench_auto_split.json").write_text(json.dumps(
                {"command": cmd, "date": when, "load": load, "rows": rows}, indent=1))
            split_figure(rows, img / "bench_auto_split.png", title)
        return
    out_json = data.cache_dir() / f"patterns_{args.n}.json"
    if args.report:
        results = json.loads(out_json.read_text())
        text = report(results)
        print(text)
        if args.docs:
            write_docs(results, text)
        return
    cmd = " ".join(["benchmarks/patterns.py", *(sys.argv[1:] if argv is None else argv)])
    results = {"command": cmd, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               "machine": f"{os.cpu_count()} cores", "repeat": args.repeat, "load": "",
               "rows": []}
    if args.merge and out_json.exists():
        results = json.loads(out_json.read_text())
        results["command"] += "; " + cmd
    chosen = args.only or PROCESSES
    for process in chosen:
        points(process, args.n)  # drawn once, outside the timing
    # Round after round over the processes (not each process's repeats in a
    # row), so that every process sees the machine's load of each round;
    # with --merge, earlier runs of a process count towards its best.
    rows = {r["process"]: r for r in results["rows"]} if args.merge else {}
    for _ in range(max(1, args.repeat)):
        load = " ".join(f"{x:.1f}" for x in os.getloadavg())
        results["load"] = (results["load"] + "; " if results["load"] else "") + \
            f"round from {load}"
        for process in chosen:
            res = run(process, args.n, args.timeout)
            rows[process] = best_of(rows.get(process, {}), res)
            print(json.dumps(res), file=sys.stderr)
    results["rows"] = list(rows.values())
    results["repeat"] = args.repeat if not args.merge else f"{results['repeat']}+{args.repeat}"
    results["rows"].sort(key=lambda r: PROCESSES.index(r["process"]))
    out_json.write_text(json.dumps(results, indent=1))
    text = report(results)
    print(text)
    if args.docs:
        write_docs(results, text)


if __name__ == "__main__":
    main()
