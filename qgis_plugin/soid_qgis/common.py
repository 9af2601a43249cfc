"""What both algorithms share: reading points, the working plane, geometry, errors.

The algorithms only read parameters, call the bundled core
(``soid_geo_core``, numpy and scipy only) and write sinks.  Everything that
touches QGIS objects more than once lives here:

* :func:`read_points` turns a point source (selection honoured, multipoints
  exploded) into numpy arrays and group codes, checking it really holds
  points;
* :func:`working_coordinates` projects lon/lat groups into the core's
  conformal plane through QGIS's own CRS classes (no pyproj in QGIS);
* :func:`multipolygon` builds output rings from the *source* coordinates by
  index, so output vertices are exactly the input points;
* :class:`Measurer` gives geodesic areas and perimeters (QgsDistanceArea on
  the ellipsoid), or planar ones for a layer without CRS;
* :class:`SoidAlgorithm` maps every error to a QgsProcessingException, so a
  user never sees a Python traceback.
"""

import configparser
import html
import os
import re
import traceback

import numpy as np
from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsCsException,
    QgsDistanceArea,
    QgsFeatureRequest,
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsLineString,
    QgsMultiPolygon,
    QgsPointXY,
    QgsPolygon,
    QgsProcessing,
    QgsProcessingAlgorithm,
    QgsProcessingException,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterDefinition,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterField,
    QgsProcessingParameterNumber,
    QgsProcessingUtils,
    QgsProviderRegistry,
    QgsUnitTypes,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QCoreApplication, QVariant
from qgis.PyQt.QtGui import QIcon

from .lonlat import lonlat_multipolygon
from .soid_geo_core import Diagram, conformal_proj_string, schema
from .soid_geo_core.errors import CRSError, ExtentError, InvalidPointsError, SoidError
from .soid_geo_core.lonlat import planar_measures
from .soid_geo_core.messages import MESSAGES, render_template, speaking, word
from .soid_geo_core.projection import conformal_frame
from .soid_geo_core.ranges import AOO_CRS, eoo_aoo
from .soid_geo_core.tuning import DEFAULT_OUTLIER_FACTOR

HERE = os.path.dirname(__file__)
STATUS_LEN = 254  # Shapefile's longest string: status texts are cut to it

__all__ = [
    "SoidAlgorithm",
    "PointSet",
    "read_points",
    "working_coordinates",
    "beyond_warning",
    "transform_array",
    "multipolygon",
    "outline_geometry",
    "points_wkb",
    "triangles_wkb",
    "geometries_from_wkb",
    "Measurer",
    "range_measures",
    "key_fields",
    "schema_fields",
    "group_label",
    "group_error_status",
    "write_provenance",
]


def plugin_metadata(key, fallback=""):
    """Return a key of metadata.txt (the copy in the zip, stamped by build.py)."""
    meta = configparser.ConfigParser(interpolation=None)
    meta.read(os.path.join(HERE, "metadata.txt"), encoding="utf-8")
    return meta.get("general", key, fallback=fallback)


def plugin_version():
    """Return the plugin version from metadata.txt."""
    return plugin_metadata("version", "unknown")


def help_url(anchor=""):
    """Return the URL of the plugin's docs (docs/qgis.md under the homepage), or ""."""
    home = plugin_metadata("homepage").rstrip("/")
    return f"{home}/blob/main/docs/qgis.md{anchor}" if home else ""


def flowed_html(text):
    r"""Return HTML with the line breaks inside paragraphs removed.

    The dialog's help panel keeps hard line breaks of the source, which cut
    sentences into fragments: each ``<p>`` becomes one line.

    Examples
    --------
    >>> flowed_html("<p>One\n  sentence.</p>\n\n<p>Two.</p>")
    '<p>One sentence.</p>\n<p>Two.</p>'
    """
    paragraphs = re.findall(r"<(p|h3|ul|li)>(.*?)</\1>", text, flags=re.S)
    return "\n".join(f"<{tag}>{' '.join(body.split())}</{tag}>" for tag, body in paragraphs)


def icon_path(name):
    """Return the path of an icon of the plugin."""
    return os.path.join(HERE, "icons", name)


def icon(name):
    """Return an icon of the plugin as a QIcon."""
    return QIcon(icon_path(name))


def tr(text):
    """Translate ``text`` in the plugin's context."""
    return QCoreApplication.translate("soid", text)


# -- reading ---------------------------------------------------------------


