"""``soid spectrum INPUT``: critical mu, automatic mu and the irregularities along mu.

Prints the table of ``gdf.soid.spectrum()`` (one block per ``--by``
group) and, with ``--plot``, draws it.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import click

from ...geo import io
from ..options import (
    by_opt,
    crs_opt,
    input_opts,
    outlier_factor_opt,
    overwrite_opt,
    run_opts,
    snap_opt,
)
from ..util import LOG, Progress, handle_errors, setup_logging
from .common import open_input, progress_span

EXAMPLES = """\b
Examples:
  soid spectrum sample_data/quartic_samples.gpkg --layer r0_020
  soid spectrum sample_data/country_samples.gpkg --by name --csv > spectrum.csv
  soid spectrum sample_data/helsinki_buildings.gpkg --plot spectrum.png --mus 0.8,1,1.5,2
"""

_COUNTS = [("n_parts", "parts"), ("n_holes", "holes"), ("n_free", "free"),
           ("n_nonman", "nonman"), ("n_uncov", "uncov")]
_PLOT_TYPES = {".png", ".svg", ".pdf", ".jpg", ".jpeg", ".tif", ".tiff", ".webp", ".eps", ".ps"}


def _mus_callback(ctx, param, value):
    if value is None:
        return None
    from ..options import parse_mu

    try:
        mus = parse_mu(value)
    except ValueError as err:
        raise click.BadParameter(str(err), ctx=ctx, param=param) from None
    mus = mus if isinstance(mus, list) else [mus]
    if "auto" in mus:
        raise click.BadParameter("give numbers (the automatic mu is always reported)", ctx=ctx,
                                 param=param)
    return mus


def _check_plot(path, overwrite):
    path = Path(path)
    if path.suffix.lower() not in _PLOT_TYPES:
        raise io.DriverError(
            f"--plot '{path}': unknown image type '{path.suffix or '(none)'}'; use .png, .svg "
            "or .pdf"
        )
    if not path.parent.is_dir():
        raise io.OutputFolderError(f"folder '{path.parent}' of --plot '{path}' does not exist")
    if path.exists() and not overwrite:
        raise io.OutputExistsError(f"--plot '{path}' already exists; pass -overwrite to "
                                   "replace it")


def _groups(table, by):
    if by is None:
        yield None, table
        return
    for key, block in table.groupby(by, dropna=False, sort=True):
        yield (key[0] if isinstance(key, tuple) else key), block


def _fmt(value):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value:.4f}"


def _marks(block):
    """``(crit, auto, paper, on_axis, auto_text)`` of one group's rows."""
    first = block.iloc[0]
    crit, auto, paper = (float(first[c]) for c in ("crit_mu", "auto_mu", "paper_mu"))
    on_axis = first["auto_scale"] == "nn"
    text = f"{_fmt(auto)} (mu_rule {first['auto_rule']}" + (
        ")" if on_axis else ", on the k-th-neighbour scale, not this table's mu axis)")
    return crit, auto, paper, on_axis, text


def _print_table(table, by):
    for key, block in _groups(table, by):
        crit, auto, paper, on_axis, auto_text = _marks(block)
        if by is not None:
            click.echo(f"{by} = {key}")
        click.echo(f"critical mu: {_fmt(crit)}")
        click.echo(f"auto mu:     {auto_text}")
        click.echo(f"paper mu:    {_fmt(paper)} (the paper's rule: first mu >= 1 with no "
                   "irregularity)")
        header = f"{'mu':>10}" + "".join(f"{label:>8}" for _, label in _COUNTS)
        click.echo(header)
        for _, row in block.iterrows():
            mark = []
            if math.isclose(row["mu"], crit, rel_tol=1e-12):
                mark.append("critical")
            if on_axis and math.isclose(row["mu"], auto, rel_tol=1e-12):
                mark.append("auto")
            if math.isclose(row["mu"], paper, rel_tol=1e-12):
                mark.append("paper")
            line = f"{row['mu']:>10.4f}" + "".join(f"{int(row[c]):>8d}" for c, _ in _COUNTS)
            click.echo(line + (f"  <- {' & '.join(mark)}" if mark else ""))
        if by is not None:
            click.echo("")


