"""Explore mu interactively: ``gdf.soid.explore()``, a web map with a live mu slider.

The paper's workflow is to "increase mu slowly until no topological
irregularities exist".  :class:`Explorer` builds each group's
:class:`~soid_geo.Diagram` once; after that the region at any mu is a
threshold query: the faces whose threshold is <= mu.  So the explorer sends
the browser the triangles once, with each face's threshold (as its rank
among the sorted thresholds), and the browser selects the kept faces and the
boundary edges on the GPU at every slider move, without asking the kernel.

In Jupyter (JupyterLab, Notebook 7, VS Code: any front end with ipywidgets
8, no magic command) the explorer shows itself as a widget
(:class:`ExploreWidget`, an anywidget): a pannable, zoomable map (Web
Mercator for lon/lat layers, over basemap tiles where they can be reached,
else the layer's own coordinates on a plain background) with the region
filled and stroked over the points, the spectrum plot beside it, a log mu
slider, a box for an exact mu, buttons to jump to the previous or next mu
where the topology changes and to the critical and automatic mu, a group
list that zooms to each group, and the counts at the current mu (from the
kernel).  :meth:`Explorer.save` writes the same panel as one self-contained
HTML page (the same JavaScript, all data inside it): the slider works there
without a kernel or a network.

The object works without a browser too (``widgets=False``): set
``explorer.mu``, call :meth:`Explorer.next_change`, read
:attr:`Explorer.outline` and :attr:`Explorer.counts`.

Examples
--------
>>> import numpy as np, geopandas as gpd, soid_geo
>>> xy = np.mgrid[0:12, 0:12].reshape(2, -1).T * 10.0 + [500000.0, 6650000.0]
>>> gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T), crs="EPSG:32635")
>>> ex = gdf.soid.explore(mu=0.6)           # doctest: +SKIP
>>> ex = Explorer(gdf, mu=0.6, widgets=False)
>>> ex.counts["n_parts"], ex.counts["n_free"]
(0, 264)
>>> ex.next_change()
0.7071067811865476
>>> ex.counts["n_parts"], ex.outline.geometry.iloc[0].area
(1, 12100.0)
"""

import base64
import html
import json
import threading
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import MultiPolygon

from ..core import Diagram, lonlat, validate_mu
from ..core.errors import (
    DegenerateInputError,
    ExtentError,
    GeometryTypeError,
    InvalidParameterError,
    InvalidPointsError,
)
from ..core.events import COUNTS, TopologyEvents, mu_range, next_change_of, prev_change_of
from ..core.geometry import rings_to_polygons
from ..core.projection import spherical_centre
from . import antimeridian
from .crs import as_crs, working_frame

__all__ = ["Explorer", "explore", "COUNTS", "OSM_TILES"]

#: Names of the counts, as the panel shows them.
COUNT_NAMES = {
    "n_parts": "parts",
    "n_holes": "holes",
    "n_free": "free edges",
    "n_nonman": "non-manifold points",
    "n_uncov": "uncovered points",
}
#: The default basemap of lon/lat (and Web Mercator) layers, and its attribution.
OSM_TILES = ("https://tile.openstreetmap.org/{z}/{x}/{y}.png", "© OpenStreetMap contributors")
#: Spectrum samples (log-spaced over the slider's range); fewer on large layers,
#: where each sample with a non-manifold vertex costs one components pass.
SPECTRUM_STEPS = 160
SPECTRUM_STEPS_LARGE = 48
_LARGE = 300_000
_MERCATOR_R = 6378137.0
_MERCATOR_LAT = 85.05112878
JS_PATH = Path(__file__).with_name("static") / "explore.js"


class _Group:
    def __init__(self, key, label, xy):
        self.key, self.label, self.xy = key, label, xy
        self.diagram = self.error = None
        self.auto_mu = None
        self._events = None

    @property
    def events(self):
        """The group's TopologyEvents, built on first use (jumps, spectrum)."""
        if self._events is None and self.diagram is not None:
            self._events = TopologyEvents(self.diagram)
        return self._events