class PointSet:
    """Points read from a source, one row per point (multipoints exploded).

    Attributes
    ----------
    xy : (n, 2) float64 array
        Source coordinates.
    fid : (n,) int64 array
        Feature id of each point.
    feature : (n,) int64 array
        Index of each point's feature in :attr:`attributes`.
    point : (n,) int64 array
        Number of each point within its feature (0 for a Point).
    codes : (n,) int64 array
        Group of each point, an index into :attr:`keys`.
    keys : list
        Group keys, sorted (``None`` for NULL, last); ``[None]`` without a
        group field.
    skipped : (len(keys),) int64 array
        Features without a geometry per group, left out.
    attributes : list of lists or None
        Attribute values per feature with a geometry (when asked for).
    """

    def __init__(self, xy, fid, feature, point, codes, keys, skipped, attributes):
        self.xy = xy
        self.fid = fid
        self.feature = feature
        self.point = point
        self.codes = codes
        self.keys = keys
        self.skipped = skipped
        self.attributes = attributes

    @property
    def n_skipped(self):
        """Return the number of features without a geometry."""
        return int(self.skipped.sum())

    def groups(self):
        """Yield ``(key, point indices, skipped features)`` per group, in key order."""
        order = np.argsort(self.codes, kind="stable")
        counts = np.bincount(self.codes, minlength=len(self.keys))
        yield from zip(self.keys, np.split(order, np.cumsum(counts)[:-1]), self.skipped)


def _geometry_kind(wkb_type):
    return QgsWkbTypes.geometryDisplayString(QgsWkbTypes.geometryType(wkb_type)).lower()


def check_point_source(source, name="INPUT"):
    """Raise a QgsProcessingException unless ``source`` is a point layer with features."""
    gtype = QgsWkbTypes.geometryType(source.wkbType())
    if source.wkbType() == QgsWkbTypes.NoGeometry or gtype == QgsWkbTypes.NullGeometry:
        raise QgsProcessingException(
            tr(f"{name} has no geometry: soid outlines point layers; choose a layer of points")
        )
    if gtype not in (QgsWkbTypes.PointGeometry, QgsWkbTypes.UnknownGeometry):
        raise QgsProcessingException(
            tr(
                f"{name} is a {_geometry_kind(source.wkbType())} layer, but soid outlines "
                "point layers: give it points (for example run 'Centroids' or "
                "'Extract vertices' on it first)"
            )
        )
    if source.featureCount() == 0:
        raise QgsProcessingException(
            tr(
                f"{name} has no features, so no points to outline "
                "(with 'Selected features only', check the selection is not empty)"
            )
        )


def _plain(value):
    """Return ``value`` with QGIS's NULL (a null QVariant) as None."""
    if value is None or (isinstance(value, QVariant) and value.isNull()):
        return None
    return value


def _sorted_keys(keys):
    try:
        return sorted(keys, key=lambda k: (k is None, k if k is not None else 0))
    except TypeError:  # keys of mixed types: keep the order they came in
        return list(keys)


def read_points(source, group_field, feedback, *, keep_attributes=False, span=(0.0, 20.0)):
    """Read a point source into a :class:`PointSet`.

    Parameters
    ----------
    source : QgsProcessingFeatureSource
        A point source; a selection (``selectedFeaturesOnly``) is already
        applied by ``parameterAsSource``.
    group_field : str or None
        Field whose values split the points into groups.
    feedback : QgsProcessingFeedback
        Progress over ``span`` (percent) and cancellation.
    keep_attributes : bool
        Keep every feature's attribute values (for the labels output).
    span : (float, float)
        Progress range of the reading.

    Returns
    -------
    PointSet or None
        None when cancelled.

    Raises
    ------
    QgsProcessingException
        When the source is not a point layer, is empty, names an unknown
        field or has only features without geometry.
    """
    check_point_source(source)
    fields = source.fields()
    gidx = -1
    if group_field:
        gidx = fields.lookupField(group_field)
        if gidx < 0:
            raise QgsProcessingException(
                tr(f"GROUP_FIELD {group_field!r} is not a field of the input layer")
            )
    request = QgsFeatureRequest()
    if not keep_attributes:
        request.setSubsetOfAttributes([gidx] if gidx >= 0 else [])
    total = source.featureCount()
    step = (span[1] - span[0]) / total if total > 0 else 0.0
    xs, ys, fids, counts, gcodes, skipped_codes = [], [], [], [], [], []
    code_of = {}
    attributes = [] if keep_attributes else None
    for i, feat in enumerate(source.getFeatures(request)):
        if i % 1000 == 0:
            if feedback.isCanceled():
                return None
            feedback.setProgress(span[0] + i * step)
        geom = feat.geometry()
        key = _plain(feat.attribute(gidx)) if gidx >= 0 else None
        code = code_of.setdefault(key, len(code_of))
        if geom.isNull() or geom.isEmpty():
            skipped_codes.append(code)
            continue
        gtype = QgsWkbTypes.geometryType(geom.wkbType())
        if gtype != QgsWkbTypes.PointGeometry:
            raise QgsProcessingException(
                tr(
                    f"feature {feat.id()} is a {_geometry_kind(geom.wkbType())}, not a point: "
                    "soid outlines points only"
                )
            )
        if geom.isMultipart():
            pts = geom.asMultiPoint()
            xs.extend(p.x() for p in pts)
            ys.extend(p.y() for p in pts)
            count = len(pts)
        else:
            p = geom.constGet()
            xs.append(p.x())
            ys.append(p.y())
            count = 1
        fids.append(feat.id())
        counts.append(count)
        gcodes.append(code)
        if keep_attributes:
            attributes.append(feat.attributes())
    if not xs:
        raise QgsProcessingException(
            tr(f"INPUT has no points: all {len(skipped_codes)} feature(s) have an empty geometry")
        )
    counts = np.array(counts, dtype=np.int64)
    fid = np.repeat(np.array(fids, dtype=np.int64), counts)
    feature = np.repeat(np.arange(len(counts), dtype=np.int64), counts)
    starts = np.cumsum(counts) - counts
    point = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(starts, counts)
    first_codes = np.array(gcodes, dtype=np.int64)
    keys = _sorted_keys(list(code_of))
    rank = np.empty(len(keys), dtype=np.int64)
    rank[[code_of[k] for k in keys]] = np.arange(len(keys))
    codes = np.repeat(rank[first_codes], counts)
    skipped = np.bincount(rank[np.array(skipped_codes, dtype=np.int64)], minlength=len(keys))
    xy = np.column_stack([np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)])
    feedback.setProgress(span[1])
    return PointSet(xy, fid, feature, point, codes, keys, skipped, attributes)


