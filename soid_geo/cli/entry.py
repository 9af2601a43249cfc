"""The ``soid`` console script: a one-line message when the CLI extra is missing.

The base install (numpy, scipy, shapely) outlines arrays; the command line
needs click and the GDAL stack (geopandas, pyogrio), which come with the
``cli`` extra.  This module imports none of them until they are known to be
there, so ``soid`` without them says what to install instead of a traceback.
"""

import os
import signal
import sys
from importlib.metadata import PackageNotFoundError, version

#: What the command line needs beyond the base install (distribution names).
NEEDS = ("click", "geopandas", "pyogrio", "pyproj")


def _installed(name):
    # Installed distributions, not importlib.util.find_spec: a find_spec of
    # geopandas would consume the import hook that registers ``.soid``.
    try:
        version(name)
    except PackageNotFoundError:
        return False
    return True


def missing_modules():
    """The distributions of :data:`NEEDS` not installed here."""
    return [name for name in NEEDS if not _installed(name)]


def main():
    """Run ``soid``, or exit 2 with one line naming the extra to install."""
    missing = missing_modules()
    if missing:
        print(f"soid: the command line needs the 'cli' extra ({', '.join(missing)} not "
              "installed): pip install 'soid_geo[cli]'", file=sys.stderr)
        sys.exit(2)
    from .main import cli

    try:
        cli()
    except SystemExit as done:
        if done.code == 130:
            # Interrupted: the outputs are settled (committed or rolled back) and the
            # message is out. Leave without the interpreter's teardown: an interrupt
            # can land while a worker thread of numpy or GDAL is mid-task, and tearing
            # modules down under it crashed the process (seen once: SIGSEGV after the
            # message, instead of exit 130).
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(130)
        raise
    finally:
        # The command has ended and said how (outputs committed or not): a
        # Ctrl-C from here on would only kill the interpreter's shutdown,
        # silently, once Python has reset its handlers.
        signal.signal(signal.SIGINT, signal.SIG_IGN)


if __name__ == "__main__":  # python -m soid_geo.cli.entry
    main()
