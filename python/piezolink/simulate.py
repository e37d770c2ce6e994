"""Time simulation (pl_simulate): options, input signals, Python controllers and the Result with
named columns. A Python callable never lets an exception cross into C: the ctypes trampolines
catch it (KeyboardInterrupt included), stop the run and it is raised again, with its traceback,
once pl_simulate has returned."""
import contextlib
import ctypes
import math
import signal
import sys
import threading

import numpy as np

from . import _lib
from .errors import InvalidInput, from_status
from .signal import Signal

_memmove = ctypes.memmove
_string_at = ctypes.string_at
_frombuffer = np.frombuffer


class StopFlag:
    """A flag that stops a running simulation when set (pl_sim_options.stop), from any thread:
    flag = StopFlag(); simulate(..., stop=flag); elsewhere flag.set(). The run then raises
    piezolink.Interrupted, its rows so far in the exception's .result."""

    def __init__(self):
        self._v = ctypes.c_int(0)

    def set(self):
        self._v.value = 1

    def clear(self):
        self._v.value = 0

    def is_set(self):
        return self._v.value != 0


@contextlib.contextmanager
def sigint_stops(flag, own):
    """Ctrl-C during a run sets the run's stop flag (pl_sim_options.stop) instead of raising
    inside a ctypes callback, where a KeyboardInterrupt could arrive before the callback's own
    handler; the run then stops cleanly and the caller raises KeyboardInterrupt once it has
    returned (yields a list, non-empty after a Ctrl-C; an own flag, the package's rather than
    the caller's, is cleared). Only in the main thread, and only while SIGINT has Python's
    default handler."""
    hit = []
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield hit
        return

    def handler(signum, frame):
        hit.append(signum)
        flag.set()

    old = signal.signal(signal.SIGINT, handler)
    try:
        yield hit
    finally:
        signal.signal(signal.SIGINT, old)
        if hit and own:
            flag.clear()


class Result:
    """The rows of a run: r["t"] and every named column as a numpy array, the blocks r.q, r.qdot
    (rows x ndof), r.y (rows x noutputs), r.u (rows x ninputs, signals plus controller),
    r.field (rows x field_points, w(x) at r.x_field), r.energy, r.tip_rate, r.controller_states,
    and r.stats (the integrator's counts and the extrema of the tip, pl_sim_stats).

    Columns: "t" (s); the outputs ("theta" rad, "tip" m, "strain", "charge1"...); "omega"
    (theta', rad/s), "tip_rate" (m/s), "energy" (J); the inputs ("tau" N m, "V1".. V, "F_tip" N);
    every coordinate q ("v3", "q2", ...) and its rate ("v3_dot"); "w_x0.250" (m) for the field
    points; the controller states by name."""

    def __init__(self, system, data, layout, stats, x_field, ctrl_names=()):
        self.system = system
        n, no, nu, nf, nc = layout
        self.t = data[:, 0]
        o = 1
        self.q = data[:, o:o + n]
        o += n
        self.qdot = data[:, o:o + n]
        o += n
        self.y = data[:, o:o + no]
        o += no
        self.u = data[:, o:o + nu]
        o += nu
        self.energy = data[:, o]
        self.tip_rate = data[:, o + 1]
        o += 2
        self.field = data[:, o:o + nf]
        o += nf
        self.controller_states = data[:, o:o + nc]
        self.controller_state_names = list(ctrl_names)
        self.x_field = x_field
        self.stats = stats
        self.data = data
        cols = {"t": self.t}
        for i, name in enumerate(system.dof_names):
            cols[name] = self.q[:, i]
            cols[name + "_dot"] = self.qdot[:, i]
        for k, name in enumerate(system.output_names):
            cols[name] = self.y[:, k]
        cols["omega"] = self.qdot[:, 0]
        cols["tip_rate"] = self.tip_rate
        cols["energy"] = self.energy
        for j, name in enumerate(system.input_names):
            cols[name] = self.u[:, j]
        for k, x in enumerate(x_field):
            cols["w_x%.3f" % x] = self.field[:, k]
        for k, name in enumerate(ctrl_names):
            cols[name] = self.controller_states[:, k]
        first = ["t", "theta", "omega", "tip", "tip_rate", "strain", "energy"] + list(system.input_names)
        self.columns = first + [c for c in cols if c not in first]
        self._cols = cols

    def __getitem__(self, name):
        try:
            return self._cols[name]
        except KeyError:
            raise KeyError("%s: no such column (allowed: %s)" % (name, ", ".join(self.columns))) from None

    def __contains__(self, name):
        return name in self._cols

    def __len__(self):
        return len(self.t)

    def keys(self):
        return list(self.columns)

    def __repr__(self):
        return "<piezolink.Result %d rows, t = %g..%g s>" % (
            len(self), self.t[0] if len(self) else 0.0, self.t[-1] if len(self) else 0.0)

    def to_pandas(self):
        """A pandas.DataFrame of every column (needs pandas, which piezolink does not require)."""
        import pandas
        return pandas.DataFrame({c: self._cols[c] for c in self.columns})

    def to_csv(self, path):
        """Writes the columns of `piezolink simulate`'s CSV (t_s,theta_rad,...,F_tip_N[,w_x]
        [,controller states]),
        numbers as %.15g like the program."""
        s = self.system
        head = ["t_s", "theta_rad", "omega_rad_s", "tip_m", "tip_rate_m_s", "root_strain", "energy_J"]
        head += ["%s_%s" % (n, "Nm" if u == "N m" else u) for n, u in zip(s.input_names, s.input_units)]
        head += ["w_x%.3f_m" % x for x in self.x_field]
        head += self.controller_state_names
        cols = [self.t, self["theta"], self["omega"], self["tip"], self.tip_rate, self["strain"],
                self.energy] + [self.u[:, j] for j in range(s.ninputs)] + \
            [self.field[:, k] for k in range(self.field.shape[1])] + \
            [self.controller_states[:, k] for k in range(self.controller_states.shape[1])]
        with open(path, "w") as f:
            f.write(",".join(head) + "\n")
            for row in zip(*cols):
                f.write(",".join("%.15g" % v for v in row) + "\n")


