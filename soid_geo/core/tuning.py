"""Choosing mu automatically and telling false holes from true ones.

The paper tunes mu by hand: "increase mu slowly until no topological
irregularities exist".  :func:`first_regular_mu` does exactly that, but from
the intervals of mu on which each irregularity exists, not by re-evaluating
the diagram at every event: an uncovered point on ``[0, cover)``, a free
edge on ``[its threshold, its first face's threshold)``, a non-manifold
vertex on each interval where its kept faces form two fans or more.  The
answer is the smallest mu >= ``mu_min`` outside all of them.  The full
triangulation is regular, so an answer always exists.

False holes left at that mu are tiny (3 to 5 vertices, area below about
3 r^2) while true holes are large (over 10 vertices, area over about
20 r^2) on the public dot patterns: :data:`AUTO_MIN_HOLE` sits between.
"""

import numpy as np

__all__ = [
    "AUTO_MU_MIN",
    "AUTO_MIN_HOLE",
    "AUTO_MIN_PART",
    "DEFAULT_OUTLIER_FACTOR",
    "first_regular_mu",
]

#: Smallest mu the automatic rule returns: the paper's starting point.
AUTO_MU_MIN = 1.0
#: Holes with area below this many r^2 (r: mean nearest-neighbour radius on
#: the ring) are closed by ``mu="auto"``.
AUTO_MIN_HOLE = 8.0
#: Parts with area below this many r^2 are dropped by ``mu="auto"``.
AUTO_MIN_PART = 0.0
#: A point whose nearest-neighbour radius exceeds this many times the median
#: radius of its Delaunay neighbours is an outlier for ``mu="auto"``.  On the
#: public dot patterns inliers stay below 1.9 and the planted outliers above
#: 5.5; in uniform random (Poisson) data a point exceeds 4 with probability
#: about 2**-16, so clean layers lose essentially nothing.
DEFAULT_OUTLIER_FACTOR = 4.0


def first_regular_mu(starts, ends, mu_min=AUTO_MU_MIN):
    """Smallest mu >= ``mu_min`` lying in none of the intervals ``[start, end)``.

    Parameters
    ----------
    starts, ends : array_like
        Interval bounds; empty intervals are allowed.
    mu_min : float
        Lower bound of the answer.

    Returns
    -------
    float
        The answer; ``inf`` if some interval never ends.

    Examples
    --------
    >>> first_regular_mu([0.5, 1.1, 1.2], [1.15, 1.3, 1.25])
    1.3
    >>> first_regular_mu([0.5], [0.9])
    1.0
    """
    starts = np.asarray(starts, dtype=float)
    ends = np.asarray(ends, dtype=float)
    # Intervals ending at or below mu_min cannot cover an answer.
    keep = (ends > starts) & (ends > mu_min)
    starts, ends = starts[keep], ends[keep]
    order = np.argsort(starts, kind="stable")
    s = starts[order]
    reach = np.maximum.accumulate(ends[order])  # end of the union so far
    k = int(np.searchsorted(s, mu_min, side="right"))  # intervals starting <= mu_min
    if k == 0 or reach[k - 1] <= mu_min:
        return float(mu_min)
    # mu_min is covered: the answer is where the union around it first ends,
    # at the first interval starting beyond everything before it.
    gap = np.flatnonzero(s[k:] > reach[k - 1 : -1])
    return float(reach[k - 1 + gap[0]] if len(gap) else reach[-1])
