"""Plumbing shared by the ``soid`` commands: one-line errors, logging, progress.

Errors: every failure ends as one line on stderr, ``soid <command>: error:
<message>``, and an exit status: 2 for usage errors (bad option values,
names that do not exist: input path, layer, field, driver, output folder),
1 for everything else (unreadable or unsuitable data, refused overwrite,
failed write).  No traceback, unless ``-vv`` asks for one on an unexpected
error.

Examples
--------
>>> import click
>>> from click.testing import CliRunner
>>> from soid_geo.core.errors import InvalidMuError
>>> @click.command()
... @click.pass_context
... @handle_errors
... def bad(ctx):
...     raise InvalidMuError("mu must be positive")
>>> r = CliRunner().invoke(bad, [])
>>> r.exit_code, r.output.strip()
(2, 'soid: error: mu must be positive')
"""

from __future__ import annotations

import contextlib
import functools
import logging
import traceback
import warnings

import click

from ..core.errors import InvalidParameterError, SoidError
from ..core.messages import speaking

__all__ = ["CliError", "Interrupted", "handle_errors", "setup_logging", "soid_path", "Progress",
           "LOG", "committed_outputs"]

#: Logger of the command-line tool (stderr through :func:`setup_logging`).
LOG = logging.getLogger("soid_geo.cli")


class CliError(click.ClickException):
    """A one-line error with an exit code (2: usage error, 1: other failure)."""

    def __init__(self, message, exit_code=1, prefix="soid"):
        super().__init__(message)
        self.exit_code = exit_code
        self.prefix = prefix

    def show(self, file=None):
        """Print ``<prefix>: error: <message>`` on one line of stderr."""
        text = " ".join(str(self.format_message()).split())
        click.echo(f"{self.prefix}: error: {text}", err=True, file=file)


class Interrupted(CliError):
    """Ctrl-C, told as what really happened to the outputs (exit 130).

    Examples
    --------
    >>> print(Interrupted([]).format_message())
    interrupted (Ctrl-C): nothing was written, every output is as it was
    >>> print(Interrupted(["out.gpkg"]).format_message())
    interrupted (Ctrl-C) after the outputs were complete: out.gpkg written in full
    """

    def __init__(self, committed=(), prefix="soid"):
        from .commands.common import redact  # a PG: output's password stays hidden

        done = [redact(p) for p in committed]
        if done:
            text = (f"interrupted (Ctrl-C) after the outputs were complete: "
                    f"{', '.join(done)} written in full")
        else:
            text = "interrupted (Ctrl-C): nothing was written, every output is as it was"
        super().__init__(text, 130, prefix)


#: ``ctx.meta`` key of the outputs a command has moved into place (:func:`committed_outputs`).
_COMMITTED = "soid_geo.committed"


def committed_outputs(ctx):
    """The list in which a command's writer records the outputs it has moved into place.

    A Ctrl-C at any later moment of the command (its last messages, closing
    its log) is then told as "written in full" by :func:`handle_errors`, not
    as "nothing was written".
    """
    return ctx.meta.setdefault(_COMMITTED, [])


def soid_path(ctx):
    """``soid <command>`` whatever name the program was started under (CliRunner: ``cli``)."""
    if ctx is None:
        return "soid"
    return " ".join(["soid"] + ctx.command_path.split()[1:])


def _message(err):
    text = " ".join(str(err).split())
    return text or type(err).__name__


def handle_errors(func):
    """Decorate a command callback (after ``click.pass_context``): errors become :class:`CliError`.

    The wrapped callback must take the click context as its first argument.
    """

    @functools.wraps(func)
    def wrapper(ctx, *args, **kwargs):
        prefix = soid_path(ctx)
        level = int(kwargs.get("verbose") or 0) + int((ctx.obj or {}).get("verbose", 0))
        # Every message of the run (errors, warnings, status texts) in
        # command-line words: flags, not Python keywords.
        with speaking("cli"):
            return _run(func, ctx, prefix, level, *args, **kwargs)

    return wrapper


