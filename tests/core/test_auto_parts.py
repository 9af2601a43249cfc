"""How a part earns its place at mu="auto": gaps, bridges, specks (issue #12).

Two strips of uniform random points side by side, a gap between them a given
number of point spacings wide; two disks joined by a line of a few points.
The parts, the share of points covered and the status are asserted.  The
narrowest gap mu="auto" keeps open is a known limit (docs/method.md, "How a
part earns its place"): the strict xfail below turns into a failure the day
it is lifted, so the docs get updated with it.
"""

import numpy as np
import pytest
import shapely

from soid_geo import Diagram

from .helpers import check_reconstruction


def _strips(gap, seed, n=1600, length=40.0, width=10.0):
    """Two length x width strips of n/2 uniform points each, ``gap`` spacings apart."""
    rng = np.random.default_rng(seed)
    spacing = np.sqrt(2 * length * width / n)
    off = width + gap * spacing
    a = rng.uniform([0, 0], [length, width], (n // 2, 2))
    b = rng.uniform([0, off], [length, off + width], (n // 2, 2))
    return np.concatenate([a, b])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_strips_a_wide_gap_apart_are_two_parts(seed):
    pts = _strips(6.0, seed)
    d = Diagram(pts)
    r = d.reconstruct()
    check_reconstruction(d, r, pts)
    assert r.n_parts == 2 and r.status == "ok"
    assert r.covered >= 0.95
    # each strip is one part of its own: its points share one label
    lab = r.labels
    assert len(set(lab[:800][lab[:800] >= 0])) == 1 and len(set(lab[800:][lab[800:] >= 0])) == 1
    assert lab[0] != lab[-1]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_strips_four_spacings_apart_are_two_parts(seed):
    # Bridged on the plain 5th-neighbour scale (inflated 1.4x at the strips'
    # edges): the edge correction keeps a gap of 4 spacings open.
    pts = _strips(4.0, seed)
    d = Diagram(pts)
    r = d.reconstruct()
    check_reconstruction(d, r, pts)
    assert r.n_parts == 2 and r.status == "ok" and r.covered >= 0.95
    assert r.labels[0] != r.labels[-1]


@pytest.mark.parametrize("seed", [0, 2])
def test_strips_a_long_narrow_gap_apart_are_two_parts(seed):
    # The chosen mu bridges a gap of 3 spacings (edges that long enter inside
    # the strips too); the bridge is cut: its few closed edges are long for
    # the points, and most of the gap's edges are still open (core.bridges).
    pts = _strips(3.0, seed)
    d = Diagram(pts)
    r = d.reconstruct()
    check_reconstruction(d, r, pts)
    assert r.n_bridges == r.parameters["bridges_cut"] >= 1
    assert r.n_parts == 2 and r.status == "ok" and r.covered >= 0.95
    lab = r.labels
    assert len(set(lab[:800][lab[:800] >= 0])) == 1 and len(set(lab[800:][lab[800:] >= 0])) == 1
    assert lab[0] != lab[-1]
    # without the cut, the same mu joins them
    assert d.reconstruct(bridges=False).n_parts == 1


@pytest.mark.xfail(strict=True, reason="known limit: a gap of 3 spacings stays bridged in about "
                   "one seed of four (docs/method.md, 'Bridges across long gaps')")
def test_strips_a_long_narrow_gap_apart_are_two_parts_every_seed():
    assert Diagram(_strips(3.0, 1)).reconstruct().n_parts == 2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_uniform_blob_is_never_cut(seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 40, (2000, 2))
    r = Diagram(pts).reconstruct()
    assert r.n_parts == 1 and r.parameters["bridges_cut"] == 0 and r.status == "ok"


def test_a_cut_is_invariant_under_similarity():
    pts = _strips(3.0, 0)
    a = Diagram(pts).reconstruct()
    t = np.deg2rad(33.0)
    rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    b = Diagram(pts @ rot.T * 1e4 + [5e5, 6.7e6]).reconstruct()
    assert a.parameters["bridges_cut"] == b.parameters["bridges_cut"] >= 1
    assert a.n_parts == b.n_parts == 2
    assert (a.labels == b.labels).all()


def test_bridges_are_off_for_a_numeric_mu_and_checked():
    from soid_geo.core.errors import InvalidParameterError

    d = Diagram(_strips(3.0, 0))
    r = d.reconstruct()
    plain = d.reconstruct(r.mu, scale="knn", min_hole=8, min_points=10)
    assert plain.parameters["bridges"] is False and plain.n_parts == 1 and plain.n_bridges == 0
    assert d.reconstruct(1.0).n_bridges == 0
    again = d.reconstruct(r.mu, scale="knn", min_hole=8, min_points=10, bridges=True)
    assert shapely.equals_exact(r.geometry, again.geometry, 0.0)
    with pytest.raises(InvalidParameterError, match="bridges=True needs scale='knn'"):
        d.reconstruct(1.0, bridges=True)
    with pytest.raises(InvalidParameterError, match="bridges must be True or False"):
        d.reconstruct(bridges="yes")


def test_edge_correction_at_a_parts_edge_not_inside_nor_for_an_isolated_point():
    from soid_geo.core.robust import AUTO_EDGE_MAX, edge_correction, knn_radius

    rng = np.random.default_rng(0)
    pts = np.vstack([rng.uniform(0, 40, (1600, 2)), [[60.0, 20.0]], [[43.0, 20.0]]])
    d = Diagram(pts)
    gain, u, kth = edge_correction(d._full.cx)
    assert np.array_equal(kth, knn_radius(d._full.cx.xy))  # the scale from the same query
    xy = pts[d._full.vertex_input]
    dist = np.abs(xy - 20).max(axis=1)
    inside, edge = dist < 15, (dist > 19.5) & (dist <= 20)
    assert np.median(gain[inside]) < 0.1 < 0.2 < np.median(gain[edge])
    assert gain.max() <= AUTO_EDGE_MAX - 1
    # the isolated points' scales do not shrink, next to the edge or far off
    assert np.all(gain[xy[:, 0] > 42] == 0)
    # the empty side of the left edge's points is -x
    left = (xy[:, 0] < 0.5) & (np.abs(xy[:, 1] - 20) < 15)
    assert np.median(u[left].real) < -0.9
    r = d.reconstruct()
    assert r.n_outliers >= 1 and r.labels[-2] == -1  # the far one is left out


@pytest.mark.parametrize("k", [3, 8])
def test_two_clusters_bridged_by_a_few_points_stay_two(k):
    rng = np.random.default_rng(k)

    def disk(cx, n):
        t = rng.uniform(0, 2 * np.pi, n)
        rad = 10 * np.sqrt(rng.uniform(0, 1, n))
        return np.column_stack([cx + rad * np.cos(t), rad * np.sin(t)])

    bridge = np.column_stack([np.linspace(10, 20, k + 2)[1:-1], np.zeros(k)])
    pts = np.concatenate([disk(0.0, 800), disk(30.0, 800), bridge])
    d = Diagram(pts)
    r = d.reconstruct()
    check_reconstruction(d, r, pts)
    assert r.n_parts == 2 and r.status == "ok"
    # the disks' points are covered; the bridge's few points are not a part
    assert shapely.covers(r.geometry, shapely.points(pts[:1600])).mean() >= 0.95
    assert r.labels[0] != r.labels[800]


def test_the_accessor_says_the_bridges_cut():
    # The same count in the accessor's row as in the core's result (one
    # schema: core.schema's n_bridges); 0 for a numeric mu.  The CLI's and
    # QGIS's rows: tests/cli/test_cli.py, tests/qgis/test_outline.py.
    import geopandas as gpd

    pts = _strips(3.0, 0)
    want = Diagram(pts).reconstruct().n_bridges
    assert want >= 1
    gdf = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*pts.T), crs=None)
    assert int(gdf.soid.outline().n_bridges.iloc[0]) == want
    assert int(gdf.soid.outline(mu=1.0).n_bridges.iloc[0]) == 0


@pytest.mark.parametrize("seed", [0, 1])
def test_pieces_that_touch_along_ordinary_edges_are_joined_again(seed):
    # A cut's pieces are checked once more (core.bridges._rejoin): two halves
    # of one uniform blob meet along edges of ordinary length and are one
    # piece again; the two strips a bridge joined meet along long ones only.
    from soid_geo.core.bridges import BRIDGE_TOUCH, _edge_table, _rejoin

    rng = np.random.default_rng(seed)
    blob = Diagram(rng.uniform(0, 40, (2000, 2)))
    strips = Diagram(_strips(3.0, 0))
    for d, joins in ((blob, 1), (strips, 0)):
        mu, _, _ = d.auto()
        cx = d._robust_view().cx
        table = _edge_table(cx)
        # the halves: below / above the middle of the points' y range
        y = cx.xy[:, 1]
        own = np.where(y < 0.5 * (y.min() + y.max()), 0, 1)
        out, n = _rejoin(cx, mu, own, table, cx.face_mu <= mu, BRIDGE_TOUCH)
        assert n == joins
        if joins:
            assert len(np.unique(out)) == 1
        else:
            assert (out == own).all()
