"""How wide an empty corridor uniform random points leave across a region, by chance alone.

Why the parts of ``make quality`` are counted as *resolvable* only where the
truth's narrowest gap is at least one point spacing (``parts.RESOLVABLE``):
a winding strip of width ``w`` with no point in it is a path through the
*vacant set* ``{x : distance(x, points) >= w / 2}``, and for uniform random
points (a Poisson process of density 1, so the mean spacing is 1) that set
crosses any large square up to about ``w = 1.1``: the vacancy percolates
below the Boolean model's critical radius (``pi r^2`` about 1.13, so
``2 r`` about 1.2).  A river narrower than that is, to the points, one more of
the empty corridors that cross every part of uniform points; nothing read
from the points alone (a mu, a cut, a density contrast) tells it from them
without a prior on its shape (straightness).  A straight strip is another
matter (its chance is ``exp(-w L)``), but real rivers and straits bend.

Run it (about 10 s per seed at the default size)::

    python -m benchmarks.quality.corridors            # widths for 3 seeds
    python -m benchmarks.quality.corridors --side 300 --seeds 2

The widest crossing corridor is found on a raster of the distance to the
nearest point (``--step`` spacings per cell): the vacant cells at
clearance ``w / 2`` are labelled, and ``w`` is bisected for a label touching
both the left and the right side of the square.
"""

from __future__ import annotations

import argparse

import numpy as np


def crossing_width(side: float = 150.0, seed: int = 0, step: float = 0.1) -> float:
    """The widest empty corridor crossing a square of ``side`` spacings, in spacings.

    Parameters
    ----------
    side : float
        The square's side, in mean point spacings (density 1, so about
        ``side ** 2`` points).
    seed : int
        Seed of the uniform random points.
    step : float
        Raster cell, in spacings (the width is known to about two cells).

    Returns
    -------
    float
        The largest ``w`` such that the points leave a path from the left
        side to the right side at distance at least ``w / 2`` from every point.

    Examples
    --------
    >>> w = crossing_width(side=40, seed=0, step=0.2)
    >>> 0.6 < w < 1.6
    True
    """
    from scipy import ndimage
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, side, (rng.poisson(side * side), 2))
    g = np.arange(0.0, side + step / 2, step)
    gx, gy = np.meshgrid(g, g)
    dist, _ = cKDTree(xy).query(np.column_stack([gx.ravel(), gy.ravel()]), workers=-1)
    dist = dist.reshape(gx.shape)

    def crosses(w):
        lab, _ = ndimage.label(dist >= w / 2)
        left, right = np.unique(lab[:, 0]), np.unique(lab[:, -1])
        return bool(np.intersect1d(left[left > 0], right[right > 0]).size)

    lo, hi = 0.0, float(2 * dist.max())  # lo crosses (no point on a path is possible at 0)
    while hi - lo > step / 4:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if crosses(mid) else (lo, mid)
    return lo


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=float, default=150.0, help="square side in spacings")
    ap.add_argument("--seeds", type=int, default=3, help="number of seeds (0, 1, ...)")
    ap.add_argument("--step", type=float, default=0.1, help="raster cell in spacings")
    args = ap.parse_args(argv)
    widths = [crossing_width(args.side, s, args.step) for s in range(args.seeds)]
    for s, w in enumerate(widths):
        print(f"seed {s}: an empty corridor {w:.2f} spacings wide crosses "
              f"a square of {args.side:g} spacings")
    print(f"median {np.median(widths):.2f} spacings over {len(widths)} seeds")


if __name__ == "__main__":
    main()
