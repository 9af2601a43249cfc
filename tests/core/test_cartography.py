"""Grown and smoothed outlines (issue #18): valid, same parts and holes, covering, unbiased.

Every check runs GEOS (shapely) on the core's numpy output: the core itself
never imports shapely for this.
"""

import importlib.util

import numpy as np
import pytest
import shapely
from soid_geo.errors import InvalidParameterError

from soid_geo import Diagram, outline
from soid_geo.core.cartography import (
    FlatRings,
    crossing_segments,
    nesting_changed,
    parse_grow,
    parse_smooth,
)
from soid_geo.sampling import poisson_disk
from tests.conftest import REPO

#: Area of the paper's Fig. 7 region f <= 0 in [-1.6, 2.4]^2 (contour traced
#: on a 2001^2 grid by benchmarks/paper/common.py: 4.1761).
TRUE_AREA = 4.176


def _common():
    path = REPO / "benchmarks" / "paper" / "common.py"
    spec = importlib.util.spec_from_file_location("fig7_common", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fig7():
    """Fig. 7 samples (maximal Poisson-disk, seed 0) at the three radii of the goal."""
    c = _common()
    out = {}
    for r in (0.005, 0.01, 0.02):
        pts = c.to_square(poisson_disk(r, (0.0, 0.0, 1.0, 1.0), seed=0))
        out[r] = pts[c.quartic(pts[:, 0], pts[:, 1]) <= 0]
    return out


def _check(rec, pts, out, *, half=False):
    """The properties #18 asks of every cartographic outline."""
    geom = out.geometry
    assert geom.is_valid, shapely.is_valid_reason(geom)
    polys = list(geom.geoms)
    assert len(polys) == rec.n_parts
    assert [len(p.interiors) for p in polys] == [len(part) - 1 for part in rec.rings]
    cov = np.flatnonzero(rec.labels >= 0)
    # Every covered point is covered by its own part.
    for pid, poly in enumerate(polys):
        mine = cov[rec.labels[cov] == pid]
        assert shapely.covers(poly, shapely.points(pts[mine])).all(), pid
    if half:
        # At most half the exact vertices in all (tiny holes keep 3 of 4, so
        # the larger rings give up more).
        lens = np.array([len(r) for part in rec.rings for r in part])
        assert out.n_vertices <= lens.sum() // 2, (out.n_vertices, lens.sum())


@pytest.mark.parametrize("r", [0.005, 0.01, 0.02])
def test_fig7_grown_area_within_3_percent(fig7, r):
    pts = fig7[r]
    rec = Diagram(pts).reconstruct(1.0)
    exact = rec.geometry.area / TRUE_AREA
    out = rec.cartographic(grow=True)
    ratio = out.geometry.area / TRUE_AREA
    assert abs(ratio - 1) < 0.03, (exact, ratio)
    assert exact < 0.975  # the bias being removed is real
    assert rec.n_parts == 2 and rec.n_holes == 0
    _check(rec, pts, out)
    # Grown contains the exact outline.
    assert out.geometry.buffer(1e-12).covers(rec.geometry)


@pytest.mark.parametrize("r", [0.01, 0.02])
def test_fig7_smooth_and_both(fig7, r):
    pts = fig7[r]
    rec = Diagram(pts).reconstruct(1.0)
    sm = rec.cartographic(smooth=True)
    _check(rec, pts, sm, half=True)
    both = rec.cartographic(grow=True, smooth=True)
    _check(rec, pts, both, half=True)
    assert abs(both.geometry.area / TRUE_AREA - 1) < 0.03
    n_exact = sum(len(x) for part in rec.rings for x in part)
    assert sm.n_vertices <= n_exact // 2 and both.n_vertices <= n_exact // 2
    # Smoother: the total turning along the boundary drops.
    def turning(parts):
        tot = 0.0
        for part in parts:
            for ring in part:
                d = np.diff(np.vstack([ring, ring[:2]]), axis=0)
                ang = np.arctan2(d[:, 1], d[:, 0])
                tot += np.abs((np.diff(ang) + np.pi) % (2 * np.pi) - np.pi).sum()
        return tot
    exact_parts = [[pts[x] for x in part] for part in rec.rings]
    assert turning(sm.parts) < 0.6 * turning(exact_parts)


@pytest.mark.parametrize("name, mu", [("ALIEN", 1.0), ("CAT", "auto"), ("DOLPHIN", 1.0)])
def test_dotpatterns_keep_parts_holes_and_cover(dotpatterns, name, mu):
    """Holes, several parts, and (at mu = 1) pinches and 3- and 4-vertex holes."""
    pts = dotpatterns(name)
    d = Diagram(pts)
    rec = d.reconstruct(mu)
    for kw in (dict(grow=True), dict(smooth=True), dict(grow=True, smooth=True),
               dict(grow="1x", smooth=2.0)):
        out = rec.cartographic(**kw)
        _check(rec, d.points, out, half="smooth" in kw)


def test_clustered_points_at_auto_mu():
    """A Thomas cluster process (what users' layers look like) at mu = "auto"."""
    rng = np.random.default_rng(3)
    parents = rng.random((60, 2)) * [10.0, 4.0]
    kids = np.repeat(parents, rng.poisson(25, len(parents)), axis=0)
    pts = kids + rng.normal(scale=0.25, size=kids.shape)
    ring = np.hypot(pts[:, 0] - 5, pts[:, 1] - 2)
    pts = pts[(ring > 1.0) | (pts[:, 0] < 2)]  # a hole where points were taken out
    d = Diagram(pts)
    rec = d.reconstruct("auto")
    assert rec.n_parts >= 1
    for kw in (dict(smooth=True), dict(grow=True, smooth=True)):
        _check(rec, d.points, rec.cartographic(**kw), half=True)


def test_random_sets_stay_valid():
    """Random, integer-grid (cocircular, collinear) and ring-shaped sets at several mu."""
    rng = np.random.default_rng(7)
    checked = 0
    for i in range(4):
        m = int(rng.integers(20, 200))
        kind = i % 4
        if kind == 0:
            p = rng.random((m, 2))
        elif kind == 1:
            p = rng.integers(0, 8, (m, 2)).astype(float)
        elif kind == 2:
            p = np.mgrid[0:9, 0:7].reshape(2, -1).T.astype(float)
            p = p[rng.random(len(p)) < 0.8]
        else:
            t = rng.random(m) * 2 * np.pi
            rad = 1 + 0.3 * rng.random(m)
            p = np.column_stack([rad * np.cos(t), rad * np.sin(t)])
        d = Diagram(p)
        for mu in (1.0, 1.3):
            rec = d.reconstruct(mu)
            if rec.n_parts == 0:
                continue
            for kw in (dict(grow=True), dict(smooth=True), dict(grow=0.3, smooth=2.0)):
                _check(rec, d.points, rec.cartographic(**kw))
                checked += 1
    assert checked > 15


def test_gap_caps_the_offset_parts_never_merge():
    """Two grid blocks 2.5 apart, grown by 5: still two parts, 0.1 of the gap left."""
    a = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
    pts = np.vstack([a, a + [7.5, 0]])
    rec = Diagram(pts).reconstruct(1.0)
    assert rec.n_parts == 2
    out = rec.cartographic(grow=5.0)
    p0, p1 = out.geometry.geoms
    assert out.geometry.is_valid and p0.distance(p1) >= 0.1 * 2.5 - 1e-9
    assert out.info["n_capped"] > 0


def test_hole_never_closes():
    """A grid with a 3 x 3 hole: a large grow shrinks the hole, never closes it."""
    g = np.mgrid[0:12, 0:12].reshape(2, -1).T.astype(float)
    g = g[~((g[:, 0] >= 4) & (g[:, 0] <= 7) & (g[:, 1] >= 4) & (g[:, 1] <= 7))]
    rec = Diagram(g).reconstruct(1.0)
    assert rec.n_holes == 1
    for kw in (dict(grow=10.0), dict(grow=10.0, smooth=3.0)):
        out = rec.cartographic(**kw)
        poly = out.geometry.geoms[0]
        assert out.geometry.is_valid and len(poly.interiors) == 1
        assert shapely.Polygon(poly.interiors[0]).area > 0.5


def test_grid_grows_to_its_cells():
    """A unit grid's points each own one unit cell: grown, the area is the cell count."""
    g = np.mgrid[0:10, 0:10].reshape(2, -1).T.astype(float)
    assert outline(g, mu=1.0).area == 81.0
    assert outline(g, mu=1.0, grow=True).area == pytest.approx(100.0)
    assert outline(g, mu=1.0, grow="0.5x").area == pytest.approx(100.0)
    assert outline(g, mu=1.0, grow=0.25).area == pytest.approx(9.5**2)


def test_options_and_their_errors():
    assert parse_grow(None) is None and parse_smooth(False) is None
    assert parse_grow("auto") == ("auto", 1.0) and parse_grow("2X") == ("spacing", 2.0)
    for bad in (-1.0, "far", float("nan"), [1]):
        with pytest.raises(InvalidParameterError, match="grow must be"):
            parse_grow(bad)
    for bad in (0, -2, "smooth", float("inf")):
        with pytest.raises(InvalidParameterError, match="smooth must be"):
            parse_smooth(bad)


def test_crossing_and_nesting_tests():
    bow = FlatRings([[0, 0], [1, 1], [1, 0], [0, 1]], [4], [0], [False])
    assert crossing_segments(bow).any()
    square = FlatRings([[0, 0], [4, 0], [4, 4], [0, 4], [1, 1], [2, 1], [1, 2]], [4, 3],
                       [0, 1], [False, False])
    assert not crossing_segments(square).any()
    moved = square.xy.copy()
    moved[4:] += 10  # the small ring leaves the big one without crossing it
    assert nesting_changed(square, square.xy, square, moved).all()
    assert not nesting_changed(square, square.xy, square, square.xy).any()
