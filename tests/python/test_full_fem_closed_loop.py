"""The full FEM (16 elements, with its electrical coordinates) under continuous PD, linearized:
ESDIRK against a reference that avoids the exponential of the whole closed loop (whose electrical
modes near 1e10 rad/s spoil it): the exact sampled-data loop (modal, zero-order hold) at sample
times T and T/10, extrapolated to T -> 0 (its error is first order in T, so (10 x(T/10) - x(T)) / 9
leaves O(T^2))."""
import numpy as np

from conftest import cli_csv

MODEL = ("--model", "fem-full", "--elements", "16", "--linear", "--torque", "0",
         "--controller", "pd:2,0.5,0.5", "--t-end", "1")


def columns(*args):
    head, rows = cli_csv(*args)
    data = np.array([[float(v) for v in r] for r in rows])
    return {h: data[:, i] for i, h in enumerate(head)}


def test_esdirk_default_tolerances_against_the_extrapolated_sampled_loop():
    coarse = columns("simulate", *MODEL, "--method", "exact", "--sample-time", "1e-5")
    fine = columns("simulate", *MODEL, "--method", "exact", "--sample-time", "1e-6")
    run = columns("simulate", *MODEL)
    for key, bound in (("theta_rad", 1e-9), ("tip_m", 1e-7)):
        ref = (10.0 * fine[key] - coarse[key]) / 9.0
        peak = np.max(np.abs(ref))
        # the sampled loops differ from the continuous one at first order (1e-5 of the motion at
        # T = 1e-5): the extrapolation is what makes the check sharp
        assert np.max(np.abs(coarse[key] - run[key])) > 1e-6 * peak
        assert np.max(np.abs(ref - run[key])) < bound * peak, key
