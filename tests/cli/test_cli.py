"""The ``soid`` command through click's CliRunner: each command, format, engine, bad input."""

import json
import shutil

import geopandas as gpd
import numpy as np
import pandas as pd
import pyogrio
import pytest
import shapely
from click.testing import CliRunner

from soid_geo.cli.main import cli
from soid_geo.core import schema
from soid_geo.geo import io

from .helpers import (
    BAD,
    ENGINES,
    FORMATS,
    GDAL_FORMATS,
    dataset_paths,
    digest,
    folder_listing,
    sample_frame,
    write_frame,
)


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def one_line_error(result, code, *needles):
    """The run failed with ``code``, one line on stderr naming each needle, nothing on stdout."""
    assert result.exit_code == code, (result.exit_code, result.output)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("soid"), lines[0]
    assert "error:" in lines[0]
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert result.stdout == ""
    return lines[0]


def read_out(path, layer=None, engine="pyogrio"):
    return io.read_layer(path, layer=layer, engine=engine, check=False)


def check_outline(out, n_rows=1, parts=2, holes=2, crs="EPSG:3857"):
    assert len(out) == n_rows
    assert out.crs == crs
    assert (out["n_parts"] == parts).all()
    assert (out["n_holes"] == holes).all()
    assert out.geometry.is_valid.all()
    assert (out["status"] == "ok").all()
    names = [n for n, _ in schema.outline_columns()]
    assert [c for c in out.columns if c in names] == names


@pytest.fixture
def gpkg(tmp_path, frame):
    return write_frame(frame, tmp_path / "points.gpkg", layer="pts")


