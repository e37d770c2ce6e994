#!/usr/bin/python3
"""Peer baseline: frequency response by a dense complex solve per frequency (numpy/LAPACK).

    freq_scipy.py MODEL.mat FREQS.txt [--form first|second] [--input tau] [--output tip]
                  [--budget SECONDS] [--out CSV]

first (default): G(jw) = C (jw I - A)^-1 B with the exported first-order A, B, C (built from
Mq, Dq, Kq, Bq when the export left the dense A out), one numpy.linalg.solve per frequency:
what python-control's StateSpace frequency response does without slycot.
second: (Kq + jw Dq - w^2 Mq) X = Bq, G = Cq X, dense, half the order.
splu: the sparse second-order system factored by scipy.sparse.linalg.splu (SuperLU) at every
frequency: Kq + jw Dq - w^2 Mq for the full FEM and the AMM, and for the reduced FEM the
augmented [[KM + jw Dq - w^2 Mq, KC'], [KC, KE]] as exported (never the dense Schur complement):
the strongest peer a user writes in ten lines.
Frequencies (Hz, one per line) are taken in a spread order (every k-th first) until the wall
time passes --budget; the time per frequency then extrapolates to the whole list (reported as
est_total_s). Prints one JSON line; --out writes f_Hz,re,im of the frequencies computed.
"""
import argparse
import json
import sys
import time

import numpy as np

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
from plmodel import Model  # noqa: E402


def spread_order(n):
    """0, n-1, then bisection order, so that any prefix covers the range."""
    order, seen = [], set()
    step = 1
    while step < n:
        step *= 2
    while step >= 1:
        for i in range(0, n, step):
            if i not in seen:
                seen.add(i)
                order.append(i)
        step //= 2
    if n - 1 not in seen:
        order.insert(1, n - 1)
    elif n > 1:
        order.remove(n - 1)
        order.insert(1, n - 1)
    return order


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mat")
    ap.add_argument("freqs")
    ap.add_argument("--form", default="first", choices=["first", "second", "splu"])
    ap.add_argument("--input", default="tau")
    ap.add_argument("--output", default="tip")
    ap.add_argument("--budget", type=float, default=float("inf"))
    ap.add_argument("--out")
    a = ap.parse_args()
    f = np.loadtxt(a.freqs, ndmin=1)
    m = Model(a.mat)
    j, k = m.inputs.index(a.input), m.outputs.index(a.output)
    n = m.n

    t0 = time.perf_counter()
    c0 = time.process_time()
    if a.form == "first":
        if m.A is not None:
            import scipy.io
            d = scipy.io.loadmat(a.mat, variable_names=["A", "B", "C"])
            A, b, c = d["A"], d["B"][:, j], d["C"][k, :]
        else:  # x = [q; q'], as the export writes it
            Md = m.mass_dense()
            X = np.linalg.solve(Md, np.column_stack((m.stiffness_dense(), m.damping_dense(),
                                                     m.B[:, j])))
            A = np.zeros((2 * n, 2 * n))
            A[:n, n:] = np.eye(n)
            A[n:, :n] = -X[:, :n]
            A[n:, n:] = -X[:, n:2 * n]
            b = np.concatenate((np.zeros(n), X[:, 2 * n]))
            c = np.concatenate((m.C[k, :], np.zeros(n)))
        I = np.eye(A.shape[0])
        def solve(w):
            return c @ np.linalg.solve(1j * w * I - A, b)
    elif a.form == "splu":
        import scipy.sparse as sp
        import scipy.sparse.linalg as spla
        Ms = sp.csc_matrix(m.M)
        Ds = None if m.D is None else sp.csc_matrix(m.D)
        b, c = m.B[:, j], m.C[k, :]
        if m.reduced:
            ne = m.KE.shape[0]
            Z = sp.csc_matrix((ne, ne))
            def op(w):
                top = m.KM - w * w * Ms + (1j * w * Ds if Ds is not None else 0)
                return sp.bmat([[top, m.KC.T], [m.KC, m.KE + 0j * Z]], format="csc")
            rhs = np.concatenate((b, np.zeros(ne))).astype(complex)
        else:
            def op(w):
                return sp.csc_matrix(m.K - w * w * Ms + (1j * w * Ds if Ds is not None else 0))
            rhs = b.astype(complex)
        def solve(w):
            x = spla.splu(sp.csc_matrix(op(w), dtype=complex)).solve(rhs)
            return c @ x[:n]
    else:
        Md, Kd, Dd = m.mass_dense(), m.stiffness_dense(), m.damping_dense()
        b, c = m.B[:, j], m.C[k, :]
        def solve(w):
            return c @ np.linalg.solve(Kd + 1j * w * Dd - w * w * Md, b)
    t_setup = time.perf_counter() - t0

    g = np.full(len(f), np.nan + 0j)
    done = 0
    t1 = time.perf_counter()
    c1 = time.process_time()
    for i in spread_order(len(f)):
        g[i] = solve(2 * np.pi * f[i])
        done += 1
        if time.perf_counter() - t0 > a.budget:
            break
    t_loop = time.perf_counter() - t1
    per = t_loop / done
    cpu_per = (time.process_time() - c1) / done
    if a.out:
        with open(a.out, "w") as fo:
            fo.write("f_Hz,re,im\n")
            for fi, gi in zip(f, g):
                if not np.isnan(gi.real):
                    fo.write("%.17g,%.17g,%.17g\n" % (fi, gi.real, gi.imag))
    print(json.dumps({"kind": "freq", "peer": ("scipy-splu" if a.form == "splu" else "numpy-dense-" + a.form), "n": n,
                      "peer_form": a.form, "states": 2 * n if a.form == "first" else n, "points": len(f),
                      "computed": done, "setup_s": t_setup, "wall_s": t_setup + t_loop,
                      "per_freq_s": per, "cpu_per_freq_s": cpu_per, "cpu_s": time.process_time() - c0, "est_total_s": t_setup + per * len(f),
                      "finished": int(done == len(f)), "ok": 1}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
