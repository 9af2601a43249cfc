"""``soid:outline``: the region a point layer samples, as MultiPolygons with holes."""

import numpy as np
from qgis.core import (
    QgsFeature,
    QgsFeatureSink,
    QgsField,
    QgsFields,
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterNumber,
    QgsProcessingUtils,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QVariant

from .common import (
    Measurer,
    SoidAlgorithm,
    check_point_source,
    geometries_from_wkb,
    group_error_status,
    group_label,
    key_fields,
    multipolygon,
    points_wkb,
    read_points,
    string_field,
    triangles_wkb,
    working_coordinates,
)
from .soid_geo_core import Diagram
from .soid_geo_core.tuning import AUTO_MIN_HOLE, AUTO_MIN_PART

FAST = QgsFeatureSink.FastInsert

HELP = """
<p>Outlines the region(s) a point layer samples with the <b>sphere-of-influence
diagram</b> (de Figueiredo and Paiva): the Delaunay triangulation of the points,
keeping a triangle when each of its edges is shorter than <i>mu</i> times the sum
of its end points' nearest-neighbour distances. The kept triangles form the
region: several parts and holes, every vertex an input point.</p>
<p><b>mu</b> is scale-free: 1 is the paper's starting point and useful values stay
near 1. Raise it to close false holes and gaps, lower it to open true ones.
<b>Automatic mu</b> takes the smallest mu &ge; 1 at which every point is covered
with no free edge and no non-manifold vertex, closes holes smaller than
8 r&sup2; (r: nearest-neighbour distance on the hole's ring) and leaves out
isolated outliers.</p>
<p>Lon/lat layers are worked in an oblique stereographic projection centred on the
points (conformal, so mu keeps its meaning); the output keeps the layer's CRS and
its vertices are the input coordinates, never reprojected. Areas and perimeters
are geodesic (<code>area_m2</code>, <code>perim_m</code>, on the ellipsoid); a layer
without CRS gets planar <code>area</code> and <code>perim</code> in its units.</p>
<p>One feature per group (or one for the whole layer): <code>n_points</code>,
<code>mu</code>, <code>n_parts</code>, <code>n_holes</code>, area, perimeter,
<code>n_free</code> (free edges), <code>n_nonman</code> (non-manifold points),
<code>n_uncov</code> (points outside the region) and <code>status</code>: "ok",
or why the group has an empty geometry (fewer than 3 distinct points, all on a
line, no triangle kept at this mu...). A bad group never stops the run.</p>
<p>Optional outputs: the points with their part id (<code>part</code>, -1 when
outside), the Delaunay triangles with their threshold (<code>face_mu</code>: the
triangle is kept for every mu &ge; it) and whether they build the outline, and the
irregularities as points (<code>kind</code>: uncovered, nonmanifold, free_edge at
the edge's midpoint, outlier, dropped).</p>
"""


class OutlineAlgorithm(SoidAlgorithm):
    """Processing algorithm ``soid:outline``."""

    MU = "MU"
    AUTO_MU = "AUTO_MU"
    MIN_HOLE = "MIN_HOLE"
    MIN_PART = "MIN_PART"
    OUTPUT = "OUTPUT"
    OUTPUT_LABELS = "OUTPUT_LABELS"
    OUTPUT_DIAGRAM = "OUTPUT_DIAGRAM"
    OUTPUT_IRREGULARITIES = "OUTPUT_IRREGULARITIES"
    MU_USED = "MU_USED"
    N_PARTS = "N_PARTS"
    N_HOLES = "N_HOLES"

    ICON = "outline.svg"

    def name(self):
        """Return the algorithm name (id ``soid:outline``)."""
        return "outline"

    def displayName(self):
        """Return the name shown in the toolbox."""
        return self.tr("Outline points (SOID)")

    def tags(self):
        """Return search tags."""
        return self.tr(
            "concave,hull,outline,region,footprint,alpha,shape,delaunay,boundary,polygon,holes"
        ).split(",")

    def shortDescription(self):
        """Return the one-line description."""
        return self.tr(
            "Region(s) sampled by points, with holes, from the sphere-of-influence diagram."
        )

    def shortHelpString(self):
        """Return the help shown next to the dialog."""
        return self.tr(HELP)

    def initAlgorithm(self, config=None):
        """Declare parameters and outputs."""
        self.add_input_parameters()
        p = QgsProcessingParameterNumber(
            self.MU, self.tr("mu"), QgsProcessingParameterNumber.Double,
            defaultValue=1.0, minValue=0.0,
        )  # fmt: skip
        p.setHelp(
            self.tr(
                "Scale of the spheres of influence (> 0, scale-free). 1 is the starting "
                "point; raise it to close gaps and false holes. Ignored with automatic mu."
            )
        )
        self.addParameter(p)
        p = QgsProcessingParameterBoolean(
            self.AUTO_MU, self.tr("Choose mu automatically"), defaultValue=False
        )
        p.setHelp(
            self.tr(
                "Smallest mu >= 1 with every point covered, no free edge and no non-manifold "
                "point; small holes are closed and outliers left out. Per group."
            )
        )
        self.addParameter(p)
        for name, text, what, auto in (
            (self.MIN_HOLE, "Close holes smaller than (x r^2)", "holes", AUTO_MIN_HOLE),
            (self.MIN_PART, "Drop parts smaller than (x r^2)", "parts", AUTO_MIN_PART),
        ):
            p = QgsProcessingParameterNumber(
                name, self.tr(text), QgsProcessingParameterNumber.Double,
                optional=True, minValue=0.0,
            )  # fmt: skip
            p.setHelp(
                self.tr(
                    f"Filter {what} whose area is below this many r^2, r the mean "
                    "nearest-neighbour distance on the ring (scale-free). Empty: off with a "
                    f"fixed mu, {auto:g} with automatic mu."
                )
            )
            self.addParameter(p)
        self.add_diagram_parameters()
        self.addParameter(
            QgsProcessingParameterFeatureSink(
                self.OUTPUT, self.tr("Outline"), QgsProcessing.TypeVectorPolygon
            )
        )
        for name, text, kind in (
            (self.OUTPUT_LABELS, "Points with part id", QgsProcessing.TypeVectorPoint),
            (self.OUTPUT_DIAGRAM, "Delaunay triangles with mu", QgsProcessing.TypeVectorPolygon),
            (self.OUTPUT_IRREGULARITIES, "Irregularities", QgsProcessing.TypeVectorPoint),
        ):
            p = QgsProcessingParameterFeatureSink(
                name, self.tr(text), kind, optional=True, createByDefault=False
            )
            self.addParameter(p)
        self.addOutput(QgsProcessingOutputNumber(self.MU_USED, self.tr("mu used (largest)")))
        self.addOutput(QgsProcessingOutputNumber(self.N_PARTS, self.tr("Number of parts")))
        self.addOutput(QgsProcessingOutputNumber(self.N_HOLES, self.tr("Number of holes")))

    # -- running ---------------------------------------------------------------
    def process(self, parameters, context, feedback):
        """Outline each group and write the sinks."""
        self._parameters = parameters
        source = self.parameterAsSource(parameters, self.INPUT, context)
        if source is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.INPUT))
        check_point_source(source)
        group_field = self.parameterAsString(parameters, self.GROUP_FIELD, context) or None
        auto = self.parameterAsBoolean(parameters, self.AUTO_MU, context)
        recon = {
            "mu": "auto" if auto else self.parameterAsDouble(parameters, self.MU, context),
            "min_hole": self.optional_double(parameters, self.MIN_HOLE, context),
            "min_part": self.optional_double(parameters, self.MIN_PART, context),
        }
        dopts = self.diagram_options(parameters, context)
        self.validate_options(dopts, **recon)

        crs = source.sourceCrs()
        measurer = Measurer(crs, context)
        keys = key_fields(source, group_field)
        sinks = self._sinks(parameters, context, source, keys, measurer, crs)
        data = read_points(
            source, group_field, feedback, keep_attributes=self.OUTPUT_LABELS in sinks,
            span=(0.0, 20.0),
        )  # fmt: skip
        if data is None:
            return {}
        if data.n_skipped:
            feedback.pushWarning(
                self.tr(f"{data.n_skipped} feature(s) without geometry were left out")
            )
        if crs.isValid() and crs.isGeographic():
            feedback.pushInfo(
                self.tr("lon/lat layer: each group is worked in a stereographic projection "
                        "centred on it; the output keeps the input coordinates")
            )  # fmt: skip
        if measurer.ellipsoid:
            feedback.pushInfo(self.tr(f"areas and perimeters on ellipsoid {measurer.ellipsoid}"))

        mus, n_parts, n_holes = [], 0, 0
        done, total = 0, len(data.xy)
        for key, idx in data.groups():
            if feedback.isCanceled():
                break
            mu_used, parts, holes = self._group(
                key, idx, data, group_field, crs, context, feedback, dopts, recon, measurer,
                sinks, len(keys) > 0,
            )  # fmt: skip
            if mu_used is not None:
                mus.append(mu_used)
            n_parts += parts
            n_holes += holes
            done += len(idx)
            feedback.setProgress(20.0 + 80.0 * done / total)
        results = {name: dest for name, (_, dest) in sinks.items()}
        results[self.MU_USED] = max(mus) if mus else None
        results[self.N_PARTS] = n_parts
        results[self.N_HOLES] = n_holes
        return results

    def _sinks(self, parameters, context, source, keys, measurer, crs):
        area_name, perim_name = measurer.field_names
        fields = QgsFields(keys)
        for name, kind in (
            ("n_points", QVariant.Int), ("mu", QVariant.Double), ("n_parts", QVariant.Int),
            ("n_holes", QVariant.Int), (area_name, QVariant.Double),
            (perim_name, QVariant.Double), ("n_free", QVariant.Int),
            ("n_nonman", QVariant.Int), ("n_uncov", QVariant.Int),
        ):  # fmt: skip
            fields.append(QgsField(name, kind))
        fields.append(string_field("status"))
        sink, dest = self.parameterAsSink(
            parameters, self.OUTPUT, context, fields, QgsWkbTypes.MultiPolygon, crs
        )
        if sink is None:
            raise QgsProcessingException(self.invalidSinkError(parameters, self.OUTPUT))
        sinks = {self.OUTPUT: (sink, dest)}

        part_field = QgsFields()
        part_field.append(QgsField("part", QVariant.Int))
        tri = QgsFields(keys)
        tri.append(QgsField("face_mu", QVariant.Double))
        tri.append(QgsField("kept", QVariant.Int))
        irr = QgsFields(keys)
        irr.append(string_field("kind", 12))
        irr.append(QgsField("src_fid", QVariant.LongLong))
        irr.append(QgsField("src_fid2", QVariant.LongLong))
        for name, flds, wkb in (
            (self.OUTPUT_LABELS, QgsProcessingUtils.combineFields(source.fields(), part_field),
             QgsWkbTypes.Point),
            (self.OUTPUT_DIAGRAM, tri, QgsWkbTypes.Polygon),
            (self.OUTPUT_IRREGULARITIES, irr, QgsWkbTypes.Point),
        ):  # fmt: skip
            sink, dest = self.parameterAsSink(parameters, name, context, flds, wkb, crs)
            if sink is not None:
                sinks[name] = (sink, dest)
        return sinks

    def _group(self, key, idx, data, group_field, crs, context, feedback, dopts, recon,
               measurer, sinks, has_key):  # fmt: skip
        """Outline one group and write its features; return (mu used, parts, holes)."""
        label = group_label(key, group_field)
        xy = data.xy[idx]
        prefix = [key] if has_key else []
        try:
            work, _ = working_coordinates(xy, crs, context)
            diagram = Diagram(work, **dopts)
            result = diagram.reconstruct(**recon)
        except self.group_errors() as err:
            status = group_error_status(err)
            feedback.pushWarning(self.tr(f"{label}: empty outline: {status}"))
            mu = None if recon["mu"] == "auto" else recon["mu"]
            attrs = prefix + [len(idx), mu, 0, 0, 0.0, 0.0, 0, 0, len(idx), status]
            self._add(sinks, self.OUTPUT, [(multipolygon([], xy), attrs)])
            if self.OUTPUT_LABELS in sinks:
                self._write_labels(sinks, data, idx, np.full(len(idx), -1))
            return None, 0, 0

        geom = multipolygon(result.rings, xy)
        if crs.isValid() and crs.isGeographic() and result.rings and not geom.isGeosValid():
            # Edges drawn straight in lon/lat are not straight in the plane the
            # diagram was valid in: a sliver can cross.  Repair, and say so.
            geom = geom.makeValid()
            feedback.pushWarning(self.tr(f"{label}: outline repaired in lon/lat (makeValid)"))
        area, perim = measurer.measure(geom, result.rings, xy)
        irr = result.irregularities
        status = "ok" if result.n_parts else self._empty_reason(diagram, result)
        attrs = prefix + [
            len(idx), float(result.mu), result.n_parts, result.n_holes, area, perim,
            int(irr["n_free"]), int(irr["n_nonman"]), int(irr["n_uncov"]), status,
        ]  # fmt: skip
        self._add(sinks, self.OUTPUT, [(geom, attrs)])
        feedback.pushInfo(
            self.tr(
                f"{label}: {len(idx)} points, mu={result.mu:.6g}: {result.n_parts} part(s), "
                f"{result.n_holes} hole(s), {irr['n_free']} free edge(s), "
                f"{irr['n_nonman']} non-manifold, {irr['n_uncov']} uncovered"
            )
        )
        if self.OUTPUT_LABELS in sinks:
            self._write_labels(sinks, data, idx, result.labels)
        if self.OUTPUT_DIAGRAM in sinks:
            self._write_diagram(sinks, xy, diagram, result, prefix)
        if self.OUTPUT_IRREGULARITIES in sinks:
            self._write_irregularities(sinks, xy, data.fid[idx], irr, prefix)
        return float(result.mu), result.n_parts, result.n_holes

    @staticmethod
    def _empty_reason(diagram, result):
        lowest = float(diagram.face_mu.min()) if len(diagram.face_mu) else float("inf")
        if lowest > result.mu:
            return (
                f"empty: no triangle is kept at mu={result.mu:.6g} (the smallest threshold "
                f"is {lowest:.6g}); raise MU or choose mu automatically"
            )
        return "empty: every part is smaller than MIN_PART"

    def _add(self, sinks, name, rows):
        sink = sinks[name][0]
        feats = []
        for geom, attrs in rows:
            feat = QgsFeature()
            feat.setGeometry(geom)
            feat.setAttributes(attrs)
            feats.append(feat)
        if not sink.addFeatures(feats, FAST):
            raise QgsProcessingException(self.writeFeatureError(sink, self._parameters, name))

    def _write_labels(self, sinks, data, idx, labels):
        buf, size = points_wkb(data.xy[idx])
        feat_of = data.feature[idx]
        rows = (
            (geom, data.attributes[f] + [int(lab)])
            for geom, f, lab in zip(geometries_from_wkb(buf, size), feat_of, labels)
        )
        self._add(sinks, self.OUTPUT_LABELS, rows)

    def _write_diagram(self, sinks, xy, diagram, result, prefix):
        tri = diagram.triangles
        face_mu = diagram.face_mu.astype(float)
        kept_tri = result.kept_triangles
        # Kept faces by value (sorted corners): with outliers left out, auto mu
        # keeps faces of the inliers' own triangulation, not all in ``tri``.
        both = np.sort(np.vstack([tri, kept_tri]), axis=1)
        _, inverse = np.unique(both, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        kept = np.isin(inverse[: len(tri)], inverse[len(tri) :])
        extra = ~np.isin(inverse[len(tri) :], inverse[: len(tri)])
        all_tri = np.vstack([tri, kept_tri[extra]])
        mus = list(face_mu) + [None] * int(extra.sum())
        flags = np.concatenate([kept, np.ones(int(extra.sum()), dtype=bool)]).astype(int)
        buf, size = triangles_wkb(xy, all_tri)
        rows = (
            (geom, prefix + [m if m is None else float(m), int(k)])
            for geom, m, k in zip(geometries_from_wkb(buf, size), mus, flags)
        )
        self._add(sinks, self.OUTPUT_DIAGRAM, rows)

    def _write_irregularities(self, sinks, xy, fid, irr, prefix):
        kinds, pts, fid1, fid2 = [], [], [], []
        for kind, key in (
            ("uncovered", "uncovered_points"), ("nonmanifold", "nonmanifold_vertices"),
            ("outlier", "outliers"), ("dropped", "dropped_points"),
        ):  # fmt: skip
            where = np.asarray(irr.get(key, []), dtype=np.int64)
            kinds += [kind] * len(where)
            pts.append(xy[where])
            fid1.append(fid[where])
            fid2.append(np.full(len(where), -1))
        edges = np.asarray(irr["free_edges"], dtype=np.int64).reshape(-1, 2)
        kinds += ["free_edge"] * len(edges)
        pts.append(xy[edges].mean(axis=1))
        fid1.append(fid[edges[:, 0]])
        fid2.append(fid[edges[:, 1]])
        buf, size = points_wkb(np.vstack(pts))
        rows = (
            (geom, prefix + [kind, int(a), None if b < 0 else int(b)])
            for geom, kind, a, b in zip(
                geometries_from_wkb(buf, size), kinds, np.concatenate(fid1), np.concatenate(fid2)
            )
        )
        self._add(sinks, self.OUTPUT_IRREGULARITIES, rows)


