"""Linear controllers run by the library (pl_controller): parsed from a spec ("pd:KP,KD,THETA_REF",
"state-feedback:FILE", "lti:FILE"), a state feedback gain or LTI matrices, built for one system,
and hub reference maneuvers (pl_reference)."""
import ctypes
import os
import weakref

import numpy as np

from . import _lib
from .errors import InvalidInput, check

_REF_KINDS = {0: "none", 1: "step", 2: "cycloid"}


class Reference:
    """A hub reference maneuver: "none", "step:ANGLE[,T0]" or "cycloid:ANGLE,DURATION[,T0]"
    (rad, s); kind, angle, t0, duration as parsed by the library."""

    def __init__(self, spec):
        self._r = _lib.Reference()
        e = _lib.Error()
        check(_lib.lib.pl_reference_parse(str(spec).encode(), ctypes.byref(self._r), ctypes.byref(e)), e)
        self.spec = spec
        self.kind = _REF_KINDS.get(self._r.kind, str(self._r.kind))
        self.angle, self.t0, self.duration = self._r.angle, self._r.t0, self._r.duration

    def __repr__(self):
        return "Reference(%r)" % self.spec


def _strings(names, what, n):
    if names is None:
        return None, None
    names = [str(s) for s in names]
    if len(names) != n:
        raise InvalidInput("%s: %d names (allowed: %d)" % (what, len(names), n))
    enc = [s.encode() for s in names]
    arr = (ctypes.c_char_p * n)(*enc)
    return arr, enc


def _matrix(a, rows, cols, what):
    m = np.asarray(a, dtype=float)
    if m.ndim < 2 and m.size == rows * cols and (rows == 1 or cols == 1):
        m = m.reshape(rows, cols)
    if m.shape != (rows, cols):
        raise InvalidInput("%s: shape %s (allowed: %d x %d)" % (what, m.shape, rows, cols))
    return np.asfortranarray(m)


class Controller:
    """A linear controller for one System (its measurements, states and driven inputs), run by
    the library inside a simulation (needs the stepping API). Built by Controller.parse,
    Controller.state_feedback or Controller.lti."""

    def __init__(self, handle, system):
        self._h = handle
        self.system = system  # kept alive: the controller is built for it
        self._finalizer = weakref.finalize(self, _lib.lib.pl_controller_free, handle)
        self.nstates = _lib.lib.pl_controller_nstates(handle)
        self.state_names = [_lib.lib.pl_controller_state_name(handle, i).decode()
                            for i in range(self.nstates)]

    @property
    def handle(self):
        return self._h

    @classmethod
    def parse(cls, system, spec):
        """From a spec (pl_controller_parse): "pd:KP,KD,THETA_REF[,KSTRAIN]",
        "pd-strain-rate:KP,KD,THETA_REF,G...", "state-feedback:FILE(.mat|.json|.csv)",
        "lti:FILE(.mat|.json)"."""
        h = ctypes.c_void_p()
        e = _lib.Error()
        check(_lib.lib.pl_controller_parse(system.handle, os.fsencode(spec), ctypes.byref(h),
                                           ctypes.byref(e)), e)
        return cls(h.value, system)

    @classmethod
    def state_feedback(cls, system, K):
        """u = -K (x - x_ref), K ninputs x (2 ndof): rows in the order of system.input_names,
        columns of x = [q; q'] (system.state_names). Inputs whose row is zero are not driven."""
        Km = _matrix(K, system.ninputs, 2 * system.ndof, "K")
        h = ctypes.c_void_p()
        e = _lib.Error()
        check(_lib.lib.pl_controller_state_feedback(system.handle, Km.ctypes.data, ctypes.byref(h),
                                                    ctypes.byref(e)), e)
        return cls(h.value, system)

    @classmethod
    def lti(cls, system, Ac, Bc, Cc, Dc, Ts=0.0, inputs=(), outputs=(), state_names=None):
        """xc' = Ac xc + Bc m (Ts = 0) or xc[k+1] = Ac xc[k] + Bc m[k] (Ts > 0, s), added
        output Cc xc + Dc m; inputs: the measurements m (output names, "NAME_dot", coordinate
        names), outputs: the plant inputs driven (input names). Ac, Bc, Cc may be None when
        there are no states."""
        nm, nd = len(inputs), len(outputs)
        Dm = _matrix(Dc, nd, nm, "Dc")
        nc = 0 if Ac is None else np.asarray(Ac).shape[0]
        Am = _matrix(Ac, nc, nc, "Ac") if nc else None
        Bm = _matrix(Bc, nc, nm, "Bc") if nc else None
        Cm = _matrix(Cc, nd, nc, "Cc") if nc else None
        ia, ik = _strings(inputs, "inputs", nm)
        oa, ok = _strings(outputs, "outputs", nd)
        sa, sk = _strings(state_names, "state_names", nc)
        h = ctypes.c_void_p()
        e = _lib.Error()
        ptr = lambda m: None if m is None else m.ctypes.data  # noqa: E731
        check(_lib.lib.pl_controller_lti(system.handle, nc, nm, nd, ptr(Am), ptr(Bm), ptr(Cm),
                                         ptr(Dm), float(Ts), ia, oa, sa, ctypes.byref(h),
                                         ctypes.byref(e)), e)
        return cls(h.value, system)

    def set_reference(self, reference):
        """Sets the hub reference maneuver (a Reference or its spec; None: the controller's own)."""
        if reference is not None and not isinstance(reference, Reference):
            reference = Reference(reference)
        e = _lib.Error()
        check(_lib.lib.pl_controller_set_reference(
            self._h, None if reference is None else ctypes.byref(reference._r), ctypes.byref(e)), e)
        return self

    def close(self):
        self._finalizer()
        self._h = None

    def __repr__(self):
        return "<piezolink.Controller %d states>" % self.nstates
