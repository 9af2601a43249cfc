"""The explorer's speed: explore() in the kernel, and a slider move in a real browser.

For each size (the benchmark points of benchmarks/data.py, UTM and lon/lat):

* ``explore()``: ``gdf.soid.explore(mu=1.0)`` until it returns, with its
  widget made (the payload the browser is sent), best of ``--repeat``; then
  how much longer the spectrum plot takes (its background thread);
* the kernel's side of a slider move: setting ``ex.mu`` (one
  reconstruction per group, for the counts under the slider);
* the saved page: ``ex.save()`` time and size, then in Debian's chromium
  (headless, offline): load until the first frame, and a slider move until
  the new region is drawn and finished on the GPU (``gl.finish()``), median
  and worst of 12 moves, measured inside the page; a pan (the view changes,
  so the page's two layers, every pixel's face rank and the points, are
  drawn again); and where a frame's time goes (``api.profile``: the GPU
  waited for after each stage; the stages then add up to a little more than
  a frame does unprofiled).

Headless chromium here has no GPU (``--disable-gpu``: SwiftShader, WebGL on
the CPU), so the browser figures are an upper bound for a machine with one.

Usage::

    nice -n 10 .venv/bin/python benchmarks/explore_browser.py --sizes 100000 1000000
"""

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from browser import CHROMIUM, FLAGS, OFFLINE  # noqa: E402
from data import dataset  # noqa: E402

MOVE = """async (mu) => {
  const e = window.soidExplorers[0];
  const t0 = performance.now();
  e.setMu(mu);
  while (!(e.drawn() > t0)) await new Promise((r) => requestAnimationFrame(r));
  return e.finish() - t0;
}"""
# a pan (the view changes: the rank and points layers are drawn again)
PAN = """async (dx) => {
  const e = window.soidExplorers[0], v = e.view();
  const t0 = performance.now();
  const w = v.w / v.scale, h = v.h / v.scale, x = v.cx + dx * w;
  e.fitWorld([x - w / 2 / 0.92, v.cy - h / 2 / 0.92, x + w / 2 / 0.92, v.cy + h / 2 / 0.92]);
  while (!(e.drawn() > t0)) await new Promise((r) => requestAnimationFrame(r));
  return e.finish() - t0;
}"""
# where a frame's time goes: the same moves with the GPU waited for after each stage
STAGES = """async (mu) => {
  const e = window.soidExplorers[0];
  e.profile(true);
  const t0 = performance.now();
  e.setMu(mu);
  while (!(e.drawn() > t0)) await new Promise((r) => requestAnimationFrame(r));
  const out = { ...e.profile(true) };
  e.profile(false);
  return out;
}"""


def best(fn, repeat, after=None):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
        if after is not None:
            after(out)  # outside the timing (the explorer's spectrum thread)
    return min(times), out


def run(n, repeat, crs, browser=True):
    import geopandas as gpd

    import soid_geo  # noqa: F401  (registers .soid)

    meta = dataset(n, gpkg=False)
    xy = np.load(meta["xy" if crs == "utm" else "lonlat"])
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T),
                           crs=meta["crs"] if crs == "utm" else "EPSG:4326")
    row = {"n": int(len(xy)), "crs": crs}

    def make():
        ex = gdf.soid.explore(mu=1.0)
        ex.widget  # noqa: B018  (the widget, as the notebook makes it to show the cell)
        return ex

    spectrum = []

    def wait_spectrum(ex):  # the spectrum thread starts with the widget: until it is done
        t = time.perf_counter()
        ex._spectrum_thread.join()
        spectrum.append(time.perf_counter() - t)

    row["explore_s"], ex = best(make, repeat, after=wait_spectrum)
    row["spectrum_s"] = min(spectrum)
    rng = np.random.default_rng(0)
    row["kernel_move_s"], _ = best(lambda: setattr(ex, "mu", float(rng.uniform(0.9, 1.4))),
                                   repeat)
    if not browser:
        return row
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "page.html"
        row["save_s"], _ = best(lambda: ex.save(path), 1)
        row["page_mb"] = path.stat().st_size / 1e6
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS + [OFFLINE])
            page = b.new_page(viewport={"width": 1200, "height": 700})
            t = time.perf_counter()
            page.goto(path.as_uri())
            page.wait_for_function("window.soidExplorers && window.soidExplorers[0].drawn()",
                                   timeout=600_000)
            row["page_load_s"] = time.perf_counter() - t
            mus = rng.permutation(np.geomspace(0.8, 1.6, 12))
            moves = [page.evaluate(MOVE, float(mu)) / 1000 for mu in mus]
            row["browser_move_median_s"] = statistics.median(moves)
            row["browser_move_max_s"] = max(moves)
            row["browser_moves_s"] = moves
            pans = [page.evaluate(PAN, dx) / 1000 for dx in (0.05, -0.05, 0.05, -0.05)]
            row["browser_pan_median_s"] = statistics.median(pans)
            stages = [page.evaluate(STAGES, float(mu)) for mu in mus[:4]]
            row["move_stages_ms"] = {k: statistics.median(s[k] for s in stages)
                                     for k in stages[0]}
            page.evaluate("window.soidExplorers[0].profile(true)")
            page.evaluate(PAN, 0.05)
            row["pan_stages_ms"] = page.evaluate(
                "(() => { const e = window.soidExplorers[0], s = { ...e.profile(true) };"
                " e.profile(false); return s; })()")
            b.close()
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--crs", choices=["utm", "lonlat"], default="lonlat")
    ap.add_argument("--json", help="also write the rows here")
    ap.add_argument("--kernel-only", action="store_true", help="no page, no browser")
    args = ap.parse_args()
    rows = []
    for n in args.sizes:
        row = run(n, args.repeat, args.crs, browser=not args.kernel_only)
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.kernel_only:
        return
    print("\n| points | explore() returns | spectrum after | kernel: new mu | save() | page "
          "| page load | slider move in the browser (median / worst) | pan |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['n']:,} | {r['explore_s']:.2f} s | {r['spectrum_s']:.1f} s | "
              f"{r['kernel_move_s']:.2f} s | "
              f"{r['save_s']:.1f} s | {r['page_mb']:.0f} MB | {r['page_load_s']:.1f} s | "
              f"{r['browser_move_median_s'] * 1000:.0f} / "
              f"{r['browser_move_max_s'] * 1000:.0f} ms | "
              f"{r['browser_pan_median_s'] * 1000:.0f} ms |")
    for r in rows:
        for what in ("move", "pan"):
            st = ", ".join(f"{k} {v:.0f} ms" for k, v in r[f"{what}_stages_ms"].items())
            print(f"- {r['n']:,} points, a {what}: {st}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
