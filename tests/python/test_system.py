"""System against the program's JSON of the same case, bit for bit (the same library calls):
modes, bode, export (names, units, M D K B C and A B C D), eig, the PDE; and the products
against the dense matrices."""
import importlib.util
import json

import numpy as np
import pytest

HAVE_SCIPY = importlib.util.find_spec("scipy") is not None

from conftest import cli_json

CASES = [("amm", ["--model", "amm", "--modes", "6"], dict(model="amm", modes=6)),
         ("fem", ["--model", "fem", "--elements", "8"], dict(model="fem", elements=8)),
         ("fem-full", ["--model", "fem-full", "--elements", "4"], dict(model="fem-full", elements=4)),
         ("fem-damped", ["--model", "fem", "--elements", "6", "--damping-beta", "1e-4",
                         "--damping-zeta", "0.02", "--damping-modes", "3"],
          dict(model="fem", elements=6, damping=dict(beta=1e-4, zeta=0.02, n_modes=3)))]


@pytest.fixture(params=CASES, ids=[c[0] for c in CASES])
def case(request, pl):
    name, args, kw = request.param
    return args, pl.build(pl.Params.default(), **kw)


def test_names_and_units_equal_export(case, cli, tmp_path):
    args, s = case
    doc = cli_json("export", *args, "--format", "json", "-o", "-")
    assert s.dof_names == doc["dof_names"] and s.dof_units == doc["dof_units"]
    assert s.input_names == doc["input_names"] and s.input_units == doc["input_units"]
    assert s.output_names == doc["output_names"] and s.output_units == doc["output_units"]
    assert s.state_names == doc["state_names"]
    assert s.ndof == len(doc["dof_names"]) and s.size == doc["size"] and s.kind == doc["model"]


def test_modes_equal_the_program(case, cli):
    args, s = case
    doc = cli_json("modes", *args[:4], "--count", str(s.ndof), "--json")
    m = s.modes(s.ndof)
    ref = doc["frequencies"]
    assert m.freq_hz[0] == 0.0 and m.kind[0] == "rigid"
    assert list(m.freq_hz) == [f["freq_hz"] for f in ref]
    assert list(m.omega_rad_s) == [f["omega_rad_s"] for f in ref]
    assert m.kind == [f["kind"] for f in ref]


def test_mode_shapes_are_mass_normalized_eigenvectors(case):
    args, s = case
    m = s.modes(4, shapes=True)
    M, D, K, B, C = s.matrices()
    X = m.shapes
    assert X.shape == (s.ndof, 4)
    assert np.allclose(X.T @ M @ X, np.eye(4), atol=1e-9)
    for j in range(1, 4):
        r = K @ X[:, j] - m.omega_rad_s[j] ** 2 * (M @ X[:, j])
        assert np.linalg.norm(r) <= 1e-7 * np.linalg.norm(K @ X[:, j])


@pytest.mark.parametrize("inp,out", [("torque", "tip"), ("patch:2", "strain"), ("tipforce", "theta")])
def test_freqresp_equals_bode(case, cli, inp, out):
    args, s = case
    doc = cli_json("bode", *args, "--input", inp, "--output", out, "--fmin", "0.5", "--fmax",
                   "2000", "--points", "60", "--json")
    f = np.array([p["f_Hz"] for p in doc["points"]])
    G, sing = s.freqresp(f, inp, out, return_singular=True)
    assert list(sing) == [p["singular"] for p in doc["points"]]
    ok = ~sing
    assert list(G.real[ok]) == [p["re"] for p, k in zip(doc["points"], ok) if k]
    assert list(G.imag[ok]) == [p["im"] for p, k in zip(doc["points"], ok) if k]


def test_freqresp_of_one_frequency(case):
    args, s = case
    g = s.freqresp(3.0, "tau", "tip")
    assert np.ndim(g) == 0 and g == s.freqresp([3.0], "tau", "tip")[0]
    assert s.freqresp(3.0, ["tau"], ["tip", "theta"]).shape == (2, 1)


def test_freqresp_mimo_is_the_pairs(case):
    args, s = case
    f = np.logspace(-1, 3, 17)
    G = s.freqresp(f, ["tau", "V1", "F_tip"], ["theta", "tip"])
    assert G.shape == (17, 2, 3)
    for a, o in enumerate(["theta", "tip"]):
        for b, i in enumerate(["tau", "V1", "F_tip"]):
            assert np.array_equal(G[:, a, b], s.freqresp(f, i, o))


