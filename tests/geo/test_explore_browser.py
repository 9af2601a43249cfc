"""gdf.soid.explore() in a real browser: Debian's chromium, driven by playwright.

Two paths a user takes, each asserted from the page itself:

* the page written by ``Explorer.save()`` opened from disk with the network
  cut off (``--host-resolver-rules``): it draws, logs no error, a slider
  move redraws the region the kernel computes at that mu (compared pixel by
  pixel with the kernel's outline rasterised in the page's own view), and
  the jump buttons keep the slider in its range;
* a notebook in a real Jupyter server (JupyterLab, then Notebook 7, one
  server): the cell's value shows the map with no magic command, the
  slider drives the kernel (its counts appear under the slider), and the
  jump buttons land on the kernel's topology changes, inside the range.

Run with SOID_UPDATE_DOCS=1 to write the screenshots in docs/img/.
"""

import io
import json
import os
import shutil
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import shapely

from benchmarks.browser import CHROMIUM, FLAGS, LOOPBACK_ONLY, OFFLINE, jupyter_lab, run_first_cell
from soid_geo.core.events import TopologyEvents
from soid_geo.geo.explore import OSM_TILES, Explorer

REPO = Path(__file__).resolve().parents[2]
UPDATE_DOCS = os.environ.get("SOID_UPDATE_DOCS") == "1"

sync_api = pytest.importorskip("playwright.sync_api")
Image = pytest.importorskip("PIL.Image")
if not Path(CHROMIUM).exists():
    pytest.skip("needs Debian's chromium (apt-get install chromium)", allow_module_level=True)


@pytest.fixture(scope="module")
def quartic():
    return gpd.read_file(REPO / "sample_data" / "quartic_samples.gpkg", layer="r0_010")


@pytest.fixture(scope="module")
def playwright():
    with sync_api.sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def browser(playwright):
    b = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS + [OFFLINE])
    yield b
    b.close()


def watch(page, foreign=()):
    """Collect the page's console errors (WebGL's GL_INVALID_* too) and uncaught exceptions.

    Errors logged from a script whose URL contains one of ``foreign`` (the
    Jupyter front end's own bundles: Notebook 7 logs errors of its own while
    it restores its layout) are left out; everything else counts.
    """
    errors = []

    def console(m):
        url = (m.location or {}).get("url", "")
        gl_error = "GL_INVALID" in m.text  # WebGL reports misuse as a warning
        if (m.type == "error" or gl_error) and not any(f in url for f in foreign):
            errors.append(f"{m.text} ({url})")

    def uncaught(e):
        frames = [ln for ln in (e.stack or "").splitlines() if ln.strip().startswith("at ")]
        if not (frames and any(f in frames[0] for f in foreign)):
            errors.append(e.stack or str(e))

    page.on("console", console)
    page.on("pageerror", uncaught)
    return errors


def map_mask(page, index=0):
    """Pixels of the drawn region on the map (blue fill or dark blue stroke), as a bool array."""
    png = page.locator(".soid-map").nth(index).screenshot()
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    return rgb[..., 2] - rgb[..., 0] > 25


def band(mask, width=2):
    """Pixels within ``width`` of the mask's edge: the stroke and anti-aliasing fall there."""
    grown, shrunk = mask.copy(), mask.copy()
    for _ in range(width):
        g, s = grown.copy(), shrunk.copy()
        for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            g |= np.roll(np.roll(grown, dy, 0), dx, 1)
            s &= np.roll(np.roll(shrunk, dy, 0), dx, 1)
        grown, shrunk = g, s
    return grown & ~shrunk


def kernel_mask(page, geometry, shape, index=0):
    """The kernel's outline rasterised in the page's view (world -> pixel as the page draws)."""
    from PIL import ImageDraw

    v = page.evaluate(f"window.soidExplorers[{index}].view()")
    h, w = shape
    img = Image.new("L", (w, h), 0)
    draw = ImageDraw.Draw(img)

    def px(ring):
        xy = np.asarray(ring.coords)
        return [(float((x - v["cx"]) * v["scale"] + v["w"] / 2),
                 float((v["cy"] - y) * v["scale"] + v["h"] / 2)) for x, y in xy]

    for poly in shapely.get_parts(geometry):
        draw.polygon(px(poly.exterior), fill=1)
        for hole in poly.interiors:
            draw.polygon(px(hole), fill=0)
    return np.asarray(img, dtype=bool)


def iou(a, b, ignore=None):
    """Intersection over union, outside ``ignore`` (the kernel outline's edge band)."""
    keep = ~band(b) if ignore is None else ~ignore
    return (a & b & keep).sum() / max(((a | b) & keep).sum(), 1)


