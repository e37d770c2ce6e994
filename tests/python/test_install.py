"""Installed copies: `cmake --install` puts the package where Debian's python3 finds it beside the
library (no environment variable), and `pip install --no-build-isolation --no-index ./python`
works offline with Debian's setuptools. Both run the README's first example."""
import os
import shutil
import subprocess
import sys

import pytest

from conftest import SOURCE_DIR

SNIPPET = """
import piezolink as pl
print(pl.library_path)
s = pl.build(pl.Params.default(), model="amm", modes=6)
print(s.modes(6).freq_hz[1])
r = s.simulate(t_end=1.0, linear=True, rtol=1e-10,
               controller=lambda t, q, qdot, y: {"tau": 2 * (0.5 - q[0]) - 0.5 * qdot[0]})
print(r["t"][-1], r["theta"][-1], r["tip"][-1])
"""


def clean_env(**extra):
    env = {k: v for k, v in os.environ.items()
           if k not in ("PIEZOLINK_LIB", "PYTHONPATH", "LD_LIBRARY_PATH")}
    env.update(extra)
    return env


def test_cmake_install(tmp_path):
    build = os.environ.get("PIEZOLINK_BUILD_DIR")
    if not build:
        pytest.skip("PIEZOLINK_BUILD_DIR not set (ctest sets it)")
    prefix = tmp_path / "prefix"
    subprocess.run(["cmake", "--install", build, "--prefix", str(prefix)], check=True,
                   capture_output=True)
    site = [os.path.join(d, "dist-packages") for d, _, _ in os.walk(prefix)
            if os.path.basename(d).startswith("python3") and os.path.isdir(os.path.join(d, "dist-packages"))]
    assert len(site) == 1
    assert os.path.isfile(os.path.join(site[0], "piezolink", "__init__.py"))
    r = subprocess.run([sys.executable, "-c", SNIPPET], capture_output=True, text=True, cwd=tmp_path,
                       env=clean_env(PYTHONPATH=site[0]))
    assert r.returncode == 0, r.stderr
    lib, f1, last = r.stdout.splitlines()
    assert lib.startswith(str(prefix)) and float(f1) > 3.0
    assert last.split()[0] == "1.0"


def test_pip_install_offline(tmp_path, pl):
    if subprocess.run([sys.executable, "-c", "import venv, ensurepip"], capture_output=True).returncode:
        pytest.skip("python3-venv not installed")
    src = tmp_path / "src"
    shutil.copytree(os.path.join(SOURCE_DIR, "python"), src,
                    ignore=shutil.ignore_patterns("__pycache__", "build", "*.egg-info"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    py = str(venv / "bin" / "python")
    r = subprocess.run([py, "-m", "pip", "install", "-q", "--no-build-isolation", "--no-index", str(src)],
                       capture_output=True, text=True, env=clean_env())
    assert r.returncode == 0, r.stderr
    r = subprocess.run([py, "-c", SNIPPET], capture_output=True, text=True, cwd=tmp_path,
                       env=clean_env(PIEZOLINK_LIB=pl.library_path))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0] == pl.library_path
