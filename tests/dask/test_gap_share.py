"""The status's gap share from bucketed areas (no gathering) is the core's share."""

import numpy as np
import pytest

from soid_geo.core.robust import _gap_share
from soid_geo.dask.layer import gap_share
from soid_geo.dask.local import area_buckets, area_keys


def test_area_buckets_are_the_keys_counted():
    a = np.random.default_rng(3).lognormal(0.0, 3.0, 5000) * 1e-6
    k, inv = np.unique(area_keys(a), return_inverse=True)
    keys, counts, sums = area_buckets(a)
    assert np.array_equal(keys, k) and np.array_equal(counts, np.bincount(inv))
    assert np.allclose(sums, np.bincount(inv, weights=a), rtol=1e-15, atol=0)
    assert (np.diff(area_keys(np.sort(a))) >= 0).all()  # keys order as the values


def _share(a, pieces, factor):
    parts = np.array_split(a, pieces)
    asked = []

    def fetch(keys):
        asked.append(len(keys))
        return [x[np.isin(area_keys(x), keys)] for x in parts]

    return gap_share([area_buckets(x) for x in parts], fetch, factor), asked


@pytest.mark.parametrize("n", [1, 2, 999, 1000, 20_001])
@pytest.mark.parametrize("pieces", [1, 7])
def test_gap_share_is_the_cores(n, pieces):
    rng = np.random.default_rng(n + pieces)
    a = rng.lognormal(0.0, 1.5, n)  # a heavy tail: faces spanning gaps
    got, asked = _share(a, pieces, 20.0)
    assert got == pytest.approx(_gap_share(a), rel=1e-12, abs=1e-300)
    assert asked[0] <= 8  # a few buckets fetched, not the areas


def test_ties_and_a_threshold_on_a_value():
    # integer areas, many equal: the median and the strict ">" decide the share
    a = np.repeat(np.arange(1.0, 41.0), 25)
    np.random.default_rng(1).shuffle(a)
    med = np.median(a)
    for factor in (1.0, 30.0 / med, 2.0):  # the threshold lands on a value
        got, _ = _share(a, 5, factor)
        want = a[a > factor * med].sum() / a.sum()
        assert got == pytest.approx(want, rel=1e-12)


def test_empty_and_zero_areas():
    assert _share(np.zeros(0), 1, 20.0)[0] == 0.0
    assert _share(np.zeros(5), 2, 20.0)[0] == 0.0
