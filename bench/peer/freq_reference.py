#!/usr/bin/python3
"""Extended-precision reference for the frequency response (mpmath), the judge of the FRF peers.

    freq_reference.py MODEL.mat FREQS.txt [--index I,J,...] [--input tau] [--output tip]
                      [--dps D] [--check K] [--out CSV]

G(jw) = Cq (Kq - w^2 Mq + jw Dq)^-1 Bq at the frequencies FREQS.txt[I] (Hz, one per line;
every one without --index), w = 2 pi f in D digits (default 50) from the double-precision
matrices exactly as stored: the exact answer of the problem every method is given. For the
reduced FEM, Kq = KM - KC' KE^-1 KC is never formed; the augmented system
    [KM - w^2 Mq + jw Dq, KC'; KC, KE] [q; e] = [BM; BE]
has the same q. The solve is a sparse Gaussian elimination on rows stored as dicts: the
coordinates other than the hub angle (which couples to every node through Mq) in reverse
Cuthill-McKee order, the hub last, partial pivoting among the non-hub rows, so the fill stays
in band + arrow. Real arithmetic when Dq = 0 (the model is then undamped and G is real).
--check K repeats the K first frequencies at D + 25 digits and reports the largest relative
change (the reference's own accuracy). Prints one JSON line; --out writes f_Hz,re,im.
"""
import argparse
import json
import sys
import time

import mpmath
import numpy as np
import scipy.io
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

sys.dont_write_bytecode = True


def _name(cell):
    return str(np.asarray(cell).ravel()[0])


def load(path, inp, out):
    """Returns (K, M, D or None, b, c, hub): the (augmented) matrices as scipy COO in double,
    the load and output vectors, and the index of the hub angle."""
    d = scipy.io.loadmat(path)
    inputs = [_name(x) for x in d["input_names"].ravel()]
    outputs = [_name(x) for x in d["output_names"].ravel()]
    j, k = inputs.index(inp), outputs.index(out)
    M = sp.csr_matrix(d["Mq"])
    n = M.shape[0]
    D = d.get("Dq")
    if D is not None:
        D = sp.csr_matrix(D)
        if D.nnz == 0 or not np.any(D.data):
            D = None
    c = np.asarray(d["Cq"], dtype=float)[k, :]
    if "KM" in d:  # reduced FEM: augmented form, the electrical coordinates appended
        KM, KC, KE = sp.csr_matrix(d["KM"]), sp.csr_matrix(d["KC"]), sp.csr_matrix(d["KE"])
        na = KE.shape[0]
        K = sp.bmat([[KM, KC.T], [KC, KE]], format="coo")
        M = sp.bmat([[M, None], [None, sp.csr_matrix((na, na))]], format="coo")
        if D is not None:
            D = sp.bmat([[D, None], [None, sp.csr_matrix((na, na))]], format="coo")
        b = np.concatenate((np.asarray(d["BM"], dtype=float)[:, j], np.asarray(d["BE"], dtype=float)[:, j]))
        c = np.concatenate((c, np.zeros(na)))
    else:
        K = sp.coo_matrix(d["Kq"])
        M = M.tocoo()
        b = np.asarray(d["Bq"], dtype=float)[:, j]
        D = D.tocoo() if D is not None else None
    return K, M, D, b, c, 0


def ordering(K, M, D, hub):
    """New position of every coordinate: RCM on the graph without the hub, the hub last."""
    n = K.shape[0]
    pat = (abs(K) + abs(M) + (abs(D) if D is not None else 0)).tocsr()
    keep = np.array([i for i in range(n) if i != hub])
    sub = pat[keep][:, keep]
    sub = sub + sub.T
    rcm = reverse_cuthill_mckee(sp.csr_matrix(sub), symmetric_mode=True)
    order = list(keep[rcm]) + [hub]
    pos = np.empty(n, dtype=int)
    pos[order] = np.arange(n)
    return pos


