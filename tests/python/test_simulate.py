"""simulate() against `piezolink simulate` of the same case: the CSV byte for byte (the same
library run, printed with the program's %.15g) and the --json summary bit for bit; Python
controllers and signals in the right-hand side against the program's; exceptions, Ctrl-C and
the stop flag."""
import math
import os
import signal
import subprocess
import sys
import threading
import traceback

import numpy as np
import pytest

from conftest import SOURCE_DIR, cli_json, run_cli

SUMMARY = {"t_reached_s": "t_reached", "peak_tip_m": "peak_tip", "peak_tip_time_s": "peak_tip_time",
           "first_extremum_tip_m": "first_extremum_tip",
           "first_extremum_time_s": "first_extremum_time", "final_theta_rad": "final_theta",
           "energy_initial_J": "energy_initial", "energy_final_J": "energy_final", "steps": "steps",
           "rhs_evals": "rhs_evals", "jac_evals": "jac_evals", "lin_solves": "lin_solves",
           "nonlin_iters": "nonlin_iters"}


def same_csv(pl, cli, tmp_path, args, system, **kw):
    ref = tmp_path / "cli.csv"
    run_cli("simulate", *args, "-o", ref)
    r = system.simulate(**kw)
    mine = tmp_path / "py.csv"
    r.to_csv(mine)
    assert mine.read_bytes() == ref.read_bytes()
    doc = cli_json("simulate", *args, "--json")
    for k, name in SUMMARY.items():
        assert r.stats[name] == doc[k], k
    return r


def test_fig5_pulse_on_the_amm(pl, cli, tmp_path):
    s = pl.build(model="amm", modes=10)
    r = same_csv(pl, cli, tmp_path, ["--model", "amm", "--t-end", "0.5"], s, t_end=0.5,
                 inputs={"tau": "pulse:0.1,0.1"})
    assert len(r) == 501 and r["t"][-1] == 0.5 and r["tau"][0] == 0.1


def test_genalpha_and_rho_inf(pl, cli, tmp_path):
    s = pl.build(model="amm", modes=6)
    r = same_csv(pl, cli, tmp_path, ["--model", "amm", "--modes", "6", "--t-end", "0.3", "--method",
                                     "genalpha", "--rho-inf", "0.5"], s, t_end=0.3, method="genalpha",
                 rho_inf=0.5, inputs={"tau": "pulse:0.1,0.1"})
    ref = s.simulate(t_end=0.3, inputs={"tau": "pulse:0.1,0.1"})
    assert r.stats["peak_tip"] == pytest.approx(ref.stats["peak_tip"], rel=1e-3)
    with pytest.raises(pl.InvalidInput, match="rho_inf = 1.5: out of range"):
        s.simulate(t_end=0.1, method="genalpha", rho_inf=1.5)
    with pytest.raises(pl.InvalidInput, match="applies to method genalpha only"):
        s.simulate(t_end=0.1, rho_inf=0.5)


def test_fem_damped_field_points_bdf(pl, cli, tmp_path):
    s = pl.build(model="fem", elements=6, damping=dict(beta=2e-4))
    same_csv(pl, cli, tmp_path, ["--model", "fem", "--elements", "6", "--damping-beta", "2e-4",
                                 "--t-end", "0.3", "--dt-out", "0.002", "--field-points", "5",
                                 "--method", "bdf", "--torque", "sine:0.05,3", "--voltage", "2=step:50,0.1",
                                 "--tipforce", "pulse:0.01,0.05"],
             s, t_end=0.3, dt_out=0.002, field_points=5, method="bdf",
             inputs={"tau": "sine:0.05,3", "V2": "step:50,0.1", "F_tip": "pulse:0.01,0.05"})