def wait_drawn(page, index=0, after=0.0):
    page.wait_for_function(
        f"window.soidExplorers && window.soidExplorers.length > {index}"
        f" && window.soidExplorers[{index}].drawn() > {after}", timeout=60_000)


def drag_slider(page, fraction, index=0):
    """Click the slider's track at ``fraction`` of its width, as a user does."""
    slider = page.locator(".soid-slider").nth(index)
    box = slider.bounding_box()
    before = page.evaluate(f"window.soidExplorers[{index}].drawn()")
    slider.click(position={"x": box["width"] * fraction, "y": box["height"] / 2})
    wait_drawn(page, index, before)
    return page.evaluate(f"window.soidExplorers[{index}].mu")


def zoom(page, factor, index=0):
    """Turn the mouse wheel over the map's centre (as a user zooms in)."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    the_map = page.locator(".soid-map").nth(index)
    before = page.evaluate(f"window.soidExplorers[{index}].view().scale")
    for attempt in range(3):
        # JupyterLab may have scrolled the output (or still lay it out): the wheel
        # must land on the map, not on the notebook around it
        the_map.scroll_into_view_if_needed()
        box = the_map.bounding_box()
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.mouse.wheel(0, -np.log(factor) / 0.0015)
        try:
            page.wait_for_function(
                f"window.soidExplorers[{index}].view().scale > {before} * 1.01",
                timeout=10_000)
            break
        except PlaywrightTimeout:
            if attempt == 2:
                raise
    page.wait_for_timeout(150)


def check_region_follows(page, quartic, index=0, fractions=(0.40, 0.62)):
    """Two slider positions (zoomed in): the drawn region and its change are the kernel's."""
    zoom(page, 2.5, index)
    masks, kernel = [], []
    for f in fractions:
        mu = drag_slider(page, f, index)
        page.wait_for_timeout(100)
        got = map_mask(page, index)
        want = kernel_mask(page, quartic.soid.outline(mu=mu).geometry.iloc[0], got.shape, index)
        assert iou(got, want) > 0.93, (mu, iou(got, want))
        masks.append(got)
        kernel.append(want)
    moved, moved_kernel = masks[0] ^ masks[1], kernel[0] ^ kernel[1]
    edges = band(kernel[0]) | band(kernel[1])
    assert (moved_kernel & ~edges).sum() > 500  # the two mus differ visibly ...
    assert iou(moved, moved_kernel, edges) > 0.8  # ... and the page changed where the kernel did


def in_range(page, index=0):
    e = f"window.soidExplorers[{index}]"
    mu, rng = page.evaluate(f"[{e}.mu, {e}.range]")
    st = {"mu": mu, "range": rng}
    lo, hi = st["range"]
    slider = page.locator(".soid-slider").nth(index)
    pos = int(slider.input_value())
    return lo <= st["mu"] <= hi and 0 <= pos <= 1000, st


def test_saved_page_works_offline(quartic, tmp_path, browser):
    ex = Explorer(quartic, mu=0.9, widgets=False)
    path = ex.save(tmp_path / "outline.html")
    text = path.read_text()
    assert "<script src" not in text and "import(" in text  # everything inside
    page = browser.new_page(viewport={"width": 1150, "height": 640})
    errors = watch(page)
    page.goto(path.as_uri())
    wait_drawn(page)
    page.wait_for_timeout(200)
    # the region is drawn (pixels), as the kernel computes it at the start mu
    got = map_mask(page)
    want = kernel_mask(page, ex.outline.geometry.iloc[0], got.shape)
    assert want.sum() > 5000 and iou(got, want) > 0.93
    assert page.locator(".soid-counts").inner_text().count("42") >= 1  # 42 holes at 0.9
    if UPDATE_DOCS:
        page.screenshot(path=str(REPO / "docs" / "img" / "explore_page.png"))
    check_region_follows(page, quartic)
    # jumps (offline: between the mus computed for the page) stay in range
    for button in ["next"] * 4 + ["prev"] * 6 + ["auto", "critical"]:
        page.click(f".soid-{button}")
        ok, st = in_range(page)
        assert ok, (button, st)
    assert page.evaluate("window.soidExplorers[0].mu") == ex.critical_mu
    assert errors == []
    page.close()


