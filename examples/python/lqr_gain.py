"""An LQR gain on the hub torque, designed with scipy on the model `piezolink export` wrote, saved
for `piezolink simulate --controller state-feedback:K.mat` and examples/state_feedback.c: K has one
row per input (export's input_names; the rows of the other inputs are zero) and one column per
state (export's state_names, x = [q; q']), and carries both name lists.

    piezolink export --model amm --modes 6 --format mat -o robot.mat
    /usr/bin/python3 lqr_gain.py robot.mat K.mat
"""
import sys

import numpy as np
import scipy.io
import scipy.linalg


def names(cell):
    return [str(c[0][0]) for c in cell]


src, dst = (sys.argv[1], sys.argv[2]) if len(sys.argv) > 2 else ("robot.mat", "K.mat")
d = scipy.io.loadmat(src)
A, B, C = (np.asarray(d[k], dtype=float) for k in ("A", "B", "C"))
inputs, outputs, states = names(d["input_names"]), names(d["output_names"]), names(d["state_names"])
itau, itip, ith = inputs.index("tau"), outputs.index("tip"), outputs.index("theta")

# Q = C_theta' C_theta + 1e4 C_tip' C_tip (rad, m), R = 1 (N m)^-2 on the torque only
Q = np.outer(C[ith], C[ith]) + 1e4 * np.outer(C[itip], C[itip])
b = B[:, [itau]]
X = scipy.linalg.solve_continuous_are(A, b, Q, np.eye(1))
K = np.zeros((len(inputs), A.shape[0]))
K[itau] = (b.T @ X)[0]
poles = np.linalg.eigvals(A - B @ K)
scipy.io.savemat(dst, {"K": K, "state_names": np.array(states, dtype=object),
                       "input_names": np.array(inputs, dtype=object)})
print("lqr_gain: wrote %s (%d x %d), slowest closed-loop pole %.4g 1/s"
      % (dst, K.shape[0], K.shape[1], -max(poles.real)))
if not max(poles.real) < 0:
    sys.exit("lqr_gain: the closed loop is not stable")
