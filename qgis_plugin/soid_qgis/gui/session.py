"""The explorer's state without widgets: diagrams built once, reconstructions per mu.

:class:`Session` holds what the dock works on: the points of one layer (and
group field), one :class:`Diagram` and one :class:`TopologyEvents` per
group, built once (in a background task, see :mod:`.tasks`).  Every mu after
that is a threshold query on them: :meth:`Session.compute` reconstructs each
group at that mu and builds its output geometry, never a new triangulation.
Nothing here touches a widget, so it runs in a worker thread.
"""

import numpy as np
from qgis.core import QgsCoordinateReferenceSystem, QgsCsException, QgsFeedback

from ..common import (
    crs_is_lonlat,
    crs_is_undefined,
    group_error_status,
    group_label,
    outline_geometry,
    read_points,
    working_coordinates,
)
from ..soid_geo_core import Diagram
from ..soid_geo_core.errors import CRSError, InvalidPointsError, SoidError
from ..soid_geo_core.events import (
    COUNTS,
    TopologyEvents,
    mu_range,
    next_change_of,
    prev_change_of,
)

__all__ = ["COUNTS", "Group", "Result", "Session", "LayerSource"]

#: Errors that leave one group without a diagram instead of stopping the build.
GROUP_ERRORS = (InvalidPointsError, CRSError, QgsCsException)


class LayerSource:
    """What :func:`read_points` needs of a layer, usable from a worker thread.

    A QgsVectorLayerFeatureSource is a snapshot of the layer's provider that
    a background thread may iterate; the count, fields, geometry type and
    CRS are read here, in the main thread, once.

    Parameters
    ----------
    layer : QgsVectorLayer
        A point layer.
    selected_only : bool
        Read only the selected features (as Processing's "Selected features
        only").
    """

    def __init__(self, layer, selected_only=False):
        from qgis.core import QgsVectorLayerFeatureSource

        self._source = QgsVectorLayerFeatureSource(layer)
        self._fields = layer.fields()
        self._wkb = layer.wkbType()
        self._ids = list(layer.selectedFeatureIds()) if selected_only else None
        self._count = len(self._ids) if selected_only else layer.featureCount()
        self.crs = QgsCoordinateReferenceSystem(layer.crs())
        self.layer_id = layer.id()
        self.name = layer.name()
        self.selected_only = bool(selected_only)

    def fields(self):
        """Return the layer's fields."""
        return self._fields

    def wkbType(self):  # noqa: N802 - the QGIS name read_points calls
        """Return the layer's geometry type."""
        return self._wkb

    def featureCount(self):  # noqa: N802
        """Return the number of features read (the selection's with ``selected_only``)."""
        return self._count

    def getFeatures(self, request):  # noqa: N802
        """Iterate the features (only the selected ones with ``selected_only``)."""
        if self._ids is not None:
            request.setFilterFids(self._ids)
        return self._source.getFeatures(request)


class _Context:
    """The part of a QgsProcessingContext that working_coordinates uses."""

    def __init__(self, transform_context):
        self._tc = transform_context

    def transformContext(self):  # noqa: N802
        return self._tc


class Group:
    """One group of points and its diagram (None with ``error`` when it has none)."""

    def __init__(self, key, label, index, xy):
        self.key = key
        self.label = label
        self.index = index
        self.xy = xy
        self.diagram = None
        self.events = None
        self.auto_mu = None
        self.error = None


class Result:
    """Reconstructions of every group at one mu, with output geometry and totals.

    Attributes
    ----------
    mu : float
    rows : list of (group key, QgsGeometry, dict of counts, status)
    totals : dict
        Sum of each count in :data:`COUNTS` over the groups.
    reconstructions : list
        The core's :class:`Reconstruction` per group (None for a group
        without diagram).
    """

    def __init__(self, mu, rows, reconstructions):
        self.mu = mu
        self.rows = rows
        self.reconstructions = reconstructions
        self.totals = {k: sum(r[2].get(k, 0) for r in rows) for k in COUNTS}


