"""``soid:outline``: the region a point layer samples, as MultiPolygons with holes."""

import itertools

import numpy as np
from qgis.core import (
    QgsFeature,
    QgsFeatureSink,
    QgsField,
    QgsFields,
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingUtils,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QVariant

from ..common import (
    STATUS_LEN,
    Measurer,
    SoidAlgorithm,
    beyond_warning,
    check_point_source,
    crs_is_lonlat,
    crs_is_undefined,
    from_working,
    geometries_from_wkb,
    group_error_status,
    group_label,
    key_fields,
    multipolygon,
    no_crs_warning,
    outline_geometry,
    plugin_version,
    points_wkb,
    range_measures,
    read_points,
    schema_fields,
    triangles_wkb,
    working_coordinates,
)
from ..lonlat import lonlat_multipolygon, midpoints
from ..soid_geo_core import Diagram, schema
from ..soid_geo_core.cartography import DEFAULT_SMOOTH
from ..soid_geo_core.errors import InvalidParameterError
from ..soid_geo_core.messages import MESSAGES, render_template
from ..soid_geo_core.ranges import AOO_GRIDS, DEFAULT_AOO_CELL, range_records, validate_cell
from ..soid_geo_core.tuning import AUTO_MIN_HOLE, AUTO_MIN_PART

FAST = QgsFeatureSink.FastInsert
MU_MIN = 1e-6  # the dialog's minimum: mu must be above 0 (its box shows 6 decimals)
CHUNK = 10_000  # features per addFeatures call

HELP = """
<p>Outlines the region(s) a point layer samples with the <b>sphere-of-influence
diagram</b> (de Figueiredo and Paiva): the Delaunay triangulation of the points,
keeping a triangle when each of its edges is shorter than <i>mu</i> times the sum
of its end points' nearest-neighbour distances. The kept triangles form the
region: several parts and holes, every vertex an input point.</p>
<p><b>mu</b> is scale-free: 1 is the paper's starting point and useful values stay
near 1. Raise it to close false holes and gaps, lower it to open true ones.
<b>Automatic mu</b> (on by default) keeps the paper's choice on evenly spaced
samples (the smallest mu &ge; 1 with every point covered, no free edge and no
non-manifold vertex, where that comes early); on clustered, duplicated or noisy
points it works on a 5th-neighbour scale, leaves gross outliers out (also records
on other continents of a lon/lat layer), steps mu up while the area still grows,
keeps a part only with 10 points or more, cuts two parts apart that mu joins across
a long gap by a few long faces and closes holes smaller than
8 r&sup2;. The columns <code>mu_rule</code> (which rule decided),
<code>covered</code>, <code>n_outliers</code>, <code>n_bridges</code> (bridges cut) and
<code>status</code> say what was chosen and whether the region is sound.</p>
<p>Lon/lat layers are worked in an oblique stereographic projection centred on the
points (conformal, so mu keeps its meaning); the output keeps the layer's CRS and
its vertices are the input coordinates, never reprojected. Areas and perimeters
are geodesic (<code>area_m2</code>, <code>perim_m</code>, on the ellipsoid); a layer
without CRS gets planar <code>area</code> and <code>perim</code> in its units.</p>
<p>One feature per group (or one for the whole layer), the columns soid_geo's
accessor and command line write too: the group field, <code>mu</code>,
<code>n_points</code>, <code>n_skipped</code> (features without geometry),
<code>n_parts</code>, <code>n_holes</code>, <code>area_m2</code>,
<code>perim_m</code> (and <code>area</code>, <code>perim</code> without CRS),
<code>n_free</code> (free edges), <code>n_nonman</code> (non-manifold points),
<code>n_uncov</code> (points outside the region) and <code>status</code>: "ok",
or "empty: " and why the group has an empty geometry (fewer than 3 distinct
points, all on a line, no triangle kept at this mu...). A bad group does not stop
the run, unless <b>Stop on a group that fails</b> (advanced) is ticked: then nothing
is written. A lon/lat part crossing the antimeridian is split there; one around a
pole is closed along it.</p>
<p><b>Cartographic outline and range measures</b>: <i>Grow</i> pushes the outline
out by the offset that makes its area unbiased (or by <i>a distance</i>, or by
<i>local spacings</i>), never merging parts or closing holes; <i>Smooth</i> gives a
smooth boundary with at most half the vertices (<i>width</i> in local spacings).
<i>Add EOO and AOO</i> adds <code>eoo_km2</code> (extent of occurrence: geodesic area
of the points' convex hull) and <code>aoo_km2</code> (area of occupancy: occupied
cells of an equal-area grid, <i>AOO grid cell size</i>, 2 km by default), as
IUCN Red List criterion B reports them.</p>
<p>Optional outputs: the points with their part id (<code>part_id</code>, -1 when
outside), the kept Delaunay triangles (<code>part_id</code>, and <code>face_mu</code>:
the triangle is kept for every mu &ge; it), and the irregularities as points
(<code>kind</code>: free_edge at the edge's midpoint, nonmanifold, uncovered,
outlier; <code>row</code>: the input feature id, a free edge's first end;
<code>point</code>: its number in a multipoint). The version and parameters are
written into the outputs' metadata.</p>
"""


class OutlineAlgorithm(SoidAlgorithm):
    """Processing algorithm ``soid:outline``."""

    MU = "MU"
    AUTO_MU = "AUTO_MU"
    MIN_HOLE = "MIN_HOLE"
    MIN_PART = "MIN_PART"
    # Cartographic outline and range measures (#18), one block of their own.
    GROW = "GROW"
    GROW_DISTANCE = "GROW_DISTANCE"
    GROW_SPACINGS = "GROW_SPACINGS"
    SMOOTH = "SMOOTH"
    SMOOTH_WIDTH = "SMOOTH_WIDTH"
    RANGES = "RANGES"
    AOO_CELL = "AOO_CELL"
    AOO_GRID = "AOO_GRID"
    #: The core's option names of this block (taken out of the reconstruction's).
    CARTO = ("grow", "smooth", "ranges", "aoo_cell", "aoo_grid")
    STOP_ON_GROUP_ERROR = "STOP_ON_GROUP_ERROR"
    OUTPUT = "OUTPUT"
    OUTPUT_LABELS = "OUTPUT_LABELS"
    OUTPUT_DIAGRAM = "OUTPUT_DIAGRAM"
    OUTPUT_IRREGULARITIES = "OUTPUT_IRREGULARITIES"
    MU_USED = "MU_USED"
    N_PARTS = "N_PARTS"
    N_HOLES = "N_HOLES"

    HELP = HELP
    HELP_ANCHOR = "#outline-points-soidoutline"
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

    def initAlgorithm(self, config=None):
        """Declare parameters and outputs."""
        self.add_input_parameters()
        self.add_number(
            self.MU, "mu",
            "Scale of the spheres of influence (> 0, scale-free). 1 is the starting "
            "point; raise it to close gaps and false holes. Ignored with automatic mu.",
            defaultValue=1.0, minValue=MU_MIN)
        self.add_flag(
            self.AUTO_MU, "Choose mu automatically",
            "Per group: the paper's first regular mu on evenly spaced points; on "
            "clustered or noisy points mu on a 5th-neighbour scale where the area stops "
            "growing, gross outliers and parts under 10 points left out, holes under "
            "8 r^2 closed. mu_rule and status in the output say what was chosen.",
            default=True)
        for name, text, what, auto in (
            (self.MIN_HOLE, "Close holes smaller than (x r^2)", "holes", AUTO_MIN_HOLE),
            (self.MIN_PART, "Drop parts smaller than (x r^2)", "parts", AUTO_MIN_PART),
        ):
            self.add_number(
                name, text,
                f"Filter {what} whose area is below this many r^2, r the mean "
                "nearest-neighbour distance on the ring (scale-free). Empty: off with a "
                f"fixed mu, {auto:g} with automatic mu.",
                optional=True, minValue=0.0)
        self._add_carto_parameters()
        self.add_diagram_parameters()
        # A failing group (too few points, over a hemisphere...) is an empty row with its
        # reason by default, as in Python and the CLI; this makes it fatal (CLI -strict).
        self.add_flag(
            self.STOP_ON_GROUP_ERROR, "Stop on a group that fails",
            "Off: a group that cannot be outlined gives an empty feature whose status says "
            "why, and the other groups are outlined. On: the run stops at the first such "
            "group and writes nothing.",
            advanced=True)
        self.add(QgsProcessingParameterFeatureSink(
            self.OUTPUT, self.tr("Outline"), QgsProcessing.TypeVectorPolygon),
            "One MultiPolygon per group, with the columns described above.")
        for name, text, kind, help_text in (
            (self.OUTPUT_LABELS, "Points with part id", QgsProcessing.TypeVectorPoint,
             "Optional: the input points (multipoints exploded) with their attributes and "
             "part_id, -1 outside any part."),
            (self.OUTPUT_DIAGRAM, "Delaunay triangles with mu", QgsProcessing.TypeVectorPolygon,
             "Optional: the kept triangles with part_id and face_mu (kept for every mu >= it)."),
            (self.OUTPUT_IRREGULARITIES, "Irregularities", QgsProcessing.TypeVectorPoint,
             "Optional: free edges (at their midpoint), non-manifold, uncovered and outlier "
             "points, with kind, row (the input feature id) and point."),
        ):  # fmt: skip
            self.add(QgsProcessingParameterFeatureSink(
                name, self.tr(text), kind, optional=True, createByDefault=False), help_text)
        self.addOutput(QgsProcessingOutputNumber(self.MU_USED, self.tr("mu used (largest)")))
        self.addOutput(QgsProcessingOutputNumber(self.N_PARTS, self.tr("Number of parts")))
        self.addOutput(QgsProcessingOutputNumber(self.N_HOLES, self.tr("Number of holes")))

    def _add_carto_parameters(self):
        """The block of #18: grow, smooth (with their amounts), EOO and AOO."""
        self.add_flag(
            self.GROW, "Grow the outline so its area is unbiased",
            "The exact outline runs through the outermost points, inside the true "
            "boundary. Push it outward by the local offset that makes the area unbiased "
            "(about half a Delaunay triangle per boundary point), capped at 0.45 of the gap "
            "to any other boundary: parts never merge, holes never close.")
        self.add_number(
            self.GROW_DISTANCE, "Grow by a distance (working-frame units)",
            "Optional: grow by this distance instead of the unbiased offset (metres for a "
            "lon/lat layer, whose working frame is a stereographic projection in metres; "
            "layer units otherwise). Setting it grows the outline. Still capped by the gaps.",
            optional=True, minValue=0.0)
        self.add_number(
            self.GROW_SPACINGS, "Grow by local spacings",
            "Optional: grow by this many local spacings (sqrt of twice the mean area of the "
            "Delaunay triangles at each boundary point; scale-free). Setting it grows the "
            "outline. Not together with a distance.",
            optional=True, minValue=0.0)
        self.add_flag(
            self.SMOOTH, "Smooth the outline",
            "A smooth boundary (Gaussian along the rings, one local spacing wide) with at most "
            "half the vertices; every part and hole kept, every covered point still "
            "covered. Combines with growing.")
        self.add_number(
            self.SMOOTH_WIDTH, "Smoothing width (local spacings)",
            f"Optional: width of the Gaussian in local spacings (above 0; empty: "
            f"{DEFAULT_SMOOTH:g}). Setting it smooths the outline.",
            optional=True, minValue=0.0)
        self.add_flag(
            self.RANGES, "Add EOO and AOO (IUCN Red List criterion B)",
            "Adds eoo_km2 (extent of occurrence: geodesic area of the points' convex hull on "
            "the sphere, raised to the AOO if smaller) and aoo_km2 (area of occupancy: "
            "occupied cells of an equal-area grid, ESRI:54034, times the cell area) of each "
            "group's points. Null for a layer without CRS.")
        self.add_number(
            self.AOO_CELL, "AOO grid cell size (metres)",
            "Side of the AOO grid's cells in metres (above 0; IUCN: 2000).",
            defaultValue=DEFAULT_AOO_CELL, minValue=0.0)
        self.add(QgsProcessingParameterEnum(
            self.AOO_GRID, self.tr("AOO grid position"),
            options=[self.tr("Fixed origin (0, 0 of ESRI:54034)"),
                     self.tr("Minimum over 16 grids shifted by a quarter cell")],
            defaultValue=0),
            "The cell count depends on where the grid lies: a fixed origin is reproducible "
            "across assessments; the minimum over shifted grids is what the IUCN guidelines "
            "suggest to reduce that dependence.")

    def _carto_values(self, parameters, context):
        """The core's grow / smooth / range options from the block's parameters."""
        dist = self.optional_double(parameters, self.GROW_DISTANCE, context)
        spacings = self.optional_double(parameters, self.GROW_SPACINGS, context)
        if dist is not None and spacings is not None:
            raise QgsProcessingException(self.tr(
                f"'{self._label(self.GROW_DISTANCE)}' and '{self._label(self.GROW_SPACINGS)}' "
                "exclude each other: give one"))
        if dist is not None:
            grow = dist
        elif spacings is not None:
            grow = f"{spacings!r}x"
        else:
            grow = self.parameterAsBoolean(parameters, self.GROW, context) or None
        width = self.optional_double(parameters, self.SMOOTH_WIDTH, context)
        if width is not None and not width > 0:
            raise QgsProcessingException(self.tr(
                f"'{self._label(self.SMOOTH_WIDTH)}' is {width:g}: it must be above 0, "
                "or empty"))
        smooth = width if width is not None else (
            self.parameterAsBoolean(parameters, self.SMOOTH, context) or None)
        cell = self.parameterAsDouble(parameters, self.AOO_CELL, context)
        try:
            cell = validate_cell(cell)
        except InvalidParameterError:
            raise QgsProcessingException(self.tr(
                f"'{self._label(self.AOO_CELL)}' is {cell:g}: it must be above 0")) from None
        return {"grow": grow, "smooth": smooth,
                "ranges": self.parameterAsBoolean(parameters, self.RANGES, context),
                "aoo_cell": cell,
                "aoo_grid": AOO_GRIDS[self.parameterAsEnum(parameters, self.AOO_GRID, context)]}

    def _label(self, name):
        return self.parameterDefinition(name).description()

    # -- running ---------------------------------------------------------------
    def process(self, parameters, context, feedback):
        """Outline each group and write the sinks."""
        self._parameters = parameters
        source = self.parameterAsSource(parameters, self.INPUT, context)
        if source is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.INPUT))
        check_point_source(source)
        group_field = self.parameterAsString(parameters, self.GROUP_FIELD, context) or None
        dopts, recon = self.option_values(parameters, context)
        self.validate_options(dopts, **recon)

        crs = source.sourceCrs()
        lonlat = crs_is_lonlat(crs)
        measurer = Measurer(crs, context)
        if measurer.planar:
            feedback.pushWarning(no_crs_warning())
        keys = key_fields(source, group_field)
        new_files = self.new_files(parameters, context, (
            self.OUTPUT, self.OUTPUT_LABELS, self.OUTPUT_DIAGRAM, self.OUTPUT_IRREGULARITIES))
        sinks = self._sinks(parameters, context, source, keys, group_field, measurer, crs)
        data = read_points(
            source, group_field, feedback, keep_attributes=self.OUTPUT_LABELS in sinks,
            span=(0.0, 20.0),
        )  # fmt: skip
        if data is None:
            return self.discard_outputs(context, feedback, sinks, new_files)
        if data.n_skipped:
            feedback.pushWarning(
                self.tr(f"{data.n_skipped} feature(s) without geometry were left out")
            )
        if lonlat:
            feedback.pushInfo(
                self.tr("lon/lat layer: each group is worked in a stereographic projection "
                        "centred on it; the output keeps the input coordinates")
            )  # fmt: skip
        if measurer.ellipsoid:
            feedback.pushInfo(self.tr(f"areas and perimeters on ellipsoid {measurer.ellipsoid}"))

        run = _Run(self, data, group_field, crs, lonlat, context, feedback, dopts, recon,
                   measurer, sinks)  # fmt: skip
        stop = self.parameterAsBoolean(parameters, self.STOP_ON_GROUP_ERROR, context)
        done, total = 0, max(len(data.xy), 1)
        for key, idx, skipped in data.groups():
            if feedback.isCanceled():
                break
            failed = run.group(key, idx, int(skipped))
            if failed and stop:  # nothing half-written: the outputs go, the reason stays
                run.sinks = None
                self.discard_outputs(context, feedback, sinks, new_files,
                                     reason=self.tr("Stopped on a group that fails"))
                raise QgsProcessingException(failed)
            done += len(idx)
            feedback.setProgress(20.0 + 80.0 * done / total)
        if feedback.isCanceled():  # a cancelled run leaves no output, not a partial one
            run.sinks = None
            return self.discard_outputs(context, feedback, sinks, new_files)
        if run.failed:  # one summary, in the words of the other shells' warning
            feedback.pushWarning(render_template(
                MESSAGES["bad_group"], "qgis", count=len(run.failed), total=run.n_rows,
                first=run.failed[0]))
        self._provenance = run.provenance(parameters, source)
        results = {name: dest for name, (_, dest) in sinks.items()}
        results[self.MU_USED] = max(run.mus) if run.mus else None
        results[self.N_PARTS] = run.n_parts
        results[self.N_HOLES] = run.n_holes
        return results

    def option_values(self, parameters, context):
        """Return ``(diagram options, reconstruct options)`` read from the parameters."""
        auto = self.parameterAsBoolean(parameters, self.AUTO_MU, context)
        recon = {
            "mu": "auto" if auto else self.parameterAsDouble(parameters, self.MU, context),
            "min_hole": self.optional_double(parameters, self.MIN_HOLE, context),
            "min_part": self.optional_double(parameters, self.MIN_PART, context),
        }
        # Cartographic options ride along; group() takes them out again.
        recon.update(self._carto_values(parameters, context))
        return self.diagram_options(parameters, context), recon

    def _sinks(self, parameters, context, source, keys, group_field, measurer, crs):
        by = [group_field] if group_field else None
        ranges = self.parameterAsBoolean(parameters, self.RANGES, context)
        fields = schema_fields(schema.outline_columns(by, planar=measurer.planar, ranges=ranges),
                               keys)
        sink, dest = self.parameterAsSink(
            parameters, self.OUTPUT, context, fields, QgsWkbTypes.MultiPolygon, crs
        )
        if sink is None:
            raise QgsProcessingException(self.invalidSinkError(parameters, self.OUTPUT))
        sinks = {self.OUTPUT: (sink, dest)}
        part_field = QgsFields()
        part_field.append(QgsField(schema.PART_ID, QVariant.LongLong))
        irr = schema.irregularity_columns(by)
        irr = [(n, "int64") if n == "row" else (n, t) for n, t in irr]  # row: the feature id
        for name, flds, wkb in (
            (self.OUTPUT_LABELS, QgsProcessingUtils.combineFields(source.fields(), part_field),
             QgsWkbTypes.Point),
            (self.OUTPUT_DIAGRAM, schema_fields(schema.diagram_columns(by), keys),
             QgsWkbTypes.MultiPolygon),
            (self.OUTPUT_IRREGULARITIES, schema_fields(irr, keys), QgsWkbTypes.Point),
        ):  # fmt: skip
            sink, dest = self.parameterAsSink(parameters, name, context, flds, wkb, crs)
            if sink is not None:
                sinks[name] = (sink, dest)
        return sinks


