"""The one output schema of soid_geo outlines: accessor, CLI and QGIS share it.

Column names have at most 10 characters, so Shapefiles keep them.  In order:

============  =========  =====================================================
column        dtype      meaning
============  =========  =====================================================
*group keys*  as input   the ``by=`` column(s), null keys kept as a group
``part_id``   int64      only with ``explode=True``: the part (as in labels)
``mu``        float64    the mu used (the automatic one for ``mu="auto"``)
``n_points``  int64      points used (per part with ``explode=True``)
``n_skipped`` int64      rows of the group with a null or empty geometry
``n_parts``   int64      number of parts (1 per exploded row, 0 if empty)
``n_holes``   int64      number of holes
``area_m2``   float64    geodesic area in m^2 (null for a layer without CRS)
``perim_m``   float64    geodesic perimeter in m (null without CRS)
``area``      float64    only for a layer without CRS: planar area, its units^2
``perim``     float64    only for a layer without CRS: planar perimeter
``eoo_km2``   float64    only with ``ranges=True``: extent of occurrence, km^2
                         (geodesic area of the convex hull of the points,
                         raised to the AOO if smaller; null without CRS)
``aoo_km2``   float64    only with ``ranges=True``: area of occupancy, km^2
                         (occupied grid cells times their area; null without
                         CRS)
``n_free``    int64      free edges (kept edge, no kept face) of the group
``n_nonman``  int64      non-manifold vertices of the group
``n_uncov``   int64      points of the group not covered by any part
``mu_rule``   str        why this mu: ``"given"`` or the automatic rule that
                         decided (:data:`MU_RULES`)
``covered``   float64    share of the group's points inside the region
``n_outliers`` int64     points left out as outliers (``mu="auto"``)
``n_bridges`` int64      bridges across long gaps that ``mu="auto"`` cut (two
                         parts the chosen mu joined by a few long faces;
                         0 for a numeric mu)
``status``    str        ``"ok"``, a :data:`STATUSES` word when the automatic
                         choice degenerates, or ``"empty: ..."`` (why the
                         geometry is empty)
============  =========  =====================================================

The geometry column is ``geometry``: MultiPolygon per group, Polygon per part
with ``explode=True`` (a MultiPolygon only where a lon/lat part is split at
the antimeridian).

Provenance (soid_geo version, the parameters, the automatic-mu rule, the
working CRS of each group) goes into ``frame.attrs["soid_geo"]`` as built by
:func:`provenance`; :func:`metadata_items` flattens it into the string
key/value pairs layer metadata takes.

Examples
--------
>>> [name for name, _ in outline_columns(["species"])]  # doctest: +NORMALIZE_WHITESPACE
['species', 'mu', 'n_points', 'n_skipped', 'n_parts', 'n_holes', 'area_m2', 'perim_m',
 'n_free', 'n_nonman', 'n_uncov', 'mu_rule', 'covered', 'n_outliers', 'n_bridges',
 'status']
>>> max(len(name) for name, _ in outline_columns(planar=True, explode=True))
10
"""

import json

from .robust import MU_RULES, STATUSES
from .tuning import AUTO_MIN_HOLE, AUTO_MIN_PART, AUTO_MU_MIN

__all__ = [
    "MAX_NAME",
    "GEOMETRY",
    "PART_ID",
    "STATUS_FIELD",
    "STATUS_OK",
    "STATUS_EMPTY",
    "STATUSES",
    "MU_RULES",
    "AUTO_MU_RULE",
    "outline_columns",
    "spectrum_columns",
    "diagram_columns",
    "irregularity_columns",
    "IRREGULARITY_KINDS",
    "status_empty",
    "provenance",
    "metadata_items",
    "check_names",
]

#: Longest column name a Shapefile (dBase) keeps.
MAX_NAME = 10
#: Name of the geometry column of every output.
GEOMETRY = "geometry"
#: Part id column of exploded outlines (same numbering as the labels).
PART_ID = "part_id"
#: Name of the status column of outlines.
STATUS_FIELD = "status"
#: ``status`` of a group whose outline was computed.
STATUS_OK = "ok"
#: First word of the ``status`` of a row with an empty geometry, then ``": "`` and
#: why (too few or collinear points, over a hemisphere, no face kept at mu).
STATUS_EMPTY = "empty"