class Session:
    """Points of one layer, split by an optional group field, and their diagrams.

    Parameters
    ----------
    source : LayerSource
    group_field : str or None
    transform_context : QgsCoordinateTransformContext
        For lon/lat layers (worked in the core's conformal projection).
    diagram_options : dict, optional
        Keyword options of :class:`Diagram` (``snap``, ``outlier_factor``).

    Attributes
    ----------
    n_built : int
        How many Diagrams this session has constructed: one per group, once.
    """

    def __init__(self, source, group_field, transform_context, diagram_options=None):
        self.source = source
        self.group_field = group_field or None
        self.crs = source.crs
        self.lonlat = crs_is_lonlat(self.crs)
        self.planar = crs_is_undefined(self.crs)
        self.context = _Context(transform_context)
        self.diagram_options = dict(diagram_options or {})
        self.groups = []
        self.n_points = 0
        self.n_skipped = 0
        self.n_built = 0

    # -- building (once) ------------------------------------------------------
    def build(self, feedback=None):
        """Read the points, build each group's Diagram and events, find the automatic mu.

        Parameters
        ----------
        feedback : QgsFeedback, optional
            Progress (0-100) and cancellation.

        Returns
        -------
        bool
            False when cancelled.

        Raises
        ------
        QgsProcessingException
            When the layer is not a point layer, is empty, or the group field
            is unknown (the message says which).
        """
        feedback = feedback or QgsFeedback()
        data = read_points(self.source, self.group_field, feedback, span=(0.0, 30.0))
        if data is None:
            return False
        self.n_points = len(data.xy)
        self.n_skipped = data.n_skipped
        done, total = 0, max(len(data.xy), 1)
        for key, idx, _ in data.groups():
            if feedback.isCanceled():
                return False
            grp = Group(key, group_label(key, self.group_field), idx, data.xy[idx])
            try:
                work, _ = working_coordinates(grp.xy, self.crs, self.context)
                self.n_built += 1
                grp.diagram = Diagram(work, **self.diagram_options)
                grp.events = TopologyEvents(grp.diagram)
            except GROUP_ERRORS as err:
                grp.error = group_error_status(err, grp.label)
            self.groups.append(grp)
            done += len(idx)
            feedback.setProgress(30.0 + 40.0 * done / total)
        return self.compute_auto(feedback, span=(70.0, 100.0))

    def compute_auto(self, feedback=None, span=(0.0, 100.0)):
        """Find each group's automatic mu (the last step of :meth:`build`).

        Where outliers are left out this triangulates the inliers again, and
        scipy's Qhull holds Python's lock for seconds on a million points: so
        it belongs to the build, while the slider is not in use yet.  Returns
        False when cancelled.
        """
        work = self.working
        for i, grp in enumerate(work):
            if feedback is not None:
                if feedback.isCanceled():
                    return False
                feedback.setProgress(span[0] + (span[1] - span[0]) * i / len(work))
            grp.auto_mu = grp.diagram.auto_mu()
        return True

    @property
    def working(self):
        """The groups that have a diagram."""
        return [g for g in self.groups if g.diagram is not None]

    def marks(self):
        """``(critical mu, auto mu)``: the largest over the groups.

        None without diagram; the auto mu is None until :meth:`compute_auto`.
        """
        work = self.working
        if not work:
            return None, None
        autos = [g.auto_mu for g in work]
        auto = None if any(a is None for a in autos) else max(autos)
        return max(g.diagram.critical_mu for g in work), auto

    def slider_range(self):
        """The mu range the slider spans: the core's rule (:func:`mu_range`), as in notebooks.

        From below 1 and every group's critical mu to past every group's
        automatic mu; the box takes any value beyond.
        """
        work = self.working
        return mu_range([g.diagram.critical_mu for g in work], [g.auto_mu for g in work])

    # -- every mu -------------------------------------------------------------
    def compute(self, mu, feedback=None):
        """Reconstruct every group at ``mu``: a threshold query on the built diagrams.

        Returns
        -------
        Result or None
            None when cancelled.
        """
        from ..common import multipolygon

        rows, recs = [], []
        for grp in self.groups:
            if feedback is not None and feedback.isCanceled():
                return None
            if grp.diagram is None:
                rows.append((grp.key, multipolygon([], grp.xy), {}, grp.error))
                recs.append(None)
                continue
            try:
                r = grp.diagram.reconstruct(float(mu))
                if not r.n_parts:
                    geom = multipolygon([], grp.xy)
                elif self.lonlat:  # split at the antimeridian, closed at a pole, as saved
                    geom = outline_geometry(r.rings, grp.xy, True)[0]
                else:
                    geom = fast_multipolygon(r.rings, grp.xy)
            except (SoidError, QgsCsException) as err:
                rows.append((grp.key, multipolygon([], grp.xy), {}, group_error_status(err)))
                recs.append(None)
                continue
            irr = r.irregularities
            counts = {"n_parts": r.n_parts, "n_holes": r.n_holes, "n_free": irr["n_free"],
                      "n_nonman": irr["n_nonman"], "n_uncov": irr["n_uncov"]}  # fmt: skip
            rows.append((grp.key, geom, counts, "ok"))
            recs.append(r)
        return Result(float(mu), rows, recs)

    def next_change(self, mu):
        """The nearest mu above ``mu`` where some group's topology changes (None: none)."""
        return next_change_of([g.events for g in self.working], mu)

    def prev_change(self, mu):
        """Where the previous topology (of all groups together) begins, below ``mu``.

        The core's rule (:func:`prev_change_of`), as in notebooks; None when
        below the current counts nothing is kept.
        """
        return prev_change_of([g.events for g in self.working], mu)

    def counts(self, mu):
        """Totals over the groups of the counts at ``mu``, from the events (no rings)."""
        out = dict.fromkeys(COUNTS, 0)
        for g in self.working:
            for k, v in g.events.state(mu).items():
                out[k] += v
        return out

    def parameters(self, mu, output):
        """The ``soid:outline`` parameters that give the outline shown at ``mu``."""
        from qgis.core import QgsProcessingFeatureSourceDefinition

        src = self.source
        inp = (QgsProcessingFeatureSourceDefinition(src.layer_id, True) if src.selected_only
               else src.layer_id)  # fmt: skip
        params = {"INPUT": inp, "MU": float(mu), "AUTO_MU": False, "OUTPUT": output}
        if self.group_field:
            params["GROUP_FIELD"] = self.group_field
        if "snap" in self.diagram_options:
            params["SNAP"] = self.diagram_options["snap"]
        return params


