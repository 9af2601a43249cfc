r"""Reusable click options and their callbacks, shared by the ``soid`` commands.

As in rasterio's ``rio``: one decorator per option, callbacks that turn
strings into values and raise :class:`click.BadParameter` with a message
naming the option.  Spellings follow ogr2ogr where GIS users expect them
(``-f``, ``-nln``, ``-t_srs``, ``-s_srs``, ``-where``, ``-lco``,
``-overwrite``, ``-append``, ``-progress``); each has a ``--long`` twin.

Examples
--------
>>> import click
>>> from click.testing import CliRunner
>>> @click.command()
... @mu_opt
... @lco_opt
... def show(mu, layer_options):
...     click.echo(f"{mu} {layer_options}")
>>> CliRunner().invoke(show, ["--mu", "1,1.2", "-lco", "SPATIAL_INDEX=NO"]).output
"[1.0, 1.2] {'SPATIAL_INDEX': 'NO'}\n"
>>> result = CliRunner().invoke(show, ["--mu", "-1"])
>>> result.exit_code
2
"""

from __future__ import annotations

import math

import click

from ..core.messages import word
from ..core.tuning import DEFAULT_OUTLIER_FACTOR

__all__ = [
    "parse_mu",
    "key_value_callback",
    "mu_callback",
    "crs_callback",
    "nonneg_float_callback",
    "verbose_opt",
    "quiet_opt",
    "progress_opt",
    "engine_opt",
    "layer_opt",
    "where_opt",
    "sql_opt",
    "oo_opt",
    "s_srs_opt",
    "t_srs_opt",
    "crs_opt",
    "outlier_factor_callback",
    "outlier_factor_opt",
    "mu_opt",
    "by_opt",
    "min_hole_opt",
    "min_part_opt",
    "snap_opt",
    "explode_opt",
    "grow_opt",
    "smooth_opt",
    "ranges_opt",
    "aoo_cell_opt",
    "aoo_grid_opt",
    "strict_opt",
    "geometry_opt",
    "format_opt",
    "nln_opt",
    "lco_opt",
    "dsco_opt",
    "overwrite_opt",
    "append_opt",
    "scheduler_opt",
    "workers_opt",
    "spill_opt",
]


# --------------------------------------------------------------------------
# callbacks


def parse_mu(text):
    """Parse a ``--mu`` value: ``auto``, a positive number, or a comma list of them.

    Parameters
    ----------
    text : str

    Returns
    -------
    float or "auto" or list of (float or "auto")

    Raises
    ------
    ValueError
        With a message saying what is wrong.

    Examples
    --------
    >>> parse_mu("auto"), parse_mu("1.05"), parse_mu("1, 1.1,auto")
    ('auto', 1.05, [1.0, 1.1, 'auto'])
    >>> parse_mu("0")
    Traceback (most recent call last):
    ...
    ValueError: mu must be a number above 0, or auto, not '0'
    """
    raw = str(text).strip()
    values = []
    for item in (part.strip() for part in raw.split(",")):
        if item.lower() == "auto":
            values.append("auto")
            continue
        try:
            value = float(item)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"mu must be {word('r', 'mu', 'cli')}, not '{item}'")
        values.append(value)
    if len(values) != len(set(values)):
        raise ValueError(f"mu list '{raw}' repeats a value")
    return values[0] if len(values) == 1 else values


def mu_callback(ctx, param, value):
    """Click callback for ``--mu`` (see :func:`parse_mu`)."""
    if value is None:
        return None
    try:
        return parse_mu(value)
    except ValueError as err:
        raise click.BadParameter(str(err), ctx=ctx, param=param) from None