# -- the working plane -------------------------------------------------------


def transform_array(transform, xy):
    """Transform an (n, 2) array with a QgsCoordinateTransform, in C++.

    The points go through one QgsLineString (transformed in one call) and come
    back through the buffer of a QPolygonF, so no Python loop runs per point.
    """
    if len(xy) == 0:
        return np.zeros((0, 2))
    line = QgsLineString(xy[:, 0].tolist(), xy[:, 1].tolist())
    line.transform(transform)
    poly = line.asQPolygonF()
    ptr = poly.data()
    ptr.setsize(16 * len(poly))  # QPointF: two doubles
    return np.frombuffer(ptr, dtype=np.float64).reshape(-1, 2).copy()


def crs_is_undefined(crs):
    """Say whether a layer's CRS is missing or only a placeholder ("Undefined SRS").

    QGIS 3.22 gives a GeoPackage layer of srs_id 0 or -1 ("Undefined
    geographic SRS", "Undefined Cartesian SRS" of the GeoPackage standard) a
    CRS that *is* valid, with an ellipsoid but no authority id: testing
    ``isValid()`` alone would measure its coordinates as lon/lat on WGS 84.
    Such a layer, like one without any CRS, is planar.
    """
    if not crs.isValid():
        return True
    if crs.authid():
        return False
    return crs.description().strip().lower().startswith("undefined")


def crs_is_lonlat(crs):
    """Say whether a CRS is a real geographic (lon/lat) one."""
    return not crs_is_undefined(crs) and crs.isGeographic()


def no_crs_warning(name="The input layer"):
    """Return the log warning for a layer without a real CRS (in QGIS's words)."""
    return tr(
        f"{name} has no coordinate reference system (Undefined SRS): its coordinates are "
        "outlined as planar, with area and perim in layer units and area_m2, perim_m left "
        "empty. If they are lon/lat or projected, set the layer's CRS (Layer Properties ▸ "
        "Source ▸ Assigned Coordinate Reference System, or the 'Assign projection' "
        "algorithm) and run again."
    )


def hemisphere_status(label):
    """Return the status of a group spread over more than a hemisphere, in QGIS's words."""
    return tr(
        f"{label} spreads over more than a hemisphere: no single conformal projection fits. "
        "Choose a 'Group field' that splits the points into regions, or run 'Reproject "
        "layer' to a projected CRS of the area first."
    )


def working_coordinates(xy, crs, context, with_beyond=False):
    """Coordinates the diagram is computed in, and the PROJ string used (or None).

    Projected layers and layers without CRS are used as they are; lon/lat
    layers go into the core's oblique stereographic projection centred on
    the points other than strays far from the rest (conformal, and
    circle-preserving, so the planar diagram is the spherical one; see the
    core's ``conformal_frame``).  With ``with_beyond``, also the (n,) bool of
    strays beyond that projection's hemisphere (or None), for the Diagram's
    ``leave_out``; without it such strays are refused as before.

    Raises
    ------
    CRSError
        When QGIS cannot build the projection or transform the points; an
        ExtentError (a CRSError) when the points spread over a hemisphere.
    """
    if not crs_is_lonlat(crs):
        return (xy, None, None) if with_beyond else (xy, None)
    proj, beyond = conformal_frame(xy[:, 0], xy[:, 1])
    if not beyond.any():
        beyond = None
    elif not with_beyond:
        conformal_proj_string(xy[:, 0], xy[:, 1])  # raises the hemisphere error
    dest = QgsCoordinateReferenceSystem.fromProj(proj)
    if not dest.isValid():  # pragma: no cover - PROJ always knows sterea
        raise CRSError(f"QGIS could not build the conformal projection {proj!r}")
    transform = QgsCoordinateTransform(crs, dest, context.transformContext())
    try:
        near = xy if beyond is None else np.where(beyond[:, None], xy[~beyond][:1], xy)
        work = transform_array(transform, near)  # (beyond: stand-ins, left out by the core)
    except QgsCsException as err:
        raise CRSError(f"could not project the points to {proj!r}: {err}") from None
    return (work, proj, beyond) if with_beyond else (work, proj)


