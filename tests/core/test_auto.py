"""mu="auto" on the point processes real layers come as (issue #12).

A region of three parts (a disk with a hole, a dumbbell whose lobes meet at
a thin neck, a square island) sampled six ways; the topology, the share of
in-region points covered and the outliers left out are asserted for each.
"""

import numpy as np
import pytest
import shapely

from soid_geo import Diagram
from soid_geo.core.robust import MU_RULES, STATUSES
from soid_geo.sampling import poisson_disk_in

from .helpers import check_reconstruction


def _region():
    disk = shapely.Point(0, 0).buffer(10, 48).difference(shapely.Point(2, 1).buffer(3, 24))
    lobes = [shapely.Point(22, 6).buffer(4.5, 24), shapely.Point(22, -8).buffer(4.5, 24)]
    dumbbell = shapely.union_all(lobes + [shapely.box(20.8, -4, 23.2, 2)])
    island = shapely.box(-4, 14, 0, 18)
    return shapely.MultiPolygon([disk, dumbbell, island])


REGION = _region()
TRUE_PARTS, TRUE_HOLES = 3, 1


def _uniform(rng, n, weight=None):
    x0, y0, x1, y1 = REGION.bounds
    out = np.zeros((0, 2))
    while len(out) < n:
        p = np.column_stack([rng.uniform(x0, x1, 4 * n), rng.uniform(y0, y1, 4 * n)])
        p = p[shapely.contains_xy(REGION, p[:, 0], p[:, 1])]
        if weight is not None:
            p = p[rng.uniform(0, 1, len(p)) < weight(p)]
        out = np.concatenate([out, p])
    return out[:n]


