"""A built model (pl_system): names and units, modes, frequency responses, poles, the linearized
matrices and state space, and the products of the paper's coordinates. Immutable once built, so
one System may be used from several threads at once."""
import collections
import ctypes
import os
import tempfile
import weakref

import numpy as np

from . import _lib
from .errors import InvalidInput, check
from .params import Params

_KIND_NAMES = {v: k for k, v in _lib.MODEL_KINDS.items()}
MAX_DENSE_STATES = 2000  # PL_EXPORT_MAX_DENSE, the limit of export's dense A
# CLI-style names of the inputs and outputs, besides the system's own ("tau", "V1", "F_tip")
_INPUT_ALIASES = {"torque": "tau", "tipforce": "F_tip"}

Matrices = collections.namedtuple("Matrices", "M D K B C")
Matrices.__doc__ = """The linearized second-order matrices at rest in the paper's coordinates q:
M q'' + D q' + K q = B u, y = C q (M, D, K: ndof x ndof; B: ndof x ninputs; C: noutputs x ndof)."""


def _err():
    return _lib.Error()


def _ptr(a):
    return None if a is None else a.ctypes.data


class Modes:
    """Natural frequencies of the linearized system at rest (pl_modes), the rigid rotation
    first: freq_hz (Hz), omega_rad_s (rad/s; negative: a divergence rate, 1/s), kind ("rigid",
    "elastic", "electrical", "divergent" per mode), is_electrical (bool array) and shapes
    (ndof x count, M0-normalized columns; None unless asked for)."""

    def __init__(self, omega, freq, electrical, shapes):
        self.omega_rad_s = omega
        self.freq_hz = freq
        self.is_electrical = electrical
        self.shapes = shapes
        self.kind = ["divergent" if w < 0 else "rigid" if j == 0 and w == 0.0 else
                     "electrical" if e else "elastic"
                     for j, (w, e) in enumerate(zip(omega, electrical))]

    def __len__(self):
        return len(self.freq_hz)

    def __repr__(self):
        return "Modes(freq_hz=%r)" % (self.freq_hz,)


class StateSpace:
    """The first-order state space of the linearized model at rest, x = [q; q'] (2 ndof
    states): x' = A x + B u, y = C x + D u, with the names of states, inputs and outputs."""

    def __init__(self, A, B, C, D, state_names, input_names, output_names):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.state_names, self.input_names, self.output_names = state_names, input_names, output_names

    def __iter__(self):
        return iter((self.A, self.B, self.C, self.D))

    def to_scipy(self):
        """scipy.signal.StateSpace(A, B, C, D) (needs python3-scipy)."""
        import scipy.signal
        return scipy.signal.StateSpace(self.A, self.B, self.C, self.D)