def beyond_warning(beyond):
    """The core's sentence for strays left out beyond the hemisphere (None if there are none)."""
    if beyond is None:
        return None
    return render_template(MESSAGES["beyond_points"], count=int(beyond.sum()), total=len(beyond))


def from_working(work, crs, proj, context):
    """Working-frame coordinates back to the layer CRS (undoes :func:`working_coordinates`).

    ``proj`` is the PROJ string :func:`working_coordinates` returned (None:
    the working frame is the layer's own).
    """
    if proj is None:
        return np.asarray(work, dtype=float)
    src = QgsCoordinateReferenceSystem.fromProj(proj)
    transform = QgsCoordinateTransform(src, crs, context.transformContext())
    try:
        return transform_array(transform, np.asarray(work, dtype=float))
    except QgsCsException as err:
        raise CRSError(f"could not project the outline back from {proj!r}: {err}") from None


# -- geometry ----------------------------------------------------------------


def _ring(xy, idx):
    closed = np.append(idx, idx[:1])
    return QgsLineString(xy[closed, 0].tolist(), xy[closed, 1].tolist())


def multipolygon(rings, xy):
    """Build a MultiPolygon QgsGeometry from core rings and source coordinates.

    Parameters
    ----------
    rings : list of lists of int arrays
        ``Reconstruction.rings``: per part ``[shell, hole, ...]``, open rings
        of indices into ``xy``.
    xy : (n, 2) array
        The source coordinates of the points given to the core.

    Returns
    -------
    QgsGeometry
        An empty MultiPolygon when there are no rings.
    """
    mp = QgsMultiPolygon()
    for part in rings:
        poly = QgsPolygon()
        poly.setExteriorRing(_ring(xy, part[0]))
        for hole in part[1:]:
            poly.addInteriorRing(_ring(xy, hole))
        mp.addGeometry(poly)
    return QgsGeometry(mp)


def outline_geometry(rings, xy, lonlat):
    """Return ``(geometry, split)``: the output MultiPolygon of core rings.

    For a lon/lat layer a part crossing the antimeridian is split there and a
    part around a pole closed along it (``split`` is then True); otherwise
    the vertices are exactly the source points.
    """
    if lonlat:
        return lonlat_multipolygon(rings, xy)
    return multipolygon(rings, xy), False


_POINT_WKB = np.dtype([("order", "u1"), ("type", "<u4"), ("x", "<f8"), ("y", "<f8")])
# A MultiPolygon of one triangle: the diagram sink is MultiPolygon because a
# lon/lat triangle across the antimeridian is split in two.
_TRIANGLE_WKB = np.dtype(
    [("order", "u1"), ("type", "<u4"), ("parts", "<u4"), ("porder", "u1"), ("ptype", "<u4"),
     ("rings", "<u4"), ("n", "<u4"), ("xy", "<f8", (8,))]
)  # fmt: skip


def points_wkb(xy):
    """Return little-endian WKB Points for an (n, 2) array, as one buffer of fixed-size records."""
    rec = np.zeros(len(xy), dtype=_POINT_WKB)
    rec["order"], rec["type"] = 1, 1
    rec["x"], rec["y"] = xy[:, 0], xy[:, 1]
    return rec.tobytes(), _POINT_WKB.itemsize


def triangles_wkb(xy, triangles):
    """Return little-endian WKB MultiPolygons of (m, 3) index triangles into ``xy``, fixed-size."""
    rec = np.zeros(len(triangles), dtype=_TRIANGLE_WKB)
    rec["order"], rec["type"], rec["parts"] = 1, 6, 1
    rec["porder"], rec["ptype"], rec["rings"], rec["n"] = 1, 3, 1, 4
    closed = np.column_stack([triangles, triangles[:, :1]])
    rec["xy"] = xy[closed].reshape(len(triangles), 8)
    return rec.tobytes(), _TRIANGLE_WKB.itemsize


def geometries_from_wkb(buffer, size):
    """Yield a QgsGeometry per fixed-size WKB record of ``buffer``."""
    for start in range(0, len(buffer), size):
        geom = QgsGeometry()
        geom.fromWkb(buffer[start : start + size])
        yield geom