@pytest.mark.parametrize("inp", ["tau", pytest.param("V2", id="V2")])
def test_freqresp_against_the_second_order_form(case, inp):
    """An independent route: C (K + j w D - w^2 M)^-1 B by a dense solve of the matrices
    (the reduced FEM's voltage path included: D = beta K_red acts on the rates only)."""
    args, s = case
    M, D, K, B, C = s.matrices()
    f = np.array([0.7, 3.0, 25.0, 400.0])
    G = s.freqresp(f, [inp], ["theta", "tip", "strain"])[:, :, 0]
    j = s.input_index(inp)
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        ref = C @ np.linalg.solve(K + 1j * w * D - w * w * M, B[:, j])
        assert np.allclose(G[i], ref[:3], rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def _dense(doc, name):
    m = doc["matrices"][name]
    if m["storage"] == "dense":
        return np.array(m["data"], dtype=float).reshape(m["rows"], m["cols"])
    raise AssertionError("unexpected storage %s" % m["storage"])


def test_state_space_equals_export(case, cli):
    args, s = case
    doc = cli_json("export", *args, "--format", "json", "-o", "-")
    ss = s.state_space()
    for name, mat in zip("ABCD", ss):
        assert np.array_equal(mat, _dense(doc, name)), name
    if HAVE_SCIPY:
        sc = ss.to_scipy()
        assert np.array_equal(sc.A, ss.A) and np.array_equal(sc.D, ss.D)


def test_matrices_against_export_and_state_space(case, cli, tmp_path):
    args, s = case
    M, D, K, B, C = s.matrices()
    ss = s.state_space()
    n = s.ndof
    assert np.array_equal(ss.C[:, :n], C)
    Minv = np.linalg.inv(M)
    assert np.allclose(ss.A[n:, :n], -Minv @ K, rtol=1e-8, atol=1e-8 * np.abs(Minv @ K).max())
    assert np.allclose(ss.B[n:], Minv @ B, rtol=1e-8, atol=1e-8 * np.abs(Minv @ B).max())
    if not HAVE_SCIPY:
        return
    sp = s.matrices(sparse=True)
    for name, dense in (("Mq", M), ("Bq", B), ("Cq", C)):
        v = sp[name]
        v = v.toarray() if hasattr(v, "toarray") else v
        assert np.allclose(v, dense, rtol=1e-14, atol=1e-14 * np.abs(dense).max()), name


def test_products_equal_the_matrices(case):
    args, s = case
    rng = np.random.default_rng(7)
    x = rng.standard_normal(s.ndof)
    M, D, K, B, C = s.matrices()
    assert np.allclose(s.mass_apply(x), M @ x, rtol=1e-12, atol=1e-12 * np.abs(M).max())
    assert np.allclose(s.stiffness_apply(x), K @ x, rtol=1e-10, atol=1e-10 * np.abs(K).max())
    assert np.allclose(s.outputs(x), C @ x, rtol=1e-13, atol=1e-14)
    ek, ep = s.energy(np.zeros(s.ndof), x)
    assert ek == pytest.approx(0.5 * x @ M @ x, rel=1e-10) and ep == 0.0


def test_deflection_at_the_tip_is_the_output(pl):
    s = pl.build(model="fem", elements=8)
    q = s.static_deflection({"F_tip": 0.01})
    w, curv = s.deflection(q, [0.0, 0.5, 1.0])
    assert w[0] == 0.0 and w[2] == pytest.approx(s.outputs(q)[1], rel=1e-12)
    # cantilever under a tip force: w(L) = F L^3 / (3 EI*)
    d = s.params.derived()
    assert w[2] == pytest.approx(0.01 / (3 * d.EI_eff), rel=1e-3)


def test_stiffness_eigenvalues_equal_eig(pl, cli):
    doc = cli_json("eig", "--elements", "3", "--h12", "1e9", "--json")
    c = doc["cases"][0]
    full = pl.build(model="fem-full", elements=3).stiffness_eigenvalues()
    red = pl.build(model="fem", elements=3).stiffness_eigenvalues()
    assert list(full) == c["full"]["eigenvalues"]
    assert list(red) == c["reduced"]["eigenvalues"]


def test_pde_equals_the_program(pl, cli):
    doc = cli_json("modes", "--model", "pde", "--count", "5", "--json")
    w = pl.pde_frequencies(pl.Params.default(), 5)
    assert list(w) == [f["omega_rad_s"] for f in doc["frequencies"]]
    doc = cli_json("bode", "--model", "pde", "--input", "torque", "--output", "tip", "--fmin", "1",
                   "--fmax", "100", "--points", "30", "--json")
    f = np.array([p["f_Hz"] for p in doc["points"]])
    G = pl.pde_freqresp(pl.Params.default(), f, 0, 1)
    assert list(G.real) == [p["re"] for p in doc["points"]]
    assert list(G.imag) == [p["im"] for p in doc["points"]]


def test_the_amm_converges_to_the_pde(pl):
    w = pl.pde_frequencies(pl.Params.default(), 4)
    m = pl.build(model="amm", modes=12).modes(4)
    assert np.allclose(m.omega_rad_s[1:], w[1:], rtol=2e-3)


def test_stiffening_and_spin_equal_the_program(pl, cli, tmp_path):
    p = pl.Params.default().set("hub.radius", 0.05)
    s = pl.build(p, model="fem", elements=6, stiffening=True, spin_rate=3.0)
    assert s.stiffening and s.spin_rate == 3.0 and s.params.hub_radius == 0.05
    doc = cli_json("modes", "--model", "fem", "--elements", "6", "--set", "hub.radius=0.05",
                   "--stiffening", "--spin-rate", "3", "--count", "5", "--json")
    assert list(s.modes(5).freq_hz) == [f["freq_hz"] for f in doc["frequencies"]]
    rest = pl.build(p, model="fem", elements=6).modes(3).freq_hz
    assert s.modes(3).freq_hz[1] > rest[1]  # the stiffened spinning link is stiffer
    ini = tmp_path / "m.ini"
    ini.write_text("[model]\nstiffening = on\n")
    assert pl.model_section(ini) == {"stiffening": True}
    with pytest.raises(pl.InvalidInput, match="stiffening = yes"):
        ini.write_text("[model]\nstiffening = yes\n")
        pl.model_section(ini)


def test_estimate_and_export(pl, tmp_path):
    assert pl.estimate_memory(model="fem", elements=1000) > 0
    s = pl.build(model="amm", modes=3)
    s.export(tmp_path / "m.json")
    import json
    doc = json.loads((tmp_path / "m.json").read_text())
    assert doc["dof_names"] == s.dof_names


def test_close_and_context(pl):
    with pl.build(model="amm", modes=2) as s:
        assert s.ndof == 3
    with pytest.raises(ValueError, match="after close"):
        s.modes(2)


def test_poles(pl):
    s = pl.build(model="amm", modes=4)
    if not hasattr(s, "poles"):
        pytest.skip("library without pl_poles")
    p = s.poles(5)
    w = s.modes(5).omega_rad_s
    assert np.array_equal(p.real, np.zeros(len(p)))
    assert np.array_equal(np.sort(p.imag[p.imag > 0]), np.sort(w[w > 0]))
    d = pl.build(model="amm", modes=4, damping=dict(zeta=0.05, n_modes=4))
    eig = np.linalg.eigvals(d.state_space().A)
    pd = d.poles(5)
    for z in pd[np.abs(pd) > 1]:
        assert np.min(np.abs(eig - z)) <= 1e-8 * abs(z)


def test_damping_kinds_round_trip_and_poles(pl):
    """alpha, a zeta list and the loss factor through build(damping=): the options read back,
    the poles (modal formula) are eigenvalues of the state space, the rigid pair is 0, -alpha."""
    d = pl.build(model="amm", modes=5, damping=dict(alpha=2.0, zeta=[0.01, 0.03], loss_factor=0.1))
    assert d.damping["alpha"] == 2.0 and d.damping["zeta"] == [0.01, 0.03]
    assert d.damping["loss_factor"] == 0.1
    eig = np.linalg.eigvals(d.state_space().A)
    pd = d.poles(4)
    for z in pd:
        assert np.min(np.abs(eig - z)) <= 1e-8 * max(abs(z), 1.0)
    assert np.min(np.abs(pd + 2.0)) <= 1e-12
    with pytest.raises(pl.InvalidInput, match="with a list of 2 ratios"):
        pl.build(model="amm", modes=5, damping=dict(zeta=[0.01, 0.03], n_modes=3))


def test_reduced_export_records_its_kind(pl, tmp_path):
    """export(modal=, sample_time=): the discrete modal A is expm of the continuous one."""
    from scipy import linalg as scipy_linalg
    s = pl.build(model="amm", modes=6, damping=dict(beta=1e-4))
    c, d = str(tmp_path / "c.json"), str(tmp_path / "d.json")
    s.export(c, modal=2)
    s.export(d, modal=2, sample_time=0.01)
    jc, jd = json.load(open(c)), json.load(open(d))
    assert (jc["kind"], jd["kind"], jd["sample_time"], jd["modal_order"]) == ("continuous", "discrete", 0.01, 2)
    Ac, Ad = _dense(jc, "A"), _dense(jd, "A")
    assert Ac.shape == (6, 6)
    assert np.allclose(Ad, scipy_linalg.expm(Ac * 0.01), rtol=1e-12, atol=1e-14)