class System:
    """A model built by piezolink.build(): the common second-order system
    M(q) q'' + g(q, q') + D q' + K q = B u, y = C q in the paper's coordinates q."""

    def __init__(self, handle):
        self._h = handle
        self._finalizer = weakref.finalize(self, _lib.lib.pl_system_free, handle)
        L = _lib.lib
        self.kind = _KIND_NAMES[L.pl_system_kind(handle)]
        self.size = L.pl_system_size(handle)
        self.ndof = L.pl_system_ndof(handle)
        self.ninputs = L.pl_system_ninputs(handle)
        self.noutputs = L.pl_system_noutputs(handle)
        buf = ctypes.create_string_buffer(_lib.PL_NAME_LEN)
        self.dof_names = [L.pl_system_dof_name(handle, i, buf).decode() for i in range(self.ndof)]
        self.dof_units = [L.pl_system_dof_unit(handle, i).decode() for i in range(self.ndof)]
        self.dof_is_electrical = [bool(L.pl_system_dof_is_electrical(handle, i))
                                  for i in range(self.ndof)]
        self.input_names = [L.pl_system_input_name(handle, j).decode() for j in range(self.ninputs)]
        self.input_units = [L.pl_system_input_unit(handle, j).decode() for j in range(self.ninputs)]
        self.output_names = [L.pl_system_output_name(handle, k).decode()
                             for k in range(self.noutputs)]
        self.output_units = [L.pl_system_output_unit(handle, k).decode()
                             for k in range(self.noutputs)]
        self.state_names = self.dof_names + [n + "_dot" for n in self.dof_names]
        self.units = {}
        for names, units in ((self.dof_names, self.dof_units), (self.input_names, self.input_units),
                             (self.output_names, self.output_units)):
            self.units.update(zip(names, units))
        self.tipforce_index = L.pl_system_input_tipforce(handle)

    # ---- lifetime -----------------------------------------------------------------------

    @property
    def handle(self):
        """The pl_system pointer (an int) for ctypes calls of your own."""
        if self._h is None:
            raise ValueError("piezolink.System: used after close()")
        return self._h

    def close(self):
        """Frees the C system now (otherwise when the object is collected)."""
        self._finalizer()
        self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        unit = "modes" if self.kind == "amm" else "elements"
        return "<piezolink.System %s, %d %s, %d coordinates>" % (self.kind, self.size, unit, self.ndof)

    # ---- names --------------------------------------------------------------------------

    @property
    def params(self):
        """A copy of the parameters the system was built from."""
        return Params(_lib.lib.pl_system_params(self.handle).contents)

    @property
    def damping(self):
        """The damping build option: dict(alpha=1/s, beta=s, zeta=ratio or a list of ratios,
        n_modes=count, loss_factor=eta)."""
        d = _lib.lib.pl_system_options(self.handle).contents.damping
        zeta = [d.zeta_list[i] for i in range(d.n_zeta_list)] if d.n_zeta_list else d.zeta
        return {"alpha": d.alpha, "beta": d.beta, "zeta": zeta, "n_modes": d.n_modes,
                "loss_factor": d.loss_factor}

    @property
    def stiffening(self):
        """True when built with the geometric stiffening of the rotating link."""
        return bool(_lib.lib.pl_system_options(self.handle).contents.stiffening)

    @property
    def spin_rate(self):
        """The steady spin (rad/s) the system is linearized about (0: at rest)."""
        return _lib.lib.pl_system_options(self.handle).contents.spin_rate

    def input_index(self, name):
        """Index of an input: its name ("tau", "V1", ..., "F_tip"; also "torque", "tipforce",
        "patch:K") or an int."""
        return self._index(name, self.input_names, "input")

    def output_index(self, name):
        """Index of an output: its name ("theta", "tip", "strain", "charge1"; "charge:K") or an
        int."""
        return self._index(name, self.output_names, "output")

    def _index(self, name, names, what):
        if isinstance(name, (int, np.integer)):
            if 0 <= name < len(names):
                return int(name)
            raise InvalidInput("%s = %d: out of range (allowed: 0 to %d)" % (what, name, len(names) - 1))
        key = _INPUT_ALIASES.get(name, name) if what == "input" else name
        if isinstance(key, str) and ":" in key:
            head, _, k = key.partition(":")
            key = {"patch": "V", "charge": "charge"}.get(head, head) + k
        if key in names:
            return names.index(key)
        raise InvalidInput("%s = %s: unknown (allowed: %s)" % (what, name, ", ".join(names)))

    # ---- modes, responses, poles --------------------------------------------------------

    def modes(self, count=None, shapes=False):
        """The first `count` natural frequencies (default: every coordinate) of the linearized
        system at rest, the rigid rotation of the free hub first (0 Hz), as `piezolink modes`;
        with shapes=True also the M0-normalized mode shapes."""
        count = self.ndof if count is None else int(count)
        r = _lib.ModeResult()
        e = _err()
        check(_lib.lib.pl_modes(self.handle, count, 1 if shapes else 0, ctypes.byref(r),
                                ctypes.byref(e)), e)
        try:
            n = r.count
            omega = np.ctypeslib.as_array(r.omega_rad_s, (n,)).copy()
            freq = np.ctypeslib.as_array(r.freq_hz, (n,)).copy()
            elec = np.ctypeslib.as_array(r.is_electrical, (n,)).astype(bool)
            sh = None
            if shapes and r.shapes:
                sh = np.ctypeslib.as_array(r.shapes, (n, self.ndof)).T.copy()
        finally:
            _lib.lib.pl_mode_result_free(ctypes.byref(r))
        return Modes(omega, freq, elec, sh)

    def stiffness_eigenvalues(self):
        """Every eigenvalue of the stiffness K, ascending (dense; Tables 2 and 3 of the paper)."""
        vals = _lib.c_double_p()
        n = ctypes.c_int()
        e = _err()
        check(_lib.lib.pl_stiffness_eigenvalues(self.handle, ctypes.byref(vals), ctypes.byref(n),
                                                ctypes.byref(e)), e)
        try:
            return np.ctypeslib.as_array(vals, (n.value,)).copy()
        finally:
            _lib.lib.pl_free(vals)

    def freqresp(self, f_hz, inputs="tau", outputs="tip", return_singular=False):
        """G(j 2 pi f) of the linearized system at rest at the frequencies f_hz (Hz), as
        `piezolink bode`. One input and one output (names or indices): a complex array of
        len(f_hz). Lists of inputs and outputs: shape (len(f_hz), len(outputs), len(inputs)),
        G[i] the transfer matrix at f_hz[i]. An exact undamped resonance is NaN (with
        return_singular=True the boolean mask of those points is returned too)."""
        f = np.ascontiguousarray(np.atleast_1d(np.asarray(f_hz, dtype=float)))
        siso = not isinstance(inputs, (list, tuple)) and not isinstance(outputs, (list, tuple))
        ins = [self.input_index(i) for i in (inputs if isinstance(inputs, (list, tuple)) else [inputs])]
        outs = [self.output_index(k) for k in (outputs if isinstance(outputs, (list, tuple)) else [outputs])]
        n, ni, no = len(f), len(ins), len(outs)
        G = np.empty((n, no, ni), dtype=complex)
        sing = np.zeros(n, dtype=bool)
        e = _err()
        if _lib.HAVE_FREQRESP_MIMO and not siso:
            re = np.empty(n * no * ni)
            im = np.empty(n * no * ni)
            s = np.zeros(n, dtype=np.intc)
            ia = np.array(ins, dtype=np.intc)
            oa = np.array(outs, dtype=np.intc)
            check(_lib.lib.pl_freqresp_mimo(self.handle, _ptr(ia), ni, _ptr(oa), no, _ptr(f), n,
                                            _ptr(re), _ptr(im), _ptr(s), ctypes.byref(e)), e)
            G = (re + 1j * im).reshape(n, no, ni)
            sing = s.astype(bool)
        else:
            re = np.empty(n)
            im = np.empty(n)
            s = np.zeros(n, dtype=np.intc)
            for a, k in enumerate(outs):
                for b, j in enumerate(ins):
                    check(_lib.lib.pl_freqresp(self.handle, j, k, _ptr(f), n, _ptr(re), _ptr(im),
                                               _ptr(s), ctypes.byref(e)), e)
                    G[:, a, b] = re + 1j * im
                    sing |= s.astype(bool)
        if siso:
            G = G[:, 0, 0]
        if np.ndim(f_hz) == 0:  # one frequency: one value (or matrix)
            G, sing = G[0], sing[0]
        return (G, sing) if return_singular else G

    if _lib.HAVE_POLES:
        def poles(self, count=None, method="auto"):
            """Poles of the linearized system at rest (rad/s), mode by mode (pl_poles): a
            complex array, the rigid double pole at 0 first; method "auto" (modal formula when
            the damping is classical) or "dense"."""
            from ._poles import poles
            return poles(self, count, method)

    # ---- matrices -----------------------------------------------------------------------

    def matrices(self, sparse=False, max_n=4000):
        """The linearized second-order matrices at rest. Dense (default): Matrices(M, D, K, B, C)
        as numpy arrays (refused above max_n coordinates). sparse=True (needs scipy): the
        second-order matrices of `piezolink export --second-order`, any size, as a dict: "Mq",
        "Dq", "Kq" (scipy.sparse where the model's are banded, the reduced FEM's condensed Kq
        dense; the reduced FEM also "KM", "KC", "KE"), "Bq", "Cq"."""
        if sparse:
            return self._sparse_matrices()
        n, nu, ny = self.ndof, self.ninputs, self.noutputs
        M, D, K = (np.zeros((n, n), order="F") for _ in range(3))
        B = np.zeros((n, nu), order="F")
        C = np.zeros((ny, n), order="F")
        e = _err()
        check(_lib.lib.pl_system_dense(self.handle, int(max_n), _ptr(M), _ptr(D), _ptr(K), _ptr(B),
                                       _ptr(C), ctypes.byref(e)), e)
        return Matrices(M, D, K, B, C)

    def _sparse_matrices(self):
        import scipy.io
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "model.mat")
            self.export(path, format="mat", second_order_only=True)
            m = scipy.io.loadmat(path)
        keys = ("Mq", "Dq", "Kq", "KM", "KC", "KE", "BM", "BE", "Bq", "Cq", "Umodal", "cmodal")
        return {k: m[k] for k in keys if k in m}

    def state_space(self, max_states=None):
        """StateSpace (A, B, C, D numpy arrays) of the linearized model at rest, x = [q; q']
        (refused above max_states states, default 2000 as export's limit)."""
        ns = 2 * self.ndof
        limit = MAX_DENSE_STATES if max_states is None else int(max_states)
        A = np.zeros((ns, ns), order="F")
        B = np.zeros((ns, self.ninputs), order="F")
        C = np.zeros((self.noutputs, ns), order="F")
        D = np.zeros((self.noutputs, self.ninputs), order="F")
        e = _err()
        check(_lib.lib.pl_system_state_space(self.handle, limit, _ptr(A), _ptr(B), _ptr(C), _ptr(D),
                                             ctypes.byref(e)), e)
        return StateSpace(A, B, C, D, list(self.state_names), list(self.input_names),
                          list(self.output_names))

    def export(self, path, format=None, second_order_only=False, max_dense_states=0, modal=0,
               sample_time=0.0):
        """Writes the linearized model as `piezolink export` does: format "mat", "json" or
        "csv" (default: from the extension of path; a folder for csv); modal=N: the modal state
        space of the rigid and first N elastic modes with the static correction; sample_time=T:
        its zero-order-hold discretization (docs/frequency.md, "Reduced exports")."""
        if format is None:
            ext = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
            format = ext if ext in _lib.EXPORT_FORMATS else "csv"
        if format not in _lib.EXPORT_FORMATS:
            raise InvalidInput("format = %s: unknown (allowed: mat, json, csv)" % format)
        o = _lib.ExportOptions()
        _lib.lib.pl_export_options_default(ctypes.byref(o))
        o.format = _lib.EXPORT_FORMATS[format]
        o.max_dense_states = int(max_dense_states)
        o.second_order_only = 1 if second_order_only else 0
        o.modal_order = int(modal)
        o.sample_time = float(sample_time)
        e = _err()
        check(_lib.lib.pl_export(self.handle, ctypes.byref(o), os.fsencode(path), ctypes.byref(e)), e)

    # ---- products of a configuration ----------------------------------------------------

    def _vec(self, x, n, what):
        a = np.ascontiguousarray(np.asarray(x, dtype=float).reshape(-1))
        if a.size != n:
            raise InvalidInput("%s: %d values (allowed: %d)" % (what, a.size, n))
        return a

    def outputs(self, q):
        """y = C q (noutputs values) of a configuration q (ndof values)."""
        q = self._vec(q, self.ndof, "q")
        y = np.empty(self.noutputs)
        _lib.lib.pl_system_outputs(self.handle, _ptr(q), _ptr(y))
        return y

    def mass_apply(self, x):
        """M0 x (the mass matrix at rest times x), O(ndof)."""
        return self._apply(_lib.lib.pl_system_mass_apply, x)

    def stiffness_apply(self, x):
        """K x (condensed for the reduced FEM), O(ndof)."""
        return self._apply(_lib.lib.pl_system_stiffness_apply, x)

    def _apply(self, f, x):
        x = self._vec(x, self.ndof, "x")
        out = np.empty(self.ndof)
        e = _err()
        check(f(self.handle, _ptr(x), _ptr(out), ctypes.byref(e)), e)
        return out

    def deflection(self, q, x):
        """Deflection w(x) (m) and curvature w''(x) (1/m) of the configuration q at the
        positions x (m, in [0, L]); arrays shaped like x."""
        q = self._vec(q, self.ndof, "q")
        xs = np.asarray(x, dtype=float)
        w = np.empty(xs.shape)
        c = np.empty(xs.shape)
        wv, cv = ctypes.c_double(), ctypes.c_double()
        e = _err()
        for i, xi in np.ndenumerate(xs):
            check(_lib.lib.pl_system_deflection(self.handle, _ptr(q), float(xi), ctypes.byref(wv),
                                                ctypes.byref(cv), ctypes.byref(e)), e)
            w[i], c[i] = wv.value, cv.value
        return (float(w), float(c)) if xs.ndim == 0 else (w, c)

    def energy(self, q, qdot, u=None):
        """(kinetic, potential) energy of the state (q, q'), J."""
        q = self._vec(q, self.ndof, "q")
        qd = self._vec(qdot, self.ndof, "qdot")
        uu = None if u is None else self._vec(u, self.ninputs, "u")
        ek, ep = ctypes.c_double(), ctypes.c_double()
        e = _err()
        check(_lib.lib.pl_system_energy(self.handle, _ptr(q), _ptr(qd), _ptr(uu), ctypes.byref(ek),
                                        ctypes.byref(ep), ctypes.byref(e)), e)
        return ek.value, ep.value

    def static_deflection(self, u):
        """The static configuration q under constant inputs u (ninputs values, or a dict
        {input name: value}) with the hub pinned at theta = 0 (an initial shape)."""
        uu = self.input_vector(u)
        q = np.empty(self.ndof)
        e = _err()
        check(_lib.lib.pl_sim_static_deflection(self.handle, _ptr(uu), _ptr(q), ctypes.byref(e)), e)
        return q

    def input_vector(self, u):
        """ninputs values from an array or a dict {input name: value} (others 0)."""
        if isinstance(u, dict):
            v = np.zeros(self.ninputs)
            for k, val in u.items():
                v[self.input_index(k)] = float(val)
            return v
        return self._vec(u, self.ninputs, "u")

    def state_vector(self, x, what="q"):
        """ndof values from an array or a dict {coordinate name: value} (others 0)."""
        if isinstance(x, dict):
            v = np.zeros(self.ndof)
            for k, val in x.items():
                if k not in self.dof_names:
                    raise InvalidInput("%s: coordinate %s unknown (allowed: %s)"
                                       % (what, k, ", ".join(self.dof_names)))
                v[self.dof_names.index(k)] = float(val)
            return v
        return self._vec(x, self.ndof, what)

    # ---- time simulation ----------------------------------------------------------------

    def simulate(self, t_end=2.0, **kwargs):
        """Integrates the nonlinear (or, linear=True, linearized) equations from t = 0 to t_end:
        see piezolink.simulate."""
        from .simulate import simulate
        return simulate(self, t_end, **kwargs)

    def stepper(self, **kwargs):
        """A Stepper on this system, for a loop of your own (sim.advance(t), sim.q, sim.y):
        see piezolink.Stepper (needs the library's stepping API)."""
        from .stepper import Stepper
        return Stepper(self, **kwargs)