def test_a_pan_over_slow_layers_moves_the_picture_then_draws_the_new_view(quartic, tmp_path,
                                                                          browser):
    # layers that are slow to draw (a million faces in software WebGL) are shifted
    # while the pointer is down and drawn for the new view on the drop; forced here
    ex = Explorer(quartic, mu=0.9, widgets=False)
    page = browser.new_page(viewport={"width": 1150, "height": 640})
    errors = watch(page)
    page.goto(ex.save(tmp_path / "pan.html").as_uri())
    wait_drawn(page)
    page.wait_for_timeout(200)
    page.evaluate("window.soidExplorers[0].shiftPansAbove(-1)")
    zoom(page, 2.5)  # the region fills the map, to its edges
    before = map_mask(page)
    box = page.locator(".soid-map").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    dx, dy = 60, 40
    page.mouse.move(x, y)
    page.mouse.down()
    drawn = page.evaluate("window.soidExplorers[0].drawn()")
    page.mouse.move(x + dx, y + dy, steps=4)
    wait_drawn(page, after=drawn)
    page.wait_for_timeout(100)
    # a CSS pixel is a device pixel here; WebGL's y axis points up
    assert page.evaluate("window.soidExplorers[0].layers().offset") == [dx, -dy]
    during = map_mask(page)
    shifted = np.zeros_like(before)
    shifted[dy:, dx:] = before[:-dy, :-dx]
    assert before.sum() > 5000 and iou(during, shifted) > 0.97
    strip = np.zeros_like(before)
    strip[:dy - 2] = strip[:, :dx - 2] = True
    drawn = page.evaluate("window.soidExplorers[0].drawn()")
    page.mouse.up()
    wait_drawn(page, after=drawn)
    page.wait_for_timeout(100)
    assert page.evaluate("window.soidExplorers[0].layers().offset") == [0, 0]
    after = map_mask(page)
    want = kernel_mask(page, ex.outline.geometry.iloc[0], after.shape)
    assert iou(after, want) > 0.93
    # the strip the old layers did not cover: only the boundary lines till the drop
    assert (after & strip).sum() > 500 and (during & strip).sum() < 0.25 * (after & strip).sum()
    assert errors == []
    page.close()


def test_lonlat_page_offline_draws_on_a_plain_background(tmp_path, browser):
    gdf = gpd.read_file(REPO / "sample_data" / "helsinki_buildings.gpkg")
    ex = Explorer(gdf, mu=2.0, widgets=False)
    path = ex.save(tmp_path / "helsinki.html")
    page = browser.new_page(viewport={"width": 1150, "height": 640})
    probe = OSM_TILES[0].format(z=0, x=0, y=0)
    errors = watch(page, foreign=(probe,))  # the one tile asked for, refused offline
    failed = []
    page.on("requestfailed", lambda r: failed.append(r.url))
    page.goto(path.as_uri())
    wait_drawn(page)
    page.wait_for_function("window.soidExplorers[0].basemap() === 'failed'")
    assert failed == [probe]  # no other tile was asked for
    assert "plain background" in page.locator(".soid-map .note").inner_text()
    # drawn in Web Mercator: the region's pixel box has the shape it has in EPSG:3857
    got = map_mask(page)
    want = kernel_mask(page, ex.outline.to_crs(3857).geometry.iloc[0].buffer(0), got.shape)
    assert iou(got, want) > 0.9
    rows, cols = np.nonzero(got)
    x0, y0, x1, y1 = ex.outline.to_crs(3857).total_bounds
    assert (np.ptp(cols) / np.ptp(rows)) == pytest.approx((x1 - x0) / (y1 - y0), rel=0.05)
    assert errors == []
    page.close()


# -- a notebook in a real Jupyter server ----------------------------------------------
NOTEBOOK = """\
import geopandas as gpd, soid_geo
quartic = gpd.read_file("quartic_samples.gpkg", layer="r0_010")
ex = quartic.soid.explore(mu=0.9)
ex"""


@pytest.fixture(scope="module")
def jupyter(tmp_path_factory):
    pytest.importorskip("jupyterlab")
    pytest.importorskip("notebook")
    root = tmp_path_factory.mktemp("jupyter")
    cell = {"cell_type": "code", "id": "c1", "metadata": {}, "outputs": [],
            "execution_count": None,
            "source": NOTEBOOK}
    nb = {"cells": [cell], "nbformat": 4, "nbformat_minor": 5,
          "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3",
                                      "language": "python"}}}
    (root / "explore.ipynb").write_text(json.dumps(nb))
    shutil.copy(REPO / "sample_data" / "quartic_samples.gpkg", root)
    with open(root / "server.log", "w") as log, jupyter_lab(root, log=log) as server:
        yield server


@pytest.fixture(scope="module")
def local_browser(playwright):
    # the notebook's page comes from 127.0.0.1: everything else stays unreachable
    b = playwright.chromium.launch(executable_path=CHROMIUM,
                                   args=FLAGS + [LOOPBACK_ONLY])
    yield b
    b.close()


