"""tests/qgis/run.sh where QGIS is missing: a loud skip, or a failure under SOID_REQUIRE_ALL=1."""

import os
import subprocess
from pathlib import Path

import pytest

RUN_SH = Path(__file__).with_name("run.sh")


@pytest.mark.parametrize("require_all, code", [("0", 0), ("1", 1)])
def test_missing_qgis_is_a_loud_skip_or_a_ci_failure(tmp_path, require_all, code):
    env = dict(os.environ, QGIS_PYTHON="false", SOID_REQUIRE_ALL=require_all)
    proc = subprocess.run(["sh", str(RUN_SH)], env=env, capture_output=True, text=True,
                          cwd=tmp_path, timeout=60)  # fmt: skip
    assert proc.returncode == code, proc.stderr
    assert "QGIS PLUGIN TESTS SKIPPED" in proc.stderr
    assert "apt-get install python3-qgis" in proc.stderr
