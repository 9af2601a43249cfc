"""soid_geo benchmarks: ``make bench`` (add ``BENCH_ARGS=--10m`` for 10M points).

Same points, same run, n = 10k, 100k, 1M (and 10M with ``--10m``): the
triangulation alone per backend, our outline per backend, a re-query at a new
mu on an existing Diagram, the automatic mu, the ``.soid`` accessor on
lon/lat input, the ``soid outline`` CLI on a GeoPackage, and the peers
(shapely.concave_hull, libpysal alpha_shape_auto, alphashape, QGIS's concave
hull).  Every case runs in a fresh process (``cases.py``) under a timeout, so
peak memory is that case's alone; a peer that times out is not run at larger
n.  Points: see ``data.py``.  Results: a table on stdout, JSON in the cache
folder, and with ``--docs`` the results section of docs/benchmarks.md and
the plot docs/img/bench_scaling.png.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(HERE))

import data  # noqa: E402

QGIS_PYTHON = os.environ.get("QGIS_PYTHON", "/usr/bin/python3")
BACKENDS = ("shull", "pythoncdt", "scipy")
PEERS = ("shapely_concave_hull", "libpysal_alpha_shape_auto", "alphashape_fixed",
         "qgis_concavehull")

LABELS = {
    "tri_shull": "triangulation alone: shull",
    "tri_shull_parallel": "triangulation alone: shull, parallel=True",
    "tri_pythoncdt": "triangulation alone: pythoncdt",
    "tri_scipy": "triangulation alone: scipy (Qhull)",
    "outline_auto_backend": "**soid outline, mu=1 (default backend)**",
    "outline_shull": "soid outline, mu=1, backend=shull",
    "outline_pythoncdt": "soid outline, mu=1, backend=pythoncdt",
    "outline_scipy": "soid outline, mu=1, backend=scipy",
    "requery": "soid re-query at mu=1.2 on an existing Diagram",
    "auto_mu": "soid outline, mu='auto' (from scratch)",
    "accessor": "gdf.soid.outline(), lon/lat GeoDataFrame",
    "cli": "CLI: soid outline in.gpkg out.gpkg",
    "shapely_concave_hull": "shapely.concave_hull(ratio=0.02, allow_holes=True)",
    "libpysal_alpha_shape_auto": "libpysal alpha_shape_auto",
    "alphashape_fixed": "alphashape, fixed alpha",
    "qgis_concavehull": "QGIS 3.22 qgis:concavehull (HOLES)",
}


def _installed(mod):
    from importlib.util import find_spec

    return find_spec(mod) is not None


def case_list(args):
    """Cases to run, in order."""
    cases = []
    for be in BACKENDS:
        if _installed(be):
            cases.append(f"tri_{be}")
            if be == "shull":
                cases.append("tri_shull_parallel")
    cases.append("outline_auto_backend")
    cases += [f"outline_{be}" for be in BACKENDS if _installed(be)]
    cases += ["requery", "auto_mu", "accessor", "cli"]
    if not args.no_peers:
        cases += list(PEERS)
    if args.only:
        cases = [c for c in cases if c in args.only]
    return cases


def run_case(case, meta_path, timeout):
    """Run one case in a fresh process; return its result dict."""
    if case == "qgis_concavehull":
        cmd = [QGIS_PYTHON, str(HERE / "qgis_concavehull.py"), str(meta_path)]
    else:
        cmd = [sys.executable, str(HERE / "cases.py"), case, str(meta_path)]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"case": case, "status": "timeout", "note": f"timed out after {timeout:.0f} s"}
    except FileNotFoundError as err:
        return {"case": case, "status": "skipped", "note": str(err)}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if not lines:  # (QGIS may crash on exit after printing its result: keep that)
        return {"case": case, "status": "error",
                "note": (proc.stderr.strip().splitlines() or ["no output"])[-1][:200]}
    res = json.loads(lines[-1])
    res["process_s"] = time.perf_counter() - t0
    return res


def _fmt(res):
    if res is None:
        return ""
    st = res.get("status")
    if st == "ok":
        return f"{res['seconds']:.3g} s / {res['peak_mb']:.0f} MB"
    return {"timeout": "timeout", "skipped": "skipped", "error": "error",
            "not run": "not run"}.get(st, st)


def table(results, sizes):
    """Markdown table: time and peak memory per case and n."""
    ns = [results["n"][str(s)] for s in sizes if str(s) in results["n"]]
    head = "| case | " + " | ".join(f"n = {n:,}" for n in ns) + " |"
    lines = [head, "| --- |" + " --- |" * len(ns)]
    for case in results["cases"]:
        cells = [_fmt(results["runs"].get(str(s), {}).get(case)) for s in sizes
                 if str(s) in results["n"]]
        lines.append(f"| {LABELS.get(case, case)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def per_point_table(results, sizes):
    """Markdown table: microseconds per point."""
    keep = [s for s in sizes if str(s) in results["n"]]
    lines = ["| case | " + " | ".join(f"n = {results['n'][str(s)]:,}" for s in keep) + " |",
             "| --- |" + " --- |" * len(keep)]
    for case in results["cases"]:
        cells = []
        for s in keep:
            r = results["runs"].get(str(s), {}).get(case)
            ok = r and r.get("status") == "ok"
            cells.append(f"{1e6 * r['seconds'] / results['n'][str(s)]:.2f}" if ok else "")
        if any(cells):
            lines.append(f"| {LABELS.get(case, case)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def quality_table(results, size):
    """Markdown table: what each method returns at one n (the region: 2 parts, 3 holes)."""
    runs = results["runs"].get(str(size), {})
    lines = ["| case | parts | holes | area / true area | valid |",
             "| --- | --- | --- | --- | --- |"]
    for case in results["cases"]:
        r = runs.get(case)
        if not r or r.get("status") != "ok" or "parts" not in r.get("info", {}):
            continue
        i = r["info"]
        ratio = i.get("area_ratio")
        lines.append(
            f"| {LABELS.get(case, case)} | {i['parts']} | {i['holes']} | "
            f"{ratio:.4f} | {i.get('valid', '')} |" if ratio is not None else
            f"| {LABELS.get(case, case)} | {i['parts']} | {i['holes']} | | |"
        )
    return "\n".join(lines)


def targets(results):
    """The issue's speed targets at 1M (and 10M) points: list of (target, figure, met)."""
    out = []
    r1 = results["runs"].get("1000000", {})

    def ok(case, runs=r1):
        r = runs.get(case)
        return r if r and r.get("status") == "ok" else None

    ol = ok("outline_auto_backend")
    if ol:
        be = ol["info"].get("backend")
        sh = ok("shapely_concave_hull")
        if sh:
            f = sh["seconds"] / ol["seconds"]
            out.append(("outline >= 5x faster than shapely.concave_hull (1M)",
                        f"{f:.1f}x ({ol['seconds']:.2f} s vs {sh['seconds']:.2f} s)", f >= 5))
        # The fastest *robust* one: pythoncdt (shull drops points next to a
        # nearly collinear hull, see docs/benchmarks.md), shown for reference.
        cdt = ok("tri_pythoncdt")
        if cdt:
            f = ol["seconds"] / cdt["seconds"]
            out.append(("outline within 1.3x of the fastest robust triangulation (1M)",
                        f"{f:.2f}x ({ol['seconds']:.2f} s vs pythoncdt alone "
                        f"{cdt['seconds']:.2f} s)", f <= 1.3))
        sh, osh = ok("tri_shull"), ok("outline_shull")
        if sh and osh:
            f = osh["seconds"] / sh["seconds"]
            out.append(("(reference) outline with backend=shull vs shull alone (1M)",
                        f"{f:.2f}x ({osh['seconds']:.2f} s vs {sh['seconds']:.2f} s)",
                        f <= 1.3))
        out.append((f"outline peak memory < 400 MB (1M, backend {be})",
                    f"{ol['peak_mb']:.0f} MB (of which {ol['base_mb']:.0f} MB before the work)",
                    ol["peak_mb"] < 400))
        rq = ok("requery")
        if rq:
            out.append(("re-query at a new mu < 0.5 s (1M)", f"{rq['seconds']:.2f} s",
                        rq["seconds"] < 0.5))
        am = ok("auto_mu")
        if am:
            f = am["seconds"] / ol["seconds"]
            out.append(("mu='auto' < 2x one outline (1M)",
                        f"{f:.2f}x ({am['seconds']:.2f} s)", f < 2))
    r10 = results["runs"].get("10000000", {})
    o10 = ok("outline_auto_backend", r10)
    if o10:
        out.append(("10M points: outline < 25 s and < 4 GB",
                    f"{o10['seconds']:.1f} s, {o10['peak_mb'] / 1024:.2f} GB",
                    o10["seconds"] < 25 and o10["peak_mb"] < 4096))
    return out


