"""Fast paths of the core against their plain definitions, bit for bit."""

import numpy as np
import pytest

from soid_geo.core.robust import gap_share, gap_share_at


@pytest.mark.parametrize("scale,offset", [(1.0, 0.0), (10.0, 5e5), (1e-200, 0.0), (1e200, 1e201)])
def test_gap_share_at_is_gap_share(scale, offset):
    rng = np.random.default_rng(7)
    pts = rng.random((400, 2)) * scale + offset
    pts[:5] *= 40  # a few far corners: faces that bridge a gap
    tri = rng.integers(0, 400, (900, 3))
    assert gap_share_at(pts, tri) == gap_share(pts[tri])
    assert gap_share_at(pts, tri[:0]) == gap_share(pts[tri[:0]]) == 0.0