class Measurer:
    """Area and perimeter of output geometries.

    Geodesic (QgsDistanceArea on the ellipsoid of the processing context, or
    of the layer's CRS) for a layer with a CRS; planar, in layer units, for a
    layer without one (image-like dot patterns).

    Attributes
    ----------
    planar : bool
        True without a real CRS (:func:`crs_is_undefined`): ``area_m2`` and
        ``perim_m`` are null and planar
        ``area`` and ``perim`` (layer units) are added, as in the schema.
    ellipsoid : str or None
        The ellipsoid measured on.
    """

    def __init__(self, crs, context):
        self.planar = crs_is_undefined(crs)
        self.ellipsoid = None
        if self.planar:
            return
        self.da = QgsDistanceArea()
        self.da.setSourceCrs(crs, context.transformContext())
        for ellipsoid in (context.ellipsoid(), crs.ellipsoidAcronym(), "EPSG:7030"):
            if ellipsoid and ellipsoid.upper() != "NONE" and self.da.setEllipsoid(ellipsoid):
                if self.da.willUseEllipsoid():
                    self.ellipsoid = ellipsoid
                    break

    def measure(self, geometry, rings, xy, split=False):
        """Return the schema's measures of one output geometry as a dict.

        Parameters
        ----------
        geometry : QgsGeometry
            The output MultiPolygon.
        rings : list
            The core rings it was built from (indices into ``xy``).
        xy : (n, 2) array
            Source coordinates.
        split : bool
            The lon/lat geometry was split at the antimeridian or closed along
            a pole: its perimeter is that of the rings, not of the cut pieces.
        """
        if self.planar:
            area, perim = planar_measures(rings, xy)
            return {"area_m2": None, "perim_m": None, "area": area, "perim": perim}
        area = self.da.convertAreaMeasurement(
            self.da.measureArea(geometry), QgsUnitTypes.AreaSquareMeters
        )
        if split:
            perim = sum(
                self.da.measureLine([QgsPointXY(*map(float, xy[i])) for i in np.append(r, r[0])])
                for part in rings for r in part
            )  # fmt: skip
        else:
            perim = self.da.measurePerimeter(geometry)
        perim = self.da.convertLengthMeasurement(perim, QgsUnitTypes.DistanceMeters)
        return {"area_m2": area, "perim_m": perim}

    @staticmethod
    def empty(planar):
        """Return the measures of an empty outline: null, as in the schema."""
        out = {"area_m2": None, "perim_m": None}
        if planar:
            out.update(area=None, perim=None)
        return out


def range_measures(xy, crs, context, aoo_cell, aoo_grid):
    """``{eoo_km2, aoo_km2}`` of one group's points (IUCN Red List criterion B).

    The core's rules (:func:`soid_geo_core.ranges.eoo_aoo`: hull on the
    sphere, grid origin, EOO raised to the AOO) with QGIS's geodesy: the
    points into WGS 84 and the grid's World Cylindrical Equal Area
    (ESRI:54034) by QgsCoordinateTransform, the hull's area by QgsDistanceArea
    on the WGS 84 ellipsoid (GeographicLib's geodesic polygon area, the
    number pyproj's ``Geod`` gives the accessor).  Null without a CRS.

    Points spread over more than a hemisphere have no convex hull: their EOO
    is null (the AOO is still counted), as in the accessor's rows.
    """
    if crs_is_undefined(crs) or len(xy) == 0:
        return {"eoo_km2": None, "aoo_km2": None}
    tc = context.transformContext()
    wgs = QgsCoordinateReferenceSystem("EPSG:4326")
    cea = QgsCoordinateReferenceSystem(AOO_CRS)
    ll = transform_array(QgsCoordinateTransform(crs, wgs, tc), np.asarray(xy, dtype=float))
    to_cea = QgsCoordinateTransform(wgs, cea, tc)
    da = QgsDistanceArea()
    da.setSourceCrs(wgs, tc)
    da.setEllipsoid("EPSG:7030")  # WGS 84

    def to_grid(lon, lat):
        g = transform_array(to_cea, np.column_stack([lon, lat]))
        return g[:, 0], g[:, 1]

    def area(lon, lat):
        ring = [QgsPointXY(float(a), float(b)) for a, b in zip(lon, lat)]  # hull vertices only
        return da.measureArea(QgsGeometry.fromPolygonXY([ring]))

    eoo, aoo, _ = eoo_aoo(ll, to_grid, area, aoo_cell=aoo_cell, aoo_grid=aoo_grid, wide="nan")
    return {"eoo_km2": None if eoo != eoo else eoo, "aoo_km2": aoo}  # NaN: null


# -- fields ------------------------------------------------------------------


_QVARIANT = {"float64": QVariant.Double, "int64": QVariant.LongLong}


