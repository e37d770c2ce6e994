#!/usr/bin/python3
"""Peer baseline: scipy's BDF or Radau on the linearized model that piezolink exported.

    sim_scipy.py MODEL.mat --method BDF|Radau [--rtol R] [--atol A] [--elec-atol S]
                 [--rate-atol S] [--elec-rate-atol S] [--t-end T] [--pulse AMP,DURATION] [--dt-out DT]
                 [--budget SECONDS] [--jac sparse|dense] [--nonlinear] [--out CSV]

The paper's scenario: torque pulse AMP for DURATION from rest. First-order form x = [q; q'],
    q' = v,   v' = Mq^-1 (Bq u - Kq q - Dq v),
with the right-hand side evaluated in O(n) (one sparse LU of Mq, the reduced FEM's Kq applied
through the sparse KE factor) and the exact constant Jacobian
    J = [[0, I], [-Mq^-1 Kq, -Mq^-1 Dq]]
supplied as a scipy.sparse matrix (its true structure; the lower blocks are dense because
Mq^-1 is), so that the solver never differences.
--nonlinear: the hub terms of the rotating link (eqs. 69, 77-78) added to the same matrices,
    (Mq + phi e_0 e_0^T) q'' = Bq u - Kq q - Dq q' - g,  phi = r^T G r,
    g_theta = 2 theta' r^T G r',  g_r = -theta'^2 G r  (r = q without the hub angle),
where G = the elastic block of Mq: the export has no G, but for the FEM without geometric
stiffening (piezolink's default, and pl_bench's) G is the beam's and the tip mass's mass matrix
in the relative coordinates, which is that block of Mq (no electrical coordinates: the reduced
FEM). The mass matrix is solved by Sherman-Morrison on the LU of Mq; the Jacobian passed is
the linear one (a constant approximation the Newton iterations converge with: the hub terms are
small against K). Checked against `pl_bench sim` without --linear (bench/run prints the
difference next to the linear-vs-nonlinear one). The integration is split at the pulse end,
exactly as pl_simulate does. atol per coordinate as pl_simulate: ATOL on mechanical
coordinates, ATOL*rate-atol on their rates, ATOL*elec-atol on electrical coordinates (full FEM)
and ATOL*elec-rate-atol on their rates. The solver stops when the wall time passes --budget (the result then covers
[0, t_reached]). Prints one JSON line; --out writes t_s,tip_m rows at DT.
"""
import argparse
import json
import sys
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.integrate import BDF, Radau

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
from plmodel import Model  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mat")
    ap.add_argument("--method", default="BDF", choices=["BDF", "Radau"])
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--rate-atol", type=float, default=1.0)
    ap.add_argument("--elec-atol", type=float, default=1.0)
    ap.add_argument("--elec-rate-atol", type=float, default=1.0)
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--pulse", default="0.1,0.1")
    ap.add_argument("--dt-out", type=float, default=1e-3)
    ap.add_argument("--budget", type=float, default=float("inf"))
    ap.add_argument("--jac", default="sparse", choices=["sparse", "dense"])
    ap.add_argument("--nonlinear", action="store_true")
    ap.add_argument("--out")
    a = ap.parse_args()
    amp, dur = (float(x) for x in a.pulse.split(","))

    m = Model(a.mat)
    n = m.n
    units = None
    import scipy.io
    d = scipy.io.loadmat(a.mat, variable_names=["dof_units"])
    units = [str(np.asarray(c).ravel()[0]) for c in d["dof_units"].ravel()]
    elec = np.array([u.startswith("C/") for u in units])
    atol = np.empty(2 * n)
    atol[:n] = np.where(elec, a.atol * a.elec_atol, a.atol)
    atol[n:] = np.where(elec, a.atol * a.elec_rate_atol, a.atol * a.rate_atol)
    b_tau = m.B[:, m.inputs.index("tau")]
    c_tip = m.C[m.outputs.index("tip"), :]

    t0 = time.perf_counter()
    c0 = time.process_time()
    Mlu = spla.splu(m.M)
    has_D = m.D is not None
    Dd = m.damping_dense() if has_D else None

    if a.nonlinear:
        if elec.any():
            print(json.dumps({"ok": 0, "error": "--nonlinear: the reduced FEM or the AMM only (no electrical coordinates)"}))
            return 2
        G = sp.csc_matrix(m.M[1:, 1:])
        m_hub = Mlu.solve(np.eye(n)[:, 0])  # Mq^-1 e_0, for Sherman-Morrison

    def make_fun(u):
        f0 = b_tau * u

        def fun(t, x):
            q, v = x[:n], x[n:]
            r = f0 - m.stiffness_apply(q)
            if has_D:
                r -= Dd @ v
            if not a.nonlinear:
                return np.concatenate((v, Mlu.solve(r)))
            gr = G @ q[1:]
            phi, psi, w = q[1:] @ gr, v[1:] @ gr, v[0]
            r[0] -= 2.0 * w * psi
            r[1:] += w * w * gr
            acc = Mlu.solve(r)
            acc -= (phi * acc[0] / (1.0 + phi * m_hub[0])) * m_hub
            return np.concatenate((v, acc))
        return fun

    # Exact Jacobian: lower blocks -M^-1 K, -M^-1 D (dense), upper right identity.
    Md = m.mass_dense()
    MK = np.linalg.solve(Md, m.stiffness_dense())
    MD = np.linalg.solve(Md, Dd) if has_D else None
    if a.jac == "sparse":
        eye = sp.identity(n, format="csc")
        J = sp.bmat([[None, eye], [sp.csc_matrix(-MK), sp.csc_matrix(-MD) if has_D else None]],
                    format="csc")
    else:
        J = np.zeros((2 * n, 2 * n))
        J[:n, n:] = np.eye(n)
        J[n:, :n] = -MK
        if has_D:
            J[n:, n:] = -MD
    Solver = BDF if a.method == "BDF" else Radau

    n_out = int(np.floor(a.t_end / a.dt_out * (1 + 1e-12)))
    t_rows = np.arange(n_out + 1) * a.dt_out
    if t_rows[-1] < a.t_end * (1 - 1e-12):
        t_rows = np.append(t_rows, a.t_end)
    tips = np.full(t_rows.shape, np.nan)
    tips[0] = 0.0
    x = np.zeros(2 * n)
    steps = nfev = njev = nlu = 0
    t_reached = 0.0
    over = False
    for (ta, tb, u) in ((0.0, min(dur, a.t_end), amp), (min(dur, a.t_end), a.t_end, 0.0)):
        if tb <= ta or over:
            continue
        s = Solver(make_fun(u), ta, x, tb, rtol=a.rtol, atol=atol, jac=J)
        while s.status == "running":
            msg = s.step()
            if s.status == "failed":
                print(json.dumps({"ok": 0, "error": str(msg), "t_reached": s.t}))
                return 1
            steps += 1
            sel = (t_rows > s.t_old) & (t_rows <= s.t + 1e-14)
            if np.any(sel):
                tips[sel] = c_tip @ s.dense_output()(t_rows[sel])[:n]
            t_reached = s.t
            if time.perf_counter() - t0 > a.budget:
                over = True
                break
        nfev += s.nfev
        njev += s.njev
        nlu += s.nlu
        x = s.y
    wall = time.perf_counter() - t0
    done = ~np.isnan(tips)
    if a.out:
        with open(a.out, "w") as f:
            f.write("t_s,tip_m\n")
            for t, w in zip(t_rows[done], tips[done]):
                f.write("%.17g,%.17g\n" % (t, w))
    print(json.dumps({"kind": "sim", "peer": "scipy-" + a.method, "n": n, "nonlinear": int(a.nonlinear), "wall_s": wall, "cpu_s": time.process_time() - c0,
                      "steps": steps, "nfev": nfev, "njev": njev, "nlu": nlu,
                      "t_reached": t_reached, "finished": int(not over),
                      "peak_tip": float(np.max(np.abs(tips[done]))), "ok": 1}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
