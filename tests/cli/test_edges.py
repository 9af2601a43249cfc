"""Trust at the edges (issue #13) through the ``soid`` command, on real files.

Each case runs the installed ``soid`` in a subprocess: truncated and corrupt
inputs refused with nothing written, CSV and Darwin Core read straight in,
0..360 longitudes, one bad group, command-line words, a full disk with two
outputs, Ctrl-C after the outputs are in place.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
import zipfile

import geopandas as gpd
import numpy as np
import pyogrio
import pytest
import shapely

from .helpers import SOID, folder_listing


def soid(*args, cwd=None, timeout=300):
    return subprocess.run([str(SOID), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def one_line(r, code):
    """Failed with ``code``: one line of the project's own on stderr, no traceback."""
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("soid outline: error: "), r.stderr
    assert "Traceback" not in r.stderr
    return lines[0]


def points(n=3000, seed=1, crs="EPSG:3857", scale=1000.0):
    xy = np.random.default_rng(seed).random((n, 2)) * scale
    return gpd.GeoDataFrame({"k": np.arange(n)}, geometry=gpd.points_from_xy(*xy.T), crs=crs)


# -- layers read whole or not at all -------------------------------------------------


@pytest.fixture
def shapefile(tmp_path):
    path = tmp_path / "pts.shp"
    points().to_file(path)
    return path


def cut(path, dest, keep):
    data = open(path, "rb").read()
    open(dest, "wb").write(data[:keep] if isinstance(keep, int) else data[: int(len(data) * keep)])


def test_truncated_shapefile_fails_and_writes_nothing(tmp_path, shapefile):
    # the case: a .shp cut short after 1,067 of its 3,000 records
    src = tmp_path / "in"
    src.mkdir()
    for part in tmp_path.glob("pts.*"):
        shutil.copy(part, src / part.name)
    cut(shapefile, src / "pts.shp", 100 + 28 * 1067 + 5)
    out = tmp_path / "out"
    out.mkdir()
    msg = one_line(soid("outline", src / "pts.shp", out / "o.gpkg", "--labels", out / "l.shp"),
                   1)
    assert "truncated" in msg and "pts.shp" in msg and "nothing was written" in msg
    assert folder_listing(out) == []