def _model_options(model, elements, modes, size, magnetic, damping, stiffening, spin_rate):
    if model not in _lib.MODEL_KINDS or model == "pde":
        raise InvalidInput("model = %s: unknown (allowed: amm, fem, fem-full; the exact PDE "
                           "through piezolink.pde_frequencies and pde_freqresp)" % (model,))
    o = _lib.ModelOptions()
    _lib.lib.pl_model_options_default(ctypes.byref(o))
    o.kind = _lib.MODEL_KINDS[model]
    if size is None:
        size = modes if model == "amm" else elements
    if size is None:
        size = 10 if model == "amm" else 16  # the CLI's defaults
    if model == "amm" and elements is not None:
        raise InvalidInput("elements = %r: not for model amm (use modes=N)" % (elements,))
    if model != "amm" and modes is not None:
        raise InvalidInput("modes = %r: not for model %s (use elements=N)" % (modes, model))
    o.size = int(size)
    if magnetic not in _lib.MAGNETIC:
        raise InvalidInput("magnetic = %s: unknown (allowed: element, root)" % (magnetic,))
    o.magnetic = _lib.MAGNETIC[magnetic]
    if damping:
        unknown = set(damping) - {"alpha", "beta", "zeta", "n_modes", "loss_factor"}
        if unknown:
            raise InvalidInput("damping: key %s unknown (allowed: alpha, beta, zeta, n_modes, "
                               "loss_factor)" % sorted(unknown)[0])
        o.damping.alpha = float(damping.get("alpha", 0.0))
        o.damping.beta = float(damping.get("beta", 0.0))
        zeta = damping.get("zeta", 0.0)
        if isinstance(zeta, (list, tuple)):
            if len(zeta) > _lib.DAMPING_MAX_LIST:
                raise InvalidInput("damping zeta: %d ratios (allowed: up to %d)"
                                   % (len(zeta), _lib.DAMPING_MAX_LIST))
            o.damping.n_zeta_list = len(zeta)
            for i, z in enumerate(zeta):
                o.damping.zeta_list[i] = float(z)
        else:
            o.damping.zeta = float(zeta)
        o.damping.n_modes = int(damping.get("n_modes", 0))
        o.damping.loss_factor = float(damping.get("loss_factor", 0.0))
    o.stiffening = 1 if stiffening else 0
    o.spin_rate = float(spin_rate)
    return o


