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


@pytest.mark.parametrize("seed", range(40))
def test_remove_faces_keeps_the_rest_and_their_adjacency(seed):
    # Local removal (super-triangle, flat hull faces) must leave exactly the
    # other faces with the neighbours a full rebuild would give them.
    from scipy.spatial import Delaunay

    from soid_geo.core.triangulation import neighbours_from_triangles, remove_faces

    rng = np.random.default_rng(seed)
    tri = Delaunay(rng.random((int(rng.integers(4, 200)), 2))).simplices.astype(np.int32)
    nb = neighbours_from_triangles(tri).astype(np.int32)
    gone = np.sort(rng.choice(len(tri), int(rng.integers(0, len(tri) + 1)), replace=False))
    t, n = remove_faces(tri.copy(), nb.copy(), gone)
    assert sorted(map(tuple, t.tolist())) == sorted(map(tuple, np.delete(tri, gone, 0).tolist()))
    assert (n == neighbours_from_triangles(t)).all()
    assert t.flags.c_contiguous and n.flags.c_contiguous


@pytest.mark.skipif("pythoncdt" not in installed_backends(), reason="pythoncdt not installed")
def test_cdt_super_triangle_drop_matches_cdt_erase():
    import pythoncdt as cdt

    from soid_geo.core.triangulation import _drop_super_triangle, neighbours_from_triangles

    pts = np.random.default_rng(3).random((5000, 2))
    t = cdt.Triangulation(
        cdt.VertexInsertionOrder.AUTO, cdt.IntersectingConstraintEdges.NOT_ALLOWED, 0.0
    )
    t.insert_vertices(pts)
    tri, nb = _drop_super_triangle(t.triangles_array(copy=False))
    t.erase_super_triangle()
    ref = np.asarray(t.triangles_array(copy=False)["vertices"]).astype(np.int64)
    assert sorted(map(tuple, np.sort(tri, 1).tolist())) == sorted(
        map(tuple, np.sort(ref, 1).tolist())
    )
    assert (nb == neighbours_from_triangles(tri)).all()