def multipolygon_wkb(rings, xy):
    """Return the MultiPolygon of core rings over ``xy`` as WKB, built in one vectorised pass.

    The same geometry as :func:`soid_qgis.common.multipolygon` (rings closed
    on their first vertex, vertices the source points by index), without a
    Python call per ring: on a million points with 100 000 parts it is
    about ten times faster, which is what keeps each slider move short.

    Examples
    --------
    >>> import numpy as np
    >>> sq = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    >>> len(multipolygon_wkb([[np.arange(4)]], sq))  # 9 + 9 + 4 + 5 * 16
    102
    """
    flat = [r for part in rings for r in part]
    n_parts = len(rings)
    per_part = np.array([len(p) for p in rings], dtype=np.int64)
    lengths = np.array([len(r) for r in flat], dtype=np.int64) + 1  # closed
    cat = np.concatenate(flat) if flat else np.zeros(0, dtype=np.int64)
    ends = np.cumsum(lengths - 1)
    idx = np.insert(cat, ends, cat[ends - (lengths - 1)]) if flat else cat
    coords = np.ascontiguousarray(xy[idx], dtype="<f8")
    ring_bytes = 4 + 16 * lengths
    part_of_ring = np.repeat(np.arange(n_parts), per_part)
    before = np.cumsum(ring_bytes) - ring_bytes
    ring_at = 9 + 9 * (part_of_ring + 1) + before  # each ring's point count
    first_ring = np.cumsum(per_part) - per_part
    part_at = 9 + 9 * np.arange(n_parts) + np.concatenate([[0], np.cumsum(ring_bytes)])[first_ring]
    total = 9 + 9 * n_parts + int(ring_bytes.sum())
    buf = np.zeros(total, dtype=np.uint8)
    is_header = np.zeros(total, dtype=bool)
    head = np.zeros(9, dtype=np.uint8)
    head[0] = 1
    head[1:5] = np.array([6], dtype="<u4").view(np.uint8)
    head[5:9] = np.array([n_parts], dtype="<u4").view(np.uint8)
    buf[:9] = head
    is_header[:9] = True
    ph = np.zeros((n_parts, 9), dtype=np.uint8)
    ph[:, 0] = 1
    ph[:, 1:5] = np.array([3], dtype="<u4").view(np.uint8)
    ph[:, 5:9] = per_part.astype("<u4").view(np.uint8).reshape(-1, 4)
    at = part_at[:, None] + np.arange(9)
    buf[at] = ph
    is_header[at] = True
    at = ring_at[:, None] + np.arange(4)
    buf[at] = lengths.astype("<u4").view(np.uint8).reshape(-1, 4)
    is_header[at] = True
    buf[~is_header] = coords.view(np.uint8).ravel()  # the rest, in ring order
    return buf.tobytes()


def fast_multipolygon(rings, xy):
    """Return the QgsGeometry of :func:`multipolygon_wkb`."""
    from qgis.core import QgsGeometry

    geom = QgsGeometry()
    geom.fromWkb(multipolygon_wkb(rings, xy))
    return geom


def stack_rows(result):
    """Return (keys, geometries, counts array) of a :class:`Result` (for tests and layers)."""
    keys = [r[0] for r in result.rows]
    geoms = [r[1] for r in result.rows]
    counts = np.array([[r[2].get(k, 0) for k in COUNTS] for r in result.rows], dtype=np.int64)
    return keys, geoms, counts
