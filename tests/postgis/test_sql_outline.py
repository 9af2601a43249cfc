"""soid_outline() in SQL: the PL/Python aggregate and function on the core, in a real server."""

import shutil
import subprocess

import geopandas as gpd
import numpy as np
import pytest
import shapely

import soid_geo.geo  # noqa: F401  (registers .soid)
from soid_geo.geo import postgis

from .test_cli_postgis import sites

CORE = postgis.Path(postgis.__file__).resolve().parents[1] / "core"


@pytest.fixture(scope="session")
def core_dir(pg_server):
    """soid_geo's core copied as soid_geo_core where the server's python3 can read it."""
    if pg_server.folder is None:
        pytest.skip("the server's folder is unknown (set SOID_PG_DIR)")
    if pg_server.psql("SELECT count(*) FROM pg_available_extensions "
                      "WHERE name = 'plpython3u'").strip() != "1":
        pytest.skip("no plpython3u on the server (apt-get install postgresql-plpython3-15)")
    target = pg_server.folder / "python"
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(CORE, target / "soid_geo_core",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for path in [target, *target.rglob("*")]:
        path.chmod(0o755 if path.is_dir() else 0o644)
    return target


@pytest.fixture
def sql(pg, core_dir):
    """The test's schema with soid_outline() installed; its connection finds the core."""
    pg.conninfo = pg.conninfo.replace("options='", f"options='-csoid.python_path={core_dir} ")
    pg.source = "PG:" + pg.conninfo
    postgis.install_outline_sql(pg.source)
    return pg


def _geoms(pg, query):
    rows = gpd.read_postgis(query, pg.engine(), geom_col="g")
    return rows


def test_aggregate_equals_the_accessor(sql):
    frame = sites().rename_geometry("geom")
    sql.load(frame, "pts")
    for mu in ("1", "'auto'", "1.3"):
        got = _geoms(sql, f"SELECT site, soid_outline(geom, {mu}) AS g FROM pts "
                          "GROUP BY site ORDER BY site")
        want = frame.soid.outline(mu=float(mu) if mu[0] != "'" else "auto", by="site")
        want = want.sort_values("site").reset_index(drop=True)
        assert got["site"].tolist() == want["site"].tolist()
        assert shapely.equals(got.geometry.values, want.geometry.values).all(), mu
        assert got.crs.to_epsg() == 32635
    assert sql.scalar("SELECT bool_and(ST_IsValid(g)) AND bool_and(GeometryType(g) = "
                      "'MULTIPOLYGON') FROM (SELECT soid_outline(geom, 'auto') g FROM pts "
                      "GROUP BY site) q") == "t"
    # the array form and the default mu (1)
    arr = _geoms(sql, "SELECT soid_outline(array_agg(geom), 'auto') AS g FROM pts "
                      "WHERE site = 'ring'")
    agg = _geoms(sql, "SELECT soid_outline(geom, 'auto') AS g FROM pts WHERE site = 'ring'")
    one = _geoms(sql, "SELECT soid_outline(geom) AS g FROM pts WHERE site = 'ring'")
    assert arr.geometry.iloc[0].equals(agg.geometry.iloc[0])
    ring = frame[frame["site"] == "ring"]
    assert one.geometry.iloc[0].equals(ring.soid.outline(mu=1).geometry.iloc[0])
    (part,) = arr.geometry.iloc[0].geoms
    assert len(part.interiors) == 1


def test_lonlat_points_are_outlined_on_the_sphere(sql):
    frame = sites().to_crs(4326).rename_geometry("geom")
    sql.load(frame, "ll")
    got = _geoms(sql, "SELECT site, soid_outline(geom, 1) AS g FROM ll GROUP BY site "
                      "ORDER BY site")
    want = frame.soid.outline(mu=1, by="site").sort_values("site")
    assert got.crs.to_epsg() == 4326
    assert [len(g.geoms) for g in got.geometry] == [len(g.geoms) for g in want.geometry]
    assert [sum(len(p.interiors) for p in g.geoms) for g in got.geometry] == \
        want["n_holes"].tolist()
    # vertices are input points, as the accessor's
    pts = {tuple(p) for p in shapely.get_coordinates(frame.geometry.values)}
    assert {tuple(v) for v in shapely.get_coordinates(got.geometry.values)} <= pts
    assert np.allclose(shapely.area(got.geometry.values), shapely.area(want.geometry.values),
                       rtol=1e-9)


def test_errors_and_degenerate_groups(sql):
    sql.load(sites().rename_geometry("geom"), "pts")
    exe = str(sql.server.bin / "psql")
    proc = subprocess.run([exe, "-X", "-d", sql.conninfo, "-c",
                           "SELECT soid_outline(geom, 'x') FROM pts"],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "mu must be a positive number or 'auto'" in proc.stderr
    assert sql.scalar("SELECT ST_AsText(soid_outline(geom)) FROM pts WHERE val < 2") == \
        "MULTIPOLYGON EMPTY"
    assert sql.scalar("SELECT ST_AsText(soid_outline(ARRAY[]::geometry[]))") == \
        "MULTIPOLYGON EMPTY"


def test_lonlat_outline_across_the_antimeridian_is_split_as_the_accessor_splits_it(sql):
    # a jittered grid from 178 E to 178 W around Fiji, with a hole on the antimeridian
    rng = np.random.default_rng(7)
    lon, lat = np.meshgrid(np.arange(178.0, 182.0, 0.1), np.arange(-18.0, -16.0, 0.1))
    pts = np.column_stack([lon.ravel(), lat.ravel()]) + rng.uniform(-0.02, 0.02, (lon.size, 2))
    pts = pts[np.hypot(pts[:, 0] - 180.0, pts[:, 1] + 17.0) > 0.45]
    pts[:, 0] = (pts[:, 0] + 180.0) % 360.0 - 180.0
    frame = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*pts.T), crs=4326).rename_geometry(
        "geom")
    sql.load(frame, "fiji")
    got = _geoms(sql, "SELECT soid_outline(geom, 1) AS g FROM fiji").geometry.iloc[0]
    want = frame.soid.outline(mu=1).geometry.iloc[0]
    assert got.is_valid and got.geom_type == "MultiPolygon"
    xmin, _, xmax, _ = got.bounds
    assert xmin >= -180.0 and xmax <= 180.0 and xmin < -179 and xmax > 179  # both sides
    assert len(got.geoms) == 2  # one part, cut at the antimeridian; the hole is cut too
    assert shapely.equals(got, want)
    # vertices are input points or on the cut
    inputs = {tuple(p) for p in pts}
    verts = shapely.get_coordinates(got)
    assert all(tuple(v) in inputs or abs(v[0]) == 180.0 for v in verts)


def test_lonlat_strays_on_other_continents_are_left_out_as_the_accessor_leaves_them(sql):
    from tests.geo.test_strays import _state

    frame = _state(n=800, seed=4).rename_geometry("geom")
    sql.load(frame, "occ")
    for mu in ("'auto'", "8"):
        got = _geoms(sql, f"SELECT soid_outline(geom, {mu}) AS g FROM occ").geometry.iloc[0]
        want = frame.soid.outline(mu="auto" if mu == "'auto'" else 8.0).geometry.iloc[0]
        assert got.is_valid and not got.is_empty
        assert shapely.equals(got, want), mu
        if mu == "'auto'":  # the state's region, not across the globe (mu=8 bridges strays)
            x0, _, x1, _ = got.bounds
            assert -86.5 <= x0 and x1 <= -83