def _plot(table, by, path):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    blocks = list(_groups(table, by))
    if len(blocks) > 12:
        LOG.warning("--plot draws the first 12 of %d groups", len(blocks))
        blocks = blocks[:12]
    ncols = min(3, len(blocks))
    nrows = math.ceil(len(blocks) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5 * ncols, 3.6 * nrows), squeeze=False)
    for ax in axes.flat[len(blocks):]:
        ax.set_visible(False)
    for ax, (key, block) in zip(axes.flat, blocks):
        for col, label in _COUNTS:
            ax.step(block["mu"], block[col], where="post", label=label)
        crit, auto, paper, on_axis, _ = _marks(block)
        ax.axvline(crit, color="0.4", ls="--", lw=1, label=f"critical mu {crit:.3f}")
        if math.isfinite(paper):
            ax.axvline(paper, color="k", ls=":", lw=1.2, label=f"paper mu {paper:.3f}")
        if on_axis and math.isfinite(auto) and auto != paper:
            ax.axvline(auto, color="C3", ls="-.", lw=1.2, label=f"auto mu {auto:.3f}")
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=1)
        ax.set_xlabel("mu")
        ax.set_ylabel("count")
        ax.set_title(f"{by} = {key}" if by is not None else "mu-spectrum")
        ax.legend(fontsize="small")
    fig.tight_layout()
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.soid-tmp-", suffix=path.suffix,
                               dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)


@click.command(short_help="Critical mu, auto mu and irregularities along mu.",
               epilog=EXAMPLES)
@click.argument("input_path", metavar="INPUT")
@click.option("--plot", "plot_path", metavar="PNG", help="Also draw the spectrum into this image.")
@click.option("--mus", callback=_mus_callback, metavar="LIST",
              help="Comma list of mu values to tabulate (default: around the critical and "
              "automatic mu).")
@click.option("--csv", "as_csv", is_flag=True, help="Print CSV instead of the table.")
@by_opt
@snap_opt
@outlier_factor_opt
@crs_opt
@input_opts
@overwrite_opt
@run_opts
@click.pass_context
@handle_errors
def spectrum(ctx, input_path, plot_path, mus, as_csv, by, snap, outlier_factor, crs, layer,
             where, sql, open_options, s_srs, overwrite, engine, progress, verbose, quiet):
    """Print the mu-spectrum of the point layer INPUT.

    The critical mu (the smallest mu at which every point is covered), the
    automatic mu, and how the numbers of parts, holes, free edges,
    non-manifold vertices and uncovered points change along mu.
    """
    verbose += (ctx.obj or {}).get("verbose", 0)
    quiet = quiet or (ctx.obj or {}).get("quiet", False)
    with setup_logging(verbose, quiet):
        bar = Progress(progress and not quiet)
        if plot_path is not None:
            _check_plot(plot_path, overwrite)
        gdf = open_input(input_path, by=by, layer=layer, where=where, engine=engine,
                         s_srs=s_srs, open_options=open_options, sql=sql)
        bar(0.2)
        table = gdf.soid.spectrum(mus, by=by, snap=snap, crs=crs, outlier_factor=outlier_factor,
                                  progress=progress_span(bar, 0.2, 0.8))
        if table is None or not len(table):
            raise io.EmptyLayerError("no spectrum: the layer has no usable points")
        bar(0.8)
        if as_csv:
            click.echo(table.to_csv(index=False), nl=False)
        else:
            _print_table(table, by)
        if plot_path is not None:
            _plot(table, by, plot_path)
            LOG.info("wrote the plot to '%s'", plot_path)
        bar.done()