class Problem:
    def __init__(self, path, inp, out):
        K, M, D, b, c, hub = load(path, inp, out)
        self.n = K.shape[0]
        pos = ordering(K, M, D, hub)
        self.pos = pos
        self.hub = self.n - 1
        # entries in the new order, double values kept exactly (converted to mpf per precision)
        ent = {}
        for name, A in (("K", K), ("M", M), ("D", D)):
            if A is None:
                continue
            A = A.tocoo()
            for r, s, v in zip(A.row, A.col, A.data):
                if v != 0.0:
                    ent.setdefault((int(pos[r]), int(pos[s])), {})[name] = float(v)
        self.ent = ent
        self.b = {int(pos[i]): float(v) for i, v in enumerate(b) if v != 0.0}
        self.c = {int(pos[i]): float(v) for i, v in enumerate(c) if v != 0.0}
        self.damped = D is not None
        rows = {}
        for (r, s) in ent:
            rows.setdefault(r, []).append(s)
        self.bandwidth = max(abs(r - s) for (r, s) in ent if r != self.hub and s != self.hub)

    def solve(self, f_hz, dps):
        """G at f_hz (a double, taken exactly) with dps digits; returns an mpmath number."""
        mp = mpmath.mp
        mp.dps = dps
        mpf = mpmath.mpf
        w = 2 * mp.pi * mpf(f_hz)
        w2 = w * w
        jw = mpmath.mpc(0, w) if self.damped else None
        n, hub = self.n, self.hub
        rows = [dict() for _ in range(n)]
        colrows = [set() for _ in range(n)]
        for (r, s), e in self.ent.items():
            v = mpf(e.get("K", 0.0)) - w2 * mpf(e.get("M", 0.0))
            if jw is not None and "D" in e:
                v = v + jw * mpf(e["D"])
            if v != 0:
                rows[r][s] = v
                colrows[s].add(r)
        rhs = [mpf(0)] * n
        for i, v in self.b.items():
            rhs[i] = mpf(v)
        done = [False] * n
        piv = [0] * n  # piv[k]: the row eliminated at step k
        for k in range(n):
            cand = [r for r in colrows[k] if not done[r]]
            best, bv = -1, -1
            for r in cand:
                if r == hub and k < n - 1:
                    continue
                a = abs(rows[r][k])
                if a > bv:
                    best, bv = r, a
            if best < 0 or bv == 0:  # only the hub row has this column (or a zero pivot)
                best = hub if hub in cand else -1
                if best < 0 or rows[best][k] == 0:
                    raise ZeroDivisionError("singular at step %d (f = %g Hz)" % (k, f_hz))
            p = best
            done[p] = True
            piv[k] = p
            prow = rows[p]
            pk = prow[k]
            others = [(j, v) for j, v in prow.items() if j != k]
            for r in cand:
                if r == p:
                    continue
                row = rows[r]
                fac = row.pop(k) / pk
                for j, v in others:
                    if j in row:
                        row[j] -= fac * v
                    else:
                        row[j] = -fac * v
                        colrows[j].add(r)
                if rhs[p] != 0:
                    rhs[r] -= fac * rhs[p]
        x = [mpf(0)] * n
        for k in range(n - 1, -1, -1):
            p = piv[k]
            row = rows[p]
            s = rhs[p]
            for j, v in row.items():
                if j != k:
                    s -= v * x[j]
            x[k] = s / row[k]
        return mpmath.fsum(mpf(v) * x[i] for i, v in self.c.items())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mat")
    ap.add_argument("freqs")
    ap.add_argument("--index", default="", help="comma-separated 0-based lines of FREQS.txt")
    ap.add_argument("--input", default="tau")
    ap.add_argument("--output", default="tip")
    ap.add_argument("--dps", type=int, default=50)
    ap.add_argument("--check", type=int, default=0)
    ap.add_argument("--out")
    a = ap.parse_args()
    f = np.loadtxt(a.freqs, ndmin=1)
    idx = [int(x) for x in a.index.split(",") if x.strip()] if a.index else list(range(len(f)))
    t0 = time.perf_counter()
    pb = Problem(a.mat, a.input, a.output)
    t_setup = time.perf_counter() - t0
    g = {}
    t1 = time.perf_counter()
    for i in idx:
        g[i] = pb.solve(float(f[i]), a.dps)
    t_solve = time.perf_counter() - t1
    check = 0.0
    for i in idx[:a.check]:
        hi = pb.solve(float(f[i]), a.dps + 25)
        mpmath.mp.dps = a.dps + 25
        if hi != 0:
            check = max(check, float(abs(hi - g[i]) / abs(hi)))
    if a.out:
        with open(a.out, "w") as fo:
            fo.write("f_Hz,re,im\n")
            for i in sorted(g):
                z = mpmath.mpc(g[i])
                fo.write("%.17g,%.17g,%.17g\n" % (f[i], float(z.real), float(z.imag)))
    print(json.dumps({"kind": "freq", "peer": "mpmath-reference", "unknowns": pb.n, "bandwidth": pb.bandwidth,
                      "damped": int(pb.damped), "dps": a.dps, "points": len(idx), "setup_s": t_setup,
                      "wall_s": t_solve, "per_freq_s": t_solve / max(len(idx), 1), "checked": min(a.check, len(idx)),
                      "check_rel_change": check, "ok": 1}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
