"""A Python LQR: scipy's solve_continuous_are on state_space(), against the library's pl_lqr
(SLICOT), simulated with the gain in a Python controller: on the linearized model against the
matrix exponential of the closed loop, and on the nonlinear model."""
import numpy as np
import pytest

import piezolink

scipy_linalg = pytest.importorskip("scipy.linalg")


@pytest.fixture(scope="module")
def plant(pl):
    s = pl.build(model="amm", modes=4)
    ss = s.state_space()
    n = 2 * s.ndof
    B = ss.B[:, [0]]  # the hub torque
    Q = np.diag([100.0] + [1e4] * (s.ndof - 1) + [1.0] * s.ndof)
    R = np.array([[10.0]])
    X = scipy_linalg.solve_continuous_are(ss.A, B, Q, R)
    K = np.linalg.solve(R, B.T @ X)
    return s, ss, B, Q, R, K, n


def test_scipy_and_the_library_agree(pl, plant):
    s, ss, B, Q, R, K, n = plant
    lib = pl.lqr(ss.A, B, Q, R)
    assert np.allclose(lib.K, K, rtol=1e-6, atol=1e-9 * np.abs(K).max())
    assert np.all(lib.poles.real < 0)
    eig = np.linalg.eigvals(ss.A - B @ K)
    assert np.allclose(np.sort_complex(lib.poles), np.sort_complex(eig), rtol=1e-6)


# Libraries before the stepping API declare the linearized problem linear to ESDIRK
# (ARKStepSetLinear): one Newton iteration on a matrix without the callback's Jacobian, so
# closed-loop stages are not converged (an error near 1e-4 whatever rtol); the stepping API's
# integrator iterates callback runs to convergence.
ESDIRK_XFAIL = pytest.mark.xfail(not piezolink.HAVE_STEPPING, strict=True,
                                 reason="ESDIRK with linear=1 and a callback controller")


@pytest.mark.parametrize("method", ["bdf", "adams", pytest.param("esdirk", marks=ESDIRK_XFAIL)])
def test_linear_closed_loop_equals_the_matrix_exponential(pl, plant, method):
    s, ss, B, Q, R, K, n = plant
    nq = s.ndof
    x0 = np.zeros(n)
    x0[0] = 0.1

    def lqr(t, q, qdot, y):
        return {"tau": -float(K[0] @ np.concatenate([q, qdot]))}

    r = s.simulate(1.0, linear=True, controller=lqr, q0=x0[:nq], rtol=1e-10, atol=1e-13, dt_out=0.05,
                   method=method)
    Acl = ss.A - B @ K
    rate_scale = np.max(np.abs(r.qdot))
    for i in (4, 10, 20):  # errors against the scale of the run (x0, the peak rate)
        x = scipy_linalg.expm(Acl * r["t"][i]) @ x0
        assert np.max(np.abs(r.q[i] - x[:nq])) <= 1e-8 * 0.1
        assert np.max(np.abs(r.qdot[i] - x[nq:])) <= 1e-6 * rate_scale


def test_nonlinear_closed_loop_regulates(pl, plant):
    s, ss, B, Q, R, K, n = plant
    nq = s.ndof

    def lqr(t, q, qdot, y):
        return {"tau": -float(K[0] @ np.concatenate([q, qdot]))}

    q0 = np.zeros(nq)
    q0[0] = 0.5
    r = s.simulate(3.0, controller=lqr, q0=q0, dt_out=0.01)
    lin = s.simulate(3.0, controller=lqr, q0=q0, dt_out=0.01, linear=True)
    peak = np.max(np.abs(r["tip"]))
    assert abs(r["theta"][-1]) < 1e-3 * 0.5 and abs(r["tip"][-1]) < 1e-2 * peak
    # the centripetal terms change the path a little, not the regulation
    assert 0 < np.max(np.abs(r["tip"] - lin["tip"])) < 0.1 * np.max(np.abs(lin["tip"]))
