"""System.poles() on a library that has pl_poles: the poles of the linearized system at rest,
mode by mode."""
import ctypes

import numpy as np

from . import _lib
from .errors import InvalidInput, check


class PoleResult(ctypes.Structure):
    _fields_ = [("count", ctypes.c_int), ("re", _lib.c_double_p), ("im", _lib.c_double_p),
                ("mode", _lib.c_int_p), ("kind", _lib.c_int_p), ("method", ctypes.c_int)]


_METHODS = {"auto": 0, "dense": 1}
_lib._proto("pl_poles", ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_int,
            ctypes.POINTER(PoleResult), ctypes.POINTER(_lib.Error))
_lib._proto("pl_pole_result_free", None, ctypes.POINTER(PoleResult))


def poles(system, count, method):
    if method not in _METHODS:
        raise InvalidInput("method = %s: unknown (allowed: auto, dense)" % (method,))
    count = system.ndof if count is None else int(count)
    r = PoleResult()
    e = _lib.Error()
    check(_lib.lib.pl_poles(system.handle, count, _METHODS[method], ctypes.byref(r), ctypes.byref(e)), e)
    try:
        n = r.count
        re = np.ctypeslib.as_array(r.re, (n,)).copy()
        im = np.ctypeslib.as_array(r.im, (n,)).copy()
    finally:
        _lib.lib.pl_pole_result_free(ctypes.byref(r))
    return re + 1j * im
