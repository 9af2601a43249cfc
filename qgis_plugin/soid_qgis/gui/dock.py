"""The explore dock: a live mu slider over a point layer's outline.

Pick a point layer (and optionally a group field): its diagrams are built
once, in a background task with progress and cancel.  Then the slider (log
scale, with the critical and automatic mu marked) and the mu box drive
reconstructions on those diagrams, in the background too, one at a time:
while one runs, further moves only update the wanted mu, and when it ends the
latest wanted mu is computed, so a drag on a million points never queues up
work.  The outline goes into a memory layer, the counts (parts, holes, free
edges, non-manifold and uncovered points) into the panel; two buttons jump to
the previous or next mu where the topology changes, and *Save* runs
``soid:outline`` with the same parameters, so the result is reproducible and
in the Processing history.
"""

import time

from qgis.core import (
    Qgis,
    QgsApplication,
    QgsFeature,
    QgsField,
    QgsFillSymbol,
    QgsMapLayerProxyModel,
    QgsMessageLog,
    QgsProcessingAlgRunnerTask,
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProject,
    QgsVectorLayer,
)
from qgis.gui import QgsDockWidget, QgsFieldComboBox, QgsMapLayerComboBox
from qgis.PyQt.QtCore import QCoreApplication, Qt, QVariant, pyqtSignal
from qgis.PyQt.QtGui import QColor, QPainter, QPen
from qgis.PyQt.QtWidgets import (
    QCheckBox,
    QDoubleSpinBox,
    QFileDialog,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QSlider,
    QStyle,
    QStyleOptionSlider,
    QVBoxLayout,
    QWidget,
)

from ..common import icon, no_crs_warning, tr
from .session import COUNTS, LayerSource, Session
from .tasks import Job

__all__ = ["ExploreDock", "MarkedSlider"]

STEPS = 1000  # slider positions, on a log scale of mu
COUNT_NAMES = {
    "n_parts": "Parts",
    "n_holes": "Holes",
    "n_free": "Free edges",
    "n_nonman": "Non-manifold points",
    "n_uncov": "Uncovered points",
}
MARK_COLOURS = {"critical": QColor(200, 60, 40), "paper": QColor(30, 120, 60)}
LOG_TAG = "soid"


class MarkedSlider(QSlider):
    """A horizontal slider that draws named marks (critical and auto mu) under its groove."""

    def __init__(self, parent=None):
        super().__init__(Qt.Horizontal, parent)
        self.marks = {}  # name -> slider value
        self.setMinimumHeight(34)

    def set_marks(self, marks):
        """Set ``{name: slider value}`` and repaint."""
        self.marks = dict(marks)
        self.update()

    def mark_x(self, value):
        """Return the x pixel of a slider value (the centre of the handle there)."""
        opt = QStyleOptionSlider()
        self.initStyleOption(opt)
        style = self.style()
        groove = style.subControlRect(QStyle.CC_Slider, opt, QStyle.SC_SliderGroove, self)
        handle = style.subControlRect(QStyle.CC_Slider, opt, QStyle.SC_SliderHandle, self)
        span = max(groove.width() - handle.width(), 1)
        pos = QStyle.sliderPositionFromValue(self.minimum(), self.maximum(), int(value), span)
        return groove.x() + handle.width() // 2 + pos

    def paintEvent(self, event):  # noqa: N802 - Qt's name
        """Paint the slider, then a tick and a letter per mark."""
        super().paintEvent(event)
        if not self.marks:
            return
        painter = QPainter(self)
        font = painter.font()
        font.setPointSizeF(max(font.pointSizeF() * 0.8, 6.0))
        painter.setFont(font)
        h = self.height()
        for name, value in self.marks.items():
            colour = MARK_COLOURS.get(name, QColor(60, 60, 60))
            painter.setPen(QPen(colour, 2))
            x = self.mark_x(value)
            painter.drawLine(x, h - 12, x, h - 1)
            painter.drawText(x + 3, h - 2, name[0].upper())
        painter.end()


