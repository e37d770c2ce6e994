"""The stepping API (pl_sim) as an object, for a loop of your own: create, advance to a time,
read the state, hold inputs, reset. Needs a library with pl_sim_create
(piezolink.HAVE_STEPPING)."""
import ctypes
import weakref

import numpy as np

from . import _lib
from .errors import InvalidInput, from_status


class Stepper:
    """A simulation advanced by the caller (pl_sim), from t = 0 in q0, qdot0:

        sim = system.stepper(inputs={"tau": "pulse:0.1,0.1"})
        while sim.t < 1.0:
            sim.advance(sim.t + 1e-3)
            sim.hold({"V1": -100.0 * sim.qdot[0]})   # your own sampled controller

    sim.t (s), sim.q, sim.qdot, sim.y (outputs), sim.u (every input acting now: signals, held
    inputs, controllers), sim.energy ((kinetic, potential), J), sim.controller_states and
    sim.stats read the state; sim.hold(u) adds inputs from now on (the integrator restarts when
    they change); sim.reset(t, q, qdot) restarts. Keyword arguments as piezolink.simulate:
    inputs, controller (a Python callable, run continuously or, with sample_time, once per
    sample inside advance(); a library Controller or spec), sample_time, delay, u_min, u_max,
    reference, linear, rtol, atol, rate_scale, method, max_order, q0, qdot0, max_tip,
    max_steps, stop, rho_inf."""

    def __init__(self, system, inputs=None, controller=None, sample_time=None, delay=0,
                 u_min=None, u_max=None, reference=None, linear=False, rtol=None, atol=None,
                 rate_scale=None, method="esdirk", max_order=0, q0=None, qdot0=None, max_tip=0.0,
                 max_steps=0, stop=None, rho_inf=None):
        if not _lib.HAVE_STEPPING:
            raise InvalidInput("piezolink.Stepper needs the library's stepping API (pl_sim_create), "
                               "which %s lacks" % _lib.path)
        from .simulate import StopFlag, _options, closed_loop
        self.system = system
        self._own_stop = stop is None
        self._stop = StopFlag() if stop is None else stop
        o = _options(system, 1.0, None, rtol, atol, rate_scale, method, max_order, linear, 0,
                     max_tip, max_steps, rho_inf)
        # the signals, controllers, callback and stop flag must outlive the state
        self._keep, self._ctl = closed_loop(system, o, inputs, controller, sample_time, delay,
                                            u_min, u_max, reference, q0, qdot0, self._stop)
        self._keep.append(system)
        self._o = o
        h = ctypes.c_void_p()
        e = _lib.Error()
        self._call(_lib.lib.pl_sim_create(system.handle, ctypes.byref(o), ctypes.byref(h),
                                          ctypes.byref(e)), e)
        self._h = h.value
        self._finalizer = weakref.finalize(self, _lib.lib.pl_sim_free, self._h)
        self._n, self._no, self._nu = system.ndof, system.noutputs, system.ninputs

    def _call(self, status, e):
        """Raises a callback's exception, else the library's, after a call that may run them."""
        pending = self._ctl.exc if self._ctl is not None else None
        if pending is not None:
            self._ctl.exc = None
            raise pending
        if status != _lib.PL_OK:
            raise from_status(status, e)

    @property
    def handle(self):
        if self._h is None:
            raise ValueError("piezolink.Stepper: used after close()")
        return self._h

    def close(self):
        self._finalizer()
        self._h = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _arr(self, f, n):
        p = f(self.handle)
        return np.ctypeslib.as_array(p, (n,)).copy() if n and p else np.empty(0)

    def advance(self, t):
        """Integrates to time t (s, >= sim.t), stopping exactly there. Raises SolverError,
        NumericError (a diverged tip: the state at t stays readable), Interrupted."""
        from .simulate import sigint_stops
        e = _lib.Error()
        with sigint_stops(self._stop, self._own_stop) as hit:  # the flag given to pl_sim_create
            status = _lib.lib.pl_sim_advance(self.handle, float(t), ctypes.byref(e))
        if hit and (self._ctl is None or self._ctl.exc is None):
            raise KeyboardInterrupt
        self._call(status, e)
        return self

    def hold(self, u):
        """Holds the inputs u (ninputs values or {input name: value}; None: zeros) from now on,
        added to the signals (pl_sim_set_held_inputs)."""
        uu = None if u is None else self.system.input_vector(u)
        e = _lib.Error()
        self._call(_lib.lib.pl_sim_set_held_inputs(self.handle, None if uu is None else uu.ctypes.data,
                                                   ctypes.byref(e)), e)

    def reset(self, t=0.0, q=None, qdot=None):
        """Restarts at time t (s) in the state (q, qdot) (default rest): controller states and
        held inputs zero, statistics cleared."""
        qq = None if q is None else self.system.state_vector(q, "q")
        qd = None if qdot is None else self.system.state_vector(qdot, "qdot")
        e = _lib.Error()
        self._call(_lib.lib.pl_sim_reset(self.handle, float(t), None if qq is None else qq.ctypes.data,
                                         None if qd is None else qd.ctypes.data, ctypes.byref(e)), e)

    @property
    def t(self):
        """The current time, s."""
        return _lib.lib.pl_sim_time(self.handle)

    @property
    def q(self):
        """The coordinates q now (a copy)."""
        return self._arr(_lib.lib.pl_sim_q, self._n)

    @property
    def qdot(self):
        return self._arr(_lib.lib.pl_sim_qdot, self._n)

    @property
    def y(self):
        """The outputs y = C q now (theta, tip, strain, ...)."""
        return self._arr(_lib.lib.pl_sim_outputs, self._no)

    @property
    def u(self):
        """Every input acting on the plant now (signals, held inputs, controllers)."""
        return self._arr(_lib.lib.pl_sim_inputs, self._nu)

    @property
    def controller_states(self):
        return self._arr(_lib.lib.pl_sim_controller_states,
                         _lib.lib.pl_sim_ncontroller_states(self.handle))

    @property
    def energy(self):
        """(kinetic, potential) energy now, J."""
        ek, ep = ctypes.c_double(), ctypes.c_double()
        _lib.lib.pl_sim_energy(self.handle, ctypes.byref(ek), ctypes.byref(ep))
        return ek.value, ep.value

    @property
    def stats(self):
        """The integrator's counts and the tip's extrema since the start or the last reset."""
        from .simulate import _stats
        st = _lib.SimStats()
        _lib.lib.pl_sim_get_stats(self.handle, ctypes.byref(st))
        return _stats(st)
