"""The stepping API (pl_sim) as an object for a loop of your own, and the sampled-data Python
controller built on it: the integrator runs in C from sample to sample, the Python function is
called once per sample and its inputs are held until the next one. Both need a library with
pl_sim_create (piezolink.HAVE_STEPPING)."""
import ctypes
import math
import weakref

import numpy as np

from . import _lib
from .errors import InvalidInput, check, from_status

_NEEDS = ("needs the stepping API (pl_sim_create), which the library %s lacks; "
          "simulate(controller=f) without sample_time runs a Python controller inside the "
          "right-hand side instead")


def _require():
    if not _lib.HAVE_STEPPING:
        raise InvalidInput("piezolink.Stepper " + _NEEDS % _lib.path)


def _limits(system, u, what):
    if u is None:
        return None
    if isinstance(u, dict):
        v = np.full(system.ninputs, -math.inf if what == "u_min" else math.inf)
        for k, x in u.items():
            v[system.input_index(k)] = float(x)
        return v
    return system._vec(u, system.ninputs, what)


def set_library_control(system, o, ctrl, sample_time, delay, u_min, u_max, reference):
    """Fills the stepping API's fields of pl_sim_options o: the library controller (a
    Controller or a spec), its sampling, delay and input limits. Returns what must stay alive
    while o is used."""
    _require()
    from .controller import Controller
    keep = []
    if isinstance(ctrl, str):
        ctrl = Controller.parse(system, ctrl)
    if ctrl is not None:
        if reference is not None:
            ctrl.set_reference(reference)
        o.ctrl = ctrl.handle
        keep.append(ctrl)
    elif reference is not None:
        raise InvalidInput("reference = %r: needs a library controller (controller=\"pd:...\" "
                           "or a piezolink.Controller)" % (reference,))
    if sample_time is not None:
        o.sample_time = float(sample_time)
    o.delay = int(delay)
    for name, u in (("u_min", u_min), ("u_max", u_max)):
        v = _limits(system, u, name)
        if v is not None:
            setattr(o, name, v.ctypes.data_as(_lib.c_double_p))
            keep.append(v)
    return keep


class Stepper:
    """A simulation advanced by the caller (pl_sim): sim.advance(t) integrates to t (s),
    sim.t, sim.q, sim.qdot, sim.y (outputs), sim.u (the inputs applied) and sim.energy read the
    state, sim.hold(u) sets inputs held from now on (added to the signals), sim.reset(t, q, qdot)
    restarts from a state. Keyword arguments as piezolink.simulate (inputs, controller: a
    library Controller or spec, sample_time, delay, u_min, u_max, reference, linear, rtol,
    atol, rate_scale, method, max_order, q0, qdot0, max_tip, max_steps, stop)."""

    def __init__(self, system, inputs=None, controller=None, sample_time=None, delay=0,
                 u_min=None, u_max=None, reference=None, linear=False, rtol=None, atol=None,
                 rate_scale=None, method="esdirk", max_order=0, q0=None, qdot0=None, max_tip=0.0,
                 max_steps=0, stop=None, t_end=None):
        _require()
        from .simulate import _initial_state, _options, _signals
        self.system = system
        # t_end bounds the run for options that need one; advance() goes anywhere up to it
        o = _options(system, 1e9 if t_end is None else t_end, None, rtol, atol, rate_scale,
                     method, max_order, linear, 0, max_tip, max_steps)
        sigs, callables = _signals(system, inputs)
        if callables:
            raise InvalidInput("Stepper inputs: a Python callable u(t) is not allowed (allowed: "
                               "signal specs, numbers, (t, values), Signal; hold() for your own)")
        arr = (ctypes.c_void_p * system.ninputs)(*[None if s is None else s.handle for s in sigs])
        self._keep = [sigs, arr, system]
        o.inputs = ctypes.cast(arr, ctypes.c_void_p)
        if controller is not None and callable(controller) and not isinstance(controller, str) \
                and not hasattr(controller, "handle"):
            raise InvalidInput("Stepper controller: a Python callable is not run by the stepper "
                               "(call it in your loop and hold() its inputs)")
        self._keep += set_library_control(system, o, controller, sample_time, delay, u_min, u_max,
                                          reference)
        self._keep += _initial_state(system, o, q0, qdot0)
        if stop is not None:
            o.stop = ctypes.pointer(stop._v)
            self._keep.append(stop)
        self._o = o
        h = ctypes.c_void_p()
        e = _lib.Error()
        check(_lib.lib.pl_sim_create(system.handle, ctypes.byref(o), ctypes.byref(h), ctypes.byref(e)), e)
        self._h = h.value
        self._finalizer = weakref.finalize(self, _lib.lib.pl_sim_free, self._h)
        self._n, self._no, self._nu = system.ndof, system.noutputs, system.ninputs

    def close(self):
        self._finalizer()
        self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _arr(self, f, n):
        p = f(self._h)
        return np.ctypeslib.as_array(p, (n,)).copy() if n else np.empty(0)

    def advance(self, t):
        """Integrates to time t (s; >= sim.t). Raises SolverError, NumericError, Interrupted."""
        e = _lib.Error()
        check(_lib.lib.pl_sim_advance(self._h, float(t), ctypes.byref(e)), e)
        return self

    def hold(self, u):
        """Holds the inputs u (ninputs values or {input name: value}) from now on, added to the
        signals (pl_sim_set_held_inputs)."""
        uu = self.system.input_vector(u)
        e = _lib.Error()
        check(_lib.lib.pl_sim_set_held_inputs(self._h, uu.ctypes.data, ctypes.byref(e)), e)

    set_held_inputs = hold

    def reset(self, t=0.0, q=None, qdot=None):
        """Restarts at time t from the state (q, qdot) (default rest)."""
        qq = None if q is None else self.system.state_vector(q, "q")
        qd = None if qdot is None else self.system.state_vector(qdot, "qdot")
        e = _lib.Error()
        check(_lib.lib.pl_sim_reset(self._h, float(t), None if qq is None else qq.ctypes.data,
                                    None if qd is None else qd.ctypes.data, ctypes.byref(e)), e)

    @property
    def t(self):
        """Time reached, s."""
        return _lib.lib.pl_sim_time(self._h)

    @property
    def q(self):
        return self._arr(_lib.lib.pl_sim_q, self._n)

    @property
    def qdot(self):
        return self._arr(_lib.lib.pl_sim_qdot, self._n)

    @property
    def y(self):
        """Outputs y = C q (theta, tip, strain, ...)."""
        return self._arr(_lib.lib.pl_sim_outputs, self._no)

    @property
    def u(self):
        """The inputs applied now (signals, held inputs and library controller)."""
        return self._arr(_lib.lib.pl_sim_inputs, self._nu)

    @property
    def controller_states(self):
        return self._arr(_lib.lib.pl_sim_controller_states,
                         _lib.lib.pl_sim_ncontroller_states(self._h))

    @property
    def energy(self):
        """(kinetic, potential) energy now, J."""
        ek, ep = ctypes.c_double(), ctypes.c_double()
        _lib.lib.pl_sim_energy(self._h, ctypes.byref(ek), ctypes.byref(ep))
        return ek.value, ep.value

    @property
    def stats(self):
        from .simulate import _stats
        st = _lib.SimStats()
        _lib.lib.pl_sim_get_stats(self._h, ctypes.byref(st))
        return _stats(st)