class _Rows:
    """The sink: copies each row into a growing float array (t, q, qdot, y, u, energy,
    tip_rate, field, controller states)."""

    def __init__(self, n, no, nu, nf, nc, capacity):
        self.layout = (n, no, nu, nf, nc)
        self.width = 1 + 2 * n + no + nu + 2 + nf + nc
        self.off = np.cumsum([1, n, n, no, nu, 2, nf]) * 8
        self.nbytes = (n * 8, n * 8, no * 8, nu * 8, nf * 8)
        self.buf = np.empty((max(capacity, 2), self.width))
        self.k = 0
        self.exc = None

    def _grow(self):
        new = np.empty((2 * len(self.buf), self.width))
        new[:self.k] = self.buf[:self.k]
        self.buf = new

    def add(self, t, q, qdot, y, u, energy, tip_rate, field, xc=None):
        """One row from addresses (q, qdot, y, u, field) of the library's arrays."""
        if self.k == len(self.buf):
            self._grow()
        base = self.buf.ctypes.data + self.k * self.width * 8
        off, nb = self.off, self.nbytes
        row = self.buf[self.k]
        row[0] = t
        _memmove(base + int(off[0]), q, nb[0])
        _memmove(base + int(off[1]), qdot, nb[1])
        _memmove(base + int(off[2]), y, nb[2])
        _memmove(base + int(off[3]), u, nb[3])
        i = int(off[4]) // 8
        row[i] = energy
        row[i + 1] = tip_rate
        if nb[4]:
            _memmove(base + int(off[5]), field, nb[4])
        if xc is not None and len(xc):
            row[self.width - len(xc):] = xc
        self.k += 1

    def sink(self, rowp, user):
        try:
            r = rowp[0]
            self.add(r.t, r.q, r.qdot, r.y, r.u, r.energy, r.tip_rate, r.field)
            nc = self.layout[4]
            if nc and r.n_xc == nc:  # the controller states, at the end of the row
                _memmove(self.buf.ctypes.data + (self.k * self.width - nc) * 8, r.xc, nc * 8)
            return 0
        except BaseException:
            self.exc = sys.exc_info()[1]
            return 1

    def data(self):
        return self.buf[:self.k].copy()