def build(params=None, model="fem", elements=None, modes=None, size=None, magnetic="element",
          damping=None, stiffening=False, spin_rate=0.0):
    """Builds a model of the robot (pl_system_build): model "amm" (assumed modes, `modes`,
    default 10), "fem" (reduced FEM, `elements`, default 16) or "fem-full" (the electrical
    coordinates kept; magnetic "element" or "root"); damping dict(alpha=1/s, beta=s,
    zeta=ratio or a list of ratios (one per mode), n_modes=count, loss_factor=eta) (D = alpha M
    + beta K plus modal damping on the first n_modes elastic modes, docs/models.md "Damping");
    stiffening: the geometric (centrifugal) stiffening of the rotating link; spin_rate (rad/s):
    the model linearized about that steady spin instead of at rest. params: a Params (default
    Table 1)."""
    p = Params.default() if params is None else params
    o = _model_options(model, elements, modes, size, magnetic, damping, stiffening, spin_rate)
    h = ctypes.c_void_p()
    e = _err()
    check(_lib.lib.pl_system_build(ctypes.byref(p._p), ctypes.byref(o), ctypes.byref(h),
                                   ctypes.byref(e)), e)
    return System(h.value)


def estimate_memory(params=None, model="fem", elements=None, modes=None, size=None,
                    magnetic="element", damping=None, stiffening=False, spin_rate=0.0):
    """Bytes a build would take (pl_system_estimate), after the same checks; builds nothing."""
    p = Params.default() if params is None else params
    o = _model_options(model, elements, modes, size, magnetic, damping, stiffening, spin_rate)
    b = ctypes.c_double()
    e = _err()
    check(_lib.lib.pl_system_estimate(ctypes.byref(p._p), ctypes.byref(o), ctypes.byref(b),
                                      ctypes.byref(e)), e)
    return b.value


