"""`piezolink simulate --controller` on the linearized model against the exact closed loop: the
matrix exponential of the exported state space with the feedback applied (scipy), continuous PD
and state feedback from `design lqr`, and the zero-order-hold discrete-time loop of a sampled PD."""
import numpy as np
import pytest
import scipy.io
import scipy.linalg

from conftest import cli_csv, run_cli


def exported(tmp_path, *model):
    path = tmp_path / "model.mat"
    run_cli("export", *model, "--format", "mat", "-o", path)
    d = scipy.io.loadmat(str(path))
    return d["A"], d["B"], d["C"]


def columns(*args):
    head, rows = cli_csv(*args)
    data = np.array([[float(v) for v in r] for r in rows])
    return {h: data[:, i] for i, h in enumerate(head)}


def exact(Acl, f, t):
    """x(t) of x' = Acl x + f from rest, by the exponential of the augmented matrix."""
    n = Acl.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = Acl, f
    return np.array([scipy.linalg.expm(M * ti)[:n, n] for ti in t])


def pd_gain(n, kp, kd):
    k = np.zeros((1, 2 * n))
    k[0, 0], k[0, n] = kp, kd
    return k


# BDF is held to order 2 on the FEM (its undamped high modes): rtol 1e-10 would take ~1e7 steps
# per second there, so the FEM is checked with the default ESDIRK only.
@pytest.mark.parametrize("model,method", [(("--model", "amm", "--modes", "6"), "esdirk"),
                                          (("--model", "amm", "--modes", "6"), "bdf"),
                                          (("--model", "fem", "--elements", "16"), "esdirk")])
def test_pd_matches_the_matrix_exponential(tmp_path, model, method):
    A, B, C = exported(tmp_path, *model)
    n = A.shape[0] // 2
    b = B[:, 0]
    x = exact(A - np.outer(b, pd_gain(n, 2.0, 0.5)), b * 2.0 * 0.5, [0.5, 1.0])
    r = columns("simulate", *model, "--linear", "--torque", "0", "--controller", "pd:2,0.5,0.5",
                "--t-end", "1", "--dt-out", "0.5", "--rtol", "1e-10", "--method", method)
    theta, tip = x[:, 0], x @ C[1]
    assert np.max(np.abs(r["theta_rad"][1:] - theta)) <= 1e-8 * np.max(np.abs(theta))
    assert np.max(np.abs(r["tip_m"][1:] - tip)) <= 1e-8 * np.max(np.abs(tip))


def test_state_feedback_from_design_lqr(tmp_path):
    model = ("--model", "amm", "--modes", "4")
    A, B, C = exported(tmp_path, *model)
    k = tmp_path / "K.mat"
    run_cli("design", "lqr", *model, "--weight", "theta=1", "--weight", "tip=1e4", "--input-weight", "tau=1",
            "-o", k)
    K = scipy.io.loadmat(str(k))["K"]
    # a torque step of 0.1 N m held from t = 0 (the state feedback regulates against it)
    x = exact(A - B @ K, B[:, 0] * 0.1, [0.5, 1.0])
    r = columns("simulate", *model, "--linear", "--torque", "step:0.1", "--controller", "state-feedback:%s" % k,
                "--t-end", "1", "--dt-out", "0.5", "--rtol", "1e-10")
    theta, tip = x[:, 0], x @ C[1]
    assert np.max(np.abs(r["theta_rad"][1:] - theta)) <= 1e-8 * np.max(np.abs(theta))
    assert np.max(np.abs(r["tip_m"][1:] - tip)) <= 1e-8 * np.max(np.abs(tip))


def test_sampled_pd_matches_the_discrete_time_loop(tmp_path):
    model = ("--model", "amm", "--modes", "6")
    A, B, C = exported(tmp_path, *model)
    n, T = A.shape[0] // 2, 1e-3
    b = B[:, 0]
    # zero-order hold: x[k+1] = Ad x[k] + Bd u[k], u[k] = 2 (0.5 - theta[k]) - 0.5 theta'[k]
    M = np.zeros((2 * n + 1, 2 * n + 1))
    M[:2 * n, :2 * n], M[:2 * n, 2 * n] = A, b
    E = scipy.linalg.expm(M * T)
    Ad, Bd = E[:2 * n, :2 * n], E[:2 * n, 2 * n]
    x, xs = np.zeros(2 * n), []
    for kk in range(1000):
        u = 2.0 * (0.5 - x[0]) - 0.5 * x[n]
        x = Ad @ x + Bd * u
        if kk + 1 in (500, 1000):
            xs.append(x.copy())
    xs = np.array(xs)
    r = columns("simulate", *model, "--linear", "--torque", "0", "--controller", "pd:2,0.5,0.5",
                "--sample-time", "0.001", "--t-end", "1", "--dt-out", "0.5", "--rtol", "1e-10")
    theta, tip = xs[:, 0], xs @ C[1]
    assert np.max(np.abs(r["theta_rad"][1:] - theta)) <= 1e-8 * np.max(np.abs(theta))
    assert np.max(np.abs(r["tip_m"][1:] - tip)) <= 1e-8 * np.max(np.abs(tip))