class _Control:
    """The continuous controller inside the right-hand side (pl_control_fn): a Python
    controller(t, q, qdot, y) -> u and Python input signals u_j(t), called at every evaluation
    of the equations (slow: a Python call per evaluation)."""

    def __init__(self, system, controller, callables):
        self.n, self.no, self.nu = system.ndof, system.noutputs, system.ninputs
        self.system = system
        self.controller = controller
        self.callables = callables  # [(index, f)]
        self.exc = None
        self.names = {name: j for j, name in enumerate(system.input_names)}

    def __call__(self, t, q, qdot, y, u, user):
        try:
            U = (ctypes.c_double * self.nu).from_address(u)
            if self.controller is not None:
                n8 = self.n * 8
                out = self.controller(t, _frombuffer(_string_at(q, n8)),
                                      _frombuffer(_string_at(qdot, n8)),
                                      _frombuffer(_string_at(y, self.no * 8)))
                _write_inputs(self, U, out)
            for j, f in self.callables:
                U[j] += float(f(t))
            return 0
        except BaseException:
            self.exc = sys.exc_info()[1]
            return 1


def _write_inputs(c, U, out):
    """Adds a controller's output (a dict {input name: value} or ninputs values) into U."""
    if isinstance(out, dict):
        for k, v in out.items():
            j = c.names.get(k)
            if j is None:
                j = c.system.input_index(k)
            U[j] += float(v)
        return
    a = np.asarray(out, dtype=float).reshape(-1)
    if a.size != c.nu:
        raise InvalidInput("controller: returned %d values (allowed: %d, one per input %s, or a "
                           "dict {input name: value})" % (a.size, c.nu, ", ".join(c.system.input_names)))
    for j in range(c.nu):
        U[j] += a[j]


def _signals(system, inputs):
    """Signals (one per input, None for 0) and the Python callables [(index, f)]."""
    sigs = [None] * system.ninputs
    callables = []
    if inputs is None:
        return sigs, callables
    if not isinstance(inputs, dict):
        raise InvalidInput("inputs = %r: not a dict (allowed: {input name: signal spec, number, "
                           "(t, values), Signal or callable u(t)})" % (inputs,))
    for name, spec in inputs.items():
        j = system.input_index(name)
        if isinstance(spec, Signal):
            sigs[j] = spec
        elif callable(spec):
            callables.append((j, spec))
        else:
            sigs[j] = Signal(spec)
    return sigs, callables


def _options(system, t_end, dt_out, rtol, atol, rate_scale, method, max_order, linear,
             field_points, max_tip, max_steps, rho_inf=None):
    o = _lib.SimOptions()
    _lib.lib.pl_sim_options_default(ctypes.byref(o))
    o.t_end = float(t_end)
    if dt_out is not None:
        o.dt_out = float(dt_out)
    if rtol is not None:
        o.rtol = float(rtol)
    if atol is not None:
        o.atol = float(atol)
    if rate_scale is not None:
        o.rate_scale = float(rate_scale)
    if method not in _lib.METHODS:
        raise InvalidInput("method = %s: unknown (allowed: esdirk, bdf, adams, exact, genalpha)" % (method,))
    o.method = _lib.METHODS[method]
    if rho_inf is not None:
        if method != "genalpha":
            raise InvalidInput("rho_inf = %r: applies to method genalpha only" % (rho_inf,))
        o.rho_inf = float(rho_inf)  # the library checks 0 <= rho_inf <= 1
    o.max_order = int(max_order)
    o.linear = 1 if linear else 0
    o.field_points = int(field_points)
    o.max_tip = float(max_tip)
    o.max_steps = int(max_steps)
    if not (o.t_end > 0 and math.isfinite(o.t_end)):
        raise InvalidInput("t_end = %r: out of range (allowed: > 0 s, finite)" % (t_end,))
    if not (o.dt_out > 0 and math.isfinite(o.dt_out)):
        raise InvalidInput("dt_out = %r: out of range (allowed: > 0 s, finite)" % (dt_out,))
    if o.field_points < 0:
        raise InvalidInput("field_points = %d: out of range (allowed: >= 0)" % o.field_points)
    return o


def _stats(st):
    d = {n: getattr(st, n) for n in _lib.STATS_FIELDS_LONG}
    d.update({n: getattr(st, n) for n in _lib.STATS_FIELDS_DOUBLE})
    return d


def _x_field(system, nf):
    L = system.params.length
    return np.array([L * k / (nf - 1) if nf > 1 else L for k in range(nf)])


