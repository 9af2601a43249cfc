"""Regime 1, ``by=``: every group outlined on its own, groups in parallel.

The layer is shuffled by the key columns (dask's hash shuffle puts all rows
of one key, null keys included, into one partition), then each partition is
outlined with the ``.soid`` accessor itself, ``by=`` the same keys.  A
group's result depends only on its own rows, and each group lies whole in
one partition, so every row is the accessor's row for that group; the rows
are then put in the accessor's order (keys sorted, null keys last, the mu
list in the order given).  Groups must each fit in one worker's memory; a
group too big for that is regime 2's job (``by=None`` on that group).
"""

import dask
import pandas as pd

from ..geo.frames import check_group_columns, provenance_attrs
from .common import as_geoframe, capture, merge_notes, outline_params, rewarn

__all__ = ["outline_groups", "group_keys"]


def group_keys(ddf, by, geometry):
    """The key column names of ``by=`` on a dask frame, checked."""
    from ..core.errors import InvalidParameterError

    if isinstance(by, str):
        keys = [by]
    elif isinstance(by, (list, tuple)) and by and all(isinstance(b, str) for b in by):
        keys = list(by)
    else:
        raise InvalidParameterError(
            "by= on a dask frame takes column names (a string or a list of strings); "
            "add the group values as a column first (ddf.assign(group=...))"
        )
    return check_group_columns(keys, ddf.columns, geometry)


def _outline_partition(part, geometry, crs, keys, kwargs):
    gdf = as_geoframe(part, geometry, crs)
    out, caught = capture(gdf.soid.outline, by=keys, **kwargs)
    notes = out.attrs["soid_geo"]["notes"]
    working = out.attrs["soid_geo"]["working_crs"]
    out.attrs = {}
    return out, caught, notes, working


def outline_groups(ddf, geometry, crs, by, keys, mu, options, npartitions=None,
                   progress=False, carto=None, extra=None):
    """Outline each group of ``ddf`` (keys ``keys``) as ``gdf.soid.outline(by=keys)``.

    Parameters
    ----------
    ddf : dask_geopandas.GeoDataFrame
    geometry : str
        Geometry column name.
    crs : pyproj.CRS or None
    by : str or list of str
        ``by=`` as the caller gave it (for provenance).
    keys : list of str
        Group key columns.
    mu : float, str or list
        As given by the caller.
    options : dict
        ``min_hole``, ``min_part``, ``snap``, ``crs``, ``explode``,
        ``outlier_factor``.
    npartitions : int, optional
        Partitions after the shuffle (default: as the input).
    progress : bool
        Show dask's progress bar while the groups are outlined.
    carto, extra : dict, optional
        The grow / smooth / range keywords in use (passed to the accessor)
        and their provenance entries.

    Returns
    -------
    geopandas.GeoDataFrame
    """
    # "tasks": distributed's default p2p shuffle goes through pyarrow, which
    # cannot carry a geometry column unless every worker has registered
    # dask-geopandas' conversion (dask-geopandas issue #256)
    shuffled = ddf.shuffle(on=keys, npartitions=npartitions or ddf.npartitions,
                           shuffle_method="tasks")
    kwargs = dict(options, mu=mu, **(carto or {}))
    tasks = [dask.delayed(_outline_partition)(p, geometry, crs, keys, kwargs)
             for p in shuffled.to_delayed()]
    from .layer import Settings, persist

    Settings.progress = bool(progress)
    results = dask.compute(*persist(*tasks, label=f"outline the groups of {len(tasks)} "
                                    "partitions"))
    frames = [r[0] for r in results]
    rewarn([w for r in results for w in r[1]], stacklevel=4)
    notes = merge_notes([r[2] for r in results])
    working = {}
    for r in results:
        working.update(r[3])
    full = [f for f in frames if len(f)]
    if full:
        out = pd.concat(full, ignore_index=True)
        # the accessor's order: groupby(sort=True, dropna=False) on the keys,
        # each group's rows (mu list, parts) in their own order
        out = out.sort_values(keys, na_position="last", kind="stable").reset_index(drop=True)
    else:
        out = frames[0].reset_index(drop=True)
    params = dict(outline_params(mu, by, **options), **(extra or {}))
    out.attrs = provenance_attrs("outline", params, crs, working, notes)
    return out
