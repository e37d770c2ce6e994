"""The stepping API (Stepper) and sampled-data Python controllers, on a library that has them
(piezolink.HAVE_STEPPING; skipped otherwise): against simulate(), against the library's own
controllers and against the exact discrete-time closed loop of the linearized model."""
import numpy as np
import pytest

import piezolink

pytestmark = pytest.mark.skipif(not piezolink.HAVE_STEPPING,
                                reason="library without the stepping API (pl_sim_create)")
scipy_linalg = pytest.importorskip("scipy.linalg")


def pd(t, q, qdot, y):
    return {"tau": 2 * (0.5 - q[0]) - 0.5 * qdot[0]}


def test_stepper_follows_simulate(pl):
    s = pl.build(model="amm", modes=5)
    r = s.simulate(0.3, inputs={"tau": "pulse:0.1,0.1"}, rtol=1e-11, dt_out=0.01)
    sim = s.stepper(inputs={"tau": "pulse:0.1,0.1"}, rtol=1e-11)
    assert sim.t == 0.0 and np.array_equal(sim.q, np.zeros(s.ndof))
    for i in range(1, len(r)):
        sim.advance(r["t"][i])
        assert sim.t == r["t"][i]
        assert np.allclose(sim.q, r.q[i], rtol=1e-7, atol=1e-9 * np.abs(r.q).max())
        assert np.allclose(sim.y, r.y[i], rtol=1e-7, atol=1e-9 * np.abs(r.y).max())
    assert np.array_equal(sim.u, r.u[-1])
    ek, ep = sim.energy
    assert ek + ep == pytest.approx(r.energy[-1], rel=1e-6)
    assert sim.stats["steps"] > 0
    sim.reset()
    assert sim.t == 0.0 and sim.stats["steps"] == 0


def test_own_loop_equals_sampled_simulate(pl):
    """A sampled PD in the user's loop (advance to the sample, read, hold) against simulate with
    the same Python PD and sample_time: the same zero-order hold."""
    s = pl.build(model="fem", elements=4)
    Ts = 2e-3
    r = s.simulate(0.2, controller=pd, sample_time=Ts, dt_out=Ts, rtol=1e-10)
    sim = s.stepper(rtol=1e-10)
    for k in range(len(r) - 1):
        assert np.allclose(sim.q, r.q[k], rtol=1e-7, atol=1e-10)
        sim.hold(pd(sim.t, sim.q, sim.qdot, sim.y))
        sim.advance((k + 1) * Ts)
    assert np.allclose(sim.q, r.q[-1], rtol=1e-7, atol=1e-10)


def test_sampled_python_pd_is_the_exact_discrete_loop(pl):
    """On the linearized model, sampled PD with zero-order hold: x[k+1] = Ad x[k] + Bd u[k] with
    Ad, Bd from the matrix exponential of the state space."""
    s = pl.build(model="amm", modes=4)
    ss = s.state_space()
    n = 2 * s.ndof
    Ts = 5e-3
    r = s.simulate(0.5, controller=pd, sample_time=Ts, dt_out=Ts, linear=True, rtol=1e-11)
    E = np.zeros((n + 1, n + 1))
    E[:n, :n] = ss.A
    E[:n, n] = ss.B[:, 0]
    F = scipy_linalg.expm(E * Ts)
    Ad, Bd = F[:n, :n], F[:n, n]
    x = np.zeros(n)
    for k in range(len(r) - 1):
        u = 2 * (0.5 - x[0]) - 0.5 * x[s.ndof]
        assert r["tau"][k] == pytest.approx(u, rel=1e-8, abs=1e-12)
        x = Ad @ x + Bd * u
        assert np.max(np.abs(r.q[k + 1] - x[:s.ndof])) <= 1e-8 * 0.5


def test_library_state_feedback_equals_python(pl):
    s = pl.build(model="amm", modes=3)
    K = np.zeros((s.ninputs, 2 * s.ndof))
    K[0, 0], K[0, s.ndof] = 2.0, 0.5
    q0 = np.zeros(s.ndof)
    q0[0] = 0.3
    c = pl.Controller.state_feedback(s, K)
    a = s.simulate(0.5, controller=c, q0=q0, rtol=1e-10)
    b = s.simulate(0.5, controller=lambda t, q, qd, y: {"tau": -2.0 * q[0] - 0.5 * qd[0]}, q0=q0, rtol=1e-10)
    assert np.max(np.abs(a["theta"] - b["theta"])) <= 1e-9
    sa = s.simulate(0.5, controller=c, q0=q0, sample_time=1e-3, rtol=1e-10)
    sb = s.simulate(0.5, controller=lambda t, q, qd, y: {"tau": -2.0 * q[0] - 0.5 * qd[0]}, q0=q0,
                    sample_time=1e-3, rtol=1e-10)
    assert np.max(np.abs(sa["theta"] - sb["theta"])) <= 1e-9


def test_saturation_and_delay(pl):
    s = pl.build(model="amm", modes=3)
    r = s.simulate(0.2, controller=pd, sample_time=1e-3, u_max={"tau": 0.3}, delay=1)
    assert r["tau"][0] == 0.0 and np.max(r["tau"]) == 0.3


def test_exceptions_from_the_sampled_controller_and_the_stepper(pl):
    s = pl.build(model="amm", modes=3)

    def bad(t, q, qd, y):
        if t >= 0.01:
            raise ZeroDivisionError("sample at %g" % t)
        return {}

    with pytest.raises(ZeroDivisionError, match="sample at 0.01"):
        s.simulate(0.1, controller=bad, sample_time=1e-3)
    sim = s.stepper(controller=bad, sample_time=1e-3)
    sim.advance(0.005)
    with pytest.raises(ZeroDivisionError):
        sim.advance(0.05)