def sample(process, n=1500, seed=0):
    """Points of one process, and which of them are gross outliers."""
    rng = np.random.default_rng(seed)
    outlier = np.zeros(n, dtype=bool)
    if process == "uniform":
        pts = _uniform(rng, n)
    elif process == "thomas":
        parents = _uniform(rng, n // 15)
        kids = parents[rng.integers(0, len(parents), 3 * n)] + rng.normal(0, 1.0, (3 * n, 2))
        pts = kids[shapely.contains_xy(REGION, kids[:, 0], kids[:, 1])][:n]
    elif process == "gradient":  # 20x from west to east
        x0, x1 = REGION.bounds[0], REGION.bounds[2]
        pts = _uniform(rng, n, lambda p: (1 + 19 * (p[:, 0] - x0) / (x1 - x0)) / 20)
    elif process == "streets":  # geocoded to a street grid, 30 % stacked duplicates
        base = _uniform(rng, int(0.7 * n))
        horiz = rng.uniform(size=len(base)) < 0.5
        q = base.copy()
        q[horiz, 1] = np.round(base[horiz, 1] / 1.2) * 1.2
        q[horiz, 0] = np.round(base[horiz, 0] / 0.15) * 0.15
        q[~horiz, 0] = np.round(base[~horiz, 0] / 1.2) * 1.2
        q[~horiz, 1] = np.round(base[~horiz, 1] / 0.15) * 0.15
        pts = np.concatenate([q, q[rng.integers(0, len(q), n - len(q))]])
    elif process == "outliers":  # 1 % gross outliers scattered far outside
        k = n // 100
        far = []
        while len(far) < k:
            c = rng.uniform(-120, 140, (2, 2 * k)).T
            far.extend(c[~shapely.contains_xy(REGION.buffer(15), c[:, 0], c[:, 1])])
        pts = np.concatenate([_uniform(rng, n - k), np.array(far[:k])])
        outlier[n - k :] = True
    elif process == "bluenoise":  # maximal Poisson disk: the paper's regime
        pts = poisson_disk_in(REGION, np.sqrt(0.697 * REGION.area / n), seed=seed)
        outlier = np.zeros(len(pts), dtype=bool)
    return pts, outlier


PROCESSES = ["uniform", "thomas", "gradient", "streets", "outliers", "bluenoise"]


@pytest.mark.parametrize("process", PROCESSES)
def test_auto_outlines_the_region(process):
    pts, outlier = sample(process)
    d = Diagram(pts)
    r = d.reconstruct()  # mu="auto" is the default
    assert r.auto and r.status == "ok", r.warnings
    assert r.mu_rule in MU_RULES and r.mu_rule != "given"
    assert r.n_holes == TRUE_HOLES
    # A Thomas layer may leave one cluster apart (3 of 8 seeds do).
    assert abs(r.n_parts - TRUE_PARTS) <= (1 if process == "thomas" else 0)
    g = check_reconstruction(d, r, pts)
    iou = shapely.intersection(g, REGION).area / shapely.union(g, REGION).area
    # Clustered points do not fill their region: the bar is lower there.
    assert iou > (0.75 if process == "thomas" else 0.85)
    inside = shapely.contains_xy(REGION, pts[:, 0], pts[:, 1])
    assert (r.labels[inside] >= 0).mean() >= 0.95
    assert r.covered == pytest.approx((r.labels >= 0).mean())
    if outlier.any():
        assert (r.labels[outlier] == -1).all()
        assert set(np.flatnonzero(outlier)) <= set(r.outliers.tolist())
        assert r.n_outliers == len(r.outliers) >= outlier.sum()


def test_paper_regime_keeps_the_paper_rule():
    pts, _ = sample("bluenoise")
    d = Diagram(pts)
    r = d.reconstruct("auto")
    assert (r.mu_rule, r.scale) == ("regular", "nn")
    assert r.mu == d.auto_mu() <= 1.5
    same = d.reconstruct(r.mu, min_hole=8)
    assert shapely.equals_exact(r.geometry, same.geometry, 0.0)


def test_irregular_layers_use_the_robust_scale():
    pts, _ = sample("uniform")
    d = Diagram(pts)
    r = d.reconstruct("auto")
    assert r.scale == "knn" and r.mu_rule in ("stable", "filled")
    # The paper's rule would wait for the last isolated point.
    assert d.auto_mu() > 3 * r.mu
    # The automatic result is one numeric query on that scale (bridges cut).
    again = d.reconstruct(r.mu, scale="knn", min_hole=8, min_points=10, bridges=True)
    assert shapely.equals_exact(r.geometry, again.geometry, 0.0)
    assert (r.labels == again.labels).all()


def test_stacked_duplicates_change_nothing():
    pts, _ = sample("uniform", n=1000, seed=3)
    rng = np.random.default_rng(4)
    dup = pts[rng.integers(0, len(pts), 430)]  # 30 % of the layer stacked
    both = np.concatenate([pts, dup])
    a = Diagram(pts).reconstruct()
    b = Diagram(both).reconstruct()
    assert (a.mu, a.mu_rule) == (b.mu, b.mu_rule)
    assert shapely.equals(a.geometry, b.geometry)
    # A duplicate gets the label of the point it repeats.
    first = {tuple(p): lab for p, lab in zip(pts, b.labels[: len(pts)])}
    assert [first[tuple(p)] for p in dup] == b.labels[len(pts) :].tolist()


def test_scattered_outliers_are_left_out_and_labelled():
    pts, outlier = sample("outliers", n=3000, seed=5)
    # Scattered far outliers are each other's Delaunay neighbours: the
    # neighbour test alone misses them.
    d = Diagram(pts)
    assert not d.outliers[outlier].all()
    r = d.reconstruct()
    assert (r.labels[outlier] == -1).all()
    assert np.isin(np.flatnonzero(outlier), r.outliers).all()
    assert (r.labels[~outlier] >= 0).mean() >= 0.99
    assert not shapely.intersects(r.geometry, shapely.points(pts[outlier])).any()


def test_small_parts_are_outliers_real_islands_stay():
    rng = np.random.default_rng(6)
    main = rng.uniform(0, 20, (1500, 2))
    island = rng.uniform(30, 33, (40, 2))  # a real island: 40 points
    specks = rng.uniform(0, 1, (4, 2)) * 0.5 + [[45, 5]]  # 4 points far off
    pts = np.concatenate([main, island, specks])
    r = Diagram(pts).reconstruct()
    assert r.n_parts == 2
    assert (r.labels[-4:] == -1).all() and (r.labels[1500:1540] >= 0).all()
    assert set(range(1540, 1544)) <= set(r.outliers.tolist())


@pytest.mark.parametrize(
    ("case", "status"),
    [("few", "few_points"), ("dust", "shattered")],
)
def test_degenerate_choices_are_not_ok(case, status):
    rng = np.random.default_rng(7)
    if case == "few":
        pts = rng.uniform(0, 1, (12, 2))
    else:  # tight clumps of 7 points, far apart: parts of a few points each
        centres = rng.uniform(0, 1000, (150, 2))
        pts = (centres[:, None, :] + rng.normal(0, 0.5, (150, 7, 2))).reshape(-1, 2)
    r = Diagram(pts).reconstruct()
    assert r.status == status and r.status in STATUSES
    assert r.warnings
    assert shapely.is_valid(r.geometry)


@pytest.mark.parametrize(
    ("process", "mu", "status"),
    [("bluenoise", 1.0, "ok"), ("uniform", 1.0, "shattered"), ("uniform", 5.0, "ok"),
     ("thomas", 40.0, "near_hull"), ("outliers", 8.0, "near_hull"), ("bluenoise", 200.0,
                                                                     "near_hull")],
)
def test_numeric_mu_gets_an_honest_status(process, mu, status):
    pts, _ = sample(process, seed=3)
    r = Diagram(pts).reconstruct(mu)
    assert r.status == status, r.warnings
    assert bool(r.warnings) == (status != "ok")
    assert r.mu_rule == "given" and shapely.is_valid(r.geometry)


def test_numeric_mu_near_a_convex_hull_is_sound():
    # A disk sampled densely is its convex hull: near the hull, and right.
    rng = np.random.default_rng(5)
    pts = rng.uniform(-1, 1, (6000, 2))
    pts = pts[(pts**2).sum(axis=1) <= 1]
    r = Diagram(pts).reconstruct(50.0)
    assert r.n_parts == 1 and r.status == "ok"
    few = Diagram(pts[:8]).reconstruct(2.0)
    assert few.status == "few_points" and "too few" in few.warnings[0]


def test_numeric_mu_is_the_papers_diagram():
    pts, _ = sample("uniform", seed=8)
    d = Diagram(pts)
    before = d.reconstruct(1.0)
    d.reconstruct()  # the automatic choice caches its own scale: no effect on mu=1
    after = d.reconstruct(1.0)
    # The paper's diagram at mu=1 on uniform random points falls apart, and says so.
    assert (before.mu_rule, before.scale, before.status) == ("given", "nn", "shattered")
    assert shapely.equals_exact(before.geometry, after.geometry, 0.0)
    # mu=1 is the paper's threshold test on the nearest-neighbour radius.
    keep = d.face_mu <= 1.0
    assert len(before.kept_triangles) == keep.sum()
    tri = d.points[d.triangles[keep]]
    lengths = np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2)
    r = d.radii[d.triangles[keep]]
    assert (lengths <= 1.0 * (r + np.roll(r, -1, axis=1)) * (1 + 1e-12)).all()


