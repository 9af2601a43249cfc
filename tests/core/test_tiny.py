"""Hand-made cases where the right answer is known exactly."""

import numpy as np
import pytest
import shapely

import soid_geo
from soid_geo import Diagram

from .helpers import check_reconstruction, hexdist, lattice


def test_triangle_kept_at_mu_1():
    pts = np.array([[0.0, 0.0], [4.0, 0.0], [1.0, 3.0]])
    d = Diagram(pts)
    r = d.reconstruct(1.0)
    g = check_reconstruction(d, r, pts)
    assert r.n_parts == 1 and r.n_holes == 0
    assert g.area == pytest.approx(6.0)
    assert (r.labels == 0).all()
    assert d.spectrum().shape == (1,)


def test_square():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    d = Diagram(pts)
    assert d.critical_mu == pytest.approx(np.sqrt(2) / 2)
    r = d.reconstruct(1.0)
    assert check_reconstruction(d, r, pts).area == pytest.approx(1.0)
    # Below the diagonal's threshold nothing is kept and every point is reported.
    low = d.reconstruct(0.6)
    assert low.n_parts == 0 and low.irregularities["n_uncov"] == 4
    assert (low.labels == -1).all()
    assert low.geometry.is_empty


def test_two_clusters_two_parts():
    g = np.mgrid[0:5, 0:5].reshape(2, -1).T.astype(float)
    pts = np.vstack([g, g + [20.0, 3.0]])
    d = Diagram(pts)
    r = d.reconstruct(1.0)
    check_reconstruction(d, r, pts)
    assert r.n_parts == 2 and r.n_holes == 0
    assert set(r.labels[:25]) != set(r.labels[25:])
    assert len(set(r.labels[:25])) == 1 and len(set(r.labels[25:])) == 1
    assert d.auto_mu() == 1.0


def test_annulus_one_hole():
    g = np.mgrid[0:12, 0:12].reshape(2, -1).T.astype(float)
    hole = (g[:, 0] >= 4) & (g[:, 0] <= 7) & (g[:, 1] >= 4) & (g[:, 1] <= 7)
    pts = g[~hole]
    d = Diagram(pts)
    r = d.reconstruct(1.0)
    geom = check_reconstruction(d, r, pts)
    assert r.n_parts == 1 and r.n_holes == 1
    # The hole is the 5x5 square with its corners cut by grid diagonals.
    assert geom.area == pytest.approx(121.0 - 25.0 + 4 * 0.5)
    # Numeric mu never drops a hole, auto mu keeps a true (large) one.
    assert d.reconstruct("auto").n_holes == 1
    # Far above, the hole closes.
    assert d.reconstruct(10.0).n_holes == 0


def test_bowtie_two_parts_touching_at_a_point():
    pts = np.array([[0.0, 0.0], [-1.0, -0.4], [-1.0, 0.4], [1.0, -0.4], [1.0, 0.4]])
    d = Diagram(pts)
    r = d.reconstruct(1.0)
    g = check_reconstruction(d, r, pts)
    assert r.n_parts == 2 and r.n_holes == 0
    assert r.irregularities["n_nonman"] == 1
    assert r.irregularities["nonmanifold_vertices"].tolist() == [0]
    # The shared point gets the lower part id.
    assert r.labels[0] == 0
    assert g.geoms[0].touches(g.geoms[1])
    whole = d.reconstruct(1.3)
    assert whole.n_parts == 1 and whole.irregularities["n_nonman"] == 0


def test_c_whose_tips_touch_becomes_shell_plus_touching_hole():
    ij = [(i, j) for i in range(-3, 4) for j in range(-3, 4) if 1 <= hexdist(i, j) <= 2]
    ij.remove((-2, 0))
    pts = lattice(ij)
    d = Diagram(pts)
    r = d.reconstruct(0.6)
    g = check_reconstruction(d, r, pts)
    assert r.n_parts == 1 and r.n_holes == 1
    shell, hole = r.rings[0]
    touching = set(shell.tolist()) & set(hole.tolist())
    assert len(touching) == 1
    assert r.irregularities["nonmanifold_vertices"].tolist() == list(touching)
    # One ring through the pinch twice would be invalid; ours is valid.
    assert shapely.is_valid(g)
    assert len(set(shell.tolist())) == len(shell)


