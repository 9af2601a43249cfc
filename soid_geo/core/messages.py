"""One message table, three renderings: the words of each shell.

soid_geo speaks to people through three shells: Python (keywords such as
``min_hole=``), the ``soid`` command line (flags such as ``--min-hole``) and
QGIS (parameter labels such as *Close holes smaller than*).  A message that
names a parameter or gives advice is written once, as a template of this
table, and rendered in the words of the shell that shows it:

* ``{p:NAME}`` is the parameter ``NAME`` as the shell spells it
  (:data:`PARAMETERS`);
* ``{a:NAME}`` is a piece of advice in the shell's own terms
  (:data:`ADVICE`), e.g. how to set a CRS;
* any other ``{field}`` is a value given when the error is raised.

Errors of :mod:`soid_geo.core.errors` built with ``Error.words(template,
**values)`` keep the template: ``str(err)`` is the Python rendering, and
:func:`render` (or ``err.render(shell)``) gives the others.  The QGIS plugin
vendors the core by plain copy, so this module imports nothing but the
standard library.

Examples
--------
>>> text = "{p:min_hole} must be a number >= 0, got {value!r}"
>>> render_template(text, "python", value="4")
"min_hole must be a number >= 0, got '4'"
>>> render_template(text, "cli", value="4")
"--min-hole must be a number >= 0, got '4'"
>>> render_template(text, "qgis", value="4")
"'Close holes smaller than (x r^2)' must be a number >= 0, got '4'"
"""

import contextlib
import contextvars
import string

__all__ = ["SHELLS", "PARAMETERS", "ADVICE", "MESSAGES", "render_template", "render", "word",
           "speaking", "current_shell"]

_SHELL = contextvars.ContextVar("soid_geo_shell", default="python")


def current_shell():
    """The shell messages are rendered for now (``"python"`` unless :func:`speaking` says).

    Examples
    --------
    >>> current_shell()
    'python'
    """
    return _SHELL.get()


@contextlib.contextmanager
def speaking(shell):
    """Render every message (``str(err)``, warnings, status texts) for ``shell`` inside.

    The ``soid`` command runs inside ``speaking("cli")``, the QGIS plugin
    inside ``speaking("qgis")``.

    Examples
    --------
    >>> from soid_geo.core.errors import InvalidParameterError
    >>> err = InvalidParameterError.words("{p:min_part} must be >= 0")
    >>> with speaking("cli"):
    ...     print(err)
    --min-part must be >= 0
    >>> print(err)
    min_part must be >= 0
    """
    if shell not in SHELLS:
        raise ValueError(f"shell must be one of {', '.join(SHELLS)}, not {shell!r}")
    token = _SHELL.set(shell)
    try:
        yield shell
    finally:
        _SHELL.reset(token)

#: The shells that render messages.
SHELLS = ("python", "cli", "qgis")

#: Parameter -> its spelling in each shell (python, cli, qgis).  The QGIS
#: spellings are the algorithms' parameter labels, quoted as a user sees them.
PARAMETERS = {
    "mu": ("mu", "--mu", "'mu'"),
    "mu_min": ("mu_min", "--mu-min", "'Lowest automatic mu'"),
    "by": ("by=", "--by", "'Group field (one outline per value)'"),
    "crs": ("crs=", "--crs", "the working CRS"),
    "snap": ("snap", "--snap", "'Snap distance (points closer are merged)'"),
    "min_hole": ("min_hole", "--min-hole", "'Close holes smaller than (x r^2)'"),
    "min_part": ("min_part", "--min-part", "'Drop parts smaller than (x r^2)'"),
    "outlier_factor": ("outlier_factor", "--outlier-factor",
                       "'Outlier factor for automatic mu (0: keep every point)'"),
    "explode": ("explode", "--explode", "'One feature per part'"),
    "on_group_error": ("on_group_error", "-strict", "'Stop on a group that fails'"),
    "source_crs": ("crs= of read_layer (or gdf.set_crs)", "-s_srs", "the layer's CRS"),
    "target_crs": ("to_crs()", "-t_srs", "the output CRS"),
    "spill_dir": ("spill_dir", "--spill", "the spill directory"),
}