def key_value_callback(ctx, param, values):
    """Click callback turning repeated ``NAME=VALUE`` strings into a dict.

    Names are upper-cased, as GDAL creation options are.

    Examples
    --------
    >>> key_value_callback(None, None, ["spatial_index=NO", "FID=id"])
    {'SPATIAL_INDEX': 'NO', 'FID': 'id'}
    >>> key_value_callback(None, None, ["oops"])
    Traceback (most recent call last):
    ...
    click.exceptions.BadParameter: 'oops' is not NAME=VALUE
    """
    options = {}
    for item in values or ():
        name, sep, val = str(item).partition("=")
        name = name.strip()
        if not sep or not name:
            raise click.BadParameter(f"'{item}' is not NAME=VALUE", ctx=ctx, param=param)
        options[name.upper()] = val.strip()
    return options


def crs_callback(ctx, param, value):
    """Click callback parsing a CRS (EPSG code, ``EPSG:n``, PROJ string, WKT) with pyproj.

    Examples
    --------
    >>> crs_callback(None, None, "EPSG:3857").to_epsg()
    3857
    >>> crs_callback(None, None, None) is None
    True
    """
    if value is None or value == "":
        return None
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    text = value.strip()
    try:
        return CRS.from_user_input(int(text) if text.isdigit() else text)
    except CRSError:
        raise click.BadParameter(f"'{value}' is not a CRS pyproj knows", ctx=ctx, param=param) \
            from None


def nonneg_float_callback(ctx, param, value):
    """Click callback for a finite float >= 0 (or None).

    Examples
    --------
    >>> nonneg_float_callback(None, None, 0.5)
    0.5
    """
    if value is None:
        return None
    if not (math.isfinite(value) and value >= 0):
        raise click.BadParameter(f"must be a finite number >= 0, not {value}", ctx=ctx,
                                 param=param)
    return float(value)


# --------------------------------------------------------------------------
# general options

verbose_opt = click.option(
    "-v", "--verbose", count=True,
    help="Say more on stderr (-vv: also a traceback on unexpected errors).",
)
quiet_opt = click.option("-q", "--quiet", is_flag=True, help="Only errors on stderr.")
progress_opt = click.option(
    "-progress", "--progress", "progress", is_flag=True,
    help="Show a progress line on stderr (as ogr2ogr -progress).",
)
engine_opt = click.option(
    "--engine", type=click.Choice(["pyogrio", "fiona"]), default="pyogrio", show_default=True,
    help="Engine for GDAL formats (GeoParquet always uses geopandas/pyarrow).",
)

# --------------------------------------------------------------------------
# input

layer_opt = click.option(
    "--layer", "-l", "layer", metavar="NAME",
    help="Input layer in a multi-layer source (name or 0-based index).",
)
where_opt = click.option(
    "-where", "--where", "where", metavar="SQL",
    help="Attribute filter on the input, an SQL WHERE clause (as ogr2ogr -where).",
)
sql_opt = click.option(
    "-sql", "--sql", "sql", metavar="QUERY",
    help="Read the rows of this SQL query instead of a layer (as ogr2ogr -sql): "
    "PostgreSQL's for a PG: source, the driver's SQL for a file.",
)
oo_opt = click.option(
    "-oo", "--oo", "open_options", metavar="NAME=VALUE", multiple=True,
    callback=key_value_callback,
    help="GDAL open option of the input (repeatable), e.g. -oo X_POSSIBLE_NAMES=lon for a CSV.",
)
s_srs_opt = click.option(
    "-s_srs", "--s-srs", "s_srs", metavar="CRS", callback=crs_callback,
    help="Assign this CRS to the input (for a layer without one).",
)

# --------------------------------------------------------------------------
# method parameters

mu_opt = click.option(
    "--mu", default="auto", show_default=True, metavar="FLOAT|auto|LIST", callback=mu_callback,
    help="Threshold of the diagram: 'auto' (chosen per group, see docs/method.md), a number "
    "(1 is the paper's diagram), or a comma list (one output row per mu).",
)
by_opt = click.option(
    "--by", "by", metavar="FIELD",
    help="Outline each value of this field separately (one row per group).",
)
min_hole_opt = click.option(
    "--min-hole", "min_hole", type=float, metavar="SIZE", callback=nonneg_float_callback,
    help="Close holes of area below SIZE r^2 (r: mean nearest-neighbour distance on the "
    "hole's ring). Default: off for a numeric mu, 8 for --mu auto.",
)
min_part_opt = click.option(
    "--min-part", "min_part", type=float, metavar="SIZE", callback=nonneg_float_callback,
    help="Drop parts of area below SIZE r^2 (r on the part's shell). Default: off.",
)
snap_opt = click.option(
    "--snap", type=float, default=0.0, show_default=True, callback=nonneg_float_callback,
    help="Merge points closer than this (in the working CRS units) before the diagram.",
)