@pytest.fixture
def outdir(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    return d


# --------------------------------------------------------------------------
# help and version


def test_version_and_help():
    import soid_geo

    r = run("--version")
    assert r.exit_code == 0 and soid_geo.__version__ in r.stdout
    r = run("--help")
    assert r.exit_code == 0
    for word in ("outline", "spectrum", "sample_data/", "Exit status"):
        assert word in r.stdout
    for cmd in ("outline", "spectrum"):
        r = run(cmd, "--help")
        assert r.exit_code == 0 and "Examples:" in r.stdout and "sample_data/" in r.stdout
    r = run("outline", "-h")
    # --help names every column of the shared schema (one home: core/schema.py)
    flat = " ".join(r.stdout.split())
    for name, _ in schema.outline_columns(planar=True):
        assert name in flat, f"outline --help does not name the column {name!r}"
    for opt in ("-nln", "-t_srs", "-s_srs", "-where", "-lco", "-overwrite", "-append",
                "-progress", "--labels", "--diagram", "--irregularities", "--engine"):
        assert opt in r.stdout


@pytest.mark.parametrize("args", [["--grow=-3"], ["--smooth", "-0.5"]])
def test_negative_optional_value_says_so(tmp_path, gpkg, args):
    """click reads '--grow=-3' as a flag and an option '-3': the error says what is wrong."""
    r = run("outline", gpkg, tmp_path / "o.gpkg", *args)
    one_line_error(r, 2, "negative number", "--grow", "--smooth")
    assert "No such option" not in r.stderr and not (tmp_path / "o.gpkg").exists()


# --------------------------------------------------------------------------
# formats and engines


@pytest.mark.parametrize("engine", ENGINES)
def test_outline_each_input_format(input_path, outdir, engine):
    before = digest(input_path)
    out = outdir / "o.gpkg"
    r = run("outline", input_path, out, "--engine", engine)
    assert r.exit_code == 0, r.output
    check_outline(read_out(out, engine=engine))
    assert digest(input_path) == before


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("fmt", list(FORMATS))
def test_outline_each_output_format(gpkg, outdir, fmt, engine):
    out = outdir / f"o{FORMATS[fmt]}"
    r = run("outline", gpkg, out, "--engine", engine)
    assert r.exit_code == 0, r.output
    got = read_out(out, engine=engine)
    check_outline(got)
    assert got["n_points"].iloc[0] == 344
    # nothing else in the folder: no temporary leftovers
    assert folder_listing(outdir) == sorted(p.name for p in dataset_paths(out))


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("ext", [".gpkg", ".fgb", ".geojson", ".parquet", ".shp"])
def test_provenance_in_output_metadata(gpkg, outdir, ext, engine):
    import soid_geo

    out = outdir / f"o{ext}"
    assert run("outline", gpkg, out, "--mu", "auto", "--engine", engine).exit_code == 0
    if ext == ".parquet":
        import pyarrow.parquet as pq

        meta = json.loads(pq.read_schema(out).metadata[b"soid"])
    elif ext == ".shp":  # QGIS metadata sidecar
        import xml.etree.ElementTree as ET

        words = ET.parse(outdir / "o.qmd").getroot().find("keywords")
        meta = dict(k.text.split("=", 1) for k in words)
    elif ext == ".gpkg":
        meta = pyogrio.read_info(out)["layer_metadata"]
    else:
        meta = json.loads(pyogrio.read_info(out)["layer_metadata"]["DESCRIPTION"])
    params = meta["soid_params"]
    params = json.loads(params) if isinstance(params, str) else params  # GPKG: key/value text
    assert meta["soid_version"] == soid_geo.__version__
    assert meta["soid_function"] == "outline"
    assert params["mu"] == "auto"
    assert "smallest mu" in meta["soid_auto_mu_rule"]
    assert meta["soid_command"].startswith(f"soid outline {gpkg} {out} --mu auto")
    assert "points.gpkg" in meta["soid_source"]


# --------------------------------------------------------------------------
# method options


def test_by_mu_list_explode(gpkg, outdir):
    out = outdir / "o.gpkg"
    r = run("outline", gpkg, out, "--by", "site", "--mu", "1,1.2")
    assert r.exit_code == 0, r.output
    got = read_out(out)
    assert got[["site", "mu"]].values.tolist() == [["a", 1.0], ["a", 1.2], ["b", 1.0],
                                                   ["b", 1.2]]
    check_outline(got, n_rows=4, parts=1, holes=1)
    out2 = outdir / "parts.gpkg"
    assert run("outline", gpkg, out2, "--explode").exit_code == 0
    parts = read_out(out2)
    assert sorted(parts["part_id"]) == [0, 1]
    assert (parts["n_holes"] == 1).all()


def test_mu_auto_and_filters(gpkg, outdir):
    assert run("outline", gpkg, outdir / "a.gpkg", "--mu", "auto").exit_code == 0
    a = read_out(outdir / "a.gpkg")
    assert a["mu"].iloc[0] >= 1.0 and a["status"].iloc[0] == "ok"
    # holes of the annuli are about 28 r^2: a bound above closes them
    assert run("outline", gpkg, outdir / "h.gpkg", "--min-hole", "1000").exit_code == 0
    assert read_out(outdir / "h.gpkg")["n_holes"].iloc[0] == 0
    assert run("outline", gpkg, outdir / "p.gpkg", "--min-part", "1e9").exit_code == 0
    assert read_out(outdir / "p.gpkg")["n_parts"].iloc[0] == 0


def test_snap_crs_and_reprojection(gpkg, outdir):
    r = run("outline", gpkg, outdir / "t.gpkg", "-t_srs", "EPSG:4326", "--crs", "EPSG:3395",
            "--snap", "1")
    assert r.exit_code == 0, r.output
    got = read_out(outdir / "t.gpkg")
    check_outline(got, crs="EPSG:4326")
    assert got.total_bounds[2] < 1  # degrees now


def test_s_srs_assigns_a_crs(tmp_path, outdir, frame):
    bare = write_frame(frame.set_crs(None, allow_override=True), tmp_path / "bare.gpkg")
    # no CRS: planar measures in layer units
    assert run("outline", bare, outdir / "planar.gpkg").exit_code == 0
    planar = read_out(outdir / "planar.gpkg")
    assert planar["area_m2"].isna().all() and planar["area"].iloc[0] > 0
    assert run("outline", bare, outdir / "s.gpkg", "-s_srs", "EPSG:3857").exit_code == 0
    check_outline(read_out(outdir / "s.gpkg"))


@pytest.mark.parametrize("engine", ENGINES)
def test_csv_input_with_open_options(tmp_path, outdir, frame, engine):
    table = frame.drop(columns="geometry").assign(px=frame.geometry.x, py=frame.geometry.y)
    csv = tmp_path / "pts.csv"
    table.to_csv(csv, index=False)
    r = run("outline", csv, outdir / "o.gpkg", "-oo", "X_POSSIBLE_NAMES=px", "-oo",
            "Y_POSSIBLE_NAMES=py", "-s_srs", "EPSG:3857", "--engine", engine)
    assert r.exit_code == 0, r.output
    check_outline(read_out(outdir / "o.gpkg"))
    # without them the CSV has no geometry: a one-line error, no output
    r = run("outline", csv, outdir / "p.gpkg", "--engine", engine)
    one_line_error(r, 1, "pts.csv")
    assert not (outdir / "p.gpkg").exists()


def example_lines():
    """Every `soid ...` example line of the help texts and docs/cli.md, as argument lists."""
    import re
    import shlex

    from .helpers import REPO

    lines = run("--help").stdout.splitlines()
    for cmd in ("outline", "spectrum"):
        lines += run(cmd, "--help").stdout.splitlines()
    # a shell line continued with a backslash is one command
    lines += (REPO / "docs" / "cli.md").read_text().replace("\\\n", " ").splitlines()
    out = []
    for line in lines:
        if not re.match(r"^\s*(\$ )?soid (outline|spectrum) ", line):
            continue
        line = re.sub(r"\s>\s*\S+$", "", line.strip().lstrip("$ ").split(" #")[0])
        out.append(shlex.split(line)[1:])
    return out


def test_examples_in_help_and_docs_parse():
    """Every example uses options that exist, with valid values."""
    examples = example_lines()
    assert len(examples) >= 14
    for words in examples:
        sub = cli.commands[words[0]]
        with sub.make_context(words[0], words[1:]) as ctx:
            assert ctx.params["input_path"], words


def test_docs_one_liners_on_sample_data(tmp_path, monkeypatch):
    """The one-liners (README, docs/cli.md, --help) that use sample_data/ run as shown."""
    from .helpers import REPO

    runs = [w for w in example_lines() if w[1].startswith("sample_data/")]
    assert len(runs) >= 8
    monkeypatch.chdir(tmp_path)
    for words in {tuple(w) for w in runs}:
        args = [str(REPO / a) if a.startswith("sample_data/") else a for a in words]
        r = run(*args, "-overwrite")
        assert r.exit_code == 0, (words, r.output)
        assert "error" not in r.stderr
    quartic = read_out(tmp_path / "quartic.gpkg")  # the paper: two parts, no hole at mu = 1
    assert quartic[["mu", "n_parts", "n_holes", "n_uncov"]].values.tolist() == [[1, 2, 0, 0]]
    countries = read_out(tmp_path / "countries.gpkg")
    assert sorted(countries["name"]) == ["Cyprus", "Dem. Rep. Congo", "Mexico", "Spain"]
    assert (countries["status"] == "ok").all() and (countries["area_m2"] > 1e9).all()
    assert (tmp_path / "spectrum.png").read_bytes()[:4] == b"\x89PNG"


def test_where_layer_nln_lco_format(gpkg, outdir):
    out = outdir / "result.data"
    r = run("outline", gpkg, out, "--layer", "pts", "-where", "site = 'a'", "-f", "GPKG",
            "-nln", "zone_a", "-lco", "GEOMETRY_NAME=shape", "-lco", "SPATIAL_INDEX=NO")
    assert r.exit_code == 0, r.output
    info = pyogrio.read_info(out, layer="zone_a")
    assert info["geometry_name"] == "shape"
    got = read_out(out, layer="zone_a")
    check_outline(got, parts=1, holes=1)
    assert got["n_points"].iloc[0] == 172


def test_labels_diagram_irregularities(tmp_path, outdir, frame):
    # jittered points: at mu = 0.8 some faces are kept, with free edges and uncovered points
    rng = np.random.default_rng(1)
    jitter = frame.copy()
    jitter.geometry = gpd.points_from_xy(frame.geometry.x + rng.uniform(-300, 300, len(frame)),
                                         frame.geometry.y + rng.uniform(-300, 300, len(frame)))
    gpkg = write_frame(jitter, tmp_path / "jitter.gpkg")
    r = run("outline", gpkg, outdir / "o.shp", "--labels", outdir / "lab.gpkg",
            "--diagram", outdir / "tri.fgb", "--irregularities", outdir / "irr.geojson",
            "--mu", "0.8")
    assert r.exit_code == 0, r.output
    out = read_out(outdir / "o.shp")
    lab = read_out(outdir / "lab.gpkg")
    assert len(lab) == 344 and set(lab["part_id"]) == set(range(-1, out["n_parts"].iloc[0]))
    assert {"site", "val", "part_id"} <= set(lab.columns)
    tri = read_out(outdir / "tri.fgb")
    assert (tri.geom_type == "Polygon").all() and {"part_id", "face_mu"} <= set(tri.columns)
    assert (tri["face_mu"] <= 0.8 + 1e-12).all()
    irr = read_out(outdir / "irr.geojson")
    assert set(irr["kind"]) <= set(schema.IRREGULARITY_KINDS)
    n_uncov, n_free = int(out["n_uncov"].iloc[0]), int(out["n_free"].iloc[0])
    assert n_uncov > 0 and n_free > 0
    assert (irr["kind"] == "uncovered").sum() == n_uncov
    assert (irr["kind"] == "free_edge").sum() == n_free
    assert (lab["part_id"] == -1).sum() >= n_uncov
    # each output carries its own provenance
    meta = json.loads(pyogrio.read_info(outdir / "irr.geojson")["layer_metadata"]["DESCRIPTION"])
    assert meta["soid_function"] == "irregularities"
    assert pyogrio.read_info(outdir / "lab.gpkg")["layer_metadata"]["soid_function"] == "labels"


def test_aux_layers_in_the_output_geopackage(gpkg, outdir):
    out = outdir / "all.gpkg"
    r = run("outline", gpkg, out, "-nln", "outline", "--labels", out, "--diagram", out,
            "--irregularities", out)
    assert r.exit_code == 0, r.output
    assert io.list_layers(out) == ["outline", "outline_labels", "outline_diagram",
                                   "outline_irregularities"]
    assert folder_listing(outdir) == ["all.gpkg"]


def test_labels_with_mu_list_is_long(gpkg, outdir):
    r = run("outline", gpkg, outdir / "o.gpkg", "--mu", "1,1.2", "--labels", outdir / "l.gpkg")
    assert r.exit_code == 0, r.output
    lab = read_out(outdir / "l.gpkg")
    assert len(lab) == 2 * 344 and sorted(lab["mu"].unique()) == [1.0, 1.2]
    r = run("outline", gpkg, outdir / "o2.gpkg", "--mu", "auto,1.2", "--labels",
            outdir / "l2.gpkg")
    assert r.exit_code == 0, r.output
    lab = read_out(outdir / "l2.gpkg")
    # the mu actually used, per group for "auto" (as in the outline layer), never NaN
    auto = read_out(outdir / "o2.gpkg").set_index("mu")  # rows: auto mu, then 1.2
    assert lab["mu"].dtype.kind == "f" and lab["mu"].notna().all()
    first = lab.iloc[:344]
    assert sorted(first["mu"].unique()) == sorted(auto.index[:1])
    assert (lab.iloc[344:]["mu"] == 1.2).all()


def test_labels_mu_is_per_group_for_auto(gpkg, outdir):
    r = run("outline", gpkg, outdir / "o.gpkg", "--mu", "auto", "--by", "site",
            "--labels", outdir / "l.gpkg")
    assert r.exit_code == 0, r.output
    out = read_out(outdir / "o.gpkg").set_index("site")["mu"]
    lab = read_out(outdir / "l.gpkg")
    assert len(lab) == 344 and lab["mu"].notna().all()
    assert (lab["mu"].to_numpy() == out.loc[lab["site"]].to_numpy()).all()
    meta = pyogrio.read_info(outdir / "l.gpkg")["layer_metadata"]
    assert json.loads(meta["soid_mu_used"]) == {f"site='{k}'": v for k, v in out.items()}


def test_multipoint_input_labels(tmp_path, outdir, frame):
    multi = gpd.GeoDataFrame(
        {"site": ["a", "b"]},
        geometry=[shapely.MultiPoint(frame.geometry[frame.site == s].tolist()) for s in "ab"],
        crs=frame.crs,
    )
    path = write_frame(multi, tmp_path / "multi.gpkg")
    r = run("outline", path, outdir / "o.gpkg", "--labels", outdir / "lab.gpkg")
    assert r.exit_code == 0, r.output
    check_outline(read_out(outdir / "o.gpkg"))
    lab = read_out(outdir / "lab.gpkg")
    assert len(lab) == 344 and (lab.geom_type == "Point").all()


def test_lonlat_input(tmp_path, outdir, frame):
    path = write_frame(frame.to_crs(4326), tmp_path / "ll.geojson")
    assert run("outline", path, outdir / "ll.gpkg").exit_code == 0
    got = read_out(outdir / "ll.gpkg")
    check_outline(got, crs="EPSG:4326")
    assert got["area_m2"].iloc[0] > 0


# --------------------------------------------------------------------------
# existing outputs: refuse, overwrite, append, per layer


@pytest.fixture
def multi(outdir, frame):
    path = outdir / "multi.gpkg"
    write_frame(frame, path, layer="points_copy")
    write_frame(frame.iloc[:10], path, layer="other")
    return path


def layers_content(path):
    return {n: gpd.read_file(path, layer=n).to_json(sort_keys=True) for n in io.list_layers(path)}


@pytest.mark.parametrize("engine", ENGINES)
def test_geopackage_layer_semantics(gpkg, multi, engine):
    keep = layers_content(multi)
    # a new layer is added, the others kept
    r = run("outline", gpkg, multi, "-nln", "outline", "--engine", engine)
    assert r.exit_code == 0, r.output
    assert layers_content(multi)["other"] == keep["other"]
    assert io.list_layers(multi) == ["points_copy", "other", "outline"]
    # the same layer again is refused, byte for byte untouched
    before = digest(multi)
    r = run("outline", gpkg, multi, "-nln", "outline", "--engine", engine)
    one_line_error(r, 1, "layer 'outline' already exists", "-overwrite", "-append")
    assert digest(multi) == before
    # -overwrite replaces that layer only
    r = run("outline", gpkg, multi, "-nln", "outline", "--mu", "1,1.1", "-overwrite",
            "--engine", engine)
    assert r.exit_code == 0, r.output
    assert len(read_out(multi, "outline")) == 2
    now = layers_content(multi)
    assert now["other"] == keep["other"] and now["points_copy"] == keep["points_copy"]
    # -append adds rows to it
    r = run("outline", gpkg, multi, "-nln", "outline", "--mu", "1.3", "-append",
            "--engine", engine)
    assert r.exit_code == 0, r.output
    assert sorted(read_out(multi, "outline")["mu"]) == [1.0, 1.1, 1.3]
    assert layers_content(multi)["other"] == keep["other"]
    assert folder_listing(multi.parent) == ["multi.gpkg"]


@pytest.mark.parametrize("fmt", GDAL_FORMATS + ["Parquet"])
def test_single_layer_file_semantics(gpkg, outdir, fmt):
    out = outdir / f"o{FORMATS[fmt]}"
    assert run("outline", gpkg, out).exit_code == 0
    before, listing = digest(out), folder_listing(outdir)
    one_line_error(run("outline", gpkg, out, "--mu", "2"), 1, "already exists", str(out))
    assert digest(out) == before and folder_listing(outdir) == listing
    assert run("outline", gpkg, out, "--mu", "1.2", "-overwrite").exit_code == 0
    assert read_out(out)["mu"].tolist() == [1.2]
    assert run("outline", gpkg, out, "--mu", "1.4", "-append").exit_code == 0
    assert sorted(read_out(out)["mu"]) == [1.2, 1.4]
    assert folder_listing(outdir) == listing


def test_existing_aux_output_refused_before_anything_is_written(gpkg, outdir):
    (outdir / "lab.geojson").write_text("{}")
    r = run("outline", gpkg, outdir / "o.gpkg", "--labels", outdir / "lab.geojson")
    one_line_error(r, 1, "lab.geojson", "already exists")
    assert folder_listing(outdir) == ["lab.geojson"]


# --------------------------------------------------------------------------
# bad input: one line, exit code, no traceback, no output file


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input(case, bad_inputs):
    tmp, out = bad_inputs
    args, code, needles = BAD[case]
    args = [a.format(tmp=tmp, out=out) for a in args]
    inputs = {p.name: digest(p) for p in tmp.iterdir() if p.is_file()}
    r = run(*args)
    if code == 0:  # two points: an empty outline with the reason, not a failure
        assert r.exit_code == 0, r.output
        got = read_out(out / "o.gpkg")
        assert got["status"].iloc[0].startswith("empty:")
        return
    one_line_error(r, code, *needles)
    assert folder_listing(out) == []  # no output file
    assert {p.name: digest(p) for p in tmp.iterdir() if p.is_file()} == inputs


# --------------------------------------------------------------------------
# stderr: progress, -q, -v


def test_progress_and_verbosity_go_to_stderr(gpkg, outdir):
    r = run("outline", gpkg, outdir / "a.gpkg", "-progress")
    assert r.exit_code == 0 and r.stdout == ""
    assert "0...10...20" in r.stderr and "100 - done." in r.stderr
    r = run("outline", gpkg, outdir / "b.gpkg", "-v")
    assert r.stdout == "" and "read 344 features" in r.stderr and "n_parts=2" in r.stderr
    r = run("outline", gpkg, outdir / "c.gpkg", "-q", "-progress")
    assert r.exit_code == 0 and r.stderr == "" and r.stdout == ""
    r = run("-v", "outline", gpkg, outdir / "d.gpkg")
    assert "wrote 1 rows" in r.stderr


def test_warnings_are_one_line_and_quiet_hides_them(tmp_path, outdir, frame):
    # moved from (0, 0) to Helsinki: points near (0, 0) degrees are taken as planar
    helsinki = frame.set_geometry(frame.geometry.translate(2.77e6, 8.43e6))
    lonlat_looking = helsinki.to_crs(4326).set_crs(None, allow_override=True)
    path = write_frame(lonlat_looking, tmp_path / "nocrs.gpkg")
    r = run("outline", path, outdir / "a.gpkg")
    assert r.exit_code == 0
    warn = [ln for ln in r.stderr.splitlines() if "warning" in ln]
    assert warn and all(ln.startswith("soid: warning:") for ln in warn)
    assert any("-s_srs EPSG:4326" in ln for ln in warn)  # the fix, in command-line terms
    assert not any("'crs' was not provided" in ln for ln in warn)
    r = run("outline", path, outdir / "b.gpkg", "-q")
    assert r.exit_code == 0 and r.stderr == ""


# --------------------------------------------------------------------------
# spectrum


def test_spectrum_table(gpkg):
    r = run("spectrum", gpkg)
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0].startswith("critical mu:") and lines[1].startswith("auto mu:")
    crit = float(lines[0].split()[-1])
    assert 0 < crit < 2
    assert lines[2].startswith("paper mu:") and "mu_rule" in lines[1]
    assert lines[3].split() == ["mu", "parts", "holes", "free", "nonman", "uncov"]
    assert any("<- critical" in ln for ln in lines) and any("paper" in ln for ln in lines[4:])
    assert r.stderr == ""


