"""A parameter loop: the first natural frequency of the link against the payload mass at the
tip, from the assumed-modes model, the reduced FEM and the exact linearized PDE (payload.png).

    /usr/bin/python3 examples/python/payload.py [OUT.png] [POINTS]
"""
import os
import sys

import matplotlib
import numpy as np

if "MPLBACKEND" not in os.environ:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt

import piezolink as pl

out = sys.argv[1] if len(sys.argv) > 1 else "payload.png"
points = int(sys.argv[2]) if len(sys.argv) > 2 else 21

masses = np.linspace(0.0, 0.2, points)  # kg
f_amm, f_fem, f_pde = [], [], []
for m3 in masses:
    p = pl.Params.default().set("payload.mass", m3)
    f_amm.append(pl.build(p, model="amm", modes=8).modes(2).freq_hz[1])
    f_fem.append(pl.build(p, model="fem", elements=16).modes(2).freq_hz[1])
    f_pde.append(pl.pde_frequencies(p, 2)[1] / (2 * np.pi))
for m3, a, f, e in zip(masses[::max(1, points // 5)], f_amm[::max(1, points // 5)],
                       f_fem[::max(1, points // 5)], f_pde[::max(1, points // 5)]):
    print("payload %.3f kg: first frequency AMM %.5f Hz, FEM %.5f Hz, PDE %.5f Hz" % (m3, a, f, e))

fig, ax = plt.subplots(figsize=(8, 5))
ax.plot(masses, f_pde, "k-", label="exact PDE")
ax.plot(masses, f_amm, "o", mfc="none", label="AMM, 8 modes")
ax.plot(masses, f_fem, "x", label="reduced FEM, 16 elements")
ax.set_xlabel("payload mass m3 (kg)")
ax.set_ylabel("first natural frequency (Hz)")
ax.set_title("First natural frequency against the payload")
ax.legend()
fig.savefig(out, dpi=100)
print("payload: wrote", out)
