"""The client's side: rings, parts and filters from the partitions' boundary half-edges.

Each partition sends the boundary half-edges ``u -> v`` whose end ``v`` it owns,
each with its successor ``v -> w`` on the ring, found by turning around ``v``
through kept faces (the core's fan pairing, done where ``v``'s whole star is
known).  Every boundary half-edge is sent exactly once, so the successor map is
a permutation.  Chaining it and cutting rings that visit a vertex twice is the
core's own :func:`soid_geo.core.boundary.chain_rings`, as in
:func:`~soid_geo.core.boundary.extract_boundary`.  What differs: there are no
faces here, so a ring with positive area is a shell and a hole goes to the
smallest shell containing a point just inside the region next to it (the
centroid of the kept face on its left), which is its own part's shell (parts'
interiors are disjoint, so any other shell containing that point contains the
whole part inside one of its holes, and is larger).  Then ``min_hole`` and
``min_part`` are applied as in :meth:`soid_geo.Diagram.reconstruct`.
"""

from dataclasses import dataclass

import numpy as np

from ..core.boundary import chain_rings, points_in_ring

__all__ = ["Rings", "assemble"]


@dataclass
class Rings:
    """Rings at one mu, on a compact vertex table.

    Attributes
    ----------
    parts : list of lists of int arrays
        Per surviving part ``[shell, hole, ...]``, indices into ``xy``/``src``.
    xy, src : (v, 2) arrays
        Offset (working) and source coordinates of the ring vertices.
    closed_holes : list of (k, 2) arrays
        Offset coordinates of the holes ``min_hole`` closed (their inside
        counts as covered).
    n_boundary : int
        Boundary half-edges.
    n_dropped : int
        Parts ``min_part`` dropped (their points are neither labelled nor
        uncovered).
    """

    parts: list
    xy: np.ndarray
    src: object
    closed_holes: list
    n_boundary: int
    n_dropped: int = 0

    @property
    def n_parts(self):
        """Surviving parts."""
        return len(self.parts)

    @property
    def n_holes(self):
        """Holes of the surviving parts."""
        return sum(len(p) - 1 for p in self.parts)


def _cat(records, name, shape=()):
    parts = [r[name] for r in records if r[name] is not None and len(r[name])]
    if not parts:
        return np.zeros((0,) + shape)
    return np.concatenate(parts)


