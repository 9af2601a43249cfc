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


def _at(mu, starts, ends, vertices):
    return set(vertices[(starts <= mu) & (mu < ends)].tolist())


def _layers():
    rng = np.random.default_rng(7)
    yield rng.random((4000, 2))
    yield np.r_[rng.random((3000, 2)), rng.random((200, 2)) * 5]  # sparse halo
    yield np.mgrid[0:40, 0:40].reshape(2, -1).T.astype(float)  # cocircular ties


@pytest.mark.parametrize("mu_min", [0.5, 1.0, 1.2, 2.0])
def test_nonmanifold_from_mu_min_decides_like_the_full_intervals(mu_min):
    # The short form sums the events up to mu_min: every answer at or above
    # it must be the same, with other intervals mixed in too.
    from soid_geo.core.tuning import first_regular_mu

    rng = np.random.default_rng(1)
    for pts in _layers():
        cx = Diagram(pts)._full.cx
        full_s, full_e, full_v = cx.nonmanifold_intervals()
        short_s, short_e, short_v = cx.nonmanifold_intervals(mu_min)
        assert len(short_s) <= len(full_s)
        extra_s = rng.random(30) * 2
        extra_e = extra_s + rng.random(30) * 0.4
        for xs, xe in [((), ()), (extra_s, extra_e)]:
            assert first_regular_mu(np.r_[full_s, xs], np.r_[full_e, xe], mu_min) == (
                first_regular_mu(np.r_[short_s, xs], np.r_[short_e, xe], mu_min)
            )
        # The vertices non-manifold at each mu from mu_min on are the same.
        for mu in (mu_min, mu_min + 0.05, mu_min + 0.3):
            assert _at(mu, full_s, full_e, full_v) == _at(mu, short_s, short_e, short_v)