@pytest.mark.parametrize("process", ["uniform", "streets", "outliers"])
def test_auto_is_invariant_under_similarity(process):
    pts, _ = sample(process, n=1200, seed=9)
    a = Diagram(pts).reconstruct()
    ang = 0.7
    rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    moved = (pts @ rot.T) * 1234.5 + [5.0e5, 4.2e6]
    b = Diagram(moved).reconstruct()
    assert (b.mu_rule, b.scale, b.n_parts, b.n_holes) == (a.mu_rule, a.scale, a.n_parts, a.n_holes)
    assert b.mu == pytest.approx(a.mu, rel=1e-9)
    assert b.n_outliers == a.n_outliers
    # The same points in the same parts (part ids may be numbered alike).
    assert (b.labels == a.labels).mean() > 0.999


def test_leave_out_is_the_diagram_of_the_others():
    pts, _ = sample("uniform", n=800, seed=4)
    extra = np.array([[np.nan, np.nan], [1e30, 0.0], [3.0, 2.0]])  # the last one inside
    d = Diagram(np.vstack([pts, extra]), leave_out=np.r_[np.zeros(len(pts), bool), [1, 1, 1]])
    ref = Diagram(pts)
    for mu in ("auto", 3.0):
        a, b = d.reconstruct(mu), ref.reconstruct(mu)
        assert shapely.equals_exact(a.geometry, b.geometry, 0.0)
        assert (a.labels[-3:] == -1).all() and (a.labels[:-3] == b.labels).all()
        assert set(range(len(pts), len(pts) + 3)) <= set(a.outliers.tolist())


def test_well_spread_layer_with_a_late_irregularity_settles_on_the_papers_radius():
    # Blue noise plus a thin tail of points in a line: every point but the tail is
    # covered by mu=1.5, yet the first regular mu waits for the tail (above 5).
    disk = shapely.Point(0, 0).buffer(10, 64)
    pts = poisson_disk_in(disk, 0.5, seed=1)
    tail = np.column_stack([10.3 + 0.55 * np.arange(8), np.zeros(8)])
    d = Diagram(np.vstack([pts, tail]))
    assert d.auto_mu() > 3
    r = d.reconstruct()
    assert (r.mu_rule, r.scale, r.status) == ("settled", "nn", "ok")
    assert 1.0 <= r.mu < 1.5 and (r.n_parts, r.n_holes) == (1, 0)
    own = Diagram(pts).reconstruct()  # the disk alone: the paper's rule
    assert own.mu_rule == "regular"
    assert r.geometry.symmetric_difference(own.geometry).area < 0.01 * disk.area
    assert (r.labels[: len(pts)] >= 0).all()


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3, 1e6])
def test_a_numeric_mu_status_does_not_depend_on_the_units(scale):
    # The share of the hull is a ratio of areas in one frame: three blobs are a sound
    # region at mu=3 and span the empty space between them at mu=20, in any units.
    rng = np.random.default_rng(0)
    blobs = np.vstack([rng.normal(0, 1, (800, 2)) + c for c in ([0, 0], [12, 0], [6, 10])])
    d = Diagram(blobs * scale + [3e5 * scale, 0])
    assert d.reconstruct(3.0).status == "ok"
    assert d.reconstruct(20.0).status == "near_hull"
