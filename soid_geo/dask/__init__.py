"""Outlines of point layers that outgrow one machine, on dask.

:func:`outline` takes a :class:`dask_geopandas.GeoDataFrame` and returns the
very GeoDataFrame that ``gdf.soid.outline(...)`` returns for the same data
(``gdf = ddf.compute()``), computed on whatever dask scheduler is active: a
``distributed.Client`` (a laptop's ``LocalCluster`` or a real cluster) or
dask's local schedulers.  Two regimes:

* ``by=`` columns: the layer is shuffled by key and each group is outlined
  on its own, groups in parallel.  Each group must fit in one worker.
* no ``by=``: one point set of any size.  The points are sorted along a
  Hilbert curve into spatial partitions; each partition is triangulated with
  a halo of its neighbours' points and keeps the Delaunay faces it owns,
  every face proven to be a face of the global triangulation (or repaired
  until it is); the boundary is chained once, on the client, from the
  boundary half-edges the partitions emit.  See ``docs/scale.md`` for the
  proofs and for running it on a cluster.

Examples
--------
>>> import numpy as np, geopandas as gpd, dask_geopandas, soid_geo.dask
>>> xy = np.mgrid[0:20, 0:20].reshape(2, -1).T.astype(float)
>>> gdf = gpd.GeoDataFrame({"g": np.where(xy[:, 0] < 10, "w", "e")},
...                        geometry=gpd.points_from_xy(*xy.T))
>>> ddf = dask_geopandas.from_geopandas(gdf, npartitions=3)
>>> out = soid_geo.dask.outline(ddf, mu=1.0, by="g")
>>> out[["g", "n_points", "area"]].values.tolist()
[['e', 200, 171.0], ['w', 200, 171.0]]
>>> float(soid_geo.dask.outline(ddf, mu=1.0).area.iloc[0])
361.0
"""

from ..core.tuning import DEFAULT_OUTLIER_FACTOR

__all__ = ["outline"]