def _raise_failure(status, err, pending, result):
    """After a failed run: the Python exception a callback raised, or the library's."""
    if pending is not None:
        try:
            pending.piezolink_result = result
        except AttributeError:
            pass
        raise pending
    ex = from_status(status, err)
    ex.result = result
    raise ex


def _limits(system, u, what):
    if u is None:
        return None
    if isinstance(u, dict):
        v = np.full(system.ninputs, -math.inf if what == "u_min" else math.inf)
        for k, x in u.items():
            v[system.input_index(k)] = float(x)
        return v
    return system._vec(u, system.ninputs, what)


_NEEDS = ("%s needs the library's stepping API (pl_sim_create, the pl_sim_options fields ctrl, "
          "sample_time, delay, u_min, u_max), which %s lacks; a Python controller runs without "
          "sample_time, inside the right-hand side")


def closed_loop(system, o, inputs, controller, sample_time, delay, u_min, u_max, reference, q0,
                qdot0, stop):
    """Fills the options o with the signals, the controllers, the initial state and the stop
    flag. controller: a Python callable, a Controller, a spec string, or a tuple of a library
    controller and a callable. Returns (what must stay alive while o is used, the trampoline
    holding a callback's exception)."""
    from .controller import Controller
    keep = []
    sigs, callables = _signals(system, inputs)
    arr = (ctypes.c_void_p * system.ninputs)(*[None if g is None else g.handle for g in sigs])
    keep += [sigs, arr]
    o.inputs = ctypes.cast(arr, ctypes.c_void_p)
    parts = list(controller) if isinstance(controller, (tuple, list)) else [controller]
    lib_ctrl = [c for c in parts if isinstance(c, (str, Controller))]
    py_ctrl = [c for c in parts if c is not None and not isinstance(c, (str, Controller))]
    if len(lib_ctrl) > 1 or len(py_ctrl) > 1:
        raise InvalidInput("controller: at most one library controller and one Python callable")
    for c in py_ctrl:
        if not callable(c):
            raise InvalidInput("controller = %r: not callable (allowed: controller(t, q, qdot, y) "
                               "-> u, a piezolink.Controller or a spec string)" % (c,))
    sampled = sample_time is not None and float(sample_time) != 0.0
    extras = lib_ctrl or sampled or delay or u_min is not None or u_max is not None \
        or reference is not None
    if extras and not _lib.HAVE_STEPPING:
        what = "a library controller" if lib_ctrl else "sample_time, delay, u_min, u_max, reference"
        raise InvalidInput(_NEEDS % (what, _lib.path))
    ctl = None
    if py_ctrl or callables:
        if sampled and callables:
            raise InvalidInput("inputs: a Python callable u(t) with sample_time (allowed: signal "
                               "specs, (t, values) or numbers; or put it in the controller)")
        ctl = _Control(system, py_ctrl[0] if py_ctrl else None, callables)
        o.controller = _lib.CONTROL_FN(ctl)
        keep.append(o.controller)
    if _lib.HAVE_STEPPING:
        if lib_ctrl:
            c = lib_ctrl[0]
            if isinstance(c, str):
                c = Controller.parse(system, c)
            if reference is not None:
                c.set_reference(reference)
            o.ctrl = c.handle
            keep.append(c)
        elif reference is not None:
            raise InvalidInput("reference = %r: needs a library controller (controller=\"pd:...\" "
                               "or a piezolink.Controller)" % (reference,))
        if sampled:
            o.sample_time = float(sample_time)
            if not (o.sample_time > 0 and math.isfinite(o.sample_time)):
                raise InvalidInput("sample_time = %r: out of range (allowed: > 0 s)" % (sample_time,))
        o.delay = int(delay)
        for name, u in (("u_min", u_min), ("u_max", u_max)):
            v = _limits(system, u, name)
            if v is not None:
                setattr(o, name, v.ctypes.data_as(_lib.c_double_p))
                keep.append(v)
    if q0 is not None:
        q = system.state_vector(q0, "q0")
        o.q0 = q.ctypes.data_as(_lib.c_double_p)
        keep.append(q)
    if qdot0 is not None:
        qd = system.state_vector(qdot0, "qdot0")
        o.qdot0 = qd.ctypes.data_as(_lib.c_double_p)
        keep.append(qd)
    if stop is not None:
        o.stop = ctypes.pointer(stop._v)
        keep.append(stop)
    return keep, ctl