def _run(func, ctx, prefix, level, *args, **kwargs):
    """Call the command callback; every error becomes a one-line :class:`CliError`."""
    try:
        return func(ctx, *args, **kwargs)
    except (click.ClickException, click.exceptions.Exit, click.Abort):
        raise
    except KeyboardInterrupt:  # told with the outputs already in place, if any
        done = ctx.meta.get(_COMMITTED, []) if ctx is not None else []
        raise Interrupted(done, prefix) from None
    except BrokenPipeError:  # click ends this quietly
        raise
    except InvalidParameterError as err:
        raise CliError(_message(err), 2, prefix) from None
    except SoidError as err:
        raise CliError(_message(err), 1, prefix) from None
    except MemoryError:
        raise CliError("out of memory", 1, prefix) from None
    except OSError as err:
        where = f" '{err.filename}'" if getattr(err, "filename", None) else ""
        reason = err.strerror or _message(err)
        raise CliError(f"{reason}{where}", 1, prefix) from None
    except Exception as err:
        if level >= 2:
            click.echo(traceback.format_exc().rstrip(), err=True)
        hint = "" if level >= 2 else " (run with -vv for a traceback)"
        raise CliError(f"{type(err).__name__}: {_message(err)}{hint}", 1, prefix) from None


# The progress line being drawn, if any: a log line first ends it.
_LINE = {"open": False}


def _end_progress_line():
    if _LINE["open"]:
        click.echo("", err=True)
        _LINE["open"] = False


class _EchoHandler(logging.Handler):
    """Log records to the current stderr (click.echo resolves it at call time)."""

    def emit(self, record):
        try:
            msg = " ".join(record.getMessage().split())
            if record.levelno >= logging.WARNING:
                msg = f"warning: {msg}"
            _end_progress_line()
            click.echo(f"soid: {msg}", err=True)
        except Exception:  # pragma: no cover - logging must never raise
            self.handleError(record)


@contextlib.contextmanager
def setup_logging(verbose=0, quiet=False):
    """Send soid's log and Python warnings to stderr, one line each.

    ``quiet`` keeps only errors; ``verbose`` 1 adds notes (INFO), 2 debug.
    """
    level = logging.ERROR if quiet else (
        logging.WARNING if verbose <= 0 else logging.INFO if verbose == 1 else logging.DEBUG)
    root = logging.getLogger("soid_geo")
    handler = _EchoHandler()
    old_level, old_propagate = root.level, root.propagate
    root.addHandler(handler)
    root.setLevel(level)
    root.propagate = False

    def show(message, category, filename, lineno, file=None, line=None):
        if not quiet:
            LOG.warning("%s", message)

    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.showwarning = show
        try:
            yield LOG
        finally:
            root.removeHandler(handler)
            root.setLevel(old_level)
            root.propagate = old_propagate


class Progress:
    r"""GDAL-style progress on stderr, as ``ogr2ogr -progress`` prints it.

    Parameters
    ----------
    enabled : bool
        When False every call is a no-op.

    Examples
    --------
    >>> from click.testing import CliRunner
    >>> import click
    >>> @click.command()
    ... def run():
    ...     p = Progress(True)
    ...     p(0.5)
    ...     p.done()
    >>> CliRunner().invoke(run).output
    '0...10...20...30...40...50...60...70...80...90...100 - done.\n'
    """

    def __init__(self, enabled):
        self.enabled = bool(enabled)
        self.shown = -1  # last tick printed, in steps of 2.5 %

    def __call__(self, fraction):
        """Advance to ``fraction`` (0..1) of the work; never goes back."""
        if not self.enabled:
            return
        tick = int(max(0.0, min(1.0, float(fraction))) * 40 + 1e-9)
        out = []
        for t in range(self.shown + 1, tick + 1):
            out.append(f"{t * 10 // 4}" if t % 4 == 0 else ".")
        if out:
            self.shown = tick
            click.echo("".join(out), err=True, nl=False)
            _LINE["open"] = True

    def done(self):
        """Complete the line."""
        if not self.enabled:
            return
        self(1.0)
        click.echo(" - done.", err=True)
        _LINE["open"] = False
        self.enabled = False
