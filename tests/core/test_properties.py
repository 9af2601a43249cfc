"""Property tests: validity, coverage, monotonicity, invariance, orientation."""

import numpy as np
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from soid_geo import Diagram
from soid_geo.core.errors import DegenerateInputError

from .helpers import check_reconstruction, covers_all

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Magnitudes below 1e-30 are left out: GEOS's own predicates underflow there
# (a triangle of side 1e-208 reads as self-intersecting), not our arithmetic.
coords = st.floats(-1000, 1000, allow_nan=False, allow_infinity=False, width=64).filter(
    lambda v: v == 0 or abs(v) > 1e-30
)
point_sets = st.integers(4, 60).flatmap(lambda n: arrays(np.float64, (n, 2), elements=coords))
# Integer grids are full of cocircular quadruples and collinear triples.
grid_sets = st.integers(4, 60).flatmap(
    lambda n: arrays(np.int64, (n, 2), elements=st.integers(0, 8)).map(lambda a: a.astype(float))
)

# Decimal grids (0.1 steps, far from the origin): collinear triples whose
# rounded cross products are tiny but not zero.
decimal_grid_sets = grid_sets.map(lambda a: a * 0.1 + 4321.7)


def build(pts):
    try:
        return Diagram(pts)
    except DegenerateInputError:
        assume(False)


@SETTINGS
@given(pts=st.one_of(point_sets, grid_sets, decimal_grid_sets), q=st.floats(0.0, 1.0))
def test_valid_and_equal_to_union_of_kept_faces(pts, q):
    d = build(pts)
    spec = d.spectrum()
    mu = float(np.quantile(spec, q))
    for m in (mu, mu * 1.0000001, 1.0):
        check_reconstruction(d, d.reconstruct(m), pts)


@SETTINGS
@given(pts=st.one_of(point_sets, grid_sets, decimal_grid_sets), extra=st.floats(0.0, 3.0))
def test_every_point_covered_at_or_above_critical(pts, extra):
    d = build(pts)
    r = d.reconstruct(d.critical_mu + extra)
    assert (r.labels >= 0).all()
    assert r.irregularities["n_uncov"] == 0
    assert covers_all(d, r, pts)


@SETTINGS
@given(pts=point_sets, a=st.floats(0.3, 3.0), b=st.floats(0.3, 3.0))
def test_area_non_decreasing_in_mu(pts, a, b):
    d = build(pts)
    lo, hi = sorted((a, b))
    small, big = d.reconstruct(lo).geometry, d.reconstruct(hi).geometry
    assert big.area >= small.area - 1e-9 * max(big.area, 1)
    assert shapely.difference(small, big).area <= 1e-9 * max(big.area, 1)


def _partition(labels):
    """Labels as a set of frozensets of point indices (ids may differ)."""
    groups = {}
    for i, lab in enumerate(labels):
        groups.setdefault(lab, set()).add(i)
    return {frozenset(v) for k, v in groups.items() if k >= 0}, frozenset(groups.get(-1, ()))


@SETTINGS
@given(
    n=st.integers(5, 80),
    seed=st.integers(0, 2**31),
    angle=st.floats(0, 2 * np.pi),
    scale=st.floats(1e-3, 1e4),
    shift=st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
    q=st.floats(0.05, 0.95),
)
def test_invariance_under_similarity(n, seed, angle, scale, shift, q):
    # General position: random floats; mu midway between spectrum events
    # where no exact tie can flip under rounding.
    pts = np.random.default_rng(seed).random((n, 2))
    d = Diagram(pts)
    spec = np.unique(d.spectrum())
    assume(len(spec) >= 3)
    i = int(q * (len(spec) - 1))
    lo, hi = spec[i], spec[min(i + 1, len(spec) - 1)]
    assume(hi - lo > 1e-6 * hi)
    mu = (lo + hi) / 2
    c, s = np.cos(angle), np.sin(angle)
    # Shifts are relative to the scale (up to 1000 extents away, as a
    # 1 km layer in UTM coordinates): beyond that the moved input itself
    # loses digits in this test's own arithmetic.
    moved = scale * (pts @ np.array([[c, s], [-s, c]]) + np.array(shift))
    d2 = Diagram(moved)
    r1, r2 = d.reconstruct(mu), d2.reconstruct(mu)
    assert (r1.n_parts, r1.n_holes) == (r2.n_parts, r2.n_holes)
    assert _partition(r1.labels) == _partition(r2.labels)
    assert np.allclose(d2.spectrum(), d.spectrum(), rtol=1e-6)
    assert abs(r2.geometry.area - r1.geometry.area * scale**2) <= 1e-6 * max(
        r2.geometry.area, 1e-300
    )


@SETTINGS
@given(pts=point_sets)
def test_rings_oriented_and_simple(pts):
    d = build(pts)
    r = d.reconstruct(1.0)
    for part in r.rings:
        for k, ring in enumerate(part):
            assert len(set(ring.tolist())) == len(ring), "a ring repeats a vertex"
            lr = shapely.linearrings(pts[ring])
            assert lr.is_ccw == (k == 0)


@SETTINGS
@given(pts=st.one_of(point_sets, grid_sets))
def test_auto_mu_regular(pts):
    # The paper's rule (Diagram.auto_mu) is regular by construction; mu="auto"
    # keeps it only where it stops early, so auto is only asked to be sound.
    d = build(pts)
    r = d.reconstruct(d.auto_mu(), min_hole=0, outliers="exclude")
    irr = r.irregularities
    assert r.mu >= 1.0
    assert irr["n_free"] == 0 and irr["n_nonman"] == 0 and irr["n_uncov"] == 0
    check_reconstruction(d, r, pts)
    a = d.reconstruct("auto", min_hole=0)
    assert a.mu >= 1.0 and (a.mu_rule != "regular" or a.mu == r.mu)
    check_reconstruction(d, a, pts)
