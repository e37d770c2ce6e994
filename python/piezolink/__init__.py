"""piezolink from Python: the C library libpiezolink.so through ctypes, numpy arrays in and out.

    import piezolink as pl
    s = pl.build(pl.Params.default(), model="amm", modes=6)
    print(s.modes(6).freq_hz)
    r = s.simulate(t_end=1.0, inputs={"tau": "pulse:0.1,0.1"})
    print(r["t"][-1], r["tip"][-1])

The library is found through $PIEZOLINK_LIB (the file or its folder), then beside the installed
package (PREFIX/lib), then by ctypes.util.find_library; its version must equal the package's.
docs/python.md describes the whole API."""
from ._version import __version__
from . import _lib
from .errors import (Error, ExternalError, Interrupted, InvalidInput, IOError, NoMemory,
                     NumericError, SolverError)
from .params import Derived, Params
from .system import (Matrices, Modes, StateSpace, System, build, estimate_memory, model_section,
                     pde_freqresp, pde_frequencies)
from .signal import Signal
from .simulate import Result, StopFlag, simulate
from .stepper import Stepper
from .controller import Controller, Reference
from .design import balred, kalman, lqg, lqr

library_path = _lib.path
library_version = _lib.version
#: True when the library has the stepping API (pl_sim_create): Stepper, sampled-data Python
#: controllers (simulate(sample_time=...)) and C controllers in simulate(controller=...).
HAVE_STEPPING = _lib.HAVE_STEPPING

__all__ = ["__version__", "Error", "ExternalError", "Interrupted", "InvalidInput", "IOError",
           "NoMemory", "NumericError", "SolverError", "Derived", "Params", "Matrices", "Modes",
           "StateSpace", "System", "build", "estimate_memory", "model_section", "pde_freqresp", "pde_frequencies",
           "Signal", "Result", "StopFlag", "simulate", "Stepper", "Controller", "Reference",
           "balred", "kalman", "lqg", "lqr", "library_path", "library_version", "HAVE_STEPPING"]