def _points(gdf):
    geoms = np.asarray(gdf.geometry.values, dtype=object)
    ids = shapely.get_type_id(geoms)
    bad = ~np.isin(ids, (-1, 0, 4))  # missing, Point, MultiPoint
    if bad.any():
        raise GeometryTypeError(
            f"soid explores point layers, but {int(bad.sum())} of {len(geoms)} rows are not "
            "points; turn them into points first, e.g. "
            "gdf.set_geometry(gdf.representative_point())"
        )
    return shapely.get_coordinates(geoms, return_index=True)


def _group_rows(gdf, by):
    """(key, label, row mask) per group, keys sorted, a null key a group of its own."""
    if by is None:
        return [(None, "all", np.ones(len(gdf), dtype=bool))]
    names = [by] if isinstance(by, str) else list(by)
    missing = [b for b in names if b not in gdf.columns]
    if missing:
        raise InvalidParameterError(
            f"by= column(s) {', '.join(map(repr, missing))} not in the layer; "
            f"its columns: {', '.join(map(str, gdf.columns))}"
        )
    table = gdf[names]
    codes = table.groupby(names, dropna=False, sort=True, observed=True).ngroup().to_numpy()
    out = []
    for g in range(codes.max() + 1 if len(codes) else 0):
        first = int(np.flatnonzero(codes == g)[0])
        key = tuple(table.iloc[first])
        label = ", ".join(f"{n}={v!r}" for n, v in zip(names, key))
        out.append((key if len(key) > 1 else key[0], label, codes == g))
    return out


def _mercator(lon, lat):
    """Spherical Web Mercator metres (EPSG:3857) of lon/lat degrees."""
    lat = np.clip(lat, -_MERCATOR_LAT, _MERCATOR_LAT)
    x = _MERCATOR_R * np.radians(lon)
    y = _MERCATOR_R * np.log(np.tan(np.pi / 4 + np.radians(lat) / 2))
    return x, y


def _unwrap(lon, lat):
    """Longitudes made continuous around the layer's centre: one Mercator sheet across 180.

    The core's rules: the centre by spherical mean (``core.projection``), each
    longitude within 180 degrees of it (``core.lonlat.wrap``).
    """
    try:
        centre = spherical_centre(lon, lat)[0]
    except ExtentError:  # groups spread over the whole globe: the usual sheet
        centre = 0.0
    return centre + lonlat.wrap(lon - centre)


def _check_basemap(basemap):
    if basemap is None or basemap is False or basemap == "auto":
        return basemap or None
    if isinstance(basemap, str) and all(k in basemap for k in ("{z}", "{x}", "{y}")):
        return basemap
    raise InvalidParameterError(
        f"basemap={basemap!r}: give 'auto', None, or a tile URL template with {{z}}, {{x}} "
        "and {y}, e.g. 'https://tile.openstreetmap.org/{z}/{x}/{y}.png'"
    )