def test_truncated_shapefile_with_a_patched_header_is_caught_by_its_index(tmp_path, shapefile):
    data = bytearray(open(shapefile, "rb").read())
    keep = 100 + 28 * 2000
    data = data[:keep]
    data[24:28] = (keep // 2).to_bytes(4, "big")  # header made to agree with the cut
    open(shapefile, "wb").write(bytes(data))
    msg = one_line(soid("outline", shapefile, tmp_path / "o.gpkg"), 1)
    assert "records lie beyond its end" in msg
    assert not (tmp_path / "o.gpkg").exists()


def test_gdal_read_errors_are_errors(tmp_path, shapefile):
    # bypass the structural checks: GDAL's own "Error in fread()" must stop the run
    code = (
        "import sys; from soid_geo.geo import io; io._check_structure = lambda p: None\n"
        "try:\n    io.read_layer(sys.argv[1])\n"
        "except io.InputReadError as e:\n    print(e)\n"
    )
    cut(shapefile, shapefile, 0.5)
    r = subprocess.run([sys.executable, "-c", code, str(shapefile)], capture_output=True,
                       text=True, timeout=120)
    assert "GDAL reported an error" in r.stdout and "fread" in r.stdout, r


@pytest.mark.parametrize("ext, frac", [("gpkg", 0.5), ("gpkg", 0.999), ("geojson", 0.6),
                                       ("fgb", 0.3), ("fgb", 0.8), ("gml", 0.5),
                                       ("sqlite", 0.999)])
def test_truncated_files_fail_with_a_clear_message(tmp_path, ext, frac):
    full = tmp_path / f"full.{ext}"
    pyogrio.write_dataframe(points(), full)
    bad = tmp_path / f"bad.{ext}"
    cut(full, bad, frac)
    msg = one_line(soid("outline", bad, tmp_path / "o.gpkg"), 1)
    assert "bad." in msg
    assert not (tmp_path / "o.gpkg").exists()
    assert not (tmp_path / "o.gpkg").exists()


def test_complete_files_still_read(tmp_path):
    for ext in ("gpkg", "geojson", "fgb", "gml", "sqlite", "shp"):
        full = tmp_path / f"full.{ext}"
        pyogrio.write_dataframe(points(500), full)
        r = soid("outline", full, tmp_path / f"o_{ext}.gpkg", "-q")
        assert r.returncode == 0, (ext, r.stderr)


# -- odd geometries --------------------------------------------------------------------


def test_polygons_refused_in_cli_words_or_used_as_asked(tmp_path):
    polys = [shapely.box(i, 0, i + 0.8, 0.8).buffer(0.1) for i in range(5)]
    src = tmp_path / "polys.gpkg"
    gpd.GeoDataFrame({"k": range(5)}, geometry=polys, crs=3857).to_file(src)
    msg = one_line(soid("outline", src, tmp_path / "o.gpkg"), 1)
    assert "Polygon" in msg and "--geometry vertices" in msg and "gdf." not in msg
    r = soid("outline", src, tmp_path / "v.gpkg", "--geometry", "vertices")
    assert r.returncode == 0, r.stderr
    v = gpd.read_file(tmp_path / "v.gpkg")
    assert v.n_points.iloc[0] == sum(len(set(p.exterior.coords)) for p in polys)
    r = soid("outline", src, tmp_path / "c.gpkg", "--geometry", "centroids")
    assert r.returncode == 0
    assert gpd.read_file(tmp_path / "c.gpkg").n_points.iloc[0] == 5


def test_z_and_m_dropped_and_said(tmp_path):
    src = tmp_path / "zm.gpkg"
    xy = np.random.default_rng(2).random((300, 2))
    g = gpd.GeoDataFrame(geometry=gpd.points_from_xy(xy[:, 0], xy[:, 1], np.ones(300)),
                         crs=3857)
    g.to_file(src)
    r = soid("outline", src, tmp_path / "o.gpkg")
    assert r.returncode == 0
    assert "Z values" in r.stderr and "dropped" in r.stderr


def test_null_empty_and_multipoints(tmp_path):
    xy = np.random.default_rng(4).random((400, 2))
    geoms = list(gpd.points_from_xy(*xy.T))
    geoms[:3] = [None, shapely.Point(), shapely.MultiPoint(xy[:50])]
    src = tmp_path / "odd.gpkg"
    gpd.GeoDataFrame({"k": range(400)}, geometry=geoms, crs=3857).to_file(src)
    r = soid("outline", src, tmp_path / "o.gpkg", "--labels", tmp_path / "l.gpkg")
    assert r.returncode == 0, r.stderr
    o = gpd.read_file(tmp_path / "o.gpkg")
    assert o.n_skipped.iloc[0] == 2 and o.n_points.iloc[0] == 397 + 50
    assert len(gpd.read_file(tmp_path / "l.gpkg")) == 397 + 50  # MultiPoint exploded


# -- CSV and Darwin Core ---------------------------------------------------------------

GBIF_COLUMNS = ["gbifID", "datasetKey", "occurrenceID", "kingdom", "species",
                "scientificName", "countryCode", "locality", "decimalLatitude",
                "decimalLongitude", "coordinateUncertaintyInMeters", "eventDate", "year",
                "basisOfRecord"]


def gbif_lines(n=400, seed=7, bad=(5, 9)):
    rng = np.random.default_rng(seed)
    lon, lat = rng.uniform(10, 12, n), rng.uniform(45, 46, n)
    sp = rng.choice(["Abies alba", "Picea abies"], n)
    lines = ["\t".join(GBIF_COLUMNS)]
    for i in range(n):
        la, lo = f"{lat[i]:.5f}", f"{lon[i]:.5f}"
        if i == bad[0]:
            la = ""
        if i == bad[1]:
            lo = "12,3E"
        loc = 'Bosco "grande", sud' if i % 7 == 0 else "x"  # a quote: GBIF does not quote
        lines.append("\t".join([str(1000 + i), "abc", f"occ{i}", "Plantae", sp[i],
                                sp[i] + " L.", "IT", loc, la, lo, "10", "2020-01-01",
                                str(2000 + i % 25), "HUMAN_OBSERVATION"]))
    return lines


def dwca(path, lines):
    fields = "\n".join(f'    <field index="{i}" term="http://rs.tdwg.org/dwc/terms/{c}"/>'
                       for i, c in enumerate(GBIF_COLUMNS) if i)
    meta = f"""<archive xmlns="http://rs.tdwg.org/dwc/text/" metadata="eml.xml">
  <core encoding="UTF-8" fieldsTerminatedBy="\\t" linesTerminatedBy="\\n" fieldsEnclosedBy=""
        ignoreHeaderLines="1" rowType="http://rs.tdwg.org/dwc/terms/Occurrence">
    <files><location>occurrence.txt</location></files>
    <id index="0" />
{fields}
  </core>
</archive>"""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("meta.xml", meta)
        z.writestr("occurrence.txt", "\n".join(lines) + "\n")
        z.writestr("verbatim.txt", "a\tb\n1\t2\n")
        z.writestr("eml.xml", "<eml/>")
    return path


@pytest.mark.parametrize("name", ["occurrence.txt", "gbif_simple.csv", "dwca.zip"])
def test_gbif_and_darwin_core_straight_in(tmp_path, name):
    lines = gbif_lines()
    src = tmp_path / name
    if name.endswith(".zip"):
        dwca(src, lines)
    else:
        src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "o.gpkg"
    r = soid("outline", src, out, "--by", "species", "--labels", tmp_path / "l.gpkg")
    assert r.returncode == 0, r.stderr
    assert "decimalLongitude/decimalLatitude" in r.stderr and "EPSG:4326" in r.stderr
    assert "2 of 400 row(s) have an empty or unparsable coordinate" in r.stderr
    o = gpd.read_file(out)
    assert o.crs.to_epsg() == 4326
    assert sorted(o.species) == ["Abies alba", "Picea abies"]
    assert o.n_skipped.sum() == 2 and o.n_points.sum() == 398  # counted, not dropped
    labels = gpd.read_file(tmp_path / "l.gpkg")
    assert len(labels) == 400
    assert labels.locality.str.contains('"').any()  # a quote is text, as GBIF means it


@pytest.mark.parametrize("header, crs", [("lon,lat", 4326), ("longitude,latitude", 4326),
                                         ("Long;Lat", 4326), ("x,y", None)])
def test_csv_spellings(tmp_path, header, crs):
    sep = ";" if ";" in header else ","
    rng = np.random.default_rng(3)
    xy = np.column_stack([rng.uniform(10, 12, 300), rng.uniform(45, 46, 300)])
    src = tmp_path / "pts.csv"
    src.write_text("id" + sep + header + "\n" + "\n".join(
        f"{i}{sep}{x}{sep}{y}" for i, (x, y) in enumerate(xy)) + "\n")
    r = soid("outline", src, tmp_path / "o.gpkg")
    assert r.returncode == 0, r.stderr
    cols = header.replace(sep, "/")
    assert f"columns {cols}" in r.stderr
    o = gpd.read_file(tmp_path / "o.gpkg")
    assert (o.crs.to_epsg() if o.crs else None) == crs
    if crs is None:  # x/y with a CRS given
        r = soid("outline", src, tmp_path / "g.gpkg", "-s_srs", "EPSG:4326")
        assert r.returncode == 0 and "CRS given EPSG:4326" in r.stderr
        assert gpd.read_file(tmp_path / "g.gpkg").crs.to_epsg() == 4326


def test_open_options_and_s_srs_still_override(tmp_path):
    rng = np.random.default_rng(3)
    xy = rng.random((300, 4)) * 1000
    src = tmp_path / "pts.csv"
    src.write_text("lon,lat,px,py\n" + "\n".join(",".join(map(str, row)) for row in xy) + "\n")
    r = soid("outline", src, tmp_path / "o.gpkg", "-oo", "X_POSSIBLE_NAMES=px", "-oo",
             "Y_POSSIBLE_NAMES=py", "-s_srs", "EPSG:3857")
    assert r.returncode == 0, r.stderr
    assert "columns px/py" in r.stderr and "CRS given EPSG:3857" in r.stderr
    o = gpd.read_file(tmp_path / "o.gpkg")
    assert o.crs.to_epsg() == 3857
    assert o.total_bounds[0] >= xy[:, 2].min() - 1e-9


def test_table_without_coordinates_is_one_clear_error(tmp_path):
    src = tmp_path / "t.csv"
    src.write_text("a,b\n1,2\n3,4\n")
    msg = one_line(soid("outline", src, tmp_path / "o.gpkg"), 1)
    assert "no coordinate columns" in msg and "-oo X_POSSIBLE_NAMES=" in msg
    assert not (tmp_path / "o.gpkg").exists()


# -- 0..360 longitudes -----------------------------------------------------------------


def test_longitudes_0_360_come_out_within_180(tmp_path):
    rng = np.random.default_rng(3)
    lon, lat = rng.uniform(160, 200, 1500), rng.uniform(-30, 0, 1500)  # across 180
    src = tmp_path / "quakes.gpkg"
    gpd.GeoDataFrame(geometry=gpd.points_from_xy(lon, lat), crs=4326).to_file(src)
    out = tmp_path / "o.gpkg"
    r = soid("outline", src, out, "--mu", "1.5", "--diagram", tmp_path / "d.gpkg", "-v")
    assert r.returncode == 0, r.stderr
    assert "wrapped into [-180, 180]" in r.stderr
    for path in (out, tmp_path / "d.gpkg"):
        g = gpd.read_file(path)
        xmin, _, xmax, _ = g.total_bounds
        assert -180 <= xmin and xmax <= 180
        assert g.is_valid.all()
    o = gpd.read_file(out)
    # the same region written -180..180 gives the same area
    src2 = tmp_path / "q180.gpkg"
    gpd.GeoDataFrame(geometry=gpd.points_from_xy(np.where(lon > 180, lon - 360, lon), lat),
                     crs=4326).to_file(src2)
    assert soid("outline", src2, tmp_path / "o2.gpkg", "--mu", "1.5").returncode == 0
    o2 = gpd.read_file(tmp_path / "o2.gpkg")
    assert abs(o.area_m2.iloc[0] - o2.area_m2.iloc[0]) <= 1e-6 * o2.area_m2.iloc[0]


# -- one bad group ---------------------------------------------------------------------


@pytest.fixture
def groups(tmp_path):
    rng = np.random.default_rng(5)
    rows = []

    def add(name, lon, lat):
        rows.extend((name, x, y) for x, y in zip(lon, lat))

    add("good", rng.uniform(0, 5, 300), rng.uniform(40, 45, 300))
    add("world", rng.uniform(-180, 180, 300), rng.uniform(-60, 60, 300))
    add("two", [1, 2], [1, 2])
    add("good2", rng.uniform(20, 25, 300), rng.uniform(40, 45, 300))
    n, x, y = zip(*rows)
    path = tmp_path / "groups.gpkg"
    gpd.GeoDataFrame({"name": n}, geometry=gpd.points_from_xy(x, y), crs=4326).to_file(path)
    return path


def test_one_bad_group_is_a_row_the_others_written(tmp_path, groups):
    out = tmp_path / "o.gpkg"
    r = soid("outline", groups, out, "--by", "name")
    assert r.returncode == 0, r.stderr
    warn = [line for line in r.stderr.splitlines() if "warning" in line]
    assert len(warn) == 1 and "2 of 4 outline row(s) have an empty geometry" in warn[0]
    assert "-strict" in warn[0] and "on_group_error" not in warn[0]
    o = gpd.read_file(out).set_index("name")
    assert (o.loc[["good", "good2"], "status"] == "ok").all()
    assert o.loc["world"].geometry is None or o.loc["world"].geometry.is_empty
    assert o.loc["world", "status"].startswith("empty: the points spread")
    assert "--by" in o.loc["world", "status"] and "by=" not in o.loc["world", "status"]
    assert o.loc["two", "status"].startswith("empty: need at least 3")


def test_strict_makes_a_bad_group_fatal(tmp_path, groups):
    out = tmp_path / "o.gpkg"
    msg = one_line(soid("outline", groups, out, "--by", "name", "-strict"), 1)
    assert "group name=" in msg
    assert not out.exists()


# -- words of the command line ---------------------------------------------------------


def test_cli_messages_speak_flags(tmp_path):
    src = tmp_path / "p.gpkg"
    points(300).to_file(src)
    cases = [
        (["--crs", "EPSG:4326"], "--crs", 1),
        (["--min-hole", "-1"], "--min-hole", 2),
    ]
    for extra, word, code in cases:
        r = soid("outline", src, tmp_path / "o.gpkg", *extra)
        assert r.returncode == code, r.stderr
        assert word in r.stderr and "crs=" not in r.stderr and "gdf." not in r.stderr
    bare = tmp_path / "bare.gpkg"
    g = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*(np.random.default_rng(1).random((300, 2))
                                                         * [20, 10] + [5, 40]).T))
    g.to_file(bare)
    r = soid("outline", bare, tmp_path / "b.gpkg", "--crs", "EPSG:3857")
    assert r.returncode == 1
    assert "-s_srs EPSG:4326" in r.stderr and "set_crs" not in r.stderr


