"""``soid:spectrum``: how parts, holes and irregularities change along mu."""

import numpy as np
from qgis.core import (
    QgsFeature,
    QgsFeatureSink,
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFeatureSink,
    QgsWkbTypes,
)

from ..common import (
    SoidAlgorithm,
    beyond_warning,
    check_point_source,
    crs_is_undefined,
    group_label,
    hemisphere_status,
    key_fields,
    plugin_version,
    read_points,
    schema_fields,
    working_coordinates,
)
from ..soid_geo_core import Diagram, schema
from ..soid_geo_core.errors import ExtentError

COUNTS = ("n_parts", "n_holes", "n_free", "n_nonman", "n_uncov")
DEFAULT_STEPS = 40  # as Diagram.profile's default

HELP = """
<p>Tabulates the <b>mu-spectrum</b> of the sphere-of-influence diagram: for a
range of mu, the number of parts (<code>n_parts</code>) and holes
(<code>n_holes</code>) and the irregularities (<code>n_free</code> free edges,
<code>n_nonman</code> non-manifold points, <code>n_uncov</code> points outside the
region), one row per group and mu, computed from one triangulation per group:
every mu is a threshold query. The columns are those of soid_geo's accessor and
command line.</p>
<p>Each row also carries the group's <b>critical</b> mu (<code>crit_mu</code>: the
smallest mu at which every point is on a kept triangle), its <b>automatic</b> mu
(<code>auto_mu</code>: what "Outline points" uses with automatic mu;
<code>auto_rule</code> says which criterion chose it and <code>auto_scale</code>
its scale: <code>nn</code> is this table's mu axis, <code>knn</code> the
k-th-neighbour scale of irregular layers) and the <b>paper's</b> mu
(<code>paper_mu</code>: the smallest mu &ge; 1 with no irregularity, outliers left
out). The critical and the paper's mu are also rows of the table.
Plot <code>n_holes</code> against <code>mu</code> to see where false holes
close and true ones stay: plateaus are stable choices.</p>
<p>Default: 40 values spread geometrically from half the smaller to twice the
larger of the critical and the automatic mu. Groups with too few or collinear
points have no spectrum: they are left out, with a warning.</p>
"""


