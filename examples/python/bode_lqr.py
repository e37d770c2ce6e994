"""Load a model exported by `piezolink export --format mat`, plot the Bode diagram of
torque -> tip deflection (bode.png, matplotlib's Agg backend when python3-matplotlib is
installed, otherwise the plot is skipped with a message), design an LQR on the hub torque and
simulate the closed loop from an initial hub angle.

    piezolink export --model amm --modes 5 --format mat -o model.mat
    /usr/bin/python3 bode_lqr.py model.mat
"""
import sys

import numpy as np
import scipy.io
import scipy.linalg
import scipy.signal


def names(cell):
    return [str(c[0][0]) for c in cell]


d = scipy.io.loadmat(sys.argv[1] if len(sys.argv) > 1 else "model.mat")
A, B, C = (np.asarray(d[k], dtype=float) for k in ("A", "B", "C"))
n = d["Mq"].shape[0]
model = str(d["model"][0])
itau = names(d["input_names"]).index("tau")
itip = names(d["output_names"]).index("tip")
ith = names(d["output_names"]).index("theta")

# Bode diagram: C (jwI - A)^-1 B directly
f = np.logspace(-1, 3, 400)
G = np.array([C[itip] @ np.linalg.solve(2j * np.pi * fi * np.eye(2 * n) - A, B[:, itau]) for fi in f])
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(2, 1, sharex=True)
    ax[0].semilogx(f, 20 * np.log10(np.abs(G)))
    ax[0].set_ylabel("|G| (dB, m/(N m))")
    ax[0].set_title(model + ": torque -> tip deflection")
    ax[1].semilogx(f, np.degrees(np.unwrap(np.angle(G))))
    ax[1].set_xlabel("f (Hz)")
    ax[1].set_ylabel("phase (deg)")
    fig.savefig("bode.png")
    print("example: wrote bode.png (%s, %d coordinates)" % (model, n))
except ImportError:
    print("example: matplotlib not installed (python3-matplotlib): Bode plot skipped")

# LQR on the torque: regulate theta and the tip deflection
Q = np.zeros((2 * n, 2 * n))
Q[0, 0] = 100.0
Q += 1e4 * np.outer(C[itip], C[itip])
Q[n:, n:] += 1e-2 * np.eye(n)
R = np.array([[1.0]])
b = B[:, [itau]]
P = scipy.linalg.solve_continuous_are(A, b, Q, R)
K = np.linalg.solve(R, b.T @ P)
Acl = A - b @ K
x0 = np.zeros(2 * n)
x0[0] = 0.1
t = np.arange(0.0, 3.0 + 1e-12, 0.001)
sys_cl = scipy.signal.StateSpace(Acl, np.zeros((2 * n, 1)), C, np.zeros((C.shape[0], 1)))
_, y, _ = scipy.signal.lsim(sys_cl, np.zeros(len(t)), t, X0=x0)
print("example: LQR closed loop, theta %.3g rad -> %.3g rad after %.1f s, peak |tip| %.3g m"
      % (y[0, ith], y[-1, ith], t[-1], np.max(np.abs(y[:, itip]))))
if not abs(y[-1, ith]) < 1e-2 * abs(y[0, ith]):
    sys.exit("the LQR loop did not settle")