def test_initial_state_and_tolerances(pl, cli, tmp_path):
    s = pl.build(model="amm", modes=5)
    q0 = s.static_deflection({"F_tip": 0.02})
    q0[0] += 0.1
    same_csv(pl, cli, tmp_path, ["--model", "amm", "--modes", "5", "--torque", "0", "--tip-static",
                                 "0.02", "--theta0", "0.1", "--omega0", "-0.5", "--t-end", "0.2",
                                 "--rtol", "1e-10", "--atol", "1e-12", "--rate-scale", "100"],
             s, t_end=0.2, q0=q0, qdot0={"theta": -0.5}, rtol=1e-10, atol=1e-12, rate_scale=100)


def pd(t, q, qdot, y):
    return {"tau": 2 * (0.5 - q[0]) - 0.5 * qdot[0]}


def close_to_cli(r, args, tmp_path, tol):
    """The run r against the program's CSV of args: theta, omega, tip and the inputs within tol."""
    ref = tmp_path / "cli.csv"
    run_cli("simulate", *args, "-o", ref)
    c = np.loadtxt(ref, delimiter=",", skiprows=1)
    assert c.shape[0] == len(r) and np.allclose(c[:, 0], r["t"], rtol=1e-14, atol=0)
    for col, name in ((1, "theta"), (2, "omega"), (3, "tip"), (7, "tau")):
        assert np.max(np.abs(r[name] - c[:, col])) <= tol, name


def test_python_pd_equals_the_programs_pd(pl, cli, tmp_path):
    """The issue's case: a continuous Python PD in the right-hand side against the program's
    --controller pd:2,0.5,0.5 (the same law in C), to 1e-9."""
    s = pl.build(pl.Params.default(), model="amm", modes=6)
    r = s.simulate(t_end=1.0, linear=True, rtol=1e-10, controller=pd)
    close_to_cli(r, ["--model", "amm", "--modes", "6", "--linear", "--torque", "0", "--controller",
                     "pd:2,0.5,0.5", "--t-end", "1", "--rtol", "1e-10"], tmp_path, 1e-9)
    assert r["tau"][0] == 1.0  # 2 (0.5 - 0) at rest
    assert abs(r["theta"][-1] - 0.5) < 0.05


def test_python_pd_nonlinear_fem_and_array_output(pl, cli, tmp_path):
    s = pl.build(model="fem", elements=4)
    nu = s.ninputs

    def ctl(t, q, qdot, y):
        u = np.zeros(nu)
        u[0] = 3 * (0.2 - q[0]) - 0.4 * qdot[0] - 0.1 * y[2]
        return u

    r = s.simulate(0.3, controller=ctl, rtol=1e-10)
    close_to_cli(r, ["--model", "fem", "--elements", "4", "--torque", "0", "--controller",
                     "pd:3,0.4,0.2,0.1", "--t-end", "0.3", "--rtol", "1e-10"], tmp_path, 1e-9)


def test_callable_signal_matches_the_spec(pl):
    s = pl.build(model="amm", modes=4)
    a = s.simulate(0.4, inputs={"tau": "sine:0.05,3"}, rtol=1e-11, atol=1e-13)
    b = s.simulate(0.4, inputs={"tau": lambda t: 0.05 * math.sin(2 * math.pi * 3 * t)},
                   rtol=1e-11, atol=1e-13)
    assert np.max(np.abs(a["tau"] - b["tau"])) <= 1e-15
    assert np.max(np.abs(a["tip"] - b["tip"])) <= 1e-9 * np.max(np.abs(a["tip"]))


def test_table_and_constant_signals(pl, tmp_path):
    s = pl.build(model="amm", modes=3)
    t = np.array([0.0, 0.05, 0.1, 0.2])
    v = np.array([0.0, 0.1, -0.05, 0.0])
    f = tmp_path / "tau.csv"
    f.write_text("".join("%r,%r\n" % (a, b) for a, b in zip(t, v)))
    a = s.simulate(0.25, inputs={"tau": "table:%s" % f})
    b = s.simulate(0.25, inputs={"tau": (t, v)})
    assert np.array_equal(a.data, b.data)
    c = s.simulate(0.1, inputs={"torque": 0.02})
    d = s.simulate(0.1, inputs={"tau": "step:0.02"})
    assert np.array_equal(c.data, d.data)
    sig = pl.Signal("pulse:0.1,0.1")
    assert sig(0.05) == 0.1 and sig(0.1) == 0.0 and list(sig.breaks(0, 1)) == [0.1]
    assert list(sig(np.array([0.0, 0.2]))) == [0.1, 0.0]