def run_sampled(system, t_end, inputs, controller, Ts, dt_out, linear, rtol, atol, rate_scale,
                method, max_order, q0, qdot0, field_points, max_tip, max_steps, stop, delay,
                u_min, u_max):
    """simulate() with a Python controller called once per sample t = k Ts: advance to the
    sample, read the state, call the controller, hold its inputs; rows every dt_out."""
    if not _lib.HAVE_STEPPING:
        raise InvalidInput("simulate(sample_time=...) with a Python controller " + _NEEDS % _lib.path)
    if not (Ts > 0 and math.isfinite(Ts)):
        raise InvalidInput("sample_time = %r: out of range (allowed: > 0 s)" % (Ts,))
    if not callable(controller):
        raise InvalidInput("controller = %r: not callable" % (controller,))
    from .simulate import Result, _Rows, _write_inputs, _x_field
    lo = _limits(system, u_min, "u_min")
    hi = _limits(system, u_max, "u_max")
    sim = Stepper(system, inputs=inputs, linear=linear, rtol=rtol, atol=atol, rate_scale=rate_scale,
                  method=method, max_order=max_order, q0=q0, qdot0=qdot0, max_tip=max_tip,
                  max_steps=max_steps, stop=stop, t_end=t_end)
    dt = 1e-3 if dt_out is None else float(dt_out)
    nf = int(field_points)
    xf = _x_field(system, nf)
    rows = _Rows(system.ndof, system.noutputs, system.ninputs, nf, 0, int(min(t_end / dt, 1e6)) + 2)
    names = {n: j for j, n in enumerate(system.input_names)}

    class _Sink:
        pass

    c = _Sink()
    c.system, c.nu, c.names = system, system.ninputs, names
    queue = [np.zeros(system.ninputs)] * int(delay)

    def row():
        q, qd, y, u = sim.q, sim.qdot, sim.y, sim.u
        ek, ep = sim.energy
        rate = system.outputs(qd)[1]
        field = np.array([system.deflection(q, x)[0] for x in xf]) if nf else np.empty(0)
        rows.add(sim.t, q.ctypes.data, qd.ctypes.data, y.ctypes.data, u.ctypes.data, ek + ep, rate,
                 field.ctypes.data)

    k_sample = 0
    k_out = 0
    t = 0.0
    try:
        while True:
            t_sample = k_sample * Ts
            if t_sample <= t:  # a sample now: the controller's inputs, held to the next
                U = (ctypes.c_double * system.ninputs)()
                _write_inputs(c, U, controller(t, sim.q, sim.qdot, sim.y))
                u = np.array(U[:])
                if lo is not None:
                    u = np.maximum(u, lo)
                if hi is not None:
                    u = np.minimum(u, hi)
                if delay:
                    queue.append(u)
                    u = queue.pop(0)
                sim.hold(u)
                k_sample += 1
                continue
            t_row = min(k_out * dt, t_end)
            if t_row <= t:
                row()
                k_out += 1
                if t_row >= t_end:
                    break
                continue
            t = min(t_sample, t_row, t_end)
            sim.advance(t)
    except Exception as ex:
        stats = sim.stats
        result = Result(system, rows.data(), rows.layout, stats, xf)
        try:
            ex.result = result
        except AttributeError:
            pass
        raise
    result = Result(system, rows.data(), rows.layout, sim.stats, xf)
    sim.close()
    return result


_from_status = from_status
