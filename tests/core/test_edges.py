"""Trust at the edges (issue #13), core: bad parameters, magnitudes, degenerate sets.

Every bad value is the project's own error naming the keyword; coordinates of
any magnitude give the same diagram as at unit size (exact power-of-two
scaling) or a clear error; one stray point never empties a layer; a
brute-force reference agrees on small inputs.
"""

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial import Delaunay
from soid_geo.errors import (
    InvalidMuError,
    InvalidParameterError,
    InvalidPointsError,
    SoidError,
)

from soid_geo import Diagram
from soid_geo.core import messages

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def blob(n=200, seed=0):
    return np.random.default_rng(seed).random((n, 2))


@pytest.fixture(scope="module")
def diagram():
    return Diagram(blob())


# -- parameters ----------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(mu="auto", mu_min=-1), "mu_min"),
        (dict(mu="auto", mu_min=float("nan")), "mu_min"),
        (dict(mu="auto", mu_min="1"), "mu_min"),
        (dict(mu=1.0, min_part="x"), "min_part"),
        (dict(mu=1.0, min_hole="4"), "min_hole"),
        (dict(mu=1.0, min_hole=True), "min_hole"),
        (dict(mu=1.0, min_hole=float("inf")), "min_hole"),
        (dict(mu=1.0, min_part=-0.5), "min_part"),
    ],
)
def test_bad_reconstruct_parameters_name_the_keyword(diagram, kwargs, word):
    with pytest.raises(InvalidParameterError) as info:
        diagram.reconstruct(**kwargs)
    text = str(info.value)
    assert text.startswith(word + " must be"), text
    assert repr(kwargs.get(word)) in text or "nan" in text
    # the same error in the words of the other shells
    assert info.value.render("cli").startswith("--" + word.replace("_", "-"))


@pytest.mark.parametrize("value", ["1", None, [1.0], -1.0, float("nan"), True])
def test_bad_snap_names_the_keyword(value):
    with pytest.raises(InvalidParameterError, match=r"^snap must be a distance >= 0"):
        Diagram(blob(20), snap=value)


@pytest.mark.parametrize("value", ["4", 1.0, 0.5, float("nan")])
def test_bad_outlier_factor_names_the_keyword(value):
    with pytest.raises(InvalidParameterError, match=r"^outlier_factor must be"):
        Diagram(blob(20), outlier_factor=value)


def test_bad_mu_is_invalid_mu(diagram):
    for mu in (-1, 0, float("nan"), "x", None):
        with pytest.raises(InvalidMuError):
            diagram.reconstruct(mu)


def test_auto_mu_refuses_bad_mu_min(diagram):
    with pytest.raises(InvalidParameterError, match="^mu_min must be a number > 0"):
        diagram.auto_mu(mu_min=0)


def test_message_table_has_every_shell():
    for table in (messages.PARAMETERS, messages.ADVICE):
        for name, words in table.items():
            assert len(words) == len(messages.SHELLS), name
            assert all(isinstance(w, str) and w for w in words), name
    # no Python advice in the command-line words
    for words in messages.ADVICE.values():
        cli = words[messages.SHELLS.index("cli")]
        assert "gdf." not in cli and "=" not in cli.replace("_NAMES=", ""), cli


def test_speaking_renders_in_the_shell_and_restores():
    err = InvalidParameterError.words("{p:by} is bad; {a:split_groups}")
    assert str(err) == "by= is bad; split it into regional groups (e.g. with by=)"
    with messages.speaking("cli"):
        assert str(err) == "--by is bad; split it into regional groups (e.g. with --by FIELD)"
    with messages.speaking("qgis"):
        assert "'Group field (one outline per value)'" in str(err)
    assert str(err).startswith("by=")
    with pytest.raises(ValueError):
        with messages.speaking("java"):
            pass


# -- magnitudes ----------------------------------------------------------------


def valid_at_unit_size(geom):
    """OGC validity is invariant under exact power-of-two scaling; GEOS is not.

    GEOS's predicates overflow beyond about 1e154 and underflow below 1e-154,
    so the geometry is checked scaled (exactly) to unit size.
    """
    xy = shapely.get_coordinates(geom)
    if not len(xy):
        return True
    e = int(np.frexp(np.abs(xy).max())[1])
    scaled = shapely.transform(geom, lambda c: np.ldexp(c, -e))
    return bool(shapely.is_valid(scaled))