def outline(ddf, mu=None, *, by=None, min_hole=None, min_part=None, snap=0.0, crs=None,
            explode=False, outlier_factor=DEFAULT_OUTLIER_FACTOR, npartitions=None,
            grow=None, smooth=None, ranges=False, aoo_cell=2000.0, aoo_grid="fixed",
            progress=False, spill_dir=None):
    """Outline a dask point layer: ``gdf.soid.outline(...)`` beyond one machine.

    Parameters
    ----------
    ddf : dask_geopandas.GeoDataFrame, dask_geopandas.GeoSeries, str or path
        Point (or MultiPoint) layer, any partitioning (for instance
        ``dask_geopandas.read_parquet("points.parquet")``), or the path of a
        GeoParquet file or folder (or a list of files): the workers then read
        the coordinates straight from the WKB or GeoArrow buffers, without
        building shapely objects (several times faster to read).
    mu : float, "auto", or list of them, optional
        As in :meth:`soid_geo.geo.accessor.SoidAccessor.outline`; by default
        the accessor's own default, whatever it is.
    by : str or list of str, optional
        Group key column(s): groups are outlined independently, in parallel.
    min_hole, min_part, snap, crs, explode, outlier_factor
        As in :meth:`soid_geo.geo.accessor.SoidAccessor.outline`.
    grow, smooth, ranges, aoo_cell, aoo_grid
        As in the accessor, with ``by=`` (each group is the accessor's row)
        and with ``mu="auto"`` on one layer (outlined on the client, exactly
        as the accessor does).  A numeric mu on one layer (the distributed
        path) has ``ranges=`` (from each chunk's hull vertices and cells: the
        accessor's numbers) but refuses ``grow=``, ``smooth=`` and
        ``ranges=`` with ``explode=True`` with an
        :class:`InvalidParameterError`: growing needs the kept faces at the
        boundary and smoothing every covered point near it, which live spread
        over the workers (see ``docs/scale.md``).
    npartitions : int, optional
        Partitions to spread the work over: after the key shuffle with
        ``by=`` (default: as the input), the number of spatial partitions
        without (default: about one per 250 000 points, at least the
        input's, in memory a multiple of the cluster's task threads).
    progress : bool, default False
        Show dask's progress bar (``distributed.progress`` on a cluster,
        ``dask.diagnostics.ProgressBar`` otherwise) on the long steps.
    spill_dir : str or path, optional
        Out of core, for a layer the workers' memory cannot hold (one layer,
        a numeric mu): the spatial partitions, the shuffle and the proved
        patches go through files in a directory made under this one (removed
        at the end), and the partitions are resolved in waves, so a worker
        holds a few partitions' work at a time, not a share of the layer.
        Every worker and the client must see it at the same path (any local
        directory with a ``LocalCluster``; a shared file system on a
        cluster).  Same result; see ``docs/scale.md``.

    Returns
    -------
    geopandas.GeoDataFrame
        The accessor's result for ``ddf.compute()``: same columns, rows and
        attributes; the geometry covers the same region (ring order and
        vertex order within a ring may differ; where four or more points
        are exactly cocircular the triangulation's diagonal may differ too).

    Raises
    ------
    InvalidParameterError, InvalidMuError, GeometryTypeError, CRSError, ExtentError
        As the accessor, checked before the bulk of the work where possible.

    Examples
    --------
    >>> import numpy as np, geopandas as gpd, dask_geopandas
    >>> from soid_geo.dask import outline
    >>> xy = np.mgrid[0:30, 0:30].reshape(2, -1).T.astype(float)
    >>> ddf = dask_geopandas.from_geopandas(
    ...     gpd.GeoDataFrame(geometry=gpd.points_from_xy(*xy.T)), npartitions=4)
    >>> out = outline(ddf, mu=1.0, npartitions=3)
    >>> out[["n_points", "n_parts", "n_holes", "area", "status"]].values.tolist()
    [[900, 1, 0, 841.0, 'ok']]
    """
    from ..geo.frames import carto_params, check_carto, check_mus, check_options
    from .common import frame_info
    from .parquet import ParquetPoints, is_parquet_source

    check_carto(grow, smooth, ranges, aoo_cell, aoo_grid)
    # Only the options in use reach the accessor (and the provenance), as there.
    carto = {k: v for k, v in (("grow", grow), ("smooth", smooth), ("ranges", ranges))
             if v not in (None, False)}
    if ranges:
        carto.update(aoo_cell=aoo_cell, aoo_grid=aoo_grid)
    extra = carto_params(grow, smooth, ranges, aoo_cell, aoo_grid)
    if mu is None:  # follow the accessor's default
        import inspect

        from ..geo.accessor import SoidAccessor

        mu = inspect.signature(SoidAccessor.outline).parameters["mu"].default
    source = None
    if is_parquet_source(ddf):
        if by is None:  # coordinates straight from the files' buffers
            source = ParquetPoints.open(ddf)
        else:
            import dask_geopandas

            ddf = dask_geopandas.read_parquet(ddf)
    if source is not None:
        geometry, layer_crs, is_series = source.column, source.crs, False
    else:
        geometry, layer_crs, is_series = frame_info(ddf)
    mus = check_mus(mu)
    check_options(snap, outlier_factor, explode, min_hole, min_part)
    # The distributed path (a numeric mu on one layer) has ranges= (each chunk's
    # hull and cells), not yet grow= / smooth= nor per-part ranges (explode=).
    refused = [k for k in carto if k in ("grow", "smooth") or (k == "ranges" and explode)]
    if refused and by is None and any(not isinstance(m, str) for m in mus):
        from ..core.errors import InvalidParameterError

        names = ", ".join(f"{k}=" for k in refused)
        raise InvalidParameterError(
            f"{names} with a numeric mu on one layer is not supported by "
            "soid_geo.dask.outline yet: use mu='auto' (outlined on the client), by=, or "
            f"the accessor (ddf.compute().soid.outline({names.split(',')[0]}...))")
    if spill_dir is not None:
        _check_spill_dir(spill_dir)
    options = {"min_hole": min_hole, "min_part": min_part, "snap": snap, "crs": crs,
               "explode": explode, "outlier_factor": outlier_factor}
    from .common import tuned_workers

    with tuned_workers():
        return _outline(ddf, source, geometry, layer_crs, is_series, by, mu, options,
                        npartitions, progress, carto, extra, spill_dir)


def _check_spill_dir(spill_dir):
    """``spill_dir=`` must be a directory this process can make and write in."""
    import os

    from ..core.errors import InvalidParameterError

    try:
        os.makedirs(spill_dir, exist_ok=True)
        why = None if os.access(spill_dir, os.W_OK | os.X_OK) else "permission denied"
    except (OSError, TypeError) as err:
        why = getattr(err, "strerror", None) or str(err)
    if why is not None:
        raise InvalidParameterError.words(
            "{p:spill_dir} {path} is not a directory soid_geo.dask can write in: {why}",
            path=repr(str(spill_dir)), why=why)


def _outline(ddf, source, geometry, layer_crs, is_series, by, mu, options, npartitions,
             progress, carto, extra, spill_dir=None):
    if by is not None:
        from .groups import group_keys, outline_groups

        if is_series:
            from ..core.errors import InvalidParameterError

            raise InvalidParameterError(
                "by= needs a dask GeoDataFrame with the key column(s); "
                "a GeoSeries has no columns"
            )
        keys = group_keys(ddf, by, geometry)
        return outline_groups(ddf, geometry, layer_crs, by, keys, mu, options,
                              npartitions=npartitions, progress=progress, carto=carto,
                              extra=extra)
    from .layer import outline_layer

    return outline_layer(ddf if source is None else source, geometry, layer_crs, mu, options,
                         npartitions=npartitions, progress=progress, carto=carto, extra=extra,
                         spill_dir=spill_dir)
