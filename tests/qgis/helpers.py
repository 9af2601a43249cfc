"""Test data and small utilities of the QGIS plugin tests (no fixtures here)."""

import os
from pathlib import Path

import numpy as np

REPO = Path(os.environ.get("SOID_REPO", Path(__file__).resolve().parents[2]))

SPACING = 50.0  # metres between lattice points
UTM = "EPSG:32635"  # UTM 35N: Helsinki
ORIGIN = np.array([385000.0, 6672000.0])


def hex_lattice(radius, spacing=1.0, jitter=0.05, seed=0):
    """Jittered triangular lattice covering the disk of ``radius`` around 0.

    Every lattice triangle has mu about 0.6, every gap wider than 3 spacings a
    mu above 1.5: at mu = 1 the shapes below come out exactly, on any
    conformal map of them.
    """
    n = int(np.ceil(radius / spacing)) + 1
    i, j = np.mgrid[-n : n + 1, -n : n + 1].reshape(2, -1)
    xy = np.column_stack([i + 0.5 * (j % 2), j * np.sqrt(3) / 2]) * spacing
    rng = np.random.default_rng(seed)
    xy = xy + rng.uniform(-jitter, jitter, xy.shape) * spacing
    return xy[np.hypot(xy[:, 0], xy[:, 1]) <= radius]


def ring_and_disk(spacing=1.0, seed=0):
    """Two parts in lattice units: an annulus (one hole) and a disk east of it.

    Returns
    -------
    xy : (n, 2) array
    part : (n,) int array, 0 for the annulus, 1 for the disk
    """
    ring = hex_lattice(10 * spacing, spacing, seed=seed)
    ring = ring[np.hypot(ring[:, 0], ring[:, 1]) >= 3.5 * spacing]
    disk = hex_lattice(5 * spacing, spacing, seed=seed + 1) + [25 * spacing, 0.0]
    return np.vstack([ring, disk]), np.repeat([0, 1], [len(ring), len(disk)])


def noisy_ring(spacing=SPACING, jitter=0.3, seed=4):
    """A strongly jittered lattice annulus: irregular at mu = 1, one part and one hole at auto.

    At mu = 1: several parts, false holes, free edges and non-manifold points;
    the automatic mu (about 1.4) gives the annulus back.
    """
    xy = hex_lattice(12 * spacing, spacing, jitter=jitter, seed=seed)
    return xy[np.hypot(xy[:, 0], xy[:, 1]) > 3 * spacing]


def recording_feedback():
    """Return a QgsProcessingFeedback that keeps every message it is given."""
    from qgis.core import QgsProcessingFeedback

    class Recording(QgsProcessingFeedback):
        def __init__(self):
            super().__init__()
            self.infos, self.warnings, self.errors, self.debug = [], [], [], []

        def pushInfo(self, text):
            self.infos.append(text)
            super().pushInfo(text)

        def pushWarning(self, text):
            self.warnings.append(text)
            super().pushWarning(text)

        def reportError(self, text, fatalError=False):
            self.errors.append(text)
            super().reportError(text, fatalError)

        def pushDebugInfo(self, text):
            self.debug.append(text)
            super().pushDebugInfo(text)

    return Recording()


def features(layer_or_path):
    """All features of a layer, a file path or a processing output id, as a list."""
    from qgis.core import QgsVectorLayer

    layer = layer_or_path
    if isinstance(layer_or_path, (str, Path)):
        layer = QgsVectorLayer(str(layer_or_path), "out", "ogr")
        assert layer.isValid(), layer_or_path
    return list(layer.getFeatures())


def vertices(geometry):
    """(k, 2) array of the vertices of a QgsGeometry."""
    return np.array([[v.x(), v.y()] for v in geometry.vertices()]).reshape(-1, 2)


def core():
    """The core vendored into the plugin under test (soid_qgis.soid_geo_core)."""
    from soid_qgis import soid_geo_core

    return soid_geo_core


def is_null(value):
    """Whether an attribute value is NULL (None, or a null QVariant)."""
    return value is None or (hasattr(value, "isNull") and value.isNull())


def core_area(rings, xy):
    """Planar area of core rings (shells CCW positive, holes CW negative)."""
    total = 0.0
    xy = xy - xy.mean(axis=0)
    for part in rings:
        for ring in part:
            a, b = xy[ring], xy[np.roll(ring, -1)]
            total += 0.5 * float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    return total
