"""The paper's Fig. 5 from Python: the tip deflection w(L, t) after a hub torque pulse of
0.1 N m for 0.1 s, the assumed-modes model (4 modes) against the reduced FEM with 1, 2, 4 and 8
elements and the full FEM with 8, drawn with matplotlib (fig5.png).

    /usr/bin/python3 examples/python/fig5.py [OUT.png] [T_END_S]
"""
import sys

import matplotlib

if "MPLBACKEND" not in __import__("os").environ:
    matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt

import piezolink as pl

out = sys.argv[1] if len(sys.argv) > 1 else "fig5.png"
t_end = float(sys.argv[2]) if len(sys.argv) > 2 else 2.0

params = pl.Params.default()  # Table 1
curves = [("amm", dict(modes=4), "AMM, 4 modes")]
curves += [("fem", dict(elements=n), "reduced FEM, %d element%s" % (n, "s" if n > 1 else ""))
           for n in (1, 2, 4, 8)]
curves += [("fem-full", dict(elements=8), "full FEM, 8 elements")]

fig, ax = plt.subplots(figsize=(10, 6))
for model, size, label in curves:
    s = pl.build(params, model=model, **size)
    r = s.simulate(t_end, inputs={"tau": "pulse:0.1,0.1"})
    st = r.stats
    print("%-24s first extremum %.6g m at %.4f s, peak %.6g m" %
          (label, st["first_extremum_tip"], st["first_extremum_time"], st["peak_tip"]))
    ax.plot(r["t"], r["tip"], label=label)
ax.axhline(0.0, color="0.6", lw=0.8)
ax.set_xlabel("time t (s)")
ax.set_ylabel("tip deflection w(L, t) (m)")
ax.set_title("Fig. 5: tip deflection, AMM against the FEM (0.1 N m for 0.1 s)")
ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
fig.tight_layout()
fig.savefig(out, dpi=100)
print("fig5: wrote", out)