def test_spectrum_csv_by_and_mus(gpkg):
    r = run("spectrum", gpkg, "--by", "site", "--mus", "0.5,1,1.5", "--csv")
    assert r.exit_code == 0, r.output
    from io import StringIO

    table = pd.read_csv(StringIO(r.stdout))
    assert table["site"].tolist() == ["a"] * 3 + ["b"] * 3
    assert table["mu"].tolist() == [0.5, 1.0, 1.5] * 2
    assert (table.loc[table["mu"] == 1.0, "n_holes"] == 1).all()
    assert (table.loc[table["mu"] == 0.5, "n_uncov"] > 0).all()


def test_spectrum_table_by_group(gpkg):
    r = run("spectrum", gpkg, "--by", "site")
    assert r.exit_code == 0
    assert "site = a" in r.stdout and "site = b" in r.stdout
    assert r.stdout.count("critical mu:") == 2


def test_spectrum_plot(gpkg, outdir):
    png = outdir / "s.png"
    r = run("spectrum", gpkg, "--plot", png, "--by", "site")
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert folder_listing(outdir) == ["s.png"]
    before = digest(png)
    one_line_error(run("spectrum", gpkg, "--plot", png), 1, "s.png", "-overwrite")
    assert digest(png) == before
    assert run("spectrum", gpkg, "--plot", png, "-overwrite").exit_code == 0


