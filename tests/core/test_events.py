"""soid_geo.core.events: counts at every event and jumps, against Diagram.profile."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from soid_geo import Diagram
from soid_geo.core.events import COUNTS, TopologyEvents


def layers():
    rng = np.random.default_rng(3)
    g = np.mgrid[0:8, 0:8].reshape(2, -1).T.astype(float)
    yield "uniform", rng.uniform(0, 10, (150, 2))
    yield "grid (ties)", g
    yield "jittered grid", g + rng.normal(0, 0.15, g.shape)
    # duplicates and many equal thresholds
    yield "rounded", np.vstack([np.round(rng.uniform(0, 6, (80, 2))), rng.uniform(0, 6, (40, 2))])
    # a C whose tips touch: fans of one vertex in one part (a hole the fans do not show)
    t = np.linspace(0.25, 2 * np.pi - 0.25, 40)
    c = np.column_stack([np.cos(t), np.sin(t)])
    yield "pinched ring", np.vstack([c * 5, c * 4.2, c * 3.4, [[4.6, 0.0]]])


def all_mus(ev):
    e = ev.events
    return np.unique(np.concatenate([e, (e[1:] + e[:-1]) / 2, [e[0] / 2, 2 * e[-1]]]))


def table(d, mus):
    p = d.profile(mus)
    return p["mu"], np.array([p[k] for k in COUNTS]).T


@pytest.mark.parametrize("name,xy", list(layers()), ids=[n for n, _ in layers()])
def test_counts_at_every_event_and_between_equal_the_profile(name, xy):
    d = Diagram(xy)
    ev = TopologyEvents(d)
    mus = all_mus(ev)
    _, expected = table(d, mus)
    got = ev.counts(mus)
    assert np.array_equal(got["mu"], mus)
    assert np.array_equal(np.array([got[k] for k in COUNTS]).T, expected)
    assert ev.state(mus[-1]) == dict(zip(COUNTS, expected[-1].tolist()))


@pytest.mark.parametrize("name,xy", list(layers()), ids=[n for n, _ in layers()])
def test_next_and_prev_change_match_a_scan_of_every_event(name, xy):
    d = Diagram(xy)
    ev = TopologyEvents(d)
    mus, tup = table(d, all_mus(ev))
    state = dict(zip(mus.tolist(), map(tuple, tup)))
    # the start of each run of equal counts, over the events
    seq = [state[e] for e in ev.events.tolist()]
    starts = [e for i, e in enumerate(ev.events.tolist()) if i == 0 or seq[i] != seq[i - 1]]
    starts = [s for s in starts if state[s] != (0, 0, 0, 0, d.n_points)] or starts
    for mu in mus[:: max(1, len(mus) // 60)]:
        cur = state[mu]
        above = [e for e in ev.events if e > mu and state[e] != cur]
        assert ev.next_change(mu) == (above[0] if above else None)
        # previous topology: where the run before the current one starts
        runs = [s for s in starts if s <= mu]
        own = runs[-1] if runs else None
        before = [s for s in starts if own is not None and s < own]
        expected = before[-1] if before else None
        if expected is not None and state[expected] == (0, 0, 0, 0, d.n_points):
            expected = None
        got = ev.prev_change(mu)
        assert got == expected, (mu, got, expected)
        if got is not None:
            assert state[got] != cur
            assert ev.next_change(got) == own


def test_ends_of_the_spectrum():
    g = np.mgrid[0:6, 0:6].reshape(2, -1).T.astype(float)
    ev = TopologyEvents(Diagram(g))
    assert ev.next_change(0.1) == 0.5  # the grid edges enter before their faces (free)
    assert ev.prev_change(0.1) is None
    assert ev.prev_change(ev.next_change(0.1)) is None  # below: the empty diagram
    assert ev.next_change(10.0) is None  # the whole triangulation is kept
    assert ev.prev_change(10.0) is not None


@pytest.mark.shared
def test_dot_pattern_around_mu_one(dotpatterns):
    d = Diagram(dotpatterns("DOLPHIN"))
    ev = TopologyEvents(d)
    e = ev.events[(ev.events > 0.9) & (ev.events < 1.6)]
    mus = np.unique(np.concatenate([e, (e[1:] + e[:-1]) / 2]))
    p = d.profile(mus)
    got = ev.counts(mus)
    for k in COUNTS:
        assert np.array_equal(got[k], p[k]), k
    # the first change above mu = 1, checked on the profile
    nxt = ev.next_change(1.0)
    tup = np.array([p[k] for k in COUNTS]).T
    at = {m: tuple(t) for m, t in zip(mus.tolist(), tup)}
    cur = tuple(ev.counts([1.0])[k][0] for k in COUNTS)
    between = [m for m in mus if 1.0 < m < nxt]
    assert all(at[m] == cur for m in between)
    assert at[nxt] != cur


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(0, 2**31 - 1),
    st.integers(4, 60),
    st.sampled_from([0.0, 0.5, 1.0]),  # rounding step: ties and duplicates
)
def test_counts_property(seed, n, step):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 5, (n, 2))
    if step:
        xy = np.round(xy / step) * step
    try:
        d = Diagram(xy)
    except ValueError:  # collinear or too few distinct points
        return
    ev = TopologyEvents(d)
    mus = all_mus(ev)
    _, expected = table(d, mus)
    got = ev.counts(mus)
    assert np.array_equal(np.array([got[k] for k in COUNTS]).T, expected)


def test_docstring_examples_run():
    import doctest

    from soid_geo.core import events

    result = doctest.testmod(events)
    assert result.attempted >= 5 and result.failed == 0


def test_last_change_is_where_the_current_counts_begin():
    rng = np.random.default_rng(5)
    d = Diagram(rng.uniform(0, 10, (120, 2)))
    ev = TopologyEvents(d)
    for mu in (0.7, 1.0, 1.4):
        a = ev.last_change(mu)
        assert a <= mu and ev.state(a) == ev.state(mu)
        below = ev.events[ev.events < a]
        assert len(below) == 0 or ev.state(below[-1]) != ev.state(mu)
        assert ev.last_change(a, strict=True) == ev.prev_change(mu)
    assert ev.last_change(ev.events[0] / 2) is None


def test_mu_range_spans_every_groups_critical_and_automatic_mu():
    from soid_geo.core.events import mu_range

    rng = np.random.default_rng(3)
    crit, auto = [], []
    for n in (60, 200):
        d = Diagram(rng.uniform(0, 10, (n, 2)))
        crit.append(d.critical_mu)
        auto.append(d.auto_mu())
    lo, hi = mu_range(crit, auto)
    assert 0 < lo < 1 < hi
    assert lo <= 0.5 * min(crit + auto) + 1e-12 and hi >= 1.5 * max(crit + auto) - 1e-12
    # an automatic mu far above the critical one stays on the slider (2x critical did not)
    lo, hi = mu_range(1.85, 4.25)
    assert hi > 4.25 > 2 * 1.85
    # unknown automatic mus (not computed yet) are left out; nothing known: the default
    assert mu_range([1.2], [None]) == mu_range(1.2)
    assert mu_range([], None) == (0.5, 2.0)


@pytest.mark.parametrize("name,xy", list(layers()), ids=[n for n, _ in layers()])
def test_counts_in_any_order_of_mus(name, xy):
    # The part labels behind the hole counts are carried upwards from the last
    # mu asked and rebuilt going down: any order of queries gives the profile.
    d = Diagram(xy)
    ev = TopologyEvents(d)
    mus = all_mus(ev)
    _, expected = table(d, mus)
    rng = np.random.default_rng(0)
    for order in (np.arange(len(mus)), np.arange(len(mus))[::-1], rng.permutation(len(mus))):
        for i in order[: 60]:
            got = ev.state(mus[i])
            assert [got[k] for k in COUNTS] == expected[i].tolist()