class _Run:
    """State of one run of soid:outline: writes each group's features."""

    def __init__(self, alg, data, group_field, crs, lonlat, context, feedback, dopts, recon,
                 measurer, sinks):  # fmt: skip
        self.alg, self.data, self.group_field = alg, data, group_field
        self.crs, self.lonlat, self.context, self.feedback = crs, lonlat, context, feedback
        self.dopts, self.recon, self.measurer, self.sinks = dopts, recon, measurer, sinks
        self.mus, self.n_parts, self.n_holes = [], 0, 0
        self.working, self.notes = {}, []
        self.failed, self.n_rows = [], 0  # groups that could not be outlined, "label: status"
        alg._destinations = {name: dest for name, (_, dest) in sinks.items()}

    def provenance(self, parameters, source):
        params = {k: self.recon[k] for k in ("mu", "min_hole", "min_part")}
        params.update({k: self.recon[k] for k in ("grow", "smooth") if self.recon[k]})
        if self.recon["ranges"]:
            params.update({k: self.recon[k] for k in ("ranges", "aoo_cell", "aoo_grid")})
        params.update(self.dopts, by=self.group_field)
        if self.data.n_skipped:
            self.notes.append(f"{self.data.n_skipped} feature(s) without geometry left out")
        return schema.provenance(
            "outline", params, version=plugin_version(),
            source_crs=self.crs.authid() or self.crs.toWkt() or None,
            working_crs=self.working, notes=self.notes,
        )  # fmt: skip

    def group(self, key, idx, skipped):
        """Outline one group and write its features.

        Returns ``"<group>: <status>"`` when the group could not be outlined
        (its feature is empty, its status says why), else None.
        """
        self.n_rows += 1
        alg, data, recon = self.alg, self.data, self.recon
        label = group_label(key, self.group_field)
        xy = data.xy[idx]
        prefix = [key] if self.group_field else []
        try:
            work, proj, beyond = working_coordinates(xy, self.crs, self.context, True)
            self.working[label] = proj or ("planar (no CRS)" if crs_is_undefined(self.crs)
                                           else self.crs.authid() or "layer CRS")
            diagram = Diagram(work, leave_out=beyond, **self.dopts)
            if beyond is not None:
                self.feedback.pushWarning(alg.tr(f"{label}: {beyond_warning(beyond)}"))
            carto = {k: recon[k] for k in ("grow", "smooth") if recon.get(k) is not None}
            result = diagram.reconstruct(
                **{k: v for k, v in recon.items() if k not in alg.CARTO})
            ranges = {}
            if recon["ranges"]:  # of the records the outline keeps, as the accessor
                ranges = range_measures(xy[range_records(len(xy), result)], self.crs,
                                        self.context, recon["aoo_cell"], recon["aoo_grid"])
            rings, rxy = result.rings, xy
            if result.n_parts and carto:
                # Grown / smoothed in the working plane, back to the layer's CRS.
                c = result.cartographic(**carto)
                rings, rxy = c.rings, from_working(c.coords, self.crs, proj, self.context)
            if result.n_parts:
                # the core's rings are valid in its plane; in lon/lat they are checked
                geom, split = outline_geometry(rings, rxy, self.lonlat)
        except alg.group_errors() as err:
            status = group_error_status(err, label)
            self.feedback.pushWarning(alg.tr(f"{label}: {status}"))
            self.notes.append(f"{label}: {status}")
            self.failed.append(f"{label}: {status}")
            mu = None if recon["mu"] == "auto" else recon["mu"]
            ranges = {"eoo_km2": None, "aoo_km2": None}
            if recon["ranges"]:  # the records have a range even where no outline
                try:
                    ranges = range_measures(xy, self.crs, self.context, recon["aoo_cell"],
                                            recon["aoo_grid"])
                except alg.group_errors():
                    pass
            self._outline_row(prefix, mu, len(idx), skipped, 0, 0, multipolygon([], xy),
                              Measurer.empty(self.measurer.planar), {}, status,
                              ranges)  # fmt: skip
            if alg.OUTPUT_LABELS in self.sinks:
                self._write_labels(idx, np.full(len(idx), -1))
            return self.failed[-1]

        irr = result.irregularities
        if result.n_parts:
            measures = self.measurer.measure(geom, rings, rxy, split)
            status = result.status  # "ok", or why the automatic choice degenerated
            for warning in result.warnings:
                self.feedback.pushWarning(alg.tr(f"{label}: {warning}"))
        else:
            geom, measures = multipolygon([], xy), Measurer.empty(self.measurer.planar)
            status = schema.status_empty(
                f"no face kept at mu={result.mu:.4g} (every point is covered from "
                f"mu={diagram.critical_mu:.4g})"
            )[:STATUS_LEN]
            self.feedback.pushWarning(alg.tr(f"{label}: {status}"))
        irr = dict(irr, mu_rule=result.mu_rule, covered=result.covered,
                   n_outliers=result.n_outliers, n_bridges=result.n_bridges)
        self._outline_row(prefix, float(result.mu), len(idx), skipped, result.n_parts,
                          result.n_holes, geom, measures, irr, status, ranges)  # fmt: skip
        self.mus.append(float(result.mu))
        self.n_parts += result.n_parts
        self.n_holes += result.n_holes
        self.feedback.pushInfo(
            alg.tr(
                f"{label}: {len(idx)} points, mu={result.mu:.6g}: {result.n_parts} part(s), "
                f"{result.n_holes} hole(s), {irr['n_free']} free edge(s), "
                f"{irr['n_nonman']} non-manifold, {irr['n_uncov']} uncovered"
            )
        )
        if alg.OUTPUT_LABELS in self.sinks:
            self._write_labels(idx, result.labels)
        if alg.OUTPUT_DIAGRAM in self.sinks:
            self._write_diagram(xy, diagram, result, prefix)
        if alg.OUTPUT_IRREGULARITIES in self.sinks:
            self._write_irregularities(idx, xy, result, prefix)

    def _outline_row(self, prefix, mu, n_points, skipped, n_parts, n_holes, geom, measures,
                     irr, status, ranges):  # fmt: skip
        values = dict(measures, mu=mu, n_points=n_points, n_skipped=skipped, n_parts=n_parts,
                      n_holes=n_holes, status=status, **ranges)  # fmt: skip
        for name in ("n_free", "n_nonman", "n_uncov", "n_outliers", "n_bridges"):
            values[name] = int(irr.get(name, 0))
        values["covered"] = float(irr.get("covered", 0.0))
        values["mu_rule"] = irr.get("mu_rule", "given" if mu is not None else "auto")
        by = [self.group_field] if self.group_field else None
        names = [n for n, _ in schema.outline_columns(by, planar=self.measurer.planar,
                                                      ranges=self.recon["ranges"])]
        attrs = prefix + [values[n] for n in names[len(prefix):]]
        self._add(self.alg.OUTPUT, [(geom, attrs)])

    def _add(self, name, rows):
        """Write ``(geometry, attributes)`` rows, in chunks (bounded memory, cancellable)."""
        sink = self.sinks[name][0]
        rows = iter(rows)
        while not self.feedback.isCanceled():
            feats = []
            for geom, attrs in itertools.islice(rows, CHUNK):
                feat = QgsFeature()
                feat.setGeometry(geom)
                feat.setAttributes(attrs)
                feats.append(feat)
            if not feats:
                break
            if not sink.addFeatures(feats, FAST):
                raise QgsProcessingException(
                    self.alg.writeFeatureError(sink, self.alg._parameters, name)
                )

    def _write_labels(self, idx, labels):
        data = self.data
        buf, size = points_wkb(data.xy[idx])
        rows = (
            (geom, data.attributes[f] + [int(lab)])
            for geom, f, lab in zip(geometries_from_wkb(buf, size), data.feature[idx], labels)
        )
        self._add(self.alg.OUTPUT_LABELS, rows)

    def _write_diagram(self, xy, diagram, result, prefix):
        tri = result.kept_triangles
        if not len(tri):
            return
        part = result.labels[tri].max(axis=1)
        face_mu = kept_face_mu(tri, diagram.triangles, diagram.face_mu)
        buf, size = triangles_wkb(xy, tri)
        geoms = list(geometries_from_wkb(buf, size))
        if self.lonlat:
            lon = xy[tri][:, :, 0]
            for i in np.flatnonzero(np.abs(lon - np.roll(lon, 1, axis=1)).max(axis=1) > 180.0):
                geoms[i] = lonlat_multipolygon([[tri[i]]], xy)[0]
        rows = (
            (geom, prefix + [float(result.mu), int(p), None if np.isnan(m) else float(m)])
            for geom, p, m in zip(geoms, part, face_mu)
        )
        self._add(self.alg.OUTPUT_DIAGRAM, rows)

    def _write_irregularities(self, idx, xy, result, prefix):
        irr = result.irregularities
        edges = np.asarray(irr["free_edges"], dtype=np.int64).reshape(-1, 2)
        if self.lonlat:
            mids = midpoints(xy[edges[:, 0]], xy[edges[:, 1]])
        else:
            mids = (xy[edges[:, 0]] + xy[edges[:, 1]]) / 2.0
        kinds, first, pts = ["free_edge"] * len(edges), [edges[:, 0]], [mids]
        for kind, key in (("nonmanifold", "nonmanifold_vertices"),
                          ("uncovered", "uncovered_points"), ("outlier", "outliers")):  # fmt: skip
            where = np.asarray(irr.get(key, []), dtype=np.int64)
            kinds += [kind] * len(where)
            first.append(where)
            pts.append(xy[where])
        first = idx[np.concatenate(first)]
        buf, size = points_wkb(np.vstack(pts))
        rows = (
            (geom, prefix + [float(result.mu), kind, int(row), int(pt)])
            for geom, kind, row, pt in zip(geometries_from_wkb(buf, size), kinds,
                                           self.data.fid[first], self.data.point[first])
        )  # fmt: skip
        self._add(self.alg.OUTPUT_IRREGULARITIES, rows)


def kept_face_mu(tri, all_tri, all_mu):
    """Return the threshold of each kept triangle, matched by its corners (NaN if absent).

    With outliers left out, automatic mu keeps faces of the inliers' own
    triangulation, which the full one may not have.

    Examples
    --------
    >>> import numpy as np
    >>> kept_face_mu(np.array([[2, 0, 1], [0, 1, 3]]), np.array([[0, 1, 2]]), np.array([0.7]))
    array([0.7, nan])
    """
    def keys(t):
        t = np.ascontiguousarray(np.sort(np.asarray(t, dtype=np.int64).reshape(-1, 3), axis=1))
        return t.view(np.dtype((np.void, 24))).ravel()

    ka, kt = keys(all_tri), keys(tri)
    if not len(ka):
        return np.full(len(kt), np.nan)
    order = np.argsort(ka)
    pos = np.minimum(np.searchsorted(ka[order], kt), len(ka) - 1)
    hit = ka[order][pos] == kt
    return np.where(hit, np.asarray(all_mu, dtype=float)[order][pos], np.nan)
