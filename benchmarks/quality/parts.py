"""Why the number of parts is wrong: per region, the truth's gaps against the points' spacing.

Two parts separated by a gap much narrower than the spacing of the points are
one part to any method working from the points: their Delaunay edges across
the gap are no longer than those inside.  :func:`diagnose` says, per region,
how narrow the truth's gaps are, how often soid auto has the true number of
parts (and whether it has too few or too many), and how often *any* mu of the
diagram has it (the ceiling a perfect choice of mu could reach).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .processes import sample
from .regions import region, topology

#: mu tried for the ceiling: on the k-th-neighbour scale (as ``mu="auto"`` on
#: irregular layers, parts under 10 points left out) and on the paper's radius.
CEILING_KNN = tuple(0.7 * 2 ** (np.arange(22) / 6))
CEILING_NN = (1.0, 1.1, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)


def narrowest_gaps(geom):
    """Distance from each part of ``geom`` to its nearest other part ((k,) float)."""
    import shapely

    parts = list(shapely.get_parts(geom))
    if len(parts) < 2:
        return np.array([np.inf])
    return np.array([min(p.distance(q) for j, q in enumerate(parts) if j != i)
                     for i, p in enumerate(parts)])


#: Resolvable: the truth's narrowest gap is at least this many point spacings.
RESOLVABLE = 1.0

_CEILING = {}  # (region, process, n, seed) -> whether some mu is right (filled by diagnose)


def gap_over_spacing(name, n):
    """The truth's narrowest gap over the mean spacing sqrt(area / n) (inf: one part)."""
    geom, _ = region(name)
    return float(_gaps(name).min() / np.sqrt(geom.area / n))


@cache
def _gaps(name):
    return narrowest_gaps(region(name)[0])


def resolvable(df):
    """(rows,) bool: runs whose truth's narrowest gap is >= RESOLVABLE point spacings.

    One-part regions are resolvable (no gap to bridge).
    """
    return np.array([gap_over_spacing(r, int(n)) >= RESOLVABLE
                     for r, n in zip(df["region"], df["n"])], dtype=bool)


def by_size(df):
    """One row per size: soid auto's parts right, on all runs and on the resolvable ones."""
    auto = df[df["method"] == "soid_auto"]
    rows = []
    for n in sorted(set(auto["n"])):
        a = auto[auto["n"] == n]
        res = resolvable(a)
        ceil = [_CEILING.get((r.region, r.process, int(r.n), int(r.seed))) for r in a.itertuples()]
        ceil = [c for c in ceil if c is not None]
        rows.append({"n": int(n), "runs": len(a), "right": float(a["parts_right"].mean()),
                     "res_runs": int(res.sum()),
                     "res_right": float(a["parts_right"][res].mean()) if res.any() else np.nan,
                     "ceiling": float(np.mean(ceil)) if ceil else np.nan})
    return rows


def _any_mu_right(xy, want):
    """Whether some mu of the diagram gives ``want`` parts."""
    import soid_geo

    d = soid_geo.Diagram(xy)
    for mu in CEILING_KNN:
        if d.reconstruct(mu, scale="knn", min_hole=8, min_points=10).n_parts == want:
            return True
    return any(d.reconstruct(mu, min_hole=8, min_points=10, outliers="exclude").n_parts == want
               for mu in CEILING_NN)


def diagnose(df):
    """One row per region: gaps / spacing, soid auto's parts, and the any-mu ceiling."""
    auto = df[df["method"] == "soid_auto"]
    rows = []
    for name in sorted(set(auto["region"]), key=list(auto["region"]).index):
        geom, _ = region(name)
        t_parts, _ = topology(geom)
        a = auto[auto["region"] == name]
        gaps = _gaps(name)
        spacing = {n: float(np.sqrt(geom.area / n)) for n in sorted(set(a["n"]))}
        ratio = ", ".join(f"{gaps.min() / s:.2f} (n={n})" for n, s in spacing.items()) \
            if np.isfinite(gaps.min()) else "one part"
        ceiling = []
        for r in a.itertuples():
            xy, _ = sample(r.process, geom, int(r.n), int(r.seed), cache_key=name)
            ceiling.append(_any_mu_right(xy, t_parts))
            _CEILING[(name, r.process, int(r.n), int(r.seed))] = ceiling[-1]
        diff = a["parts"] - t_parts
        rows.append({"region": name, "truth": t_parts, "gap": ratio, "runs": len(a),
                     "right": float(a["parts_right"].mean()),
                     "fewer": float((diff < 0).mean()), "more": float((diff > 0).mean()),
                     "ceiling": float(np.mean(ceiling)) if ceiling else float("nan")})
    return rows
