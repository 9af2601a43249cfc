"""Passes run on several threads give the very same diagram as in one thread."""

import numpy as np

from soid_geo import Diagram
from soid_geo.core import arrays


def _build(pts):
    d = Diagram(pts)
    r = d.reconstruct(1.0)
    cx = d._full.cx
    return cx, r, d.auto_mu()


def test_threads_change_nothing(monkeypatch):
    rng = np.random.default_rng(11)
    pts = np.r_[rng.random((30000, 2)), rng.random((500, 2)) * 3]
    monkeypatch.setattr(arrays, "PARALLEL_MIN_FACES", 10**12)
    cx1, r1, auto1 = _build(pts)
    monkeypatch.setattr(arrays, "PARALLEL_MIN_FACES", 1)  # every pass threaded
    monkeypatch.setattr(arrays, "_workers", lambda: 3)
    cx2, r2, auto2 = _build(pts)
    for name in ("tri", "twin", "face_mu", "cover_mu", "r"):
        assert np.array_equal(getattr(cx1, name), getattr(cx2, name)), name
    assert r1.geometry.equals_exact(r2.geometry, 0)
    assert np.array_equal(r1.labels, r2.labels)
    assert auto1 == auto2


def test_thread_count_follows_the_environment(monkeypatch):
    monkeypatch.setenv("SOID_GEO_THREADS", "1")
    assert arrays._workers() == 1
    monkeypatch.setenv("SOID_GEO_THREADS", "3")
    assert arrays._workers() == 3
    monkeypatch.setenv("SOID_GEO_THREADS", "not a number")  # ignored
    assert 1 <= arrays._workers() <= 4
