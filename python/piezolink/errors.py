"""Exceptions: each pl_status other than PL_OK becomes one, carrying the library's one-line
message (str(e)), the status (e.status) and its name (e.status_name)."""
import builtins

from . import _lib


class Error(Exception):
    """Base of every piezolink error."""

    def __init__(self, message, status=None):
        super().__init__(message)
        self.message = message
        self.status = status
        self.status_name = (_lib.lib.pl_status_name(status).decode()
                            if status is not None else None)

    def __str__(self):
        return self.message


class InvalidInput(Error, ValueError):
    """PL_E_INVALID: a parameter, option or input out of its allowed range."""


class NoMemory(Error, MemoryError):
    """PL_E_NOMEM: an allocation failed, or the model would not fit in memory."""


class IOError(Error, builtins.OSError):  # noqa: A001 (the package's name for PL_E_IO)
    """PL_E_IO: a file could not be read or written (an OSError)."""

    def __init__(self, message, status=None):
        Error.__init__(self, message, status)

    def __str__(self):
        return self.message


class NumericError(Error, ArithmeticError):
    """PL_E_NUMERIC: a singular matrix, NaN/Inf, a root finder that did not converge, a
    simulated state that diverged."""


class SolverError(Error, RuntimeError):
    """PL_E_SOLVER: the time integrator failed."""


class Interrupted(Error, RuntimeError):
    """PL_E_INTERRUPTED: a run stopped by its stop flag (StopFlag.set)."""


class ExternalError(Error, RuntimeError):
    """PL_E_EXTERNAL: an outside program (gnuplot) is missing or failed."""


_BY_STATUS = {_lib.PL_E_INVALID: InvalidInput, _lib.PL_E_NOMEM: NoMemory, _lib.PL_E_IO: IOError,
              _lib.PL_E_NUMERIC: NumericError, _lib.PL_E_SOLVER: SolverError,
              _lib.PL_E_INTERRUPTED: Interrupted, _lib.PL_E_EXTERNAL: ExternalError}


def from_status(status, err):
    """The exception for a failed call (err: the _lib.Error it filled)."""
    message = err.message.decode(errors="replace") or _lib.lib.pl_status_name(status).decode()
    return _BY_STATUS.get(status, Error)(message, status)


def check(status, err):
    """Raises the exception of a failed call; returns nothing on PL_OK."""
    if status != _lib.PL_OK:
        raise from_status(status, err)