class SpectrumAlgorithm(SoidAlgorithm):
    """Processing algorithm ``soid:spectrum``."""

    MU_MIN = "MU_MIN"
    MU_MAX = "MU_MAX"
    STEPS = "STEPS"
    OUTPUT = "OUTPUT"
    CRITICAL_MU = "CRITICAL_MU"
    AUTO_MU = "AUTO_MU"
    PAPER_MU = "PAPER_MU"
    N_ROWS = "N_ROWS"

    HELP = HELP
    HELP_ANCHOR = "#mu-spectrum-soidspectrum"
    ICON = "spectrum.svg"

    def name(self):
        """Return the algorithm name (id ``soid:spectrum``)."""
        return "spectrum"

    def displayName(self):
        """Return the name shown in the toolbox."""
        return self.tr("mu spectrum (SOID)")

    def tags(self):
        """Return search tags."""
        return self.tr("mu,spectrum,profile,critical,holes,parts,concave,hull,outline").split(",")

    def shortDescription(self):
        """Return the one-line description."""
        return self.tr("Parts, holes and irregularities along mu, with the critical and auto mu.")

    def initAlgorithm(self, config=None):
        """Declare parameters and outputs."""
        self.add_input_parameters()
        for name, text in (
            (self.MU_MIN, "Smallest mu (empty: half the critical or auto mu)"),
            (self.MU_MAX, "Largest mu (empty: twice the critical or auto mu)"),
        ):
            self.add_number(
                name, text, "Range of the table (> 0); the critical and auto mu are always in.",
                optional=True, minValue=1e-6)
        self.add_number(
            self.STEPS, "Number of mu values", "mu values spread geometrically over the range.",
            integer=True, defaultValue=DEFAULT_STEPS, minValue=2, maxValue=100000)
        self.add_diagram_parameters()
        self.add(QgsProcessingParameterFeatureSink(
            self.OUTPUT, self.tr("mu spectrum"), QgsProcessing.TypeVector),
            "The table: one row per group and mu, with the columns above.")
        for name, text in (
            (self.CRITICAL_MU, "Critical mu (largest)"), (self.AUTO_MU, "Automatic mu (largest)"),
            (self.PAPER_MU, "Paper's mu, first regular (largest)"),
            (self.N_ROWS, "Number of rows"),
        ):  # fmt: skip
            self.addOutput(QgsProcessingOutputNumber(name, self.tr(text)))

    def process(self, parameters, context, feedback):
        """Tabulate the spectrum of each group."""
        source = self.parameterAsSource(parameters, self.INPUT, context)
        if source is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.INPUT))
        check_point_source(source)
        group_field = self.parameterAsString(parameters, self.GROUP_FIELD, context) or None
        lo, hi = self.mu_bounds(parameters, context)
        steps = self.parameterAsInt(parameters, self.STEPS, context)
        dopts, _ = self.option_values(parameters, context)
        self.validate_options(dopts)

        crs = source.sourceCrs()
        by = [group_field] if group_field else None
        fields = schema_fields(schema.spectrum_columns(by), key_fields(source, group_field))
        new_files = self.new_files(parameters, context, (self.OUTPUT,))
        sink, dest = self.parameterAsSink(
            parameters, self.OUTPUT, context, fields, QgsWkbTypes.NoGeometry
        )
        if sink is None:
            raise QgsProcessingException(self.invalidSinkError(parameters, self.OUTPUT))
        self._destinations = {self.OUTPUT: dest}
        sinks = {self.OUTPUT: sink}
        del sink  # held by ``sinks`` only, so a cancelled run can close and remove it
        data = read_points(source, group_field, feedback, span=(0.0, 20.0))
        if data is None:
            return self.discard_outputs(context, feedback, sinks, new_files)
        crit_all, auto_all, paper_all, n_rows, notes, working = [], [], [], 0, [], {}
        done, total = 0, max(len(data.xy), 1)
        has_key = bool(group_field)
        custom = lo is not None or hi is not None or steps != DEFAULT_STEPS
        for key, idx, _ in data.groups():
            if feedback.isCanceled():
                break
            prefix = [key] if has_key else []
            label = group_label(key, group_field)
            try:
                work, proj, beyond = working_coordinates(data.xy[idx], crs, context, True)
                working[label] = proj or ("planar (no CRS)" if crs_is_undefined(crs)
                                          else crs.authid() or "layer CRS")  # fmt: skip
                diagram = Diagram(work, leave_out=beyond, **dopts)
                if beyond is not None:
                    feedback.pushWarning(self.tr(f"{label}: {beyond_warning(beyond)}"))
                marks = diagram.marks()
                crit, auto, paper = marks["crit_mu"], marks["auto_mu"], marks["paper_mu"]
                prof = diagram.profile(self._mus(crit, paper, lo, hi, steps) if custom else None)
            except self.group_errors() as err:
                reason = hemisphere_status(label) if isinstance(err, ExtentError) else str(err)
                feedback.pushWarning(self.tr(f"{label}: no spectrum, left out: {reason}"))
                notes.append(f"group {label}: no diagram ({reason})")
                done += len(idx)
                feedback.setProgress(20.0 + 80.0 * done / total)
                continue
            crit_all.append(crit)
            auto_all.append(auto)
            paper_all.append(paper)
            rows = [
                prefix + [float(prof["mu"][i])] + [int(prof[k][i]) for k in COUNTS]
                + [float(crit), float(auto), marks["auto_rule"], marks["auto_scale"], float(paper)]
                for i in range(len(prof["mu"]))
            ]  # fmt: skip
            feedback.pushInfo(
                self.tr(f"{label}: critical mu {crit:.6g}, auto mu {auto:.6g} "
                        f"({marks['auto_rule']}, scale {marks['auto_scale']}), "
                        f"paper's mu {paper:.6g}, {len(rows)} rows")
            )
            feats = []
            for attrs in rows:
                feat = QgsFeature(fields)
                feat.setAttributes(attrs)
                feats.append(feat)
            if not sinks[self.OUTPUT].addFeatures(feats, QgsFeatureSink.FastInsert):
                raise QgsProcessingException(
                    self.writeFeatureError(sinks[self.OUTPUT], parameters, self.OUTPUT))
            n_rows += len(rows)
            done += len(idx)
            feedback.setProgress(20.0 + 80.0 * done / total)
        if feedback.isCanceled():  # a cancelled run leaves no output, not a partial one
            return self.discard_outputs(context, feedback, sinks, new_files)
        params = {"mus": {"mu_min": lo, "mu_max": hi, "steps": steps} if custom else None,
                  "by": group_field}  # fmt: skip
        params.update(dopts)
        self._provenance = schema.provenance(
            "spectrum", params, version=plugin_version(),
            source_crs=crs.authid() or crs.toWkt() or None, working_crs=working, notes=notes,
        )  # fmt: skip
        return {
            self.OUTPUT: dest,
            self.CRITICAL_MU: max(crit_all) if crit_all else None,
            self.AUTO_MU: max(auto_all) if auto_all else None,
            self.PAPER_MU: max(paper_all) if paper_all else None,
            self.N_ROWS: n_rows,
        }

    def mu_bounds(self, parameters, context):
        """Return ``(MU_MIN, MU_MAX)`` (None when empty), refused in the dialog's words."""
        lo = self.optional_double(parameters, self.MU_MIN, context)
        hi = self.optional_double(parameters, self.MU_MAX, context)
        labels = {n: self.parameterDefinition(n).description() for n in (self.MU_MIN, self.MU_MAX)}
        for name, value in ((self.MU_MIN, lo), (self.MU_MAX, hi)):
            if value is not None and not value > 0:
                raise QgsProcessingException(
                    self.tr(f"'{labels[name]}' is {value:g}: it must be above 0, or empty")
                )
        if lo is not None and hi is not None and not lo < hi:
            raise QgsProcessingException(self.tr(
                f"'{labels[self.MU_MIN]}' ({lo:g}) must be smaller than "
                f"'{labels[self.MU_MAX]}' ({hi:g})"
            ))  # fmt: skip
        return lo, hi

    def checkParameterValues(self, parameters, context):  # noqa: N802 - QGIS's name
        """Refuse bad values before the run, in the dialog's words."""
        ok, message = super().checkParameterValues(parameters, context)
        if ok:
            try:
                self.mu_bounds(parameters, context)
            except QgsProcessingException as err:
                return False, err.args[0]
        return ok, message

    @staticmethod
    def _mus(crit, auto, lo, hi, steps):  # auto: the paper's mu, on the table's axis
        lo = min(crit, auto) / 2 if lo is None else lo
        hi = max(crit, auto) * 2 if hi is None else hi
        if not lo < hi:  # only one bound given, beyond the default other one
            lo, hi = (lo, lo * 4) if hi == max(crit, auto) * 2 else (hi / 4, hi)
        return np.unique(np.concatenate([np.geomspace(lo, hi, steps), [crit, auto]]))
