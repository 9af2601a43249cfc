"""The quality benchmark's harness (benchmarks/quality) computes its scores right.

Small and fast: built regions only (no download), soid, shapely and plain
callables; the peers of the optional extra are not needed here.
"""

import numpy as np
import pytest
import shapely

from benchmarks.quality import PROCESSES, iou, region, run, sample, score, summary
from benchmarks.quality.methods import _AlphaTest
from benchmarks.quality.regions import topology


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    # run() caches samples: keep them out of the repository's .cache/ here
    monkeypatch.setenv("SOID_QUALITY_CACHE", str(tmp_path))


def test_iou_known_values():
    sq = shapely.box(0, 0, 2, 2)
    assert iou(sq, sq) == 1.0
    # shifted by half its width: intersection 2, union 6
    assert iou(sq, shapely.affinity.translate(sq, 1, 0)) == pytest.approx(1 / 3)
    # shifted by a quarter in x and in y: intersection 1.5 * 1.5, union 8 - 2.25
    assert iou(sq, shapely.affinity.translate(sq, 0.5, 0.5)) == pytest.approx(2.25 / 5.75)
    assert iou(sq, shapely.box(5, 5, 6, 6)) == 0.0
    assert iou(None, sq) == 0.0


def test_score_counts_parts_holes_coverage_outliers():
    truth = shapely.MultiPolygon([
        shapely.box(0, 0, 4, 4).difference(shapely.box(1, 1, 2, 2)),
        shapely.box(10, 0, 12, 2),
    ])
    xy = np.array([[0.5, 0.5], [3, 3], [11, 1], [4, 4], [50, 50], [-30, 0]])
    out = np.array([False, False, False, False, True, True])
    s = score(truth, truth, xy, out)
    assert s["iou"] == 1.0 and s["parts"] == 2 and s["holes"] == 1
    assert s["parts_right"] and s["holes_right"]
    assert s["covered"] == 1.0  # (4, 4) is on the boundary: covered
    assert s["outliers_out"] == 1.0 and s["n_outliers"] == 2
    # one part only, its hole filled, one outlier inside
    g = shapely.Polygon(shapely.box(-31, -1, 4, 4).exterior)
    s = score(g, truth, xy, out)
    assert s["parts"] == 1 and s["holes"] == 0 and not s["parts_right"]
    assert s["covered"] == pytest.approx(3 / 4)
    assert s["outliers_out"] == pytest.approx(1 / 2)
    assert s["iou"] == pytest.approx(15 / (175 + 19 - 15))
    # a failed method: no region
    s = score(None, truth, xy, out)
    assert s["iou"] == 0.0 and s["covered"] == 0.0 and s["outliers_out"] == 1.0


@pytest.mark.parametrize("process", PROCESSES)
def test_processes_sample_the_region(process):
    truth, _ = region("bench")
    xy, out = sample(process, truth, 400, seed=1)
    again, _ = sample(process, truth, 400, seed=1)
    assert np.array_equal(xy, again)  # reproducible
    inside = shapely.contains_xy(truth, xy[:, 0], xy[:, 1])
    assert inside[~out].all()
    assert not inside[out].any()
    if process == "outliers":
        assert out.sum() == 4
        assert shapely.distance(truth, shapely.points(xy[out])).min() > 0.25 * np.sqrt(truth.area)
    else:
        assert not out.any()
    if process == "geocoded":
        assert 1 - len(np.unique(xy, axis=0)) / len(xy) >= 0.3
    if process == "gradient":
        x0, y0, x1, y1 = truth.bounds
        w = (x1 - x0) / 4
        west = truth.intersection(shapely.box(x0, y0, x0 + w, y1))
        east = truth.intersection(shapely.box(x1 - w, y0, x1, y1))
        dens_w = (xy[:, 0] < x0 + w).sum() / west.area
        dens_e = (xy[:, 0] > x1 - w).sum() / east.area
        assert dens_e / dens_w > 3  # about 7 expected (1 + 19 * 7/8) / (1 + 19 / 8)
    if process == "blue_noise":
        assert 300 < len(xy) < 500


