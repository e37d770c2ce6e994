"""Errors become exceptions carrying the library's one-line message (the line the program
prints after "piezolink: "), of the class of their status; the library lookup and the version
check at import."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import SOURCE_DIR, run_cli


def cli_message(*args):
    r = run_cli(*args, check=False)
    assert r.returncode != 0
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("piezolink: ")
    return line[len("piezolink: "):]


def test_classes(pl):
    assert issubclass(pl.InvalidInput, ValueError) and issubclass(pl.IOError, OSError)
    assert issubclass(pl.NoMemory, MemoryError) and issubclass(pl.NumericError, pl.Error)
    assert issubclass(pl.SolverError, RuntimeError) and issubclass(pl.Interrupted, pl.Error)


def test_bad_key(pl, cli):
    with pytest.raises(pl.InvalidInput) as e:
        pl.Params.default().set("beam.lenth", 1)
    assert str(e.value) == cli_message("params", "--set", "beam.lenth=1")
    assert e.value.status_name == "invalid input"


def test_bad_file(pl, cli, tmp_path):
    missing = tmp_path / "missing.ini"
    with pytest.raises(pl.IOError) as e:
        pl.Params.from_file(missing)
    assert str(e.value) == cli_message("params", "-c", missing)
    assert isinstance(e.value, OSError)
    bad = tmp_path / "bad.ini"
    bad.write_text("[beam]\nlength = nan\n")
    with pytest.raises(pl.InvalidInput) as e:
        pl.Params.from_file(bad)
    assert str(e.value) == cli_message("params", "-c", bad)
    with pytest.raises(pl.IOError, match="cannot write"):
        pl.Params.default().to_file(tmp_path / "no" / "such" / "dir.ini")


def test_nan_and_bad_values(pl):
    p = pl.Params.default()
    with pytest.raises(pl.InvalidInput, match="NaN|finite"):
        p.set("piezo.h12", math.nan)
    with pytest.raises(pl.InvalidInput, match="h12"):
        p.h12 = math.inf
    s = pl.build(model="amm", modes=3)
    with pytest.raises(pl.InvalidInput):
        s.freqresp([math.nan], "tau", "tip")
    with pytest.raises(pl.InvalidInput):
        s.simulate(0.1, q0=[math.nan] * s.ndof)


def test_bad_builds(pl, cli):
    with pytest.raises(pl.NoMemory, match="too large, the model would need") as e:
        pl.build(model="fem", elements=100000000)
    assert str(e.value) == cli_message("modes", "--model", "fem", "--elements", "100000000")
    with pytest.raises(pl.InvalidInput) as e:
        pl.build(model="amm", modes=3, damping=dict(zeta=0.1))
    assert "damping zeta = 0.1" in str(e.value)
    with pytest.raises(pl.InvalidInput, match="model = beam: unknown"):
        pl.build(model="beam")
    with pytest.raises(pl.InvalidInput, match="elements"):
        pl.build(model="amm", elements=3)
    with pytest.raises(pl.InvalidInput, match="damping: key"):
        pl.build(model="amm", modes=2, damping=dict(gamma=1))


def test_bad_names_and_sizes(pl):
    s = pl.build(model="amm", modes=3)
    with pytest.raises(pl.InvalidInput, match="input = V9: unknown"):
        s.freqresp([1.0], "V9", "tip")
    with pytest.raises(pl.InvalidInput, match="output = 7: out of range"):
        s.freqresp([1.0], "tau", 7)
    with pytest.raises(pl.InvalidInput, match="q: 2 values"):
        s.outputs([0.0, 0.0])
    with pytest.raises(pl.InvalidInput, match="refused"):
        s.matrices(max_n=2)
    with pytest.raises(pl.InvalidInput, match="refused|states"):
        s.state_space(max_states=4)
    with pytest.raises(pl.InvalidInput, match="positions|x ="):
        s.deflection(np.zeros(s.ndof), 2.0)
    with pytest.raises(pl.InvalidInput):
        pl.Signal("sine:1")
    with pytest.raises(pl.InvalidInput, match="controller"):
        pl.Controller.parse(s, "pid:1,2,3")


def test_design_errors(pl):
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    with pytest.raises(pl.InvalidInput, match="stabiliz|detect"):
        pl.lqr(A, np.array([[0.0], [0.0]]), np.eye(2), np.eye(1))
    with pytest.raises(pl.InvalidInput, match="shape"):
        pl.lqr(A, np.array([[0.0], [1.0]]), np.eye(3), np.eye(1))


def _import(env):
    code = "import sys; sys.path.insert(0, %r); import piezolink; print(piezolink.library_path)" % \
        os.path.join(SOURCE_DIR, "python")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=dict(os.environ, **env))


def test_library_lookup(pl, tmp_path):
    lib = pl.library_path
    r = _import({"PIEZOLINK_LIB": os.path.dirname(lib)})
    assert r.returncode == 0 and os.path.dirname(r.stdout.strip()) == os.path.dirname(lib)
    r = _import({"PIEZOLINK_LIB": str(tmp_path / "nothing.so")})
    assert r.returncode != 0 and "PIEZOLINK_LIB = %s: cannot load the library" % (tmp_path / "nothing.so") in r.stderr
    assert pl.library_version == pl.__version__


def test_a_library_of_another_version_is_refused(pl, tmp_path):
    import shutil
    pkg = tmp_path / "piezolink"
    shutil.copytree(os.path.join(SOURCE_DIR, "python", "piezolink"), pkg,
                    ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "_version.py").write_text('__version__ = "9.8.7"\n')
    code = "import sys; sys.path.insert(0, %r); import piezolink" % str(tmp_path)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=dict(os.environ, PIEZOLINK_LIB=pl.library_path))
    assert r.returncode != 0
    assert "is version %s, the Python package 9.8.7" % pl.library_version in r.stderr


def test_version_matches_cmake(pl):
    import re
    text = open(os.path.join(SOURCE_DIR, "CMakeLists.txt")).read()
    assert re.search(r"project\(piezolink VERSION (\S+)", text).group(1) == pl.__version__
