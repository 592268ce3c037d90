"""The exception hierarchy of phmassage (docs/conventions.md).

Every error the library raises on purpose is a :class:`PHMassageError`; the ones caused by
bad arguments are also ``ValueError`` so that generic callers keep working.
"""

from __future__ import annotations

__all__ = [
    "PHMassageError",
    "ParameterError",
    "PortError",
    "DiracError",
    "SimulationError",
    "EnergyBalanceError",
    "ResourceError",
    "FileFormatError",
    "PHMassageWarning",
]


class PHMassageError(Exception):
    """Base class of every exception raised by phmassage."""


class ParameterError(PHMassageError, ValueError):
    """A bad value or shape of an argument; the message names the argument in backticks."""


class PortError(PHMassageError, ValueError):
    """An unknown port, a mismatch of dimension or causality, or a port left unconnected."""


class DiracError(PHMassageError, ValueError):
    """Matrices that fail ``E Fᵀ + F Eᵀ = 0`` or ``rank [F | E] = n``, or an inadmissible port split."""


class SimulationError(PHMassageError, RuntimeError):
    """The integration failed.

    Attributes
    ----------
    t : float or None
        Time of the failure, s.
    x : ndarray or None
        State at the failure.
    mode : object or None
        Discrete mode at the failure.
    hint : str or None
        What to try.
    """

    def __init__(self, message: str, *, t=None, x=None, mode=None, hint: str | None = None):
        super().__init__(message)
        self.t = t
        self.x = x
        self.mode = mode
        self.hint = hint


class EnergyBalanceError(PHMassageError, RuntimeError):
    """The energy ledger does not close within tolerance.

    Attributes
    ----------
    t : float or None
        Time of the worst residual, s.
    residual : float or None
        The worst residual, J.
    line : str or None
        The ledger line that moved most near that time.
    """

    def __init__(self, message: str, *, t=None, residual=None, line=None):
        super().__init__(message)
        self.t = t
        self.residual = residual
        self.line = line


class ResourceError(PHMassageError, OSError):
    """A file, folder or service a run needs cannot be used.

    An output folder under a file or without write permission, a result name taken by a folder,
    an unreachable Dask scheduler, a missing optional dependency. Raised before any work when it
    can be checked then; a run that fails writing leaves the previous results as they were.
    """


class FileFormatError(PHMassageError, ValueError):
    """A file phmassage reads is not what it should be.

    Truncated or not an archive, arrays of the wrong shape or type, non-finite or decreasing
    times, a ledger whose residual does not match its lines, pickled objects (never loaded),
    a sweep specification that is not one. The message names the file and what is wrong.
    """


class PHMassageWarning(UserWarning):
    """Legal but suspicious input."""