def outlier_factor_callback(ctx, param, value):
    """Click callback for ``--outlier-factor``: a number above 1, or ``none``.

    Examples
    --------
    >>> outlier_factor_callback(None, None, "none") is None
    True
    >>> outlier_factor_callback(None, None, "3")
    3.0
    """
    text = str(value).strip().lower()
    if text in ("none", "off"):
        return None
    try:
        number = float(text)
    except ValueError:
        number = math.nan
    if not (math.isfinite(number) and number > 1):
        raise click.BadParameter(f"must be {word('r', 'outlier_factor', 'cli')}, not '{value}'",
                                 ctx=ctx, param=param)
    return number


outlier_factor_opt = click.option(
    "--outlier-factor", "outlier_factor", default=f"{DEFAULT_OUTLIER_FACTOR:g}",
    show_default=True, metavar="FLOAT|none",
    callback=outlier_factor_callback,
    help="For --mu auto: leave out points whose nearest-neighbour distance exceeds this many "
    "times that of their neighbours ('none' keeps every point).",
)
crs_opt = click.option(
    "--crs", "crs", metavar="CRS", callback=crs_callback,
    help="Metric CRS to work in (default: a conformal projection centred on the data "
    "for lon/lat input, the input CRS otherwise).",
)
explode_opt = click.option(
    "--explode", is_flag=True, help="One output row per part (with part_id, as in --labels).",
)
geometry_opt = click.option(
    "--geometry", "geometry", type=click.Choice(["points", "vertices", "centroids"]),
    default="points", show_default=True,
    help="What to outline in the input: its points (other geometry types are refused), "
    "the vertices of every geometry, or their centroids.",
)
strict_opt = click.option(
    "-strict", "--strict", "strict", is_flag=True,
    help="Fail (exit 1, nothing written) when a --by group cannot be outlined (too few or "
    "collinear points, over a hemisphere) instead of writing its row with an empty geometry "
    "and the reason in status.",
)


def grow_callback(ctx, param, value):
    """Click callback for ``--grow [auto|DIST|Kx]`` (the core's parse, click's error).

    Examples
    --------
    >>> grow_callback(None, None, "auto"), grow_callback(None, None, "0.5x")
    ('auto', '0.5x')
    """
    from ..core.cartography import parse_grow
    from ..core.errors import InvalidParameterError

    if value is None:
        return None
    try:
        parse_grow(value)
    except InvalidParameterError:
        raise click.BadParameter(
            f"must be 'auto', a distance >= 0 or a multiple of the spacing like 0.5x, "
            f"not '{value}'", ctx=ctx, param=param) from None
    return value


def smooth_callback(ctx, param, value):
    """Click callback for ``--smooth [WIDTH]``: a Gaussian width > 0 in local spacings.

    Examples
    --------
    >>> smooth_callback(None, None, "2")
    2.0
    """
    from ..core.cartography import parse_smooth
    from ..core.errors import InvalidParameterError

    if value is None:
        return None
    try:
        return parse_smooth(value)
    except InvalidParameterError:
        raise click.BadParameter(f"must be a width > 0 in local spacings, not '{value}'",
                                 ctx=ctx, param=param) from None


