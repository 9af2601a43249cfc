-- soid_outline: outlines from SQL, on soid_geo's core, in PL/Python.
--
--   SELECT grp, soid_outline(geom, 'auto') FROM pts GROUP BY grp;       -- aggregate
--   SELECT soid_outline(array_agg(geom), 1.2) FROM pts;                  -- on an array (faster)
--
-- Returns one MultiPolygon per group (valid, holes allowed, vertices taken
-- from the input points, the input SRID); mu is a number or 'auto' (the
-- core's automatic choice, outliers left out), as `soid outline --mu`.
-- Lon/lat input (a geographic SRID) is projected with the core's oblique
-- stereographic projection centred on the group (ST_Transform); the result
-- keeps the input coordinates, and a part across the antimeridian is split
-- there into pieces within [-180, 180] (as the accessor does); strays on other
-- continents are left out, with a NOTICE (as the accessor does).  Fewer than
-- three distinct points, or all on one line: an empty MultiPolygon and a
-- NOTICE.
--
-- Install (see docs/usage.md, "Outlines in SQL"):
--   1. the server's PL/Python and numpy/scipy for the server's python3:
--        apt-get install postgresql-plpython3-15 python3-numpy python3-scipy
--   2. soid_geo's core where the server's python3 finds it, as package
--      soid_geo_core (it needs only numpy and scipy):
--        cp -r soid_geo/core /usr/local/lib/python3/dist-packages/soid_geo_core
--      or any folder readable by the server, named by the setting
--      soid.python_path (ALTER DATABASE gis SET soid.python_path = '/srv/soid';),
--      or a soid_geo installed for that python3;
--   3. as a superuser (plpython3u is untrusted), in the database:
--        CREATE EXTENSION IF NOT EXISTS postgis;
--        CREATE EXTENSION IF NOT EXISTS plpython3u;
--        \i soid_geo/geo/sql/soid_outline.sql
-- Re-running this file replaces the functions.

-- Import the core once per session (into PL/Python's GD).
CREATE OR REPLACE FUNCTION soid_outline_load()
RETURNS void LANGUAGE plpython3u AS $$
import importlib
import sys

extra = plpy.execute("SELECT current_setting('soid.python_path', true) AS p")[0]["p"]
if extra and extra not in sys.path:
    sys.path.insert(0, extra)
try:
    core = importlib.import_module("soid_geo_core")
except ImportError:
    try:
        core = importlib.import_module("soid_geo.core")
    except ImportError:
        plpy.error("soid_outline: soid_geo's core is not importable by the server's "
                   "python3 (copy soid_geo/core as soid_geo_core into its site-packages, "
                   "or SET soid.python_path to a folder holding soid_geo_core)")
GD["soid_core"] = core

$$;

-- The core on (x, y) arrays: WKB of the MultiPolygon, vertices taken from
-- (vx, vy) by index (the input coordinates when (x, y) is a projection of them).
-- Lon/lat (vx, vy) whose outline crosses the antimeridian: the rings are laid
-- out in continuous longitudes (the core's lonlat rules), some beyond +-180, for
-- soid_outline() to cut at the antimeridian.
DROP FUNCTION IF EXISTS soid_outline_wkb(float8[], float8[], float8[], float8[], text);
DROP FUNCTION IF EXISTS soid_outline_wkb(float8[], float8[], float8[], float8[], text, boolean);
CREATE OR REPLACE FUNCTION soid_outline_wkb(x float8[], y float8[], vx float8[], vy float8[],
                                            mu text, geographic boolean DEFAULT false,
                                            leave_out boolean[] DEFAULT NULL)
RETURNS bytea LANGUAGE plpython3u IMMUTABLE PARALLEL SAFE AS $$
import importlib
import struct

import numpy as np

if "soid_core" not in GD:
    plpy.execute("SELECT soid_outline_load()")
core = GD["soid_core"]
text = (mu or "1").strip()
try:
    value = "auto" if text.lower() == "auto" else float(text)
    value = core.validate_mu(value)
except Exception:
    plpy.error(f"soid_outline: mu must be a positive number or 'auto', not '{text}'")
xy = np.column_stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)])
try:
    leave = None if leave_out is None else np.asarray(leave_out, dtype=bool)
    rings = core.Diagram(xy, leave_out=leave).reconstruct(value).rings
except core.errors.DegenerateInputError as err:
    plpy.notice(f"soid_outline: {err}; returning an empty MultiPolygon")
    rings = []
