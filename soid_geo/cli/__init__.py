"""The ``soid`` command-line tool (click); see :mod:`soid_geo.cli.main`."""