def run_notebook(browser, url):
    """Open the notebook, run its cell, wait for the explorer's map; once more if not drawn.

    As a notebook opens on a fresh server, JupyterLab can start a kernel and
    replace it at once (the server log says "Kernel started", "Kernel
    shutdown", "Kernel started"); the cell then runs twice and its widget view
    can stay at "Loading widget..." (seen once in a full suite, 2026-12-17).
    A user reloads the page and runs the cell again, and so does this, once:
    a map that does not draw twice fails.
    """
    for attempt in range(2):
        page = browser.new_page(viewport={"width": 1300, "height": 980})
        errors = watch(page, foreign=("/static/notebook/", "/static/lab/"))
        page.goto(url)
        run_first_cell(page)
        try:
            wait_drawn(page)
            break
        except Exception:
            shot = Path(os.environ.get("TMPDIR", "/tmp")) / f"soid-notebook-{attempt}.png"
            page.screenshot(path=str(shot))
            if attempt:
                raise
            print(f"notebook map not drawn at {url.split('?')[0]} (screenshot {shot}); reloading")
            page.close()
    page.wait_for_timeout(300)
    return page, errors


@pytest.mark.slow
def test_notebook_in_jupyterlab_and_notebook7(quartic, jupyter, local_browser):
    base, token = jupyter
    d = Explorer(quartic, mu=0.9, widgets=False)
    ev = TopologyEvents(d.groups[0].diagram)
    for app, path in (("lab", "lab/tree/explore.ipynb"), ("notebook7", "notebooks/explore.ipynb")):
        page, errors = run_notebook(local_browser, f"{base}/{path}?token={token}")
        got = map_mask(page)
        want = kernel_mask(page, d.outline.geometry.iloc[0], got.shape)
        assert want.sum() > 5000 and iou(got, want) > 0.93, app
        if UPDATE_DOCS and app == "lab":
            page.screenshot(path=str(REPO / "docs" / "img" / "explore_jupyterlab.png"))
        # the spectrum, computed in a kernel thread, reaches the page (it is handed to
        # the kernel's main thread: a widget is not thread-safe)
        page.wait_for_function("window.soidExplorers[0].hasSpectrum()", timeout=60_000)
        if app == "lab":
            check_region_follows(page, quartic)
            # the slider drove the kernel: its counts at the new mu appear under it
            mu = page.evaluate("window.soidExplorers[0].mu")
            d.mu = mu
            want_text = f"{d.counts['n_holes']} holes"
            page.wait_for_function(
                f"document.querySelector('.soid-counts').innerText.includes({want_text!r})"
                f" && document.querySelector('.soid-counts').innerText.includes('{mu:.6g}')",
                timeout=20_000)
            # a fast drag (40 moves at once): the counts end at the last mu's
            mus = [float(m) for m in np.geomspace(0.8, 1.3, 40)]
            page.evaluate("(mus) => mus.forEach((m) => window.soidExplorers[0].setMu(m))", mus)
            d.mu = mus[-1]
            want_text = f"{d.counts['n_holes']} holes"
            page.wait_for_function(
                f"document.querySelector('.soid-counts').innerText.includes({want_text!r})"
                f" && document.querySelector('.soid-counts').innerText.includes('{mus[-1]:.6g}')",
                timeout=20_000)
            # jumps come from the kernel: its topology changes, inside the range
            page.locator(".soid-critical").click()
            page.wait_for_function(f"window.soidExplorers[0].mu === {d.critical_mu!r}")
            start = d.critical_mu
            for _ in range(3):
                nxt = ev.next_change(start)
                page.locator(".soid-next").click()
                page.wait_for_function(f"window.soidExplorers[0].mu === {nxt!r}",
                                       timeout=20_000)
                ok, st = in_range(page)
                assert ok, st
                start = nxt
            page.locator(".soid-prev").click()
            prev = ev.prev_change(start)
            page.wait_for_function(f"window.soidExplorers[0].mu === {prev!r}", timeout=20_000)
            # the cell run again: its old view is gone from the live explorers
            page.evaluate("window.__old = window.soidExplorers[0]")
            page.locator(".jp-Cell .jp-InputArea-editor").first.click()
            page.keyboard.press("Shift+Enter")
            page.wait_for_function("window.soidExplorers.length === 1 && window.soidExplorers[0]"
                                   " !== window.__old && window.soidExplorers[0].drawn()",
                                   timeout=90_000)
        assert errors == [], (app, errors)
        page.close()