def test_free_edge_reported_and_never_followed():
    tri = lattice([(0, 0), (1, 0), (0, 1)])
    tail = np.array([[2.0, 0.0], [3.0, 0.0]])
    pts = np.vstack([tri, tail])
    d = Diagram(pts)
    r = d.reconstruct(0.6)
    check_reconstruction(d, r, pts)
    assert r.n_parts == 1
    assert r.irregularities["n_free"] == 2
    edges = {tuple(sorted(e)) for e in r.irregularities["free_edges"].tolist()}
    assert edges == {(1, 3), (3, 4)}
    assert sorted(r.irregularities["uncovered_points"].tolist()) == [3, 4]
    assert (r.labels[[3, 4]] == -1).all()
    assert r.geometry.area == pytest.approx(np.sqrt(3) / 4)


def test_duplicates_merged_and_share_label():
    g = np.mgrid[0:4, 0:4].reshape(2, -1).T.astype(float)
    pts = np.vstack([g, g[:5]])
    d = Diagram(pts)
    r = d.reconstruct(1.0)
    assert r.geometry.area == pytest.approx(9.0)
    assert (r.labels[16:] == r.labels[:5]).all()
    assert (r.labels >= 0).all()


def test_snap_merges_near_duplicates():
    rng = np.random.default_rng(3)
    ij = [(i, j) for i in range(-8, 9) for j in range(-8, 9)]
    blue = lattice(ij) + rng.uniform(-0.15, 0.15, (len(ij), 2))
    pts = np.vstack([blue, blue[140] + 1e-4])
    unsnapped = Diagram(pts)
    # The near-duplicate's tiny radius opens a hole and leaves it uncovered at mu = 1.
    r = unsnapped.reconstruct(1.0)
    assert r.n_holes >= 1 and r.labels[-1] == -1
    assert unsnapped.critical_mu > 1.0
    snapped = Diagram(pts, snap=0.01)
    assert snapped.critical_mu < 1.0
    r = snapped.reconstruct(1.0)
    assert r.n_holes == 0
    assert r.labels[-1] == r.labels[140] == 0
    # The merged point takes the position of the first of the pair.


def test_utm_sized_coordinates_lose_no_precision():
    g = np.mgrid[0:20, 0:20].reshape(2, -1).T.astype(float)
    base = Diagram(g).reconstruct(1.0)
    far = Diagram(g * 0.5 + [500000.0, 6600000.0]).reconstruct(1.0)
    assert (base.n_parts, base.n_holes) == (far.n_parts, far.n_holes)
    assert far.geometry.area == pytest.approx(base.geometry.area * 0.25)


def test_new_mu_does_not_retriangulate(monkeypatch):
    pts = np.random.default_rng(0).random((300, 2))
    d = Diagram(pts)
    d.reconstruct("auto")  # builds the outlier-free view, once
    import soid_geo.core.complex as complex_module

    def boom(*args, **kwargs):
        raise AssertionError("triangulated again")

    monkeypatch.setattr(complex_module, "triangulate", boom)
    for mu in (0.8, 1.0, 1.3, "auto"):
        d.reconstruct(mu)
    d.profile([1.0, 2.0])


def test_outline_shorthand_equals_diagram():
    pts = np.random.default_rng(1).random((200, 2))
    a = soid_geo.outline(pts, mu=1.2)
    b = Diagram(pts).reconstruct(1.2).geometry
    assert a.equals(b)


def test_profile_counts_match_reconstructions():
    pts = np.random.default_rng(2).random((400, 2))
    d = Diagram(pts)
    mus = [0.9, 1.0, 1.1, 1.5]
    prof = d.profile(mus)
    for i, mu in enumerate(prof["mu"]):
        r = d.reconstruct(mu)
        assert prof["n_parts"][i] == r.n_parts
        assert prof["n_holes"][i] == r.n_holes
        assert prof["n_free"][i] == r.irregularities["n_free"]
        assert prof["n_uncov"][i] == r.irregularities["n_uncov"]
        assert prof["area"][i] == pytest.approx(r.geometry.area)
    default = d.profile()
    assert np.all(np.diff(default["mu"]) > 0)
    assert np.all(np.diff(default["area"]) >= -1e-12)
