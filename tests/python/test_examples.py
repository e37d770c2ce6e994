"""The Python examples run (examples/python, short runs), and what they print agrees with the
program on the same cases."""
import os
import re
import subprocess
import sys

import pytest

from conftest import SOURCE_DIR, cli_json, run_cli

pytest.importorskip("matplotlib")
pytest.importorskip("scipy")
EXAMPLES = os.path.join(SOURCE_DIR, "examples", "python")


def run_example(name, *args, cwd):
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.path.join(SOURCE_DIR, "python") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, name)] + [str(a) for a in args],
                       capture_output=True, text=True, cwd=cwd, env=env)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_fig5(tmp_path):
    out = run_example("fig5.py", tmp_path / "f.png", 0.4, cwd=tmp_path)
    assert (tmp_path / "f.png").stat().st_size > 10000
    m = re.search(r"AMM, 4 modes\s+first extremum (\S+) m at (\S+) s", out)
    doc = cli_json("simulate", "--model", "amm", "--modes", "4", "--t-end", "0.4", "--json")
    assert float(m.group(1)) == float("%.6g" % doc["first_extremum_tip_m"])
    assert float(m.group(2)) == float("%.4f" % doc["first_extremum_time_s"])
    assert out.count("first extremum") == 6


def test_lqr(tmp_path):
    out = run_example("lqr.py", tmp_path / "l.png", 2.0, cwd=tmp_path)
    assert (tmp_path / "l.png").stat().st_size > 10000
    theta = float(re.search(r"theta\(2 s\) = (\S+) rad", out).group(1))
    assert abs(theta - 0.5) < 5e-3


def test_payload(tmp_path):
    out = run_example("payload.py", tmp_path / "p.png", 3, cwd=tmp_path)
    assert (tmp_path / "p.png").stat().st_size > 10000
    rows = re.findall(r"payload (\S+) kg: first frequency AMM (\S+) Hz, FEM (\S+) Hz, PDE (\S+) Hz", out)
    assert [r[0] for r in rows] == ["0.000", "0.100", "0.200"]
    doc = cli_json("modes", "--model", "amm", "--modes", "8", "--set", "payload.mass=0.1", "--count", "2", "--json")
    assert float(rows[1][1]) == float("%.5f" % doc["frequencies"][1]["freq_hz"])
    for _, a, f, e in rows:
        assert abs(float(a) - float(e)) < 1e-3 * float(e) and abs(float(f) - float(e)) < 1e-3 * float(e)


def test_bode_lqr_on_an_export(tmp_path):
    run_cli("export", "--model", "amm", "--modes", "5", "--format", "mat", "-o", tmp_path / "model.mat")
    out = run_example("bode_lqr.py", "model.mat", cwd=tmp_path)
    assert "bode.png" in out and (tmp_path / "bode.png").exists()