def test_columns_and_blocks(pl):
    s = pl.build(model="fem", elements=3)
    r = s.simulate(0.01, inputs={"tau": "pulse:0.1,0.1"}, field_points=2)
    assert r.columns[:8] == ["t", "theta", "omega", "tip", "tip_rate", "strain", "energy", "tau"]
    for name in s.dof_names + [n + "_dot" for n in s.dof_names] + ["w_x0.000", "w_x1.000"]:
        assert name in r
    assert np.array_equal(r["theta"], r.q[:, 0]) and np.array_equal(r["omega"], r.qdot[:, 0])
    assert np.array_equal(r["w_x1.000"], r.field[:, 1]) and list(r.x_field) == [0.0, 1.0]
    assert r.q.shape == (11, s.ndof) and r.u.shape == (11, s.ninputs)
    with pytest.raises(KeyError, match="no such column"):
        r["nope"]
    import importlib.util
    if importlib.util.find_spec("pandas") is None:
        with pytest.raises(ImportError):
            r.to_pandas()
    else:
        assert list(r.to_pandas().columns) == r.columns


class Boom(Exception):
    pass


def test_an_exception_in_the_controller_is_raised_with_its_traceback(pl):
    s = pl.build(model="amm", modes=3)

    def bad(t, q, qdot, y):
        if t > 0.05:
            raise Boom("at t = %g" % t)
        return {"tau": 0.0}

    with pytest.raises(Boom) as info:
        s.simulate(1.0, controller=bad)
    frames = [f.name for f in traceback.extract_tb(info.value.__traceback__)]
    assert "bad" in frames
    r = info.value.piezolink_result
    assert 0 < len(r) and r["t"][-1] <= 0.05  # rows before the failing evaluation only


def test_a_bad_controller_output_is_refused(pl):
    s = pl.build(model="amm", modes=3)
    with pytest.raises(pl.InvalidInput, match="returned 2 values"):
        s.simulate(0.1, controller=lambda t, q, qd, y: [1.0, 2.0])
    with pytest.raises(pl.InvalidInput, match="input = nope: unknown"):
        s.simulate(0.1, controller=lambda t, q, qd, y: {"nope": 1.0})


def test_keyboard_interrupt_in_a_callback_propagates(pl):
    s = pl.build(model="amm", modes=3)

    def ctl(t, q, qd, y):
        if t > 0.02:
            raise KeyboardInterrupt
        return {"tau": 0.01}

    with pytest.raises(KeyboardInterrupt):
        s.simulate(1.0, controller=ctl)


@pytest.mark.parametrize("callback", ["controller", "sink"])
def test_ctrl_c_stops_a_run(tmp_path, callback):
    """A real SIGINT to a Python process inside simulate() (while the library integrates, Python
    running only in the row sink, or also in a controller): KeyboardInterrupt, promptly."""
    ctl = "lambda t, q, qd, y: started() or {}" if callback == "controller" else "None"
    inputs = "{}" if callback == "controller" else "{'tau': lambda t: started() or 0.0}"
    code = ("import sys; sys.path.insert(0, %r)\n"
            "import piezolink as pl\n"
            "said = []\n"
            "def started():\n"
            "    if not said:\n"
            "        said.append(1); print('started', flush=True)\n"
            "s = pl.build(model='fem', elements=40)\n"
            "s.simulate(1000.0, inputs=%s, controller=%s, dt_out=0.01)\n"
            "print('finished')\n" % (os.path.join(SOURCE_DIR, "python"), inputs, ctl))
    if callback == "sink":  # the signal input in the right-hand side only starts the clock
        code = code.replace("s.simulate(1000.0", "s.simulate(0.001").replace(
            "print('finished')", "s.simulate(1000.0, inputs={'tau': 'sine:0.1,5'}, dt_out=0.01)\n"
            "print('finished')")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline().strip() == "started"
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=120)
    finally:
        p.kill()
    assert p.returncode != 0 and "KeyboardInterrupt" in err and "finished" not in out
    assert "Exception ignored" not in err