def schema_fields(columns, keys):
    """Return QgsFields for schema columns ``[(name, dtype)]``; keys (dtype None) from ``keys``.

    Examples
    --------
    >>> from soid_qgis.soid_geo_core import schema  # doctest: +SKIP
    >>> schema_fields(schema.outline_columns(), QgsFields()).names()[:2]  # doctest: +SKIP
    ['mu', 'n_points']
    """
    out = QgsFields()
    for name, dtype in columns:
        if dtype is None:
            out.append(QgsField(keys.field(name)))
        elif dtype == "object":
            out.append(string_field(name, 12 if name == "kind" else STATUS_LEN))
        else:
            out.append(QgsField(name, _QVARIANT[dtype]))
    return out


def key_fields(source, group_field):
    """Return the QgsFields holding the group key (empty without a group field).

    Raises
    ------
    QgsProcessingException
        When ``group_field`` is not a field of the source.
    """
    out = QgsFields()
    if group_field:
        idx = source.fields().lookupField(group_field)
        if idx < 0:
            raise QgsProcessingException(
                tr(f"GROUP_FIELD {group_field!r} is not a field of the input layer")
            )
        out.append(QgsField(source.fields().at(idx)))
    return out


def group_label(key, group_field):
    """Return how a group is named in log messages."""
    return f"{group_field}={key!r}" if group_field else "all points"


def group_error_status(err, label="the layer"):
    """Return the status text of a group the core could not outline, in QGIS's words."""
    text = hemisphere_status(label) if isinstance(err, ExtentError) else str(err)
    return schema.status_empty(text)[:STATUS_LEN]


def string_field(name, length=STATUS_LEN):
    """Return a QgsField of type string."""
    return QgsField(name, QVariant.String, "String", length)


# -- provenance --------------------------------------------------------------


def write_provenance(dest, prov, context, feedback, name="OUTPUT"):
    """Put provenance into an output layer's metadata, where the format allows.

    Parameters
    ----------
    dest : str
        Destination id or path of the output.
    prov : dict
        :func:`schema.provenance` of the run.
    context : QgsProcessingContext
    feedback : QgsProcessingFeedback
    name : str
        Output name, for messages.

    The items of :func:`schema.metadata_items` go into the abstract (one
    ``key: value`` line each) and the keywords of vocabulary ``soid_geo``.
    A temporary layer carries them into the project; a GeoPackage stores
    them in its metadata tables, other files in a ``.qmd`` next to them.
    """
    items = schema.metadata_items(prov)
    layer = QgsProcessingUtils.mapLayerFromString(dest, context)
    if layer is None:
        return False
    md = layer.metadata()
    md.setTitle(md.title() or f"soid_geo {prov.get('function', '')}".strip())
    md.setAbstract("\n".join(f"{k}: {v}" for k, v in items.items()))
    md.addKeywords("soid_geo", [f"{k}={v}" for k, v in items.items()])
    layer.setMetadata(md)
    if layer.providerType() != "ogr":
        return True
    registry = QgsProviderRegistry.instance()
    uri = layer.source()
    if not registry.decodeUri("ogr", uri).get("layerName"):
        # a GeoPackage opened by path: its metadata is saved per layer
        subs = registry.querySublayers(uri)
        if len(subs) == 1:
            uri = subs[0].uri()
    ok, error = registry.saveLayerMetadata("ogr", uri, md)
    if not ok:
        message, ok = layer.saveDefaultMetadata()
        error = error or message
    if not ok:
        feedback.pushWarning(tr(f"{name}: provenance not saved in the file's metadata: {error}"))
    return ok


# -- the algorithm base ------------------------------------------------------


