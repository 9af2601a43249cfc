"""``soid outline INPUT OUTPUT``: the outline layer of a point layer.

A thin shell over the ``.soid`` accessor: read (``soid_geo.geo.io``), call
``gdf.soid.outline`` (and ``labels``/``diagram``/``irregularities`` when
asked), write safely.  Every output is checked before the input is read,
and everything is computed before the first byte is written, so a bad
input never leaves an output file.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import click
import geopandas as gpd
import pandas as pd

from ...core.errors import InvalidParameterError
from ...geo import io
from ..options import (
    aoo_cell_opt,
    aoo_grid_opt,
    append_opt,
    by_opt,
    crs_opt,
    dsco_opt,
    explode_opt,
    format_opt,
    geometry_opt,
    grow_opt,
    input_opts,
    lco_opt,
    min_hole_opt,
    min_part_opt,
    mu_opt,
    nln_opt,
    outlier_factor_opt,
    overwrite_opt,
    ranges_opt,
    run_opts,
    scheduler_opt,
    smooth_opt,
    snap_opt,
    spill_opt,
    strict_opt,
    t_srs_opt,
    workers_opt,
)
from ..util import (
    LOG,
    CliError,
    Progress,
    committed_outputs,
    handle_errors,
    setup_logging,
    soid_path,
)
from .common import (
    check_not_input,
    command_line,
    open_input,
    progress_span,
    provenance,
    redact,
)

EXAMPLES = """\b
Examples:
  soid outline sample_data/quartic_samples.gpkg quartic.gpkg --layer r0_010
  soid outline sample_data/country_samples.shp countries.gpkg --by name --mu auto
  soid outline sample_data/helsinki_buildings.gpkg buildings.fgb --mu 1,1.5,auto
  soid outline sample_data/quartic_samples.gpkg result.gpkg -l r0_020 -nln outline
      --labels result.gpkg --diagram result.gpkg --explode
  soid outline points.parquet outline.parquet --mu auto --min-hole 20 -progress
  soid outline points_folder/ outline.gpkg --mu 1 --workers 2 -progress
  soid outline s3://bucket/points/ outline.gpkg --scheduler tcp://scheduler:8786