def model_section(path):
    """The build options a parameter file's [model] section sets (pl_config_load_model):
    dict(stiffening=bool), the defaults for keys it does not give; for build(**...)."""
    o = _lib.ModelOptions()
    _lib.lib.pl_model_options_default(ctypes.byref(o))
    e = _err()
    check(_lib.lib.pl_config_load_model(os.fsencode(path), ctypes.byref(o), ctypes.byref(e)), e)
    return {"stiffening": bool(o.stiffening)}


def pde_frequencies(params=None, count=5):
    """The first `count` natural frequencies of the exact linearized PDE, rad/s, the rigid mode
    (0) first (pl_pde_frequencies; negative: divergence rates)."""
    p = Params.default() if params is None else params
    w = np.empty(int(count))
    e = _err()
    check(_lib.lib.pl_pde_frequencies(ctypes.byref(p._p), int(count), _ptr(w), ctypes.byref(e)), e)
    return w


def pde_freqresp(params, f_hz, input=0, output=1, with_mu=False, return_singular=False):
    """Exact transfer function of the PDE linearized at rest at f_hz (Hz, > 0): input 0 torque,
    1..p patch voltage, p + 1 tip force; output 0 theta, 1 tip, 2 strain (pl_pde_freqresp).
    A complex array; NaN at an exact undamped resonance."""
    p = Params.default() if params is None else params
    f = np.ascontiguousarray(np.atleast_1d(np.asarray(f_hz, dtype=float)))
    n = len(f)
    re, im = np.empty(n), np.empty(n)
    s = np.zeros(n, dtype=np.intc)
    e = _err()
    check(_lib.lib.pl_pde_freqresp(ctypes.byref(p._p), int(input), int(output), 1 if with_mu else 0,
                                   _ptr(f), n, _ptr(re), _ptr(im), _ptr(s), ctypes.byref(e)), e)
    G = re + 1j * im
    return (G, s.astype(bool)) if return_singular else G