class SoidAlgorithm(QgsProcessingAlgorithm):
    """Base of the soid algorithms: shared parameters, errors never as tracebacks."""

    INPUT = "INPUT"
    GROUP_FIELD = "GROUP_FIELD"
    SNAP = "SNAP"
    OUTLIER_FACTOR = "OUTLIER_FACTOR"

    ICON = "soid.svg"
    HELP = ""  # the algorithm's help: HTML paragraphs
    HELP_ANCHOR = ""  # its section of docs/qgis.md

    def tr(self, text):
        """Translate ``text``."""
        return tr(text)

    def createInstance(self):
        """Return a new instance, as Processing runs a copy of each algorithm."""
        return type(self)()

    def shortHelpString(self):
        """Return the help of the dialog's side panel: what it does, then every parameter.

        HTML paragraphs without hard line breaks; the parameters are listed
        with their labels and help as the dialog shows them.
        """
        def esc(text):
            return html.escape(text, quote=False)

        items = "".join(f"<li><b>{esc(p.description())}</b>: {esc(p.help())}</li>"
                        for p in self.parameterDefinitions())  # fmt: skip
        title = self.tr("Parameters")
        return flowed_html(self.tr(self.HELP)) + f"\n<h3>{title}</h3>\n<ul>{items}</ul>"

    def helpUrl(self):  # noqa: N802 - QGIS's name
        """Return the URL of this algorithm's section of the docs (the dialog's Help button)."""
        return help_url(self.HELP_ANCHOR)

    def icon(self):
        """Return the algorithm icon."""
        return icon(self.ICON)

    def svgIconPath(self):
        """Return the path of the algorithm icon."""
        return icon_path(self.ICON)

    def group(self):
        """Return the toolbox group."""
        return self.tr("Point outlines")

    def groupId(self):
        """Return the toolbox group id."""
        return "outlines"

    # -- declaring parameters: one shape for every parameter -----------------
    def add(self, param, help_text, advanced=False):
        """Add ``param`` with its (translated) help, under *Advanced* if ``advanced``.

        Returns the parameter, for the few that need more setting up.
        """
        param.setHelp(self.tr(help_text))
        if advanced:
            param.setFlags(param.flags() | QgsProcessingParameterDefinition.FlagAdvanced)
        self.addParameter(param)
        return param

    def add_flag(self, name, label, help_text, default=False, advanced=False):
        """Add a checkbox parameter."""
        return self.add(QgsProcessingParameterBoolean(name, self.tr(label), defaultValue=default),
                        help_text, advanced)

    def add_number(self, name, label, help_text, integer=False, advanced=False, **limits):
        """Add a number parameter; ``limits``: defaultValue, minValue, maxValue, optional."""
        kind = (QgsProcessingParameterNumber.Integer if integer
                else QgsProcessingParameterNumber.Double)
        return self.add(QgsProcessingParameterNumber(name, self.tr(label), kind, **limits),
                        help_text, advanced)

    # -- parameters shared by both algorithms --------------------------------
    def add_input_parameters(self):
        """Add INPUT and GROUP_FIELD."""
        self.add(QgsProcessingParameterFeatureSource(
            self.INPUT, self.tr("Input point layer"), [QgsProcessing.TypeVectorPoint]),
            "Points sampling the region(s) to outline (multipoints are exploded). "
            "With 'Selected features only', only the selection is used.")
        self.add(QgsProcessingParameterField(
            self.GROUP_FIELD, self.tr("Group field (one outline per value)"),
            parentLayerParameterName=self.INPUT, optional=True),
            "Points with the same value are outlined together; NULL is a group.")

    def add_diagram_parameters(self):
        """Add the advanced SNAP and OUTLIER_FACTOR parameters of the core's Diagram."""
        self.add_number(
            self.SNAP, "Snap distance (points closer are merged)",
            "Points closer than this are merged into one (exact duplicates always are): "
            "near-duplicates otherwise stay uncovered up to a huge mu. In layer units, "
            "or metres for a lon/lat layer.",
            advanced=True, defaultValue=0.0, minValue=0.0)
        self.add_number(
            self.OUTLIER_FACTOR, "Outlier factor for automatic mu (0: keep every point)",
            "With automatic mu, a point whose nearest-neighbour distance exceeds this many "
            "times the median of its Delaunay neighbours' is an outlier: left out and "
            "reported, so one stray point cannot inflate mu. 0 keeps every point.",
            advanced=True, defaultValue=DEFAULT_OUTLIER_FACTOR, minValue=0.0)

    def diagram_options(self, parameters, context):
        """Return the keyword options of the core's Diagram from the parameters."""
        factor = self.parameterAsDouble(parameters, self.OUTLIER_FACTOR, context)
        return {
            "snap": self.parameterAsDouble(parameters, self.SNAP, context),
            "outlier_factor": None if factor == 0 else factor,
        }

    def optional_double(self, parameters, name, context):
        """Return an optional number parameter, or None when it is not set."""
        value = parameters.get(name)
        if value is None or (isinstance(value, str) and not value.strip()):
            return None
        return self.parameterAsDouble(parameters, name, context)

    #: The parameter holding each core option.
    PARAMETER_OF = {"mu": "MU", "snap": SNAP, "outlier_factor": OUTLIER_FACTOR,
                    "min_hole": "MIN_HOLE", "min_part": "MIN_PART"}  # fmt: skip

    def refusal(self, option, value):
        """Return the message refusing ``value`` for a core option, naming the dialog's label."""
        definition = self.parameterDefinition(self.PARAMETER_OF[option])
        label = definition.description() if definition is not None else option
        shown = value if isinstance(value, str) else f"{value:g}"
        return self.tr(f"'{label}' is {shown}: it must be {word('r', option, 'qgis')}")

    def validate_options(self, diagram_options, **reconstruct_options):
        """Check the core options on a tiny triangle, before a long read.

        The core stays the one place that knows the valid ranges (each option
        is tried alone, so the refused one is known); the message names the
        dialog's label, as :meth:`refusal` words it.

        Raises
        ------
        QgsProcessingException
            For the first option the core refuses.
        """
        tiny = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        for name, value in diagram_options.items():
            try:
                Diagram(tiny, **{name: value})
            except SoidError:
                raise QgsProcessingException(self.refusal(name, value)) from None
        diagram = Diagram(tiny)
        for name, value in reconstruct_options.items():
            # grow / smooth / ranges (soid:outline's block) are checked where they are
            # read and applied after reconstruct
            if value is None or (name == "mu" and value == "auto") or name in getattr(
                    self, "CARTO", ()):
                continue
            try:
                diagram.reconstruct(**{name: value})
            except SoidError:
                raise QgsProcessingException(self.refusal(name, value)) from None

    def option_values(self, parameters, context):
        """Return ``(diagram options, reconstruct options)`` read from the parameters."""
        return self.diagram_options(parameters, context), {}

    def checkParameterValues(self, parameters, context):  # noqa: N802 - QGIS's name
        """Refuse bad values before the run, in the dialog's words (the dialog shows this)."""
        ok, message = super().checkParameterValues(parameters, context)
        if not ok:
            return ok, message
        try:
            dopts, recon = self.option_values(parameters, context)
            self.validate_options(dopts, **recon)
        except QgsProcessingException as err:
            return False, err.args[0] if err.args else str(err)
        return True, ""

    # -- errors --------------------------------------------------------------
    def processAlgorithm(self, parameters, context, feedback):
        """Run :meth:`process`, turning every error into a QgsProcessingException.

        The exception raised here carries the message only, and this frame
        drops its references first.  An error's traceback holds the frames
        of :meth:`process`, with the run's feature source and context, Qt
        objects owned by Python; an exception escaping into QGIS's C++ is
        never released, so whatever it holds lives until the interpreter
        ends, when sip deletes it after QGIS has gone: a crash at exit
        (``tests/qgis/test_exit.py``).
        """
        # Every message of the run in QGIS words: parameter labels, menus.
        with speaking("qgis"):
            outcome = self._guarded(parameters, context, feedback)
        if isinstance(outcome, dict):
            return outcome
        parameters = context = feedback = None  # noqa: F841 - nothing for the traceback to keep
        raise QgsProcessingException(outcome)

    def _guarded(self, parameters, context, feedback):
        """Return the results of :meth:`process`, or the message of its error (a str)."""
        try:
            return self.process(parameters, context, feedback)
        except QgsProcessingException as err:
            return err.args[0] if err.args else str(err)
        except SoidError as err:
            return str(err)
        except Exception as err:  # a bug: say so and where, without a traceback
            frame = traceback.extract_tb(err.__traceback__)[-1]
            where = f"{os.path.basename(frame.filename)}:{frame.lineno} in {frame.name}"
            return self.tr(
                f"soid failed unexpectedly ({type(err).__name__}: {err}, at {where}). "
                "Please report it with this message and the soid version."
            )

    def postProcessAlgorithm(self, context, feedback):
        """Write provenance (version, parameters, auto-mu rule) into the outputs' metadata."""
        prov = getattr(self, "_provenance", None)
        if prov is not None:
            for name, dest in getattr(self, "_destinations", {}).items():
                write_provenance(dest, prov, context, feedback, name)
        return {}

    def new_files(self, parameters, context, names):
        """Return the destination files of sinks ``names`` that do not exist yet.

        Called before the sinks are made: a cancelled run removes exactly
        these (never a file that was there before, such as a GeoPackage that
        holds other layers).
        """
        out = []
        for name in names:
            if self.parameterDefinition(name) is None or parameters.get(name) is None:
                continue
            dest = self.parameterAsOutputLayer(parameters, name, context) or ""
            path = dest.split("|")[0]
            if path and "TEMPORARY_OUTPUT" not in path and ":" not in path.split("/")[0] \
                    and not os.path.exists(path):
                out.append(path)
        return out

    def discard_outputs(self, context, feedback, sinks, new_files, reason=None):
        """Leave nothing of a cancelled (or stopped) run: no layer to load, no file it created.

        ``sinks`` (a dict holding the sink objects) is emptied first, so the
        files are closed before they are removed.  Returns the empty results.
        """
        sinks.clear()
        self._destinations = {}
        self._provenance = None
        context.setLayersToLoadOnCompletion({})
        import gc

        gc.collect()  # the sinks' writers close their files
        for path in new_files:
            base, ext = os.path.splitext(path)
            sidecars = (".shx", ".dbf", ".prj", ".cpg", ".qmd", ".qix") if ext == ".shp" else ()
            for candidate in [path, base + ".qmd", path + "-wal", path + "-shm"] + [
                    base + e for e in sidecars]:  # fmt: skip
                if os.path.exists(candidate):
                    os.remove(candidate)
        feedback.pushWarning(f"{reason or self.tr('Cancelled')}: " + self.tr("no output written"))
        return {}

    def process(self, parameters, context, feedback):  # pragma: no cover - abstract
        """Do the work; subclasses implement it."""
        raise NotImplementedError

    @staticmethod
    def group_errors():
        """Return the errors that empty one group instead of stopping the run."""
        return (InvalidPointsError, CRSError, QgsCsException)
