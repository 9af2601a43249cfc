"""The stored face thresholds and the on-demand edge thresholds agree bit for bit."""

import numpy as np
import pytest

from soid_geo import Diagram


@pytest.mark.parametrize(
    "scale, offset", [(1.0, 0.0), (1e5, 5e5), (1e-6, 24.9), (3.0e-200, 0.0), (1e200, 0.0)]
)
def test_face_mu_is_the_largest_edge_mu_exactly(scale, offset):
    pts = np.random.default_rng(4).random((3000, 2)) * scale + offset
    cx = Diagram(pts)._full.cx
    h = np.arange(3 * cx.m)
    em = cx.edge_mu(h).reshape(-1, 3)
    # Exact equality: free-edge counts compare these against face thresholds.
    assert (em.max(axis=1) == cx.face_mu).all()
    # And they are the SOID thresholds: length over the sum of the radii,
    # with r the nearest-neighbour distance, in the input's units.
    x, y = cx.xy[:, 0], cx.xy[:, 1]
    o, d = cx.he_org, cx.dst_of(h)
    length = np.hypot(x[d] - x[o], y[d] - y[o])
    r = np.full(cx.n, np.inf)
    np.minimum.at(r, o, length)
    np.minimum.at(r, d, length)
    np.testing.assert_allclose(cx.r, r, rtol=1e-15)
    np.testing.assert_allclose(em.ravel(), length / (r[o] + r[d]), rtol=1e-14)
