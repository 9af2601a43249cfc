"""The public dot patterns of ../shared/datasets/dotpatterns (skipped where absent)."""

import numpy as np
import pytest
import shapely

from soid_geo import Diagram

from .helpers import check_reconstruction

NAMES = ["ALIEN", "CAT", "DOLPHIN", "dog-5", "dog-5_with_outlier", "simple1", "turtle01-10_10"]


@pytest.mark.parametrize(
    ("name", "parts", "holes"),
    [
        ("DOLPHIN", 2, 0),
        ("dog-5", 1, 0),
        ("simple1", 1, 0),
        ("turtle01-10_10", 1, 0),
        ("dog-5_with_outlier", 1, 0),
    ],
)
def test_auto_mu_gives_the_perceived_topology(dotpatterns, name, parts, holes):
    pts = dotpatterns(name)
    d = Diagram(pts)
    r = d.reconstruct("auto")
    assert (r.n_parts, r.n_holes) == (parts, holes)
    assert shapely.is_valid(r.geometry)
    irr = r.irregularities
    assert irr["n_free"] == irr["n_nonman"] == irr["n_uncov"] == 0
    # The paper's useful values stay near 1.
    assert 1.0 <= r.mu < 1.5


def test_outliers_left_out_and_labelled(dotpatterns):
    pts = dotpatterns("dog-5_with_outlier")
    clean = dotpatterns("dog-5")
    d = Diagram(pts)
    r = d.reconstruct("auto")
    out = r.irregularities["outliers"]
    assert r.irregularities["n_outliers"] == len(out) == len(pts) - len(clean) == 13
    # The 13 scattered points are the last rows of the file.
    assert sorted(out.tolist()) == list(range(len(clean), len(pts)))
    assert (r.labels[out] == -1).all()
    assert (r.labels[: len(clean)] == 0).all()
    assert d.outliers.sum() == 13
    # Without the policy the outliers drag mu up.
    kept = d.reconstruct("auto", outliers="keep")
    assert kept.mu > r.mu


def test_true_holes_kept_false_holes_closed(dotpatterns):
    # CAT: a tail loop and two holes, all large; ALIEN: the large parts have holes.
    cat = Diagram(dotpatterns("CAT")).reconstruct("auto")
    assert cat.n_holes == 3
    alien = Diagram(dotpatterns("ALIEN")).reconstruct("auto")
    assert alien.n_parts == 4 and alien.n_holes == 3
    # Numeric mu drops no hole: the same mu without the filter shows the false ones.
    raw = Diagram(dotpatterns("ALIEN")).reconstruct(alien.mu)
    assert raw.n_holes > alien.n_holes


@pytest.mark.parametrize("name", NAMES)
def test_every_output_valid_along_the_spectrum(dotpatterns, name):
    pts = dotpatterns(name)
    d = Diagram(pts)
    spec = d.spectrum()
    mus = np.unique(np.quantile(spec, np.linspace(0.02, 1.0, 12)))
    mus = np.concatenate([mus, [1.0, d.critical_mu, d.auto_mu()]])
    for mu in mus:
        r = d.reconstruct(mu)
        check_reconstruction(d, r, pts)
        if mu >= d.critical_mu:
            assert (r.labels >= 0).all()
            assert shapely.covers(r.geometry, shapely.points(pts)).all()


@pytest.mark.parametrize("name", NAMES)
def test_auto_mu_is_the_first_regular_event(dotpatterns, name):
    """Cross-check the interval computation by brute force at every event."""
    d = Diagram(dotpatterns(name), outlier_factor=None)
    auto = d.auto_mu()
    r = d.reconstruct(auto)
    irr = r.irregularities
    assert irr["n_free"] == irr["n_nonman"] == irr["n_uncov"] == 0
    events = np.unique(np.concatenate([d.spectrum(), [1.0]]))
    events = events[(events >= 1.0) & (events < auto)]
    # Regularity can only start at a face event (or at 1), so being irregular
    # at every event below auto means irregular on all of [1, auto).  Check
    # the last events and an even sample of the rest.
    pick = np.unique(np.concatenate([events[-25:], events[:: max(1, len(events) // 40)]]))
    for mu in pick:
        irr = d.reconstruct(mu).irregularities
        assert irr["n_free"] + irr["n_nonman"] + irr["n_uncov"] > 0
