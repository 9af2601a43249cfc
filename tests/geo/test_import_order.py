"""``.soid`` exists whichever of soid_geo and geopandas is imported first.

Each case runs in a fresh interpreter: the import state is what is tested.
"""

import subprocess
import sys

import pytest

CHECK_ACCESSOR = (
    "import geopandas as gpd\n"
    "s = gpd.GeoSeries(gpd.points_from_xy([0, 1, 0, 1], [0, 0, 1, 1]))\n"
    "assert s.soid.outline(mu=1.5).geometry.iloc[0].area == 1.0\n"
    "assert hasattr(gpd.GeoDataFrame, 'soid')\n"
)


def _run(code):
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize(
    "first",
    ["import soid_geo\n", "import geopandas\nimport soid_geo\n", "import soid_geo.core\n"],
)
def test_accessor_registered_in_any_import_order(first):
    _run(first + CHECK_ACCESSOR)


def test_core_work_does_not_import_geopandas():
    _run(
        "import sys, numpy as np, soid_geo\n"
        "g = np.mgrid[0:5, 0:5].reshape(2, -1).T.astype(float)\n"
        "assert soid_geo.outline(g, mu=1).area == 16.0\n"
        "heavy = {'geopandas', 'pandas', 'pyproj'} & set(sys.modules)\n"
        "assert not heavy, heavy\n"
    )


def test_accessor_attribute_before_geopandas():
    _run(
        "import sys, soid_geo\n"
        "assert 'geopandas' not in sys.modules\n"
        "assert soid_geo.accessor.SoidAccessor.__name__ == 'SoidAccessor'\n"
        + CHECK_ACCESSOR
    )


def test_geopandas_module_keeps_its_own_loader():
    _run(
        "import soid_geo, geopandas\n"
        "assert type(geopandas.__loader__).__name__ == 'SourceFileLoader', geopandas.__loader__\n"
        "assert geopandas.__spec__.loader is geopandas.__loader__\n"
    )