vxy = np.column_stack([np.asarray(vx, dtype=float), np.asarray(vy, dtype=float)])
parts = [[vxy[ring] for ring in part] for part in rings]
if geographic and parts:
    lonlat = importlib.import_module(core.__name__ + ".lonlat")
    every = [ring for part in parts for ring in part]
    if any(lonlat.ring_winding(ring) for ring in every):
        plpy.error("soid_outline: a part contains a pole, which lon/lat cannot show in one "
                   "piece; ST_Transform the points to a polar SRID (EPSG:3413 north, "
                   "EPSG:3031 south) and outline them there")
    if lonlat.needs_split(every):
        laid = []
        for part in parts:
            shell = lonlat.unwrapped(part[0])[0]
            middle = 0.5 * (shell[:, 0].min() + shell[:, 0].max())
            holes = []
            for hole in part[1:]:
                hole = lonlat.unwrapped(hole)[0]
                # the copy of the hole (360 degrees apart) that lies in this shell
                turns = np.round((middle - hole[:, 0].mean()) / 360.0)
                holes.append(hole + np.array([360.0 * turns, 0.0]))
            laid.append([shell] + holes)
        parts = laid
out = [struct.pack("<BII", 1, 6, len(parts))]
for part in parts:
    out.append(struct.pack("<BII", 1, 3, len(part)))
    for ring in part:
        closed = np.vstack([ring, ring[:1]])
        out.append(struct.pack("<I", len(closed)))
        out.append(np.ascontiguousarray(closed, dtype="<f8").tobytes())
return b"".join(out)
$$;

-- The conformal frame of lon/lat points (PROJ string), from the core, centred on
-- the points other than strays found on the sphere; ``beyond``: the strays more
-- than a hemisphere away, to be left out of the diagram (as the accessor does).
DROP FUNCTION IF EXISTS soid_outline_frame(float8[], float8[]);
CREATE OR REPLACE FUNCTION soid_outline_frame(lon float8[], lat float8[],
                                              OUT proj text, OUT beyond boolean[])
LANGUAGE plpython3u IMMUTABLE PARALLEL SAFE AS $$
import importlib

import numpy as np

if "soid_core" not in GD:
    plpy.execute("SELECT soid_outline_load()")
core = GD["soid_core"]
projection = importlib.import_module(core.__name__ + ".projection")
try:
    proj, far = projection.conformal_frame(np.asarray(lon, dtype=float),
                                           np.asarray(lat, dtype=float))
except Exception as err:
    plpy.error(f"soid_outline: {err}")
if far.any():
    messages = importlib.import_module(core.__name__ + ".messages")
    plpy.notice("soid_outline: " + messages.render_template(
        messages.MESSAGES["beyond_points"], count=int(far.sum()), total=len(far)))
return proj, far.tolist() if far.any() else None
$$;

-- On an array of points (Points or MultiPoints, one SRID; NULL and empty skipped).
CREATE OR REPLACE FUNCTION soid_outline(geoms geometry[], mu text DEFAULT '1')
RETURNS geometry LANGUAGE plpgsql STABLE AS $$
DECLARE
    vx float8[]; vy float8[]; px float8[]; py float8[];
    srids int[]; the_srid int; geographic boolean; frame text; outline geometry;
    beyond boolean[];