# -- full disk, two outputs --------------------------------------------------------------


@pytest.fixture
def small_disk(tmp_path):
    """A 300 kB tmpfs (root only): a disk that fills up."""
    mount = tmp_path / "disk"
    mount.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(mount)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        if os.environ.get("SOID_REQUIRE_ALL"):
            pytest.fail(f"cannot mount a small tmpfs: {r.stderr}")
        pytest.skip(f"cannot mount a small tmpfs: {r.stderr.strip()}")
    yield mount
    subprocess.run(["umount", str(mount)], check=False)


@pytest.mark.parametrize("second", ["labels.gpkg", "labels.shp", "outline.gpkg"])
def test_full_disk_two_outputs_all_or_nothing(tmp_path, small_disk, second):
    src = tmp_path / "p.gpkg"
    points(3000).to_file(src)
    out = small_disk / "outline.gpkg"
    r = soid("outline", src, out, "--labels", small_disk / second)
    msg = one_line(r, 1)
    assert "the disk is full" in msg and "nothing was written" in msg
    assert folder_listing(small_disk) == []


def test_full_disk_keeps_what_was_there(tmp_path, small_disk):
    src = tmp_path / "p.gpkg"
    points(300).to_file(src)
    out = small_disk / "outline.fgb"
    assert soid("outline", src, out).returncode == 0
    before = open(out, "rb").read()
    big = tmp_path / "big.gpkg"
    points(20_000).to_file(big)  # its labels alone outgrow the small disk
    msg = one_line(soid("outline", big, out, "-overwrite", "--labels",
                        small_disk / "labels.shp"), 1)
    assert "the disk is full" in msg
    assert open(out, "rb").read() == before
    assert folder_listing(small_disk) == ["outline.fgb"]


