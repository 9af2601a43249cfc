"""The ``soid`` command: ogr-style command-line access to soid_geo.

``soid outline INPUT OUTPUT`` writes the outline layer of a point layer,
``soid spectrum INPUT`` prints how parts, holes and irregularities change
along mu.  Console script ``soid = soid_geo.cli.main:cli``.

Examples
--------
>>> from click.testing import CliRunner
>>> r = CliRunner().invoke(cli, ["--version"])
>>> r.output.startswith("soid ")
True
"""

from __future__ import annotations

import sys

import click

from .commands.explore import explore
from .commands.outline import outline
from .commands.spectrum import spectrum
from .options import quiet_opt, verbose_opt
from .util import CliError, soid_path

__all__ = ["cli", "SoidGroup"]

EPILOG = """\b
Examples (on the files in sample_data/):
  soid outline sample_data/quartic_samples.gpkg quartic.gpkg --layer r0_010
  soid outline sample_data/country_samples.gpkg countries.gpkg --by name --mu auto
  soid spectrum sample_data/quartic_samples.gpkg --layer r0_020 --plot spectrum.png
  soid explore sample_data/quartic_samples.gpkg quartic.html --layer r0_010 --mu 0.9

\b
Exit status: 0 success, 1 failure (unreadable or unsuitable data, refused
overwrite), 2 usage error (bad option value, missing input, unknown layer,
field or driver, missing output folder).
"""


def _version():
    import soid_geo

    return soid_geo.__version__


def _one_line_usage(err):
    """A click usage error as one line naming the command and how to get help."""
    ctx = err.ctx
    path = soid_path(ctx)
    hint = f" (see '{path} --help')" if ctx is not None else ""
    message = err.format_message()
    flags = _optional_value_flags(ctx.command) if ctx is not None else []
    if isinstance(err, click.NoSuchOption) and _is_number(err.option_name) and flags:
        # click reads '--grow=-3' as --grow alone then an option '-3' (a flag whose
        # value may be left out); click's own token is cut ('-0.5' reads '-0')
        message = (f"a negative number is no value of {' or '.join(flags)} "
                   "(each flag's range is in --help)")
    return CliError(f"{message}{hint}", err.exit_code, path)


def _optional_value_flags(command):
    """The flags of ``command`` whose value may be left out ('--grow' alone)."""
    return [p.opts[0] for p in command.params
            if isinstance(p, click.Option) and not p.is_flag
            and isinstance(p.flag_value, str)]


def _is_number(text):
    try:
        float(text)
    except (TypeError, ValueError):
        return False
    return True


class SoidGroup(click.Group):
    """A click group whose errors are all one line on stderr, never a traceback."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True,
             **extra):
        """Run the command; in standalone mode print errors on one line and exit."""
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.UsageError as err:
            _one_line_usage(err).show()
            sys.exit(err.exit_code)
        except CliError as err:
            err.show()
            sys.exit(err.exit_code)
        except click.ClickException as err:
            CliError(err.format_message(), err.exit_code, prog_name or "soid").show()
            sys.exit(err.exit_code)
        except click.Abort:
            click.echo("soid: aborted", err=True)
            sys.exit(130)
        except BrokenPipeError:  # `soid spectrum x | head`
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) and not isinstance(rv, bool) else 0)


@click.group(cls=SoidGroup, epilog=EPILOG,
             context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(_version(), "--version", prog_name="soid",
                      message="%(prog)s %(version)s (soid_geo)")
@verbose_opt
@quiet_opt
@click.pass_context
def cli(ctx, verbose, quiet):
    """Regions from point layers with the sphere-of-influence diagram.

    Reads any vector format GDAL reads (and GeoParquet), writes outlines as
    MultiPolygons with holes; lon/lat data is handled on the sphere.
    Progress and messages go to stderr.
    """
    ctx.ensure_object(dict)
    ctx.obj["verbose"] = verbose
    ctx.obj["quiet"] = quiet


cli.add_command(outline)
cli.add_command(spectrum)
cli.add_command(explore)
