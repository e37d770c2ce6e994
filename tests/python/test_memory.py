"""No leak through the bindings: 10000 systems built and freed (and failed builds, mode
results, simulations, signals, controllers) leave the process size where it was after a
warm-up. A leak of 400 bytes per iteration would add 4 MB."""
import gc

import numpy as np


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def grows(step, warm, count):
    for i in range(warm):
        step(i)
    gc.collect()
    before = rss_bytes()
    for i in range(count):
        step(i)
    gc.collect()
    return rss_bytes() - before


def test_ten_thousand_systems(pl):
    p = pl.Params.default()

    def step(i):
        s = pl.build(p, model="amm", modes=2 + i % 4) if i % 2 else pl.build(p, model="fem", elements=2 + i % 5)
        assert s.ndof > 2
        s.close() if i % 4 == 1 else None  # explicit close and collection by the finalizer

    assert grows(step, 500, 10000) < 4 << 20


def test_failures_and_results(pl):
    p = pl.Params.default()
    s = pl.build(p, model="amm", modes=4)

    def step(i):
        try:
            pl.build(p, model="amm", modes=1000)
        except pl.InvalidInput:
            pass
        try:
            p.set("beam.nope", 1)
        except pl.InvalidInput:
            pass
        m = s.modes(3, shapes=True)
        assert m.shapes.shape == (5, 3)
        s.stiffness_eigenvalues()
        s.freqresp(np.array([1.0, 10.0]), ["tau", "V1"], ["tip"])
        pl.Signal("sine:1,2")
        pl.Controller.parse(s, "pd:1,0.1,0")

    assert grows(step, 200, 2000) < 4 << 20


def test_simulations(pl):
    s = pl.build(model="amm", modes=3)

    def step(i):
        r = s.simulate(0.01, inputs={"tau": "pulse:0.1,0.1"},
                       controller=(lambda t, q, qd, y: {"V1": -qd[0]}) if i % 2 else None)
        assert len(r) == 11
        try:
            s.simulate(0.01, inputs={"tau": "bad"})
        except pl.InvalidInput:
            pass

    assert grows(step, 100, 1500) < 4 << 20
