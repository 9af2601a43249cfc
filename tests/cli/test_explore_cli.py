"""``soid explore INPUT OUTPUT.html``: one self-contained page, errors on one line."""

import json
import re

from click.testing import CliRunner

from soid_geo.cli.main import cli
from soid_geo.geo.explore import Explorer

from .helpers import REPO

QUARTIC = str(REPO / "sample_data" / "quartic_samples.gpkg")


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def page_state(path):
    text = path.read_text(encoding="utf-8")
    data = re.search(r'id="soid-data">(.*?)</script>', text, re.S).group(1)
    return text, json.loads(data.replace("<\\/", "</"))


def test_writes_the_page_of_the_accessor(tmp_path, points_gpkg, frame):
    out = tmp_path / "sites.html"
    r = run("explore", str(points_gpkg), str(out), "--layer", "pts", "--by", "site", "--mu", "1.2")
    assert r.exit_code == 0, r.output
    text, state = page_state(out)
    assert "<script src" not in text and state["mu"] == 1.2
    assert [g["label"] for g in state["spec"]["groups"]] == ["site='a'", "site='b'"]
    ex = Explorer(frame, mu=1.2, by="site", widgets=False)
    assert state["counts"] == dict(ex.counts, mu=1.2)
    assert state["spec"]["critical_mu"] == ex.critical_mu  # EPSG:3857 layer: tiles fit
    assert state["spec"]["kind"] == "mercator" and "{z}" in state["spec"]["basemap"]
    r = run("explore", str(points_gpkg), str(out), "--layer", "pts", "--basemap", "none",
            "-overwrite")
    assert r.exit_code == 0, r.output
    assert page_state(out)[1]["spec"]["basemap"] is None


def test_errors_are_one_line(tmp_path, points_gpkg):
    out = tmp_path / "x.html"
    out.write_text("keep me")
    pts = ["explore", str(points_gpkg), "--layer", "pts"]
    cases = [
        (pts + [str(out)], "already exists"),
        (pts + [str(tmp_path / "x.gpkg")], "name it .html"),
        (pts + [str(tmp_path / "no" / "x.html")], "does not exist"),
        (pts + [str(tmp_path / "y.html"), "--mu", "1,2"], "one mu"),
        (pts + [str(tmp_path / "y.html"), "--basemap", "osm"], "tile URL template"),
        (["explore", QUARTIC, str(tmp_path / "y.html"), "--layer", "nope"], "nope"),
    ]
    for args, words in cases:
        r = CliRunner().invoke(cli, args)
        assert r.exit_code in (1, 2), (args, r.output)
        lines = [ln for ln in r.output.strip().splitlines() if ln]
        assert len(lines) == 1 and words in lines[0], (args, r.output)
        assert "Traceback" not in r.output
    assert out.read_text() == "keep me"  # refused: untouched
    assert not (tmp_path / "y.html").exists()


def test_sql_reads_the_query_like_the_other_commands(tmp_path, points_gpkg, frame):
    # -sql comes with the other input options (options.input_opts): the page holds
    # only the rows of the query, as `soid outline -sql` would read them.
    out = tmp_path / "a.html"
    r = run("explore", str(points_gpkg), str(out), "-sql", "SELECT * FROM pts WHERE site = 'a'",
            "--mu", "1.2")
    assert r.exit_code == 0, r.output
    ex = Explorer(frame[frame["site"] == "a"], mu=1.2, widgets=False)
    assert page_state(out)[1]["counts"] == dict(ex.counts, mu=1.2)