def assemble(records, min_hole, min_part):
    """Rings of the region from every partition's :func:`patch_boundary` record.

    Parameters
    ----------
    records : list of dict
    min_hole, min_part : float
        As in :meth:`soid_geo.Diagram.reconstruct` (0 is off).

    Returns
    -------
    Rings
    """
    org = _cat(records, "org").astype(np.int64)
    dst = _cat(records, "dst").astype(np.int64)
    nxt = _cat(records, "nxt").astype(np.int64)
    has_src = any(r["src"] is not None for r in records)
    if len(org) == 0:
        return Rings([], np.zeros((0, 2)), None, [], 0)
    hxy = _cat(records, "xy", (2,))
    hsrc = _cat(records, "src", (2,)) if has_src else None
    hr = _cat(records, "r")
    probe = _cat(records, "probe", (2,))

    vid, inv = np.unique(np.concatenate([org, dst, nxt]), return_inverse=True)
    nb = len(org)
    o, d, n = inv[:nb], inv[nb:2 * nb], inv[2 * nb:]
    nv = len(vid)
    # one canonical order of the half-edges, whatever order the partitions came in
    key = o.astype(np.int64) * nv + d
    order = np.argsort(key, kind="stable")
    o, d, n, key = o[order], d[order], n[order], key[order]
    hxy, hr, probe = hxy[order], hr[order], probe[order]
    xy = np.zeros((nv, 2))
    xy[d] = hxy
    r = np.zeros(nv)
    r[d] = hr
    src = None
    if hsrc is not None:
        src = np.zeros((nv, 2))
        src[d] = hsrc[order]
    want = d.astype(np.int64) * nv + n
    pos = np.minimum(np.searchsorted(key, want), nb - 1)
    if not (key[pos] == want).all():  # pragma: no cover - the proofs say never
        raise RuntimeError(
            "internal error: a boundary half-edge has no successor across partitions; "
            "please report (soid_geo.dask)"
        )
    succ = pos

    # the core's chaining and cutting; areas from the origin, as this module always had
    seq, ring_start, area = chain_rings(o, d, succ, xy, relative_area=False)
    n_cyc = len(ring_start)
    counts = np.diff(np.append(ring_start, nb))
    ring_vertices = np.split(o[seq], ring_start[1:])
    ring_probe = probe[seq[ring_start]]

    shells = np.flatnonzero(area > 0)
    holes = np.flatnonzero(area < 0)
    part_order = shells[np.lexsort((shells, -area[shells]))]
    ring_part = np.full(n_cyc, -1, dtype=np.int64)
    ring_part[part_order] = np.arange(len(part_order))
    if len(holes):
        ring_part[holes] = _owning_shell(holes, ring_probe, ring_vertices, xy, part_order,
                                         area)
    n_parts = len(part_order)

    drop_ring = np.zeros(n_cyc, dtype=bool)
    drop_part = np.zeros(n_parts, dtype=bool)
    lengths = counts
    if n_cyc and (min_hole > 0 or min_part > 0):
        allv = np.concatenate(ring_vertices)
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        r_local = np.add.reduceat(r[allv], starts) / lengths
        small = np.abs(area) < np.where(area < 0, min_hole, min_part) * r_local**2
        drop_ring = small & (area < 0)
        drop_part[ring_part[part_order]] = small[part_order]

    part_probe = ring_probe[part_order]
    island = np.zeros(n_parts, dtype=bool)
    closed = []
    for hole in np.flatnonzero(drop_ring & ~drop_part[np.maximum(ring_part, 0)]):
        hxy_ring = xy[ring_vertices[hole]]
        closed.append(hxy_ring)
        lo, hi = hxy_ring.min(axis=0), hxy_ring.max(axis=0)
        inbox = np.flatnonzero(~drop_part & ~island & (part_probe >= lo).all(axis=1)
                               & (part_probe <= hi).all(axis=1))
        inbox = inbox[inbox != ring_part[hole]]
        if len(inbox):
            island[inbox[points_in_ring(part_probe[inbox], hxy_ring)]] = True

    parts = [[] for _ in range(n_parts)]
    for s in part_order:
        parts[ring_part[s]].append(ring_vertices[s])
    for h in np.flatnonzero((area < 0) & ~drop_ring):
        parts[ring_part[h]].append(ring_vertices[h])
    alive = ~drop_part & ~island
    return Rings([parts[p] for p in np.flatnonzero(alive)], xy, src, closed, nb,
                 int(np.count_nonzero(drop_part)))


def _owning_shell(holes, ring_probe, ring_vertices, xy, shells, area):
    """Part of each hole: the smallest shell containing the probe next to it."""
    import shapely

    verts = np.concatenate([ring_vertices[s] for s in shells])
    which = np.repeat(np.arange(len(shells)), [len(ring_vertices[s]) for s in shells])
    polys = shapely.polygons(shapely.linearrings(xy[verts], indices=which))
    tree = shapely.STRtree(polys)
    pts = shapely.points(ring_probe[holes])
    hole_i, shell_i = tree.query(pts, predicate="within")
    best = np.full(len(holes), -1, dtype=np.int64)
    a = area[shells][shell_i]
    order = np.argsort(-a, kind="stable")  # smaller areas written last win
    best[hole_i[order]] = shell_i[order]
    if (best < 0).any():  # pragma: no cover - the region's geometry says never
        raise RuntimeError("internal error: a hole lies in no shell; please report "
                           "(soid_geo.dask)")
    return best