@pytest.mark.parametrize("scale", [1e-310, 1e-300, 1e-200, 1e-100, 1e100, 1e200, 1e300])
def test_any_magnitude_gives_the_unit_size_diagram(scale):
    pts = blob()
    base = Diagram(pts).reconstruct(1.0)
    scaled = pts * scale
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # no inf or NaN
        d = Diagram(scaled)
        r = d.reconstruct(1.0)
    # pts * scale is not an exact scaling of pts, but close: same diagram here
    assert np.array_equal(r.labels, base.labels)
    assert r.n_parts == base.n_parts and r.n_holes == base.n_holes
    assert valid_at_unit_size(r.geometry)
    assert np.isfinite(d.radii).all() and (d.radii > 0).all()
    assert np.isfinite(d.critical_mu)


@pytest.mark.parametrize("exp", [-1070, -1000, -500, -60, 60, 500, 1000])
def test_power_of_two_scaling_changes_no_bit(exp):
    pts = blob(150, seed=3)
    base = Diagram(pts)
    d = Diagram(np.ldexp(pts, exp)) if exp > -1060 else None
    if d is None:  # deep subnormal: too few bits left, a clear error or a diagram
        try:
            d = Diagram(np.ldexp(pts, exp))
        except SoidError:
            return
    assert np.array_equal(d.face_mu, base.face_mu) or exp < -1000
    if exp >= -1000:
        assert np.array_equal(d.reconstruct("auto").labels, base.reconstruct("auto").labels)
        assert np.array_equal(d.radii, np.ldexp(base.radii, exp))


@pytest.mark.parametrize("mu", [1.0, 1.5, "auto"])
def test_one_stray_point_never_empties_the_layer(mu):
    pts = blob()
    base = Diagram(pts).reconstruct(mu)
    d = Diagram(np.vstack([pts, [[1e300, 1e300]]]))
    assert d.far.sum() == 1 and d.far[-1]
    assert d.notes and "1 point(s)" in d.notes[0] and "row 200" in d.notes[0]
    r = d.reconstruct(mu)
    assert r.n_parts > 0
    assert r.labels[-1] == -1
    assert np.array_equal(r.labels[:-1], base.labels)
    assert 200 in r.irregularities["outliers"]


def test_a_far_but_harmless_point_stays():
    # far in units of the median spread, but no precision is lost: kept
    pts = np.vstack([blob(300) * 1e-3, [[50.0, 50.0]], blob(30, seed=1) + 49.5])
    d = Diagram(pts)
    assert not d.far.any()


def test_genuine_duplicates_are_not_far_points():
    pts = np.vstack([blob(100), blob(100)])  # every point twice
    d = Diagram(pts)
    assert not d.far.any()
    assert d.reconstruct(1.0).n_parts > 0


# -- degenerate sets, property-based ----------------------------------------------

magnitudes = st.sampled_from([1e-300, 1e-150, 1e-20, 1.0, 1e6, 1e20, 1e150, 1e300])
small = st.integers(0, 6)


def lattice_set(draw):
    n = draw(st.integers(2, 9))
    kind = draw(st.sampled_from(["square", "triangular"]))
    i, j = np.mgrid[0:n, 0:n].reshape(2, -1).astype(float)
    if kind == "triangular":
        return np.column_stack([i + 0.5 * j, j * np.sqrt(3) / 2])
    return np.column_stack([i, j])


