"""``soid explore INPUT OUTPUT.html``: the explorer as one self-contained web page.

The page (``gdf.soid.explore(...).save(OUTPUT)``) holds its scripts and data:
opened from disk, without a kernel or a network, its mu slider redraws the
region at any mu.
"""

from __future__ import annotations

from pathlib import Path

import click

from ...geo import io
from ..options import (
    by_opt,
    crs_opt,
    input_opts,
    mu_opt,
    overwrite_opt,
    run_opts,
    snap_opt,
)
from ..util import LOG, Progress, handle_errors, setup_logging
from .common import check_not_input, open_input

EXAMPLES = """\b
Examples:
  soid explore sample_data/quartic_samples.gpkg quartic.html --layer r0_010 --mu 0.9
  soid explore sample_data/country_samples.gpkg countries.html --by name
  soid explore sample_data/helsinki_buildings.gpkg helsinki.html --basemap none
"""


def _basemap_callback(ctx, param, value):
    if value is None or value == "auto":
        return "auto"
    if value.lower() == "none":
        return None
    if not all(k in value for k in ("{z}", "{x}", "{y}")):
        raise click.BadParameter("give auto, none, or a tile URL template with {z}, {x} and {y}",
                                 ctx=ctx, param=param)
    return value


def _check_output(path, overwrite):
    path = Path(path)
    if path.suffix.lower() not in (".html", ".htm"):
        raise io.DriverError(f"OUTPUT '{path}': the explorer writes a web page; name it .html")
    if not path.parent.is_dir():
        raise io.OutputFolderError(f"folder '{path.parent}' of OUTPUT '{path}' does not exist")
    if path.exists() and not overwrite:
        raise io.OutputExistsError(f"OUTPUT '{path}' already exists; pass -overwrite to replace "
                                   "it")


@click.command(short_help="Write the mu explorer as one offline web page.", epilog=EXAMPLES)
@click.argument("input_path", metavar="INPUT")
@click.argument("output_path", metavar="OUTPUT")
@mu_opt
@by_opt
@snap_opt
@crs_opt
@click.option("--basemap", callback=_basemap_callback, metavar="URL",
              help="Tile URL template ({z}/{x}/{y}) under the map, 'auto' (OpenStreetMap for "
              "lon/lat layers, the default) or 'none'.")
@click.option("--title", metavar="TEXT", help="Title of the page (default: the file name).")
@input_opts
@overwrite_opt
@run_opts
@click.pass_context
@handle_errors
def explore(ctx, input_path, output_path, mu, by, snap, crs, basemap, title, layer, where, sql,
            open_options, s_srs, overwrite, engine, progress, verbose, quiet):
    """Write OUTPUT, a web page exploring mu on the point layer INPUT.

    One HTML file with everything inside: a pannable map of the region at
    the slider's mu (drawn exactly, from the diagram's face thresholds),
    the spectrum, jumps between topology changes, the counts; it works
    offline, without Python.
    """
    verbose += (ctx.obj or {}).get("verbose", 0)
    quiet = quiet or (ctx.obj or {}).get("quiet", False)
    with setup_logging(verbose, quiet):
        bar = Progress(progress and not quiet)
        check_not_input(input_path, output_path)
        _check_output(output_path, overwrite)
        gdf = open_input(input_path, by=by, layer=layer, where=where, sql=sql, engine=engine,
                         s_srs=s_srs, open_options=open_options)
        bar(0.2)
        if isinstance(mu, list):
            raise click.BadParameter("give one mu (or auto) to open the page at", ctx=ctx,
                                     param_hint="'--mu'")
        ex = gdf.soid.explore(mu=mu, by=by, snap=snap, crs=crs, widgets=False, basemap=basemap)
        bar(0.6)
        ex.save(output_path, title=title)
        LOG.info("wrote the explorer to '%s'", output_path)
        bar.done()
