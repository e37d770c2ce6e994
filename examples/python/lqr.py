"""An LQR designed in scipy on piezolink's linearized state space and simulated on the
nonlinear model with the controller written in Python: a 0.5 rad rest-to-rest slew of the
hub, the hub torque regulating the angle and damping the flexible modes. Plots the hub angle,
the tip deflection and the torque (lqr.png).

With a library that has the stepping API the controller runs sampled at 1 kHz (the integrator
in C between samples); otherwise continuously inside the right-hand side.

    /usr/bin/python3 examples/python/lqr.py [OUT.png] [T_END_S]
"""
import os
import sys

import matplotlib
import numpy as np
import scipy.linalg

if "MPLBACKEND" not in os.environ:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt

import piezolink as pl

out = sys.argv[1] if len(sys.argv) > 1 else "lqr.png"
t_end = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
theta_ref = 0.5  # rad

s = pl.build(pl.Params.default(), model="fem", elements=6, damping=dict(beta=1e-4))
ss = s.state_space()
n = s.ndof
B = ss.B[:, [s.input_index("tau")]]
# weights: the hub angle, the tip deflection (through C) and a little on every rate
Ctip = ss.C[s.output_index("tip")]
Q = 50.0 * np.outer(ss.C[0], ss.C[0]) + 1e4 * np.outer(Ctip, Ctip) + 1e-2 * np.eye(2 * n)
R = np.array([[1.0]])
X = scipy.linalg.solve_continuous_are(ss.A, B, Q, R)
K = np.linalg.solve(R, B.T @ X)[0]
print("lqr: closed-loop poles (slowest): %s" %
      np.round(sorted(np.linalg.eigvals(ss.A - np.outer(B, K)), key=abs)[:4], 3))

x_ref = np.zeros(2 * n)
x_ref[0] = theta_ref


def controller(t, q, qdot, y):
    return {"tau": -K @ (np.concatenate([q, qdot]) - x_ref)}


kw = dict(sample_time=1e-3) if pl.HAVE_STEPPING else {}
r = s.simulate(t_end, controller=controller, dt_out=1e-3, **kw)
print("lqr: theta(%g s) = %.6f rad (reference %g), |tip| max %.3g m, final %.3g m, peak torque %.3g N m"
      % (t_end, r["theta"][-1], theta_ref, np.max(np.abs(r["tip"])), r["tip"][-1],
         np.max(np.abs(r["tau"]))))

fig, ax = plt.subplots(3, 1, sharex=True, figsize=(9, 8))
ax[0].plot(r["t"], r["theta"])
ax[0].axhline(theta_ref, color="0.6", lw=0.8)
ax[0].set_ylabel("hub angle (rad)")
ax[0].set_title("LQR (scipy) on the nonlinear reduced FEM, %d elements" % s.size)
ax[1].plot(r["t"], r["tip"])
ax[1].set_ylabel("tip deflection (m)")
ax[2].plot(r["t"], r["tau"])
ax[2].set_ylabel("torque (N m)")
ax[2].set_xlabel("time t (s)")
fig.savefig(out, dpi=100)
print("lqr: wrote", out)
