#!/bin/sh
# ctest entry of the Python package: Debian's /usr/bin/python3 runs pytest on tests/python, the
# package from python/, the build tree's library ($PIEZOLINK_LIB) and program ($PIEZOLINK_CLI).
# Exit 77 (skipped) without numpy or pytest, or when the library is built with a sanitizer (an
# instrumented library cannot be loaded into an uninstrumented interpreter).
#   tests/python/run.sh SOURCE_DIR [PYTEST ARGS]
set -u
src=$1
shift
PY=/usr/bin/python3
if ! [ -x "$PY" ] || ! "$PY" -c "import numpy, pytest" >/dev/null 2>&1; then
  echo "SKIPPED: $PY with python3-numpy and python3-pytest not found (scripts/install-deps)"
  exit 77
fi
if ldd "$PIEZOLINK_LIB" 2>/dev/null | grep -q 'lib[at]san'; then
  echo "SKIPPED: $PIEZOLINK_LIB is built with a sanitizer"
  exit 77
fi
export PYTHONDONTWRITEBYTECODE=1 OPENBLAS_NUM_THREADS=1
exec "$PY" -m pytest -q -p no:cacheprovider "$src/tests/python" "$@"
