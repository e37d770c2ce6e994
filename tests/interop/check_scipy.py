"""Interop check with Debian's python3 + scipy: the same checks as
check_octave.m on the folder given as argv[1]. The frequency response is computed directly as
C (jwI - A)^-1 B (scipy.signal.freqresp goes through a transfer function, which loses digits).
Exits 1 on the first failure."""
import glob
import os
import re
import sys

import numpy as np
import scipy.io
import scipy.signal


def check(ok, msg):
    print(("scipy: ok: " if ok else "scipy: FAILED: ") + msg)
    if not ok:
        sys.exit(1)


def names(cell):
    return [str(c[0][0]) if c[0].size else "" for c in cell]


def main(folder):
    d = scipy.io.loadmat(os.path.join(folder, "model.mat"))
    A, B, C, D = (np.asarray(d[k], dtype=float) for k in ("A", "B", "C", "D"))
    n = A.shape[0]
    inputs, outputs = names(d["input_names"]), names(d["output_names"])
    w_pl = np.atleast_1d(np.loadtxt(os.path.join(folder, "modes.txt")))
    e = np.linalg.eigvals(A)
    w_sp = np.sort(e.imag[e.imag > 0.5 * w_pl.min()])
    check(len(w_sp) >= len(w_pl), "eig: %d oscillatory eigenvalues for %d modes" % (len(w_sp), len(w_pl)))
    rel = np.max(np.abs(w_sp[: len(w_pl)] - w_pl) / w_pl)
    check(rel <= 1e-8, "eig(A) vs piezolink modes, %d modes: max relative difference %.3g" % (len(w_pl), rel))
    for path in sorted(glob.glob(os.path.join(folder, "bode_*_*.csv"))):
        j, k = (int(x) for x in re.findall(r"bode_(\d+)_(\d+)\.csv", path)[0])
        b = np.loadtxt(path, delimiter=",", skiprows=1)
        f, g = b[:, 0], b[:, 3] + 1j * b[:, 4]
        g1 = np.array([C[k - 1] @ np.linalg.solve(1j * 2 * np.pi * fi * np.eye(n) - A, B[:, j - 1]) for fi in f])
        rel = np.max(np.abs(g1 - g) / np.abs(g))
        check(len(f) == 50 and rel <= 1e-8, "frequency response %s -> %s at %d frequencies: C(jwI-A)^-1B %.3g"
              % (inputs[j - 1], outputs[k - 1], len(f), rel))
    s = np.loadtxt(os.path.join(folder, "sim.csv"), delimiter=",", skiprows=1)
    t = s[:, 0]
    dt = t[1] - t[0]
    u = np.zeros((len(t), B.shape[1]))
    u[t < 0.05 - dt / 2, 0] = 0.01
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), dt, method="zoh")
    _, y, _ = scipy.signal.dlsim((Ad, Bd, Cd, Dd, dt), u, t=t)
    for k, col in ((0, 1), (1, 3)):
        err = np.max(np.abs(y[:, k] - s[:, col])) / np.max(np.abs(s[:, col]))
        check(err <= 1e-6, "dlsim(cont2discrete zoh) vs simulate --linear, %s: max difference %.3g of the peak"
              % (outputs[k], err))


if __name__ == "__main__":
    main(sys.argv[1])
