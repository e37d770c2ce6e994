"""The [damping] section of a parameter file: the same damping as the --damping-* options in
every command (poles here), the options replacing the file's keys, its bad values refused in one
line, and `reproduce` drawing its control-range views with it (against the library's response
of the same damped model)."""
import csv

import numpy as np
import pytest

from conftest import run_cli

OPTIONS = ("--damping-alpha", "0.1", "--damping-beta", "1e-4", "--damping-zeta", "0.01,0.02")


def write(tmp_path, text, name="d.ini"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_file_equals_the_options(tmp_path):
    ini = write(tmp_path, "[damping]\nalpha = 0.1\nbeta = 1e-4\nzeta = 0.01, 0.02\n")
    from_file = run_cli("poles", "--model", "amm", "--modes", "4", "-c", ini).stdout
    from_options = run_cli("poles", "--model", "amm", "--modes", "4", *OPTIONS).stdout
    assert from_file == from_options
    undamped = run_cli("poles", "--model", "amm", "--modes", "4").stdout
    assert from_file != undamped


def test_the_options_replace_the_file_keys(tmp_path):
    ini = write(tmp_path, "[damping]\nalpha = 0.1\nbeta = 1e-4\nzeta = 0.01, 0.02\n")
    over = run_cli("poles", "--model", "fem", "--elements", "6", "-c", ini, "--damping-beta", "0").stdout
    want = run_cli("poles", "--model", "fem", "--elements", "6", "--damping-alpha", "0.1",
                   "--damping-zeta", "0.01,0.02").stdout
    assert over == want


@pytest.mark.parametrize("text, message", [
    ("gamma = 1", "damping.gamma = 1: unknown key (allowed: alpha, beta, zeta, modes, loss_factor)"),
    ("beta = -1", "damping.beta = -1: negative (allowed: a finite number >= 0, in s)"),
    ("beta = nan", "damping.beta = nan: NaN is not allowed (allowed: a finite number >= 0, in s)"),
    ("modes = 2.5", "damping.modes = 2.5: not a whole number of modes (allowed: 0 to 1000000)"),
    ("zeta = 0.1,x", "damping.zeta = 0.1,x: ratio 2 of the list: not a number (allowed: a finite number >= 0, in a ratio)"),
    ("zeta = 0.1,", "damping.zeta = 0.1,: ratio 2 of the list: empty value (allowed: a finite number >= 0, in a ratio)"),
    ("zeta = " + ",".join(["0"] * 65),
     "more than 64 ratios (allowed: at most 64, one per elastic mode)"),
    ("alpha = 1\nalpha = 2", "damping.alpha = 2: duplicate key, first at line 2 (allowed: each key once)"),
])
def test_bad_values_are_refused_in_one_line(tmp_path, text, message):
    ini = write(tmp_path, "[damping]\n" + text + "\n")
    out = tmp_path / "p.csv"
    r = run_cli("poles", "-c", ini, "-o", out, check=False)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and message in r.stderr, r.stderr
    assert not out.exists()


def test_set_refuses_damping_keys():
    r = run_cli("poles", "--set", "damping.beta=1e-4", check=False)
    assert r.returncode == 2
    assert "--set damping.beta=1e-4: a build option, not a parameter" in r.stderr


def test_reproduce_damps_the_control_range_views(tmp_path, pl):
    ini = write(tmp_path, "[damping]\nbeta = 1e-4\nzeta = 0.01, 0.02\n")
    out = tmp_path / "report"
    run_cli("reproduce", "--quick", "-c", ini, "-o", out)
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["control_damping"]["beta"] == 1e-4
    assert summary["control_damping"]["zeta_list"] == [0.01, 0.02]
    with open(out / "fig6_control.csv") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    data = np.array([[float(v) if v else np.nan for v in r] for r in rows[1:]])
    fcol = head.index("AMM  8 modes f_Hz")
    f, mag = data[:, fcol], data[:, fcol + 1]
    keep = np.isfinite(f)
    f, mag = f[keep], mag[keep]
    assert len(f) > 50
    s = pl.build(pl.Params.default(), model="amm", modes=8,
                 damping=dict(beta=1e-4, zeta=[0.01, 0.02]))
    g = s.freqresp(f, "tau", "theta")
    assert np.all(np.isfinite(mag))
    assert np.max(np.abs(20 * np.log10(np.abs(g)) - mag)) < 1e-8
