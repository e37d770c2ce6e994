"""The states of an `lti:` controller as columns of simulate's CSV, JSON and Python results: a
controller whose states are xc1' = theta (the integral of the hub angle) and xc2' = theta' (the
hub angle itself, from rest), checked against the hub-angle column (Simpson's rule for the
integral), with the names from the file or xc1, xc2."""
import json

import numpy as np
import pytest

import piezolink as pl
from conftest import cli_csv, cli_json

LTI = {"Ac": [[0, 0], [0, 0]], "Bc": [[1, 0], [0, 1]], "Cc": [[0, 0]], "Dc": [[-2, -0.5]],
       "inputs": ["theta", "theta_dot"], "outputs": ["tau"]}
RUN = ("--model", "amm", "--modes", "6", "--linear", "--torque", "0", "--omega0", "1", "--t-end", "1")


def write(tmp_path, names):
    d = dict(LTI)
    if names:
        d["state_names"] = names
    path = tmp_path / "lti.json"
    path.write_text(json.dumps(d))
    return path


def simpson_cumulative(t, f):
    """The integral of f from t[0] to t[2k], composite Simpson on an even grid (k = 0, 1, ...)."""
    h = t[1] - t[0]
    parts = h / 3.0 * (f[0:-2:2] + 4.0 * f[1:-1:2] + f[2::2])
    return np.concatenate([[0.0], np.cumsum(parts)])


def check_states(t, theta, integral, copy):
    scale = np.max(np.abs(theta))
    assert np.max(np.abs(copy - theta)) <= 1e-9 * scale
    ref = simpson_cumulative(t, theta)
    assert np.max(np.abs(integral[::2] - ref)) <= 1e-9 * np.max(np.abs(ref))


@pytest.mark.parametrize("names", [["int_theta", "theta_c"], None])
def test_cli_columns(tmp_path, names):
    path = write(tmp_path, names)
    head, rows = cli_csv("simulate", *RUN, "--controller", "lti:%s" % path)
    cols = names or ["xc1", "xc2"]
    assert head[-2:] == cols
    data = np.array([[float(v) for v in r] for r in rows])
    t, theta = data[:, head.index("t_s")], data[:, head.index("theta_rad")]
    assert len(t) == 1001 and np.max(np.abs(theta)) > 0.1
    check_states(t, theta, data[:, -2], data[:, -1])
    js = cli_json("simulate", *RUN, "--controller", "lti:%s" % path, "--json")
    assert [x["name"] for x in js["controller_states"]] == cols
    final = [x["final"] for x in js["controller_states"]]  # %.17g, the CSV's %.15g
    assert final == pytest.approx([float(rows[-1][-2]), float(rows[-1][-1])], rel=1e-14, abs=0)


def test_python_columns(tmp_path):
    path = write(tmp_path, ["int_theta", "theta_c"])
    s = pl.build(pl.Params.default(), model="amm", modes=6)
    r = s.simulate(t_end=1.0, linear=True, controller="lti:%s" % path, qdot0={"theta": 1.0})
    assert r.controller_state_names == ["int_theta", "theta_c"]
    assert r.controller_states.shape == (len(r), 2)
    check_states(r["t"], r["theta"], r["int_theta"], r["theta_c"])
    head, rows = cli_csv("simulate", *RUN, "--controller", "lti:%s" % path)
    assert np.allclose(r["int_theta"], [float(x[-2]) for x in rows], rtol=1e-14, atol=0)
    out = tmp_path / "r.csv"
    r.to_csv(str(out))
    assert out.read_text().splitlines()[0].split(",")[-2:] == ["int_theta", "theta_c"]