#: The automatic choice of mu, in words (for provenance and docs).
AUTO_MU_RULE = (
    f"mu='auto': the paper's rule where it stops early: the smallest mu >= {AUTO_MU_MIN:g} at "
    "which every point (outliers aside) is covered and there is no free edge and no "
    "non-manifold vertex, kept when it is at most 1.5 (mu_rule 'regular'); if every point is "
    "covered by 1.5 but the rule stops later, the first mu from 1 at which the area stops "
    "growing by 3 % a step, on the paper's radius (mu_rule 'settled'); otherwise mu on a "
    "5th-neighbour scale (gross outliers, 8x the median scale, left out), from 1.26 stepped up "
    "while the area still grows by 3 % a step (mu_rule 'stable', 'filled' or 'capped'), parts "
    "of fewer than 10 points left out as outliers, and two parts that mu joins across a long "
    "gap by a few long faces cut apart (column n_bridges); then holes smaller than "
    "min_hole * r^2 are "
    f"closed (default {AUTO_MIN_HOLE:g}, r the mean radius on the hole's ring) and parts "
    f"smaller than min_part * r^2 dropped (default {AUTO_MIN_PART:g}); see docs/method.md"
)

_HEAD = [("mu", "float64"), ("n_points", "int64"), ("n_skipped", "int64"),
         ("n_parts", "int64"), ("n_holes", "int64"),
         ("area_m2", "float64"), ("perim_m", "float64")]
_PLANAR = [("area", "float64"), ("perim", "float64")]
#: Range measures of IUCN Red List criterion B (``ranges=True``).
_RANGES = [("eoo_km2", "float64"), ("aoo_km2", "float64")]
_TAIL = [("n_free", "int64"), ("n_nonman", "int64"), ("n_uncov", "int64"),
         ("mu_rule", "object"), ("covered", "float64"), ("n_outliers", "int64"),
         ("n_bridges", "int64"), ("status", "object")]

#: ``kind`` values of :func:`irregularity_columns` rows.
IRREGULARITY_KINDS = ("free_edge", "nonmanifold", "uncovered", "outlier")


def _keys(by):
    if by is None:
        return []
    return [by] if isinstance(by, str) else list(by)


def outline_columns(by=None, *, planar=False, explode=False, ranges=False):
    """Ordered ``(name, dtype)`` of the attribute columns of an outline.

    Parameters
    ----------
    by : str or list of str, optional
        Group key column(s); their dtype is the input's (``None`` here).
    planar : bool, default False
        The layer has no CRS: planar ``area`` and ``perim`` are added after
        the (null) geodesic ones.
    explode : bool, default False
        One row per part: ``part_id`` follows the keys.
    ranges : bool, default False
        ``eoo_km2`` and ``aoo_km2`` follow the areas.

    Returns
    -------
    list of (str, str or None)

    Examples
    --------
    >>> outline_columns("site", explode=True)[:3]
    [('site', None), ('part_id', 'int64'), ('mu', 'float64')]
    """
    cols = [(k, None) for k in _keys(by)]
    if explode:
        cols.append((PART_ID, "int64"))
    cols += _HEAD
    if planar:
        cols += _PLANAR
    if ranges:
        cols += _RANGES
    return cols + _TAIL


def spectrum_columns(by=None):
    """Ordered ``(name, dtype)`` of :meth:`SoidAccessor.spectrum` output.

    One row per (group, mu); ``crit_mu``, ``auto_mu`` (what ``mu="auto"``
    chooses), ``auto_rule`` (why), ``auto_scale`` (``"nn"``: on the rows' mu
    axis; ``"knn"``: on the k-th-neighbour scale) and ``paper_mu`` (the paper's
    rule, the first regular mu, on the axis) are the group's
    (:meth:`soid_geo.Diagram.marks`) and repeat on its rows.

    Examples
    --------
    >>> [n for n, _ in spectrum_columns()][:3]
    ['mu', 'n_parts', 'n_holes']
    """
    cols = [(k, None) for k in _keys(by)]
    return cols + [("mu", "float64"), ("n_parts", "int64"), ("n_holes", "int64"),
                   ("n_free", "int64"), ("n_nonman", "int64"), ("n_uncov", "int64"),
                   ("crit_mu", "float64"), ("auto_mu", "float64"), ("auto_rule", "object"),
                   ("auto_scale", "object"), ("paper_mu", "float64")]