def plot(results, sizes, path):
    """Time, cost per point and peak memory against n, one line per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(16, 5.2))
    for case in results["cases"]:
        xs, ts, ms = [], [], []
        for s in sizes:
            r = results["runs"].get(str(s), {}).get(case)
            if r and r.get("status") == "ok":
                xs.append(results["n"][str(s)])
                ts.append(r["seconds"])
                ms.append(r["peak_mb"])
        if not xs:
            continue
        style = "-" if case.startswith(("outline", "requery", "auto", "accessor", "cli")) else (
            ":" if case.startswith("tri") else "--")
        lw = 2.8 if case == "outline_auto_backend" else 1.4
        label = LABELS.get(case, case).replace("**", "")
        axes[0].plot(xs, ts, style, marker="o", lw=lw, label=label)
        axes[1].plot(xs, [1e6 * t / x for t, x in zip(ts, xs)], style, marker="o", lw=lw)
        axes[2].plot(xs, ms, style, marker="o", lw=lw)
    for ax, title, unit in zip(axes, ("wall time", "cost per point", "peak memory (process)"),
                               ("s", "µs / point", "MB")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("points")
        ax.set_ylabel(unit)
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    axes[2].axhline(400, color="k", lw=0.8, ls="--")
    fig.legend(loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(f"soid_geo benchmarks ({results['machine']})", fontsize=11)
    fig.tight_layout(rect=(0, 0.17, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_docs(results, sizes, text):
    """Replace the generated section of docs/benchmarks.md and redraw the plot."""
    img = REPO / "docs" / "img"
    img.mkdir(parents=True, exist_ok=True)
    plot(results, sizes, img / "bench_scaling.png")
    (img / "bench_results.json").write_text(json.dumps(results, indent=1))
    doc = REPO / "docs" / "benchmarks.md"
    start, end = "<!-- bench:start -->", "<!-- bench:end -->"
    body = doc.read_text() if doc.exists() else f"# Benchmarks\n\n{start}\n{end}\n"
    if start not in body:
        body += f"\n{start}\n{end}\n"
    pre, rest = body.split(start, 1)
    post = rest.split(end, 1)[1]
    doc.write_text(f"{pre}{start}\n{text}\n{end}{post}")


def report(results, sizes):
    """All tables as markdown."""
    largest = max((s for s in sizes if str(s) in results["n"]), default=None)
    q = 1_000_000 if "1000000" in results["n"] else largest
    parts = [
        f"Generated by `{results['command']}` on {results['date']} ({results['machine']}; "
        f"load average before the run {results['load']}). Points: {results['sampler']}, "
        "shuffled, UTM-sized coordinates. Each cell: wall time of the measured work / peak "
        "resident memory of its process (interpreter and imports included).",
        "",
        table(results, sizes),
        "",
        "Cost per point (µs):",
        "",
        per_point_table(results, sizes),
        "",
        f"What each returns at n = {results['n'][str(q)]:,} (true region: 2 parts, 3 holes; "
        "area relative to the region the points sample):",
        "",
        quality_table(results, q),
        "",
        "Targets:",
        "",
        "| target | measured | met |",
        "| --- | --- | --- |",
    ]
    parts += [f"| {t} | {f} | {'yes' if m else '**no**'} |" for t, f, m in targets(results)]
    notes = [
        f"- {LABELS.get(c, c)} at n = {results['n'][s]:,}: {r['status']}: {r.get('note', '')}"
        for s, runs in results["runs"].items() for c, r in runs.items()
        if r.get("status") not in ("ok",)
    ]
    if notes:
        parts += ["", "Not measured:", ""] + notes
    return "\n".join(parts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--10m", dest="ten_m", action="store_true", help="also run 10M points")
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--only", nargs="+", help="run only these cases")
    ap.add_argument("--no-peers", action="store_true", help="skip the peer libraries")
    ap.add_argument("--repeat", type=int, default=1, help="runs per case; the fastest is kept")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per soid_geo case")
    ap.add_argument("--peer-timeout", type=float, default=300.0, help="seconds per peer case")
    ap.add_argument("--merge", action="store_true",
                    help="add to the last results (e.g. --10m alone after the default sizes)")
    ap.add_argument("--docs", action="store_true",
                    help="write docs/benchmarks.md's results section and docs/img/bench_*")
    args = ap.parse_args(argv)
    sizes = sorted(set(args.sizes + ([10_000_000] if args.ten_m else [])))
    cases = case_list(args)
    results = {
        # The command as run, so the docs say exactly how their figures were made.
        "command": " ".join(["benchmarks/run.py", *(sys.argv[1:] if argv is None else argv)]),
        "date": time.strftime("%Y-%m-%d"),
        "machine": f"{os.cpu_count()} cores, {platform.python_implementation()} "
                   f"{platform.python_version()}, {platform.machine()}",
        "load": " ".join(f"{x:.1f}" for x in os.getloadavg()),
        "cases": cases,
        "n": {},
        "runs": {},
    }
    out_json = data.cache_dir() / "results.json"
    if args.merge and out_json.exists():
        prev = json.loads(out_json.read_text())
        results["cases"] = prev["cases"] + [c for c in cases if c not in prev["cases"]]
        results["n"], results["runs"] = prev["n"], prev["runs"]
        if prev["command"] not in results["command"]:
            results["command"] = prev["command"] + "; " + results["command"]
        results["sampler"] = prev.get("sampler", "")
        results["load"] = prev["load"] if not args.ten_m else prev["load"] + "; " + results["load"]
        sizes = sorted(set(sizes) | {int(s) for s in prev["n"]})
    gave_up = set()
    for s in sizes:
        if args.merge and str(s) in results["runs"] and not args.ten_m:
            continue
        if args.merge and args.ten_m and s != 10_000_000:
            continue
        meta = data.dataset(s, gpkg=bool({"cli", "qgis_concavehull"} & set(cases)))
        meta_path = data.cache_dir() / f"points_{s}_0.json"
        results["n"][str(s)] = meta["n"]
        results["sampler"] = meta["sampler"]
        runs = results["runs"].setdefault(str(s), {})
        print(f"n = {meta['n']:,} ({meta['sampler']})", file=sys.stderr)
        for case in cases:
            if case in gave_up:
                runs[case] = {"case": case, "status": "not run",
                              "note": "timed out at a smaller n"}
                continue
            timeout = args.peer_timeout if case in PEERS else args.timeout
            best = None
            for _ in range(max(1, args.repeat)):
                res = run_case(case, meta_path, timeout)
                if res.get("status") != "ok":
                    best = res
                    break
                if best is None or res["seconds"] < best["seconds"]:
                    best = res
            runs[case] = best
            if best["status"] == "timeout":
                gave_up.add(case)
            print(f"  {case:28s} {_fmt(best):>22s}  {best.get('note', '')}", file=sys.stderr)
    out_json.write_text(json.dumps(results, indent=1))
    text = report(results, sizes)
    print(text)
    if args.docs:
        write_docs(results, sizes, text)
    print(f"\nraw results: {out_json}", file=sys.stderr)


if __name__ == "__main__":
    main()