@st.composite
def degenerate_sets(draw):
    """Duplicates, collinear runs, lattices, a stray point; at any magnitude."""
    parts = []
    if draw(st.booleans()):
        parts.append(lattice_set(draw))
    if draw(st.booleans()):  # a collinear run
        k = draw(st.integers(2, 30))
        t = np.linspace(0, draw(st.floats(0.5, 10)), k)
        parts.append(np.column_stack([t, draw(st.floats(-2, 2)) * t + draw(st.floats(-3, 3))]))
    if draw(st.booleans()) or not parts:
        parts.append(draw(arrays(np.float64, (draw(st.integers(1, 40)), 2),
                                 elements=st.floats(-5, 5, width=64))))
    pts = np.vstack(parts)
    if draw(st.booleans()):  # duplicates
        reps = draw(st.integers(1, 4))
        pts = np.vstack([pts] + [pts[: max(1, len(pts) // 3)]] * reps)
    if draw(st.booleans()):  # one stray point far away
        pts = np.vstack([pts, [[draw(st.sampled_from([1e3, 1e5, 1e300]))] * 2]])
    with np.errstate(over="ignore"):
        return pts * draw(magnitudes)


@SETTINGS
@given(pts=degenerate_sets(), mu=st.sampled_from([0.8, 1.0, 1.3, 2.0, "auto"]))
def test_degenerate_sets_give_valid_output_or_a_clear_error(pts, mu):
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        try:
            d = Diagram(pts)
        except InvalidPointsError as err:  # too few, collinear, or overflowed to inf
            assert str(err) and "\n" not in str(err)
            return
        r = d.reconstruct(mu)
    g = r.geometry
    assert g.geom_type == "MultiPolygon" and len(g.geoms) == r.n_parts
    assert valid_at_unit_size(g)
    assert np.isfinite(r.mu) and r.mu > 0
    assert r.labels.shape == (len(pts),)
    assert ((r.labels >= -1) & (r.labels < max(r.n_parts, 1))).all()
    # nothing lost silently: each point is covered, uncovered, an outlier or dropped
    irr = r.irregularities
    covered = r.labels >= 0
    accounted = np.zeros(len(pts), dtype=bool)
    for key in ("uncovered_points", "outliers", "dropped_points"):
        accounted[np.asarray(irr[key], dtype=np.int64)] = True
    assert (covered | accounted).all()


@SETTINGS
@given(pts=degenerate_sets(), where=st.integers(0, 10 ** 6))
def test_nan_mixed_in_is_a_clear_error(pts, where):
    bad = pts.copy()
    bad[where % len(bad), where % 2] = np.nan
    with pytest.raises(InvalidPointsError, match=r"NaN or infinite coordinates \(first at row"):
        Diagram(bad)


# -- a brute-force reference -------------------------------------------------------


def reference_region(pts, mu):
    """The SOID region the slow, obvious way: O(n^2) radii, union of kept triangles."""
    tri = Delaunay(pts).simplices
    d = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2))
    np.fill_diagonal(d, np.inf)
    r = d.min(axis=1)
    kept = []
    for a, b, c in tri:
        if all(d[u, v] <= mu * (r[u] + r[v]) for u, v in ((a, b), (b, c), (c, a))):
            kept.append(shapely.Polygon(pts[[a, b, c]]))
    region = shapely.union_all(kept) if kept else shapely.Polygon()
    covered = np.zeros(len(pts), dtype=bool)
    for a, b, c in tri:
        if all(d[u, v] <= mu * (r[u] + r[v]) for u, v in ((a, b), (b, c), (c, a))):
            covered[[a, b, c]] = True
    return region, covered


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(5, 60), seed=st.integers(0, 2 ** 31), mu=st.floats(0.6, 2.5))
def test_brute_force_reference_agrees(n, seed, mu):
    pts = np.random.default_rng(seed).random((n, 2)) * 100
    # Delaunay is unique only without cocircular quadruples: random points
    ref, covered = reference_region(pts, mu)
    r = Diagram(pts).reconstruct(mu)
    g = r.geometry
    scale = max(ref.area, 1e-9)
    assert abs(g.area - ref.area) <= 1e-9 * scale
    assert shapely.symmetric_difference(g, ref).area <= 1e-9 * scale
    assert np.array_equal(r.labels >= 0, covered)
    assume(ref.area > 0)


@pytest.mark.xfail(strict=True, reason="known core limit (issue #13 report): a stray point 1e9 "
                   "away leaves the others 1e-7 of their spacing in precision; near-collinear "
                   "points then give two parts touching along an edge")
def test_collinear_cluster_and_a_point_1e9_away_is_valid():
    pts = np.array([[0, 2], [1.5, 3.125], [3, 4.25], [0, 0], [1e9, 1e9]])
    g = Diagram(pts).reconstruct(1.3).geometry
    assert shapely.is_valid(g), shapely.is_valid_reason(g)


def test_points_on_a_ring_with_a_subnormal_edge_raise_no_overflow():
    # found by the property test above: |ab|^2 subnormal, a point far along it
    # (t overflows; clipped to the edge's end, the nearest point, as intended)
    from soid_geo.core.diagram import _points_on_ring

    ring = np.array([[0.0, 0.0], [2.3e-162, 0.0], [0.0, 1.0]])
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        on = _points_on_ring(np.array([[1e160, 0.0], [0.0, 0.5]]), ring, 1e-9)
    assert on.tolist() == [False, True]
