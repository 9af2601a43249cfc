"""The explorer at 1M points in a real JupyterLab: cell to map, slider moves, the kernel's counts.

A notebook whose one cell builds ``gdf.soid.explore(mu=1.0)`` on the
benchmark points of benchmarks/data.py (lon/lat) runs in a JupyterLab server
on 127.0.0.1, driven in Debian's chromium (headless, software WebGL, no
other network).  Measured: from Shift+Enter until the map is drawn (the
kernel builds the explorer, the widget's arrays travel to the browser, the
page prepares and draws them), four slider moves until drawn, and how long
the kernel's counts take to reach the last mu (ipywidgets keeps one update in
flight and the latest pending).  ``--screenshot`` writes the notebook as the user sees it.

Usage::

    flock /work/coord/bench.lock nice -n 5 .venv/bin/python benchmarks/explore_notebook.py \\
        --size 1000000 --screenshot docs/img/explore_1m_jupyterlab.png
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from browser import CHROMIUM, DRAWN, FLAGS, LOOPBACK_ONLY, jupyter_lab, run_first_cell  # noqa: E402
from data import dataset  # noqa: E402
from explore_browser import MOVE  # noqa: E402

CELL = """import numpy as np, geopandas as gpd, soid_geo
xy = np.load({path!r})
gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T), crs="EPSG:4326")
ex = gdf.soid.explore(mu=1.0)
ex"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1_000_000)
    ap.add_argument("--screenshot", help="write the notebook's screenshot here (PNG)")
    ap.add_argument("--server-log", help="write the server's and kernel's output here")
    args = ap.parse_args()
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    from playwright.sync_api import sync_playwright

    meta = dataset(args.size, gpkg=False)
    row = {"n": meta["n"]}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        cell = {"cell_type": "code", "id": "c1", "metadata": {}, "outputs": [],
                "execution_count": None, "source": CELL.format(path=str(meta["lonlat"]))}
        nb = {"cells": [cell], "nbformat": 4, "nbformat_minor": 5,
              "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3",
                                          "language": "python"}}}
        (root / "explore.ipynb").write_text(json.dumps(nb))
        log = open(args.server_log, "w") if args.server_log else subprocess.DEVNULL
        with jupyter_lab(root, log=log) as (base, token):
            url = f"{base}/lab/tree/explore.ipynb?token={token}"
            with sync_playwright() as p:
                b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS + [LOOPBACK_ONLY])
                page = b.new_page(viewport={"width": 1300, "height": 980})
                console = []  # the page's errors, said when the counts never come
                page.on("console", lambda m: console.append(m.text) if m.type in (
                    "error", "warning") else None)
                page.on("pageerror", lambda e: console.append(f"pageerror: {e}"))
                page.goto(url)
                t = run_first_cell(page, timeout=900_000)
                page.wait_for_function(DRAWN, timeout=1000)  # drawn, or say it was not
                drawn = time.perf_counter()
                row["cell_to_map_s"] = drawn - t
                mus = [0.9, 1.0, 1.2, 0.95]
                row["moves_ms"] = [round(page.evaluate(MOVE, mu)) for mu in mus]
                t = time.perf_counter()
                try:
                    page.wait_for_function(
                        "(() => { const t = document.querySelector('.soid-counts').innerText;"
                        " return t.startsWith('μ = 0.95') && !t.includes('(counts'); })()",
                        timeout=180_000)
                    row["counts_caught_up_s"] = time.perf_counter() - t
                except PlaywrightTimeout:  # said, not hidden: the counts never came
                    row["counts_caught_up_s"] = None
                    row["counts_shown"] = page.locator(".soid-counts").inner_text()
                    row["cell_output"] = page.locator(".jp-OutputArea").first.inner_text()[-2000:]
                    row["console"] = console[-20:]
                wait = 300_000 if row["counts_caught_up_s"] else 30_000  # dead: say so soon
                try:
                    page.wait_for_function("window.soidExplorers[0].hasSpectrum()",
                                           timeout=wait)
                    row["spectrum_after_map_s"] = time.perf_counter() - drawn
                except PlaywrightTimeout:
                    row["spectrum_after_map_s"] = None
                if args.screenshot:
                    page.screenshot(path=args.screenshot)
                b.close()
    print(json.dumps(row))


if __name__ == "__main__":
    main()
