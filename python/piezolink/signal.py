"""Input signals u(t) (pl_signal): "pulse:AMP,DURATION", "step:AMP[,T0]",
"sine:AMP,FREQ_HZ[,PHASE]", "chirp:AMP,F0,F1,DURATION", "table:FILE.csv" or "0", evaluated by the
library inside the integrator; also built from a constant or from sampled (t, value) arrays
(a piecewise linear table)."""
import ctypes
import os
import tempfile
import weakref

import numpy as np

from . import _lib
from .errors import Error, InvalidInput, check


class Signal:
    """An immutable input signal; may be shared by simulations and threads."""

    def __init__(self, spec):
        """spec: a signal string (as the CLI's --torque), a number (constant from t = 0) or a
        pair (t, values) of arrays (piecewise linear, held before the first and after the last
        time; strictly increasing times)."""
        if isinstance(spec, tuple) and len(spec) == 2:
            self.spec = "table"
            self._h = _table(*spec)
        else:
            if isinstance(spec, (int, float, np.floating, np.integer)):
                spec = "step:%r" % float(spec)
            if not isinstance(spec, str):
                raise InvalidInput("signal = %r: not a signal (allowed: a spec string, a number, "
                                   "a (t, values) pair, a callable u(t))" % (spec,))
            self.spec = spec
            h = ctypes.c_void_p()
            e = _lib.Error()
            check(_lib.lib.pl_signal_parse(spec.encode(), ctypes.byref(h), ctypes.byref(e)), e)
            self._h = h.value
        self._finalizer = weakref.finalize(self, _lib.lib.pl_signal_free, self._h)

    @property
    def handle(self):
        return self._h

    def __call__(self, t):
        """u(t) at the times t (a float, or an array shaped like t)."""
        ts = np.asarray(t, dtype=float)
        if ts.ndim == 0:
            return _lib.lib.pl_signal_eval(self._h, float(ts))
        return np.vectorize(lambda x: _lib.lib.pl_signal_eval(self._h, x), otypes=[float])(ts)

    def breaks(self, t0, t1):
        """Times in (t0, t1) where the signal or its slope jumps (the integrator restarts there)."""
        n = _lib.lib.pl_signal_breaks(self._h, float(t0), float(t1), None, 0)
        out = np.empty(n)
        _lib.lib.pl_signal_breaks(self._h, float(t0), float(t1), out.ctypes.data, n)
        return out

    def __repr__(self):
        return "Signal(%r)" % self.spec


def _table(t, values):
    t = np.asarray(t, dtype=float).reshape(-1)
    v = np.asarray(values, dtype=float).reshape(-1)
    if t.size != v.size or t.size == 0:
        raise InvalidInput("signal table: %d times and %d values (allowed: as many, at least one)"
                           % (t.size, v.size))
    fd, path = tempfile.mkstemp(suffix=".csv", prefix="piezolink-signal-")
    try:
        with os.fdopen(fd, "w") as f:
            f.write("t_s,value\n")
            for a, b in zip(t, v):
                f.write("%r,%r\n" % (float(a), float(b)))
        h = ctypes.c_void_p()
        e = _lib.Error()
        try:
            check(_lib.lib.pl_signal_parse(("table:" + path).encode(), ctypes.byref(h), ctypes.byref(e)), e)
        except Error as ex:  # name the rows, not the temporary file
            ex.message = ex.message.replace("table:" + path, "signal table").replace(path, "signal table")
            raise
        return h.value
    finally:
        os.unlink(path)