"""


def _same_file(a, b):
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def _pg_plan(path, layer, if_exists, source, source_layer, layer_options=None):
    """The plan of a ``PG:`` output: the table checked, ``-lco`` checked, the input refused."""
    from ...geo import postgis

    opts = postgis.layer_options(layer_options)
    if opts.get("schema") and postgis.split_table(layer)[0] is None:
        layer = f"{opts['schema']}.{layer}"
    plan = io.check_output(path, driver="PostgreSQL", layer=layer, if_exists=if_exists)
    if io._is_pg(source) and source_layer is not None and if_exists != "append" and \
            postgis.conninfo(source) == postgis.conninfo(path):
        schema, table = postgis.split_table(re.sub(r"\(.*\)$", "", str(source_layer)))
        if table == plan["table"] and (schema is None or schema == plan["schema"]):
            raise InvalidParameterError(
                f"output table '{plan['layer']}' is the input table; soid never modifies its "
                "input (name another with -nln)")
    return plan


def _plan_outputs(output, driver, layer_name, aux, if_exists, engine, source=None,
                  source_layer=None, layer_options=None):
    """Check every output before any work: folder, driver, refusal, clashes."""
    plans = []
    if io._is_pg(output) or (driver and io._is_pg_driver(driver)):
        output = io._pg_source(output)
        main = _pg_plan(output, layer_name or io.PG_DEFAULT_LAYER, if_exists, source,
                        source_layer, layer_options)
        plans.append(("outline", output, main))
    else:
        main = io.check_output(output, driver=driver, layer=layer_name, if_exists=if_exists,
                               engine=engine)
        plans.append(("outline", Path(output), main))
    for kind, path in aux.items():
        if path is None:
            continue
        if io._is_pg(path):  # a table named after the outline table
            table = main["table"] if "table" in main else main["layer"]
            schema = main.get("schema")
            name = f"{schema}.{table}_{kind}" if schema else f"{table}_{kind}"
            plans.append((kind, path, _pg_plan(path, name, if_exists, source, source_layer)))
            continue
        same = _same_file(path, output)
        if same:
            aux_driver = main["driver"]
        else:  # its own extension, else -f (an unknown one is reported naming the path)
            aux_driver = None if io.guess_driver(path) else driver
        layer = f"{main['layer']}_{kind}" if same else None
        plan = io.check_output(path, driver=aux_driver, layer=layer, if_exists=if_exists,
                               engine=engine)
        plans.append((kind, Path(path), plan))
    seen = {}
    for kind, path, plan in plans:
        if plan["driver"] == "PostgreSQL":
            key = ("PG", str(path), plan["layer"])
        else:
            key = (os.path.abspath(path), plan["layer"] if plan["driver"] in ("GPKG", "SQLite")
                   else None)
        if key in seen:
            raise CliError(f"--{kind} and {seen[key]} would write the same layer of '{path}'",
                           2, "soid outline")
        seen[key] = "OUTPUT" if kind == "outline" else f"--{kind}"
    return plans


def _labels_frame(gdf, layer, mu, kwargs, progress):
    """The input points with their ``part_id`` and the ``mu`` used for their group."""
    lab = layer.labels(mu, as_frame=True, progress=progress, **kwargs)
    pts = gdf
    if isinstance(lab.index, pd.MultiIndex):  # MultiPoint rows: one row per point
        pts = gdf.explode(index_parts=True)
        pts = pts.loc[lab.index]
    frame = pts.copy()
    frame["part_id"] = lab["part_id"].to_numpy()
    # the value used (per group for "auto"); an input field `mu` is kept as it is
    name = "mu" if "mu" not in gdf.columns else "soid_mu"
    if name != "mu":
        LOG.warning("the input has a field 'mu': the labels layer's mu is in 'soid_mu'")
    frame[name] = lab["mu"].to_numpy()
    frame.attrs = dict(lab.attrs)
    return frame


def _aux_frames(gdf, layer, kinds, mus, kwargs, progress):
    """Labels, diagram and irregularities for each mu (concatenated, with a mu column).

    One mu at a time for every kind, so each reconstruction the prepared layer
    keeps serves all of them.
    """
    mu_list = mus if isinstance(mus, list) else [mus]
    blocks = {kind: [] for kind in kinds}
    steps = max(1, len(mu_list) * len(kinds))
    for i, mu in enumerate(mu_list):
        for j, kind in enumerate(kinds):
            done = i * len(kinds) + j

            def sub(fraction, message, done=done):
                progress((done + fraction) / steps, message)

            if kind == "labels":
                frame = _labels_frame(gdf, layer, mu, kwargs, sub)
            elif kind == "diagram":
                frame = layer.diagram(mu, progress=sub, **kwargs)
            else:
                frame = layer.irregularities(mu, progress=sub, **kwargs)
            blocks[kind].append(frame)
    return {kind: _concat(frames, mus) for kind, frames in blocks.items()}


def _concat(frames, mus):
    if len(frames) == 1:
        return frames[0]
    out = pd.concat(frames, ignore_index=True)
    out = gpd.GeoDataFrame(out, geometry=frames[0].geometry.name, crs=frames[0].crs)
    attrs = dict(frames[0].attrs)
    if "soid_geo" in attrs:  # the provenance of the whole list of mu
        attrs["soid_geo"] = dict(attrs["soid_geo"], params=dict(
            attrs["soid_geo"].get("params", {}), mu=mus))
    out.attrs = attrs
    return out


@click.command(short_help="Outline a point layer (INPUT points -> OUTPUT polygons).",
               epilog=EXAMPLES)
@click.argument("input_path", metavar="INPUT")
@click.argument("output", metavar="OUTPUT")
@mu_opt
@by_opt
@min_hole_opt
@min_part_opt
@snap_opt
@outlier_factor_opt
@crs_opt
@explode_opt
@grow_opt
@smooth_opt
@ranges_opt
@aoo_cell_opt
@aoo_grid_opt
@strict_opt
@input_opts
@geometry_opt
@format_opt
@nln_opt
@t_srs_opt
@lco_opt
@dsco_opt
@overwrite_opt
@append_opt
@click.option("--labels", "labels_path", metavar="PATH",
              help="Also write the input points with their part_id (-1: not covered).")
@click.option("--diagram", "diagram_path", metavar="PATH",
              help="Also write the kept triangles of the diagram.")
@click.option("--irregularities", "irregularities_path", metavar="PATH",
              help="Also write the free edges, non-manifold vertices and uncovered points.")
@scheduler_opt
@workers_opt
@spill_opt
@run_opts
@click.pass_context
@handle_errors
def outline(ctx, input_path, output, mu, by, min_hole, min_part, snap, outlier_factor, crs,
            explode, grow, smooth, ranges, aoo_cell, aoo_grid, strict, layer, geometry, where,
            sql, open_options, s_srs, driver, layer_name, t_srs,
            layer_options, dataset_options, overwrite, append, labels_path, diagram_path,
            irregularities_path, engine, progress, scheduler, workers, spill_dir, verbose,
            quiet):
    """Read the point layer INPUT and write its outline layer to OUTPUT.

    One row per mu (and per --by group) in the output schema shared with
    the Python accessor and QGIS: the group key, mu, n_points, n_skipped,
    n_parts, n_holes, area_m2, perim_m (geodesic; planar area/perim in layer
    units for a layer without CRS), n_free, n_nonman, n_uncov, mu_rule (why
    this mu), covered (share of points in the region), n_outliers,
    n_bridges (bridges across long gaps cut by --mu auto) and status ('ok'
    only when the region is sound).
    Formats: any GDAL vector driver (ESRI Shapefile, GPKG, GeoJSON,
    FlatGeobuf, ...) and GeoParquet.

    An existing output layer is refused unless -overwrite or -append is
    given (other layers of a GeoPackage are always kept); outputs are
    written under a temporary name and moved into place.

    With --scheduler ADDRESS (a running dask cluster) or --workers N (a local
    cluster of N processes) the outline is computed by soid_geo.dask: the
    same rows, the work spread over the workers.  A GeoParquet INPUT (file
    or folder) is then read by the workers themselves, straight from its
    coordinate buffers; other formats are read here and handed to them.
    """
    verbose += (ctx.obj or {}).get("verbose", 0)
    quiet = quiet or (ctx.obj or {}).get("quiet", False)
    if overwrite and append:
        raise CliError("-overwrite and -append exclude each other", 2, soid_path(ctx))
    if_exists = "overwrite" if overwrite else "append" if append else "fail"
    aux = {"labels": labels_path, "diagram": diagram_path,
           "irregularities": irregularities_path}
    with setup_logging(verbose, quiet):
        bar = Progress(progress and not quiet)
        for path in [output] + [p for p in aux.values() if p]:
            check_not_input(input_path, path)
        if dataset_options and (io._is_pg(output) or (driver and io._is_pg_driver(driver))):
            raise CliError("-dsco does not apply to a PG: output", 2, soid_path(ctx))
        plans = _plan_outputs(output, driver, layer_name, aux, if_exists, engine,
                              source=input_path, source_layer=layer,
                              layer_options=layer_options)
        bar(0.02)
        if spill_dir is not None and scheduler is None and workers is None:
            raise CliError("--spill needs --scheduler or --workers (it is where the dask "
                           "workers write)", 2, soid_path(ctx))
        if scheduler is not None or workers is not None:
            extras = [f"--{n}" for n, v in (("grow", grow), ("smooth", smooth),
                                             ("ranges", ranges and explode)) if v]
            mus = mu if isinstance(mu, (list, tuple)) else [mu]
            if extras and by is None and any(not isinstance(m, str) for m in mus):
                # soid_geo.dask applies them on the client (--mu auto) or per group
                # (--by); its distributed path for a numeric mu has --ranges only
                raise CliError(f"{', '.join(extras)}: not supported with --scheduler/--workers "
                               "and a numeric --mu on one layer yet; use --mu auto or --by, "
                               "or run without --scheduler/--workers", 2, soid_path(ctx))
            carto = {"grow": grow, "smooth": smooth, "ranges": ranges}
            if ranges:
                carto.update(aoo_cell=aoo_cell, aoo_grid=aoo_grid)
            frame, layer_read = _outline_on_dask(
                ctx, input_path, scheduler, workers, aux, by=by, layer=layer, where=where,
                sql=sql, engine=engine, s_srs=s_srs, open_options=open_options, mu=mu,
                min_hole=min_hole, min_part=min_part, snap=snap, crs=crs, explode=explode,
                outlier_factor=outlier_factor, progress=progress and not quiet,
                spill_dir=spill_dir, **carto)
            if t_srs is not None:
                if frame.crs is None:
                    raise CliError("-t_srs needs an input CRS; assign one with -s_srs",
                                   2, soid_path(ctx))
                frame = frame.to_crs(t_srs)
            bar(0.75)
            kind, path, plan = plans[0]
            meta = provenance(frame, command=command_line(ctx), source=input_path,
                              layer=layer_read, where=where, sql=sql)
            io.write_layer(frame, path, driver=plan["driver"], layer=plan["layer"],
                           if_exists=if_exists, engine=engine, layer_options=layer_options,
                           dataset_options=dataset_options, metadata=meta)
            LOG.info("wrote %d rows to layer '%s' of '%s'", len(frame), plan["layer"],
                     redact(path))
            bar.done()
            _summary(frame, by)
            return
        gdf = open_input(input_path, by=by, layer=layer, where=where, engine=engine,
                         s_srs=s_srs, open_options=open_options, sql=sql,
                         geometry=geometry)
        bar(0.2)
        LOG.info("read %d features from layer '%s' of '%s'", len(gdf), gdf.attrs["layer"],
                 redact(input_path))
        # One prepared layer for every output: each group is triangulated
        # once, and labels, diagram and irregularities match the outline.
        layer = gdf.soid.prepare(by=by, snap=snap, crs=crs, outlier_factor=outlier_factor)
        kwargs = {"min_hole": min_hole, "min_part": min_part}
        frames = {"outline": layer.outline(mu=mu, explode=explode,
                                           on_group_error="raise" if strict else "empty",
                                           progress=progress_span(bar, 0.2, 0.65),
                                           grow=grow, smooth=smooth, ranges=ranges,
                                           aoo_cell=aoo_cell, aoo_grid=aoo_grid, **kwargs)}
        kinds = [kind for kind, _path, _plan in plans[1:]]
        frames.update(_aux_frames(gdf, layer, kinds, mu, kwargs, progress_span(bar, 0.65, 0.75)))
        if t_srs is not None:
            if gdf.crs is None:
                raise CliError("-t_srs needs an input CRS; assign one with -s_srs",
                               2, soid_path(ctx))
            frames = {k: f.to_crs(t_srs) for k, f in frames.items()}
        command = command_line(ctx)
        bar(0.75)
        jobs = []
        for kind, path, plan in plans:
            frame = frames[kind]
            meta = provenance(frame, command=command, source=input_path,
                              layer=gdf.attrs.get("layer"), where=where, sql=sql)
            jobs.append(dict(frame=frame, path=path, driver=plan["driver"], layer=plan["layer"],
                             layer_options=layer_options if kind == "outline" else None,
                             dataset_options=dataset_options, metadata=meta))
        # All outputs or none: each is written in full beside its target,
        # then all are moved into place together; a Ctrl-C from then on is
        # told with them (handle_errors reads committed_outputs).
        io.write_layers(jobs, if_exists=if_exists, engine=engine,
                        committed=committed_outputs(ctx))
        for job in jobs:
            LOG.info("wrote %d rows to layer '%s' of '%s'", len(job["frame"]), job["layer"],
                     redact(job["path"]))
        bar(1.0)
        bar.done()
        _summary(frames["outline"], by)


def _outline_on_dask(ctx, input_path, scheduler, workers, aux, *, by, layer, where, sql,
                     engine, s_srs, open_options, progress, **options):
    """The outline frame computed by :func:`soid_geo.dask.outline` on a cluster.

    Returns ``(frame, layer name read)``.
    """
    if scheduler is not None and workers is not None:
        raise CliError("--scheduler and --workers exclude each other: --scheduler joins a "
                       "running cluster, --workers starts a local one", 2, soid_path(ctx))
    wanted = [f"--{k}" for k, v in aux.items() if v]
    if wanted:
        raise CliError(f"{', '.join(wanted)} need the whole diagram in one process: drop "
                       "them, or run without --scheduler/--workers", 2, soid_path(ctx))
    try:
        import dask_geopandas
        import distributed

        import soid_geo.dask as sdask
    except ImportError:
        raise CliError("--scheduler/--workers need dask: pip install 'soid_geo[dask]'",
                       2, soid_path(ctx)) from None
    from pathlib import Path as _Path

    direct = (str(input_path).lower().endswith((".parquet", ".geoparquet"))
              or (_Path(input_path).is_dir()
                  and any(_Path(input_path).glob("*.parquet"))))
    direct = (direct and by is None and where is None and sql is None and s_srs is None
              and not open_options)
    with _dask_client(ctx, scheduler, workers, distributed) as client:
        LOG.info("dask cluster: %s", client.dashboard_link if hasattr(client, "dashboard_link")
                 else client)
        if direct:  # the workers read the coordinates themselves
            source, layer_read = input_path, _Path(input_path).stem
        else:
            gdf = open_input(input_path, by=by, layer=layer, where=where, engine=engine,
                             s_srs=s_srs, open_options=open_options, sql=sql)
            layer_read = gdf.attrs.get("layer")
            n = max(1, min(len(gdf) // 250_000 + 1, 4 * len(client.nthreads())))
            source = dask_geopandas.from_geopandas(gdf, npartitions=n)
        frame = sdask.outline(source, by=by, progress=progress, **options)
    return frame, layer_read


class _dask_client:
    """A client of the cluster at ``scheduler``, or of a local cluster of ``workers``."""

    def __init__(self, ctx, scheduler, workers, distributed):
        self.ctx, self.scheduler, self.workers, self.distributed = (ctx, scheduler, workers,
                                                                   distributed)
        self.cluster = None

    def __enter__(self):
        d = self.distributed
        try:
            if self.scheduler is not None:
                import dask

                self.client = d.Client(self.scheduler, timeout=dask.config.get(
                    "distributed.comm.timeouts.connect", "30s"))
            else:
                self.cluster = d.LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                              processes=True, dashboard_address=":0")
                self.client = d.Client(self.cluster)
        except (OSError, TimeoutError) as err:
            raise CliError(f"--scheduler: cannot reach a dask scheduler at "
                           f"{self.scheduler!r} ({err})", 1, soid_path(self.ctx)) from None
        return self.client

    def __exit__(self, *exc):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        return False


def _summary(out, by):
    keys = [by] if by is not None else []
    cols = keys + [c for c in ("mu", "n_parts", "n_holes", "n_uncov", "status") if c in out]
    if not len(out):
        LOG.info("no outline rows")
        return
    for _, row in out[cols].head(20).iterrows():
        LOG.info("%s", ", ".join(f"{c}={row[c]}" for c in cols))