@pytest.mark.parametrize("engine", ENGINES)
def test_spectrum_each_format(input_path, engine):
    r = run("spectrum", input_path, "--engine", engine, "--mus", "1")
    assert r.exit_code == 0, r.output
    assert r.stdout.splitlines()[4].split()[:3] == ["1.0000", "2", "2"]


# --------------------------------------------------------------------------
# odd but valid inputs


def test_input_with_null_geometries(tmp_path, outdir, frame):
    holey = frame.copy()
    holey.loc[holey.index[:5], "geometry"] = None
    path = write_frame(holey, tmp_path / "nulls.gpkg")
    assert run("outline", path, outdir / "o.gpkg").exit_code == 0
    got = read_out(outdir / "o.gpkg")
    assert got["n_skipped"].iloc[0] == 5


def test_copying_input_folder_untouched(tmp_path, frame, outdir):
    src = tmp_path / "src"
    src.mkdir()
    shp = write_frame(frame, src / "pts.shp")
    before = {p.name: digest(p) for p in src.iterdir()}
    assert run("outline", shp, outdir / "o.shp", "--labels", outdir / "l.shp").exit_code == 0
    assert {p.name: digest(p) for p in src.iterdir()} == before
    shutil.rmtree(src)
    assert np.isfinite(read_out(outdir / "o.shp")["area_m2"]).all()


def test_sample_frame_is_what_tests_assume():
    f = sample_frame()
    assert len(f) == 344 and f.crs == "EPSG:3857"


def test_bridges_cut_are_said_in_the_file(tmp_path, outdir):
    # Two strips 3 spacings apart: mu="auto" cuts the bridge across the gap
    # and the row says how many (n_bridges, the core's count); a numeric mu
    # cuts none.
    from soid_geo import Diagram

    from ..core.test_auto_parts import _strips

    pts = _strips(3.0, 0)
    want = Diagram(pts).reconstruct().n_bridges
    frame = gpd.GeoDataFrame(geometry=gpd.points_from_xy(*pts.T), crs="EPSG:3857")
    src = write_frame(frame, tmp_path / "strips.gpkg", layer="pts")
    assert run("outline", src, outdir / "a.gpkg").exit_code == 0
    row = read_out(outdir / "a.gpkg").iloc[0]
    assert want >= 1 and int(row["n_bridges"]) == want and row["n_parts"] == 2
    assert run("outline", src, outdir / "one.gpkg", "--mu", "1").exit_code == 0
    assert int(read_out(outdir / "one.gpkg")["n_bridges"].iloc[0]) == 0
