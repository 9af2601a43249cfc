"""Fixtures of the CLI and io tests: point layers written into tmp dirs."""

from pathlib import Path

import geopandas as gpd
import pyogrio
import pytest
import shapely

from .helpers import FORMATS, sample_frame, write_frame


@pytest.fixture
def frame():
    return sample_frame()


@pytest.fixture
def points_gpkg(tmp_path, frame):
    """A two-layer GeoPackage: points `pts` and a polygon layer `zones`."""
    path = tmp_path / "in" / "points.gpkg"
    path.parent.mkdir()
    write_frame(frame, path, layer="pts")
    zones = gpd.GeoDataFrame({"z": [1]}, geometry=[shapely.box(0, 0, 1, 1)], crs=frame.crs)
    write_frame(zones, path, layer="zones")
    return path


@pytest.fixture(params=list(FORMATS))
def input_path(request, tmp_path, frame):
    """The sample points in each format (one layer)."""
    folder = tmp_path / "in"
    folder.mkdir(exist_ok=True)
    return Path(write_frame(frame, folder / f"points{FORMATS[request.param]}"))


@pytest.fixture
def bad_inputs(tmp_path, frame):
    write_frame(frame, tmp_path / "points.gpkg", layer="pts")
    two = tmp_path / "two.gpkg"
    write_frame(frame, two, layer="pts")
    zones = gpd.GeoDataFrame({"z": [1]}, geometry=[shapely.box(0, 0, 1, 1)], crs=frame.crs)
    write_frame(zones, two, layer="zones")
    pyogrio.write_dataframe(frame.iloc[:0], tmp_path / "empty.gpkg", geometry_type="Point")
    (tmp_path / "junk.gpkg").write_text("this is not a GeoPackage")
    out = tmp_path / "out"
    out.mkdir()
    return tmp_path, out