# -- Ctrl-C ---------------------------------------------------------------------------


def test_ctrl_c_says_what_really_happened(tmp_path):
    """Interrupts sent at many moments: the message always matches the files."""
    src = tmp_path / "p.gpkg"
    points(60_000).to_file(src)
    said = set()
    for delay in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0):
        out = tmp_path / f"run{uuid.uuid4().hex[:6]}"
        out.mkdir()
        proc = subprocess.Popen([str(SOID), "outline", src, out / "o.gpkg", "--labels",
                                 out / "l.gpkg", "-progress"], stderr=subprocess.PIPE,
                                text=True, bufsize=0)
        first = proc.stderr.read(1)  # the progress line has started: soid is running
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=120)
        err = first + rest
        files = folder_listing(out)
        assert "Traceback" not in err
        if proc.returncode == 0:
            said.add("done")
            assert files == ["l.gpkg", "o.gpkg"]
        else:
            assert proc.returncode == 130, err
            if "nothing was written" in err:
                said.add("nothing")
                assert files == []
            else:
                said.add("complete")
                assert "written in full" in err, err
                assert files == ["l.gpkg", "o.gpkg"]
                assert len(gpd.read_file(out / "l.gpkg")) == 60_000
    assert said  # at least one kind of ending was seen


def test_ctrl_c_as_the_command_ends_says_the_outputs_are_in_place(tmp_path, monkeypatch):
    """A Ctrl-C after the outputs were moved into place (the command closing its log):
    they are said "written in full", never "nothing was written".  A signal that late
    was seen once in a fresh-clone suite (tests/cli/test_subprocess.py's GeoPackage run);
    here it is raised at that moment on purpose."""
    import contextlib

    from click.testing import CliRunner

    from soid_geo.cli.commands import outline as outline_cmd
    from soid_geo.cli.main import cli

    src = tmp_path / "p.gpkg"
    points(2_000).to_file(src)
    real = outline_cmd.setup_logging

    @contextlib.contextmanager
    def interrupted_on_exit(*args, **kwargs):
        with real(*args, **kwargs) as log:
            yield log
        raise KeyboardInterrupt  # the moment between the last write and the exit

    monkeypatch.setattr(outline_cmd, "setup_logging", interrupted_on_exit)
    r = CliRunner().invoke(cli, ["outline", str(src), str(tmp_path / "o.gpkg"), "--labels",
                                 str(tmp_path / "l.gpkg")])
    assert r.exit_code == 130, r.output
    assert "written in full" in r.stderr and "nothing was written" not in r.stderr
    assert "o.gpkg" in r.stderr and "l.gpkg" in r.stderr
    assert len(gpd.read_file(tmp_path / "l.gpkg")) == 2_000