class Explorer:
    """Interactive mu explorer of a point GeoDataFrame (see the module docstring).

    Parameters
    ----------
    gdf : GeoDataFrame or GeoSeries
        Points (or MultiPoints).
    mu : float or "auto", default 1
        The mu to start at (1, the paper's starting point).  ``"auto"``: the
        paper's automatic mu, :attr:`auto_mu` (``mu="auto"`` of the outline
        is that mu where it stops early, else decides by another rule).
    by : str or list of str, optional
        Group column(s): one diagram and outline per group, counts summed.
    snap : float, default 0
        Merge points closer than this (metres for a layer with a CRS).
    crs : CRS-like, optional
        Projected CRS for the diagram instead of the automatic choice.
    widgets : bool, default True
        Make the notebook widget when shown (needs anywidget:
        ``pip install soid_geo[explore]``).  False: the object alone.
    basemap : "auto", None or str, default "auto"
        Tile URL template (``{z}/{x}/{y}``) under the map.  ``"auto"``:
        OpenStreetMap tiles for lon/lat and Web Mercator layers, none for
        other projected layers (drawn in their own CRS); tiles that cannot
        be reached leave a plain background.  A template given for a layer
        in another projected CRS shows it in Web Mercator.
    attribution : str, optional
        Credit line of a ``basemap`` template (shown on the map).

    Attributes
    ----------
    groups : list
        Per group: ``key``, ``label``, ``xy`` (source coordinates),
        ``diagram``, ``events`` (built on first use), ``auto_mu`` (or
        ``error`` when the group has too few or collinear points).
    critical_mu, auto_mu : float
        The largest over the groups; ``auto_mu`` is the paper's rule (the first
        regular mu >= 1, :meth:`Diagram.auto_mu`, the spectrum's ``paper_mu``).
    n_built : int
        Diagrams built: one per group, at construction, never again.

    Examples
    --------
    >>> import numpy as np, geopandas as gpd
    >>> xy = np.mgrid[0:8, 0:8].reshape(2, -1).T.astype(float)
    >>> ex = Explorer(gpd.GeoSeries(gpd.points_from_xy(*xy.T)), widgets=False)
    >>> [round(m, 3) for m in ex.mu_range()]
    [0.354, 2.0]
    >>> page = ex.to_html()      # what ex.save("outline.html") writes
    >>> page.startswith("<!DOCTYPE html>"), "<script src" in page
    (True, False)
    """

    def __init__(self, gdf, mu=1.0, *, by=None, snap=0.0, crs=None, widgets=True,
                 basemap="auto", attribution=None):  # fmt: skip
        import geopandas as gpd

        if isinstance(gdf, gpd.GeoSeries):
            gdf = gpd.GeoDataFrame(geometry=gdf)
        self.crs = gdf.crs
        self._source_crs = source_crs = as_crs(gdf.crs)
        self.lonlat = source_crs is not None and source_crs.is_geographic
        self.by = by
        self.basemap = _check_basemap(basemap)
        self.attribution = attribution
        xy, row = _points(gdf)
        self.groups = []
        self.n_built = 0
        for key, label, rows in _group_rows(gdf, by):
            gxy = xy[rows[row]]
            grp = _Group(key, label, gxy)
            self.groups.append(grp)
            if len(gxy) == 0:
                grp.error = "no points"
                continue
            frame = working_frame(gxy, source_crs, crs)
            try:
                self.n_built += 1
                grp.diagram = Diagram(frame.transform(gxy), snap=snap)
            except (DegenerateInputError, InvalidPointsError) as err:
                grp.error = str(err)
                continue
            grp.auto_mu = grp.diagram.auto_mu()
        work = self.working
        if not work:
            raise DegenerateInputError(
                "no group can be outlined: " + "; ".join(f"{g.label}: {g.error}"
                                                         for g in self.groups)
            )
        self.critical_mu = max(g.diagram.critical_mu for g in work)
        self.auto_mu = max(g.auto_mu for g in work)
        self._mu = None
        self._range = self._rule()
        self.result = None
        self._outline = None
        self._widget = None
        self._widgets = widgets
        self._spectrum = None
        self._spectrum_thread = None
        self._lock = threading.Lock()
        self._payload = None
        self.mu = self.auto_mu if validate_mu(mu) == "auto" else mu

    @property
    def working(self):
        """The groups that have a diagram."""
        return [g for g in self.groups if g.diagram is not None]

    # -- mu -------------------------------------------------------------------
    @property
    def mu(self):
        """The current mu; setting it reconstructs every group (no new triangulation)."""
        return self._mu

    @mu.setter
    def mu(self, value):
        value = validate_mu(value)
        value = self.auto_mu if value == "auto" else float(value)
        if value == self._mu:
            return
        self._mu = value
        self.result = [g.diagram.reconstruct(value) if g.diagram is not None else None
                       for g in self.groups]  # fmt: skip
        self._outline = None
        lo, hi = self._range
        if not lo <= value <= hi:  # the range grows to hold any mu reached (the core's rule)
            self._range = self._rule(value)
            self._spectrum = None
        self._sync()

    @property
    def counts(self):
        """Counts at the current mu, summed over the groups (as :data:`COUNTS`)."""
        out = dict.fromkeys(COUNTS, 0)
        for r in self.result:
            if r is None:
                continue
            irr = r.irregularities
            for k, v in zip(COUNTS, (r.n_parts, r.n_holes, irr["n_free"], irr["n_nonman"],
                                     irr["n_uncov"])):  # fmt: skip
                out[k] += int(v)
        return out

    @property
    def outline(self):
        """The outline at the current mu: a GeoDataFrame, one MultiPolygon row per group."""
        import geopandas as gpd
        import pandas as pd

        if self._outline is None:
            rows = []
            for g, r in zip(self.groups, self.result):
                geom = MultiPolygon() if r is None else self._geometry(g, r.rings)
                rec = {"mu": self._mu}
                if r is not None:
                    irr = r.irregularities
                    rec.update(n_parts=r.n_parts, n_holes=r.n_holes, n_free=irr["n_free"],
                               n_nonman=irr["n_nonman"], n_uncov=irr["n_uncov"])  # fmt: skip
                if self.by is not None:
                    names = [self.by] if isinstance(self.by, str) else list(self.by)
                    keys = g.key if len(names) > 1 else (g.key,)
                    rec = dict(zip(names, keys), **rec)
                rec["geometry"] = geom
                rows.append(rec)
            frame = pd.DataFrame(rows)
            self._outline = gpd.GeoDataFrame(frame, geometry="geometry", crs=self.crs)
        return self._outline

    def _geometry(self, grp, rings):
        if not rings:
            return MultiPolygon()
        if self.lonlat:
            ring_list = [grp.xy[r] for part in rings for r in part]
            if antimeridian.needs_split(ring_list):
                return antimeridian.lonlat_multipolygon(
                    [(grp.xy[p[0]], [grp.xy[h] for h in p[1:]]) for p in rings]
                )
        return MultiPolygon(list(rings_to_polygons(rings, grp.xy)))

    def next_change(self):
        """Go to the nearest mu above where some group's topology changes; return it.

        Returns None (and stays) when nothing changes above the current mu.
        """
        found = next_change_of([g.events for g in self.working], self._mu)
        if found is not None:
            self.mu = found
            return self._mu
        return None

    def prev_change(self):
        """Go down to where the previous topology (of all groups together) begins; return it.

        Returns None (and stays) when below the current counts nothing is kept.
        """
        found = prev_change_of([g.events for g in self.working], self._mu)
        if found is None:
            return None
        self.mu = found
        return self._mu

    def _rule(self, reached=None):
        """The core's one range rule (``core.events.mu_range``, as in QGIS), over the groups.

        A mu the explorer was set to outside the range counts as one more mark.
        """
        work = self.working
        marks = [g.auto_mu for g in work] + ([reached] if reached is not None else [])
        return mu_range([g.diagram.critical_mu for g in work], marks)

    def mu_range(self):
        """The mu range of the slider and the spectrum plot (``core.events.mu_range``).

        It holds the critical and automatic mu, and grows to hold any mu the
        explorer is set to or jumps to.
        """
        return self._range

    def spectrum(self, mus=None):
        """Counts summed over the groups at ``mus`` (default: the plotted samples), exact.

        From the topology events (no rings traced), equal to the sum of each
        group's :meth:`Diagram.profile`.  The default samples are log-spaced
        over :meth:`mu_range`, with the critical and automatic mu.
        """
        if mus is None:
            lo, hi = self._range
            n = sum(g.diagram.n_points for g in self.working)
            steps = SPECTRUM_STEPS if n < _LARGE else SPECTRUM_STEPS_LARGE
            mus = np.unique(np.concatenate([
                np.geomspace(lo, hi, steps), [self.critical_mu, self.auto_mu]]))
        mus = np.asarray(mus, dtype=float)
        out = {"mu": mus}
        out.update({k: np.zeros(len(mus), dtype=np.int64) for k in COUNTS})
        for g in self.working:
            c = g.events.counts(mus)
            for k in COUNTS:
                out[k] += c[k]
        return out

    def _spectrum_table(self):
        """The plotted spectrum as lists (computed once per range, thread-safe)."""
        with self._lock:
            if self._spectrum is None or self._spectrum["range"] != list(self._range):
                s = self.spectrum()
                table = {k: [int(v) for v in s[k]] for k in COUNTS}
                table["mu"] = [float(v) for v in s["mu"]]
                table["range"] = list(self._range)
                self._spectrum = table
            return self._spectrum

    # -- what the browser draws ---------------------------------------------------
    def _frame(self):
        """How the layer is drawn: ``(kind, display xy per group, CRS label, basemap)``."""
        kind, label, basemap = "planar", "no CRS: planar coordinates", None
        src = self._source_crs
        epsg = src.to_epsg() if src is not None else None
        want = self.basemap
        if src is not None and (src.is_geographic or epsg == 3857 or want not in (None, "auto")):
            kind, label = "mercator", "Web Mercator (EPSG:3857)"
            basemap = OSM_TILES[0] if want == "auto" else want
            if src.is_geographic:
                lon = np.concatenate([g.xy[:, 0] for g in self.groups])
                lat = np.concatenate([g.xy[:, 1] for g in self.groups])
                x, y = _mercator(_unwrap(lon, lat), lat)
            elif epsg == 3857:
                allxy = np.concatenate([g.xy for g in self.groups])
                x, y = allxy[:, 0], allxy[:, 1]
            else:
                from pyproj import Transformer

                allxy = np.concatenate([g.xy for g in self.groups])
                t = Transformer.from_crs(src, 4326, always_xy=True)
                lon, lat = t.transform(allxy[:, 0], allxy[:, 1])
                lon, lat = np.asarray(lon), np.asarray(lat)
                x, y = _mercator(_unwrap(lon, lat), lat)
            disp = np.column_stack([x, y])
        else:
            disp = np.concatenate([g.xy for g in self.groups])
            if src is not None:
                label = f"{src.name} ({src.to_string()})"
        cuts = np.cumsum([0] + [len(g.xy) for g in self.groups])
        per_group = [disp[a:b] for a, b in zip(cuts[:-1], cuts[1:])]
        return kind, per_group, label, basemap

    def payload(self):
        """What the page is sent: ``(spec, buffers)``, computed once.

        ``buffers`` are numpy arrays: ``xy`` (float32 display coordinates of
        every point, relative to ``spec["origin"]``), ``tri`` (uint32 vertex
        indices of every Delaunay face), ``face_rank`` (uint32: the face's
        threshold's index in ``thresholds``; faces never kept get
        ``len(thresholds)``), ``across`` (int32: the face across each edge,
        -1 on the hull) and ``thresholds`` (float64, the sorted distinct
        face thresholds).  A face is kept at mu when its rank is below the
        number of thresholds <= mu.
        """
        if self._payload is not None:
            return self._payload
        kind, disp, label, basemap = self._frame()
        allxy = np.concatenate(disp)
        lo, hi = allxy.min(axis=0), allxy.max(axis=0)
        origin = (lo + hi) / 2.0
        tris, fmus, across, groups = [], [], [], []
        vbase = fbase = 0
        for g, d in zip(self.groups, disp):
            b = [float(v) for v in (*d.min(axis=0), *d.max(axis=0))]
            groups.append({"label": str(g.label), "bounds": b, "error": g.error})
            if g.diagram is not None:
                dg = g.diagram
                tris.append(dg.triangles.astype(np.int64) + vbase)
                fmus.append(dg.face_mu)
                nb = dg.face_neighbours.astype(np.int64)
                across.append(np.where(nb >= 0, nb + fbase, -1))
                fbase += len(dg.face_mu)
            vbase += len(d)
        fmu = np.concatenate(fmus)
        finite = np.isfinite(fmu)
        # one sort (a searchsorted of 200k unsorted faces took 0.12 s)
        thresholds, inverse = np.unique(fmu[finite], return_inverse=True)
        rank = np.full(len(fmu), len(thresholds), dtype=np.uint32)
        rank[finite] = inverse.ravel()
        buffers = {
            "xy": (allxy - origin).astype(np.float32),
            "tri": np.concatenate(tris).astype(np.uint32).ravel(),
            "face_rank": rank,
            "across": np.concatenate(across).astype(np.int32).ravel(),
            "thresholds": thresholds,
        }
        spec = {
            "kind": kind, "crs_label": label, "origin": [float(v) for v in origin],
            "bounds": [float(v) for v in (*lo, *hi)], "groups": groups,
            "basemap": basemap,
            "attribution": (self.attribution or (OSM_TILES[1] if basemap == OSM_TILES[0]
                                                  else "")),
            "critical_mu": float(self.critical_mu), "auto_mu": float(self.auto_mu),
            "n_points": int(len(allxy)),
        }  # fmt: skip
        self._payload = (spec, buffers)
        return self._payload

    def _counts_state(self):
        return dict(self.counts, mu=float(self._mu))

    # -- the widget ---------------------------------------------------------------
    @property
    def widget(self):
        """The notebook widget (an :class:`ExploreWidget`), made on first use."""
        if self._widget is None:
            if not self._widgets:
                return None
            self._widget = _make_widget(self)
        return self._widget

    def _sync(self):
        w = self._widget
        if w is None:
            return
        with w.hold_sync():
            w.mu = self._mu
            w.counts = self._counts_state()
            if list(w.mu_range) != list(self._range):
                w.mu_range = list(self._range)
        if self._spectrum is None:
            self._start_spectrum()

    def _start_spectrum(self):
        """Compute the spectrum in a thread: the map is live before it is drawn."""
        if self._spectrum_thread is not None and self._spectrum_thread.is_alive():
            return

        def publish(table):
            if self._widget is not None:
                self._widget.spectrum = table
                if table["range"] != list(self._range):
                    self._start_spectrum()

        def run():
            table = self._spectrum_table()
            _on_kernel_thread(publish, table)

        self._spectrum_thread = threading.Thread(target=run, daemon=True,
                                                 name="soid-explore-spectrum")
        self._spectrum_thread.start()

    def _on_widget_mu(self, change):
        value = change["new"]
        if value is not None and value > 0 and value != self._mu:
            self.mu = float(value)

    def _on_widget_msg(self, widget, content, _buffers):
        if isinstance(content, dict) and content.get("want") == "arrays":
            # a view of the widget asks for the diagram's arrays (explore.js, ARRAYS)
            _, buffers = self.payload()
            names = list(buffers)
            widget.send({"arrays": names},
                        buffers=[np.ascontiguousarray(buffers[k]).tobytes() for k in names])
            return
        what = content.get("jump") if isinstance(content, dict) else None
        if what == "next":
            self.next_change()
        elif what == "prev":
            self.prev_change()
        elif what == "critical":
            self.mu = self.critical_mu
        elif what == "auto":
            self.mu = self.auto_mu

    def _repr_mimebundle_(self, **kwargs):
        w = self.widget
        if w is None:
            return {"text/plain": repr(self)}
        return w._repr_mimebundle_(**kwargs)

    def __repr__(self):
        c = self.counts
        return (f"<soid Explorer: {len(self.working)} group(s), mu={self._mu:.6g}: "
                f"{c['n_parts']} parts, {c['n_holes']} holes>")

    # -- the page ---------------------------------------------------------------------
    def to_html(self, title="soid explore"):
        """The panel as one self-contained HTML page (no kernel, no network needed).

        The slider, exact box, group list, pan and zoom work as in the
        notebook; the region at any mu is drawn exactly.  The counts and
        the jumps use the mus computed for the spectrum (about 160 between
        the ends of the slider, and the critical and automatic mu): the page
        says when the counts shown are those of the nearest such mu.
        """
        spec, buffers = self.payload()
        table = dict(self._spectrum_table())
        if self._mu not in table["mu"]:  # the page opens at the current mu: its counts too
            i = int(np.searchsorted(table["mu"], self._mu))
            here = self.counts
            table["mu"] = table["mu"][:i] + [float(self._mu)] + table["mu"][i:]
            for k in COUNTS:
                table[k] = table[k][:i] + [here[k]] + table[k][i:]
        state = {
            "spec": spec, "mu": float(self._mu), "mu_range": list(self._range),
            "spectrum": table, "counts": self._counts_state(), "buffers": list(buffers),
        }  # fmt: skip
        data = json.dumps(state, separators=(",", ":")).replace("</", "<\\/")
        # the arrays in script elements of their own, base64 (no "<" to escape): at 1M
        # points 100 MB the page neither JSON-encodes nor JSON-parses
        arrays = "".join(
            f'<script type="application/octet-stream" id="soid-buf-{k}">'
            f'{base64.b64encode(np.ascontiguousarray(v).tobytes()).decode("ascii")}</script>\n'
            for k, v in buffers.items())
        js = JS_PATH.read_text(encoding="utf-8").replace("</script", "<\\/script")
        return _PAGE.format(title=html.escape(title), data=data, arrays=arrays, esm=js,
                            boot=_BOOT)

    def save(self, path, title=None):
        """Write :meth:`to_html` to ``path`` (one file, all scripts and data inside).

        Returns the path.  Written whole or not at all (a temporary file
        renamed into place).
        """
        import os
        import tempfile

        path = Path(path)
        if not path.parent.is_dir():
            raise InvalidParameterError(
                f"cannot save to {str(path)!r}: no folder {str(path.parent)!r}")
        text = self.to_html(title=title or path.stem)
        fd, tmp = tempfile.mkstemp(prefix=".soid-", suffix=".html", dir=path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path


def _make_widget(explorer):
    try:
        import anywidget
        import traitlets as t
    except ImportError as err:
        raise ImportError(
            "gdf.soid.explore() shows a widget made with anywidget: "
            "pip install soid_geo[explore] (or widgets=False for the object alone)"
        ) from err

    class ExploreWidget(anywidget.AnyWidget):
        """The explorer's panel in a notebook (one ES module, shared with the saved page)."""

        _esm = JS_PATH
        spec = t.Dict().tag(sync=True)
        # the diagram's arrays are sent to each view that asks (explore.js,
        # ARRAYS), never in the synced state: see _on_widget_msg
        mu = t.Float(1.0).tag(sync=True)
        mu_range = t.List([0.5, 2.0]).tag(sync=True)
        counts = t.Dict().tag(sync=True)
        spectrum = t.Dict(allow_none=True, default_value=None).tag(sync=True)

    spec, _ = explorer.payload()
    w = ExploreWidget(
        spec=spec, mu=float(explorer.mu), mu_range=list(explorer.mu_range()),
        counts=explorer._counts_state(),
    )
    if explorer._spectrum is not None:
        w.spectrum = explorer._spectrum
    w.observe(explorer._on_widget_mu, names="mu")
    w.on_msg(explorer._on_widget_msg)
    explorer._widget = w
    explorer._start_spectrum()
    return w


def _on_kernel_thread(fn, *args):
    """Call ``fn(*args)`` on the kernel's main thread, or here when there is no kernel.

    A widget is not thread-safe: a trait set from another thread while the
    kernel is inside ``hold_sync`` (a slider move being answered) can change
    the set of states to send while it is being sent.  The kernel's IOLoop
    runs the call between two messages instead.
    """
    loop = None
    try:
        from IPython import get_ipython

        loop = getattr(getattr(get_ipython(), "kernel", None), "io_loop", None)
    except ImportError:  # pragma: no cover - IPython comes with the widgets
        pass
    if loop is None:
        fn(*args)
    else:
        loop.add_callback(fn, *args)


# The standalone page: the explorer's ES module, loaded from the page itself,
# over a model of the widget's shape whose jumps step through the computed mus.
_BOOT = r"""
const state = JSON.parse(document.getElementById("soid-data").textContent);
function decode(b64) {
  const s = atob(b64), out = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
  return out.buffer;
}
const values = { spec: state.spec, mu: state.mu, mu_range: state.mu_range,
                 spectrum: state.spectrum, counts: state.counts };
for (const k of state.buffers) {
  values[k] = decode(document.getElementById("soid-buf-" + k).textContent);
}
const table = state.spectrum, KEYS = ["n_parts", "n_holes", "n_free", "n_nonman", "n_uncov"];
const handlers = {};
function countsAt(mu) {
  // the computed mu at or below mu (the page has no kernel)
  let i = -1;
  for (let j = 0; j < table.mu.length; j++) if (table.mu[j] <= mu) i = j;
  if (i < 0) return { mu: table.mu[0], ...Object.fromEntries(KEYS.map((k) => [k, table[k][0]])) };
  return { mu: table.mu[i], ...Object.fromEntries(KEYS.map((k) => [k, table[k][i]])) };
}
function same(a, b) { return KEYS.every((k) => a[k] === b[k]); }
const model = {
  local: true,  // no kernel: the counts of the computed mus
  get: (k) => values[k],
  set(k, v) {
    values[k] = v;
    if (k === "mu") model.set("counts", countsAt(v));
    (handlers["change:" + k] || []).forEach((f) => f());
  },
  save_changes() {},
  on(ev, f) { (handlers[ev] = handlers[ev] || []).push(f); },
  off(ev, f) { handlers[ev] = (handlers[ev] || []).filter((g) => g !== f); },
  send(msg) {
    // offline jumps: to the nearest computed mu whose counts differ
    const mu = values.mu, here = countsAt(mu);
    if (msg.jump === "next") {
      for (let j = 0; j < table.mu.length; j++) {
        if (table.mu[j] > mu && !same(countsAt(table.mu[j]), here)) {
          model.set("mu", table.mu[j]);
          return;
        }
      }
    } else if (msg.jump === "prev") {
      let target = null;
      for (let j = table.mu.length - 1; j >= 0; j--) {
        const c = countsAt(table.mu[j]);
        if (table.mu[j] < here.mu && !same(c, here)) {
          target = j;
          while (target > 0 && same(countsAt(table.mu[target - 1]), c)) target--;
          break;
        }
      }
      if (target !== null) model.set("mu", table.mu[target]);
    }
  },
};
values.counts = countsAt(values.mu);
const url = URL.createObjectURL(new Blob([document.getElementById("soid-esm").textContent],
                                         { type: "text/javascript" }));
const mod = await import(url);
mod.default.render({ model, el: document.getElementById("soid-root") });
"""

_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title}</title>
<style>body{{margin:12px;font:13px system-ui,sans-serif}}
h1{{font-size:15px;margin:0 0 8px}}</style>
</head><body>
<h1>{title}</h1>
<div id="soid-root"></div>
<script type="application/json" id="soid-data">{data}</script>
{arrays}<script type="text/plain" id="soid-esm">{esm}</script>
<script type="module">{boot}</script>
</body></html>
"""


def explore(gdf, mu=1.0, **kwargs):
    """``gdf.soid.explore()``: an :class:`Explorer` of the points (shown in Jupyter)."""
    return Explorer(gdf, mu, **kwargs)
