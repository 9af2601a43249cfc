"""Scale-out internals of :mod:`soid_geo.dask` (not a public API).

* :mod:`.common` -- option checks, partition helpers, warnings and provenance
  shared by both regimes;
* :mod:`.groups` -- ``by=``: groups shuffled by key and outlined independently;
* :mod:`.grid` -- the broadcast occupancy pyramid that proves circumdisks empty;
* :mod:`.local` -- one spatial partition: halo, triangulation, certificates,
  owned stars;
* :mod:`.ties` -- one cut for exactly cocircular cells, whoever triangulates them;
* :mod:`.rings` -- the client's side: rings, parts and filters from the boundary
  half-edges the partitions emit;
* :mod:`.layer` -- one huge point set: the orchestration.

The proofs behind the certificates are in ``docs/scale.md``.
"""