#: Advice -> its wording in each shell (python, cli, qgis).
ADVICE = {
    "set_crs": (
        "set it first with gdf.set_crs('EPSG:4326') (or the CRS the data are in)",
        "assign it with -s_srs EPSG:4326 (or the CRS the data are in)",
        "set the layer's CRS (Layer Properties > Source > Assigned Coordinate Reference System)",
    ),
    "to_lonlat": (
        "reproject it to lon/lat first (gdf.to_crs('EPSG:4326'))",
        "reproject it to lon/lat first (ogr2ogr -t_srs EPSG:4326)",
        "reproject it to lon/lat first (Vector > Data Management Tools > Reproject Layer)",
    ),
    "to_polar": (
        "reproject the layer to a polar CRS, e.g. gdf.to_crs('EPSG:3413') (north) or "
        "gdf.to_crs('EPSG:3031') (south)",
        "reproject it to a polar CRS, e.g. ogr2ogr -t_srs EPSG:3413 (north) or "
        "EPSG:3031 (south), or give --crs EPSG:3413",
        "reproject the layer to a polar CRS such as EPSG:3413 (north) or EPSG:3031 (south) "
        "(Vector > Data Management Tools > Reproject Layer)",
    ),
    "metric_crs": (
        "pass a metric crs=",
        "give a metric --crs",
        "reproject the layer to a metric conformal CRS (Reproject Layer)",
    ),
    "split_groups": (
        "split it into regional groups (e.g. with by=)",
        "split it into regional groups (e.g. with --by FIELD)",
        "split it into regional groups (e.g. with a 'Group field')",
    ),
    "to_points": (
        "turn them into points first, e.g. gdf.set_geometry(gdf.representative_point()), "
        "or select the point rows",
        "turn them into points first (--geometry vertices or --geometry centroids), or "
        "select the point rows with -where",
        "turn them into points first (Vector > Geometry Tools > Centroids, or Extract "
        "Vertices), or select the point features",
    ),
    "name_xy": (
        "name them with open_options={'X_POSSIBLE_NAMES': 'lon', 'Y_POSSIBLE_NAMES': 'lat'}",
        "name them with -oo X_POSSIBLE_NAMES=lon -oo Y_POSSIBLE_NAMES=lat",
        "load the file with Layer > Add Layer > Add Delimited Text Layer and choose the X and "
        "Y fields",
    ),
    "group_errors_fatal": (
        "pass on_group_error='raise' to stop instead",
        "pass -strict to stop instead",
        "tick 'Stop on a group that fails' to stop instead",
    ),
}

#: Option -> the values it takes, in each shell's words (python, cli, qgis): what a
#: refusal says the value must be.  The core checks the bounds (diagram.validate_mu,
#: check_number); each shell maps its own spelling of "none" (the CLI's ``none``,
#: QGIS's 0 or an empty field) onto the core's value, so only the wording differs.
RULES = {
    "mu": ("a positive finite number or 'auto'", "a number above 0, or auto",
           "above 0 (or tick 'Choose mu automatically')"),
    "snap": ("a distance >= 0", "a distance >= 0", "0 or more"),
    "outlier_factor": ("None or a number > 1", "a number above 1, or none",
                       "0 (keep every point) or above 1"),
    "min_hole": ("a number >= 0", "a number >= 0", "0 or more, or empty"),
    "min_part": ("a number >= 0", "a number >= 0", "0 or more, or empty"),
}

#: Messages with interface words, by name (templates of :func:`render_template`).
MESSAGES = {
    "bad_group": "{count} of {total} outline row(s) have an empty geometry (the reason is "
    "in their status), first {first}; {a:group_errors_fatal}",
    "beyond_points": "{count} of {total} point(s) lie more than a hemisphere from the others "
    "(strays far from the rest, found on the sphere): left out of the region (labelled -1, "
    "reported as outliers); the projection is centred on the others",
    "far_points": "{count} point(s) lie more than {factor:g} times the spread of the others "
    "away (first at row {row}); at double precision the others would merge into one, "
    "so they were left out (labelled -1, reported as outliers)",
}


def word(kind, name, shell=None):
    """A parameter (``kind="p"``), advice (``"a"``) or value rule (``"r"``) in ``shell``'s words.

    Examples
    --------
    >>> word("p", "snap", "cli"), word("p", "snap", "qgis")
    ('--snap', "'Snap distance (points closer are merged)'")
    >>> word("r", "outlier_factor", "cli")
    'a number above 1, or none'
    """
    table = {"p": PARAMETERS, "a": ADVICE, "r": RULES}[kind]
    shell = shell or current_shell()
    i = SHELLS.index(shell) if shell in SHELLS else 0
    entry = table.get(name)
    if entry is None:
        return name
    return entry[i]


class _Kind(str):
    """``p`` or ``a`` in a template: the format spec names the entry."""


class _Formatter(string.Formatter):
    def __init__(self, shell):
        self.shell = shell

    def get_field(self, field_name, args, kwargs):
        if field_name in ("p", "a", "r"):
            return _Kind(field_name), field_name
        return super().get_field(field_name, args, kwargs)

    def format_field(self, value, format_spec):
        if isinstance(value, _Kind):
            return word(str(value), format_spec, self.shell)
        return super().format_field(value, format_spec)


def render_template(template, shell=None, **values):
    """``template`` with its ``{p:...}``, ``{a:...}`` and value fields filled for ``shell``.

    Examples
    --------
    >>> render_template("{count} group(s): {a:split_groups}", "cli", count=2)
    '2 group(s): split it into regional groups (e.g. with --by FIELD)'
    """
    return _Formatter(shell or current_shell()).vformat(template, (), values)


def render(err, shell=None):
    """The message of ``err`` in the words of ``shell`` (its plain text if it has no template).

    Examples
    --------
    >>> from soid_geo.core.errors import InvalidParameterError
    >>> err = InvalidParameterError.words("{p:by} needs {a:set_crs}")
    >>> render(err, "cli")
    '--by needs assign it with -s_srs EPSG:4326 (or the CRS the data are in)'
    >>> render(ValueError("plain"), "cli")
    'plain'
    """
    if hasattr(err, "render"):
        return err.render(shell)
    return str(err)
