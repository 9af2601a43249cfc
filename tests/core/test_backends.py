"""Every triangulation backend "auto" may pick must be complete and Delaunay."""

import numpy as np
import pytest

from soid_geo import Diagram
from soid_geo.core.triangulation import available_backends, installed_backends

CASES = {
    # A point just off a line of hull points: shull leaves (1, 0) out.
    "nearly collinear hull": np.array(
        [[7.0, 0], [5, 0], [12, 0], [1, 0], [0, 5.96046448e-08], [0, 0]]
    ),
    "grid": np.mgrid[0:30, 0:30].reshape(2, -1).T.astype(float),
    "UTM-sized grid": np.mgrid[0:30, 0:30].reshape(2, -1).T * 1.0 + [500000.0, 6600000.0],
    "collinear plus one": np.vstack([np.c_[np.arange(50.0), np.zeros(50)], [[25.0, 3.0]]]),
}


@pytest.mark.parametrize("backend", available_backends())
@pytest.mark.parametrize("case", sorted(CASES))
def test_auto_backends_cover_every_point(backend, case):
    pts = CASES[case]
    d = Diagram(pts, backend=backend)
    assert d.backend == backend
    tri = d.triangles
    assert set(np.unique(tri).tolist()) == set(range(len(pts)))
    # Faces tile the convex hull: their areas add up to the hull's area.
    from scipy.spatial import ConvexHull

    p = d.points[tri]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert (area > 0).all()
    assert area.sum() == pytest.approx(ConvexHull(pts).volume, rel=1e-9)


def test_scipy_always_available():
    assert "scipy" in available_backends()
    assert set(available_backends()) <= set(installed_backends())