grow_opt = click.option(
    "--grow", "grow", is_flag=False, flag_value="auto", default=None,
    metavar="[auto|DIST|Kx]", callback=grow_callback,
    help="Push the outline outward so its area is unbiased (alone or 'auto'), by DIST "
    "(working CRS units, metres for lon/lat), or by K times the local point spacing "
    "('0.5x'); never merges parts or closes holes.",
)
smooth_opt = click.option(
    "--smooth", "smooth", is_flag=False, flag_value="1", default=None, metavar="[WIDTH]",
    callback=smooth_callback,
    help="Smooth boundary with at most half the vertices, still covering every covered "
    "point; WIDTH in local spacings (default 1). Combines with --grow.",
)
ranges_opt = click.option(
    "--ranges", is_flag=True,
    help="Add eoo_km2 and aoo_km2 (IUCN Red List criterion B: extent of occurrence, "
    "area of occupancy) of each group's points.",
)
aoo_cell_opt = click.option(
    "--aoo-cell", "aoo_cell", type=float, default=2000.0, show_default=True, metavar="METRES",
    callback=nonneg_float_callback, help="AOO grid cell size (with --ranges).",
)
aoo_grid_opt = click.option(
    "--aoo-grid", "aoo_grid", type=click.Choice(["fixed", "min"]), default="fixed",
    show_default=True,
    help="AOO grid: origin fixed at (0, 0) of ESRI:54034, or the minimum over 16 shifts.",
)

# --------------------------------------------------------------------------
# output

format_opt = click.option(
    "-f", "--format", "driver", metavar="DRIVER",
    help="Output format (GDAL driver name, or Parquet); guessed from the extension.",
)
nln_opt = click.option(
    "-nln", "--nln", "layer_name", metavar="NAME",
    help="Output layer name (default: the file stem).",
)
t_srs_opt = click.option(
    "-t_srs", "--t-srs", "t_srs", metavar="CRS", callback=crs_callback,
    help="Reproject the outputs to this CRS (default: the input CRS).",
)
lco_opt = click.option(
    "-lco", "--lco", "layer_options", metavar="NAME=VALUE", multiple=True,
    callback=key_value_callback, help="GDAL layer creation option (repeatable).",
)
dsco_opt = click.option(
    "-dsco", "--dsco", "dataset_options", metavar="NAME=VALUE", multiple=True,
    callback=key_value_callback, help="GDAL dataset creation option (repeatable).",
)
overwrite_opt = click.option(
    "-overwrite", "--overwrite", "overwrite", is_flag=True,
    help="Replace an existing output layer (other layers of a GeoPackage are kept).",
)
append_opt = click.option(
    "-append", "--append", "append", is_flag=True,
    help="Append to an existing output layer.",
)


# dask (soid_geo.dask): the outline on a cluster
scheduler_opt = click.option(
    "--scheduler", "scheduler", metavar="ADDRESS",
    help="Outline on the dask cluster whose scheduler listens at ADDRESS "
         "(e.g. tcp://host:8786); needs soid_geo[dask].",
)
workers_opt = click.option(
    "--workers", "workers", type=click.IntRange(min=1), metavar="N",
    help="Outline on a local dask cluster of N single-threaded worker processes.",
)
spill_opt = click.option(
    "--spill", "spill_dir", metavar="DIR",
    help="With --scheduler/--workers, one layer and a numeric --mu: out of core, the "
         "partitions and proved patches in files under DIR (every worker must see it), "
         "a few partitions in memory at a time.",
)


# --------------------------------------------------------------------------
# the stacks every command shares (one list, one order in --help)

def option_group(*options):
    """One decorator applying several click options, listed in ``--help`` in this order.

    Examples
    --------
    >>> @click.command()
    ... @option_group(verbose_opt, quiet_opt)
    ... def cmd(verbose, quiet):
    ...     pass
    >>> [p.name for p in cmd.params]
    ['verbose', 'quiet']
    """
    def apply(function):
        for option in reversed(options):
            function = option(function)
        return function
    return apply


#: How a command reads INPUT: ``--layer``, ``-where``, ``-sql``, ``-oo``, ``-s_srs``.
input_opts = option_group(layer_opt, where_opt, sql_opt, oo_opt, s_srs_opt)
#: How a command runs and talks: ``--engine``, ``-progress``, ``-v``, ``-q``.
run_opts = option_group(engine_opt, progress_opt, verbose_opt, quiet_opt)
