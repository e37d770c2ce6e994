"""Shared fixtures of the Python package's tests: the package from the source tree (python/), the
library from $PIEZOLINK_LIB, the piezolink program from $PIEZOLINK_CLI (ctest sets both to the
build tree's) and helpers that run the program and read its JSON or CSV output."""
import csv
import io
import json
import os
import shutil
import subprocess
import sys

import pytest

SOURCE_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(SOURCE_DIR, "python"))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _cli_path():
    p = os.environ.get("PIEZOLINK_CLI")
    if p:
        return p
    lib = os.environ.get("PIEZOLINK_LIB", os.path.join(SOURCE_DIR, "build"))
    d = lib if os.path.isdir(lib) else os.path.dirname(lib)
    return os.path.join(d, "piezolink")


CLI = _cli_path()


def run_cli(*args, check=True):
    """Runs the piezolink program; returns the CompletedProcess (text)."""
    r = subprocess.run([CLI] + [str(a) for a in args], capture_output=True, text=True,
                       env=dict(os.environ, OPENBLAS_NUM_THREADS="1"))
    if check and r.returncode != 0:
        raise AssertionError("piezolink %s: exit %d: %s" % (" ".join(map(str, args)), r.returncode, r.stderr))
    return r


def cli_json(*args):
    """The program's JSON output, numbers parsed exactly (%.17g round-trips to the double)."""
    return json.loads(run_cli(*args).stdout)


def cli_csv(*args):
    """The program's CSV rows: (header, list of rows as strings)."""
    rows = list(csv.reader(io.StringIO(run_cli(*args).stdout)))
    return rows[0], rows[1:]


@pytest.fixture(scope="session")
def pl():
    import piezolink
    return piezolink


@pytest.fixture(scope="session")
def cli():
    if not os.access(CLI, os.X_OK):
        pytest.fail("piezolink program not found at %s (set PIEZOLINK_CLI)" % CLI)
    return CLI


def have_cc():
    return shutil.which(os.environ.get("CC", "cc")) is not None
