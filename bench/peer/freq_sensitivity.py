#!/usr/bin/python3
"""How far the data alone determine G: the extended-precision reference (freq_reference.py)
recomputed after every stored matrix entry is multiplied by (1 + u), u uniform in
[-1.1e-16, 1.1e-16] (half an ulp: what rounding the same model differently does), symmetry and
zeros kept.

    freq_sensitivity.py MODEL.mat FREQS.txt [--seeds S] [--at F1,F2,...]

Prints, per frequency (the grid points nearest F1, F2, ...), the largest relative change of G
over S perturbed copies. A one-off measurement for docs/performance.md, not run by make bench.
"""
import argparse
import os
import random
import sys

import numpy as np

sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import freq_reference as fr  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mat")
    ap.add_argument("freqs")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--at", default="0.4372,3.4,18.08,100")
    a = ap.parse_args()
    pb = fr.Problem(a.mat, "tau", "tip")
    f = np.loadtxt(a.freqs, ndmin=1)
    targets = [float(f[np.argmin(abs(f - float(x)))]) for x in a.at.split(",")]
    base = {x: pb.solve(x, 40) for x in targets}
    orig = {k: dict(v) for k, v in pb.ent.items()}
    worst = {x: 0.0 for x in targets}
    for seed in range(a.seeds):
        rnd = random.Random(seed)
        for (r, s), v in orig.items():
            if r <= s:
                for name, val in v.items():
                    p = val * (1.0 + 2.2e-16 * (rnd.random() - 0.5))
                    pb.ent[(r, s)][name] = p
                    if (s, r) in pb.ent:
                        pb.ent[(s, r)][name] = p
        for x in targets:
            g = pb.solve(x, 40)
            worst[x] = max(worst[x], float(abs(g - base[x]) / abs(base[x])))
    for x in targets:
        print("%.6g Hz: largest relative change of G %.2g over %d perturbed copies" % (x, worst[x], a.seeds))
    return 0


if __name__ == "__main__":
    sys.exit(main())