def test_run_scores_methods_on_a_tiny_case():
    truth, _ = region("archipelago")
    rows = run(
        {"truth": lambda xy: truth,
         "hull": lambda xy: shapely.convex_hull(shapely.multipoints(xy)),
         "fails": lambda xy: 1 / 0},
        processes=["uniform", "outliers"], sizes=[300], seeds=[0], regions=["archipelago"],
        progress=False,
    )
    assert len(rows) == 6
    t = rows[rows["method"] == "truth"]
    assert t["iou"].to_numpy() == pytest.approx(1.0, abs=1e-12)
    assert t["parts_right"].all() and t["holes_right"].all()
    assert (t["covered"] == 1.0).all()
    assert t.loc[t["process"] == "outliers", "outliers_out"].item() == 1.0
    h = rows[rows["method"] == "hull"].set_index("process")
    hull_iou = iou(shapely.convex_hull(shapely.multipoints(
        sample("uniform", truth, 300, 0)[0])), truth)
    assert h.loc["uniform", "iou"] == pytest.approx(hull_iou)
    assert h.loc["outliers", "outliers_out"] == 0.0
    f = rows[rows["method"] == "fails"]
    assert f["status"].str.startswith("error: ZeroDivisionError").all()
    assert (f["iou"] == 0).all()
    s = summary(rows, by=None).set_index("method")
    assert s.loc["truth", "iou"] == pytest.approx(1.0, abs=1e-12)
    assert s.loc["truth", "parts_right"] == 1.0
    assert s.loc["fails", "failed"] == 2


def test_soid_runs_in_the_harness_with_fixed_mu_family():
    rows = run(["soid_auto", "soid_fixed"], processes=["blue_noise"], sizes=[500], seeds=[0],
               regions=["bench"], progress=False)
    assert set(rows["method"]) == {"soid_auto", *(f"soid_mu={m:g}" for m in
                                                  (1, 1.25, 1.5, 2, 3, 5, 8))}
    assert (rows["status"] == "ok").all()
    # on blue noise mu = 1 is the paper's regime: the region's two parts
    one = rows[rows["method"] == "soid_mu=1"].iloc[0]
    assert one["parts"] == topology(region("bench")[0])[0] and one["iou"] > 0.8
    best = summary(rows, by=None).set_index("method").loc["soid_best_fixed", "iou"]
    assert best == rows[rows["method"].str.startswith("soid_mu=")]["iou"].max()


def test_alphashape_fix_criterion_matches_the_union_of_triangles():
    # The vectorised stand-in for alphashape's _testalpha: one Polygon holding every point.
    rng = np.random.default_rng(3)
    xy = np.concatenate([rng.uniform(0, 1, (80, 2)), rng.uniform(3, 4, (40, 2))])
    xy = np.concatenate([xy, xy[:10]])  # exact duplicates
    test = _AlphaTest(xy)
    for radius in (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0):
        keep = test.radius < radius
        tris = shapely.polygons(_tri_coords(xy, test.simplices[keep]))
        union = shapely.union_all(tris)
        expected = (union.geom_type == "Polygon"
                    and shapely.intersects_xy(union, xy[:, 0], xy[:, 1]).all())
        assert test(1 / radius) == expected, radius
    assert not test(test.upper)  # the bracket the optimiser starts from fails
    assert test(0.0)


def _tri_coords(xy, simplices):
    return xy[simplices] if len(simplices) else np.empty((0, 3, 2))


def test_resolvable_runs_are_those_whose_narrowest_gap_is_a_spacing_or_more():
    import pandas as pd

    from benchmarks.quality.parts import RESOLVABLE, gap_over_spacing, resolvable

    geom, _ = region("archipelago")
    parts = list(shapely.get_parts(geom))
    gap = min(p.distance(q) for i, p in enumerate(parts) for q in parts[i + 1:])
    # the n at which the gap is exactly RESOLVABLE spacings; a quarter of it: half as many
    n_edge = geom.area * (RESOLVABLE / gap) ** 2
    assert gap_over_spacing("archipelago", 1000) == pytest.approx(gap / np.sqrt(geom.area / 1000))
    assert gap_over_spacing("archipelago", 4000) == pytest.approx(
        2 * gap_over_spacing("archipelago", 1000))
    df = pd.DataFrame({"region": ["archipelago", "archipelago", "bench"],
                       "n": [int(n_edge / 4), int(n_edge * 4) + 1, int(n_edge / 4)]})
    got = resolvable(df)
    assert not got[0] and got[1]
    assert got[2] == (gap_over_spacing("bench", int(n_edge / 4)) >= RESOLVABLE)


def test_uniform_points_leave_corridors_about_one_spacing_wide():
    # the reading behind parts.RESOLVABLE (docs/method.md): by chance alone an
    # empty corridor near 1.1 spacings wide crosses a square of uniform points,
    # never one of 2 spacings, always one of half a spacing
    from benchmarks.quality.corridors import crossing_width

    widths = [crossing_width(side=40, seed=s, step=0.2) for s in range(3)]
    assert all(0.8 < w < 1.5 for w in widths), widths