def test_stop_flag(pl):
    s = pl.build(model="amm", modes=3)
    flag = pl.StopFlag()

    def ctl(t, q, qd, y):
        if t > 0.03:
            flag.set()
        return {"tau": 0.01}

    with pytest.raises(pl.Interrupted) as info:
        s.simulate(1.0, controller=ctl, stop=flag)
    assert info.value.result["t"][-1] < 0.05 and flag.is_set()


def test_library_errors_carry_the_rows(pl):
    s = pl.build(model="amm", modes=4)
    with pytest.raises(pl.NumericError, match="diverged|beyond|max") as info:
        s.simulate(1.0, inputs={"tau": "pulse:0.1,0.1"}, max_tip=1e-4)
    assert 0 < len(info.value.result) < 1001
    with pytest.raises(pl.SolverError, match="TOO_MUCH_WORK") as info:
        pl.build(model="fem", elements=8).simulate(0.5, inputs={"tau": "pulse:0.1,0.1"}, max_steps=2)
    assert info.value.status_name == "integrator failure" and len(info.value.result) >= 1
    with pytest.raises(pl.InvalidInput, match="pulse:1"):
        s.simulate(0.1, inputs={"tau": "pulse:1"})
    with pytest.raises(pl.InvalidInput, match="method = rk4"):
        s.simulate(0.1, method="rk4")
    with pytest.raises(pl.InvalidInput, match="t_end"):
        s.simulate(-1.0)
    with pytest.raises(pl.InvalidInput):
        s.simulate(0.1, q0=np.zeros(2))


@pytest.mark.skipif(__import__("piezolink").HAVE_STEPPING, reason="the library has the stepping API")
def test_without_the_stepping_api(pl):
    s = pl.build(model="amm", modes=3)
    for kw in (dict(controller=pd, sample_time=1e-3), dict(controller="pd:1,0.1,0"), dict(delay=1)):
        with pytest.raises(pl.InvalidInput, match="stepping API"):
            s.simulate(0.1, **kw)
    with pytest.raises(pl.InvalidInput, match="stepping API"):
        s.stepper()


def test_threads_equal_sequential(pl):
    """Two systems simulated from two Python threads (with Python controllers, so the threads
    take turns at the GIL in the callbacks) give the same rows as one after the other."""
    sa = pl.build(model="fem", elements=6)
    sb = pl.build(pl.Params.default().set("payload.mass", 0.05), model="amm", modes=8)
    kw_a = dict(t_end=0.5, inputs={"tau": "pulse:0.1,0.1"}, controller=lambda t, q, qd, y: {"V1": -20 * qd[0]})
    kw_b = dict(t_end=0.5, controller=pd)
    seq = [sa.simulate(**kw_a).data, sb.simulate(**kw_b).data]
    out = [None, None]

    def run(i, s, kw):
        out[i] = s.simulate(**kw).data

    th = [threading.Thread(target=run, args=(0, sa, kw_a)), threading.Thread(target=run, args=(1, sb, kw_b))]
    for t in th:
        t.start()
    for t in th:
        t.join()
    assert np.array_equal(out[0], seq[0]) and np.array_equal(out[1], seq[1])
    # the same system shared by two threads
    th = [threading.Thread(target=run, args=(i, sa, kw_a)) for i in range(2)]
    for t in th:
        t.start()
    for t in th:
        t.join()
    assert np.array_equal(out[0], seq[0]) and np.array_equal(out[1], seq[0])