def simulate(system, t_end=2.0, inputs=None, controller=None, sample_time=None, dt_out=None,
             linear=False, rtol=None, atol=None, rate_scale=None, method="esdirk", max_order=0,
             q0=None, qdot0=None, field_points=0, max_tip=0.0, max_steps=0, stop=None,
             delay=0, u_min=None, u_max=None, reference=None, rho_inf=None):
    """Integrates the equations of `system` from t = 0 to t_end (s); rows every dt_out
    (default 1 ms) and at t_end, returned as a Result.

    inputs: {input name: signal}, a signal being a spec string ("pulse:0.1,0.1", as the CLI's
      --torque), a number (constant), a (t, values) pair (piecewise linear), a Signal, or a
      Python callable u(t) (evaluated inside the right-hand side: slow). Inputs not named are 0.
    controller: closed loop, added to the signal inputs:
      - a Python callable controller(t, q, qdot, y) -> u (u: a dict {input name: value} or
        ninputs values; q, qdot, y: read-only arrays). Without sample_time it runs inside the
        right-hand side at every evaluation of the equations (continuous; slow: one Python
        call per evaluation, and the integrator iterates every stage to convergence). With
        sample_time = Ts (s) it is called once per sample t = k Ts and its u held until the
        next, the integrator running in C in between (fast; needs piezolink.HAVE_STEPPING);
      - a piezolink.Controller or a spec string ("pd:2,0.5,0.5", "state-feedback:K.mat",
        "lti:C.json"; pl_controller_parse) run by the library, in the Newton matrix (needs
        piezolink.HAVE_STEPPING); reference: its hub maneuver ("step:0.5", "cycloid:1,0.5");
      - a tuple (library controller, Python callable): both act.
      sample_time (s), delay (0 or 1 sample), u_min, u_max (limits of the controllers' part
      of each input: ninputs values or {input name: value}) as pl_sim_options.
    linear: integrate the equations linearized at rest. rtol, atol (m, rad; None: the library's
      default), rate_scale (1/s), method "esdirk" | "bdf" | "adams" | "exact" (linear only) |
      "genalpha" (rho_inf: its spectral radius at infinite frequency, 0 to 1, default 0.9),
      max_order: as `piezolink simulate`. q0, qdot0: the initial state (ndof values or {coordinate: value};
      default rest). field_points: also w(x) at that many points of [0, L]. max_tip (m),
      max_steps: the divergence and work limits. stop: a StopFlag.
    Errors raise SolverError, NumericError, Interrupted (the rows so far in e.result),
    InvalidInput; an exception in a Python callable (KeyboardInterrupt included) stops the run
    and is raised again as it was, with its traceback (the rows in e.piezolink_result)."""
    o = _options(system, t_end, dt_out, rtol, atol, rate_scale, method, max_order, linear,
                 field_points, max_tip, max_steps, rho_inf)
    flag = StopFlag() if stop is None else stop
    keep, ctl = closed_loop(system, o, inputs, controller, sample_time, delay, u_min, u_max,
                            reference, q0, qdot0, flag)
    from .controller import Controller
    names = next((list(c.state_names) for c in keep if isinstance(c, Controller)), [])
    rows = _Rows(system.ndof, system.noutputs, system.ninputs, o.field_points, len(names),
                 int(min(o.t_end / o.dt_out, 1e6)) + 2)
    sink = _lib.SIM_SINK(rows.sink)
    st = _lib.SimStats()
    e = _lib.Error()
    with sigint_stops(flag, stop is None) as hit:
        status = _lib.lib.pl_simulate(system.handle, ctypes.byref(o), sink, None, ctypes.byref(st),
                                      ctypes.byref(e))
    del keep
    result = Result(system, rows.data(), rows.layout, _stats(st), _x_field(system, o.field_points), names)
    if status != _lib.PL_OK:
        pending = rows.exc or (ctl.exc if ctl is not None else None)
        if pending is None and hit:
            pending = KeyboardInterrupt()
        _raise_failure(status, e, pending, result)
    if hit:  # a Ctrl-C the run finished before it could see: still the caller's KeyboardInterrupt
        raise KeyboardInterrupt
    return result
