"""The repair window's cells: listed box by box or on a raster, against brute force."""

import numpy as np

from soid_geo.dask.local import _in_boxes


def _brute(cx, cy, lo, hi):
    inside = np.zeros(len(cx), dtype=bool)
    for ax, ay, bx, by in zip(lo[0], lo[1], hi[0], hi[1]):
        inside |= (cx >= ax) & (cx <= bx) & (cy >= ay) & (cy <= by)
    return inside


def test_in_boxes_both_ways_match_brute_force():
    rng = np.random.default_rng(3)
    ny = 500
    for _ in range(30):
        n = int(rng.integers(1, 400))
        cx = rng.integers(100, 100 + int(rng.integers(1, 60)), n)
        cy = rng.integers(200, 200 + int(rng.integers(1, 60)), n)
        m = int(rng.integers(1, 80))
        # boxes partly or wholly outside the points' cell range, many overlapping
        ax = rng.integers(60, 180, m)
        ay = rng.integers(160, 280, m)
        bx = ax + rng.integers(0, 40, m)
        by = ay + rng.integers(0, 40, m)
        lo, hi = (ax, ay), (bx, by)
        want = _brute(cx, cy, lo, hi)
        listed = _in_boxes(cx, cy, lo, hi, ny, 10**9)  # no bound: the cheaper way
        raster_cells = (cx.max() - cx.min() + 1) * (cy.max() - cy.min() + 1)
        raster = _in_boxes(cx, cy, lo, hi, ny, int(raster_cells))  # the raster, or listed
        np.testing.assert_array_equal(listed, want)
        np.testing.assert_array_equal(raster, want)


def test_in_boxes_listing_path_when_the_raster_is_far_larger():
    # points over 4000 x 4000 cells, a few small boxes: the raster (16M cells) is
    # over the bound, so a result at all means the boxes' cells were listed
    rng = np.random.default_rng(5)
    cx, cy = rng.integers(0, 4000, 3000), rng.integers(0, 4000, 3000)
    ax, ay = rng.integers(0, 4000, 6), rng.integers(0, 4000, 6)
    lo, hi = (ax, ay), (ax + 300, ay + 300)
    got = _in_boxes(cx, cy, lo, hi, 5000, 10**6)
    assert got is not None and got.any()
    np.testing.assert_array_equal(got, _brute(cx, cy, lo, hi))


def test_in_boxes_raster_path_is_taken_and_exact():
    # 200 overlapping wide boxes over a 30 x 30 raster: their summed cells
    # (some 200 * 900) exceed the bound, the raster (900 cells) does not
    rng = np.random.default_rng(4)
    cx = rng.integers(0, 30, 500)
    cy = rng.integers(0, 30, 500)
    lo = (rng.integers(-5, 10, 200), rng.integers(-5, 10, 200))
    hi = (lo[0] + 25, lo[1] + 25)
    cells = int(((np.minimum(hi[0], 29) - np.maximum(lo[0], 0) + 1)
                 * (np.minimum(hi[1], 29) - np.maximum(lo[1], 0) + 1)).sum())
    assert cells > 1000
    got = _in_boxes(cx, cy, lo, hi, 64, 1000)
    np.testing.assert_array_equal(got, _brute(cx, cy, lo, hi))
    assert _in_boxes(cx, cy, lo, hi, 64, 800) is None  # neither fits: the caller takes all
    assert not _in_boxes(cx, cy, (np.array([40]), np.array([0])),
                         (np.array([50]), np.array([5])), 64, 1000).any()