def diagram_columns(by=None):
    """Ordered ``(name, dtype)`` of :meth:`SoidAccessor.diagram` output (kept triangles).

    Examples
    --------
    >>> [n for n, _ in diagram_columns("g")]
    ['g', 'mu', 'part_id', 'face_mu']
    """
    cols = [(k, None) for k in _keys(by)]
    return cols + [("mu", "float64"), (PART_ID, "int64"), ("face_mu", "float64")]


def irregularity_columns(by=None):
    """Ordered ``(name, dtype)`` of :meth:`SoidAccessor.irregularities` output.

    ``kind`` is one of :data:`IRREGULARITY_KINDS`; ``row`` is the input row
    label of a point (first end for a free edge), ``point`` its number within
    a MultiPoint row (0 for a Point).

    Examples
    --------
    >>> [n for n, _ in irregularity_columns()]
    ['mu', 'kind', 'row', 'point']
    """
    cols = [(k, None) for k in _keys(by)]
    return cols + [("mu", "float64"), ("kind", "object"), ("row", None), ("point", "int64")]


def status_empty(reason):
    """``status`` text of a group with an empty outline.

    Examples
    --------
    >>> status_empty("need at least 3 distinct points to outline a region, got 2")
    'empty: need at least 3 distinct points to outline a region, got 2'
    """
    return f"{STATUS_EMPTY}: {reason}"


def provenance(function, params, *, version, source_crs=None, working_crs=None, notes=()):
    """The ``attrs["soid_geo"]`` dictionary of an output (JSON-serialisable).

    Parameters
    ----------
    function : str
        The accessor method (``"outline"``, ``"labels"``, ...).
    params : dict
        Its parameters as called.
    version : str
        soid_geo version.
    source_crs : str, optional
        The layer's CRS (WKT or authority string).
    working_crs : dict, optional
        Group label -> PROJ string (or ``"planar (no CRS)"``) of the frame the
        group was triangulated in.
    notes : sequence of str
        Things the user should know (Z dropped, rows skipped, ...).

    Examples
    --------
    >>> p = provenance("outline", {"mu": "auto"}, version="0.1.0")
    >>> p["version"], p["params"]["mu"], p["auto_mu_rule"][:9]
    ('0.1.0', 'auto', "mu='auto'")
    """
    return {
        "version": str(version),
        "function": str(function),
        "params": json.loads(json.dumps(params, default=str)),
        "auto_mu_rule": AUTO_MU_RULE,
        "source_crs": source_crs,
        "working_crs": json.loads(json.dumps(working_crs or {}, default=str)),
        "notes": [str(n) for n in notes],
    }


def metadata_items(attrs):
    """Flatten ``attrs["soid_geo"]`` into ``{"soid_<key>": str}`` for layer metadata.

    Parameters
    ----------
    attrs : dict
        A frame's ``attrs`` (or the provenance dictionary itself).

    Returns
    -------
    dict of str to str
        Scalars as text, lists and dictionaries as JSON.

    Examples
    --------
    >>> items = metadata_items({"soid_geo": provenance("outline", {"mu": 1.0}, version="0.1")})
    >>> items["soid_version"], items["soid_params"]
    ('0.1', '{"mu": 1.0}')
    """
    prov = attrs.get("soid_geo", attrs)
    out = {}
    for key, value in prov.items():
        if value is None:
            continue
        out[f"soid_{key}"] = value if isinstance(value, str) else json.dumps(value, default=str)
    return out


def check_names(columns):
    """Raise ``ValueError`` when a soid_geo column name is longer than :data:`MAX_NAME`.

    Group keys are the user's own names and are not checked.

    Examples
    --------
    >>> check_names(["mu", "n_points"])
    >>> check_names(["a_very_long_name"])
    Traceback (most recent call last):
    ...
    ValueError: column names longer than 10 characters: a_very_long_name
    """
    long = [c for c in columns if len(str(c)) > MAX_NAME]
    if long:
        raise ValueError(f"column names longer than {MAX_NAME} characters: {', '.join(long)}")