class ExploreDock(QgsDockWidget):
    """Dock panel exploring mu on a point layer.

    Parameters
    ----------
    iface : QgisInterface or None
        The QGIS interface (None headless: the panel works the same, adding
        its layers to the current project).
    parent : QWidget, optional

    Attributes
    ----------
    session : Session or None
        The built diagrams of the current layer.
    mu : float
        The mu shown (exact: jumps land on event thresholds).
    result : Result or None
        The reconstruction shown.
    output_layer : QgsVectorLayer or None
        The memory layer holding the outline.

    Examples
    --------
    Headless (tests, scripts), with a point layer ``points`` in the project:

    >>> dock = ExploreDock(None)  # doctest: +SKIP
    >>> dock.set_layer(points); dock.wait()  # doctest: +SKIP
    >>> dock.set_mu(1.3); dock.wait()  # doctest: +SKIP
    >>> dock.result.totals["n_parts"]  # doctest: +SKIP
    2
    """

    #: Emitted in the main thread after each shown reconstruction (with its mu).
    updated = pyqtSignal(float)
    #: Emitted when a build ends (True when the diagrams are ready).
    built = pyqtSignal(bool)
    #: Emitted when a save ends, with soid:outline's results (empty on failure).
    saved = pyqtSignal(dict)

    def __init__(self, iface=None, parent=None):
        super().__init__(tr("soid explore: mu"), parent)
        self.setObjectName("SoidExploreDock")
        self.iface = iface
        self.session = None
        self.mu = 1.0
        self.result = None
        self.output_layer = None
        self.message = ""
        self._build_job = None
        self._job = None
        self._wanted = None
        self._generation = 0
        self._save_tasks = []
        self.n_computed = 0
        self._setup_ui()
        self._set_ready(False)
        self.layer_combo.layerChanged.connect(self._layer_changed)
        self.field_combo.fieldChanged.connect(lambda _: self.rebuild())
        self.selected_check.toggled.connect(lambda _: self.rebuild())
        # an initial layer the combo picked by itself is not built until shown
        self._layer_changed(self.layer_combo.currentLayer())

    # -- user interface ---------------------------------------------------------
    def _setup_ui(self):
        body = QWidget(self)
        box = QVBoxLayout(body)
        grid = QGridLayout()
        grid.addWidget(QLabel(tr("Points")), 0, 0)
        self.layer_combo = QgsMapLayerComboBox(body)
        self.layer_combo.setFilters(QgsMapLayerProxyModel.PointLayer)
        self.layer_combo.setAllowEmptyLayer(True)
        self.layer_combo.setLayer(None)
        grid.addWidget(self.layer_combo, 0, 1)
        grid.addWidget(QLabel(tr("Group by")), 1, 0)
        self.field_combo = QgsFieldComboBox(body)
        self.field_combo.setAllowEmptyFieldName(True)
        grid.addWidget(self.field_combo, 1, 1)
        self.selected_check = QCheckBox(tr("Selected features only"), body)
        grid.addWidget(self.selected_check, 2, 1)
        box.addLayout(grid)

        row = QHBoxLayout()
        self.progress = QProgressBar(body)
        self.progress.setRange(0, 100)
        self.cancel_button = QPushButton(tr("Cancel"), body)
        self.cancel_button.clicked.connect(self.cancel)
        row.addWidget(self.progress)
        row.addWidget(self.cancel_button)
        box.addLayout(row)
        self.progress.hide()
        self.cancel_button.hide()

        row = QHBoxLayout()
        row.addWidget(QLabel("μ"))
        self.slider = MarkedSlider(body)
        self.slider.setRange(0, STEPS)
        self.slider.setToolTip(tr("mu, on a log scale; C: critical mu, P: the paper's mu"))
        self.slider.valueChanged.connect(self._slider_moved)
        row.addWidget(self.slider, 1)
        self.mu_box = QDoubleSpinBox(body)
        self.mu_box.setDecimals(6)
        self.mu_box.setRange(1e-6, 1e6)
        self.mu_box.setSingleStep(0.01)
        self.mu_box.setKeyboardTracking(False)
        self.mu_box.setValue(self.mu)
        self.mu_box.valueChanged.connect(lambda v: self.set_mu(v, origin="box"))
        row.addWidget(self.mu_box)
        box.addLayout(row)

        row = QHBoxLayout()
        self.prev_button = QPushButton("◀ " + tr("Previous change"), body)
        self.prev_button.setToolTip(tr("Go down to the mu where the previous topology begins"))
        self.prev_button.clicked.connect(lambda: self.jump(-1))
        self.next_button = QPushButton(tr("Next change") + " ▶", body)
        self.next_button.setToolTip(tr("Go up to the next mu where the topology changes"))
        self.next_button.clicked.connect(lambda: self.jump(+1))
        self.crit_button = QPushButton(tr("Critical"), body)
        self.crit_button.setToolTip(tr("The smallest mu at which every point is covered"))
        self.crit_button.clicked.connect(lambda: self.set_mu(self.session.marks()[0]))
        # The paper's rule (the spectrum's paper_mu) is always on this mu axis; the
        # outline's automatic mu may decide on a k-th-neighbour scale the slider cannot show.
        self.auto_button = QPushButton(tr("Paper μ"), body)
        self.auto_button.setToolTip(
            tr("The paper's automatic mu: the smallest mu >= 1 without free edges, "
               "non-manifold or uncovered points (soid:outline's 'Choose mu automatically' "
               "may choose by another rule on clustered points)")
        )
        self.auto_button.clicked.connect(lambda: self.set_mu(self.session.marks()[1]))
        for b in (self.prev_button, self.next_button, self.crit_button, self.auto_button):
            row.addWidget(b)
        box.addLayout(row)

        counts = QGridLayout()
        counts.setHorizontalSpacing(14)
        self.count_labels = {}
        for i, key in enumerate(COUNTS):
            counts.addWidget(QLabel(tr(COUNT_NAMES[key])), i // 2, 2 * (i % 2))
            lab = QLabel("–")
            lab.setAlignment(Qt.AlignRight | Qt.AlignVCenter)
            lab.setObjectName(key)
            counts.addWidget(lab, i // 2, 2 * (i % 2) + 1)
            self.count_labels[key] = lab
        self.marks_label = QLabel("")
        counts.addWidget(self.marks_label, 3, 0, 1, 4)
        box.addLayout(counts)

        self.status = QLabel(tr("Choose a point layer."))
        self.status.setWordWrap(True)
        box.addWidget(self.status)
        self.save_button = QPushButton(icon("outline.svg"), tr("Save outline…"), body)
        self.save_button.setToolTip(
            tr("Run 'Outline points (SOID)' at this mu (in the Processing history)")
        )
        self.save_button.clicked.connect(lambda: self.save())
        box.addWidget(self.save_button)
        box.addStretch(1)
        self.setWidget(body)

    def _set_ready(self, ready):
        for w in (self.slider, self.mu_box, self.prev_button, self.next_button,
                  self.crit_button, self.auto_button, self.save_button):  # fmt: skip
            w.setEnabled(ready)

    def _say(self, text, error=False):
        self.message = text
        self.status.setText(text)
        if error:
            QgsMessageLog.logMessage(text, LOG_TAG)

    # -- the layer and its diagrams ---------------------------------------------
    def set_layer(self, layer, group_field=None, selected_only=False):
        """Explore ``layer`` (a point layer), grouped by ``group_field``: builds its diagrams.

        A layer not yet in the project is added to it (the layer list offers
        the project's point layers).
        """
        if layer is not None and QgsProject.instance().mapLayer(layer.id()) is None:
            QgsProject.instance().addMapLayer(layer)
        for w in (self.layer_combo, self.field_combo, self.selected_check):
            w.blockSignals(True)
        try:
            self.layer_combo.setLayer(layer)
            self.field_combo.setLayer(layer)
            self.field_combo.setField(group_field or "")
            self.selected_check.setChecked(bool(selected_only))
        finally:
            for w in (self.layer_combo, self.field_combo, self.selected_check):
                w.blockSignals(False)
        self.rebuild()

    def _layer_changed(self, layer):
        self.field_combo.blockSignals(True)
        self.field_combo.setLayer(layer)
        self.field_combo.setField("")
        self.field_combo.blockSignals(False)
        self.rebuild()

    def rebuild(self):
        """Build the diagrams of the chosen layer and group field, in the background."""
        self.cancel()
        self._generation += 1
        self._wanted = None
        self.session = None
        self.result = None
        self._set_ready(False)
        layer = self.layer_combo.currentLayer()
        if layer is None:
            self._say(tr("Choose a point layer."))
            return
        source = LayerSource(layer, self.selected_check.isChecked())
        session = Session(source, self.field_combo.currentField() or None,
                          QgsProject.instance().transformContext())  # fmt: skip
        generation = self._generation
        self.progress.setValue(0)
        self.progress.show()
        self.cancel_button.show()
        self._say(tr(f"Building the diagram of {layer.name()}…"))

        def done(job):
            self._built(job, session, generation)

        job = Job(tr(f"soid: diagram of {layer.name()}"), session.build, done)
        job.progressChanged.connect(lambda p: self.progress.setValue(int(p)))
        self._build_job = job.start()

    def _built(self, job, session, generation):
        if generation != self._generation:
            return  # a newer layer or field was chosen meanwhile
        self._build_job = None
        self.progress.hide()
        self.cancel_button.hide()
        if job.error or job.cancelled or not job.result:
            text = job.error or tr("Cancelled: choose the layer again to build its diagram.")
            self._say(text, error=bool(job.error))
            self.built.emit(False)
            return
        if not session.working:
            self._say(tr("No group has a diagram: ") + "; ".join(
                f"{g.label}: {g.error}" for g in session.groups), error=True)
            self.built.emit(False)
            return
        self.session = session
        lo, hi = session.slider_range()
        self._range = (lo, hi)
        self._show_marks()
        bad = [g for g in session.groups if g.diagram is None]
        note = tr(f" ({len(bad)} group(s) without diagram)") if bad else ""
        self._say(tr(f"{session.n_points} points in {len(session.groups)} group(s){note}."))
        if session.planar:  # as soid:outline: planar, and say how to set a CRS
            QgsMessageLog.logMessage(no_crs_warning(tr(f"Layer '{session.source.name}'")),
                                     LOG_TAG, Qgis.Warning)  # fmt: skip
        self._set_ready(True)
        self.built.emit(True)
        self.set_mu(self.mu)

    def _show_marks(self):
        crit, auto = self.session.marks()
        marks = {"critical": self._position(crit)}
        text = tr(f"critical μ = {crit:.4g}")
        if auto is not None:
            marks["paper"] = self._position(auto)
            text += tr(f", paper μ = {auto:.4g}")
        self.slider.set_marks(marks)
        self.marks_label.setText(text)

    def cancel(self):
        """Cancel the running build (the slider's own work is only ever one short job)."""
        if self._build_job is not None:
            self._build_job.cancel()
            self._build_job = None
            self._generation += 1
            self.progress.hide()
            self.cancel_button.hide()
            self._say(tr("Cancelled."))

    # -- mu ---------------------------------------------------------------------
    def _position(self, mu):
        import math

        lo, hi = self._range
        frac = (math.log(mu) - math.log(lo)) / (math.log(hi) - math.log(lo))
        return int(round(min(max(frac, 0.0), 1.0) * STEPS))

    def _slider_mu(self, pos):
        lo, hi = self._range
        return lo * (hi / lo) ** (pos / STEPS)

    def _slider_moved(self, pos):
        self.set_mu(self._slider_mu(pos), origin="slider")

    def _show_mu(self, mu, origin=None):
        if origin != "slider":
            self.slider.blockSignals(True)
            self.slider.setValue(self._position(mu))
            self.slider.blockSignals(False)
        if origin != "box":
            self.mu_box.blockSignals(True)
            self.mu_box.setValue(mu)
            self.mu_box.blockSignals(False)

    def set_mu(self, mu, origin=None):
        """Show the outline at ``mu`` (computed in the background; the latest wins)."""
        if self.session is None or mu is None:
            return
        self.mu = float(mu)
        self._show_mu(self.mu, origin)
        self._request(("mu", self.mu))

    def jump(self, direction):
        """Go to the next (``+1``) or previous (``-1``) mu where the topology changes."""
        if self.session is not None:
            self._request(("next" if direction > 0 else "prev", self.mu))

    def _request(self, what):
        self._wanted = what
        if self._job is None:
            self._start(what)

    def _start(self, what):
        session, generation = self.session, self._generation
        kind, mu = what

        def work(feedback):
            target = mu
            if kind == "next":
                target = session.next_change(mu)
            elif kind == "prev":
                target = session.prev_change(mu)
            if target is None:
                return None
            return session.compute(target, feedback)

        def done(job):
            self._computed(job, what, generation)

        self._job = Job(tr(f"soid: outline at mu {mu:.4g}"), work, done).start()

    def _computed(self, job, what, generation):
        self._job = None
        current = generation == self._generation
        if not current:
            pass  # the layer changed meanwhile: only what is wanted now counts
        elif job.error:
            self._say(job.error, error=True)
        elif job.result is None and what[0] != "mu":
            self._say(tr("No topology change further that way."))
        elif job.result is not None:
            if what[0] != "mu":
                self.mu = job.result.mu
                self._show_mu(self.mu)
            self._show(job.result)
        if self._wanted is not None and self.session is not None and (
            self._wanted != what or not current
        ):
            self._start(self._wanted)
        else:
            self._wanted = None

    # -- showing a result -------------------------------------------------------
    def _show(self, result):
        self.result = result
        self.n_computed += 1
        for key, lab in self.count_labels.items():
            lab.setText(str(result.totals[key]))
        t = result.totals
        self._say(tr(
            f"μ = {result.mu:.6g}: {t['n_parts']} part(s), {t['n_holes']} hole(s), "
            f"{t['n_free']} free edge(s), {t['n_nonman']} non-manifold, "
            f"{t['n_uncov']} uncovered."
        ))
        self._write_layer(result)
        self.updated.emit(result.mu)

    def _layer_fields(self):
        fields = [QgsField("group", QVariant.String)] if self.session.group_field else []
        fields.append(QgsField("mu", QVariant.Double))
        fields += [QgsField(k, QVariant.LongLong) for k in COUNTS]
        fields.append(QgsField("status", QVariant.String))
        return fields

    def _write_layer(self, result):
        project = QgsProject.instance()
        layer = self.output_layer
        alive = layer is not None and project.mapLayer(self._output_id) is not None
        src = self.session.source
        if not alive or layer.customProperty("soid_explore_source") != self._source_key():
            crs = self.session.crs
            uri = "MultiPolygon" + (f"?crs={crs.authid()}" if crs.authid() else "")
            layer = QgsVectorLayer(uri, tr(f"soid explore: {src.name}"), "memory")
            if not crs.authid():
                layer.setCrs(crs)
            layer.dataProvider().addAttributes(self._layer_fields())
            layer.updateFields()
            layer.setCustomProperty("soid_explore_source", self._source_key())
            layer.renderer().setSymbol(QgsFillSymbol.createSimple({
                "color": "127,179,213,150", "outline_color": "31,78,121",
                "outline_width": "0.5"}))  # fmt: skip
            if alive:
                project.removeMapLayer(self._output_id)
            # On top of the layer tree, so the preview is drawn over every layer
            # (addMapLayer alone puts it under the selected layer, often out of sight).
            project.addMapLayer(layer, False)
            project.layerTreeRoot().insertLayer(0, layer)
            self.output_layer, self._output_id = layer, layer.id()
        provider = layer.dataProvider()
        provider.truncate()
        feats = []
        for key, geom, counts, status in result.rows:
            feat = QgsFeature(layer.fields())
            feat.setGeometry(geom)
            values = ([None if key is None else str(key)] if self.session.group_field else [])
            values.append(result.mu)
            values += [int(counts[k]) if k in counts else None for k in COUNTS]
            values.append(status)
            feat.setAttributes(values)
            feats.append(feat)
        provider.addFeatures(feats)
        layer.updateExtents()
        layer.triggerRepaint()

    def _source_key(self):
        s = self.session
        return f"{s.source.layer_id}|{s.group_field or ''}|{int(s.source.selected_only)}"

    # -- saving through Processing ----------------------------------------------
    def save(self, path=None):
        """Run ``soid:outline`` at the shown mu into ``path`` (asked for when None).

        The command goes into the Processing history and runs as a QGIS
        task; its output is added to the project.  Returns the task, or None
        when nothing was saved.
        """
        if self.session is None:
            return None
        if path is None:
            path, _ = QFileDialog.getSaveFileName(
                self, tr("Save outline"), "", tr("GeoPackage (*.gpkg);;All files (*)")
            )
            if not path:
                return None
        registry = QgsApplication.processingRegistry()
        alg = registry.createAlgorithmById("soid:outline")
        if alg is None:
            self._say(tr("The soid Processing provider is not loaded."), error=True)
            return None
        params = self.session.parameters(self.mu, path)
        context = QgsProcessingContext()
        context.setProject(QgsProject.instance())
        feedback = QgsProcessingFeedback()
        command = alg.asPythonCommand(params, context)
        try:  # the history of the Processing plugin (QGIS 3.22: processing.log)
            from processing.core.ProcessingLog import ProcessingLog

            ProcessingLog.addToLog(command)
        except ImportError:
            pass
        task = QgsProcessingAlgRunnerTask(alg, params, context, feedback)
        keep = (task, alg, context, feedback)
        self._save_tasks.append(keep)

        def executed(ok, results):
            self._save_tasks.remove(keep)
            if not ok:
                self._say(tr("Saving failed: see the Processing log."), error=True)
                self.saved.emit({})
                return
            out = QgsVectorLayer(results["OUTPUT"], tr(f"soid outline mu={params['MU']:.4g}"))
            if out.isValid():
                QgsProject.instance().addMapLayer(out)
            self._say(tr(f"Saved to {results['OUTPUT']}."))
            self.last_command = command
            self.saved.emit(dict(results))

        task.executed.connect(executed)
        QgsApplication.taskManager().addTask(task)
        self._say(tr(f"Saving the outline at μ = {self.mu:.6g}…"))
        return task

    # -- scripts and tests --------------------------------------------------------
    def busy(self):
        """Whether a build, a reconstruction or a save is running."""
        return bool(self._build_job or self._job or self._save_tasks)

    def wait(self, timeout=600.0):
        """Process Qt events until no work is running (for scripts and tests).

        Returns
        -------
        bool
            False if work was still running after ``timeout`` seconds.
        """
        end = time.monotonic() + timeout
        while self.busy():
            if time.monotonic() > end:
                return False
            QCoreApplication.processEvents()
            time.sleep(0.005)
        QCoreApplication.processEvents()
        return True

    def closeEvent(self, event):  # noqa: N802
        """Cancel background work when the panel closes."""
        self.cancel()
        super().closeEvent(event)
