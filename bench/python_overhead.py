#!/usr/bin/python3
"""The cost of a controller written in Python (bench/run, section 5): the paper's robot, reduced
FEM with 10 elements, nonlinear, 2 s, torque pulse 0.1 N m for 0.1 s plus a hub PD (KP 2 N m/rad,
KD 0.5 N m s/rad, reference 0.5 rad) sampled at 1 kHz and held (zero-order hold): once as a Python
callable controller(t, q, qdot, y), once as the library's C `pd:` controller at the same sample
time. Same integration work on both sides (the integrator restarts at every sample either way), so
the ratio of the times is the Python overhead: CPU times of the process (time.process_time, one
thread), which a shared machine disturbs less than wall times (both reported). Prints one JSON
line.

    bench/python_overhead.py SOURCE_DIR BUILD_DIR [REPEAT]
"""
import json
import os
import sys
import time

src, build = sys.argv[1], sys.argv[2]
repeat = int(sys.argv[3]) if len(sys.argv) > 3 else 3
os.environ.setdefault("PIEZOLINK_LIB", os.path.join(build, "libpiezolink.so"))
sys.path.insert(0, os.path.join(src, "python"))
import numpy as np  # noqa: E402
import piezolink as pl  # noqa: E402

KP, KD, REF, T = 2.0, 0.5, 0.5, 1e-3
s = pl.build(pl.Params.default(), model="fem", elements=10)
inputs = {"tau": "pulse:0.1,0.1"}


def python_pd(t, q, qdot, y):
    return {"tau": KP * (REF - q[0]) - KD * qdot[0]}


def best(controller):
    """(fastest CPU time, fastest wall time, result) over the repeats."""
    cpu, wall, r = [], [], None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        r = s.simulate(t_end=2.0, inputs=inputs, controller=controller, sample_time=T)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return min(cpu), min(wall), r


t_c, w_c, r_c = best("pd:%g,%g,%g" % (KP, KD, REF))
t_py, w_py, r_py = best(python_pd)
diff = float(np.max(np.abs(r_py["tip"] - r_c["tip"])) / np.max(np.abs(r_c["tip"])))
print(json.dumps({"c_s": t_c, "python_s": t_py, "c_wall_s": w_c, "python_wall_s": w_py,
                  "ratio": t_py / t_c, "steps_c": r_c.stats["steps"],
                  "steps_python": r_py.stats["steps"], "samples": int(round(2.0 / T)) + 1,
                  "tip_difference": diff, "repeat": repeat}))
