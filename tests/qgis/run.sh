#!/bin/sh
# Run the QGIS plugin tests against the built zip, headless, with the Python
# QGIS uses (Debian's /usr/bin/python3 by default) and nothing else: pytest
# from python3-pytest, numpy and scipy from Debian, no venv, no shapely.
#
#   make test-qgis                      # builds dist/soid_qgis.zip first
#   QGIS_PYTHON=/usr/bin/python3 sh tests/qgis/run.sh [pytest args]
#
# Where QGIS is not importable this prints a loud SKIPPED banner and exits 0,
# unless SOID_REQUIRE_ALL=1 (CI), where a skip is a failure (exit 1).
set -eu

REPO=$(cd "$(dirname "$0")/../.." && pwd)
QGIS_PYTHON=${QGIS_PYTHON:-/usr/bin/python3}
ZIP=${SOID_QGIS_ZIP:-$REPO/dist/soid_qgis.zip}

banner() {
    echo "################################################################" >&2
    echo "#  QGIS PLUGIN TESTS SKIPPED: $1" >&2
    echo "#  Install QGIS for Debian's python3 to run them:" >&2
    echo "#    apt-get install python3-qgis qgis-providers python3-scipy python3-pytest" >&2
    echo "################################################################" >&2
}

missing=$(QT_QPA_PLATFORM=offscreen "$QGIS_PYTHON" -c '
import importlib.util as u
print(" ".join(m for m in ("qgis", "numpy", "scipy", "pytest") if u.find_spec(m) is None))
' 2>/dev/null) || missing="a working $QGIS_PYTHON"
if [ -n "$missing" ]; then
    banner "$QGIS_PYTHON lacks: $missing"
    if [ "${SOID_REQUIRE_ALL:-0}" = "1" ]; then
        echo "SOID_REQUIRE_ALL=1: a skipped suite is a failure" >&2
        exit 1
    fi
    exit 0
fi

if [ ! -f "$ZIP" ]; then
    echo "tests/qgis/run.sh: $ZIP not found: build it with 'make plugin'" >&2
    exit 1
fi

TMP=$(mktemp -d "${TMPDIR:-/tmp}/soid_qgis_test.XXXXXX")
trap 'rm -rf "$TMP"' EXIT INT TERM
mkdir -p "$TMP/plugins" "$TMP/home" "$TMP/runtime"
chmod 700 "$TMP/runtime"
# The zip as QGIS's "Install from ZIP" sees it, unpacked with Python's zipfile.
"$QGIS_PYTHON" -m zipfile -e "$ZIP" "$TMP/plugins"

export SOID_QGIS_PLUGIN_DIR="$TMP/plugins"
export SOID_REPO="$REPO"
export QT_QPA_PLATFORM=offscreen
export XDG_RUNTIME_DIR="$TMP/runtime"
export HOME="$TMP/home"          # QGIS writes its settings profile under HOME
export PYTHONDONTWRITEBYTECODE=1
export PYTHONNOUSERSITE=1        # Debian's packages only, not ~/.local
unset PYTHONPATH VIRTUAL_ENV || true

# Run from the temporary folder so neither the source tree nor the root
# tests/conftest.py is importable; tests/qgis has its own pytest.ini and conftest.
cd "$TMP"
# Test paths given as arguments replace the default (the whole of tests/qgis).
paths="$REPO/tests/qgis"
for arg in "$@"; do
    case "$arg" in
        -*) ;;
        *.py | *.py::* | */*) paths="" ;;
    esac
done
status=0
# shellcheck disable=SC2086 # $paths is one path or nothing
"$QGIS_PYTHON" -m pytest -c "$REPO/tests/qgis/pytest.ini" --rootdir "$REPO/tests/qgis" \
    -p no:cacheprovider $paths "$@" || status=$?
exit $status