BEGIN
    SELECT array_agg(ST_X(d.geom)), array_agg(ST_Y(d.geom)), array_agg(DISTINCT ST_SRID(d.geom))
      INTO vx, vy, srids
      FROM unnest(geoms) AS g, ST_Dump(g) AS d
     WHERE g IS NOT NULL AND NOT ST_IsEmpty(g);
    IF EXISTS (SELECT 1 FROM unnest(geoms) AS g, ST_Dump(g) AS d
                WHERE g IS NOT NULL AND GeometryType(d.geom) <> 'POINT') THEN
        RAISE EXCEPTION 'soid_outline: the geometries must be points or multipoints';
    END IF;
    IF cardinality(srids) > 1 THEN
        RAISE EXCEPTION 'soid_outline: the points have several SRIDs (%): ST_Transform them to one',
            array_to_string(srids, ', ');
    END IF;
    the_srid := coalesce(srids[1], 0);
    IF vx IS NULL THEN
        RETURN ST_SetSRID(ST_GeomFromText('MULTIPOLYGON EMPTY'), the_srid);
    END IF;
    SELECT proj4text LIKE '%+proj=longlat%' INTO geographic FROM spatial_ref_sys s
     WHERE s.srid = the_srid;
    px := vx; py := vy;
    IF coalesce(geographic, false) THEN
        -- lon/lat: the diagram in the core's conformal frame, output in lon/lat
        SELECT f.proj, f.beyond INTO frame, beyond FROM soid_outline_frame(vx, vy) AS f;
        SELECT array_agg(ST_X(p.g) ORDER BY p.i), array_agg(ST_Y(p.g) ORDER BY p.i) INTO px, py
          FROM (SELECT i, ST_Transform(ST_SetSRID(ST_MakePoint(vx[i], vy[i]), the_srid), frame) AS g
                  FROM generate_subscripts(vx, 1) AS i) AS p;
    END IF;
    outline := ST_GeomFromWKB(soid_outline_wkb(px, py, vx, vy, mu, coalesce(geographic, false),
                                               beyond));
    IF coalesce(geographic, false) AND (ST_XMin(outline) < -180 OR ST_XMax(outline) > 180) THEN
        -- parts across the antimeridian: cut each into the world's windows, shift the
        -- pieces back into [-180, 180], and give the shifted vertices their exact input
        -- longitude again ((lon + 360) - 360 need not be lon)
        SELECT ST_Multi(ST_Collect(ST_Translate(piece.geom, -360.0 * piece.k, 0)))
          INTO outline
          FROM (SELECT (ST_Dump(ST_CollectionExtract(ST_Intersection(p.geom,
                          ST_MakeEnvelope(360.0 * k - 180, -90, 360.0 * k + 180, 90)), 3))).geom,
                       k
                  FROM ST_Dump(outline) AS p, generate_series(-1, 1) AS k) AS piece;
        outline := ST_Snap(outline, (SELECT ST_Collect(ST_MakePoint(vx[i], vy[i]))
                                       FROM generate_subscripts(vx, 1) AS i), 1e-9);
    END IF;
    RETURN ST_SetSRID(outline, the_srid);
END
$$;

CREATE OR REPLACE FUNCTION soid_outline(geoms geometry[], mu float8)
RETURNS geometry LANGUAGE sql STABLE AS $$ SELECT soid_outline(geoms, mu::text) $$;

-- The aggregate: points are gathered in the session's PL/Python dictionary
-- (one list per group, a bigint key as the state: O(1) per row; an array
-- state would be copied at every row), then outlined by soid_outline(geometry[], text).
CREATE OR REPLACE FUNCTION soid_outline_step(state bigint, geom geometry, mu text)
RETURNS bigint LANGUAGE plpython3u AS $$
groups = GD.setdefault("soid_groups", {})
key = state
if key is None:
    key = GD.get("soid_next", 0) + 1
    GD["soid_next"] = key
    groups[key] = ([], mu)
if geom is not None:
    groups[key][0].append(geom)
return key
$$;

CREATE OR REPLACE FUNCTION soid_outline_step(state bigint, geom geometry, mu float8)
RETURNS bigint LANGUAGE sql AS $$ SELECT soid_outline_step(state, geom, mu::text) $$;

CREATE OR REPLACE FUNCTION soid_outline_step(state bigint, geom geometry)
RETURNS bigint LANGUAGE sql AS $$ SELECT soid_outline_step(state, geom, '1'::text) $$;

CREATE OR REPLACE FUNCTION soid_outline_final(state bigint)
RETURNS geometry LANGUAGE plpython3u AS $$
if state is None:
    return None
geoms, mu = GD.setdefault("soid_groups", {}).pop(state, ([], "1"))
plan = GD.get("soid_plan")
if plan is None:
    plan = plpy.prepare("SELECT soid_outline($1::geometry[], $2) AS g", ["text[]", "text"])
    GD["soid_plan"] = plan
return plpy.execute(plan, [geoms, mu])[0]["g"]
$$;

DROP AGGREGATE IF EXISTS soid_outline(geometry, text);
DROP AGGREGATE IF EXISTS soid_outline(geometry, float8);
DROP AGGREGATE IF EXISTS soid_outline(geometry);
CREATE AGGREGATE soid_outline(geometry, text) (
    SFUNC = soid_outline_step, STYPE = bigint, FINALFUNC = soid_outline_final);
CREATE AGGREGATE soid_outline(geometry, float8) (
    SFUNC = soid_outline_step, STYPE = bigint, FINALFUNC = soid_outline_final);
CREATE AGGREGATE soid_outline(geometry) (
    SFUNC = soid_outline_step, STYPE = bigint, FINALFUNC = soid_outline_final);
